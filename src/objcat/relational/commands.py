"""``objcat describe`` and ``objcat dataset build|export|info``."""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path
from statistics import median

from objcat.console import print_json, print_table
from objcat.errors import InputError, check_positive
from objcat.io.files import read_json
from objcat.parallel import add_execution_arguments, executor_from_args
from objcat.relational.params import FRAMES, GRIDS, TOP_VIEWS, DescriptionParams
from objcat.segment.params import KINECT_FAR_PARAMS, KINECT_PARAMS, STEREO_PARAMS

PRESETS = {"kinect": KINECT_PARAMS, "kinect-far": KINECT_FAR_PARAMS, "stereo": STEREO_PARAMS}


def register(subparsers: argparse._SubParsersAction) -> None:
    desc = subparsers.add_parser("describe", help="segment one scene and print its "
                                 "relational description (facts)")
    desc.add_argument("file", type=Path)
    desc.add_argument("--preset", choices=sorted(PRESETS), default="kinect",
                      help="segmentation parameters for the sensor (default: kinect)")
    add_params_argument(desc)
    desc.add_argument("--scene", type=int, default=0, help="scene number in the plane ids "
                      "(pl<scene>_<n>; default 0)")
    out = desc.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="facts as JSON")
    out.add_argument("--prolog", action="store_true", help="facts as Prolog text")
    desc.set_defaults(func=run_describe)

    dataset = subparsers.add_parser("dataset", help="labelled plane-set datasets")
    sub = dataset.add_subparsers(dest="dataset_command", metavar="ACTION", required=True)
    build = sub.add_parser("build", help="segment, describe and label a folder of scenes "
                           "(mOSD or simulated) from their ground truth")
    build.add_argument("scenes", type=Path, help="folder of .pcd scenes")
    build.add_argument("--out", type=Path, required=True, help="dataset folder to write")
    build.add_argument("--preset", choices=sorted(PRESETS),
                       help="segmentation parameters (default: kinect-far and the arena "
                            "build of objcat experiment for simulated arena scenes, whose "
                            "sidecar says so; kinect otherwise)")
    add_params_argument(build)
    build.add_argument("--no-step-subsets", action="store_true",
                       help="no extra positives from runs of consecutive staircase steps")
    build.add_argument("--support-examples", action="store_true",
                       help="also make examples of the support surfaces (table, floor)")
    build.add_argument("--aleph", action="store_true",
                       help="also write the ALEPH files to DATASET/aleph")
    build.add_argument("--examples", choices=("ground_truth", "candidates", "both"),
                       default="ground_truth",
                       help="ground_truth: each object's planes (default); candidates: "
                            "objcat detect's plane-set candidates of each scan, labelled "
                            "by IoU >= 0.5 with an object (others are class 'none', a "
                            "negative of every class): rules for objcat detect, trained "
                            "as it tests; both: the two together")
    build.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_execution_arguments(build)
    build.set_defaults(func=run_build)

    export = sub.add_parser("export", help="write <class>.b/.f/.n ALEPH files")
    export.add_argument("dataset", type=Path)
    export.add_argument("--out", type=Path, required=True, help="folder for the files")
    export.add_argument("--class", dest="classes", action="append", metavar="CLASS",
                        help="only this class (repeatable; default: every class)")
    export.add_argument("--subsets", action="store_true",
                        help="add subset/2 and intersect/2 modes (concept reuse)")
    export.add_argument("--scenes", type=int, metavar="N",
                        help="only the examples of the first N scenes (a smaller problem "
                        "from the same data, e.g. for benchmarks)")
    export.add_argument("--json", action="store_true")
    export.set_defaults(func=run_export)

    info = sub.add_parser("info", help="examples per class and planes per example")
    info.add_argument("dataset", type=Path)
    info.add_argument("--json", action="store_true")
    info.set_defaults(func=run_info)


def add_params_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", type=Path, metavar="FILE.json",
                        help="description parameters (bins, tolerances) as a JSON object of "
                             "DescriptionParams fields; default: the paper's values")
    parser.add_argument("--frame", choices=FRAMES,
                        help="measure normals and extents in the sensor frame or with the "
                             "sensor's pitch and roll undone (gravity: up from the cloud's "
                             "pose, else the floor plane)")
    parser.add_argument("--grid", choices=sorted(GRIDS),
                        help="bin grid of normals and angles: centres every 30 or 22.5 "
                             "degrees (the paper's), +-15")
    parser.add_argument("--top-view", choices=TOP_VIEWS,
                        help="axes of dr_xz: ours (east +x, north +z) or the paper's "
                             "(north +x, east +z)")


def description_params(path: Path | None, base: DescriptionParams | None = None,
                       args: argparse.Namespace | None = None) -> DescriptionParams:
    """``base`` (default DescriptionParams()) or the --params file, then the --frame,
    --grid and --top-view flags given in ``args``."""
    params = base or DescriptionParams()
    if path is not None:
        data = read_json(path)
        if not isinstance(data, dict):
            raise InputError(path, "must be a JSON object of parameter names and values")
        params = DescriptionParams.from_dict(data, str(path))
    changes = {}
    if args is not None and getattr(args, "frame", None):
        changes["frame"] = args.frame
    if args is not None and getattr(args, "top_view", None):
        changes["top_view"] = args.top_view
    if args is not None and getattr(args, "grid", None):
        changes.update(GRIDS[args.grid])
    return replace(params, **changes) if changes else params


def run_describe(args: argparse.Namespace) -> int:
    from objcat.io.clouds import read_cloud
    from objcat.relational.describe import describe, pair_rows, plane_rows
    from objcat.segment.region_growing import segment_planes

    params = description_params(args.params, args=args)
    cloud = read_cloud(args.file)
    planes = segment_planes(cloud, PRESETS[args.preset], scene=args.scene).planes
    facts = describe(planes, params, cloud.pose)
    if args.json:
        print_json({"file": str(args.file), "planes": len(planes), "facts": facts.to_json()})
    elif args.prolog:
        print(facts.to_prolog(), end="")
    else:
        print_table(plane_rows(facts), ["plane", "along", "ratio_xy", "ratio_yz", "ratio_xz",
                                        "ch_ratio", "theta", "phi", "size"])
        print()
        print_table(pair_rows(facts), ["plane", "other", "angle", "dr_xy", "dr_xz"])
    return 0


def _print_summary(rows: list[dict], as_json: bool, extra: dict | None = None) -> None:
    if as_json:
        print_json({**(extra or {}), "classes": rows})
        return
    print_table([(r["class"], r["source"], r["examples"], r["planes_min"],
                  round(r["planes_mean"], 2), r["planes_max"]) for r in rows],
                ["class", "source", "examples", "planes min", "planes mean", "planes max"])


def build_options(args: argparse.Namespace, files: list[Path]):  # noqa: ANN201
    """The BuildOptions of ``dataset build``: for simulated arena scenes the experiments'
    own (``ARENA_OPTIONS``), so that the user and ``objcat experiment`` see one dataset;
    each flag given overrides its part."""
    from objcat.relational.dataset import ARENA_OPTIONS, BuildOptions, scene_family

    arena = scene_family(files) == "arena"
    base = ARENA_OPTIONS if arena else BuildOptions()
    preset = args.preset or ("kinect-far" if arena else "kinect")
    return replace(base, segmentation=PRESETS[preset],
                   description=description_params(args.params, base.description, args),
                   step_subsets=not args.no_step_subsets,
                   support_examples=args.support_examples,
                   examples=getattr(args, "examples", "ground_truth"))


def run_build(args: argparse.Namespace) -> int:
    from objcat.relational.dataset import build_dataset, scene_files, summary

    files = scene_files(args.scenes)
    options = build_options(args, files)
    dataset, facts, results = build_dataset(files, args.out, options,
                                            executor_from_args(args), aleph=args.aleph)
    planes = sum(r.planes for r in results)
    _print_summary(summary(dataset), args.json,
                   {"dataset": str(args.out), "scenes": len(results), "planes": planes,
                    "assigned": sum(r.assigned for r in results), "facts": len(facts),
                    "segment_ms_median": round(median(r.segment_ms for r in results), 2),
                    "describe_ms_median": round(median(r.describe_ms for r in results), 3)})
    if not args.json:
        print(f"{len(results)} scenes, {planes} planes, {len(facts)} facts -> {args.out}")
    return 0


def run_export(args: argparse.Namespace) -> int:
    from objcat.io.atomic import check_output
    from objcat.relational import aleph
    from objcat.relational.dataset import load_dataset

    check_output(args.out, folder=True)  # before the work: a bad --out fails at once
    dataset, facts = load_dataset(args.dataset)
    if args.scenes is not None:
        check_positive("--scenes", args.scenes)
        first = {scene.key for scene in dataset.scenes[:args.scenes]}
        dataset = dataset.with_examples([e for e in dataset.examples if e.scene in first])
    written = aleph.write_aleph(dataset, facts, args.out, args.classes, subsets=args.subsets)
    rows = [{"class": w.cls, "b": str(w.background), "f": str(w.positives),
             "n": str(w.negatives), "positives": w.n_pos, "negatives": w.n_neg,
             "facts": w.n_facts} for w in written]
    if args.json:
        print_json({"files": rows})
    else:
        print_table([(r["class"], r["positives"], r["negatives"], r["facts"], r["b"])
                     for r in rows], ["class", "positives", "negatives", "facts", "background"])
    return 0


def run_info(args: argparse.Namespace) -> int:
    from objcat.relational.dataset import load_dataset, summary

    dataset, facts = load_dataset(args.dataset)
    _print_summary(summary(dataset), args.json,
                   {"dataset": str(args.dataset), "scenes": len(dataset.scenes),
                    "facts": len(facts)})
    return 0
