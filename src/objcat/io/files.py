"""Reading user files with one kind of error: InputError naming the file and the problem.

Before a file is opened it is checked to be a regular, readable file: a named pipe would
block the reader forever, and a symlink to a device (``/dev/zero``) would be read until
memory runs out. Readers that hand a path to a library (NumPy, Pillow, trimesh) call
:func:`check_readable` first for the same reasons.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

from objcat.camera import Intrinsics
from objcat.errors import InputError


def check_readable(path: str | os.PathLike[str], kind: str = "file") -> Path:
    """``path`` if it is a regular file this process may read; else InputError naming it."""
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise InputError(path, "no such file") from None
    except NotADirectoryError:
        raise InputError(path, "no such file (a parent is not a folder)") from None
    except OSError as exc:  # a name too long, a symlink loop, a folder we may not enter
        raise InputError(path, f"cannot read ({exc.strerror or exc})") from None
    except ValueError as exc:  # an embedded NUL byte
        raise InputError(repr(str(path)), f"not a file name ({exc})") from None
    if stat.S_ISDIR(info.st_mode):
        raise InputError(path, f"is a directory, not a {kind}")
    if not stat.S_ISREG(info.st_mode):
        what = "a named pipe" if stat.S_ISFIFO(info.st_mode) else (
            "a device" if stat.S_ISCHR(info.st_mode) or stat.S_ISBLK(info.st_mode)
            else "a socket")
        raise InputError(path, f"is {what}, not a regular {kind}")
    if not os.access(path, os.R_OK):
        raise InputError(path, "not readable (permission denied)")
    return Path(path)
def sidecar_path(path: str | os.PathLike[str]) -> Path:
    """The JSON file that describes a frame file: same name, ``.json`` suffix (a depth
    image's intrinsics, a simulated frame's record)."""
    return Path(path).with_suffix(".json")


def read_bytes(path: str | os.PathLike[str], kind: str = "file") -> bytes:
    """The bytes of ``path``; ``kind`` ("PCD file", ...) words the error for a folder."""
    check_readable(path, kind)
    try:
        return Path(path).read_bytes()
    except FileNotFoundError:
        raise InputError(path, "no such file") from None
    except IsADirectoryError:
        raise InputError(path, f"is a directory, not a {kind}") from None
    except OSError as exc:
        raise InputError(path, f"cannot read ({exc.strerror or exc})") from None


def read_text(path: str | os.PathLike[str], kind: str = "text file") -> str:
    """The UTF-8 text of ``path``."""
    try:
        return read_bytes(path, kind).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(path, f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None


def read_json(path: str | os.PathLike[str]) -> object:
    """The parsed content of a JSON file; the error names the line at fault."""
    text = read_text(path, "JSON file")
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(path, f"not valid JSON (line {exc.lineno}, column {exc.colno}: "
                         f"{exc.msg})") from None
    except RecursionError:
        raise InputError(path, "not valid JSON (nested too deeply)") from None


def read_intrinsics(path: str | os.PathLike[str]) -> Intrinsics:
    """The camera of a ``{"width", "height", "fx", "fy", "cx", "cy"}`` JSON file."""
    return Intrinsics.from_dict(read_json(path), path)
