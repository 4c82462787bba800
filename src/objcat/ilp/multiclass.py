"""One ordered theory for all classes (``--multiclass``): a decision list over rules.

The paper learns one theory per class (one-vs-rest): an example may be claimed by
several classes or by none. Its proposed extension is a single theory for every class.
Ours is a decision list built from the one-vs-rest theories' rules, the CN2 way: rules
are taken one after another, each time the one with the best Laplace precision
``(P+1)/(P+N+2)`` on the training examples that no earlier rule fired on (P: those of
its class, N: of any other class; ties: more P, then class and rule order); the examples
it fires on are removed; a last clause gives the class most common among the examples
no rule fired on. The first rule that fires decides, so every example gets exactly one
class. Written as Prolog, ``class_of(A, box) :- <box rule body>.`` in that order and a
default ``class_of(_, C).``: ``once(class_of(X, C))`` in SWI-Prolog answers what
:meth:`DecisionList.predict` answers (tested).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from objcat.ilp.engine import KnowledgeBase
from objcat.ilp.theory import Rule, Theory
from objcat.io.atomic import atomic_write_text
from objcat.prolog import Struct, Var, format_clause, indicator

PREDICATE = "class_of"
"""Head predicate of a written decision list: ``class_of(Example, Class)``."""


@dataclass(frozen=True)
class Entry:
    """One decision-list rule: the class it gives, the class theory it came from, and
    its counts on the training examples left when it was taken."""

    cls: str
    rule: Rule
    pos: int
    neg: int

    @property
    def laplace(self) -> float:
        return (self.pos + 1) / (self.pos + self.neg + 2)


@dataclass(frozen=True)
class DecisionList:
    entries: tuple[Entry, ...]
    default: str
    theories: Mapping[str, Theory]
    """The class theories the rules come from (their helper clauses prove invented or
    recursive predicates)."""

    def rules_per_class(self) -> dict[str, int]:
        """General rules (with a body) the list keeps, per class."""
        out = {cls: 0 for cls in self.theories}
        for e in self.entries:
            if e.rule.body:
                out[e.cls] += 1
        return out

    def predict(self, kb: KnowledgeBase, args: Sequence) -> np.ndarray:
        """The class of each example (head-argument term, e.g. a plane-set list)."""
        out = np.full(len(args), self.default, dtype=object)
        todo = np.ones(len(args), dtype=bool)
        for entry in self.entries:
            if not todo.any():
                break
            idx = np.flatnonzero(todo)
            fired = rule_cover(kb, self.theories[entry.cls], entry.rule,
                               [args[i] for i in idx])
            out[idx[fired]] = entry.cls
            todo[idx[fired]] = False
        return out

    def clauses(self) -> list[str]:
        """The entries as ``class_of(A, C) :- Body.`` clauses, in order."""
        return [format_clause(Struct(PREDICATE, (*_head_args(e.rule.head), e.cls)), e.rule.body)
                for e in self.entries]

    def to_prolog(self) -> str:
        lines = [f"% objcat multi-class theory {PREDICATE}/2: the first clause that fires "
                 "decides (once/1)"]
        for k, (e, clause) in enumerate(zip(self.entries, self.clauses(), strict=True), 1):
            lines.append(f"% [Rule {k}] [Pos cover = {e.pos} Neg cover = {e.neg}] "
                         f"[Class {e.cls}]")
            lines.append(clause)
        lines.append(f"% [Rule {len(self.entries) + 1}] default [Class {self.default}]")
        lines.append(format_clause(Struct(PREDICATE, (Var("_"), self.default))))
        helpers = [r for t in self.theories.values() for r in t.rules
                   if indicator(r.head) != t.target]
        if helpers:
            lines.append("% helper clauses of the class theories")
            lines.extend(r.clause for r in helpers)
        return "\n".join(lines) + "\n"

    def write(self, path: str | os.PathLike[str]) -> None:
        atomic_write_text(path, self.to_prolog())


def _head_args(head) -> tuple:
    return head.args if isinstance(head, Struct) else ()


def example_atom(cls: str, arg) -> Struct:
    """The target atom ``cls(arg)`` (or ``cls(a1, a2, ...)`` for a tuple of arguments)."""
    return Struct(str(cls), tuple(arg) if isinstance(arg, tuple | list) else (arg,))


def rule_cover(kb: KnowledgeBase, theory: Theory, rule: Rule, args: Sequence) -> np.ndarray:
    """Which examples ``rule`` (one clause of ``theory``) fires on, with the theory's
    helper clauses (invented predicates) but none of its other target clauses."""
    if not len(args):
        return np.zeros(0, dtype=bool)
    helpers = tuple(r for r in theory.rules if indicator(r.head) != theory.target)
    single = Theory(theory.target, (rule, *helpers))
    return single.decision(kb, [example_atom(theory.target[0], a) for a in args]) > 0


def order_rules(theories: Mapping[str, Theory], kb: KnowledgeBase, args: Sequence,
                labels: Sequence[str]) -> DecisionList:
    """The decision list of the class ``theories`` on training examples ``args`` with
    class ``labels`` (the examples the theories were learned on)."""
    labels_arr = np.array([str(v) for v in labels], dtype=object)
    candidates: list[tuple[str, Rule, np.ndarray, np.ndarray]] = []
    for cls in sorted(theories):
        theory = theories[cls]
        mine = labels_arr == cls
        for rule in theory.rules:
            if indicator(rule.head) != theory.target:
                continue
            fired = rule_cover(kb, theory, rule, args)
            candidates.append((cls, rule, fired & mine, fired & ~mine))
    left = np.ones(len(labels_arr), dtype=bool)
    entries: list[Entry] = []
    taken = [False] * len(candidates)
    while True:
        best, key = -1, None
        for k, (_, _, pos, neg) in enumerate(candidates):
            if taken[k]:
                continue
            p, n = int(np.sum(pos & left)), int(np.sum(neg & left))
            if p == 0:
                continue
            score = ((p + 1) / (p + n + 2), p)
            if key is None or score > key:
                best, key = k, score
        if key is None:
            break
        cls, rule, pos, neg = candidates[best]
        taken[best] = True
        entries.append(Entry(cls, rule, int(np.sum(pos & left)), int(np.sum(neg & left))))
        left &= ~(pos | neg)
    rest = labels_arr[left] if left.any() else labels_arr
    values, counts = np.unique(rest.astype(str), return_counts=True)
    default = str(values[np.argmax(counts)]) if len(values) else ""
    return DecisionList(tuple(entries), default, dict(theories))


def most_precise(theories: Mapping[str, Theory], kb: KnowledgeBase, args: Sequence
                 ) -> np.ndarray:
    """One-vs-rest combined: per example, the class whose first covering rule has the best
    Laplace estimate of its training counts (``None``: no class covers it)."""
    best = np.full(len(args), -1.0)
    out = np.full(len(args), None, dtype=object)
    for cls, theory in theories.items():
        rules = theory.decision(kb, [example_atom(cls, x) for x in args])
        quality = np.array([-1.0] + [((r.pos or 0) + 1) / ((r.pos or 0) + (r.neg or 0) + 2)
                                     for r in theory.rules])[rules]
        better = (rules > 0) & (quality > best)
        best[better] = quality[better]
        out[better] = cls
    return out
