"""``objcat learn`` and ``objcat classify``: the ILP learner on ALEPH's files.

``learn`` reads ``STEM.b/.f/.n`` (settings in the file, overridden by options), runs the
cover loop with a progress bar on a terminal, prints the rules as ALEPH does and writes
them as Prolog. ``classify`` applies a rules file to examples (a stem, or ``.f``/``.n``
files) and prints per-example decisions with the rule that fired.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING

from objcat.console import print_json, print_table
from objcat.errors import InputError
from objcat.ilp.settings import (
    DEFAULT_PRESET,
    EVALFNS,
    PRESETS,
    SEARCH_PARAMS,
    SEARCHES,
    Settings,
    preset,
)

if TYPE_CHECKING:
    from objcat.ilp.engine import KnowledgeBase
    from objcat.ilp.learner import InduceEvent
    from objcat.ilp.problem import Problem
    from objcat.ilp.theory import Theory


def register(subparsers) -> None:
    learn = subparsers.add_parser("learn", help="learn Prolog rules for a class (ALEPH-style)")
    learn.add_argument("data", help="ALEPH problem stem (STEM.b, STEM.f, STEM.n), STEM.b, "
                       "or an objcat dataset folder (needs --class)")
    learn.add_argument("--class", dest="cls", help="target predicate (default: the modeh)")
    add_settings_arguments(learn)
    learn.add_argument("--depth", type=int, help="ALEPH setting depth: nested clause "
                       "resolutions in one proof of a recursive clause (default 10)")
    learn.add_argument("--searchtime", type=float, help="ALEPH setting searchtime: "
                       "seconds per search (default: no limit)")
    learn.add_argument("--background", action="append", default=[], metavar="RULES.pl",
                       help="learned rules to use as background knowledge (repeatable)")
    learn.add_argument("--concept", action="append", default=[], metavar="C",
                       help="reuse the learned concept C/1 of --background (repeatable): "
                       "modes C(+set), C_in(-set, +set) (the sub-sets that are a C) and "
                       "intersect/2, as the paper's section 4")
    learn.add_argument("--subsets", action="store_true", help="dataset folders: add the "
                       "raw subset/2 and intersect/2 modes (2^n sub-sets per example; "
                       "prefer --concept)")
    learn.add_argument("--method", choices=("aleph", "mil"), default="aleph",
                       help="aleph: ALEPH's cover loop (default); mil: meta-interpretive "
                       "learning (Metagol's method: metarules, predicate invention, "
                       "recursion; clauselength bounds the clauses of the program)")
    learn.add_argument("--metarules", metavar="FILE|NAMES", help="--method mil: a file of "
                       "metarule/4 terms, or comma-separated library names (default: the "
                       "list rules for list-valued examples, else identity, inverse, "
                       "chain, tailrec, precon, postcon, curry)")
    learn.add_argument("--uncovered", type=int, default=0, metavar="N", help="--method mil: "
                       "up to N positives that no proof reaches may stay unproved")
    learn.add_argument("--intervals", action="store_true", help="a learned clause's bin "
                       "constants may widen to intervals of consecutive bins, "
                       "p(B,R), in_bins(R,Lo,Hi), while its score goes up (not ALEPH's)")
    learn.add_argument("--multiclass", action="store_true", help="dataset folders: one "
                       "ordered theory class_of(Set, Class) for all classes (every class "
                       "learned one-vs-rest, rules ordered by Laplace precision on what "
                       "earlier rules leave, then a default class; no --class)")
    learn.add_argument("--out", required=True, metavar="RULES.pl", help="rules file to write")
    learn.add_argument("--json", action="store_true", help="print JSON")
    learn.set_defaults(func=run_learn)

    classify = subparsers.add_parser("classify", help="apply learned rules to examples")
    classify.add_argument("rules", metavar="RULES.pl")
    classify.add_argument("data", nargs="+", help="ALEPH stem(s), or .f/.n example files "
                          "(background from the sibling .b)")
    classify.add_argument("--background", action="append", default=[], metavar="FILE",
                          help="extra background file (Prolog facts and rules)")
    classify.add_argument("--json", action="store_true", help="print JSON")
    classify.set_defaults(func=run_classify)


def add_settings_arguments(parser: argparse.ArgumentParser) -> None:
    """``--preset`` and one flag per ALEPH setting, from :class:`Settings`' fields."""
    parser.add_argument("--preset", choices=list(PRESETS), help="named settings: "
                        f"{', '.join(PRESETS)} (default: a dataset folder's "
                        f"{DEFAULT_PRESET}; ALEPH files: their set/2, else ALEPH's)")
    helps = {"search": "bf (ALEPH's default): shorter clauses first; heuristic: best "
                       "scored first"}
    for f in fields(Settings):
        if f.name not in SEARCH_PARAMS:
            continue
        choices = {"evalfn": EVALFNS, "search": SEARCHES}.get(f.name)
        kind = {"int": int, "float": float}.get(str(f.type), str)
        parser.add_argument(f"--{f.name}", type=None if choices else kind, choices=choices,
                            help=helps.get(f.name, f"ALEPH setting {f.name} (default: the "
                                           "preset, else the file's set/2, else ALEPH's "
                                           f"{f.default})"))


def chosen_settings(args: argparse.Namespace) -> dict[str, object]:
    """The settings a command line asks for: its preset's, overridden by explicit flags
    (None where neither says: the problem's own value stays)."""
    base = preset(args.preset).search_params() if args.preset else {}
    explicit = {k: getattr(args, k) for k in SEARCH_PARAMS if getattr(args, k) is not None}
    return {**dict.fromkeys(SEARCH_PARAMS), **base, **explicit}


def _add_background(kb: KnowledgeBase, path: str) -> None:
    from objcat.ilp.problem import add_clause_term
    from objcat.prolog import read_file

    for clause in read_file(path):
        add_clause_term(kb, clause.term, f"{path}:{clause.line}:{clause.col}")


def run_learn(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from objcat.ilp.learner import induce  # numba: compiled kernels load only to learn
    from objcat.ilp.problem import Problem
    from objcat.ilp.theory import Theory, read_theory
    from objcat.io.atomic import check_output

    check_output(args.out)  # before the work: a bad --out fails at once
    settings = {**chosen_settings(args), "depth": args.depth, "searchtime": args.searchtime,
                "intervals": True if args.intervals else None}
    if args.multiclass:
        return _run_multiclass(args, settings)
    if Path(args.data).is_dir():
        if args.cls is None:
            raise InputError(args.data, "a dataset folder needs --class")
        from objcat.relational.aleph import dataset_problem

        problem = dataset_problem(args.data, args.cls, subsets=args.subsets, **settings)
    else:
        problem = Problem.from_files(args.data, **settings)
    if args.cls is not None and args.cls != problem.target[0]:
        raise InputError(args.data, f"class {args.cls!r} is not the modeh predicate "
                         f"{problem.target[0]}/{problem.target[1]}")
    for path in args.background:
        for theory in read_theory(path):
            theory.add_to(problem.background)
    for concept in args.concept:
        problem.reuse_concept(concept)
    for note in problem.notes:
        print(f"objcat learn: warning: {note}", file=sys.stderr)
    if args.method == "mil":
        return _run_mil(problem, args)
    if args.metarules is not None:
        raise InputError("--metarules", "only with --method mil")
    bar = tqdm(total=len(problem.positives), desc=f"learning {problem.target[0]}",
               unit="pos", disable=not sys.stderr.isatty(), file=sys.stderr, leave=False)

    def show(event: InduceEvent) -> None:
        bar.n = event.total - event.remaining
        bar.set_postfix(rules=event.rules, nodes=event.nodes, refresh=False)
        bar.refresh()

    start = time.perf_counter()
    with bar:
        theory = induce(problem, show)
    seconds = time.perf_counter() - start
    theory.write(args.out)
    if problem.settings.good and problem.settings.goodfile:
        good = Theory(theory.target, theory.good)
        good.write(problem.settings.goodfile)
    _print_theory(problem, theory, seconds, args)
    return 0


def _run_multiclass(args: argparse.Namespace, settings: dict) -> int:
    from objcat.ilp.learner import induce
    from objcat.ilp.multiclass import order_rules
    from objcat.relational.aleph import dataset_problem, split_one_vs_rest
    from objcat.relational.dataset import load_dataset

    if not Path(args.data).is_dir():
        raise InputError(args.data, "--multiclass needs an objcat dataset folder")
    if args.cls is not None or args.method != "aleph" or args.background or args.concept:
        raise InputError("--multiclass", "learns every class with --method aleph; no "
                         "--class, --background or --concept")
    dataset, _ = load_dataset(args.data)
    if len(dataset.classes) < 2:
        raise InputError(args.data, "--multiclass needs examples of at least two classes")
    start = time.perf_counter()
    theories, problem = {}, None
    for cls in dataset.classes:
        problem = dataset_problem(args.data, cls, subsets=args.subsets, **settings)
        theories[cls] = induce(problem)
    sets = [ex.args[0] for ex in problem.positives + problem.negatives]
    labels = [e.cls for part in split_one_vs_rest(dataset, problem.target[0]) for e in part]
    dlist = order_rules(theories, problem.background, sets, labels)
    seconds = time.perf_counter() - start
    dlist.write(args.out)
    if args.json:
        print_json({"rules": [{"clause": r, "class": e.cls, "pos": e.pos, "neg": e.neg}
                              for e, r in zip(dlist.entries, dlist.clauses(), strict=True)],
                    "default": dlist.default, "rules_per_class": dlist.rules_per_class(),
                    "seconds": round(seconds, 3),
                    "nodes": sum(t.nodes for t in theories.values())})
    else:
        print_table([[c, n] for c, n in dlist.rules_per_class().items()],
                    ["class", "general rules"])
        print(f"{len(dlist.entries)} rules and the default class {dlist.default} "
              f"in {seconds:.1f} s: {args.out}")
    return 0


def _run_mil(problem: Problem, args: argparse.Namespace) -> int:
    from objcat.ilp.metarules import metarules_option
    from objcat.ilp.mil import learn, list_valued

    metarules = metarules_option(args.metarules, list_valued(problem))
    if args.uncovered < 0:
        raise InputError("--uncovered", f"must be >= 0, got {args.uncovered}")
    result = learn(problem, metarules, uncovered=args.uncovered)
    if result.message:
        print(f"objcat learn: {result.message}", file=sys.stderr)
    result.theory.write(args.out)
    _print_theory(problem, result.theory, result.seconds, args,
                  {"exhausted": result.exhausted, "invented": list(result.invented)})
    return 0


def _print_theory(problem: Problem, theory: Theory, seconds: float,
                  args: argparse.Namespace, extra: dict | None = None) -> None:
    from objcat.ilp.theory import cover_line

    if args.json:
        print_json({"rules": [{"clause": r.clause, "pos": r.pos, "neg": r.neg}
                              for r in theory.rules],
                    "seconds": round(seconds, 4), "nodes": theory.nodes, **(extra or {})})
    elif problem.settings.verbosity == 0:
        print(f"wrote {args.out}")
    else:
        print(f"[theory] {problem.target[0]}/{problem.target[1]}: {len(theory.rules)} rules, "
              f"{theory.nodes} nodes, {seconds:.2f} s")
        for k, rule in enumerate(theory.rules, 1):
            print(f"\n{cover_line(k, rule)}")
            print(_readable(rule.clause))
        print(f"\nwrote {args.out}")


def _readable(clause: str) -> str:
    """ALEPH's layout: the head, then one body literal per line."""
    head, sep, body = clause.partition(" :- ")
    if not sep:
        return clause
    return head + " :-\n   " + body.replace("), ", "),\n   ")


def _example_files(data: list[str]) -> tuple[list[Path], list[tuple[Path, bool | None]]]:
    backgrounds, files = [], []
    for item in data:
        path = Path(item)
        if path.suffix in (".f", ".n", ".pl"):
            label = {".f": True, ".n": False}.get(path.suffix)
            files.append((path, label))
            sibling = path.with_suffix(".b")
        else:
            stem = path.with_suffix("") if path.suffix == ".b" else path
            files += [(stem.with_suffix(".f"), True)]
            if stem.with_suffix(".n").exists():
                files.append((stem.with_suffix(".n"), False))
            sibling = stem.with_suffix(".b")
            if not sibling.exists():
                raise InputError(sibling, "no such file")
        if sibling.exists() and sibling not in backgrounds:
            backgrounds.append(sibling)
    return backgrounds, files


def run_classify(args: argparse.Namespace) -> int:
    from objcat.ilp.engine import KnowledgeBase
    from objcat.ilp.problem import _examples
    from objcat.ilp.theory import read_theory

    theories = read_theory(args.rules)
    if len(args.data) == 1 and Path(args.data[0]).is_dir():
        from objcat.relational.aleph import dataset_problem

        problem = dataset_problem(args.data[0], theories[-1].target[0])
        kb, examples = problem.background, problem.positives + problem.negatives
        labels = [True] * len(problem.positives) + [False] * len(problem.negatives)
        return _report(theories, kb, examples, labels, args)
    backgrounds, files = _example_files(args.data)
    kb = KnowledgeBase()
    for path in [*map(str, backgrounds), *args.background]:
        _add_background(kb, path)
    examples, labels = [], []
    for path, label in files:
        terms = _examples(path) if path.exists() else None
        if terms is None:
            raise InputError(path, "no such file")
        examples += terms
        labels += [label] * len(terms)
    return _report(theories, kb, examples, labels, args)


def _report(theories: list[Theory], kb: KnowledgeBase, examples: list, labels: list,
            args: argparse.Namespace) -> int:
    from objcat.prolog import Struct, format_term, indicator

    if not examples:
        raise InputError(args.data[0], "no examples to classify")
    targets = {indicator(e) for e in examples if isinstance(e, Struct | str)}
    if len(targets) != 1:
        raise InputError(args.data[0], "examples of several predicates: "
                         + ", ".join(f"{n}/{a}" for n, a in sorted(targets)))
    target = targets.pop()
    theory = next((t for t in theories if t.target == target), None)
    if theory is None:
        raise InputError(args.rules, f"no rules for {target[0]}/{target[1]}")
    for other in theories:
        if other is not theory:
            other.add_to(kb)
    rules = theory.decision(kb, examples)
    rows = [{"example": format_term(e), "label": lab, "predicted": bool(r > 0),
             "rule": int(r) if r else None} for e, lab, r in zip(examples, labels, rules,
                                                                  strict=True)]
    counts = {"tp": 0, "fp": 0, "tn": 0, "fn": 0}
    for row in rows:
        if row["label"] is not None:
            key = ("t" if row["predicted"] == row["label"] else "f") + \
                  ("p" if row["predicted"] else "n")
            counts[key] += 1
    if args.json:
        print_json({"examples": rows, **counts})
    else:
        print_table([[r["example"], "?" if r["label"] is None else r["label"], r["predicted"],
                      r["rule"] or "-"] for r in rows],
                    ["example", "label", "predicted", "rule"])
        print(" ".join(f"{k}={v}" for k, v in counts.items()))
    return 0
