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
from objcat.ilp.theory import Theory
from objcat.prolog import Struct, indicator, make_list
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
    fails instead of raising; a theory whose class another rule's body calls (concept
    reuse: ``staircase(A) :- step_in(B,A), ...``) goes in as background, the others need
    not (adding a clause checks for recursion, the dearest part of building the base)."""
    kb = KnowledgeBase()
    for key in ARITY.items():
        kb.declare(key)
    for fact in facts:
        kb.add_fact(Struct(fact.pred, fact.args) if fact.args else fact.pred)
    called = {indicator(_goal(literal)) for theory in theories.values()
              for rule in theory.rules for literal in rule.body}
    for theory in theories.values():
        if theory.target in called:
            theory.add_to(kb)
    return kb


def _goal(literal):
    """The goal of a body literal (inside a negation)."""
    if isinstance(literal, Struct) and literal.functor in ("\\+", "not") and \
            len(literal.args) == 1:
        return literal.args[0]
    return literal


def score_candidates(kb: KnowledgeBase, theories: Mapping[str, Theory],
                     plane_ids: Sequence[Sequence[str]]) -> list[Verdict]:
    """Per candidate (a list of plane ids), its verdict under every theory.

    Coverage is the engine's (:meth:`KnowledgeBase.covers`: the head unified with each
    candidate, then the body literals joined in order), computed for all candidates at
    once and with the bindings after each body prefix kept, so rules that start alike
    (``member(B,A), member(C,A), angle(B,C,...)``), in one theory or across classes,
    share that work."""
    n = len(plane_ids)
    classes = list(theories)
    best = np.zeros((len(classes), n))
    fired = np.zeros((len(classes), n), dtype=np.int64)
    if n:
        rows = kb.intern_examples([Struct("candidate", (make_list(list(ids)),))
                                   for ids in plane_ids])
        tables: dict = {}
        for c, cls in enumerate(classes):
            theory = theories[cls]
            for k, rule in enumerate(theory.rules, 1):
                if indicator(rule.head) != theory.target or not rule.body:
                    continue  # ground facts restate training examples of other scenes
                quality = rule_quality(rule)
                covered = _covered(kb, rule, rows, tables) & (best[c] < quality)
                best[c, covered] = quality
                fired[c, covered] = k
    verdicts = []
    for i in range(n):
        scores = {cls: float(best[c, i]) for c, cls in enumerate(classes)}
        rules = {cls: int(fired[c, i]) for c, cls in enumerate(classes) if fired[c, i]}
        top = max(rules, key=lambda c: (scores[c], c)) if rules else None
        verdicts.append(Verdict(top, scores[top] if top else 0.0, scores, rules))
    return verdicts


def _covered(kb: KnowledgeBase, rule, rows: np.ndarray, tables: dict) -> np.ndarray:
    """Which candidates ``rule`` covers, reusing the bindings of its longest body prefix
    already solved (keyed by the head's arguments and the prefix's literals)."""
    args = rule.head.args if isinstance(rule.head, Struct) else ()
    body = tuple(rule.body)
    done = len(body)
    while done > 0 and (args, body[:done]) not in tables:
        done -= 1
    if (args, ()) not in tables:
        tables[(args, ())] = kb.head_table(rule.head, rows)
    table = tables[(args, body[:done])]
    for i in range(done, len(body)):
        if len(table):
            table = kb.join(table, body[i])
        tables[(args, body[:i + 1])] = table
    return table.covered(len(rows))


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
