"""Atomic file writes: a file the user keeps is either the old one or the complete new one.

We write to a temporary file in the same directory, flush it to disk and rename it over
the target; a crash in between leaves the previous file untouched. A folder of several
files (a dataset) is built whole in a hidden sibling folder and swapped in with one
rename (:func:`atomic_folder`). :func:`check_output` tells a command, before it starts
its work, that its output location cannot be written.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import errno
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO

from objcat.errors import InputError


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "wb") -> Iterator[IO]:
    """Open a temporary file next to ``path``; on success it replaces ``path``."""
    target = Path(path)
    with _os_errors(target):
        target.parent.mkdir(parents=True, exist_ok=True)
        if target.is_dir():
            raise InputError(target, "is a folder; give a file name")
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.",
                                   suffix=".tmp")
    try:
        os.chmod(tmp, _mode_for(target))
        with os.fdopen(fd, mode) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        with _os_errors(target):
            os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _mode_for(target: Path) -> int:
    """Keep an existing file's permissions; a new file gets the usual 0666 less umask
    (mkstemp's private 0600 would hide shared datasets from their other users)."""
    try:
        return target.stat().st_mode & 0o777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    with atomic_open(path, "wb") as handle:
        handle.write(data)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    with atomic_open(path, "w") as handle:
        handle.write(text)


@contextlib.contextmanager
def _os_errors(target: Path) -> Iterator[None]:
    """Turn the OS's refusal to create ``target`` (no permission, a parent that is a file,
    a name too long, a full disk) into an InputError naming it."""
    try:
        yield
    except OSError as exc:
        raise InputError(target, f"cannot write here ({exc.strerror or exc})") from None


def check_output(path: str | os.PathLike[str], *, folder: bool = False) -> Path:
    """Fail now, naming ``path``, if a file (or, with ``folder``, a folder) cannot be
    written there later: so that a command refuses a bad ``--out`` before its work, not
    after it. Checks the name lengths, what exists at ``path`` and that the nearest
    existing ancestor is a folder this process may write in."""
    target = Path(path)
    for part in target.parts:
        size = len(os.fsencode(part))
        if size > _NAME_MAX:
            raise InputError(target, f"name too long ({size} bytes; at most {_NAME_MAX})")
    if len(os.fsencode(str(target))) >= _PATH_MAX:
        raise InputError(target, f"path too long (at most {_PATH_MAX - 1} bytes)")
    try:
        if target.is_dir() and not folder:
            raise InputError(target, "is a folder; give a file name")
        if folder and (target.exists() or target.is_symlink()) and not target.is_dir():
            raise InputError(target, "exists and is not a folder")
        probe = target if folder and target.is_dir() else target.parent
        while not (probe.exists() or probe.is_symlink()) and probe != probe.parent:
            probe = probe.parent
        if not probe.is_dir():
            raise InputError(target, f"{probe} is not a folder")
    except OSError as exc:
        raise InputError(target, f"cannot write here ({exc.strerror or exc})") from None
    if not os.access(probe, os.W_OK | os.X_OK):
        raise InputError(target, f"folder {probe} is not writable")
    return target


_NAME_MAX = 255
_PATH_MAX = 4096


@contextlib.contextmanager
def atomic_folder(path: str | os.PathLike[str], own: Iterable[str]) -> Iterator[Path]:
    """Build a folder whole in a hidden temporary sibling; on success it replaces ``path``.

    ``own`` names the entries the folder's writer makes (``facts.pl``, ...): a previous
    folder's other entries (a user's notes, learned rules saved next to the data) are
    carried over into the new folder as hard links before the swap. The swap is one
    ``renameat2(RENAME_EXCHANGE)`` on Linux, so a reader (or a kill at any moment) sees
    the old folder or the new one, never a mix; elsewhere the old folder is renamed
    aside first (a kill between the two renames leaves no folder, still no mix).
    """
    target = Path(path)
    check_output(target, folder=True)
    with _os_errors(target):
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.",
                                    suffix=".tmp"))
    try:
        os.chmod(tmp, 0o777 & ~_umask())
        yield tmp
        own = set(own)
        if target.is_dir():
            for entry in os.listdir(target):
                if entry not in own and not (tmp / entry).exists():
                    _link_tree(target / entry, tmp / entry)
        _fsync_folder(tmp)
        with _os_errors(target):
            _swap_in(tmp, target)
        _fsync_folder(target.parent)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)  # the old folder after a swap


def _link_tree(source: Path, dest: Path) -> None:
    if source.is_dir() and not source.is_symlink():
        shutil.copytree(source, dest, symlinks=True, copy_function=_link_or_copy)
    elif source.is_symlink():
        os.symlink(os.readlink(source), dest)
    else:
        _link_or_copy(source, dest)


def _link_or_copy(source, dest) -> None:
    try:
        os.link(source, dest)
    except OSError:
        shutil.copy2(source, dest)


def _swap_in(tmp: Path, target: Path) -> None:
    """Put ``tmp`` at ``target``; afterwards ``tmp`` holds the old folder, if there was one."""
    if not (target.exists() or target.is_symlink()):
        os.rename(tmp, target)
        return
    if _exchange(tmp, target):
        return
    aside = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.",
                                  suffix=".old"))
    os.rmdir(aside)
    os.rename(target, aside)
    os.rename(tmp, target)
    os.rename(aside, tmp)


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically with Linux's renameat2; False where it is not available."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                          ctypes.c_uint]
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
        return False  # the file system (or kernel) cannot exchange
    raise OSError(code, os.strerror(code), str(b))


def _fsync_folder(folder: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask
