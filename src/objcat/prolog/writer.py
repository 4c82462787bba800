"""Prolog text of terms: what SWI-Prolog reads back as the same term.

One writer for every file objcat writes (fact bases, ALEPH ``.b/.f/.n`` files, learned
theories). Atoms are bare when they read back as the same atom (``pl00_3``, ``+``,
``[]``) and single-quoted otherwise (``'4.5+-0.25'``, ``'Box'``), with SWI-Prolog's
escapes. Operators are written in operator form from the one table
(:mod:`objcat.prolog.ops`), bracketed where a priority requires it; an operator atom is
bracketed only as an operand of an operator (``(-) = a``), not as an argument
(``f(-)``, ``[-]``), as SWI-Prolog's ``writeq/1`` does.

Two layouts: ``"spaced"`` (theories: every infix operator between spaces,
``a :- b, c``; arguments joined by a bare comma) and ``"portray"`` (directives, as
SWI-Prolog's ``portray_clause/1`` lays them out: ``modeb(*, angle(+plane, #anglebin))``,
``box/1`` - a space after each argument comma, none around symbolic operators unless
two symbol characters would run together).

The walk is iterative (an explicit stack of pieces still to write), so a term's depth is
not bounded by Python's stack.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from functools import lru_cache

from objcat.prolog.numbers import int_text
from objcat.prolog.ops import INFIX, PREFIX
from objcat.prolog.terms import CONS, PString, Struct, Var, list_items, rename_vars

_SOLO = {"[]", "!", ";", "{}"}
_LETTER_ATOM = re.compile(r"[a-z][A-Za-z0-9_]*\Z")
_SYMBOL_ATOM = re.compile(r"[+\-*/\\^<>=~:.?@#&$]+\Z")
_SYMBOL_CHARS = frozenset("+-*/\\^<>=~:.?@#&$")
_ESCAPES = {"\\": "\\\\", "'": "\\'", "\n": "\\n", "\t": "\\t", "\r": "\\r", "\a": "\\a",
            "\b": "\\b", "\f": "\\f", "\v": "\\v", "\0": "\\0\\"}
_AFTER_PREFIX = frozenset("({+-*/\\^<>=~:.?@#&$")  # a space keeps -(a), - -a, - {a} apart


@lru_cache(maxsize=1 << 16)
def format_atom(name: str) -> str:
    """An atom as Prolog source: bare when it reads back as the same atom, else quoted
    (cached: a fact base repeats the same plane ids and bins thousands of times)."""
    if name in _SOLO or _LETTER_ATOM.match(name) or _SYMBOL_ATOM.match(name):
        return name
    return "'" + "".join(_ESCAPES.get(c, c) for c in name) + "'"


def _format_number(value: int | float) -> str:
    if isinstance(value, float):
        text = repr(value)
        if "inf" in text or "nan" in text:
            return {"inf": "inf", "-inf": "-inf"}.get(text, "nan")
        return text if ("." in text or "e" in text) else text + ".0"
    return int_text(value)


def _is_operator_atom(term: str) -> bool:
    """An atom bracketed as an operand (``- (;)``, ``(-) = a``); ',' is written quoted."""
    return (term in INFIX or term in PREFIX) and term not in ("[]", "!", "{}", ",")


def _prefix_form(term: Struct) -> bool:
    """``-a``, ``\\+ g``, ``#int`` in prefix form; ``-(1)`` stays canonical (``- 1`` and
    ``-1`` would read as other terms)."""
    if len(term.args) != 1 or term.functor not in PREFIX:
        return False
    return term.functor not in ("-", "+") or not isinstance(term.args[0], int | float)


def _leading(term, max_priority: int, operand: bool) -> str:
    """The first character ``format_term`` writes for ``term`` (walks down the left
    operands in a loop: deciding a space must not recurse)."""
    while True:
        if isinstance(term, Var):
            return term.name[:1]
        if isinstance(term, PString):
            return '"'
        if isinstance(term, int | float) and not isinstance(term, bool):
            return "(" if term < 0 and max_priority < 200 else _format_number(term)[0]
        if isinstance(term, str):
            return "(" if operand and _is_operator_atom(term) else format_atom(term)[0]
        if not isinstance(term, Struct):
            return "?"
        if term.functor == CONS and len(term.args) == 2:
            return "["
        if len(term.args) == 2 and term.functor in INFIX:
            priority, kind = INFIX[term.functor]
            if priority > max_priority:
                return "("
            term, max_priority, operand = term.args[0], priority - (kind[0] == "x"), True
            continue
        if _prefix_form(term):
            return "(" if PREFIX[term.functor][0] > max_priority else \
                format_atom(term.functor)[0]
        return format_atom(term.functor)[0]


class _Glue:
    """A space between two pieces, decided once the left piece is written: ``portray``
    puts none around a symbolic operator unless symbol characters would run together."""

    __slots__ = ("text", "right", "right_priority")

    def __init__(self, text: str, right, right_priority: int):
        self.text, self.right, self.right_priority = text, right, right_priority


def _simple_text(term: Struct, sep: str) -> str | None:
    """A flat fact (atoms, numbers, flat lists) without the general walk (fact bases)."""
    parts = []
    for arg in term.args:
        if isinstance(arg, str) and not isinstance(arg, PString):
            if _is_operator_atom(arg):
                return None
            parts.append(format_atom(arg))
        elif isinstance(arg, int | float) and not isinstance(arg, bool):
            parts.append(_format_number(arg))
        elif isinstance(arg, Struct) and arg.functor == CONS:
            items = list_items(arg)
            if items is None or not all(isinstance(i, str) and not isinstance(i, PString)
                                        and not _is_operator_atom(i) for i in items):
                return None
            parts.append("[" + sep.join(map(format_atom, items)) + "]")
        else:
            return None
    return format_atom(term.functor) + "(" + sep.join(parts) + ")"


def format_term(term, max_priority: int = 1200, *, style: str = "spaced") -> str:
    """Prolog text of ``term`` (operators written infix, bracketed where needed);
    ``style`` is ``"spaced"`` or ``"portray"`` (see the module docstring)."""
    portray = style == "portray"
    if style not in ("spaced", "portray"):
        raise ValueError(f"unknown style {style!r}")
    sep = ", " if portray else ","
    if isinstance(term, Struct) and term.args and term.functor not in INFIX \
            and term.functor not in PREFIX and term.functor != CONS:
        fast = _simple_text(term, sep)
        if fast is not None:
            return fast
    return _text(term, max_priority, False, portray, sep, 0)


_SHALLOW = 100
"""Nesting depth up to which the writer recurses (fast); deeper, an explicit stack."""


def _text(term, max_priority: int, operand: bool, portray: bool, sep: str,
          depth: int) -> str:
    """Recursive while shallow; a deeper sub-term goes to :func:`_iterative`."""
    if not isinstance(term, Struct):
        return _expand(term, max_priority, operand, portray, sep)[0]
    if depth >= _SHALLOW:
        return _iterative(term, max_priority, operand, portray, sep)
    depth += 1
    name, args = term.functor, term.args
    if name == CONS and len(args) == 2:
        items, tail = [], term
        while isinstance(tail, Struct) and tail.functor == CONS and len(tail.args) == 2:
            items.append(_text(tail.args[0], 999, False, portray, sep, depth))
            tail = tail.args[1]
        rest = "" if tail == "[]" and not isinstance(tail, PString) else \
            "|" + _text(tail, 999, False, portray, sep, depth)
        return "[" + sep.join(items) + rest + "]"
    if len(args) == 2 and name in INFIX:
        priority, kind = INFIX[name]
        left = priority - (kind[0] == "x")
        text = _text(args[0], left, True, portray, sep, depth)
        tail = args[1]
        while kind == "xfy" and isinstance(tail, Struct) and tail.functor == name \
                and len(tail.args) == 2:
            part = _text(tail.args[0], left, True, portray, sep, depth)
            text += _glue(name, text[-1:], part[:1], portray) + part
            tail = tail.args[1]
        part = _text(tail, priority - (kind[2] == "x"), True, portray, sep, depth)
        text += _glue(name, text[-1:], part[:1], portray) + part
        return f"({text})" if priority > max_priority else text
    if _prefix_form(term):
        priority, kind = PREFIX[name]
        inner = _text(args[0], priority - (kind[1] == "x"), True, portray, sep, depth)
        space = " " if name[0].isalpha() or inner[:1] in _AFTER_PREFIX else ""
        text = format_atom(name) + space + inner
        return f"({text})" if priority > max_priority else text
    return format_atom(name) + "(" + sep.join(
        _text(a, 999, False, portray, sep, depth) for a in args) + ")"


def _glue(op: str, before: str, after: str, portray: bool) -> str:
    """The infix operator between its operands' texts (``before``: the left one's last
    character, ``after``: the right one's first)."""
    if op == ",":
        return ", "
    if not portray or op[0].isalpha():
        return f" {op} "
    left_space = " " if before in _SYMBOL_CHARS and op[0] in _SYMBOL_CHARS else ""
    right_space = " " if after in _SYMBOL_CHARS and op[-1] in _SYMBOL_CHARS else ""
    return left_space + op + right_space


def _iterative(term, max_priority: int, operand: bool, portray: bool, sep: str) -> str:
    """The same text as :func:`_text`, from an explicit stack of pieces still to write."""
    out: list[str] = []
    # pieces: str (written as is), _Glue, or (term, max_priority, operand)
    stack: list = [(term, max_priority, operand)]
    while stack:
        piece = stack.pop()
        if isinstance(piece, str):
            out.append(piece)
            continue
        if isinstance(piece, _Glue):
            out.append(_glued(piece, out, portray))
            continue
        term, max_priority, operand = piece
        stack.extend(reversed(_expand(term, max_priority, operand, portray, sep)))
    return "".join(out)


def _glued(glue: _Glue, out: list[str], portray: bool) -> str:
    before = out[-1][-1:] if out else ""
    return _glue(glue.text, before, _leading(glue.right, glue.right_priority, True)[:1],
                 portray)


def _expand(term, max_priority: int, operand: bool, portray: bool, sep: str) -> list:
    """The pieces ``term`` is written as (subterms still to expand)."""
    if isinstance(term, Var):
        return [term.name]
    if isinstance(term, PString):
        return ['"' + "".join(_ESCAPES.get(c, c) for c in term).replace('"', '\\"') + '"']
    if isinstance(term, bool):
        raise TypeError("booleans are not Prolog terms")
    if isinstance(term, int | float):
        text = _format_number(term)
        return [f"({text})" if term < 0 and max_priority < 200 else text]
    if isinstance(term, str):
        text = format_atom(term)
        return [f"({text})" if operand and _is_operator_atom(term) else text]
    if not isinstance(term, Struct):
        raise TypeError(f"no Prolog form for {type(term).__name__}")
    name, args = term.functor, term.args
    if name == CONS and len(args) == 2:
        pieces: list = ["["]
        tail = term
        while isinstance(tail, Struct) and tail.functor == CONS and len(tail.args) == 2:
            if len(pieces) > 1:
                pieces.append(sep)
            pieces.append((tail.args[0], 999, False))
            tail = tail.args[1]
        if tail != "[]" or isinstance(tail, PString):
            pieces += ["|", (tail, 999, False)]
        return pieces + ["]"]
    if len(args) == 2 and name in INFIX:
        priority, kind = INFIX[name]
        left = priority - (kind[0] == "x")
        right = priority - (kind[2] == "x")
        pieces = [(args[0], left, True)]
        tail = args[1]
        while kind == "xfy" and isinstance(tail, Struct) and tail.functor == name \
                and len(tail.args) == 2:  # a long body a, b, c, ... in one go
            pieces += [_Glue(name, tail.args[0], left), (tail.args[0], left, True)]
            tail = tail.args[1]
        pieces += [_Glue(name, tail, right), (tail, right, True)]
        return ["("] + pieces + [")"] if priority > max_priority else pieces
    if _prefix_form(term):
        priority, kind = PREFIX[name]
        inner = priority - (kind[1] == "x")
        first = _leading(args[0], inner, True)
        space = " " if name[0].isalpha() or first in _AFTER_PREFIX else ""
        pieces = [format_atom(name) + space, (args[0], inner, True)]
        return ["("] + pieces + [")"] if priority > max_priority else pieces
    pieces = [format_atom(name) + "("]
    for k, arg in enumerate(args):
        if k:
            pieces.append(sep)
        pieces.append((arg, 999, False))
    return pieces + [")"]


def format_clause(head, body: Sequence = ()) -> str:
    """``head :- b1, b2.`` with variables named A, B, ... in order of appearance."""
    clause = head if not body else Struct(":-", (head, conjunction(body)))
    return format_term(rename_vars(clause)) + "."


def format_directive(goal) -> str:
    """``:- goal.`` laid out as SWI-Prolog's ``portray_clause/1`` does
    (``:- modeb(*, angle(+plane, +plane, #anglebin)).``)."""
    return ":- " + format_term(goal, 1199, style="portray") + "."


def conjunction(body: Sequence):
    """``(b1, (b2, b3))`` of a non-empty sequence of goals."""
    result = body[-1]
    for lit in reversed(body[:-1]):
        result = Struct(",", (lit, result))
    return result
