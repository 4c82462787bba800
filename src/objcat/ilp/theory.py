"""Learned rules and theories, written as Prolog that any Prolog (and we) read back.

A theory file is plain Prolog: one clause per rule, each preceded by ALEPH's comment
``% [Rule k] [Pos cover = P Neg cover = N]``; a header comment names the target. Reading
it back restores the counts from those comments (a hand-written rule file without them
still reads, with unknown counts).
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from objcat.errors import InputError
from objcat.ilp.engine import KnowledgeBase
from objcat.io.atomic import atomic_write_text
from objcat.io.files import read_text
from objcat.prolog import (
    Struct,
    Var,
    conjuncts,
    format_clause,
    format_term,
    indicator,
    parse_text,
    substitute,
    term_vars,
    var_name,
)

_RULE_COMMENT = re.compile(r"%\s*\[Rule (\d+)\]\s*\[Pos cover = (\d+) Neg cover = (\d+)\]")


@dataclass(frozen=True)
class Rule:
    head: object
    body: tuple
    pos: int | None = None
    neg: int | None = None

    @classmethod
    def make(cls, head, body: Sequence = ()) -> Rule:
        """A rule with its variables renamed A, B, ... (as printed and as read back)."""
        names: dict = {}
        for term in (head, *body):
            term_vars(term, names)
        mapping = {v: Var(var_name(k)) for k, v in enumerate(names)}
        return cls(substitute(head, mapping), tuple(substitute(b, mapping) for b in body))

    def with_cover(self, pos: int, neg: int) -> Rule:
        return replace(self, pos=pos, neg=neg)

    @property
    def clause(self) -> str:
        return format_clause(self.head, self.body)

    def __str__(self) -> str:
        return self.clause


@dataclass(frozen=True)
class Theory:
    target: tuple[str, int]
    rules: tuple[Rule, ...]
    nodes: int = 0
    good: tuple[Rule, ...] = ()
    """With ALEPH's ``set(good, true)``: every clause that became a search's best, with
    its counts on that search's examples (``goodfile`` writes them)."""
    cache_hits: int = 0
    """With ``set(caching, true)``: clause coverages answered from the cache
    (:mod:`objcat.ilp.cache`), and ``cache_proofs`` those proved and stored."""
    cache_proofs: int = 0

    @property
    def general_rules(self) -> tuple[Rule, ...]:
        """The rules with a body: without the ground facts ALEPH keeps for single
        positives no clause generalises (they only restate training examples)."""
        return tuple(r for r in self.rules if r.body)

    def to_prolog(self) -> str:
        lines = [f"% objcat theory for {self.target[0]}/{self.target[1]}"]
        for k, rule in enumerate(self.rules, 1):
            lines.append(f"% {cover_line(k, rule)}")
            lines.append(rule.clause)
        return "\n".join(lines) + "\n"

    def write(self, path: str | os.PathLike[str]) -> None:
        atomic_write_text(path, self.to_prolog())

    def add_to(self, kb: KnowledgeBase) -> None:
        """Use this theory as background knowledge (e.g. ``step`` for ``staircase``)."""
        for rule in self.rules:
            kb.add_clause(rule.head, rule.body)

    @property
    def needs_sld(self) -> bool:
        """Recursive, with clauses of invented (helper) predicates, or with heads that
        take lists apart: answered by depth-bounded SLD resolution, not by joins."""
        for rule in self.rules:
            if indicator(rule.head) != self.target:
                return True
            args = rule.head.args if isinstance(rule.head, Struct) else ()
            if any(not isinstance(a, Var) and term_vars(a) for a in args):
                return True
            if any(isinstance(lit, Struct | str) and indicator(lit) == self.target
                   for lit in rule.body):
                return True
        return False

    def decision(self, kb: KnowledgeBase, examples: Sequence) -> np.ndarray:
        """Per example, the number (1-based) of the first rule that covers it, 0 if none."""
        result = np.zeros(len(examples), dtype=np.int64)
        if not len(examples):
            return result
        if self.needs_sld or any(indicator(lit) in kb.recursive for r in self.rules
                                 for lit in r.body if isinstance(lit, Struct | str)):
            return self._sld_decision(kb, examples, result)
        rows = kb.intern_examples(examples)
        for k, rule in enumerate(self.rules, 1):
            if indicator(rule.head) != self.target:
                continue
            todo = result == 0
            if not todo.any():
                break
            covered = kb.covers(rule.head, rule.body, rows[todo])
            idx = np.flatnonzero(todo)[covered]
            result[idx] = k
        return result


    def _sld_decision(self, kb: KnowledgeBase, examples: Sequence,
                      result: np.ndarray) -> np.ndarray:
        from objcat.ilp.sld import proves_with
        prover = kb.prover([(r.head, r.body) for r in self.rules])
        for i, atom in enumerate(examples):
            for k, rule in enumerate(self.rules, 1):
                if indicator(rule.head) == self.target and \
                        proves_with(prover, (rule.head, rule.body), atom):
                    result[i] = k
                    break
        return result


def cover_line(k: int, rule: Rule) -> str:
    pos = "?" if rule.pos is None else rule.pos
    neg = "?" if rule.neg is None else rule.neg
    return f"[Rule {k}] [Pos cover = {pos} Neg cover = {neg}]"


def parse_theory(text: str, source: str = "<theory>") -> list[Theory]:
    """Theories in a rules file, one per head predicate, in the order they appear."""
    counts = [(int(p), int(n)) for _, p, n in _RULE_COMMENT.findall(text)]
    clauses = [c for c in parse_text(text, source)
               if not (isinstance(c.term, Struct) and c.term.functor == ":-"
                       and len(c.term.args) == 1)]
    use_counts = len(counts) == len(clauses)
    by_target: dict[tuple[str, int], list[Rule]] = {}
    for k, clause in enumerate(clauses):
        term = clause.term
        if isinstance(term, Struct) and term.functor == ":-" and len(term.args) == 2:
            head, body = term.args[0], tuple(conjuncts(term.args[1]))
        else:
            head, body = term, ()
        if not isinstance(head, Struct | str) or isinstance(head, int | float):
            raise InputError(f"{source}:{clause.line}:{clause.col}",
                             f"{format_term(head)} is not a clause head")
        pos, neg = counts[k] if use_counts else (None, None)
        by_target.setdefault(indicator(head), []).append(Rule(head, body, pos, neg))
    return [Theory(t, tuple(r)) for t, r in by_target.items()]


def read_theory(path: str | os.PathLike[str]) -> list[Theory]:
    text = read_text(path, "rules file")
    theories = parse_theory(text, str(path))
    if not theories:
        raise InputError(path, "no rules in the file")
    return theories
