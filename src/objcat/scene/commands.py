"""``objcat scene``: support planes, object candidates and their classes, per frame.

On one file it writes ``<stem>.json`` (the per-frame detections) and ``<stem>.png`` (the
annotated picture) into ``--out`` and prints a table (or the JSON with ``--json``). On a
folder it does that for every cloud in it, and where the frames carry ground truth (mOSD
labels and file names, or a simulator's JSON sidecar) it scores the extraction and the
classes and plots precision-recall curves per class (``pr_curves.png``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from objcat.console import print_json, print_table, progress, to_json
from objcat.errors import InputError, seed_argument
from objcat.io.atomic import atomic_write_text, check_output
from objcat.io.files import read_json
from objcat.io.frames import add_frame_arguments

if TYPE_CHECKING:
    from objcat.scene.pipeline import CandidateClassifier, ScenePipeline, SceneResult
    from objcat.segment.support import RobotGeometry


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "scene", help="find support planes and classify the objects standing on them",
        description="Box-filter a frame, find its support planes (RANSAC), cluster the "
                    "points above them into object candidates and classify each with a "
                    "model database and/or rules learned over its planes. A folder is "
                    "processed frame by frame and scored against its ground truth when "
                    "the frames have some.")
    p.add_argument("path", type=Path, help="a cloud file, a folder of them, a ROS bag or an "
                   "RGB-D folder (streamed: one JSON line per frame)")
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
    p.add_argument("--segmenter", choices=("clusters", "patches"), default="patches",
                   help="objects: Euclidean clusters (the paper), or clusters split into "
                        "convexly joined surface patches (default; organized clouds)")
    p.add_argument("--min-height", type=float, default=0.01,
                   help="points lower than this above a support belong to it (m)")
    p.add_argument("--k", type=int, default=5, help="kNN neighbours (default 5)")
    p.add_argument("--no-size-prior", action="store_true", help="kNN without the size prior")
    p.add_argument("--min-score", type=float, default=0.5,
                   help="name a candidate only when its (calibrated) score reaches this, "
                        "else 'unknown' (default 0.5: more likely right than wrong)")
    p.add_argument("--seed", type=seed_argument, default=0, help="RANSAC seed")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")
    p.add_argument("--png-every", type=int, default=10, metavar="N",
                   help="recordings: an annotated picture every N frames (0: none; "
                        "default 10)")
    add_frame_arguments(p)
    p.set_defaults(func=run_scene)


def build_pipeline(args: argparse.Namespace) -> ScenePipeline:
    from objcat.scene.pipeline import ScenePipeline
    from objcat.segment.candidates import CandidateExtractor

    extractor = CandidateExtractor(tolerance=args.tolerance, min_height=args.min_height,
                                   segmenter=args.segmenter, seed=args.seed)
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
    if not 0.0 <= args.min_score <= 1.0:
        raise InputError("--min-score", f"must be in [0, 1], got {args.min_score}")
    return ScenePipeline(extractor, classifiers, class_map=class_map(args.class_map),
                         min_score=args.min_score)


def class_map(spec: str | None) -> dict[str, str] | None:
    """``--class-map``: None, ``mosd``, or a JSON file of class -> class."""
    if spec is None:
        return None
    if spec == "mosd":
        from objcat.scene.evaluate import MOSD_CLASS_MAP

        return dict(MOSD_CLASS_MAP)
    path = Path(spec)
    data = read_json(path)
    if not isinstance(data, dict) or not all(isinstance(v, str) for v in data.values()):
        raise InputError(path, "must be a JSON object of class names to class names")
    return data


def process(pipeline: ScenePipeline, path: Path, out: Path,
            robot: RobotGeometry | None) -> tuple[SceneResult, object]:
    """Run one frame and write its JSON and picture; returns (result, cloud)."""
    from objcat.io.clouds import read_cloud
    from objcat.scene.render import render_scene, save_png
    from objcat.segment.support import frame_robot

    cloud = read_cloud(path)
    try:
        result = pipeline.run(cloud, frame_robot(path, robot), scene=path.stem)
    except InputError as exc:
        if exc.source != "cloud":
            raise
        raise InputError(path, exc.problem) from None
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


def stream_record(result: SceneResult) -> dict:
    """One JSON line of a streamed recording: the detections without their point indices."""
    return {"supports": len(result.supports),
            "detections": [{"class": d.label, "score": round(float(d.score), 4),
                            "points": len(d.candidate.indices), "support": d.candidate.support,
                            "bbox": d.candidate.box.to_dict(),
                            "scores": {k: round(float(v), 4) for k, v in d.scores.items()}}
                           for d in result.detections],
            "ms": {k: round(float(v), 3) for k, v in result.timings_ms.items()}}


def run_scene_stream(args: argparse.Namespace, pipeline: ScenePipeline,
                     robot: RobotGeometry | None) -> int:
    """A recording frame by frame: ``detections.jsonl`` (timestamp and detections per
    frame) and ``<frame>.png`` every ``--png-every`` frames; the robot is ``--robot``, else
    the frame's tf pose, else found from the floor."""
    from objcat.io.frames import print_stream_summary, stream_frames
    from objcat.scene.render import render_scene, save_png
    from objcat.segment.support import RobotGeometry
    from objcat.sensors.recordings import frames_from_args

    frames = frames_from_args(args, args.path)

    def handle(frame) -> dict:
        frame_robot_ = robot
        if frame_robot_ is None and frame.pose_source == "tf":
            frame_robot_ = RobotGeometry.from_pose(frame.cloud.pose)
        result = pipeline.run(frame.cloud, frame_robot_, scene=frame.name)
        handle.last = result
        return {"stamp_ns": frame.stamp_ns, **stream_record(result)}

    def draw(frame, record) -> None:
        if frame.cloud.is_organized or frame.cloud.intrinsics is not None:
            save_png(render_scene(frame.cloud, handle.last), args.out / f"{frame.name}.png")

    summary = stream_frames(frames, handle, args.out / "detections.jsonl", "scene",
                            args.png_every, draw)
    print_stream_summary(summary, args.json)
    return 0


def run_scene(args: argparse.Namespace) -> int:
    from objcat.io.frames import cloud_files
    from objcat.scene.evaluate import (
        classification_table,
        evaluate_frame,
        extraction_by_class,
        extraction_table,
        ground_truth,
        plot_pr_curves,
        pr_curves,
    )
    from objcat.segment.support import RobotGeometry
    from objcat.sensors.recordings import is_stream

    robot = RobotGeometry.from_json_file(args.robot) if args.robot else None
    if not args.path.exists():
        raise InputError(args.path, "no such file or folder")
    check_output(args.out, folder=True)
    pipeline = build_pipeline(args)
    args.out.mkdir(parents=True, exist_ok=True)
    if is_stream(args.path):
        return run_scene_stream(args, pipeline, robot)
    if args.path.is_file():
        result, _ = process(pipeline, args.path, args.out, robot)
        if args.json:
            print_json(result.to_dict())
        else:
            print_table(detection_rows(result),
                        ["#", "class", "score", "points", "size (m)", "support", "why"])
            if not result.supports:
                print(f"{args.path}: no support plane found, so no object candidates")
            print(f"support planes: {len(result.supports)}; "
                  f"{result.timings_ms['total']:.0f} ms; wrote {args.out / args.path.stem}"
                  ".json and .png")
        return 0
    files = cloud_files(args.path)
    if not files:
        raise InputError(args.path, "folder holds no cloud files (.pcd, .npz, .ply)")
    frames, times, detections, unsupported = [], [], 0, []
    for path in progress(files, "scene", total=len(files)):
        result, cloud = process(pipeline, path, args.out, robot)
        times.append(result.timings_ms["total"])
        if not result.supports:
            unsupported.append(path.name)
        detections += len(result.detections)
        truth = ground_truth(cloud, path)
        if truth is not None:
            frames.append(evaluate_frame(result, truth, path.stem))
    summary: dict = {"frames": len(files), "detections": detections,
                     "median_ms": round(float(np.median(times)), 2), "out": str(args.out),
                     "without_support_plane": unsupported}
    if frames:
        curves = pr_curves(frames)
        plot_pr_curves(curves, args.out / "pr_curves.png")
        summary["extraction"] = extraction_table(frames)
        summary["extraction_by_class"] = extraction_by_class(frames)
        summary["classification"] = classification_table(frames)
        summary["average_precision"] = {c: v["average_precision"] for c, v in curves.items()}
        atomic_write_text(args.out / "evaluation.json", to_json(summary, indent=1) + "\n")
    if args.json:
        print_json(summary)
        return 0
    if unsupported:
        print(f"no support plane found (so no candidates) in {len(unsupported)} frames: "
              + ", ".join(unsupported))
    print(f"{len(files)} frames, {detections} detections, median "
          f"{summary['median_ms']} ms per frame; results in {args.out}")
    if frames:
        print_table([tuple(r.values()) for r in summary["extraction"]],
                    list(summary["extraction"][0].keys()))
        if summary["extraction_by_class"]:
            print_table([tuple(r.values()) for r in summary["extraction_by_class"]],
                        list(summary["extraction_by_class"][0].keys()))
        if summary["classification"]:
            print_table([tuple(r.values()) for r in summary["classification"]],
                        list(summary["classification"][0].keys()))
        print(f"precision-recall curves: {args.out / 'pr_curves.png'}")
    return 0
