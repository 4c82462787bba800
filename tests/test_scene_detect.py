"""Plane-set detection with learned rules (``objcat detect``): candidates from the plane
adjacency graph, rule scores, overlap resolution, evaluation and bad input.

The frames are rendered by the simulator from objects placed by hand (a four-step
staircase and a box in front of the robot, on a floor), so the tests do not depend on
how the arena generator draws its scenes.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from objcat.cli import main
from objcat.cloud import Cloud
from objcat.console import to_json
from objcat.io.atomic import atomic_write_text
from objcat.io.pcd import write_pcd
from objcat.relational.dataset import plane_owners
from objcat.relational.describe import describe
from objcat.relational.plane_sets import find_floor, plane_set_candidates, up_in_sensor
from objcat.relational.truth import scene_truth
from objcat.scene.rule_scores import knowledge_base, resolve_overlaps, score_candidates
from objcat.segment import KINECT_FAR_PARAMS, segment_planes

STAIRS = """% objcat theory for staircase/1
% [Rule 1] [Pos cover = 40 Neg cover = 2]
staircase(A) :- member(B,A), member(C,A), angle(B,C,'0+-15'), n_of_parts(A,N), N >= 3.
% [Rule 2] [Pos cover = 3 Neg cover = 1]
staircase(A) :- member(B,A), member(C,A), angle(B,C,'90+-15').
"""
BOX = """% objcat theory for box/1
% [Rule 1] [Pos cover = 9 Neg cover = 1]
box(A) :- member(B,A), member(C,A), angle(B,C,'90+-15'), n_of_parts(A,N), N =< 3.
"""


def render_frame(folder, name="scene_0000"):
    """A staircase (4 steps) and a box 2-2.5 m ahead on a floor; writes PCD + sidecar."""
    from objcat.scenes.arena import floor_mesh, stair_profile
    from objcat.scenes.generate import (
        Placed,
        Scene,
        _pose,
        camera_pose,
        render_scene,
        scene_record,
    )
    from objcat.scenes.registry import SceneObject
    from objcat.scenes.shapes import box, prism
    from objcat.sensors.presets import get_sensor

    profile, names = stair_profile(4, 0.18, 0.3)
    stairs = SceneObject("staircase", prism(profile, -0.45, 0.45, names,
                                            ("side_right", "side_left"), "xzy"),
                         np.array([1.2, 0.9, 0.72]))
    crate = SceneObject("box", box((0, 0, 0), (0.5, 0.5, 0.5), {f: f for f in (
        "front", "back", "left", "right", "top", "bottom")}), np.array([0.5, 0.5, 0.5]))
    objects = (Placed(stairs, _pose(2.0, 0.7, 0.0, 0.0)),
               Placed(crate, _pose(2.2, -1.0, 0.0, np.radians(30))))
    scene = Scene("arena", objects, floor_mesh(12, 12), camera_pose(0.6, 12.0),
                  {"height": 0.6, "tilt_deg": 12.0})
    sensor = get_sensor("kinect")
    rendering = render_scene(scene, sensor, seed=3)
    record = scene_record(scene, rendering, sensor, 0, 0, True)
    stem = folder / name
    write_pcd(rendering.cloud.with_(normals=None), stem.with_suffix(".pcd"))
    atomic_write_text(stem.with_suffix(".json"), to_json(record, indent=1) + "\n")
    return stem.with_suffix(".pcd"), rendering.cloud, np.asarray(record["camera"]["pose"])


@pytest.fixture(scope="module")
def frame(tmp_path_factory):
    folder = tmp_path_factory.mktemp("detect")
    path, cloud, pose = render_frame(folder)
    planes = segment_planes(cloud, KINECT_FAR_PARAMS).planes
    return folder, path, cloud, pose, planes, scene_truth(cloud, path)


def far_dataset(folder):
    """A rules dataset folder that records the arena segmentation (KINECT_FAR_PARAMS)."""
    from dataclasses import asdict

    from objcat.relational.examples import ExampleSet, save_examples

    folder.mkdir(exist_ok=True)
    save_examples(ExampleSet(segmentation=asdict(KINECT_FAR_PARAMS)), folder / "examples.json")
    return ["--rules-dataset", str(folder)]


def _iou(planes, members, ids, oid):
    idx = np.concatenate([planes[k].indices for k in members])
    inter = np.sum(ids[idx] == oid)
    return inter / (len(idx) + np.sum(ids == oid) - inter)


def test_floor_is_the_largest_upward_plane(frame):
    _, _, _, pose, planes, truth = frame
    up = up_in_sensor(pose)
    assert up @ np.array([0.0, -1.0, 0.0]) > np.cos(np.radians(20))  # camera tilted 12 deg
    floor = find_floor(planes, up)
    owners = plane_owners(planes, truth.object_ids)
    assert floor and all(owners.get(planes[k].index) == 1 for k in floor)
    # nothing else of the floor is left for the candidates (the floor is object 1)
    rest = [p for k, p in enumerate(planes) if k not in floor]
    assert all(owners.get(p.index) != 1 for p in rest)
    assert find_floor(planes, -up) == []  # seen from below there is no floor


def test_candidates_hold_each_object_as_one_plane_set(frame):
    _, _, _, pose, planes, truth = frame
    candidates, floor = plane_set_candidates(planes, up_in_sensor(pose))
    ids = truth.object_ids
    for oid, cls in ((2, "staircase"), (3, "box")):
        assert truth.classes[oid] == cls
        best = max(_iou(planes, c.members, ids, oid) for c in candidates)
        assert best >= 0.5, f"no candidate for the {cls}"
    runs = [c for c in candidates if c.kind == "run"]
    assert runs and max(_iou(planes, r.members, ids, 2) for r in runs) >= 0.5
    assert all(not set(c.members) & set(floor) for c in candidates)
    assert len({c.members for c in candidates}) == len(candidates)  # no duplicates


def test_scores_are_the_laplace_precision_of_the_best_covering_rule(frame, tmp_path):
    from objcat.ilp.theory import read_theory

    _, _, _, pose, planes, _ = frame
    (tmp_path / "s.pl").write_text(STAIRS)
    theories = {"staircase": read_theory(tmp_path / "s.pl")[0]}
    kb = knowledge_base(describe(planes), theories)
    candidates, _ = plane_set_candidates(planes, up_in_sensor(pose))
    ids = [[planes[k].id for k in c.members] for c in candidates]
    verdicts = score_candidates(kb, theories, ids)
    rule1, rule2 = 41 / 44, 4 / 6
    for verdict, members in zip(verdicts, ids, strict=True):
        covered1 = theories["staircase"].decision(kb, [_atom("staircase", members)])[0]
        if verdict.rules:
            assert verdict.score == pytest.approx(rule1 if verdict.rules["staircase"] == 1
                                                  else rule2)
            assert covered1 in (1, 2)
        else:
            assert verdict.score == 0.0 and verdict.cls is None
    assert any(v.score == pytest.approx(rule1) for v in verdicts)


def _atom(cls, ids):
    from objcat.prolog import Struct, make_list

    return Struct(cls, (make_list(ids),))


@pytest.mark.skipif(not __import__("shutil").which("swipl"), reason="needs swipl")
def test_coverage_agrees_with_swi_prolog(frame, tmp_path):
    from ilp_swi import rules_program, run

    from objcat.ilp.theory import read_theory
    from objcat.prolog import Struct

    _, _, _, pose, planes, _ = frame
    (tmp_path / "b.pl").write_text(BOX)
    theory = read_theory(tmp_path / "b.pl")[0]
    facts = describe(planes)
    kb = knowledge_base(facts, {"box": theory})
    candidates, _ = plane_set_candidates(planes, up_in_sensor(pose))
    ids = [[planes[k].id for k in c.members] for c in candidates]
    ours = {i for i, v in enumerate(score_candidates(kb, {"box": theory}, ids)) if v.rules}
    terms = [Struct(f.pred, f.args) for f in facts]
    rule = theory.rules[0]
    swi = run(rules_program(terms, [(rule.head, rule.body)],
                            [_atom("box", m) for m in ids]), tmp_path)[0]
    assert ours == set(swi) and 0 < len(ours) < len(ids)


def test_overlaps_keep_each_plane_in_one_detection():
    members = [(0, 1, 2), (2, 3), (3,), (4,), (0,)]
    scores = [0.9, 0.95, 0.6, 0.4, 0.99]
    kept = resolve_overlaps(members, scores, min_score=0.5)
    assert kept == [4, 1]  # (0,) first; (2, 3) next; (0, 1, 2) and (3,) overlap; 0.4 too low
    used = [p for k in kept for p in members[k]]
    assert len(used) == len(set(used))
    assert resolve_overlaps([(0, 1), (1,)], [0.8, 0.8]) == [0]  # tie: more planes first


def test_detect_command_names_the_staircase_and_evaluates(frame, tmp_path, capsys):
    folder, path, *_ = frame
    (tmp_path / "staircase.pl").write_text(STAIRS)
    (tmp_path / "box.pl").write_text(BOX)
    out = tmp_path / "out"
    rules = ["--rules", str(tmp_path / "staircase.pl"), "--rules", str(tmp_path / "box.pl"),
             *far_dataset(tmp_path / "dataset")]
    assert main(["detect", str(path), *rules, "--out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    stairs = [d for d in data["detections"] if d["class"] == "staircase"]
    assert stairs and stairs[0]["rule"]["rule"] == 1
    assert stairs[0]["score"] == pytest.approx(41 / 44)
    assert stairs[0]["rule"]["clause"].startswith("staircase(A) :- member(B,A)")
    assert set(data["detections"][0]) >= {"class", "score", "bbox", "indices", "planes",
                                          "rule"}
    assert (out / "scene_0000.png").is_file() and (out / "scene_0000.json").is_file()
    assert main(["detect", str(folder), *rules, "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    rows = {r["class"]: r for r in summary["classes"]}
    assert rows["staircase"]["objects"] == 1 and rows["staircase"]["recall"] == 1.0
    assert rows["box"]["objects"] == 1
    assert (out / "confusion.png").is_file()
    assert summary["confusion"]["rows"][-1] == "none"


def test_oracles_decompose_the_loss(frame, tmp_path, capsys):
    folder, *_ = frame
    (tmp_path / "staircase.pl").write_text(STAIRS)
    (tmp_path / "box.pl").write_text(BOX)
    rules = ["--rules", str(tmp_path / "staircase.pl"), "--rules", str(tmp_path / "box.pl"),
             *far_dataset(tmp_path / "dataset")]
    assert main(["detect", str(folder), *rules, "--out", str(tmp_path), "--oracle", "rules",
                 "--json", "--no-pictures"]) == 0
    perfect = {r["class"]: r for r in json.loads(capsys.readouterr().out)["classes"]}
    assert perfect["all"]["recall"] == 1.0 and perfect["all"]["precision"] == 1.0
    assert main(["detect", str(folder), *rules, "--out", str(tmp_path), "--oracle",
                 "candidates", "--json", "--no-pictures"]) == 0
    given = {r["class"]: r for r in json.loads(capsys.readouterr().out)["classes"]}
    assert given["staircase"]["recall"] == 1.0


def test_rules_with_a_syntax_error_name_file_line_and_column(frame, tmp_path, capsys):
    _, path, *_ = frame
    bad = tmp_path / "bad.pl"
    bad.write_text("% objcat theory for box/1\nbox(A) :- member(B,A) angle(B,C,'90+-15').\n")
    assert main(["detect", str(path), "--rules", str(bad), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:2:" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_a_theory_over_unknown_predicates_is_one_clear_error(frame, tmp_path, capsys):
    _, path, *_ = frame
    bad = tmp_path / "colour.pl"
    bad.write_text("box(A) :- member(B,A), colour(B,red).\n")
    assert main(["detect", str(path), "--rules", str(bad), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "colour(B,red)" in err and "not a predicate of the relational description" in err
    assert len(err.strip().splitlines()) == 1


def test_a_scan_without_planes_gives_no_detections(tmp_path, capsys):
    from objcat.camera import Intrinsics

    k = Intrinsics(64, 48, 52.5, 52.5, 31.5, 23.5)
    depth = np.full((48, 64), np.nan)
    depth[::7, ::9] = np.random.default_rng(0).uniform(1, 3, depth[::7, ::9].shape)
    path = tmp_path / "sparse.pcd"
    write_pcd(Cloud(points=k.backproject(depth), intrinsics=k), path)
    (tmp_path / "box.pl").write_text(BOX)
    assert main(["detect", str(path), "--rules", str(tmp_path / "box.pl"), "--out",
                 str(tmp_path / "out"), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["planes"] == 0 and data["detections"] == []


def test_evaluation_counts_matches_support_and_unlearned_objects():
    """One-to-one matches at IoU >= 0.5; a detection of the floor is ignored, one of an
    unlearned class (clutter) is a false positive; small objects are not in view."""
    from objcat.relational.truth import GroundTruth
    from objcat.scene.detect_eval import class_table, confusion, match_frame

    ids = np.zeros(100, dtype=np.int64)
    ids[:40] = 1  # floor (support)
    ids[40:60] = 2  # a wall
    ids[60:75] = 3  # a box
    ids[75:90] = 4  # clutter
    ids[90:93] = 5  # a box with 3 visible points: not in view
    truth = GroundTruth(ids, {1: "floor", 2: "wall", 3: "box", 4: "clutter", 5: "box"},
                        frozenset({1}))
    detections = [("wall", np.arange(40, 58)),     # wall, IoU 0.9: right
                  ("wall", np.arange(60, 75)),     # the box named wall: wrong
                  ("box", np.arange(0, 40)),       # the floor: ignored
                  ("box", np.arange(75, 90)),      # clutter: false positive
                  ("box", np.arange(93, 100))]     # nothing
    match = match_frame(detections, truth, ["wall", "box"], min_points=10)
    assert [o[:2] for o in match.objects] == [(2, "wall"), (3, "box")]
    assert [d[:2] for d in match.detections] == [("wall", "wall"), ("wall", "box"),
                                                 ("box", None), ("box", "none"),
                                                 ("box", "none")]
    rows = {r["class"]: r for r in class_table([match], ["wall", "box"])}
    assert (rows["wall"]["recall"], rows["wall"]["precision"]) == (1.0, 0.5)
    assert (rows["box"]["recall"], rows["box"]["detections"], rows["box"]["correct"]) == (
        0.0, 2, 0)
    names, columns, counts = confusion([match], ["wall", "box"])
    assert names == ["wall", "box", "none"] and columns == ["wall", "box", "missed"]
    assert counts.tolist() == [[1, 0, 0], [1, 0, 0], [0, 2, 0]]


def test_candidates_become_examples_labelled_by_their_overlap(frame):
    from objcat.relational.candidate_examples import NEGATIVE, candidate_examples, label_candidates

    _, _, _, pose, planes, truth = frame
    candidates, _ = plane_set_candidates(planes, up_in_sensor(pose))
    labels = label_candidates(planes, candidates, truth)
    ids = truth.object_ids
    for cand, label in zip(candidates, labels, strict=True):
        ious = {oid: _iou(planes, cand.members, ids, oid) for oid in (2, 3)}
        expected = [truth.classes[o] for o, v in ious.items() if v >= 0.5] or [NEGATIVE]
        assert label == expected[0]
    assert {"staircase", "box", NEGATIVE} <= set(labels)
    examples = candidate_examples("s", planes, truth, pose, 0.05)
    assert len(examples) == len(candidates)  # the floor is no candidate: none dropped
    assert [e.planes for e in examples] == [
        tuple(sorted(planes[k].index for k in c.members)) for c in candidates]
    assert {e.source for e in examples} == {"candidate"}
    renamed = label_candidates(planes, candidates, truth, {"box": "crate"}, ("staircase",))
    assert "crate" in renamed and "staircase" not in renamed  # skipped class: negative


def test_dataset_build_from_candidates_trains_as_detect_tests(frame, tmp_path, capsys):
    from objcat.relational.aleph import split_one_vs_rest
    from objcat.relational.candidate_examples import NEGATIVE
    from objcat.relational.dataset import load_dataset

    folder, *_ = frame
    out = tmp_path / "ds"
    assert main(["dataset", "build", str(folder), "--out", str(out), "--examples",
                 "candidates", "--json"]) == 0
    capsys.readouterr()
    dataset, facts = load_dataset(out)
    assert {e.source for e in dataset.examples} == {"candidate"}
    assert {"staircase", "box", NEGATIVE} <= set(dataset.classes)
    pos, neg = split_one_vs_rest(dataset, "staircase")
    assert pos and any(e.cls == NEGATIVE for e in neg)  # non-objects are negatives
    both = tmp_path / "both"
    assert main(["dataset", "build", str(folder), "--out", str(both), "--examples",
                 "both", "--json"]) == 0
    merged, _ = load_dataset(both)
    sets = [(e.scene, e.planes) for e in merged.examples if e.source != "subset"]
    assert len(sets) == len(set(sets))  # a ground-truth set is not a candidate again
    assert {e.source for e in merged.examples} >= {"ground_truth", "candidate"}


def test_detector_describes_planes_with_the_clouds_pose(frame):
    from objcat.io import read_cloud
    from objcat.scene.detect import description_pose

    _, path, *_ = frame
    cloud = read_cloud(path)
    assert not np.allclose(cloud.pose, np.eye(4))  # the simulator writes the viewpoint
    assert description_pose(cloud, None) is cloud.pose
    other = np.eye(4)
    assert description_pose(cloud.with_(pose=np.eye(4)), other) is other


def _patch(normal, height, n, index):
    """A square plane patch of n x n points, centre at ``height`` along z, normal tilted."""
    from objcat.geometry.plane import plane_from_points

    u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    a = np.cross(normal, [1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(normal, a)
    pts = (u.reshape(-1, 1) - 0.5) * a + (v.reshape(-1, 1) - 0.5) * b + [0, 0, height]
    return plane_from_points(pts, np.arange(n * n) + 10000 * index, index, 0)


def test_the_floor_is_the_lowest_large_upward_plane_not_a_ramps_slope():
    up = np.array([0.0, 0.0, 1.0])
    slope = [0.0, np.sin(np.radians(15)), np.cos(np.radians(15))]
    # the sensor at the origin, 1 m above the floor (normals face it)
    ramp, floor, tread = _patch(slope, -0.8, 40, 0), _patch(up, -1.0, 25, 1), \
        _patch(up, -0.6, 30, 2)
    assert find_floor([ramp, floor, tread], up) == [1]  # 625 points, 39 % of the ramp's
    small = _patch(up, -1.0, 15, 1)  # 225 points, 14 %: a sliver of floor is no floor
    assert find_floor([ramp, small, tread], up) == [0]
