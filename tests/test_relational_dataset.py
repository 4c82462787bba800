"""Automatic labels: planes to objects, one-vs-rest examples, step runs; real and simulated."""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest
from relational_helpers import box_faces, wall

from objcat.cli import main
from objcat.errors import InputError
from objcat.io.atomic import atomic_write_text
from objcat.io.pcd import write_pcd
from objcat.prolog import parse_text
from objcat.relational.aleph import facts_for_planes, write_aleph
from objcat.relational.dataset import (
    BuildOptions,
    build_dataset,
    consecutive_runs,
    load_dataset,
    plane_owners,
    scene_examples,
    scene_files,
    summary,
)
from objcat.relational.describe import PREDICATES, describe
from objcat.relational.examples import Example, load_examples
from objcat.relational.facts import FactBase, fact_from_term
from objcat.relational.truth import GroundTruth, scene_truth, step_labels
from objcat.scenes.record import read_record

SWIPL = shutil.which("swipl")


def test_each_plane_goes_to_the_object_holding_most_of_its_points():
    top, front, side = box_faces()
    ids = np.zeros(3000, dtype=np.int64)
    ids[top.indices[:300]] = 2   # top: 300 of 441 points on object 2, the rest on 3
    ids[top.indices[300:]] = 3
    ids[front.indices[:50]] = 3  # front: 50 on object 3, 391 on nobody -> object 3
    owners = plane_owners([top, front, side], ids)
    assert owners == {1: 2, 2: 3}  # the side lies on no object at all


def test_one_example_per_object_and_support_skipped():
    faces, back = box_faces(), wall(index=4, first=4000)
    n = 5000
    ids = np.zeros(n, dtype=np.int64)
    for p in faces:
        ids[p.indices] = 2
    ids[back.indices] = 1  # support surface
    truth = GroundTruth(ids, {1: "table", 2: "box"}, frozenset({1}))
    examples = scene_examples("s", faces + [back], truth, BuildOptions())
    assert examples == [Example("box", "s", (1, 2, 3), "ground_truth")]
    with_support = scene_examples("s", faces + [back], truth,
                                  BuildOptions(support_examples=True))
    assert Example("table", "s", (4,), "ground_truth") in with_support


def test_consecutive_step_runs():
    steps = {0: [1, 2], 1: [3, 4], 2: [5], 4: [7, 8]}  # step 3 not seen
    runs = consecutive_runs(steps, 2)
    assert runs == [[1, 2, 3, 4], [1, 2, 3, 4, 5], [3, 4, 5]]
    assert consecutive_runs({0: [1], 1: [2]}, 2) == []  # the whole staircase is no extra
    assert consecutive_runs(steps, 3) == [[1, 2, 3, 4, 5]]


def test_step_labels_skip_shared_labels():
    parts = [{"name": "step0_riser", "label": 20}, {"name": "step0_tread", "label": 21},
             {"name": "step4_tread", "label": 29}, {"name": "back", "label": 29},
             {"name": "step1_riser", "label": 22}]
    assert step_labels(parts) == {20: 0, 21: 0, 22: 1}


@pytest.mark.parametrize("content, problem", [
    ("{", "not valid JSON"), ('{"objects": 3}', "no 'objects'"),
    ('{"objects": [{"class": "box"}]}', "labels"),
    ('{"objects": [{"class": "box", "labels": [20, 29], "parts": [{"name": 1}]}]}',
     "part needs")])
def test_bad_sidecars_are_input_errors(tmp_path, content, problem):
    path = tmp_path / "scene.json"
    path.write_text(content)
    with pytest.raises(InputError, match=problem):
        read_record(path)


def test_folder_errors(tmp_path):
    with pytest.raises(InputError, match="no .pcd"):
        scene_files(tmp_path)
    with pytest.raises(InputError, match="not a folder"):
        scene_files(tmp_path / "missing")
    assert main(["dataset", "build", str(tmp_path), "--out", str(tmp_path / "d")]) == 2
    assert main(["dataset", "export", str(tmp_path), "--out", str(tmp_path / "a")]) == 2


@pytest.fixture(scope="module")
def mosd_dataset(mosd_learn, tmp_path_factory):
    out = tmp_path_factory.mktemp("mosd")
    files = [mosd_learn / f"learn{n}.pcd" for n in (0, 18, 34, 40)]
    return out, build_dataset(files, out)


def test_real_mosd_scenes_give_box_and_cylindric_examples(mosd_dataset):
    out, (dataset, facts, results) = mosd_dataset
    rows = {r["class"]: r for r in summary(dataset)}
    assert set(rows) == {"box", "cylindric"}
    assert rows["box"]["examples"] >= 3 and rows["cylindric"]["examples"] >= 2
    plane_facts = {f.args[0] for f in facts.get("plane")}
    for example in dataset.examples:
        assert set(dataset.plane_ids(example)) <= plane_facts
        assert example.source == "ground_truth"
    # Boxes show two or three faces (learn0 and learn18 hold boxes, learn34/40 cylinders).
    assert all(2 <= len(e.planes) <= 6 for e in dataset.examples if e.cls == "box")
    assert {e.scene for e in dataset.examples if e.cls == "box"} == {"learn0", "learn18"}
    # Written files read back to the same values.
    again, again_facts = load_dataset(out)
    assert again == load_examples(out / "examples.json") and again.examples == dataset.examples
    assert again_facts == facts
    assert all(r.assigned <= r.planes for r in results)


def test_export_of_the_first_scenes(mosd_dataset, tmp_path, capsys):
    """``--scenes 2``: only learn0 and learn18 (the box scenes) are exported."""
    out, (dataset, _, _) = mosd_dataset
    assert main(["dataset", "export", str(out), "--out", str(tmp_path / "a"), "--scenes",
                 "2", "--json"]) == 0
    files = json.loads(capsys.readouterr().out)["files"]
    boxes = sum(1 for e in dataset.examples if e.cls == "box")
    assert [(f["class"], f["positives"], f["negatives"]) for f in files] == [("box", boxes, 0)]
    assert main(["dataset", "export", str(out), "--out", str(tmp_path / "b"), "--scenes",
                 "0"]) == 2


def test_ground_truth_of_a_real_scene(mosd_learn):
    from objcat.io.clouds import read_cloud

    path = mosd_learn / "learn0.pcd"
    truth = scene_truth(read_cloud(path), path)
    assert truth.classes[1] == "table" and 1 in truth.support
    assert {c for i, c in truth.classes.items() if i > 1} == {"box"}


@pytest.mark.skipif(SWIPL is None, reason="swipl not installed")
def test_real_dataset_aleph_files_load_in_swi_prolog(mosd_dataset, tmp_path):
    _, (dataset, facts, _) = mosd_dataset
    written = write_aleph(dataset, facts, tmp_path)
    used = {pid for e in dataset.examples for pid in dataset.plane_ids(e)}
    background = facts_for_planes(facts, used)
    assert 0 < len(background) < len(facts)  # the table's planes are left out
    show = ", ".join(f"forall({g}, (writeq({g}), write('.'), nl))" for g in (
        "plane(A)", "angle(A, B, C)", "dr_xy(A, B, C)", "dr_xz(A, B, C)",
        *(f"{p}(A, B)" for p in PREDICATES[1:8])))
    stub = "".join(f"assertz({d}(_, _)), " for d in ("modeh", "modeb", "determination", "set"))
    for files in written:
        load = (f"consult('{files.background}'), pos:consult('{files.positives}'), "
                f"neg:consult('{files.negatives}')")
        done = subprocess.run([SWIPL, "-q", "-f", "none", "-g", f"{stub}{load}, {show}",
                               "-t", "halt"], capture_output=True, text=True, timeout=120)
        assert done.returncode == 0 and done.stderr == "", done.stderr
        assert FactBase(fact_from_term(c.term) for c in parse_text(done.stdout)) == background


def test_describe_command_prints_the_facts(mosd_learn, capsys):
    from objcat.io.clouds import read_cloud
    from objcat.segment import KINECT_PARAMS, segment_planes

    path = mosd_learn / "learn0.pcd"
    expected = describe(segment_planes(read_cloud(path), KINECT_PARAMS, scene=3).planes)
    assert main(["describe", str(path), "--prolog", "--scene", "3"]) == 0
    printed = FactBase(fact_from_term(c.term)
                       for c in parse_text(capsys.readouterr().out))
    assert printed == expected and len(printed) > 20
    assert main(["describe", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["planes"] == len(expected.get("plane"))
    assert main(["describe", str(path)]) == 0
    assert "ratio_xy" in capsys.readouterr().out
    assert main(["describe", str(mosd_learn / "nope.pcd")]) == 2


def test_describe_takes_description_parameters(mosd_learn, tmp_path, capsys):
    params = tmp_path / "params.json"
    params.write_text(json.dumps({"angle_centres": [0, 90, 180], "angle_tolerance": 45}))
    path = str(mosd_learn / "learn0.pcd")
    assert main(["describe", path, "--prolog", "--params", str(params)]) == 0
    facts = [fact_from_term(c.term) for c in parse_text(capsys.readouterr().out)]
    angles = {f.args[2] for f in facts if f.pred == "angle"}
    assert angles and angles <= {"0+-45", "90+-45", "180+-45"}
    params.write_text(json.dumps({"angle_tolerance": -1}))
    assert main(["describe", path, "--params", str(params)]) == 2
    assert "params.json: angle_tolerance: must be a finite number > 0" in capsys.readouterr().err


def simulated_staircase_scene(out):
    """The first arena scene (seed 5) with a well-visible staircase, as `objcat simulate`
    writes it."""
    from objcat.scenes.generate import simulate_scene
    from objcat.sensors.presets import get_sensor

    for index in range(30):
        rendering, record = simulate_scene("arena", get_sensor("kinect"), 5, index)
        if any(o["class"] == "staircase" and o["points"] > 45000 for o in record["objects"]):
            stem = out / f"scene_{index:04d}"
            write_pcd(rendering.cloud.with_(normals=None), stem.with_suffix(".pcd"))
            atomic_write_text(stem.with_suffix(".json"), json.dumps(record))
            return stem
    pytest.fail("no arena scene with a visible staircase in 30 tries")


def test_simulated_staircase_gives_step_run_positives(tmp_path):
    stem = simulated_staircase_scene(tmp_path)
    assert main(["dataset", "build", str(tmp_path), "--out", str(tmp_path / "ds"),
                 "--aleph"]) == 0
    dataset = load_examples(tmp_path / "ds" / "examples.json")
    stairs = [e for e in dataset.examples if e.cls == "staircase"]
    whole = [e for e in stairs if e.source == "ground_truth"]
    runs = [e for e in stairs if e.source == "subset"]
    assert whole and runs
    from objcat.io.clouds import read_cloud

    cloud = read_cloud(stem.with_suffix(".pcd"))
    truth = scene_truth(cloud, stem.with_suffix(".pcd"))
    assert truth.steps is not None and truth.source == "sidecar"
    for run in runs:
        (parent,) = [w for w in whole if set(run.planes) < set(w.planes)]
        assert len(run.planes) < len(parent.planes)
    assert (tmp_path / "ds" / "aleph" / "staircase.f").read_text().count("\n") == len(stairs)
    assert {"staircase"} <= set(dataset.classes)


def test_simulated_room_walls_are_separate_support_objects(tmp_path):
    from objcat.cloud import Cloud

    labels = np.array([0, 1, 1, 2, 3, 20, 21, 29, 30], dtype=np.uint32)
    cloud = Cloud(points=np.zeros((len(labels), 3), np.float32), labels=labels)
    sidecar = {"support": {"class": "floor"}, "objects": [
        {"class": "staircase", "labels": [20, 29], "parts": [
            {"name": "step0_riser", "label": 20}, {"name": "step0_tread", "label": 21},
            {"name": "step9_tread", "label": 29}, {"name": "back", "label": 29}]},
        {"class": "box", "labels": [30, 39]}]}
    (tmp_path / "s.json").write_text(json.dumps(sidecar))
    truth = scene_truth(cloud, tmp_path / "s.pcd")
    assert truth.object_ids.tolist() == [0, 1, 1, 1002, 1003, 2, 2, 2, 3]
    assert [truth.classes[i] for i in (1, 1002, 2, 3)] == ["floor", "room_wall", "staircase",
                                                         "box"]
    assert {1, 1002, 1003} <= truth.support and 2 not in truth.support
    assert truth.steps.tolist() == [-1, -1, -1, -1, -1, 0, 0, -1, -1]


def test_examples_files_without_description_still_load(tmp_path):
    old = {"format": "objcat-examples", "version": 1, "segmentation": {},
           "scenes": [{"key": "a", "number": 0, "file": "a.pcd"}],
           "examples": [{"class": "box", "scene": "a", "planes": [1, 2]}]}
    path = tmp_path / "examples.json"
    path.write_text(json.dumps(old))
    loaded = load_examples(path)
    assert loaded.description == {} and loaded.plane_ids(loaded.examples[0]) == ["pl00_1",
                                                                                 "pl00_2"]
    path.write_text(json.dumps({**old, "description": [1]}))
    with pytest.raises(InputError, match="description"):
        load_examples(path)


@pytest.mark.slow
def test_all_45_mosd_learn_scenes(mosd_learn, tmp_path):
    dataset, facts, results = build_dataset(scene_files(mosd_learn), tmp_path)
    rows = {r["class"]: r for r in summary(dataset)}
    assert len(results) == 45 and set(rows) == {"box", "cylindric"}
    assert rows["box"]["examples"] >= 50 and rows["cylindric"]["examples"] >= 30
    assert {e.scene for e in dataset.examples} <= {f"learn{n}" for n in
                                                   [*range(25), *range(33, 45)]}


def test_single_steps_of_a_staircase_become_step_examples(tmp_path):
    """``step_class``: each step of a simulated staircase (tread and riser) is a positive of
    ``step``: disjoint plane sets inside the staircase, each on one ground-truth step."""
    from objcat.relational.dataset import (
        BuildOptions,
        analyse_scene_file,
        plane_steps,
        scene_examples,
    )

    stem = simulated_staircase_scene(tmp_path)
    path = str(stem.with_suffix(".pcd"))
    planes, _, truth, _ = analyse_scene_file(path, 0, BuildOptions())
    plain = scene_examples("s", planes, truth, BuildOptions())
    with_steps = scene_examples("s", planes, truth, BuildOptions(step_class="step"))
    steps = [e for e in with_steps if e.cls == "step"]
    assert not [e for e in plain if e.cls == "step"]
    assert [e for e in with_steps if e.cls != "step"] == plain
    assert len(steps) >= 2
    (whole,) = [e for e in plain if e.cls == "staircase" and e.source == "ground_truth"]
    on_step = plane_steps(planes, truth.steps)
    seen: set = set()
    for example in steps:
        assert example.source == "subset" and len(example.planes) >= 2
        assert set(example.planes) < set(whole.planes) and not seen & set(example.planes)
        assert len({on_step[p] for p in example.planes}) == 1
        seen |= set(example.planes)


def test_oracle_planes_are_the_simulator_parts(tmp_path):
    from objcat.experiments.data import SimulationSpec, simulate_to
    from objcat.relational.dataset import BuildOptions, analyse_scene_file, parts_path

    spec = SimulationSpec(scenes=1, seed=5)
    pcd = simulate_to(0, spec, tmp_path)
    assert not parts_path(pcd).exists()
    before = pcd.read_bytes()
    assert simulate_to(0, spec, tmp_path, parts=True) == pcd
    assert pcd.read_bytes() == before  # rendered again, identically, for the part ids
    with np.load(parts_path(pcd)) as data:
        parts = data["parts"].reshape(-1)
    planes, facts, truth, _ = analyse_scene_file(str(pcd), 0, BuildOptions(planes="oracle"))
    assert planes and len(facts.get("plane")) == len(planes)
    for p in planes:
        assert len(np.unique(parts[p.indices])) == 1 and p.count >= 150
    keys = {int(parts[p.indices[0]]) for p in planes}
    assert len(keys) == len(planes)
    with pytest.raises(InputError, match="no simulator part ids"):
        parts_path(pcd).unlink()
        analyse_scene_file(str(pcd), 0, BuildOptions(planes="oracle"))
    with pytest.raises(InputError, match="planes"):
        BuildOptions(planes="perfect")
