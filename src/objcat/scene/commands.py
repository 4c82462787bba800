"""``objcat scene``: support planes, object candidates and their classes, per frame.

On one file it writes ``<stem>.json`` (the per-frame detections) and ``<stem>.png`` (the
annotated picture) into ``--out`` and prints a table (or the JSON with ``--json``). On a
folder it does that for every cloud in it, and where the frames carry ground truth (mOSD
labels and file names, or a simulator's JSON sidecar) it scores the extraction and the
classes and plots precision-recall curves per class (``pr_curves.png``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from objcat.console import print_json, print_table, progress, to_json
from objcat.errors import InputError, seed_argument
from objcat.io import read_cloud
from objcat.io.atomic import atomic_write_text, check_output
from objcat.io.files import read_json
from objcat.scene.evaluate import (
    MOSD_CLASS_MAP,
    classification_table,
    evaluate_frame,
    extraction_table,
    ground_truth,
    plot_pr_curves,
    pr_curves,
)
from objcat.scene.pipeline import CandidateClassifier, ScenePipeline, SceneResult
from objcat.scene.render import render_scene, save_png
from objcat.segment.candidates import CandidateExtractor
from objcat.segment.support import RobotGeometry

CLOUD_SUFFIXES = (".pcd", ".npz", ".ply")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "scene", help="find support planes and classify the objects standing on them",
        description="Box-filter a frame, find its support planes (RANSAC), cluster the "
                    "points above them into object candidates and classify each with a "
                    "model database and/or rules learned over its planes. A folder is "
                    "processed frame by frame and scored against its ground truth when "
                    "the frames have some.")
    p.add_argument("path", type=Path, help="a cloud file, or a folder of them")
    p.add_argument("--db", type=Path, help="model database (objcat models build)")
    p.add_argument("--rules", type=Path, action="append", metavar="RULES.pl",
                   help="rules learned by objcat learn, one theory per class "
                        "(repeatable); classifies each candidate's planes")
    p.add_argument("--rules-dataset", type=Path, metavar="DATASET",
                   help="the dataset the rules were learned from: its segmentation and "
                        "description parameters (default: dataset build's defaults)")
    p.add_argument("--class-map", metavar="FILE.json|mosd",
                   help="rename classes before the classifiers' scores are combined, e.g. "
                        "database classes to the rules' (JSON object; 'mosd': "
                        "box, cereal_box -> box, the rest -> cylindric)")
    p.add_argument("--robot", type=Path,
                   help="robot description JSON: camera_height, tilt, wheel_contacts")
    p.add_argument("--out", type=Path, default=Path("out/scene"), help="output folder")
    p.add_argument("--tolerance", type=float, default=0.05,
                   help="clustering distance in metres (default 0.05)")
    p.add_argument("--min-height", type=float, default=0.01,
                   help="points lower than this above a support belong to it (m)")
    p.add_argument("--k", type=int, default=5, help="kNN neighbours (default 5)")
    p.add_argument("--no-size-prior", action="store_true", help="kNN without the size prior")
    p.add_argument("--seed", type=seed_argument, default=0, help="RANSAC seed")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")
    p.set_defaults(func=run_scene)


def build_pipeline(args: argparse.Namespace) -> ScenePipeline:
    extractor = CandidateExtractor(tolerance=args.tolerance, min_height=args.min_height,
                                   seed=args.seed)
    classifiers: list[CandidateClassifier] = []
    if args.db is not None:
        from objcat.scene.classify import DatabaseClassifier

        classifiers.append(DatabaseClassifier(args.db, k=args.k,
                                              size_prior=not args.no_size_prior))
    if args.rules:
        from objcat.scene.classify import RulesClassifier

        classifiers.append(RulesClassifier.from_dataset(args.rules, args.rules_dataset)
                           if args.rules_dataset else RulesClassifier(args.rules))
    elif args.rules_dataset:
        raise InputError(args.rules_dataset, "--rules-dataset needs --rules")
    return ScenePipeline(extractor, classifiers, class_map=class_map(args.class_map))


def class_map(spec: str | None) -> dict[str, str] | None:
    """``--class-map``: None, ``mosd``, or a JSON file of class -> class."""
    if spec is None:
        return None
    if spec == "mosd":
        return dict(MOSD_CLASS_MAP)
    path = Path(spec)
    data = read_json(path)
    if not isinstance(data, dict) or not all(isinstance(v, str) for v in data.values()):
        raise InputError(path, "must be a JSON object of class names to class names")
    return data


def frame_robot(path: Path, robot: RobotGeometry | None) -> RobotGeometry | None:
    """The given robot, else the one a simulator's sidecar describes, else None."""
    if robot is not None:
        return robot
    sidecar = path.with_suffix(".json")
    if not sidecar.is_file():
        return None
    try:
        pose = json.loads(sidecar.read_text())["camera"]["pose"]
        return RobotGeometry.from_pose(np.asarray(pose, dtype=float))
    except (json.JSONDecodeError, KeyError, TypeError, ValueError):
        return None


def process(pipeline: ScenePipeline, path: Path, out: Path,
            robot: RobotGeometry | None) -> tuple[SceneResult, object]:
    """Run one frame and write its JSON and picture; returns (result, cloud)."""
    cloud = read_cloud(path)
    result = pipeline.run(cloud, frame_robot(path, robot), scene=path.stem)
    atomic_write_text(out / f"{path.stem}.json", to_json(result.to_dict()) + "\n")
    if cloud.is_organized or cloud.intrinsics is not None:
        save_png(render_scene(cloud, result), out / f"{path.stem}.png")
    return result, cloud


def detection_rows(result: SceneResult) -> list[tuple]:
    return [(i, d.label, round(d.score, 3), len(d.candidate.indices),
             " x ".join(f"{s:.2f}" for s in d.candidate.box.size), d.candidate.support,
             reason(d.explanation)) for i, d in enumerate(result.detections)]


def reason(explanation: dict) -> str:
    """The table's short why: the rule that fired, else the nearest model view."""
    fired = (explanation.get("rules") or {}).get("rule")
    if fired:
        return f"{fired['class']} rule {fired['rule']}"
    neighbours = (explanation.get("shape") or {}).get("neighbours")
    if neighbours:
        return f"nearest view: {neighbours[0].get('class')}"
    return "-"


def run_scene(args: argparse.Namespace) -> int:
    robot = RobotGeometry.from_json_file(args.robot) if args.robot else None
    if not args.path.exists():
        raise InputError(args.path, "no such file or folder")
    check_output(args.out, folder=True)
    pipeline = build_pipeline(args)
    if args.path.is_file():
        result, _ = process(pipeline, args.path, args.out, robot)
        if args.json:
            print_json(result.to_dict())
        else:
            print_table(detection_rows(result),
                        ["#", "class", "score", "points", "size (m)", "support", "why"])
            print(f"support planes: {len(result.supports)}; "
                  f"{result.timings_ms['total']:.0f} ms; wrote {args.out / args.path.stem}"
                  ".json and .png")
        return 0
    files = sorted(p for p in args.path.iterdir() if p.suffix.lower() in CLOUD_SUFFIXES)
    if not files:
        raise InputError(args.path, "folder holds no cloud files (.pcd, .npz, .ply)")
    frames, times, detections = [], [], 0
    for path in progress(files, "scene", total=len(files)):
        result, cloud = process(pipeline, path, args.out, robot)
        times.append(result.timings_ms["total"])
        detections += len(result.detections)
        truth = ground_truth(cloud, path)
        if truth is not None:
            frames.append(evaluate_frame(result, truth, path.stem))
    summary: dict = {"frames": len(files), "detections": detections,
                     "median_ms": round(float(np.median(times)), 2), "out": str(args.out)}
    if frames:
        curves = pr_curves(frames)
        plot_pr_curves(curves, args.out / "pr_curves.png")
        summary["extraction"] = extraction_table(frames)
        summary["classification"] = classification_table(frames)
        summary["average_precision"] = {c: v["average_precision"] for c, v in curves.items()}
        atomic_write_text(args.out / "evaluation.json", to_json(summary, indent=1) + "\n")
    if args.json:
        print_json(summary)
        return 0
    print(f"{len(files)} frames, {detections} detections, median "
          f"{summary['median_ms']} ms per frame; results in {args.out}")
    if frames:
        print_table([tuple(r.values()) for r in summary["extraction"]],
                    list(summary["extraction"][0].keys()))
        if summary["classification"]:
            print_table([tuple(r.values()) for r in summary["classification"]],
                        list(summary["classification"][0].keys()))
        print(f"precision-recall curves: {args.out / 'pr_curves.png'}")
    return 0
