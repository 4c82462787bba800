"""The coverage engine: evaluate a clause on every example at once.

A clause body is answered bottom-up over a *binding table*: one row per (example, variable
binding) with a column per variable, all integer symbol ids. Adding a literal is a
vectorised join of that table with the literal's relation on its bound columns (a sort +
``searchsorted`` hash join), so refining a clause by one literal costs one join on the
parent's table instead of a proof per example. Ground facts are integer arrays, the
plane-set built-ins (``member/2``, ``n_of_parts/2``, ``subset/2``, ``intersect/2``) and
definite clauses produce their relation only for the input values that occur (cached;
recursive clauses through depth-bounded SLD resolution, :mod:`objcat.ilp.sld`), and a
clause covers an example when some row of that example survives.
The answers are those of SWI-Prolog's SLD resolution (tests compare them); only the
search strategy differs.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from objcat.errors import InputError
from objcat.prolog import NIL, PString, Struct, Var, indicator, is_ground, list_items, make_list

BUILTINS = {("member", 2), ("n_of_parts", 2), ("subset", 2), ("intersect", 2)}
INTERVAL = ("in_bins", 3)
TESTS = {INTERVAL, ("=", 2), ("\\=", 2), ("==", 2), ("\\==", 2), ("<", 2), (">", 2), ("=<", 2),
         (">=", 2), ("=:=", 2), ("=\\=", 2)}
MAX_SUBSET_SIZE = 20
"""INTERVAL, ``in_bins(R, Lo, Hi)``: the bin atom R ('2.5+-0.25') has its centre between Lo's and
Hi's (inclusive); a rule's interval of consecutive bins (``--intervals``). Prolog:
:data:`IN_BINS_PL`."""
IN_BINS_PL = r"""
in_bins(R, Lo, Hi) :- bin_centre(R, C), bin_centre(Lo, L), bin_centre(Hi, H), L =< C, C =< H.
bin_centre(B, C) :- atom(B), sub_atom(B, P, 2, _, '+-'), !, sub_atom(B, 0, P, _, S),
    atom_number(S, C).
"""
_BIN = re.compile(r"^(-?\d+(?:\.\d+)?)\+-(\d+(?:\.\d+)?)$")


def bin_centre(term) -> float | None:
    """The centre of a bin atom ``'C+-W'`` (None for anything else)."""
    match = _BIN.match(term) if isinstance(term, str) else None
    return float(match.group(1)) if match else None


_SHALLOW = 100
"""Nesting depth up to which the term walks recurse (fast); deeper, explicit stacks."""


class Symbols:
    """Interns ground terms as integer ids (lists and compounds by their element ids)."""

    def __init__(self):
        self._ids: dict = {}
        self._terms: list = []
        self._items: dict[int, np.ndarray] = {}

    def __len__(self) -> int:
        return len(self._terms)

    @staticmethod
    def _key(term):
        if isinstance(term, PString):
            return ("s", str(term))
        if isinstance(term, str):
            return ("a", term)
        if isinstance(term, bool):
            raise TypeError("booleans are not Prolog terms")
        if isinstance(term, int):
            return ("i", term)
        if isinstance(term, float):
            return ("f", term)
        return None

    def intern(self, term, depth: int = 0) -> int:
        """The id of a ground term (numbered on first sight): recursive while shallow
        (fast), deeper through :meth:`_walk`'s explicit stack, numbering the same."""
        key = self._key(term)
        if key is not None:
            return self._id(key, term)
        if depth >= _SHALLOW:
            return self._walk(term, lambda node, ids: self._id(("c", node.functor, ids), node),
                              self.intern_list, intern=True)
        if isinstance(term, Var):
            raise ValueError(f"not ground: {term}")
        items = list_items(term)
        if items is not None:
            return self.intern_list([self.intern(i, depth + 1) for i in items])
        return self._id(("c", term.functor, tuple(self.intern(a, depth + 1)
                                                  for a in term.args)), term)

    def _id(self, key, term) -> int:
        found = self._ids.get(key)
        if found is None:
            found = self._ids[key] = len(self._terms)
            self._terms.append(term)
        return found

    def _walk(self, term, compound, proper_list, intern: bool):
        """Post-order over ``term`` with an explicit stack (terms may be deep): leaves by
        ``_key``, a proper list as one node over its items (``proper_list(ids)``), other
        compounds by ``compound(node, ids)``; children left to right, as a recursion
        would, so symbols are numbered the same. None (not found) propagates."""
        done: list = []
        stack: list = [(term, None)]
        while stack:
            node, children = stack.pop()
            if children is None:
                key = self._key(node)
                if key is not None:
                    done.append(self._id(key, node) if intern else self._ids.get(key))
                    continue
                if isinstance(node, Var):
                    if intern:
                        raise ValueError(f"not ground: {node}")
                    done.append(None)
                    continue
                items = list_items(node)
                children = (True, items) if items is not None else (False, node.args)
                stack.append((node, children))
                stack.extend((c, None) for c in reversed(children[1]))
                continue
            is_list, kids = children
            n = len(kids)
            ids = tuple(done[len(done) - n:]) if n else ()
            del done[len(done) - n:]
            if not intern and None in ids:
                done.append(None)
            else:
                done.append(proper_list(ids) if is_list else compound(node, ids))
        return done[0]

    def intern_list(self, ids: Sequence[int]) -> int:
        key = ("l", tuple(int(i) for i in ids))
        found = self._ids.get(key)
        if found is None:
            found = self._ids[key] = len(self._terms)
            self._terms.append(None)          # built lazily by term()
            self._items[found] = np.asarray(key[1], dtype=np.int64)
        return found

    def lookup(self, term, depth: int = 0) -> int | None:
        """The id of a ground term if it was ever interned (None: it occurs nowhere)."""
        key = self._key(term)
        if key is not None:
            return self._ids.get(key)
        if depth < _SHALLOW and isinstance(term, Struct):
            items = list_items(term)
            if items is not None:
                ids = [self.lookup(i, depth + 1) for i in items]
                return None if None in ids else self._ids.get(("l", tuple(ids)))
            args = [self.lookup(a, depth + 1) for a in term.args]
            return None if None in args else self._ids.get(("c", term.functor, tuple(args)))
        return self._walk(term, lambda node, ids: self._ids.get(("c", node.functor, ids)),
                          lambda ids: self._ids.get(("l", ids)), intern=False)

    def term(self, sid: int):
        found = self._terms[sid]
        if found is not None or sid not in self._items:
            return found
        stack = [sid]  # build nested lists bottom-up (no recursion: lists may nest deeply)
        while stack:
            top = stack[-1]
            pending = [int(i) for i in self._items[top]
                       if self._terms[int(i)] is None and int(i) in self._items]
            if pending:
                stack.extend(pending)
                continue
            stack.pop()
            if self._terms[top] is None:
                self._terms[top] = make_list([self._terms[int(i)] for i in self._items[top]])
        return self._terms[sid]

    def items(self, sid: int) -> np.ndarray | None:
        """Element ids of a list symbol (None when the symbol is not a proper list)."""
        found = self._items.get(sid)
        if found is None and sid < len(self._terms) and self._terms[sid] == NIL:
            found = self._items[sid] = np.zeros(0, dtype=np.int64)
        return found

    def number(self, sid: int):
        term = self._terms[sid]
        return term if isinstance(term, int | float) and not isinstance(term, bool) else None


@dataclass
class Table:
    """Bindings: row r binds example ``ex[r]`` and every variable to ``cols[v][r]``."""

    ex: np.ndarray
    cols: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.ex)

    def take(self, rows: np.ndarray) -> Table:
        return Table(self.ex[rows], {v: c[rows] for v, c in self.cols.items()})

    def covered(self, n: int) -> np.ndarray:
        mask = np.zeros(n, dtype=bool)
        mask[self.ex] = True
        return mask

    def project(self, keep: Iterable[Var]) -> Table:
        """Keep only the variables later literals can use, then drop duplicate rows."""
        keep = [v for v in self.cols if v in set(keep)]
        cols = [self.ex] + [self.cols[v] for v in keep]
        if len(self.ex) < 2:
            return Table(self.ex, {v: self.cols[v] for v in keep})
        rows = _unique_rows(np.stack(cols, axis=1))
        return Table(self.ex[rows], {v: self.cols[v][rows] for v in keep})


def _unique_rows(matrix: np.ndarray) -> np.ndarray:
    """Sorted indices of the first occurrence of each distinct row."""
    if matrix.shape[1] == 1:
        _, first = np.unique(matrix[:, 0], return_index=True)
        return np.sort(first)
    order = np.lexsort(matrix.T[::-1])
    ordered = matrix[order]
    new = np.ones(len(order), dtype=bool)
    new[1:] = np.any(ordered[1:] != ordered[:-1], axis=1)
    return np.sort(order[new])


_BITS = 21   # symbol ids below 2**21 pack three to an int64 key


def _encode(matrix: np.ndarray) -> np.ndarray | None:
    """One int64 key per row, the same for equal rows in every call (None: too wide)."""
    if matrix.shape[1] == 1:
        return matrix[:, 0]
    if matrix.shape[1] <= 3 and (not matrix.size or int(matrix.max()) < 2 ** _BITS):
        weights = 2 ** (_BITS * np.arange(matrix.shape[1] - 1, -1, -1, dtype=np.int64))
        return matrix @ weights
    return None


def _keys(left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Map rows of two (n, k) id matrices to comparable int64 keys (same row, same key)."""
    lk, rk = _encode(left), _encode(right)
    if lk is not None and rk is not None:
        return lk, rk
    both = np.concatenate([left, right])
    _, inverse = np.unique(both, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    return inverse[:len(left)], inverse[len(left):]


@dataclass
class SortedKeys:
    """A relation's key column sorted once, for membership tests and joins by bisection."""

    keys: np.ndarray     # sorted
    order: np.ndarray    # keys == raw_keys[order]

    @classmethod
    def of(cls, raw: np.ndarray) -> SortedKeys:
        order = np.argsort(raw, kind="stable")
        return cls(raw[order], order)

    def contains(self, keys: np.ndarray) -> np.ndarray:
        if not len(self.keys):
            return np.zeros(len(keys), dtype=bool)
        at = np.minimum(np.searchsorted(self.keys, keys), len(self.keys) - 1)
        return self.keys[at] == keys

    def join(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """All (i, j) with keys[i] == raw_keys[j], grouped by i."""
        lo = np.searchsorted(self.keys, keys, side="left")
        hi = np.searchsorted(self.keys, keys, side="right")
        counts = hi - lo
        li = np.repeat(np.arange(len(keys)), counts)
        starts = np.repeat(lo - np.cumsum(counts) + counts, counts)
        return li, self.order[starts + np.arange(len(li))]


class KnowledgeBase:
    """Ground facts, definite clauses and the plane-set built-ins.

    Non-recursive clauses are answered by joins; recursive ones (and clauses whose heads
    take lists apart) by depth-bounded SLD resolution (``depth``, ALEPH's setting),
    called from the joins with the bound input values like any other relation.
    """

    def __init__(self):
        self.symbols = Symbols()
        self._fact_rows: dict[tuple[str, int], list] = {}
        self._facts: dict[tuple[str, int], np.ndarray] = {}
        self.rules: dict[tuple[str, int], list[tuple]] = {}
        self._memo: dict = {}
        self._indexes: dict = {}
        self._probes: dict = {}     # objcat.ilp.probes' relations keyed by literal pattern
        self._topdown: set = set()  # predicates answered by SLD resolution (recursive)
        self._fact_index = None
        self.depth = 10             # ALEPH's set(depth, D) for those proofs

    # ---- building
    def add_fact(self, term) -> None:
        key = indicator(term)
        args = term.args if isinstance(term, Struct) else ()
        self._fact_rows.setdefault(key, []).append(tuple(self.symbols.intern(a) for a in args))
        self._facts.pop(key, None)
        self._memo.clear()
        self._probes.clear()
        self._fact_index = None

    def declare(self, key: tuple[str, int]) -> None:
        """``:- dynamic p/n``: p is defined (and fails) even without facts."""
        self._fact_rows.setdefault(key, [])
        self._facts.pop(key, None)
        self._probes.clear()
        self._fact_index = None

    def add_rule(self, head, body: Sequence) -> None:
        key = indicator(head)
        if key in BUILTINS:
            return        # our built-in replaces a file's own definition (same semantics)
        self.rules.setdefault(key, []).append((head, tuple(body)))
        self._memo.clear()
        self._probes.clear()
        self._topdown = self._topdown_keys()

    def add_clause(self, head, body: Sequence = ()) -> None:
        if not body and is_ground(head) and indicator(head) not in self.rules:
            self.add_fact(head)
        else:
            self.add_rule(head, body)

    def _topdown_keys(self) -> set:
        """Predicates the bottom-up joins cannot answer, left to depth-bounded SLD
        resolution (:mod:`objcat.ilp.sld`): those on a recursive cycle of the clauses,
        and those with a clause head argument that is neither a variable nor ground
        (``p([A,B|C])``)."""
        calls = {key: {indicator(lit.args[0] if _is_neg(lit) else lit)
                       for _, body in clauses for lit in body
                       if isinstance(lit, Struct | str)}
                 for key, clauses in self.rules.items()}
        out = set()
        for start in calls:
            seen, todo = set(), list(calls[start])
            while todo:
                key = todo.pop()
                if key == start:
                    out.add(start)
                    break
                if key not in seen:
                    seen.add(key)
                    todo.extend(calls.get(key, ()))
        for key, clauses in self.rules.items():
            for head, _ in clauses:
                args = head.args if isinstance(head, Struct) else ()
                if any(not isinstance(a, Var) and _has_var(a) for a in args):
                    out.add(key)
        return out

    @property
    def recursive(self) -> set:
        """The predicates answered top-down (see ``_topdown_keys``)."""
        return self._topdown

    def fact_index(self):
        """The ground facts as terms, indexed for top-down calls (built once)."""
        if self._fact_index is None:
            from objcat.ilp.sld import FactIndex
            term = self.symbols.term
            self._fact_index = FactIndex({key: [tuple(term(i) for i in row) for row in rows]
                                          for key, rows in self._fact_rows.items()})
        return self._fact_index

    def prover(self, extra: Sequence[tuple] = ()):
        """A depth-bounded SLD prover (``self.depth``) over these facts, clauses and
        built-ins, and the ``extra`` clauses ``(head, body)`` (a theory being applied)."""
        from objcat.ilp.sld import Prover
        rules = {k: list(v) for k, v in self.rules.items()}
        for head, body in extra:
            rules.setdefault(indicator(head), []).append((head, tuple(body)))
        return Prover(self.fact_index(), rules, self.depth)

    def _sld_answers(self, key, inpos, inputs) -> np.ndarray:
        from objcat.ilp.sld import Bindings

        def compute(new: np.ndarray) -> np.ndarray:
            prover = self.prover()
            rows = []
            for values in new.tolist():
                args = [Var(f"_Q{p}") for p in range(key[1])]
                for col, pos in enumerate(inpos):
                    args[pos] = self.symbols.term(values[col])
                goal = Struct(key[0], tuple(args)) if args else key[0]
                b = Bindings()
                for _ in prover.solve([goal], b):
                    answer = [b.resolve(a) for a in args]
                    if not all(is_ground(a) for a in answer):
                        raise InputError(None, f"{key[0]}/{key[1]} gives a non-ground "
                                         "answer")
                    rows.append(tuple(self.symbols.intern(a) for a in answer))
            rows = list(dict.fromkeys(rows))
            return np.array(rows, dtype=np.int64).reshape(len(rows), key[1])

        return self._memoized((key, inpos, "sld"), key[1], inputs, compute)

    def facts(self, key) -> np.ndarray:
        found = self._facts.get(key)
        if found is None:
            rows = list(dict.fromkeys(self._fact_rows.get(key, ())))   # dedupe, keep order
            found = np.array(rows, dtype=np.int64).reshape(len(rows), key[1])
            self._facts[key] = found
        return found

    def facts_only(self, literal) -> bool:
        """Is ``literal`` answered by stored ground facts alone? (Then it may be asked
        with any argument unbound: its answers are those facts.)"""
        if _is_neg(literal) or not isinstance(literal, Struct | str) or \
                isinstance(literal, PString):
            return False
        key = indicator(literal)
        return key not in BUILTINS and key not in TESTS and key not in self.rules

    def defined(self, key) -> bool:
        return key in self._fact_rows or key in self.rules or key in BUILTINS or key in TESTS

    def predicates(self) -> set:
        return set(self._fact_rows) | set(self.rules) | BUILTINS

    # ---- answering
    def relation(self, key, inpos: tuple[int, ...], inputs: np.ndarray) -> np.ndarray:
        """Every solution row of ``key`` whose ``inpos`` columns equal one of ``inputs``.

        Facts return their whole array (the join selects); built-ins and rules compute
        answers only for the given input tuples.
        """
        if key in BUILTINS:
            return self._builtin(key, inpos, inputs)
        if key in self._topdown:
            return self._sld_answers(key, inpos, inputs)
        parts = []
        if key in self._fact_rows:
            parts.append(self.facts(key))
        if key in self.rules:
            parts.append(self._rule_answers(key, inpos, inputs))
        if not parts:
            return np.zeros((0, key[1]), dtype=np.int64)
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    def _builtin(self, key, inpos, inputs) -> np.ndarray:
        name = key[0]
        needed = {"member": (1,), "n_of_parts": (0,), "subset": (1,), "intersect": (0, 1)}[name]
        if not set(needed) <= set(inpos):
            raise InputError(None, f"{name}/2 needs argument(s) "
                             f"{', '.join(str(p + 1) for p in needed)} bound")
        cols = [inpos.index(p) for p in needed]

        def compute(new: np.ndarray) -> np.ndarray:
            rows = [r for values in new.tolist() for r in self._builtin_rows(name, values)]
            return np.array(rows, dtype=np.int64).reshape(len(rows), 2)

        return self._memoized((key, tuple(needed)), 2, inputs[:, cols], compute)

    def _memoized(self, memo_key, arity: int, inputs: np.ndarray, compute) -> np.ndarray:
        """All answers computed so far for ``memo_key``, after computing the new inputs.

        Returning every stored answer (not only those asked for) is correct because the
        caller's join keeps only rows matching its bindings, and it saves a selection.
        """
        store = self._memo.get(memo_key)
        if store is None:
            store = self._memo[memo_key] = _Store(arity)
        new = store.new(inputs)
        if len(new):
            store.add(compute(new))
        return store.rows()

    def _builtin_rows(self, name: str, values: list[int]) -> list[tuple[int, int]]:
        sym = self.symbols
        if name == "member":
            items = sym.items(values[0])
            return [] if items is None else [(int(x), values[0]) for x in items]
        if name == "n_of_parts":
            items = sym.items(values[0])
            return [] if items is None else [(values[0], sym.intern(len(items)))]
        if name == "subset":
            items = sym.items(values[0])
            if items is None:
                return []
            if len(items) > MAX_SUBSET_SIZE:
                raise InputError(None, f"subset/2 of a list of {len(items)} elements "
                                 f"(limit {MAX_SUBSET_SIZE})")
            return [(sym.intern_list(items[list(c)]), values[0])
                    for c in _sublists(len(items))]
        # intersect: two different sets sharing a plane (a set does not intersect itself)
        a, b = sym.items(values[0]), sym.items(values[1])
        if values[0] == values[1] or a is None or b is None or not np.intersect1d(a, b).size:
            return []
        return [(values[0], values[1])]

    def _rule_answers(self, key, inpos, inputs) -> np.ndarray:
        def compute(new: np.ndarray) -> np.ndarray:
            parts = []
            for head, body in self.rules[key]:
                table = self._bind_head(head, inpos, new)
                if table is None:
                    continue
                for lit in body:
                    table = self.join(table, lit)
                    if not len(table):
                        break
                parts.append(self._head_rows(head, table, inpos, new))
            rows = np.concatenate(parts) if parts else np.zeros((0, key[1]), np.int64)
            return rows[_unique_rows(rows)] if len(rows) > 1 else rows

        return self._memoized((key, inpos), key[1], inputs, compute)

    def _bind_head(self, head, inpos, arr) -> Table | None:
        """A table binding the head's variables to the given input tuples (None: no match)."""
        args = head.args if isinstance(head, Struct) else ()
        table = Table(np.arange(len(arr)), {})
        for col, pos in enumerate(inpos):
            table = self._unify_column(table, args[pos], arr[table.ex, col])
            if table is None:
                return None
        return table

    def _unify_column(self, table: Table, arg, values: np.ndarray) -> Table | None:
        if isinstance(arg, Var):
            if arg in table.cols:
                return table.take(np.flatnonzero(table.cols[arg] == values))
            table.cols[arg] = values
            return table
        if isinstance(arg, Struct) and list_items(arg) is None or _has_var(arg):
            raise InputError(None, f"head argument {arg} in a background clause: only "
                             "variables and ground terms are supported")
        sid = self.symbols.lookup(arg)
        return table.take(np.flatnonzero(values == sid)) if sid is not None else None

    def _head_rows(self, head, table: Table, inpos, arr) -> np.ndarray:
        args = head.args if isinstance(head, Struct) else ()
        out = np.zeros((len(table), len(args)), dtype=np.int64)
        for pos, arg in enumerate(args):
            if pos in inpos:
                out[:, pos] = arr[table.ex, inpos.index(pos)]
            elif isinstance(arg, Var):
                if arg not in table.cols:
                    raise InputError(None, f"background clause for {head} leaves {arg} "
                                     "unbound (answers must be ground)")
                out[:, pos] = table.cols[arg]
            else:
                out[:, pos] = self.symbols.intern(arg)
        return out

    # ---- joins
    def join(self, table: Table, literal) -> Table:
        """Extend every row of ``table`` by the solutions of ``literal``."""
        return self._solve(table, literal, exists_only=False)

    def exists(self, table: Table, literal) -> np.ndarray:
        """Per row of ``table``: does ``literal`` have a solution? (no rows materialised)"""
        return self._solve(table, literal, exists_only=True)

    def _solve(self, table: Table, literal, exists_only: bool):
        if _is_neg(literal):
            goal = literal.args[0]
            hit = self.exists(Table(np.arange(len(table)), dict(table.cols)), goal)
            return ~hit if exists_only else table.take(np.flatnonzero(~hit))
        key = indicator(literal)
        args = literal.args if isinstance(literal, Struct) else ()
        none = np.zeros(len(table), dtype=bool)
        if key in TESTS:
            if not exists_only:
                return self._test(table, key[0], args)
            none[self._test(Table(np.arange(len(table)), table.cols), key[0], args).ex] = True
            return none
        inpos, invals, free = [], [], {}
        for pos, arg in enumerate(args):
            if isinstance(arg, Var):
                if arg in table.cols:
                    inpos.append(pos)
                    invals.append(table.cols[arg])
                else:
                    free.setdefault(arg, []).append(pos)
            else:
                if _has_var(arg):
                    raise InputError(None, f"argument {arg} of {literal}: only variables "
                                     "and ground terms are supported")
                sid = self.symbols.lookup(arg)
                if sid is None and key not in BUILTINS:
                    return none if exists_only else table.take(np.zeros(0, dtype=np.int64))
                inpos.append(pos)
                invals.append(np.full(len(table), self.symbols.intern(arg), dtype=np.int64))
        if not self.defined(key):
            return none if exists_only else table.take(np.zeros(0, dtype=np.int64))
        inpos = tuple(inpos)
        left = np.stack(invals, axis=1) if invals else np.zeros((len(table), 0), np.int64)
        rel = self.relation(key, inpos, left)
        for positions in free.values():       # a variable twice in one literal
            for p in positions[1:]:
                rel = rel[rel[:, positions[0]] == rel[:, p]]
        if not inpos:
            if exists_only:
                return np.full(len(table), len(rel) > 0)
            li = np.repeat(np.arange(len(table)), len(rel))
            rj = np.tile(np.arange(len(rel)), len(table))
        else:
            lk, index = self._index(key, inpos, rel, left)
            if exists_only or not free:
                mask = index.contains(lk)
                return mask if exists_only else table.take(np.flatnonzero(mask))
            li, rj = index.join(lk)
        out = table.take(li)
        for var, positions in free.items():
            out.cols[var] = rel[rj, positions[0]]
        return out

    def _index(self, key, inpos, rel: np.ndarray, left: np.ndarray):
        """Keys of the bound columns and the relation's sorted keys (cached per array)."""
        lk = _encode(left)
        cached = self._indexes.get((key, inpos))
        if lk is not None and cached is not None and cached[0] is rel:
            return lk, cached[1]
        rk = _encode(rel[:, list(inpos)])
        if lk is None or rk is None:
            lk, rk = _keys(left, rel[:, list(inpos)])
            return lk, SortedKeys.of(rk)
        self._indexes[(key, inpos)] = (rel, SortedKeys.of(rk))
        return lk, self._indexes[(key, inpos)][1]

    def _test(self, table: Table, name: str, args) -> Table:
        if name == INTERVAL[0]:
            return self._in_bins(table, args)
        values = []
        for arg in args:
            if isinstance(arg, Var):
                values.append(table.cols.get(arg))
            else:
                sid = self.symbols.intern(arg)
                values.append(np.full(len(table), sid, dtype=np.int64))
        a, b = values
        if name == "=" and (a is None) != (b is None):
            out = Table(table.ex, dict(table.cols))
            var = args[0] if a is None else args[1]
            out.cols[var] = b if a is None else a
            return out
        if a is None or b is None:
            raise InputError(None, f"{name}/2 with an unbound argument is not supported")
        if name in ("=", "=="):
            return table.take(np.flatnonzero(a == b))
        if name in ("\\=", "\\=="):
            return table.take(np.flatnonzero(a != b))
        num = np.vectorize(lambda s: self.symbols.number(int(s)), otypes=[object])
        x, y = num(a) if len(a) else a, num(b) if len(b) else b
        if any(v is None for v in np.concatenate([x, y]).tolist()):
            raise InputError(None, f"{name}/2 on a non-number")
        x, y = x.astype(float), y.astype(float)
        ops = {"<": np.less, ">": np.greater, "=<": np.less_equal, ">=": np.greater_equal,
               "=:=": np.equal, "=\\=": np.not_equal}
        return table.take(np.flatnonzero(ops[name](x, y)))

    def _in_bins(self, table: Table, args) -> Table:
        value, lo, hi = args
        col = table.cols.get(value) if isinstance(value, Var) else \
            np.full(len(table), self.symbols.intern(value), dtype=np.int64)
        if col is None or any(isinstance(a, Var) for a in (lo, hi)):
            raise InputError(None, "in_bins/3 needs its three arguments bound")
        low, high = bin_centre(lo), bin_centre(hi)
        if low is None or high is None:
            raise InputError(None, f"in_bins/3 bounds must be bins, got {lo!r}, {hi!r}")
        centres = {sid: bin_centre(self.symbols.term(int(sid))) for sid in np.unique(col)}
        keep = np.array([c is not None and low <= c <= high
                         for c in (centres[int(v)] for v in col)], dtype=bool)
        return table.take(np.flatnonzero(keep))

    # ---- whole clauses
    def head_table(self, head, examples: np.ndarray) -> Table:
        """Unify the clause head with each example (rows of interned argument ids)."""
        args = head.args if isinstance(head, Struct) else ()
        table = Table(np.arange(len(examples)), {})
        for pos, arg in enumerate(args):
            table = self._unify_column(table, arg, examples[table.ex, pos])
            if table is None:
                return Table(np.zeros(0, dtype=np.int64), {})
        return table

    def covers(self, head, body: Sequence, examples: np.ndarray) -> np.ndarray:
        """Boolean mask: which examples (interned head-argument rows) the clause proves.
        A head that takes a list apart (``p([A,B|C])``) is proved by SLD resolution."""
        args = head.args if isinstance(head, Struct) else ()
        if any(not isinstance(a, Var) and _has_var(a) for a in args):
            from objcat.ilp.sld import proves_with
            prover, term = self.prover(), self.symbols.term
            return np.array([proves_with(prover, (head, tuple(body)), Struct(
                head.functor, tuple(term(int(i)) for i in row))) for row in examples],
                dtype=bool).reshape(len(examples))
        table = self.head_table(head, examples)
        for lit in body:
            if not len(table):
                break
            table = self.join(table, lit)
        return table.covered(len(examples))

    def intern_examples(self, terms: Sequence) -> np.ndarray:
        rows = [[self.symbols.intern(a) for a in (t.args if isinstance(t, Struct) else ())]
                for t in terms]
        arity = len(rows[0]) if rows else 0
        return np.array(rows, dtype=np.int64).reshape(len(rows), arity)


class _Store:
    """Answers of one predicate call pattern, and which input tuples are already done."""

    def __init__(self, arity: int):
        self.parts = [np.zeros((0, arity), dtype=np.int64)]
        self.done_ids = np.zeros(0, dtype=bool)
        self.done_tuples: set = set()
        self.done_keys = np.zeros(0, dtype=np.int64)
        self._all: np.ndarray | None = self.parts[0]

    def new(self, inputs: np.ndarray) -> np.ndarray:
        if not len(inputs):
            return inputs
        if inputs.shape[1] == 1:     # a lookup per row; sort only what is new
            ids = inputs[:, 0]
            top = int(ids.max())
            if top >= len(self.done_ids):
                grown = np.zeros(top * 2 + 16, dtype=bool)
                grown[:len(self.done_ids)] = self.done_ids
                self.done_ids = grown
            fresh = ids[~self.done_ids[ids]]
            if len(fresh):
                fresh = np.unique(fresh)
                self.done_ids[fresh] = True
            return fresh[:, None]
        bits = 62 // inputs.shape[1]
        if int(inputs.max()) < 2 ** bits:
            keys = inputs @ (2 ** (bits * np.arange(inputs.shape[1] - 1, -1, -1)))
            done = self.done_keys
            at = np.minimum(np.searchsorted(done, keys), max(len(done) - 1, 0))
            fresh = keys[done[at] != keys] if len(done) else keys
            if len(fresh):
                fresh = np.unique(fresh)
                self.done_keys = np.union1d(done, fresh)
            shifts = bits * np.arange(inputs.shape[1] - 1, -1, -1)
            return (fresh[:, None] >> shifts) & (2 ** bits - 1)
        fresh = [t for t in dict.fromkeys(map(tuple, inputs.tolist()))
                 if t not in self.done_tuples]
        self.done_tuples.update(fresh)
        return np.array(fresh, dtype=np.int64).reshape(len(fresh), inputs.shape[1])

    def add(self, rows: np.ndarray) -> None:
        if len(rows):
            self.parts.append(rows)
            self._all = None

    def rows(self) -> np.ndarray:
        if self._all is None:
            self._all = np.concatenate(self.parts)
            self.parts = [self._all]
        return self._all


def _is_neg(lit) -> bool:
    return isinstance(lit, Struct) and lit.functor in ("\\+", "not") and len(lit.args) == 1


def _has_var(term) -> bool:
    return not is_ground(term)  # iterative: an example's plane list may be long


def _sublists(n: int):
    """Index tuples of every sub-list of an n-list, in SWI's order for our subset/2.

    subset([],[]).  subset([X|R],[X|S]) :- subset(R,S).  subset(R,[_|S]) :- subset(R,S).
    """
    for size in range(n, -1, -1):
        yield from combinations(range(n), size)
