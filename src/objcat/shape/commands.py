"""``objcat models build|list|query``: model databases from CAD models, and kNN queries."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from objcat.console import print_json, print_table
from objcat.errors import InputError, check_positive, seed_argument


def register(subparsers: argparse._SubParsersAction) -> None:
    from objcat.parallel import add_execution_arguments
    from objcat.shape.descriptors import DESCRIPTORS

    models = subparsers.add_parser("models",
                                   help="model databases: build, calibrate, list, query")
    sub = models.add_subparsers(dest="models_command", metavar="ACTION", required=True)

    build = sub.add_parser("build", help="render models of classes into a descriptor database")
    build.add_argument("--classes", nargs="+", required=True, metavar="CLASS")
    build.add_argument("--models", type=Path, default=None, metavar="DIR",
                       help="folder of meshes by class (ModelNet class/train/*.off, ShapeNet "
                            "class/<id>/model.obj, or class/*.stl); default: the simulator's "
                            "procedural models")
    build.add_argument("--out", type=Path, required=True, metavar="DB")
    build.add_argument("--descriptor", choices=DESCRIPTORS, default="sh")
    build.add_argument("--sensor", default="kinect",
                       help="sensor whose noise the views get (kinect, xtion, stereo, sr3000)")
    build.add_argument("--seed", type=seed_argument, default=0)
    build.add_argument("--per-class", type=int, default=10, metavar="N",
                       help="procedural models per class (default 10)")
    build.add_argument("--class-table", type=Path, default=None, metavar="JSON",
                       help="class size table (default: objcat/data/classes.json)")
    build.add_argument("--ranges", type=float, nargs="+", default=(), metavar="M",
                       help="render every model as a candidate: standing on a plane, seen "
                            "from these robot distances (m) at the sensor's own resolution, "
                            "instead of the paper's 24 zoomed views")
    build.add_argument("--zoomed", action="store_true",
                       help="with --ranges: keep the 24 zoomed views as well")
    build.add_argument("--up", choices=("x", "y", "z"), default=None,
                       help="up axis of the folder's models (default: the layout's)")
    build.add_argument("--no-calibrate", action="store_true",
                       help="do not fit the score calibration at the end (objcat models "
                            "calibrate does it later)")
    build.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_execution_arguments(build)
    build.set_defaults(func=run_build)

    calibrate = sub.add_parser(
        "calibrate", help="fit the score calibration on held-out model views",
        description="Classify every view of the database with its own model left out, "
                    "fit the map from the winning class's vote share to the probability "
                    "that it is right (isotonic), store it in the database, and write a "
                    "reliability diagram and the expected calibration error.")
    calibrate.add_argument("db", type=Path)
    calibrate.add_argument("--k", type=int, default=5)
    calibrate.add_argument("--out", type=Path, default=None, metavar="DIR",
                           help="write reliability.png and calibration.json here")
    calibrate.add_argument("--scenes", type=Path, nargs="+", default=(), metavar="DIR",
                           help="also fit the scene stacker (objcat.shape.stacking) on the "
                                "candidates of these labelled scene folders (objcat "
                                "simulate output with the database's classes): scores "
                                "calibrated on scene candidates, an unknown class")
    calibrate.add_argument("--seed", type=seed_argument, default=0,
                           help="seed of the stacker's forest and folds")
    calibrate.add_argument("--json", action="store_true")
    calibrate.set_defaults(func=run_calibrate)

    listing = sub.add_parser("list", help="classes, models and views of a database")
    listing.add_argument("db", type=Path)
    listing.add_argument("--json", action="store_true")
    listing.set_defaults(func=run_list)

    query = sub.add_parser("query", help="classify a cloud (one object) against a database")
    query.add_argument("db", type=Path)
    query.add_argument("cloud", type=Path)
    query.add_argument("--k", type=int, default=5)
    query.add_argument("--object", type=int, default=None, metavar="ID",
                       help="use only the points of object ID (label // 10 == ID, mOSD)")
    query.add_argument("--no-prior", action="store_true", help="no bounding-box size prior")
    query.add_argument("--tolerance", type=float, default=0.15,
                       help="relative slack of the size prior (default 0.15)")
    query.add_argument("--min-score", type=float, default=0.5,
                       help="below this (calibrated) score the answer is 'unknown' "
                            "(default 0.5)")
    query.add_argument("--json", action="store_true")
    query.set_defaults(func=run_query)


def run_build(args: argparse.Namespace) -> int:
    from objcat.parallel import executor_from_args
    from objcat.sensors.presets import get_sensor
    from objcat.shape.classes import load_class_table
    from objcat.shape.database import BuildConfig, ModelDatabase, UnreadableModel, build
    from objcat.shape.sources import folder_models, procedural_models

    check_positive("--per-class", args.per_class)
    get_sensor(args.sensor)  # unknown names fail before any work
    table = load_class_table(args.class_table)
    for name in args.classes:
        table[name]  # noqa: B018 - raises InputError naming the known classes
    if args.models is None:
        entries = procedural_models(args.classes, args.per_class, args.seed)
    else:
        entries = folder_models(args.models, args.classes, up=args.up)
        if args.up is None:  # a class table's up axis beats the folder layout's
            from dataclasses import replace

            entries = [replace(e, up=table[e.class_name].up) if table[e.class_name].up
                       else e for e in entries]
    from objcat.shape.views import ViewParams

    for r in args.ranges:
        check_positive("--ranges", r)
    if args.zoomed and not args.ranges:
        raise InputError("--zoomed", "only means something with --ranges")
    views = ViewParams()
    if args.ranges:
        views = ViewParams(elevations=views.elevations if args.zoomed else (),
                           ranges=tuple(sorted(args.ranges)))
    config = BuildConfig(descriptor=args.descriptor, sensor=args.sensor, seed=args.seed,
                         views=views)
    added, unreadable = 0, []
    with executor_from_args(args) as executor:
        for model in build(args.out, entries, table, config, executor):
            if isinstance(model, UnreadableModel):
                print(f"objcat models: warning: skipped {model.problem}", file=sys.stderr)
                unreadable.append(model.problem)
            else:
                added += 1
    calibration = None
    if not args.no_calibrate:
        from objcat.shape.calibration import fit_database

        try:
            _, report = fit_database(args.out)
            calibration = {"ece_raw": report["raw"]["ece"],
                           "ece_calibrated": report["calibrated"]["ece"]}
        except InputError as exc:  # one model of a class: scores stay raw vote shares
            calibration = {"skipped": exc.problem}
    with ModelDatabase.open(args.out) as db:
        summary = {"db": str(args.out), "added_models": added,
                   "skipped_models": len(entries) - added - len(unreadable),
                   "unreadable_models": unreadable, "classes": db.summary(),
                   "calibration": calibration}
    if args.json:
        print_json(summary)
    else:
        print(f"{args.out}: added {added} models, {summary['skipped_models']} already there"
              + (f", {len(unreadable)} unreadable (skipped)" if unreadable else ""))
        _print_summary(summary["classes"])
        if calibration and "skipped" in calibration:
            print(f"not calibrated ({calibration['skipped']}); scores are raw vote shares")
        elif calibration:
            print(f"calibrated on held-out views: ECE {calibration['ece_raw']:.3f} raw, "
                  f"{calibration['ece_calibrated']:.3f} calibrated (out of fold)")
    return 0


def run_calibrate(args: argparse.Namespace) -> int:
    from objcat.io.atomic import atomic_write_text
    from objcat.shape.calibration import fit_database, plot_reliability

    check_positive("--k", args.k)
    calibration, report = fit_database(args.db, k=args.k)
    summary = {"db": str(args.db), "views": report["views"], "k": args.k,
               "ece_raw": report["raw"]["ece"],
               "ece_calibrated": report["calibrated"]["ece"],
               "accuracy": report["raw"]["accuracy"], "calibration": calibration.to_dict(),
               "reliability": {"raw": report["raw"]["bins"],
                               "calibrated": report["calibrated"]["bins"]}}
    curves = {"views: raw vote share": report["raw"],
              "views: calibrated (out of fold)": report["calibrated"]}
    if args.scenes:
        from objcat.console import progress
        from objcat.experiments.naming import fit_scene_stacker

        stacker = fit_scene_stacker(args.db, args.scenes, seed=args.seed,
                                    progress=lambda xs: progress(xs, desc="frames"))
        scenes = stacker.report
        summary["stacker"] = {"scenes": [str(p) for p in args.scenes],
                              "samples": scenes["samples"], "folds": scenes["folds"],
                              "accuracy": scenes["raw"]["accuracy"],
                              "ece_raw": scenes["raw"]["ece"],
                              "ece_calibrated": scenes["calibrated"]["ece"],
                              "reliability": {"raw": scenes["raw"]["bins"],
                                              "calibrated": scenes["calibrated"]["bins"]}}
        curves["scene candidates: stacker, calibrated (out of fold)"] = scenes["calibrated"]
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        plot_reliability(curves, args.out / "reliability.png",
                         f"{args.db.name}: held-out model views"
                         + (" and scene candidates" if args.scenes else ""))
        from objcat.console import to_json

        atomic_write_text(args.out / "calibration.json", to_json(summary, indent=1) + "\n")
    if args.json:
        print_json(summary)
        return 0
    print(f"{args.db}: calibrated on {report['views']} held-out views (leave-one-model-out, "
          f"k = {args.k}); accuracy {report['raw']['accuracy']:.3f}")
    print(f"expected calibration error: {report['raw']['ece']:.3f} raw vote share, "
          f"{report['calibrated']['ece']:.3f} calibrated (out of fold)")
    if "stacker" in summary:
        st = summary["stacker"]
        print(f"scene stacker fitted on {st['samples']} candidates of "
              f"{len(args.scenes)} folder(s); out of fold: accuracy {st['accuracy']:.3f}, "
              f"ECE {st['ece_raw']:.3f} raw, {st['ece_calibrated']:.3f} calibrated")
    if args.out is not None:
        print(f"wrote {args.out / 'reliability.png'} and {args.out / 'calibration.json'}")
    return 0


def _print_summary(classes: list[dict]) -> None:
    print_table([(c["class"], c["models"], c["views"], c["height_min"], c["height_max"],
                  c["width_max"]) for c in classes],
                ["class", "models", "views", "height min", "height max", "width max"])


def run_list(args: argparse.Namespace) -> int:
    from objcat.shape.database import ModelDatabase

    with ModelDatabase.open(args.db) as db:
        meta = db.meta()
        classes = db.summary()
    if args.json:
        print_json({"db": str(args.db), "descriptor": meta.get("descriptor"),
                    "sensor": meta.get("sensor"), "seed": int(meta.get("seed", 0)),
                    "classes": classes})
        return 0
    print(f"{args.db}: descriptor {meta.get('descriptor')}, sensor {meta.get('sensor')}, "
          f"seed {meta.get('seed')}")
    _print_summary(classes)
    return 0


def query_points(path: Path, object_id: int | None) -> np.ndarray:
    """The valid points of a cloud file, optionally of one labelled object only."""
    from objcat.io.clouds import read_cloud

    cloud = read_cloud(path)
    if object_id is not None:
        if cloud.labels is None:
            raise InputError(path, "has no label field, so --object cannot select points")
        cloud = cloud.select(cloud.labels.reshape(-1) // 10 == object_id)
    points = cloud.valid_points()
    if len(points) < 3:
        raise InputError(path, f"has {len(points)} valid points"
                         + (f" for object {object_id}" if object_id is not None else "")
                         + "; need at least 3")
    return points


def run_query(args: argparse.Namespace) -> int:
    from objcat.shape.database import ModelDatabase
    from objcat.shape.descriptors import describe
    from objcat.shape.knn import ShapeClassifier, principal_extents

    points = query_points(args.cloud, args.object)
    with ModelDatabase.open(args.db) as db:
        config = db.config
        classifier = ShapeClassifier.from_database(db, k=args.k, size_prior=not args.no_prior,
                                                   tolerance=args.tolerance)
    descriptor = describe(points, config.descriptor, config.settings, seed=config.seed)
    result = classifier.classify(descriptor, principal_extents(points))
    top, score = result.ranking[0] if result.ranking else ("unknown", 0.0)
    label = top if score >= args.min_score and score > 0 else "unknown"
    if args.json:
        print_json({"class": label, "score": round(float(score), 6),
                    "calibrated": classifier.calibration_ is not None, **result.to_dict()})
        return 0
    print(f"class: {label} (score {score:.3f}"
          + (", calibrated" if classifier.calibration_ is not None else ", raw vote share")
          + ")")
    print_table([(i + 1, c, s) for i, (c, s) in enumerate(result.ranking)],
                ["rank", "class", "score"])
    print()
    print_table([(n.model, n.class_name, n.view, n.distance) for n in result.neighbours],
                ["model", "class", "view", "distance"])
    if result.dropped:
        print(f"\nsize prior dropped: {', '.join(result.dropped)}")
    return 0
