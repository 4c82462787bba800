"""The one Prolog term model of objcat (the reader makes it, the writer prints it).

Atoms are ``str``, numbers are ``int``/``float``, variables are :class:`Var`, compound
terms (lists included, as ``'[|]'(Head, Tail)`` ending in ``'[]'``) are :class:`Struct`.
Double-quoted text becomes :class:`PString` so that it never turns into an atom.
Plain values keep the learner's inner loops free of wrapper objects.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

Term = "str | int | float | Var | Struct | PString"
NIL = "[]"
CONS = "[|]"


@dataclass(frozen=True, slots=True)
class Var:
    name: str

    def __repr__(self) -> str:
        return self.name


@dataclass(frozen=True, slots=True, eq=False)
class Struct:
    functor: str
    args: tuple

    def __eq__(self, other) -> bool:
        """Structural equality (as the dataclass would compare), walked with an explicit
        stack: a term read from a file may be thousands of levels deep."""
        if other.__class__ is not Struct:
            return NotImplemented
        stack = [(self, other)]
        while stack:
            a, b = stack.pop()
            if a is b:
                continue
            if a.functor != b.functor or len(a.args) != len(b.args):
                return False
            for x, y in zip(a.args, b.args, strict=True):
                if x.__class__ is Struct and y.__class__ is Struct:
                    stack.append((x, y))
                elif x.__class__ is Struct or y.__class__ is Struct or x != y:
                    return False
        return True

    def __hash__(self) -> int:
        """Equal terms hash equal; a flat term hashes as its (functor, args) tuple, a
        nested one with each sub-term replaced by its hash (bottom-up, no recursion)."""
        if not any(a.__class__ is Struct for a in self.args):
            return hash((self.functor, self.args))
        done: list[int] = []
        stack: list = [(self, False)]
        while stack:
            node, expanded = stack.pop()
            subs = [a for a in node.args if a.__class__ is Struct]
            if not expanded and subs:
                stack.append((node, True))
                stack.extend((a, False) for a in reversed(subs))
                continue
            hashes = iter(done[len(done) - len(subs):]) if subs else iter(())
            args = tuple(next(hashes) if a.__class__ is Struct else a for a in node.args)
            if subs:
                del done[len(done) - len(subs):]
            done.append(hash((node.functor, args)))
        return done[0]

    @property
    def indicator(self) -> tuple[str, int]:
        return self.functor, len(self.args)

    def __repr__(self) -> str:
        from objcat.prolog.writer import format_term  # the writer imports this module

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
