"""A dataset folder appears whole or not at all: ``dataset build`` killed (SIGKILL) or
failing at any of its writes leaves the previous dataset, byte for byte, or the new one.

The scenes' segmentation is replaced by fixed plane sets (a box's three faces; the second
build sees two) so that each of the many interrupted builds takes milliseconds; what is
tested is the writing, which is the real code.
"""

from __future__ import annotations

import os
import shutil
import signal
from pathlib import Path

import pytest
from relational_helpers import box_faces

from objcat.cli import main
from objcat.io import atomic
from objcat.relational import dataset as dataset_module
from objcat.relational.dataset import SceneExamples, load_dataset
from objcat.relational.describe import describe
from objcat.relational.examples import Example

WRITES = [(os, "replace"), (os, "rename"), (os, "fsync"), (os, "link"), (os, "mkdir"),
          (os, "rmdir"), (os, "unlink"), (os, "chmod"), (shutil, "rmtree"),
          (atomic, "_exchange")]


def fake_scene(faces: int):
    def process(item, options, hook=None):
        _, number, key = item
        planes = box_faces(scene=number)[:faces]
        example = Example("box", key, tuple(p.index for p in planes), "ground_truth")
        other = Example("wall", key, (planes[0].index,), "ground_truth")
        return SceneExamples(key, describe(planes).to_json(), (example, other), len(planes),
                           len(planes), 1.0, 1.0)
    return process


def build(monkeypatch, scenes: Path, out: Path, faces: int) -> int:
    monkeypatch.setattr(dataset_module, "process_scene", fake_scene(faces))
    return main(["dataset", "build", str(scenes), "--out", str(out), "--aleph", "--json"])


def snapshot(folder: Path) -> dict[str, bytes] | None:
    if not folder.exists():
        return None
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


class Stop(Exception):
    pass


def count_writes(monkeypatch, at: int, action) -> list[int]:
    """Wrap every call that changes the file system; the ``at``-th runs ``action``."""
    calls = [0]
    for module, name in WRITES:
        original = getattr(module, name, None)
        if original is None:
            continue

        def wrapped(*args, _original=original, **kwargs):
            calls[0] += 1
            if calls[0] == at:
                action()
            return _original(*args, **kwargs)
        monkeypatch.setattr(module, name, wrapped)
    return calls


@pytest.fixture()
def two_builds(tmp_path, monkeypatch, capsys):
    scenes = tmp_path / "scenes"
    scenes.mkdir()
    for name in ("s1", "s2"):
        (scenes / f"{name}.pcd").write_bytes(b"")
    out = tmp_path / "data" / "ds"
    assert build(monkeypatch, scenes, tmp_path / "new", 2) == 0
    new = snapshot(tmp_path / "new")
    assert build(monkeypatch, scenes, out, 3) == 0
    (out / "notes.txt").write_text("mine")  # not the dataset's: kept across builds
    old = snapshot(out)
    new["notes.txt"] = b"mine"
    assert new != old and "aleph/box.b" in old
    capsys.readouterr()
    return scenes, out, old, new


@pytest.mark.parametrize("how", ["kill", "fail"])
def test_interrupted_build_leaves_the_old_dataset_or_the_new(two_builds, monkeypatch, how,
                                                              capsys):
    scenes, out, old, new = two_builds
    seen = {"old": 0, "new": 0}
    for at in range(1, 200):
        with monkeypatch.context() as patch:
            if how == "kill":
                pid = os.fork()
                if pid == 0:  # the child builds and is killed at its at-th write
                    try:
                        count_writes(patch, at, lambda: os.kill(os.getpid(), signal.SIGKILL))
                        build(patch, scenes, out, 2)
                    finally:
                        os._exit(0)
                _, status = os.waitpid(pid, 0)
                finished = not os.WIFSIGNALED(status)
            else:
                def fail():
                    raise OSError(5, "injected failure")
                calls = count_writes(patch, at, fail)
                try:
                    code = build(patch, scenes, out, 2)
                except OSError:
                    code = None
                finished = calls[0] < at
        state = snapshot(out)
        if how == "fail":  # a failure is reported, or harmless (a folder fsync)
            assert code == 0 if finished else (code in (None, 2) or state == new)
        assert state in (old, new), f"write {at}: a mix of two builds"
        seen["old" if state == old else "new"] += 1
        load_dataset(out)  # whichever it is, it loads
        if finished:
            break
        if state == new:  # swapped in before the failure: start again from the old one
            _restore(out, old)
    assert finished and at > 10 and seen["old"] > 0
    capsys.readouterr()


def _restore(out: Path, files: dict[str, bytes]) -> None:
    shutil.rmtree(out)
    for name, data in files.items():
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_bytes(data)


def test_a_folder_of_other_files_is_not_replaced_by_accident(two_builds, monkeypatch):
    """The build carries over what it did not write, and a file at --out is refused."""
    scenes, out, _, _ = two_builds
    assert build(monkeypatch, scenes, out, 2) == 0
    assert (out / "notes.txt").read_text() == "mine"
    (out.parent / "file").write_text("x")
    assert build(monkeypatch, scenes, out.parent / "file", 2) == 2
    assert (out.parent / "file").read_text() == "x"
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]
