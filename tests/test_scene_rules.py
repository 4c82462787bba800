"""Scene candidates classified by rules the ILP learner learned over planes.

End to end on real mOSD frames: a dataset built from a few learn scenes (boxes 0-3,
cylindric 33-36), rules learned for ``box`` and ``cylindric`` with the learner's Python
API, then ``objcat scene`` on held-out scenes (learn6: two boxes; learn38: four
cylindric objects, every one extracted and covered by a cylindric rule).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from objcat.cli import main
from objcat.geometry.plane import plane_from_points
from objcat.ilp import induce
from objcat.io import read_cloud
from objcat.io.datasets import object_ids
from objcat.relational.aleph import dataset_problem
from objcat.relational.dataset import BuildOptions, build_dataset
from objcat.scene.classify import RulesClassifier, candidate_planes, rule_quality
from objcat.scene.evaluate import overlaps
from objcat.scene.pipeline import ClassScores, combine

LEARN = (0, 1, 2, 3, 33, 34, 35, 36)


@pytest.fixture(scope="module")
def learned(tmp_path_factory, mosd_learn):
    """(dataset folder, [box rules, cylindric rules]) learned from eight mOSD scenes."""
    root = tmp_path_factory.mktemp("rules")
    dataset = root / "dataset"
    build_dataset([mosd_learn / f"learn{i}.pcd" for i in LEARN], dataset, BuildOptions())
    files = []
    for cls in ("box", "cylindric"):
        theory = induce(dataset_problem(dataset, cls))
        assert theory.rules
        theory.write(root / f"{cls}.pl")
        files.append(root / f"{cls}.pl")
    return dataset, files


def scene_json(capsys, path, *extra) -> dict:
    assert main(["scene", str(path), "--json", *map(str, extra)]) == 0
    return json.loads(capsys.readouterr().out)


# held-out scenes where every object is named by the rules learned from LEARN (the same
# theories ALEPH learns from these files: benchmarks/ilp_vs_aleph.py, docs/ilp.md)
@pytest.mark.parametrize("scene, truth", [(6, "box"), (39, "cylindric")])
def test_rules_name_the_extracted_mosd_objects(tmp_path, mosd_learn, learned, capsys, scene,
                                               truth):
    dataset, files = learned
    path = mosd_learn / f"learn{scene}.pcd"
    data = scene_json(capsys, path, "--rules", files[0], "--rules", files[1],
                      "--rules-dataset", dataset, "--tolerance", 0.04, "--out", tmp_path)
    ids = object_ids(read_cloud(path).labels).reshape(-1)
    iou, _ = overlaps(ids, [np.array(d["indices"]) for d in data["detections"]])
    objects = [oid for oid in np.unique(ids) if oid > 1]
    rules = {cls: f.read_text() for cls, f in zip(("box", "cylindric"), files, strict=True)}
    named = 0
    for oid in objects:
        k = int(np.argmax(iou[:, oid]))
        assert iou[k, oid] >= 0.5, f"object {oid} of learn{scene} not extracted"
        det = data["detections"][k]
        assert det["class"] == truth
        fired = det["explanation"]["rules"]["rule"]
        assert fired["class"] == truth and fired["clause"] in rules[truth]
        assert f"[Rule {fired['rule']}]" in rules[truth]
        assert det["score"] == pytest.approx((fired["pos"] + 1) / (fired["pos"] + fired["neg"]
                                                                    + 2))
        named += 1
    assert named == len(objects) >= 2
    assert (tmp_path / f"learn{scene}.png").is_file()


def test_rules_classifier_needs_the_planes_of_the_candidate(mosd_learn, learned):
    """A candidate holding none of a frame's planes is covered by no rule."""
    from objcat.segment.candidates import CandidateExtractor

    cloud = read_cloud(mosd_learn / "learn38.pcd")
    classifier = RulesClassifier(learned[1])
    candidate = CandidateExtractor(tolerance=0.04).extract(cloud).candidates[0]
    empty = type(candidate)(**{**candidate.__dict__, "indices": candidate.indices[:5]})
    verdict = classifier.classify(cloud, empty)
    assert verdict.scores == {"box": 0.0, "cylindric": 0.0}
    assert verdict.explanation["rule"] is None and verdict.explanation["planes"] == []
    assert classifier.classify(cloud, candidate).explanation["planes"]


def test_candidate_planes_by_majority():
    grid = np.stack(np.meshgrid(np.arange(10.0), np.arange(10.0)), -1).reshape(-1, 2)
    points = np.c_[grid, np.ones(len(grid))].astype(np.float32)
    a = plane_from_points(points, np.arange(0, 40), 0, 0)
    b = plane_from_points(points, np.arange(40, 100), 1, 0)
    assert candidate_planes([a, b], np.arange(0, 30)) == [0]        # 30 of 40
    assert candidate_planes([a, b], np.arange(20, 70)) == []        # 20/40, 30/60: no
    assert candidate_planes([a, b], np.arange(20, 100)) == [1]
    assert candidate_planes([], np.arange(5)) == []


def test_rule_quality_and_combined_scores():
    from objcat.ilp.theory import Rule

    assert rule_quality(Rule("box", (), 6, 0)) == pytest.approx(7 / 8)
    assert rule_quality(Rule("box", ())) == 0.5
    shape = ClassScores({"mug": 0.5, "bowl": 0.3, "box": 0.2})
    rules = ClassScores({"box": 0.9, "cylindric": 0.0})
    label, score, scores = combine([("shape", shape), ("rules", rules)])
    assert label == "box" and score == pytest.approx(0.55)
    mapping = {"mug": "cylindric", "bowl": "cylindric", "box": "box"}
    label, score, scores = combine([("shape", shape), ("rules", rules)], None, mapping)
    assert scores == pytest.approx({"box": 0.55, "cylindric": 0.4})
    label, _, scores = combine([("shape", shape), ("rules", rules)], {"rules": 0.0}, mapping)
    assert label == "cylindric" and scores["cylindric"] == pytest.approx(0.8)


def test_bad_rules_files_exit_2(tmp_path, mosd_learn, learned, capsys):
    frame = mosd_learn / "learn38.pcd"
    cases = {
        "missing.pl": None,
        "syntax.pl": "box(A) :- member(B, A), angle(B,.\n",
        "unknown.pl": "box(A) :- member(B, A), colour(B, red).\n",
        "arity.pl": "box(A, B) :- member(B, A).\n",
        "empty.pl": "% nothing here\n",
    }
    for name, text in cases.items():
        path = tmp_path / name
        if text is not None:
            path.write_text(text)
        assert main(["scene", str(frame), "--rules", str(path), "--out",
                     str(tmp_path / "o")]) == 2, name
        err = capsys.readouterr().err
        assert name in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert main(["scene", str(frame), "--rules", str(learned[1][0]), "--rules",
                 str(learned[1][0])]) == 2
    assert "second theory" in capsys.readouterr().err
    assert main(["scene", str(frame), "--rules-dataset", str(learned[0])]) == 2
    assert "--rules" in capsys.readouterr().err
    assert main(["scene", str(frame), "--class-map", str(tmp_path / "syntax.pl"),
                 "--rules", str(learned[1][0])]) == 2
    assert "syntax.pl" in capsys.readouterr().err


def test_mosd_theories_are_alephs(learned):
    """ALEPH (SWI-Prolog 9.0.4, the aleph pack's ``induce/1``, ``benchmarks/ilp_vs_aleph.py``
    on ``objcat dataset export`` of these eight scenes) learns exactly these clauses, up to
    variable names and ``dr_xz(C, B, is_covered)`` for ``dr_xz(B, C, covers)``. Its default
    search (``bf``: shorter clauses first) matters: scored first (``heuristic``), the
    cylindric clause is a longer one."""
    dataset, files = learned
    clauses = {cls: [ln for ln in f.read_text().splitlines() if ln and not ln.startswith("%")]
               for cls, f in zip(("box", "cylindric"), files, strict=True)}
    assert clauses["box"] == [
        "box(A) :- member(B,A), member(C,A), normal_spherical_theta(C,'-90+-15'), "
        "dr_xz(B,C,covers).",
        "box(A) :- member(B,A), ratio_xy(B,'-3.5+-0.25'), ch_ratio(B,'4.5+-0.25')."]
    assert clauses["cylindric"] == [
        "cylindric(A) :- member(B,A), member(C,A), angle(B,C,'30+-15'), dr_xy(B,C,connected)."]
    scored_first = induce(dataset_problem(dataset, "cylindric", search="heuristic"))
    assert [r.clause for r in scored_first.rules] != clauses["cylindric"]


def test_a_theorys_ground_facts_never_name_a_new_scans_planes(tmp_path, mosd_learn):
    """A theory keeps the single positives no clause generalised as ground facts of a
    training scene's planes (``box([pl00_1,pl00_3]).``); a new scan's planes get ids of
    their own (``plscan_<k>``), so those facts cannot fire on it."""
    from objcat.segment.candidates import CandidateExtractor

    rules = tmp_path / "box.pl"
    rules.write_text("box([pl00_1,pl00_3]).\nbox([pl00_2,pl00_4,pl00_5]).\n")
    cloud = read_cloud(mosd_learn / "learn6.pcd")
    classifier = RulesClassifier(rules)
    candidates = CandidateExtractor(tolerance=0.04).extract(cloud).candidates
    verdicts = [classifier.classify(cloud, c) for c in candidates]
    assert len(verdicts) == 2
    for verdict in verdicts:
        assert verdict.scores == {"box": 0.0}
        assert all(p.startswith("plscan_") for p in verdict.explanation["planes"])
