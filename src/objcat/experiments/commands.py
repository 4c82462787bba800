"""``objcat crossval`` and ``objcat experiment``: the PLOCRL evaluation from the command line."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from objcat.console import print_json, print_table
from objcat.errors import InputError, seed_argument
from objcat.ilp.settings import DEFAULT_PRESET, PRESETS, preset
from objcat.lazy import LazyChoices
from objcat.parallel import add_execution_arguments, executor_from_args

if TYPE_CHECKING:
    from objcat.experiments.crossval import CrossValidation


def register(subparsers: argparse._SubParsersAction) -> None:
    cv = subparsers.add_parser(
        "crossval", help="one-vs-rest k-fold cross-validation of the rule learner",
        description="Stratified k-fold cross-validation per class (one-vs-rest) of the "
                    "ILP learner on a dataset folder (objcat dataset build): accuracy, "
                    "precision, recall (mean +- std over folds), rules and compression.")
    cv.add_argument("dataset", type=Path, help="dataset folder (examples.json + facts.pl)")
    cv.add_argument("--classes", nargs="+", help="classes to evaluate (default: all); the "
                    "examples of other classes are left out")
    cv.add_argument("--folds", type=int, default=10)
    cv.add_argument("--preset", choices=list(PRESETS), default=DEFAULT_PRESET,
                    help="learner settings (objcat.ilp.settings.PRESETS; default: "
                         "%(default)s)")
    cv.add_argument("--noise", type=int, default=0,
                    help="negatives a rule may cover (ALEPH's noise, default 0)")
    cv.add_argument("--seed", type=seed_argument, default=0, help="seed of the fold shuffle")
    cv.add_argument("--group-by", choices=("none", "scene", "instance"), default="none",
                    help="keep the examples of one scene (or object instance) in one fold")
    cv.add_argument("--intervals", action="store_true",
                    help="a rule's bin constants may widen to intervals of consecutive "
                         "bins (p(B,R), in_bins(R,Lo,Hi))")
    cv.add_argument("--multiclass", action="store_true",
                    help="also build one ordered theory for all classes from each fold's "
                         "one-vs-rest theories (objcat.ilp.multiclass) and compare the two "
                         "on the same folds (stratified on the class)")
    cv.add_argument("--json", action="store_true", help="print JSON")
    add_execution_arguments(cv)
    cv.set_defaults(func=run_crossval)

    ex = subparsers.add_parser(
        "experiment", help="run one of the PLOCRL paper's experiments, from scenes to a report",
        description="Simulate (or read) scenes, segment, describe, label from ground truth, "
                    "learn and evaluate; writes OUT/report.md, report.html, results.json "
                    "and PNG plots. Datasets are cached (--cache) so re-runs are fast.")
    ex.add_argument("name", metavar="NAME", help="%(choices)s",
                    choices=LazyChoices("objcat.experiments.experiments", "EXPERIMENTS"))
    ex.add_argument("--out", type=Path, required=True, help="report folder")
    ex.add_argument("--size", metavar="SIZE", default="small",
                    choices=LazyChoices("objcat.experiments.experiments", "SIZES"),
                    help="%(choices)s (default: %(default)s)")
    ex.add_argument("--seed", type=seed_argument, default=0)
    ex.add_argument("--cache", type=Path, help="dataset cache (default OUT/datasets)")
    ex.add_argument("--mosd", type=Path, help="mOSD learn folder (for the mosd experiment)")
    ex.add_argument("--json", action="store_true", help="print results.json")
    add_execution_arguments(ex)
    ex.set_defaults(func=run_experiment_command)


def cv_rows(cv: CrossValidation) -> list[list]:
    rows = []
    for cls, s in cv.classes.items():
        d = s.to_dict()
        rows.append([cls, f"{d['accuracy']} +- {d['accuracy_std']}",
                     f"{d['precision']} +- {d['precision_std']}",
                     f"{d['recall']} +- {d['recall_std']}", d["rules"], d["compression"]])
    mean = cv.to_dict()["mean"]
    rows.append(["mean", mean["accuracy"], mean["precision"], mean["recall"], "", ""])
    return rows


def run_crossval(args: argparse.Namespace) -> int:
    from objcat.experiments.crossval import crossvalidate
    from objcat.experiments.data import open_dataset
    from objcat.experiments.problems import make_problems, plane_sets
    from objcat.relational.aleph import settings_lines

    if args.noise < 0:
        raise InputError("--noise", f"must be >= 0, got {args.noise}")
    dataset = open_dataset(args.dataset)
    for cls in args.classes or ():
        if cls not in dataset.classes:
            raise InputError("--classes", f"no examples of class {cls!r} in {args.dataset} "
                             f"(classes: {', '.join(dataset.classes) or 'none'})")
    dataset = dataset.select(args.classes)
    classes = args.classes or dataset.classes
    if len(set(e.cls for e in dataset.examples.examples)) < 2:
        raise InputError(args.dataset, "one-vs-rest needs examples of at least two classes")
    problems = make_problems(dataset.facts, plane_sets(dataset),
                             [e.cls for e in dataset.examples.examples],
                             {**dict(settings_lines(preset(args.preset))), "noise": args.noise,
                              **({"intervals": True} if args.intervals else {})})
    if args.multiclass:
        return _run_multiclass(problems, args, dataset.groups(args.group_by))
    with executor_from_args(args) as executor:
        cv = crossvalidate(problems, classes, args.folds, args.seed,
                           dataset.groups(args.group_by), executor)
    if args.json:
        print_json(cv.to_dict())
    else:
        print_table(cv_rows(cv), ["class", "accuracy %", "precision %", "recall %", "rules",
                                  "compression"])
        print(f"{args.folds}-fold cross-validation in {cv.seconds:.1f} s")
    return 0


def _run_multiclass(problems, args: argparse.Namespace, groups) -> int:
    from objcat.experiments.crossval import compare_multiclass

    with executor_from_args(args) as executor:
        result = compare_multiclass(problems, args.folds, args.seed, groups, executor)
    if args.json:
        print_json(result.to_dict())
    else:
        print_table(result.rows(), ["class", "one-vs-rest accuracy %",
                                    "multi-class accuracy %", "one-vs-rest rules",
                                    "multi-class rules"])
        print(f"one-vs-rest with the default class for examples no rule covers: "
              f"{result.to_dict()['correct']['one_vs_rest_default']} % given their class")
        print(f"{args.folds}-fold cross-validation in {result.seconds:.1f} s")
    return 0


def run_experiment_command(args: argparse.Namespace) -> int:
    from objcat.experiments.experiments import headline, run_experiment

    with executor_from_args(args) as executor:
        outcome = run_experiment(args.name, args.out, args.size, args.seed, executor,
                                 args.cache, args.mosd)
    if args.json:
        print_json({"experiment": args.name, **outcome.results})
    else:
        print_table(headline(outcome) or [("results", str(args.out / "results.json"))],
                    ["setting", "mean (%)"])
        print(f"report: {args.out / 'report.md'} (and report.html)")
    return 0
