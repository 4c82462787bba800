"""Ground facts as Python values: what the describer produces and the learner consumes.

A :class:`Fact` is ``(pred, args)`` with args made of atoms (``str``), integers and
plane sets (tuples of atoms), e.g. ``Fact("angle", ("pl00_1", "pl00_2", "90+-15"))``.
A :class:`FactBase` keeps facts in order, indexes them by predicate, and converts to and
from Prolog text and JSON, so Python and Prolog always see the same facts.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from typing import NamedTuple

from objcat.errors import InputError
from objcat.prolog import NIL, PString, Struct, Var, format_term, list_items, make_list, read_file


class Fact(NamedTuple):
    pred: str
    args: tuple

    @property
    def arity(self) -> int:
        return len(self.args)

    def to_prolog(self) -> str:
        return format_term(fact_term(self)) + "."

    def matches(self, pattern: tuple) -> bool:
        """True when every non-None entry of ``pattern`` equals the argument there."""
        return len(pattern) == len(self.args) and all(
            p is None or p == a for p, a in zip(pattern, self.args, strict=True))


class FactBase:
    """An ordered collection of ground facts with a per-predicate index."""

    def __init__(self, facts: Iterable[Fact] = ()):
        self._by_pred: dict[tuple[str, int], list[Fact]] = {}
        self._seen: set[Fact] = set()
        self.extend(facts)

    def add(self, pred: str, *args: object) -> None:
        self.append(Fact(pred, tuple(args)))

    def append(self, fact: Fact) -> None:
        if fact not in self._seen:  # a fact base is a set: Prolog would answer twice
            self._seen.add(fact)
            self._by_pred.setdefault((fact.pred, fact.arity), []).append(fact)

    def extend(self, facts: Iterable[Fact]) -> None:
        for fact in facts:
            self.append(fact)

    def __iter__(self) -> Iterator[Fact]:
        """Facts grouped by predicate (first-seen order), as Prolog wants them."""
        for group in self._by_pred.values():
            yield from group

    def __len__(self) -> int:
        return len(self._seen)

    def __contains__(self, fact: object) -> bool:
        return fact in self._seen

    def __eq__(self, other: object) -> bool:
        return isinstance(other, FactBase) and self._seen == other._seen

    def signatures(self) -> list[tuple[str, int]]:
        return list(self._by_pred)

    def get(self, pred: str, *pattern: object) -> list[Fact]:
        """Facts of ``pred``; with a pattern (None = any) only those matching it."""
        facts = [f for (p, _), group in self._by_pred.items() if p == pred for f in group]
        return [f for f in facts if f.matches(pattern)] if pattern else facts

    def value(self, pred: str, *args: object) -> object:
        """The last argument of the one fact ``pred(args..., X)``, None if there is none."""
        found = self.get(pred, *args, None)
        return found[0].args[-1] if found else None

    def to_prolog(self) -> str:
        return "".join(f.to_prolog() + "\n" for f in self)

    def to_json(self) -> list:
        return [[f.pred, [list(a) if isinstance(a, tuple) else a for a in f.args]]
                for f in self]

    @classmethod
    def from_json(cls, data: list, source: str = "facts") -> FactBase:
        try:
            return cls(Fact(str(p), tuple(tuple(a) if isinstance(a, list) else a for a in args))
                       for p, args in data)
        except (TypeError, ValueError) as exc:
            raise InputError(source, f"malformed fact list ({exc})") from None


def fact_term(fact: Fact) -> object:
    """The Prolog term of a fact (plane sets, tuples, become lists)."""
    if not fact.args:
        return fact.pred
    return Struct(fact.pred, tuple(make_list(a) if isinstance(a, tuple) else a
                                   for a in fact.args))


def fact_from_term(term: object, source: str = "<text>") -> Fact:
    """A ground Prolog term as a Fact (lists become tuples); InputError otherwise."""
    if isinstance(term, str) and not isinstance(term, PString):
        return Fact(term, ())
    if not isinstance(term, Struct) or term.functor in (":-", "?-"):
        raise InputError(source, f"not a fact: {term}")
    return Fact(term.functor, tuple(_ground(a, source) for a in term.args))


def _ground(value: object, source: str) -> object:
    items = list_items(value) if isinstance(value, Struct) or value == NIL else None
    if items is not None:
        return tuple(_ground(v, source) for v in items)
    if isinstance(value, Var | Struct | PString):
        raise InputError(source, f"fact argument is not an atom, number or list: {value}")
    return value


def read_facts(path: str | os.PathLike[str]) -> FactBase:
    """Read back a fact base written by :meth:`FactBase.to_prolog` (directives skipped)."""
    return FactBase(fact_from_term(c.term, f"{path}:{c.line}:{c.col}")
                    for c in read_file(path)
                    if not (isinstance(c.term, Struct) and c.term.functor == ":-"))
