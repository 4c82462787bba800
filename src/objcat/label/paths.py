"""Which scene files the browser may open: only readable clouds inside the scenes folder.

Every path that arrives from the browser is treated as hostile. It must be relative, have
no ``..`` part, and still lie inside the scenes folder after symlinks are resolved, so a
link pointing out of the folder is refused like ``../../etc/passwd``.
"""

from __future__ import annotations

import os
import re
from pathlib import Path, PurePosixPath

from objcat.errors import InputError

SCENE_SUFFIXES = (".pcd", ".npz")


class RefusedPath(InputError):
    """A browser asked for a file outside the scenes folder (or for something not a scene)."""


def natural_key(text: str) -> list:
    """Sort ``learn2`` before ``learn10``: digit runs compare as numbers."""
    return [int(part) if part.isdigit() else part.lower()
            for part in re.split(r"(\d+)", text)]


def resolve_scene(root: Path, relative: str) -> Path:
    """The real file for a browser-supplied relative path, or RefusedPath."""
    if not relative or "\x00" in relative or "\\" in relative:
        raise RefusedPath(relative, "not a scene path")
    pure = PurePosixPath(relative)
    if pure.is_absolute() or ".." in pure.parts:
        raise RefusedPath(relative, "only scenes inside the scenes folder can be opened")
    try:
        base = root.resolve()
        target = (base / pure).resolve()
        if not target.is_relative_to(base):
            raise RefusedPath(relative, "only scenes inside the scenes folder can be opened")
        if target.suffix.lower() not in SCENE_SUFFIXES or not target.is_file():
            raise RefusedPath(relative, "no such scene")
    except (OSError, RuntimeError):  # a symlink loop, a name too long for the system
        raise RefusedPath(relative[:200], "no such scene") from None
    return target


def list_scenes(root: Path) -> list[str]:
    """Relative posix paths of the scene files below ``root`` that resolve inside it."""
    base = root.resolve()
    found = []
    for path in _walk(base):
        if path.suffix.lower() not in SCENE_SUFFIXES or path.name.startswith("."):
            continue
        relative = path.relative_to(base).as_posix()
        try:
            resolve_scene(base, relative)
        except RefusedPath:
            continue
        found.append(relative)
    return sorted(found, key=natural_key)


def _walk(base: Path):
    """Every file below ``base``, following symlinked folders once each (a symlink loop,
    or a folder we may not read, is passed over rather than ending the listing)."""
    seen = set()
    for folder, dirs, files in os.walk(base, followlinks=True, onerror=lambda _: None):
        try:
            info = os.stat(folder)
        except OSError:
            dirs[:] = []
            continue
        if (info.st_dev, info.st_ino) in seen:
            dirs[:] = []
            continue
        seen.add((info.st_dev, info.st_ino))
        yield from (Path(folder) / name for name in files)


def relative_to_root(root: Path, file: Path) -> str | None:
    """The browser-side path of a dataset's scene file, or None when it lies elsewhere."""
    base = root.resolve()
    target = file.resolve()
    if not target.is_relative_to(base):
        return None
    return target.relative_to(base).as_posix()
