"""Depth-bounded SLD resolution: the engine for recursive clauses.

The coverage engine (:mod:`objcat.ilp.engine`) answers clauses bottom-up on binding
tables, which needs every predicate's definition to bottom out. Recursive definitions
(``ancestor/2``, a staircase as a list of steps) and clause heads that take lists apart
(``staircase([A,B,C|D])``) are answered here instead, top-down as Prolog does, with
ALEPH's ``depth`` bound: a proof may nest at most ``depth`` clause resolutions (facts and
built-ins cost nothing), so a left-recursive or cyclic definition fails instead of
looping. Within the bound the answers are SWI-Prolog's (``tests/test_ilp_recursion.py``).

Terms are those of :mod:`objcat.prolog.terms`; bindings live in one dict with a trail, undone
on backtracking, so a proof allocates only the renamed clauses it uses.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator, Sequence

from objcat.prolog import CONS, Struct, Var, indicator, list_items, make_list

_fresh = itertools.count()

# built-ins answered here (the engine's plane-set built-ins, the tests, negation)
BUILTIN_KEYS = {("member", 2), ("n_of_parts", 2), ("subset", 2), ("intersect", 2),
                ("true", 0), ("\\+", 1), ("not", 1), ("=", 2), ("\\=", 2), ("==", 2),
                ("\\==", 2), ("<", 2), (">", 2), ("=<", 2), (">=", 2), ("=:=", 2),
                ("=\\=", 2)}


class Bindings:
    """Variable bindings with a trail (``mark``/``undo`` for backtracking)."""

    __slots__ = ("env", "trail")

    def __init__(self):
        self.env: dict[Var, object] = {}
        self.trail: list[Var] = []

    def mark(self) -> int:
        return len(self.trail)

    def undo(self, mark: int) -> None:
        env, trail = self.env, self.trail
        while len(trail) > mark:
            del env[trail.pop()]

    def bind(self, var: Var, value) -> None:
        self.env[var] = value
        self.trail.append(var)

    def walk(self, term):
        env = self.env
        while isinstance(term, Var):
            found = env.get(term)
            if found is None:
                return term
            term = found
        return term

    def resolve(self, term, depth: int = 0):
        """``term`` with every bound variable replaced by its value: recursive while
        shallow (fast), then with an explicit stack (terms may be deep)."""
        term = self.walk(term)
        if not isinstance(term, Struct):
            return term
        if depth < _SHALLOW:
            return Struct(term.functor, tuple(self.resolve(a, depth + 1) for a in term.args))
        done: list = []
        stack: list = [(term, False)]
        while stack:
            node, expanded = stack.pop()
            if not expanded:
                node = self.walk(node)
                if not isinstance(node, Struct):
                    done.append(node)
                    continue
                stack.append((node, True))
                stack.extend((a, False) for a in reversed(node.args))
                continue
            n = len(node.args)
            args = tuple(done[len(done) - n:])
            del done[len(done) - n:]
            done.append(Struct(node.functor, args))
        return done[0]

    def unify(self, a, b, depth: int = 0) -> bool:
        """Recursive while shallow (fast), then pairs left to right from an explicit
        stack, binding in the same order."""
        if depth < _SHALLOW:
            a, b = self.walk(a), self.walk(b)
            if a is b:
                return True
            if isinstance(a, Var):
                self.bind(a, b)
                return True
            if isinstance(b, Var):
                self.bind(b, a)
                return True
            if isinstance(a, Struct):
                if not isinstance(b, Struct) or a.functor != b.functor \
                        or len(a.args) != len(b.args):
                    return False
                return all(self.unify(x, y, depth + 1)
                           for x, y in zip(a.args, b.args, strict=True))
            if isinstance(b, Struct):
                return False
            return type(a) is type(b) and a == b
        pairs = [(a, b)]
        while pairs:
            a, b = pairs.pop()
            a, b = self.walk(a), self.walk(b)
            if a is b:
                continue
            if isinstance(a, Var):
                self.bind(a, b)
                continue
            if isinstance(b, Var):
                self.bind(b, a)
                continue
            if isinstance(a, Struct):
                if not isinstance(b, Struct) or a.functor != b.functor \
                        or len(a.args) != len(b.args):
                    return False
                pairs.extend(zip(reversed(a.args), reversed(b.args), strict=True))
                continue
            if isinstance(b, Struct) or not (type(a) is type(b) and a == b):
                return False
        return True

    def ground(self, term) -> bool:
        stack = [term]
        while stack:
            term = self.walk(stack.pop())
            if isinstance(term, Var):
                return False
            if isinstance(term, Struct):
                stack.extend(term.args)
        return True


_SHALLOW = 100
"""Nesting depth up to which the walks recurse (fast); deeper, they use explicit stacks."""


def rename(term, mapping: dict, depth: int = 0):
    """``term`` with its variables replaced by fresh ones (``mapping`` collects them, in
    order of first occurrence; recursive while shallow, then an explicit stack)."""
    if isinstance(term, Var):
        found = mapping.get(term)
        if found is None:
            found = mapping[term] = Var(f"_G{next(_fresh)}")
        return found
    if not isinstance(term, Struct):
        return term
    if depth < _SHALLOW:
        return Struct(term.functor, tuple(rename(a, mapping, depth + 1) for a in term.args))
    done: list = []
    stack: list = [(term, False)]
    while stack:
        node, expanded = stack.pop()
        if isinstance(node, Var):
            found = mapping.get(node)
            if found is None:
                found = mapping[node] = Var(f"_G{next(_fresh)}")
            done.append(found)
        elif not isinstance(node, Struct):
            done.append(node)
        elif not expanded:
            stack.append((node, True))
            stack.extend((a, False) for a in reversed(node.args))
        else:
            n = len(node.args)
            args = tuple(done[len(done) - n:])
            del done[len(done) - n:]
            done.append(Struct(node.functor, args))
    return done[0]


class FactIndex:
    """Ground facts per predicate, indexed by the argument positions a call binds."""

    def __init__(self, facts: dict[tuple[str, int], Sequence[tuple]]):
        self.facts = {k: list(dict.fromkeys(v)) for k, v in facts.items()}
        self._index: dict = {}

    def __contains__(self, key) -> bool:
        return key in self.facts

    def matches(self, key, args: tuple, b: Bindings) -> list[tuple]:
        rows = self.facts.get(key, ())
        bound = tuple(p for p, a in enumerate(args) if b.ground(a))
        if not bound or not rows:
            return list(rows)
        index = self._index.get((key, bound))
        if index is None:
            index = self._index[(key, bound)] = {}
            for row in rows:
                index.setdefault(tuple(row[p] for p in bound), []).append(row)
        return index.get(tuple(b.resolve(args[p]) for p in bound), [])


class Prover:
    """SLD resolution over ground facts, clauses and built-ins, depth-bounded.

    ``rules`` maps a predicate to its clauses ``(head, body)``; ``depth`` bounds the
    nesting of clause resolutions in one proof (ALEPH's ``set(depth, D)``).
    """

    def __init__(self, facts: FactIndex, rules: dict[tuple[str, int], list[tuple]],
                 depth: int = 10, tick: Callable[[], None] | None = None):
        self.facts = facts
        self.rules = rules
        self.depth = depth
        self.tick = tick

    def solve(self, goals: Sequence, b: Bindings, depth: int | None = None) -> Iterator[None]:
        """Yield once per proof of the conjunction ``goals`` (bindings in ``b``)."""
        return self._solve(tuple(goals), 0, b, self.depth if depth is None else depth)

    def provable(self, goal, depth: int | None = None) -> bool:
        b = Bindings()
        return next(self.solve([goal], b, depth), False) is None

    def _solve(self, goals: tuple, at: int, b: Bindings, depth: int) -> Iterator[None]:
        if at == len(goals):
            yield None
            return
        for _ in self.call(goals[at], b, depth):
            yield from self._solve(goals, at + 1, b, depth)

    def call(self, goal, b: Bindings, depth: int) -> Iterator[None]:
        """Solve one goal."""
        goal = b.walk(goal)
        if isinstance(goal, Var):
            raise ValueError("call of an unbound variable")
        key = indicator(goal)
        args = goal.args if isinstance(goal, Struct) else ()
        if key in BUILTIN_KEYS and key not in self.rules:
            yield from builtin(key, args, b, lambda g: self.call(g, b, depth))
            return
        if self.tick is not None:
            self.tick()
        if key in self.facts:
            for row in self.facts.matches(key, args, b):
                mark = b.mark()
                if all(b.unify(a, v) for a, v in zip(args, row, strict=True)):
                    yield None
                b.undo(mark)
        if depth <= 0:
            return
        for head, body in self.rules.get(key, ()):
            mapping: dict = {}
            mark = b.mark()
            if b.unify(goal, rename(head, mapping)):
                body = tuple(rename(lit, mapping) for lit in body)
                yield from self._solve(body, 0, b, depth - 1)
            b.undo(mark)


def proves_with(prover: Prover, clause: tuple, atom) -> bool:
    """Does ``atom`` have a proof whose first step is ``clause`` (head, body)?"""
    head, body = clause
    b = Bindings()
    mapping: dict = {}
    if not b.unify(atom, rename(head, mapping)):
        return False
    body = [rename(lit, mapping) for lit in body]
    return next(prover.solve(body, b, prover.depth - 1), False) is None


def _number(term):
    return term if isinstance(term, int | float) and not isinstance(term, bool) else None


def _sublists(items: tuple) -> Iterator[tuple]:
    from itertools import combinations
    for size in range(len(items), -1, -1):
        for combo in combinations(range(len(items)), size):
            yield tuple(items[i] for i in combo)


def builtin(key, args: tuple, b: Bindings, call) -> Iterator[None]:
    """The built-ins with the engine's meaning (``member/2``, ``n_of_parts/2`` as length,
    ``subset/2`` as every order-kept sub-list, ``intersect/2`` as two different lists
    sharing an element, ``\\+``, unification and comparison)."""
    name = key[0]
    if name == "true":
        yield None
        return
    if name in ("\\+", "not"):
        mark = b.mark()
        found = next(iter(call(args[0])), False) is None
        b.undo(mark)
        if not found:
            yield None
        return
    if name == "member":
        lst = b.walk(args[1])
        while isinstance(lst, Struct) and lst.functor == CONS and len(lst.args) == 2:
            mark = b.mark()
            if b.unify(args[0], lst.args[0]):
                yield None
            b.undo(mark)
            lst = b.walk(lst.args[1])
        return
    if name in ("n_of_parts", "subset", "intersect"):
        first = b.resolve(args[0 if name != "subset" else 1])
        items = list_items(first)
        if items is None:
            return
        if name == "n_of_parts":
            mark = b.mark()
            if b.unify(args[1], len(items)):
                yield None
            b.undo(mark)
        elif name == "subset":
            for sub in _sublists(items):
                mark = b.mark()
                if b.unify(args[0], make_list(sub)):
                    yield None
                b.undo(mark)
        else:
            other = b.resolve(args[1])
            others = list_items(other)
            if others is not None and first != other and set(items) & set(others):
                yield None
        return
    x, y = b.walk(args[0]), b.walk(args[1])
    mark = b.mark()
    if name == "=":
        if b.unify(x, y):
            yield None
        b.undo(mark)
        return
    if name == "\\=":
        ok = b.unify(x, y)
        b.undo(mark)
        if not ok:
            yield None
        return
    if name in ("==", "\\=="):
        same = _identical(b.resolve(x), b.resolve(y))
        if same == (name == "=="):
            yield None
        return
    nx, ny = _number(b.resolve(x)), _number(b.resolve(y))
    if nx is None or ny is None:
        return
    ops = {"<": nx < ny, ">": nx > ny, "=<": nx <= ny, ">=": nx >= ny, "=:=": nx == ny,
           "=\\=": nx != ny}
    if ops[name]:
        yield None


def _identical(a, b) -> bool:
    if isinstance(a, Struct) and isinstance(b, Struct):
        return a.functor == b.functor and len(a.args) == len(b.args) and all(
            _identical(x, y) for x, y in zip(a.args, b.args, strict=True))
    return a == b and type(a) is type(b)

