"""Bad output locations, arguments and pipes: one line naming the problem, exit 2, and
the check made before the command's work (the work functions are replaced by ones that
fail the test if they run)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from relational_helpers import box_faces

from objcat.cli import main
from objcat.cloud import Cloud
from objcat.io.pcd import write_pcd
from objcat.relational.dataset import write_dataset
from objcat.relational.describe import describe
from objcat.relational.examples import Example, ExampleSet


def work_started(*args, **kwargs):
    raise AssertionError("the command started its work before checking --out")


@pytest.fixture()
def inputs(tmp_path):
    rng = np.random.default_rng(0)
    cloud = tmp_path / "in" / "scene.pcd"
    cloud.parent.mkdir()
    write_pcd(Cloud(points=rng.normal(size=(6, 8, 3)).astype(np.float32) + [0, 0, 3]), cloud)
    from objcat.ilp.synthetic import generate, write_files

    write_files(generate(30, seed=0), "box", tmp_path / "in" / "box")
    dataset = tmp_path / "in" / "ds"
    planes = box_faces()
    examples = ExampleSet().add_scene("s0", "s0.pcd")
    examples = examples.with_examples([Example("box", "s0", (1, 2, 3), "ground_truth"),
                                       Example("wall", "s0", (1,), "ground_truth")])
    write_dataset(dataset, examples, describe(planes))
    return {"cloud": cloud, "stem": tmp_path / "in" / "box", "dataset": dataset,
            "scenes": cloud.parent}


# command -> (argv before --out, does --out name a file, the work functions to replace)
COMMANDS = {
    "learn": (lambda i: ["learn", str(i["stem"])], True,
              [("objcat.ilp.learner", "induce")]),
    "segment": (lambda i: ["segment", str(i["cloud"])], False,
                [("objcat.segment.region_growing", "segment_planes")]),
    "view": (lambda i: ["view", str(i["cloud"])], True,
             [("objcat.io.commands", "picture_of")]),
    "dataset build": (lambda i: ["dataset", "build", str(i["scenes"])], False,
                      [("objcat.relational.dataset", "process_scene")]),
    "dataset export": (lambda i: ["dataset", "export", str(i["dataset"])], False,
                       [("objcat.relational.aleph", "background_text")]),
    "simulate": (lambda i: ["simulate", "arena", "--scenes", "1"], False,
                 [("objcat.scenes.commands", "write_scene")]),
    "scene": (lambda i: ["scene", str(i["cloud"])], False,
              [("objcat.scene.commands", "process")]),
}


def bad_outputs(tmp_path: Path, is_file: bool) -> dict[str, Path]:
    tmp_path.mkdir()
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "a_folder").mkdir()
    return {"parent is a file": tmp_path / "a_file" / "out",
            "name too long": tmp_path / ("x" * 300),
            ("output is a folder" if is_file else "output is a file"):
                tmp_path / ("a_folder" if is_file else "a_file")}


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_bad_output_locations_are_refused_before_the_work(command, inputs, tmp_path,
                                                          monkeypatch, capsys):
    argv, is_file, work = COMMANDS[command]
    for module, name in work:
        monkeypatch.setattr(f"{module}.{name}", work_started)
    for case, out in bad_outputs(tmp_path / "bad", is_file).items():
        code = main(argv(inputs) + ["--out", str(out)])
        err = capsys.readouterr().err
        assert code == 2, case
        assert err.count("\n") == 1 and str(out)[:60] in err, (case, err)
        assert Path(tmp_path / "bad" / "a_file").read_text() == "x"


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write in a read-only folder")
def test_a_read_only_folder_is_refused_before_learning(inputs, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr("objcat.ilp.learner.induce", work_started)
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        assert main(["learn", str(inputs["stem"]), "--out", str(folder / "r.pl")]) == 2
        assert "not writable" in capsys.readouterr().err
    finally:
        folder.chmod(0o700)


@pytest.mark.parametrize("argv, problem", [
    (["crossval", "DATA", "--seed", "-5"], "--seed"),
    (["simulate", "arena", "--seed", "-1", "--out", "OUT"], "--seed"),
    (["scene", "CLOUD", "--tolerance", "inf", "--out", "OUT"], "tolerance"),
    (["scene", "CLOUD", "--tolerance", "nan", "--out", "OUT"], "tolerance"),
    (["segment", "CLOUD", "--scene", "\u00b2", "--out", "OUT"], None),
])
def test_odd_arguments_give_one_line_or_work(argv, problem, inputs, tmp_path, capsys):
    subs = {"DATA": str(inputs["dataset"]), "CLOUD": str(inputs["cloud"]),
            "OUT": str(tmp_path / "out")}
    argv = [subs.get(a, a) for a in argv]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own usage error
        code = exc.code
    err = capsys.readouterr().err
    if problem is None:  # '²' is no decimal number: a scene name, as any other text
        assert code == 0
        return
    assert code == 2 and problem in err and "Traceback" not in err


def test_a_closed_pipe_ends_quietly(inputs):
    """``objcat segment F --json | true``: the reader is gone before the first write;
    no BrokenPipeError traceback."""
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[1] / "src")}
    command = (f"{sys.executable} -m objcat segment {inputs['cloud']} --json "
               f"--out {inputs['cloud'].parent / 'seg'} | true")
    for _ in range(2):
        done = subprocess.run(["bash", "-c", f"set -o pipefail; {command}"], env=env,
                              capture_output=True, text=True, timeout=120)
        assert done.stderr == ""
        assert done.returncode in (0, 141)
