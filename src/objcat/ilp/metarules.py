"""Metarules: the second-order clause templates of meta-interpretive learning.

A metarule is a clause whose predicate symbols may be variables, written as Metagol
writes them: ``metarule(Name, Existentials, Head, Body)`` with each literal a list
``[Pred, Arg1, ...]`` (``[P, A, B]`` is ``P(A, B)``), e.g. the chain rule
``metarule(chain, [P,Q,R], [P,A,B], [[Q,A,C],[R,C,B]])``. Variables in
``Existentials`` are what learning fills in: predicate symbols (in a predicate
position) and first-order constants (anywhere else, bound when the body is proved
against the background, as ``curry``'s bin). The other variables are universally
quantified. Arguments may be any term, so list metarules take examples apart:
``[P,[A,B,C|D]]`` is ``P([A,B,C|D])``. A ``metarule/3`` without a name is numbered.

``LIBRARY`` holds the usual ones (Cropper & Muggleton's names) and the list rules for
list-valued examples, ``read_metarules`` a user's file (errors as ``file:line:col``).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from objcat.errors import InputError
from objcat.prolog import Struct, Var, format_term, list_items, parse_text, term_vars


@dataclass(frozen=True)
class Metarule:
    """``head :- body`` with predicate variables; literals are (pred, args) pairs."""

    name: str
    existential: tuple[Var, ...]
    head: tuple[object, tuple]
    body: tuple[tuple[object, tuple], ...]

    @property
    def arity(self) -> int:
        return len(self.head[1])

    @property
    def predicate_vars(self) -> tuple[Var, ...]:
        preds = [self.head[0], *(p for p, _ in self.body)]
        return tuple(dict.fromkeys(p for p in preds if isinstance(p, Var)))

    @property
    def constants(self) -> tuple[Var, ...]:
        """Existential variables in argument positions: first-order constants."""
        preds = set(self.predicate_vars)
        return tuple(v for v in self.existential if v not in preds)

    def __str__(self) -> str:
        def lit(pred, args):
            return f"{format_term(pred)}({', '.join(format_term(a) for a in args)})"
        body = ", ".join(lit(p, a) for p, a in self.body)
        return f"{self.name}: {lit(*self.head)} :- {body}"


def _parse(text: str, source: str) -> list[Metarule]:
    rules = []
    for clause in parse_text(text, source):
        where = f"{source}:{clause.line}:{clause.col}"
        term = clause.term
        if isinstance(term, Struct) and term.functor == ":-" and len(term.args) == 1:
            continue                                   # directives (e.g. op/3) are skipped
        rules.append(metarule_from_term(term, where, f"m{len(rules) + 1}"))
    return rules


def metarule_from_term(term, where: str, default_name: str = "m") -> Metarule:
    """``metarule(Name, Subs, Head, Body)`` or ``metarule(Subs, Head, Body)``, checked."""
    if not (isinstance(term, Struct) and term.functor == "metarule" and len(term.args) in (3, 4)):
        raise InputError(where, f"expected metarule(Name, Existentials, Head, Body), got "
                         f"{format_term(term)}")
    args = term.args
    name = args[0] if len(args) == 4 else default_name
    if not isinstance(name, str):
        raise InputError(where, f"metarule name {format_term(name)} is not an atom")
    subs, head, body = args[-3:]
    subs_items = list_items(subs)
    if subs_items is None or not all(isinstance(v, Var) for v in subs_items):
        raise InputError(where, f"existentials {format_term(subs)} must be a list of "
                         "variables")
    head_lit = _literal(head, where, "head")
    body_items = list_items(body)
    if not body_items:
        raise InputError(where, f"body {format_term(body)} must be a non-empty list of "
                         "literals")
    body_lits = tuple(_literal(lit, where, "body literal") for lit in body_items)
    if not isinstance(head_lit[0], Var) or head_lit[0] not in subs_items:
        raise InputError(where, f"the head's predicate {format_term(head_lit[0])} must be "
                         "an existential variable")
    for pred, _ in body_lits:
        if isinstance(pred, Var) and pred not in subs_items:
            raise InputError(where, f"predicate variable {pred} is not in the existentials")
    used: dict = {}
    for pred, lit_args in (head_lit, *body_lits):
        term_vars(pred, used)
        for arg in lit_args:
            term_vars(arg, used)
    unused = [v for v in subs_items if v not in used]
    if unused:
        raise InputError(where, f"existential {unused[0]} does not occur in the metarule")
    return Metarule(name, tuple(subs_items), head_lit, body_lits)


def _literal(term, where: str, what: str) -> tuple[object, tuple]:
    items = list_items(term)
    if not items or not isinstance(items[0], Var | str):
        raise InputError(where, f"{what} {format_term(term)} must be a list "
                         "[Pred, Arg, ...] with a variable or atom as Pred")
    return items[0], tuple(items[1:])


def parse_metarules(text: str, source: str = "<metarules>") -> list[Metarule]:
    return _parse(text, source)


def read_metarules(path: str | os.PathLike[str]) -> list[Metarule]:
    """The metarules of a file (syntax errors and malformed metarules name file:line:col)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(path, "no such file") from None
    except UnicodeDecodeError as exc:
        raise InputError(path, f"not UTF-8 text ({exc.reason})") from None
    rules = _parse(text, str(path))
    if not rules:
        raise InputError(path, "no metarules in the file")
    return rules


LIBRARY_TEXT = """
metarule(identity, [P,Q], [P,A,B], [[Q,A,B]]).
metarule(inverse, [P,Q], [P,A,B], [[Q,B,A]]).
metarule(chain, [P,Q,R], [P,A,B], [[Q,A,C],[R,C,B]]).
metarule(tailrec, [P,Q], [P,A,B], [[Q,A,C],[P,C,B]]).
metarule(precon, [P,Q,R], [P,A,B], [[Q,A],[R,A,B]]).
metarule(postcon, [P,Q,R], [P,A,B], [[Q,A,B],[R,B]]).
metarule(curry, [P,Q,C], [P,A,B], [[Q,A,B,C]]).
metarule(conjunction, [P,Q,R], [P,A,B], [[Q,A,B],[R,A,B]]).
metarule(identity1, [P,Q], [P,A], [[Q,A]]).
metarule(curry1, [P,Q,C], [P,A], [[Q,A,C]]).
metarule(list_base, [P,Q], [P,[A,B,C]], [[Q,A,B,C]]).
metarule(list_tailrec, [P,Q], [P,[A,B,C|D]], [[Q,A,B,C],[P,[C|D]]]).
metarule(list_tailrec1, [P,Q], [P,[A,B,C|D]], [[Q,A,B,C],[P,[B,C|D]]]).
metarule(list_base2, [P,Q], [P,[A,B]], [[Q,A,B]]).
metarule(list_tailrec2, [P,Q], [P,[A,B|C]], [[Q,A,B],[P,[B|C]]]).
metarule(fork_curry, [P,Q,R,C,D], [P,A,B,E], [[Q,A,B,C],[R,A,E,D]]).
metarule(curry_ends, [P,Q,C], [P,A,B,E], [[Q,A,E,C]]).
"""
"""The library. ``list_base``/``list_tailrec`` are the paper's staircase recursion
(a window of three list elements, the next window starting at its last element),
``list_tailrec1`` slides the window by one element; ``fork_curry`` joins two binary
relations with constants on a shared first element (``p(A,B,C) :- angle(A,B,'90+-15'),
angle(A,C,'0+-15')``), ``curry_ends`` relates a window's ends (``p(A,B,C) :-
angle(A,C,'0+-15')``)."""

LIBRARY: dict[str, Metarule] = {m.name: m for m in parse_metarules(LIBRARY_TEXT, "library")}
DYADIC = ("identity", "inverse", "chain", "tailrec", "precon", "postcon", "curry")
LISTS = ("list_base", "list_tailrec", "list_tailrec1", "curry_ends", "fork_curry")


def library(names: Sequence[str], source: str = "--metarules") -> list[Metarule]:
    unknown = [n for n in names if n not in LIBRARY]
    if unknown:
        raise InputError(source, f"unknown metarule {unknown[0]!r} (library: "
                         f"{', '.join(LIBRARY)})")
    return [LIBRARY[n] for n in names]


def metarules_option(value: str | None, list_valued: bool) -> list[Metarule]:
    """``--metarules``: a file, or comma-separated library names; default: the list rules
    for list-valued examples, else the dyadic set."""
    if value is None:
        return library(LISTS if list_valued else DYADIC)
    if Path(value).exists() or os.sep in value or value.endswith(".pl"):
        return read_metarules(value)
    return library([n.strip() for n in value.split(",") if n.strip()])
