"""Reading user files with one kind of error: InputError naming the file and the problem."""

from __future__ import annotations

import json
import os
from pathlib import Path

from objcat.errors import InputError


def sidecar_path(path: str | os.PathLike[str]) -> Path:
    """The JSON file that describes a frame file: same name, ``.json`` suffix (a depth
    image's intrinsics, a simulated frame's record)."""
    return Path(path).with_suffix(".json")


def read_bytes(path: str | os.PathLike[str], kind: str = "file") -> bytes:
    """The bytes of ``path``; ``kind`` ("PCD file", ...) words the error for a folder."""
    try:
        return Path(path).read_bytes()
    except FileNotFoundError:
        raise InputError(path, "no such file") from None
    except IsADirectoryError:
        raise InputError(path, f"is a directory, not a {kind}") from None


def read_text(path: str | os.PathLike[str], kind: str = "text file") -> str:
    """The UTF-8 text of ``path``."""
    try:
        return read_bytes(path, kind).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(path, f"not UTF-8 text ({exc.reason})") from None


def read_json(path: str | os.PathLike[str]) -> object:
    """The parsed content of a JSON file; the error names the line at fault."""
    text = read_text(path, "JSON file")
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(path, f"not valid JSON (line {exc.lineno}, column {exc.colno}: "
                         f"{exc.msg})") from None
