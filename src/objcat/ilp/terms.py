"""Prolog terms as plain Python values, and a writer that reads back in any Prolog.

Atoms are ``str``, numbers are ``int``/``float``, variables are :class:`Var`, compound
terms (lists included, as ``'[|]'(Head, Tail)`` ending in ``'[]'``) are :class:`Struct`.
Double-quoted text becomes :class:`PString` so that it never turns into an atom.
Plain values keep the learner's inner loops free of wrapper objects.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

Term = "str | int | float | Var | Struct | PString"
NIL = "[]"
CONS = "[|]"


@dataclass(frozen=True, slots=True)
class Var:
    name: str

    def __repr__(self) -> str:
        return self.name


@dataclass(frozen=True, slots=True)
class Struct:
    functor: str
    args: tuple

    @property
    def indicator(self) -> tuple[str, int]:
        return self.functor, len(self.args)

    def __repr__(self) -> str:
        return format_term(self)


class PString(str):
    """A double-quoted Prolog string (kept apart from atoms)."""


def make_list(items: Iterable, tail=NIL):
    result = tail
    for item in reversed(list(items)):
        result = Struct(CONS, (item, result))
    return result


def list_items(term) -> tuple | None:
    """The elements of a proper list, or None when ``term`` is not one."""
    items = []
    while isinstance(term, Struct) and term.functor == CONS and len(term.args) == 2:
        items.append(term.args[0])
        term = term.args[1]
    return tuple(items) if term == NIL and not isinstance(term, PString) else None


def indicator(term) -> tuple[str, int]:
    """Name/arity of a callable term (an atom counts as arity 0)."""
    if isinstance(term, Struct):
        return term.functor, len(term.args)
    if isinstance(term, str) and not isinstance(term, PString):
        return term, 0
    raise TypeError(f"not callable: {term!r}")


def term_vars(term, out: dict | None = None) -> dict:
    """Variables of ``term`` in order of first occurrence (dict used as ordered set).
    Iterative (an explicit stack), like the other walks here: a list of a thousand planes
    is a term a thousand levels deep."""
    out = {} if out is None else out
    stack = [term]
    while stack:
        term = stack.pop()
        if isinstance(term, Var):
            out.setdefault(term, None)
        elif isinstance(term, Struct):
            stack.extend(reversed(term.args))
    return out


def is_ground(term) -> bool:
    stack = [term]
    while stack:
        term = stack.pop()
        if isinstance(term, Var):
            return False
        if isinstance(term, Struct):
            stack.extend(term.args)
    return True


def conjuncts(body) -> list:
    """Flatten ``(A, B, C)`` into ``[A, B, C]``; ``true`` is the empty conjunction."""
    out, stack = [], [body]
    while stack:
        body = stack.pop()
        if isinstance(body, Struct) and body.functor == "," and len(body.args) == 2:
            stack += [body.args[1], body.args[0]]
        elif body != "true":
            out.append(body)
    return out


# ---------------------------------------------------------------- writing

_SOLO = {"[]", "!", ";", "{}"}
_LETTER_ATOM = re.compile(r"[a-z][A-Za-z0-9_]*\Z")
_SYMBOL_ATOM = re.compile(r"[+\-*/\\^<>=~:.?@#&$]+\Z")
_ESCAPES = {"\\": "\\\\", "'": "\\'", "\n": "\\n", "\t": "\\t", "\r": "\\r", "\a": "\\a",
            "\b": "\\b", "\f": "\\f", "\v": "\\v", "\0": "\\0\\"}

# (priority, type) of the infix and prefix operators we write back in operator form
INFIX = {":-": (1200, "xfx"), "-->": (1200, "xfx"), ";": (1100, "xfy"), "|": (1100, "xfy"),
         "->": (1050, "xfy"), ",": (1000, "xfy"),
         **{op: (700, "xfx") for op in ("=", "\\=", "==", "\\==", "@<", "@>", "@=<", "@>=",
                                        "=..", "is", "=:=", "=\\=", "<", ">", "=<", ">=")},
         **{op: (500, "yfx") for op in ("+", "-", "/\\", "\\/", "xor")},
         **{op: (400, "yfx") for op in ("*", "/", "//", "mod", "rem", "<<", ">>", "div")},
         "**": (200, "xfx"), "^": (200, "xfy")}
PREFIX = {":-": (1200, "fx"), "?-": (1200, "fx"), "\\+": (900, "fy"), "-": (200, "fy"),
          "+": (200, "fy"), "\\": (200, "fy"), "#": (200, "fy")}


def format_atom(name: str) -> str:
    """An atom as Prolog source: bare when it reads back as the same atom, else quoted."""
    if name in _SOLO or _LETTER_ATOM.match(name) or _SYMBOL_ATOM.match(name):
        return name
    return "'" + "".join(_ESCAPES.get(c, c) for c in name) + "'"


def _format_number(value: int | float) -> str:
    if isinstance(value, float):
        text = repr(value)
        if "inf" in text or "nan" in text:
            return {"inf": "inf", "-inf": "-inf"}.get(text, "nan")
        return text if ("." in text or "e" in text) else text + ".0"
    return str(value)


def format_term(term, max_priority: int = 1200) -> str:
    """Prolog text of ``term`` (operators written infix, parenthesised where needed)."""
    if isinstance(term, Var):
        return term.name
    if isinstance(term, PString):
        return '"' + "".join(_ESCAPES.get(c, c) for c in term).replace('"', '\\"') + '"'
    if isinstance(term, bool):
        raise TypeError("booleans are not Prolog terms")
    if isinstance(term, int | float):
        text = _format_number(term)
        return f"({text})" if term < 0 and max_priority < 200 else text
    if isinstance(term, str):
        text = format_atom(term)
        return f"({text})" if (term in INFIX or term in PREFIX) and max_priority < 1201 \
            and term not in _SOLO and term != "," else text
    items = list_items(term)
    if items is not None:
        return "[" + ",".join(format_term(i, 999) for i in items) + "]"
    if term.functor == CONS and len(term.args) == 2:
        head, tail = [], term
        while isinstance(tail, Struct) and tail.functor == CONS and len(tail.args) == 2:
            head.append(tail.args[0])
            tail = tail.args[1]
        return "[" + ",".join(format_term(i, 999) for i in head) + "|" + \
            format_term(tail, 999) + "]"
    name, args = term.functor, term.args
    if len(args) == 2 and name in INFIX:
        priority, kind = INFIX[name]
        left = priority - (kind[0] == "x")
        right = priority - (kind[2] == "x")
        sep = ", " if name == "," else f" {name} "
        parts = [format_term(args[0], left)]
        tail = args[1]
        while kind == "xfy" and isinstance(tail, Struct) and tail.functor == name \
                and len(tail.args) == 2:  # a long body a, b, c, ... without recursion
            parts.append(format_term(tail.args[0], left))
            tail = tail.args[1]
        text = sep.join(parts + [format_term(tail, right)])
        return f"({text})" if priority > max_priority else text
    if len(args) == 1 and name in PREFIX and name not in ("-", "+") or \
            (len(args) == 1 and name in ("-", "+") and not isinstance(args[0], int | float)):
        priority, kind = PREFIX[name]
        inner = format_term(args[0], priority - (kind[1] == "x"))
        space = " " if name[0].isalpha() or inner[0] in "(+-*/\\^<>=~:.?@#&$" else ""
        text = format_atom(name) + space + inner
        return f"({text})" if priority > max_priority else text
    return format_atom(name) + "(" + ",".join(format_term(a, 999) for a in args) + ")"


def format_clause(head, body: Sequence = ()) -> str:
    """``head :- b1, b2.`` with variables named A, B, ... in order of appearance."""
    clause = head if not body else Struct(":-", (head, _conj(body)))
    clause = rename_vars(clause)
    return format_term(clause) + "."


def _conj(body: Sequence):
    result = body[-1]
    for lit in reversed(body[:-1]):
        result = Struct(",", (lit, result))
    return result


def var_name(k: int) -> str:
    """A, B, ..., Z, A1, B1, ... like ALEPH prints clauses."""
    return chr(65 + k % 26) + (str(k // 26) if k >= 26 else "")


def rename_vars(term):
    mapping = {v: Var(var_name(k)) for k, v in enumerate(term_vars(term))}
    return substitute(term, mapping)


def substitute(term, mapping: dict):
    """``term`` with its variables replaced by ``mapping`` (iteratively: terms may be deep)."""
    done: list = []  # finished subterms, in order
    stack: list = [(term, False)]
    while stack:
        node, expanded = stack.pop()
        if isinstance(node, Var):
            done.append(mapping.get(node, node))
        elif not isinstance(node, Struct):
            done.append(node)
        elif expanded:
            n = len(node.args)
            args = tuple(done[len(done) - n:]) if n else ()
            del done[len(done) - n:]
            done.append(Struct(node.functor, args))
        else:
            stack.append((node, True))
            stack.extend((a, False) for a in reversed(node.args))
    return done[0]
