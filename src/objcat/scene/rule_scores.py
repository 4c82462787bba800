"""Scoring plane-set candidates with learned theories, and keeping the best disjoint ones.

Every class's theory is evaluated on every candidate of a frame at once by the ILP
coverage engine (:class:`objcat.ilp.engine.KnowledgeBase`, the engine that learned the
rules and that agrees with SWI-Prolog on what a clause covers). A candidate's score for a
class is the training precision of the best rule that covers it, Laplace-corrected from
the rule's ``[Pos cover = P Neg cover = N]`` (:func:`objcat.scene.classify.rule_quality`:
``(P + 1) / (P + N + 2)``), so theories learned with noise do not all answer 1.0 and a
rule that covered 3 positives ranks below one that covered 300.

Overlaps are resolved greedily, highest score first: a candidate is kept when none of
its planes belongs to a candidate kept before, so each plane ends in at most one
detection.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from objcat.ilp.engine import KnowledgeBase
from objcat.ilp.terms import Struct, indicator, make_list
from objcat.ilp.theory import Theory
from objcat.relational.describe import ARITY
from objcat.relational.facts import FactBase
from objcat.scene.classify import rule_quality


@dataclass(frozen=True)
class Verdict:
    """The best class of one candidate: its score, and per class the best rule's score
    and number (1-based in that class's theory; 0 and 0.0 when no rule covers)."""

    cls: str | None
    score: float
    scores: dict[str, float]
    rules: dict[str, int]


def knowledge_base(facts: FactBase, theories: Mapping[str, Theory]) -> KnowledgeBase:
    """A frame's facts and every theory as one knowledge base. Every predicate of the
    description is declared, so a rule over a relation the frame happens not to have
    fails instead of raising; the theories go in too, since one class's rules may use
    another class (concept reuse)."""
    kb = KnowledgeBase()
    for key in ARITY.items():
        kb.declare(key)
    for fact in facts:
        kb.add_fact(Struct(fact.pred, fact.args) if fact.args else fact.pred)
    for theory in theories.values():
        theory.add_to(kb)
    return kb


def score_candidates(kb: KnowledgeBase, theories: Mapping[str, Theory],
                     plane_ids: Sequence[Sequence[str]]) -> list[Verdict]:
    """Per candidate (a list of plane ids), its verdict under every theory."""
    n = len(plane_ids)
    classes = list(theories)
    best = np.zeros((len(classes), n))
    fired = np.zeros((len(classes), n), dtype=np.int64)
    if n:
        for c, cls in enumerate(classes):
            theory = theories[cls]
            rows = kb.intern_examples([Struct(cls, (make_list(list(ids)),))
                                       for ids in plane_ids])
            for k, rule in enumerate(theory.rules, 1):
                if indicator(rule.head) != theory.target:
                    continue
                quality = rule_quality(rule)
                todo = best[c] < quality
                if not todo.any():
                    continue
                covered = np.flatnonzero(todo)[kb.covers(rule.head, rule.body, rows[todo])]
                best[c, covered] = quality
                fired[c, covered] = k
    verdicts = []
    for i in range(n):
        scores = {cls: float(best[c, i]) for c, cls in enumerate(classes)}
        rules = {cls: int(fired[c, i]) for c, cls in enumerate(classes) if fired[c, i]}
        top = max(rules, key=lambda c: (scores[c], c)) if rules else None
        verdicts.append(Verdict(top, scores[top] if top else 0.0, scores, rules))
    return verdicts


def resolve_overlaps(members: Sequence[Sequence[int]], scores: Sequence[float],
                     min_score: float = 0.0) -> list[int]:
    """Positions of the candidates kept: highest score first (ties: more planes first,
    then the earlier candidate), each kept only if it shares no plane with one kept
    before and scores more than ``min_score``."""
    order = sorted(range(len(members)), key=lambda i: (-scores[i], -len(members[i]), i))
    used: set[int] = set()
    kept = []
    for i in order:
        if scores[i] <= min_score or used.intersection(members[i]):
            continue
        kept.append(i)
        used.update(members[i])
    return kept
