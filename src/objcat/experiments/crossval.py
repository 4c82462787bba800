"""One-vs-rest stratified k-fold cross-validation of the rule learner (paper's Tables 1-4).

For each class, the examples of that class are positives and all others negatives; the
folds are stratified on that split (scikit-learn's ``StratifiedKFold``, or
``StratifiedGroupKFold`` when a group such as the scene must not be cut, so that no scene
lends planes to both sides). Each (class, fold) is one task: learn on the other folds,
classify the held-out fold; tasks run on any :class:`~objcat.parallel.Executor` and give
the same numbers on each. Per class: accuracy, precision and recall as the mean (and
standard deviation) over folds, the number of general rules per theory and their mean
compression ``P - N - L + 1`` (P, N: training examples covered; L: literals with head);
the ground facts ALEPH keeps for single positives no clause generalises are left out of
both, as they only restate training examples.
A fold in which nothing is predicted positive has no precision and is left out of that
mean (likewise recall for a fold without positives).
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from objcat.errors import InputError
from objcat.experiments.problems import Problems, atoms
from objcat.ilp import Theory
from objcat.parallel import Executor


@dataclass(frozen=True)
class Counts:
    tp: int = 0
    fp: int = 0
    tn: int = 0
    fn: int = 0

    @classmethod
    def of(cls, truth: np.ndarray, predicted: np.ndarray) -> Counts:
        truth, predicted = np.asarray(truth, bool), np.asarray(predicted, bool)
        return cls(int(np.sum(truth & predicted)), int(np.sum(~truth & predicted)),
                   int(np.sum(~truth & ~predicted)), int(np.sum(truth & ~predicted)))

    def __add__(self, other: Counts) -> Counts:
        return Counts(self.tp + other.tp, self.fp + other.fp, self.tn + other.tn,
                      self.fn + other.fn)

    @property
    def accuracy(self) -> float:
        total = self.tp + self.fp + self.tn + self.fn
        return (self.tp + self.tn) / total if total else float("nan")

    @property
    def precision(self) -> float:
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else float("nan")

    @property
    def recall(self) -> float:
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else float("nan")


@dataclass(frozen=True)
class FoldResult:
    cls: str
    fold: int
    counts: Counts
    theory: Theory
    seconds: float

    @property
    def compressions(self) -> list[int]:
        return [compression(r) for r in self.theory.general_rules]


@contextmanager
def running(executor: Executor | None) -> Iterator[Executor]:
    """``executor`` (in-process when None) for the block; the Executor is re-entrant, so
    one that already runs is reused and left running."""
    with executor or Executor() as started:
        yield started


def compression(rule) -> int:
    """ALEPH's compression of a rule on its training cover: P - N - L + 1."""
    return (rule.pos or 0) - (rule.neg or 0) - (1 + len(rule.body)) + 1


def learn_and_test(task: tuple[str, int, np.ndarray, np.ndarray], problems: Problems
                   ) -> FoldResult:
    """Learn ``cls`` on the train indices, classify the test indices (an executor task)."""
    cls, fold, train, test = task
    start = time.perf_counter()
    kb = problems.knowledge_base()
    examples = atoms(cls, problems.sets)
    labels = np.array([lab == cls for lab in problems.labels])
    model = problems.classifier(cls, kb)
    model.fit([examples[i] for i in train], labels[train])
    predicted = model.predict([examples[i] for i in test]) if len(test) else np.zeros(0, bool)
    return FoldResult(cls, fold, Counts.of(labels[test], predicted), model.theory_,
                      time.perf_counter() - start)


def splits(labels: Sequence[str], cls: str, folds: int, seed: int,
           groups: Sequence[str] | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
    """Stratified (and, with ``groups``, group-respecting) folds of the one-vs-rest split."""
    from sklearn.model_selection import StratifiedGroupKFold, StratifiedKFold

    y = np.array([lab == cls for lab in labels])
    smallest = min(int(y.sum()), int((~y).sum()))
    if folds < 2:
        raise InputError("--folds", f"must be >= 2, got {folds}")
    if smallest < folds:
        raise InputError("--folds", f"class {cls!r} has {smallest} examples on one side of "
                         f"one-vs-rest; need at least {folds} for {folds} folds")
    x = np.zeros((len(y), 1))
    if groups is None:
        kfold = StratifiedKFold(folds, shuffle=True, random_state=seed)
        return [(tr, te) for tr, te in kfold.split(x, y)]
    distinct = len(set(groups))
    if distinct < folds:
        raise InputError("--folds", f"{distinct} groups cannot make {folds} folds")
    kfold = StratifiedGroupKFold(folds, shuffle=True, random_state=seed)
    return [(tr, te) for tr, te in kfold.split(x, y, np.asarray(groups))]


@dataclass
class ClassSummary:
    accuracy: float
    accuracy_std: float
    precision: float
    precision_std: float
    recall: float
    recall_std: float
    rules: float
    compression: float
    counts: Counts

    def to_dict(self, percent: bool = True) -> dict:
        scale = 100.0 if percent else 1.0
        out = {k: _round(getattr(self, k) * scale) for k in
               ("accuracy", "precision", "recall", "accuracy_std", "precision_std",
                "recall_std")}
        out.update(rules=_round(self.rules), compression=_round(self.compression),
                   **vars(self.counts))
        return out


@dataclass
class CrossValidation:
    classes: dict[str, ClassSummary]
    folds: list[FoldResult] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def mean(self) -> dict[str, float]:
        return {k: float(np.nanmean([getattr(s, k) for s in self.classes.values()]))
                for k in ("accuracy", "precision", "recall")}

    def to_dict(self) -> dict:
        """The ``--json`` output: accuracy, precision and recall in percent."""
        return {"classes": {c: s.to_dict() for c, s in self.classes.items()},
                "mean": {k: _round(v * 100) for k, v in self.mean.items()},
                "seconds": round(self.seconds, 3)}


def _round(value: float) -> float | None:
    return None if np.isnan(value) else round(float(value), 2)


def _mean_std(values: list[float]) -> tuple[float, float]:
    arr = np.array(values, dtype=float)
    arr = arr[~np.isnan(arr)]
    if not len(arr):
        return float("nan"), float("nan")
    return float(arr.mean()), float(arr.std(ddof=1)) if len(arr) > 1 else 0.0


def summarise(results: Sequence[FoldResult]) -> dict[str, ClassSummary]:
    out = {}
    for cls in dict.fromkeys(r.cls for r in results):
        mine = [r for r in results if r.cls == cls]
        stats = {k: _mean_std([getattr(r.counts, k) for r in mine])
                 for k in ("accuracy", "precision", "recall")}
        comps = [c for r in mine for c in r.compressions]
        total = Counts()
        for r in mine:
            total = total + r.counts
        out[cls] = ClassSummary(stats["accuracy"][0], stats["accuracy"][1],
                                stats["precision"][0], stats["precision"][1],
                                stats["recall"][0], stats["recall"][1],
                                float(np.mean([len(r.theory.general_rules) for r in mine])),
                                float(np.mean(comps)) if comps else float("nan"), total)
    return out


def crossvalidate(problems: Problems, classes: Sequence[str], folds: int = 10, seed: int = 0,
                  groups: Sequence[str] | None = None, executor: Executor | None = None
                  ) -> CrossValidation:
    """k-fold one-vs-rest cross-validation of every class in ``classes``."""
    start = time.perf_counter()
    for cls in classes:
        if cls not in problems.labels:
            raise InputError("--classes", f"no examples of class {cls!r} (classes: "
                             f"{', '.join(sorted(set(problems.labels)))})")
    tasks = [(cls, k, train, test) for cls in classes
             for k, (train, test) in enumerate(splits(problems.labels, cls, folds, seed,
                                                      groups))]
    with running(executor) as ex:
        results = ex.map(learn_and_test, tasks, ex.share(problems), desc="folds")
    return CrossValidation(summarise(results), results, time.perf_counter() - start)


def learn_theories(problems: Problems, classes: Sequence[str],
                   executor: Executor | None = None) -> dict[str, Theory]:
    """One theory per class learned on every example (the rules a report prints)."""
    everything = np.arange(len(problems.labels))
    tasks = [(cls, 0, everything, everything[:0]) for cls in classes]
    with running(executor) as ex:
        results = ex.map(learn_and_test, tasks, ex.share(problems), desc="theories")
    return {r.cls: r.theory for r in results}
