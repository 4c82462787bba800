"""scikit-learn style estimators over the ILP learner.

``RuleClassifier`` learns one target predicate from examples (ground atoms) labelled
True/False; ``OneVsRestRules`` learns one theory per class from argument terms (e.g.
plane-set lists) labelled with class names, as the paper does. Parameters live in
``__init__`` and are not changed by ``fit``, so ``sklearn.base.clone`` and model-selection
tools work; learned state ends in ``_``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

from objcat.errors import InputError
from objcat.ilp.engine import KnowledgeBase
from objcat.ilp.learner import induce
from objcat.ilp.multiclass import example_atom as _atom
from objcat.ilp.multiclass import most_precise
from objcat.ilp.problem import Mode, Problem, add_clause_term, parse_mode
from objcat.ilp.settings import SEARCH_PARAMS, Settings
from objcat.ilp.theory import Theory


def _knowledge_base(background) -> KnowledgeBase:
    if isinstance(background, KnowledgeBase):
        return background
    kb = KnowledgeBase()
    for clause in background or ():
        add_clause_term(kb, clause)
    return kb


_ALEPH = Settings()  # the parameters' defaults: ALEPH's, from the one settings table


class _RuleSearch(ClassifierMixin, BaseEstimator):
    """The parameters both estimators share: the background, the language and ALEPH's
    search settings (defaults from the one settings table); scikit-learn reads them from
    this ``__init__``'s signature."""

    def __init__(self, background=None, modes=(), determinations=(), i=_ALEPH.i,
                 clauselength=_ALEPH.clauselength, noise=_ALEPH.noise, minpos=_ALEPH.minpos,
                 minacc=_ALEPH.minacc, nodes=_ALEPH.nodes, evalfn=_ALEPH.evalfn,
                 search=_ALEPH.search, intervals=_ALEPH.intervals):
        self.background = background
        self.modes = modes
        self.determinations = determinations
        self.intervals = intervals
        self.i = i
        self.clauselength = clauselength
        self.noise = noise
        self.minpos = minpos
        self.minacc = minacc
        self.nodes = nodes
        self.evalfn = evalfn
        self.search = search


class RuleClassifier(_RuleSearch):
    """ALEPH-style rule learner for one target; ``X`` holds ground target atoms."""

    def settings(self) -> Settings:
        return Settings().with_("RuleClassifier", **_search_params(self),
                                intervals=self.intervals)

    def fit(self, X: Sequence, y: Sequence, on_event=None) -> RuleClassifier:
        y = np.asarray(y, dtype=bool)
        if len(X) != len(y):
            raise InputError("fit", f"{len(X)} examples but {len(y)} labels")
        self.kb_ = _knowledge_base(self.background)
        problem = Problem(self.kb_, [x for x, t in zip(X, y, strict=True) if t],
                          [x for x, t in zip(X, y, strict=True) if not t], self.modes,
                          self.settings(), self.determinations, "RuleClassifier")
        self.theory_ = induce(problem, on_event)
        self.classes_ = np.array([False, True])
        return self

    def decision(self, X: Sequence) -> np.ndarray:
        """Per example, the 1-based number of the first covering rule (0: none covers)."""
        return self.theory_.decision(self.kb_, list(X))

    def predict(self, X: Sequence) -> np.ndarray:
        return self.decision(X) > 0


def _with_head(modes: Sequence, name: str) -> list[Mode]:
    out = []
    for mode in modes:
        mode = mode if isinstance(mode, Mode) else parse_mode(mode)
        out.append(Mode(True, mode.recall, name, mode.args) if mode.head else mode)
    return out


def _determinations_for(determinations: Sequence, modes: Sequence, name: str) -> list:
    """The template's determinations with its head predicate renamed to ``name``."""
    heads = {m.name for m in (m if isinstance(m, Mode) else parse_mode(m) for m in modes)
             if m.head}
    return [((name, h[1]) if h[0] in heads else h, b) for h, b in determinations]


class OneVsRestRules(_RuleSearch):
    """One theory per class; ``X`` holds each example's argument terms (tuple or term).

    The modeh in ``modes`` is a template: its predicate name is replaced by each class
    name (in ``determinations`` too). An example takes the class whose covering rule was
    most precise on the training data (Laplace estimate of its counts); an example no rule
    covers gets ``None``.
    """

    def fit(self, X: Sequence, y: Sequence, on_event=None) -> OneVsRestRules:
        labels = [str(v) for v in y]
        self.kb_ = _knowledge_base(self.background)
        self.classes_ = np.array(sorted(set(labels)))
        self.theories_: dict[str, Theory] = {}
        params = _search_params(self)
        for cls in self.classes_:
            atoms = [_atom(cls, x) for x in X]
            model = RuleClassifier(self.kb_, _with_head(self.modes, cls),
                                   _determinations_for(self.determinations, self.modes, cls),
                                   **params, intervals=self.intervals)
            model.fit(atoms, [lab == cls for lab in labels], on_event)
            self.theories_[cls] = model.theory_
        return self

    def predict(self, X: Sequence) -> np.ndarray:
        return most_precise(self.theories_, self.kb_, list(X))


def _search_params(estimator) -> dict:
    """The ALEPH settings an estimator holds (scikit-learn wants them as named parameters)."""
    return {name: getattr(estimator, name) for name in SEARCH_PARAMS}

