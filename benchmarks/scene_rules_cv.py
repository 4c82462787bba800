"""Rule-based box vs cylindric classification of extracted mOSD objects, scene-grouped
cross-validation: rules are learned (``objcat dataset build`` + ``objcat learn``'s
Python API, the relational stage's default settings) on the scenes of all folds but one
and applied by ``objcat scene --rules`` to the candidates of the held-out scenes.

Scenes: the mOSD learn scenes whose objects have a class (boxes and stacked: box,
cylindric: cylindric); fold of a scene = its position in its class's list modulo
``--folds``, so every fold holds both classes. An extracted object (IoU >= 0.5) counts
as correct when its rule-based class is its ground-truth class (no covering rule:
``unknown``, wrong). With ``--planes`` the same rules also name ``objcat detect``'s
plane-set candidates (the table taken as the floor). With ``--db`` the same candidates
are also classified by the model database alone and by both (the database's classes
mapped to mOSD's, scores averaged). With ``--truth`` the same rules also name the
held-out scenes' ground-truth plane sets (each object's planes, the dataset builder's
examples): the rule side alone, to decompose the loss.

    .venv/bin/python benchmarks/scene_rules_cv.py [--folds 4] [--db out/bench/mosd.db] [--planes]
                                                  [--truth]

Prints one JSON line per fold and classifier, and the totals.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from objcat import runtime  # noqa: E402

runtime.configure()  # numba's threads and layer, before a stage imports numba

from objcat.ilp import induce  # noqa: E402
from objcat.io import read_cloud  # noqa: E402
from objcat.io.datasets import object_class, parse_scene_name  # noqa: E402
from objcat.relational.aleph import dataset_problem  # noqa: E402
from objcat.relational.dataset import BuildOptions, build_dataset  # noqa: E402
from objcat.relational.truth import scene_truth  # noqa: E402
from objcat.scene.classify import DatabaseClassifier, RulesClassifier  # noqa: E402
from objcat.scene.detect import PlaneSetDetector  # noqa: E402
from objcat.scene.detect_eval import match_frame  # noqa: E402
from objcat.scene.evaluate import MOSD_CLASS_MAP, evaluate_frame, ground_truth  # noqa: E402
from objcat.scene.pipeline import ScenePipeline  # noqa: E402
from objcat.segment.candidates import CandidateExtractor  # noqa: E402

DATA = Path(os.environ.get("OBJCAT_DATA", Path(__file__).resolve().parents[2] / "shared"
                           / "data"))
CLASSES = ("box", "cylindric")


def folds_of(mosd: Path, folds: int) -> dict[Path, int]:
    by_class: dict[str, list[Path]] = {c: [] for c in CLASSES}
    for path in sorted(mosd.glob("learn*.pcd"), key=lambda p: int(p.stem[5:])):
        cls = object_class(*parse_scene_name(path))
        if cls in by_class:
            by_class[cls].append(path)
    return {p: k % folds for paths in by_class.values() for k, p in enumerate(paths)}


def learn(files: list[Path], work: Path) -> list[Path]:
    build_dataset(files, work / "dataset", BuildOptions())
    rules = []
    for cls in CLASSES:
        theory = induce(dataset_problem(work / "dataset", cls))
        theory.write(work / f"{cls}.pl")
        rules.append(work / f"{cls}.pl")
    return rules


def score(pipeline: ScenePipeline, files: list[Path]) -> dict[str, list[int]]:
    """Per ground-truth class: [extracted, correct]."""
    counts = {c: [0, 0] for c in CLASSES}
    for path in files:
        cloud = read_cloud(path)
        truth = ground_truth(cloud, path)
        frame = evaluate_frame(pipeline.run(cloud), truth, path.stem)
        for _, cls, _, _, hit in frame.objects:
            if hit >= 0 and cls in counts:
                counts[cls][0] += 1
                counts[cls][1] += frame.detections[hit][0] == cls
    return counts


def score_planes(detector: PlaneSetDetector, files: list[Path]) -> dict[str, list[int]]:
    """The same counts for ``objcat detect``'s plane-set candidates (the table removed as
    the floor: the largest plane facing the camera's up)."""
    counts = {c: [0, 0] for c in CLASSES}
    for path in files:
        cloud = read_cloud(path)
        result = detector.detect(cloud)
        frame = match_frame([(d.cls, d.indices) for d in result.detections],
                            scene_truth(cloud, path), CLASSES, min_points=0)
        for _, cls, _, hit, _ in frame.objects:
            if hit >= 0:
                counts[cls][0] += 1
                counts[cls][1] += frame.detections[hit][0] == cls
    return counts


def score_truth(rules: RulesClassifier, files: list[Path], work: Path) -> dict[str, list[int]]:
    """The same counts for the ground-truth plane sets of ``files`` (every one counts as
    extracted): the rules' own loss, whatever the candidates."""
    from objcat.relational.dataset import load_dataset
    from objcat.scene.rule_scores import knowledge_base, score_candidates

    build_dataset(files, work / "truth", BuildOptions())
    dataset, facts = load_dataset(work / "truth")
    examples = [e for e in dataset.examples if e.cls in CLASSES and e.source != "subset"]
    kb = knowledge_base(facts, rules.theories)
    verdicts = score_candidates(kb, rules.theories, [dataset.plane_ids(e) for e in examples])
    counts = {c: [0, 0] for c in CLASSES}
    for example, verdict in zip(examples, verdicts, strict=True):
        counts[example.cls][0] += 1
        counts[example.cls][1] += verdict.cls == example.cls
    return counts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mosd", type=Path, default=DATA / "mosd" / "learn")
    parser.add_argument("--folds", type=int, default=4)
    parser.add_argument("--tolerance", type=float, default=0.04)
    parser.add_argument("--db", type=Path, help="also score the model database alone and "
                        "combined with the rules (benchmarks/scene_eval.py builds one)")
    parser.add_argument("--planes", action="store_true", help="also score the rules on "
                        "plane-set candidates (objcat detect)")
    parser.add_argument("--truth", action="store_true", help="also score the rules on the "
                        "held-out scenes' ground-truth plane sets")
    args = parser.parse_args()
    fold = folds_of(args.mosd, args.folds)
    extractor = CandidateExtractor(tolerance=args.tolerance)
    database = DatabaseClassifier(args.db) if args.db else None
    totals: dict[str, dict[str, list[int]]] = {}
    for k in range(args.folds):
        train = [p for p, f in fold.items() if f != k]
        test = [p for p, f in fold.items() if f == k]
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            rules = RulesClassifier(learn(train, Path(tmp)))
            seconds = time.perf_counter() - start
            setups = {"rules": ScenePipeline(extractor, [rules])}
            if database is not None:
                setups["shape"] = ScenePipeline(extractor, [database])
                setups["both"] = ScenePipeline(extractor, [database, rules],
                                               class_map=MOSD_CLASS_MAP)
            if args.planes:
                setups["planes"] = PlaneSetDetector(rules)
            if args.truth:
                setups["truth"] = rules
            for name, pipeline in setups.items():
                counts = (score_planes(pipeline, test) if name == "planes"
                          else score_truth(pipeline, test, Path(tmp)) if name == "truth"
                          else score(pipeline, test))
                for cls, (n, ok) in counts.items():
                    total = totals.setdefault(name, {}).setdefault(cls, [0, 0])
                    total[0] += n
                    total[1] += ok
                print(json.dumps({"benchmark": "scene_rules_cv", "fold": k,
                                  "classifier": name, "train_scenes": len(train),
                                  "test_scenes": len(test), "learn_seconds": round(seconds, 1),
                                  **{f"{c}_correct": f"{ok}/{n}"
                                     for c, (n, ok) in counts.items()}}), flush=True)
    for name, counts in totals.items():
        n = sum(v[0] for v in counts.values())
        ok = sum(v[1] for v in counts.values())
        print(json.dumps({"benchmark": "scene_rules_cv", "classifier": name, "folds": args.folds,
                          **{f"{c}_accuracy": round(v[1] / max(v[0], 1), 3)
                             for c, v in counts.items()},
                          **{f"{c}_extracted": v[0] for c, v in counts.items()},
                          "accuracy": round(ok / max(n, 1), 3)}))


if __name__ == "__main__":
    main()
