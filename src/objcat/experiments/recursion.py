"""The paper's Metagol experiment: a recursive staircase with an invented step predicate.

On the angle-only data set (:mod:`objcat.experiments.angles`: each object's planes
ordered from the floor up, ``angle/3`` between them and nothing else) both learners get
the same folds: the meta-interpretive learner (:mod:`objcat.ilp.mil`, list metarules)
and the ALEPH-style cover loop (``member/2`` and ``angle/3`` modes). Both train on the
staircases of **2-4 steps** of a fold's training part (with at least three segmented
planes: fewer show no step structure) and every other object there, and are tested on
the whole test part, staircases of 2-7 steps included, so recall per number of steps
shows whether a rule reaches beyond the staircases it was trained on (the point of
recursion). The noise bound and the share of positives MIL may leave unproved were
chosen on seed 7's scenes (``NOISE``, ``UNCOVERED``). The search is bounded by nodes only
(no ``searchtime``), so a run gives the same programs on a loaded machine.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from sklearn.model_selection import StratifiedKFold

from objcat.experiments.angles import AngleData, angle_dataset
from objcat.experiments.crossval import Counts
from objcat.experiments.report import Report, plot_metric
from objcat.ilp import KnowledgeBase, Problem, Settings, Theory, induce
from objcat.ilp.metarules import LISTS, library
from objcat.ilp.mil import learn
from objcat.ilp.problem import Mode
from objcat.prolog import Struct, format_term, make_list

NOISE = 0.3
"""Negatives a program may cover, as a share of the training negatives (tuned on seed 7's
approach views: 0.25 and 0.3 gave the same accuracy, 0.3 the higher recall; at 0.15 no
program within the bound exists and the search ran out of its budget)."""
UNCOVERED = 0.1
"""Training positives MIL may leave unproved (share; tuned on seed 7)."""
DEPTH = 30
"""Proof depth: a stride-one recursion over a list of n planes nests n - 2 calls."""
MODES = [Mode.of(1, "staircase", "+planeset", head=True),
         Mode.of("*", "member", "-plane", "+planeset"),
         Mode.of("*", "angle", "+plane", "+plane", "#anglebin")]
TRAIN_STEPS = (2, 4)


def knowledge_base(data: AngleData) -> KnowledgeBase:
    kb = KnowledgeBase()
    for a, b, angle in data.angles:
        kb.add_fact(Struct("angle", (a, b, angle)))
    kb.depth = DEPTH
    return kb


def atoms(data: AngleData) -> list[Struct]:
    return [Struct("staircase", (make_list(e.planes),)) for e in data.examples]


def trainable(data: AngleData, index: int) -> bool | None:
    """True: a training positive; False: a training negative; None: not trained on."""
    e = data.examples[index]
    if e.cls != "staircase":
        return False
    if TRAIN_STEPS[0] <= e.steps <= TRAIN_STEPS[1] and len(e.planes) >= 3:
        return True
    return None


def problem(kb: KnowledgeBase, data: AngleData, train: Sequence[int]) -> Problem:
    examples = atoms(data)
    pos = [examples[i] for i in train if trainable(data, i) is True]
    neg = [examples[i] for i in train if trainable(data, i) is False]
    settings = Settings(clauselength=4, noise=math.ceil(NOISE * len(neg)), depth=DEPTH,
                        nodes=200_000, minpos=2)   # a node budget, no clock: the same on any load
    return Problem(kb, pos, neg, MODES, settings)


def learn_mil(prob: Problem):
    return learn(prob, library(LISTS), uncovered=math.ceil(UNCOVERED * len(prob.positives)))


def learn_aleph(prob: Problem) -> Theory:
    from dataclasses import replace
    return induce(replace(prob, settings=replace(prob.settings, clauselength=6,
                                                 nodes=5000)))


def _rates(data: AngleData, predicted: np.ndarray, test: np.ndarray) -> dict:
    truth = np.array([e.cls == "staircase" for e in data.examples])
    counts = Counts.of(truth[test], predicted[test])
    steps = {}
    for s in range(2, 8):
        for label, need in (("all", 0), ("3+ planes", 3)):
            idx = [i for i in test if data.examples[i].cls == "staircase"
                   and data.examples[i].steps == s and len(data.examples[i].planes) >= need]
            hit = int(predicted[idx].sum()) if idx else 0
            steps[f"{s}/{label}"] = (hit, len(idx))
    return {"counts": counts, "steps": steps}


def run(out: Path, scenes: int, folds: int, seed: int, cache: Path, executor=None,
        report: Report | None = None) -> dict:
    data = angle_dataset(scenes, seed, cache / f"angles-{scenes}-seed{seed}", executor)
    kb = knowledge_base(data)
    examples = atoms(data)
    truth = np.array([e.cls == "staircase" for e in data.examples])
    kfold = StratifiedKFold(folds, shuffle=True, random_state=seed)
    results = {"mil": [], "aleph": []}
    predicted = {"mil": np.zeros(len(truth), bool), "aleph": np.zeros(len(truth), bool)}
    for train, test in kfold.split(np.zeros((len(truth), 1)), truth):
        prob = problem(kb, data, train)
        theory_mil = learn_mil(prob).theory
        theory_aleph = learn_aleph(prob)
        for name, theory in (("mil", theory_mil), ("aleph", theory_aleph)):
            decided = theory.decision(kb, [examples[i] for i in test]) > 0
            predicted[name][test] = decided
            results[name].append(Counts.of(truth[test], decided))
    start, cpu = time.perf_counter(), time.process_time()
    final = learn_mil(problem(kb, data, np.arange(len(truth))))
    final_seconds, final_cpu = time.perf_counter() - start, time.process_time() - cpu
    agree = swi_agrees(data, final.theory, examples)
    outcome = {
        "examples": len(truth), "staircases": int(truth.sum()), "folds": folds,
        "seed": seed, "scenes": scenes,
        "mil": _summary(results["mil"], _rates(data, predicted["mil"], np.arange(len(truth)))),
        "aleph": _summary(results["aleph"],
                          _rates(data, predicted["aleph"], np.arange(len(truth)))),
        "program": [r.clause for r in final.theory.rules],
        "invented": list(final.invented), "learn_seconds": round(final_seconds, 3),
        "learn_cpu_seconds": round(final_cpu, 3), "exhausted": final.exhausted,
        "swi_agrees": agree,
    }
    if report is not None:
        _report(report, outcome, final.theory)
        steps = {name: {f"{s} steps": (hit / max(total, 1), 0.0) for s in range(2, 8)
                        for hit, total in [outcome[name]["steps"][f"{s}/3+ planes"]]}
                 for name in ("mil", "aleph")}
        plot_metric({"MIL": steps["mil"], "ALEPH-style": steps["aleph"]},
                    out / "recursion_steps.png", "staircases recognised (%)")
        report.image("recursion_steps.png", "Test-fold staircases (3+ planes) recognised, "
                     "by number of steps; trained on 2-4 steps")
    return outcome


def _summary(folds: list[Counts], rates: dict) -> dict:
    acc = [c.accuracy for c in folds]
    total = sum(folds, Counts())
    return {"accuracy": round(100 * float(np.mean(acc)), 2),
            "accuracy_std": round(100 * float(np.std(acc)), 2),
            "precision": round(100 * total.precision, 2), "recall": round(100 * total.recall, 2),
            "steps": {k: list(v) for k, v in rates["steps"].items()}}


def swi_agrees(data: AngleData, theory: Theory, examples: Sequence) -> bool | None:
    """Does SWI-Prolog, given the angle facts and the program, prove exactly the examples
    our engine says the program covers? (None: no ``swipl``.)"""
    swipl = shutil.which("swipl")
    if swipl is None:
        return None
    kb = knowledge_base(data)
    ours = set(np.flatnonzero(theory.decision(kb, examples) > 0).tolist())
    lines = [":- style_check(-singleton).", ":- dynamic angle/3."]
    lines += [format_term(Struct("angle", a)) + "." for a in data.angles]
    lines += [r.clause for r in theory.rules]
    lines += [f"ex({k}, {format_term(e)})." for k, e in enumerate(examples)]
    lines.append("main :- findall(E, (ex(E, X), once(call(X))), L), write(L), nl.")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "prog.pl"
        path.write_text("\n".join(lines) + "\n")
        out = subprocess.run([swipl, "-q", "-g", "main", "-t", "halt", str(path)],
                             capture_output=True, text=True, timeout=300, check=True)
    theirs = {int(v) for v in out.stdout.strip().strip("[]").split(",") if v}
    return theirs == ours


def _report(report: Report, outcome: dict, theory: Theory) -> None:
    report.heading("Recursion and predicate invention (angle-only data)")
    report.text(f"{outcome['examples']} objects from {outcome['scenes']} simulated arena "
                f"scenes (seed {outcome['seed']}), {outcome['staircases']} staircases; "
                f"{outcome['folds']}-fold cross-validation, the same folds for both learners; "
                f"both train on the 2-4 step staircases (at least 3 planes) and all other "
                "objects of the training part and are tested on everything.")
    report.table([[name, f"{outcome[name]['accuracy']} +- {outcome[name]['accuracy_std']}",
                   outcome[name]["precision"], outcome[name]["recall"]]
                  for name in ("mil", "aleph")],
                 ["learner", "accuracy %", "precision %", "recall %"])
    rows = []
    for s in range(2, 8):
        rows.append([s] + [f"{outcome[n]['steps'][f'{s}/{k}'][0]}/"
                           f"{outcome[n]['steps'][f'{s}/{k}'][1]}"
                           for n in ("mil", "aleph") for k in ("3+ planes", "all")])
    report.text("Staircases recognised in the test folds, by number of steps:")
    report.table(rows, ["steps", "MIL (3+ planes)", "MIL (all)", "ALEPH (3+ planes)",
                        "ALEPH (all)"])
    report.text(f"Program learned from all examples in {outcome['learn_seconds']} s "
                f"({outcome['learn_cpu_seconds']} CPU s) "
                f"(invented: {', '.join(outcome['invented']) or 'none'}; SWI-Prolog "
                f"agrees on every example: {outcome['swi_agrees']}):")
    report.rules(theory)
