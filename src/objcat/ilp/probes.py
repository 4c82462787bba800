"""Compiled literal tests for the search: one numba pass scores all children of a node.

The search asks two things of a literal over a binding table, millions of times: which
examples have a row for which the literal has a solution (a child's coverage), and the
rows extended by its solutions (the table of a clause taken from the open list). Both
only need the literal's relation restricted to its constants and keyed by the values of
its bound variables, so a *probe* holds exactly that: the keys (up to three symbol ids
packed into one int64) sorted once, and the free variables' values in the same order.
Probes of ground-fact predicates depend only on the literal's pattern (constants, which
argument positions share a variable, which are bound) and are cached by the knowledge
base across searches; probes of built-ins and background rules are rebuilt when their
answer store grows. Tables here are ``Rows``: one int32 matrix (symbol ids stay below
2**21, and half the width halves the memory the joins and scans move) whose column 0 is
the example index (rows grouped by example, in example order) and one column per variable.
Literals a probe cannot express (negation, arithmetic tests, more than three bound
variables, symbol ids above 2**21) fall back to the general engine (same answers).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numba import njit

from objcat.ilp.engine import BUILTINS, TESTS, KnowledgeBase, Table, _is_neg, _unique_rows
from objcat.prolog import Struct, Var

KEY_BITS = 21          # symbol ids below 2**21 pack three to an int64 key
MAX_KEY_VARS = 3


@dataclass
class Rows:
    """Bindings: ``m[r, 0]`` is row r's example, ``m[r, 1 + j]`` the value of ``vars[j]``."""

    m: np.ndarray
    vars: tuple[Var, ...]
    # the search's: one probe_spec row per bottom literal (UNKNOWN / ENGINE in column 0)
    specs: np.ndarray | None = field(init=False, repr=False, compare=False)
    layout: int = field(init=False, repr=False, compare=False)  # the search's id of vars

    def __post_init__(self):
        self.specs = None
        self.layout = -1

    @cached_property
    def index(self) -> dict[Var, int]:
        """Each variable's column (asked for on a fraction of the tables a search makes)."""
        return {v: 1 + j for j, v in enumerate(self.vars)}

    def __len__(self) -> int:
        return len(self.m)

    @classmethod
    def of(cls, table: Table) -> Rows:
        names = tuple(table.cols)
        m = np.empty((len(table), 1 + len(names)), dtype=np.int32)
        m[:, 0] = table.ex
        for j, var in enumerate(names):
            m[:, 1 + j] = table.cols[var]
        return cls(m, names)

    def table(self) -> Table:
        return Table(self.m[:, 0], {v: self.m[:, 1 + j] for j, v in enumerate(self.vars)})

    def column(self, var: Var) -> int:
        return self.index[var]

    def take(self, mask: np.ndarray) -> Rows:
        return Rows(self.m[mask], self.vars)

    def project(self, keep: frozenset) -> Rows:
        """Only the variables in ``keep``, duplicate rows dropped (first kept, order kept)."""
        names = tuple(v for v in self.vars if v in keep)
        if names == self.vars:
            return self
        m = take(self.m, None, np.array([0] + [self.column(v) for v in names]))
        if len(m) > 1:
            first = first_rows(m)
            if len(first) < len(m):
                m = take(m, first)
        return Rows(m, names)


def first_rows(m: np.ndarray) -> np.ndarray:
    """Sorted indices of the first occurrence of each distinct row of ``m``.

    Rows come grouped by example (column 0), so duplicates are looked for within each
    group, on the other columns packed into one int64 (as many bits per column as its
    largest value needs). A duplicate left in a group that is not contiguous would only
    cost time, never change an answer.
    """
    if m.shape[1] < 2 or not len(m):
        return _unique_rows(m) if len(m) else np.zeros(0, dtype=np.int64)
    first = _first_in_groups(m)
    return _unique_rows(m) if len(first) and first[0] < 0 else first


def pack_keys(values: np.ndarray) -> np.ndarray:
    """One int64 per row of up to three ids below 2**21 (first column most significant)."""
    key = np.zeros(len(values), dtype=np.int64)
    for j in range(values.shape[1]):
        key = (key << KEY_BITS) | values[:, j]
    return key


@dataclass
class Probe:
    """A literal's relation keyed by its bound variables (``bound``, in key order)."""

    bound: tuple[Var, ...]
    free: tuple[Var, ...]
    keys: np.ndarray       # sorted
    outs: np.ndarray       # (len(keys), len(free)): the free variables' values
    fixed: bool            # ground facts: the same answers for every table
    distinct: bool = True  # no two solutions agree on bound and free variables
    done: np.ndarray | None = None   # (not fixed, one bound variable) its values answered
    layout: int = -1       # >= 0: ``keys`` is already the kernels' region of that layout
    symbols: object = None  # (LISTS) the knowledge base's symbols; keys[0]: how many then

    @property
    def cacheable(self) -> bool:
        """Can it serve later tables (after ``valid_for`` says so)?"""
        return self.fixed or self.done is not None or self.layout == LISTS

    def valid_for(self, rows: Rows) -> bool:
        """Does the probe hold every answer for the input values in ``rows``?"""
        if self.fixed:
            return True
        if self.layout == LISTS:     # every id in a table was interned before it was made
            return self.keys[0] == len(self.symbols)
        return self.done is not None and \
            _covers(self.done, rows.m[:, rows.index[self.bound[0]]])


_EMPTY = np.zeros(0, dtype=np.int64)


def make_probe(kb: KnowledgeBase, literal, rows: Rows) -> Probe | None:
    """The probe of ``literal`` for tables binding ``rows.vars`` (None: use the engine)."""
    if _is_neg(literal) or not isinstance(literal, Struct | str):
        return None
    key = (literal, 0) if isinstance(literal, str) else (literal.functor, len(literal.args))
    if key in TESTS:
        return None
    args = literal.args if isinstance(literal, Struct) else ()
    pattern, bound, free, unknown = [], [], [], False
    for arg in args:
        if isinstance(arg, Var):
            group = bound if arg in rows.index else free
            if arg not in group:
                group.append(arg)
            pattern.append(("b" if group is bound else "f", group.index(arg)))
        else:
            if not _ground_atomic(arg):
                return None
            sid = kb.symbols.lookup(arg)
            unknown |= sid is None and key not in BUILTINS    # a constant no fact has
            pattern.append(("c", sid))
    if len(bound) > MAX_KEY_VARS or len(kb.symbols) >= 2 ** KEY_BITS:
        return None
    if key == ("intersect", 2) and [k for k, _ in pattern] == ["b", "b"]:
        return _intersect_probe(kb, tuple(bound))
    if unknown or not kb.defined(key):
        return Probe(tuple(bound), tuple(free), _EMPTY, np.zeros((0, len(free)), np.int64),
                     True)
    facts_only = kb.facts_only(literal)
    cache_key = (key, tuple(pattern))
    if facts_only:
        found = kb._probes.get(cache_key)
        if found is None:
            rel = kb.relation(key, (), np.zeros((0, 0), np.int64))
            found = kb._probes[cache_key] = (rel, *_probe_arrays(rel, pattern, len(free)))
        return Probe(tuple(bound), tuple(free), found[1], found[2], True)
    found = kb._probes.get(cache_key)
    column = rows.m[:, rows.index[bound[0]]] if len(bound) == 1 else None
    if found is not None and column is not None and _covers(found[4], column):
        return Probe(tuple(bound), tuple(free), found[1], found[2], False, found[3],
                     found[4])
    inpos, invals = [], []
    for pos, (kind, ref) in enumerate(pattern):
        if kind == "b":
            inpos.append(pos)
            invals.append(rows.m[:, rows.index[bound[ref]]])
        elif kind == "c":
            inpos.append(pos)
            invals.append(np.full(len(rows), kb.symbols.intern(args[pos]), dtype=np.int64))
    left = np.stack(invals, axis=1) if invals else np.zeros((len(rows), 0), np.int64)
    rel = kb.relation(key, tuple(inpos), left)
    if len(kb.symbols) >= 2 ** KEY_BITS:      # the built-in interned new lists
        return None
    pattern = [("c", kb.symbols.intern(args[p])) if k == "c" and r is None else (k, r)
               for p, (k, r) in enumerate(pattern)]
    done = found[4] if found is not None else np.zeros(0, dtype=bool)
    if found is None or found[0] is not rel:
        keys, outs = _probe_arrays(rel, pattern, len(free))
        found = (rel, keys, outs, _all_distinct(keys, outs), done)
    if column is not None and len(column):     # the answers for these inputs are all in
        # a new array: probes handed out before keep their own (older keys, fewer inputs)
        done = np.concatenate([done, np.zeros(max(int(column.max()) + 1 - len(done), 0),
                                              dtype=bool)])
        done[column] = True
    kb._probes[cache_key] = found = found[:4] + (done,)
    return Probe(tuple(bound), tuple(free), found[1], found[2], False, found[3],
                 done if column is not None else None)


def _intersect_probe(kb: KnowledgeBase, bound: tuple[Var, ...]) -> Probe:
    """``intersect(S, T)`` on two bound sets, tested row by row on the lists' items.

    Memoised answers would hold one pair per row of a sub-set x sub-set table (millions in
    the concept-reuse experiment); the items of every list symbol are far fewer. The
    region grows when lists were interned since (``subset/2`` makes them).
    """
    if len(bound) == 1:           # intersect(S, S): a set does not intersect itself
        return Probe(bound, (), _EMPTY, np.zeros((0, 0), np.int64), True)
    sizes, items, region = kb._probes.get(("intersect", "lists"), (_EMPTY, [], None))
    if region is None or len(sizes) < len(kb.symbols):
        new = [kb.symbols.items(sid) for sid in range(len(sizes), len(kb.symbols))]
        items = items + [np.sort(i) for i in new if i is not None]
        sizes = np.concatenate([sizes, [0 if i is None else len(i) for i in new]])
        ptr = np.concatenate([[0], np.cumsum(sizes)])
        region = np.concatenate([[len(sizes)], ptr, *items]).astype(np.int64)
        kb._probes[("intersect", "lists")] = sizes, items, region
    return Probe(bound, (), region, np.zeros((0, 0), np.int64), False, layout=LISTS,
                 symbols=kb.symbols)


def _all_distinct(keys: np.ndarray, outs: np.ndarray) -> bool:
    """No repeated (key, free values) pair: joins through this probe make no duplicates."""
    if len(keys) < 2:
        return True
    both = np.column_stack([keys, outs]) if outs.shape[1] else keys[:, None]
    return len(np.unique(both, axis=0)) == len(keys)


@njit(cache=True)
def _covers(done, column):
    """Were the answers for every value in ``column`` computed already?"""
    for v in column:
        if v >= len(done) or not done[v]:
            return False
    return True


def _ground_atomic(arg) -> bool:
    return not isinstance(arg, Struct) or all(_ground_atomic(a) and not isinstance(a, Var)
                                              for a in arg.args)


def _probe_arrays(rel: np.ndarray, pattern, n_free: int) -> tuple[np.ndarray, np.ndarray]:
    """Sorted keys of the bound variables and the free values, for rows matching pattern."""
    keep = np.ones(len(rel), dtype=bool)
    first: dict = {}
    for pos, (kind, ref) in enumerate(pattern):
        if kind == "c":
            keep &= rel[:, pos] == ref
        elif (kind, ref) in first:
            keep &= rel[:, pos] == rel[:, first[(kind, ref)]]
        else:
            first[(kind, ref)] = pos
    sel = rel[keep]
    n_bound = sum(1 for kind, _ in first if kind == "b")
    bound_pos = [first[("b", j)] for j in range(n_bound)]
    keys = pack_keys(sel[:, bound_pos])
    order = np.argsort(keys, kind="stable")
    outs = sel[order][:, [first[("f", j)] for j in range(n_free)]]
    return keys[order], np.ascontiguousarray(outs)


class Arena:
    """The probes a search uses, in one array the kernels index by offset (``kernel_layout``)."""

    def __init__(self):
        self.data = np.zeros(1 << 16, dtype=np.int64)
        self.size = 0
        self.slots: dict[int, tuple[np.ndarray, int, int, int]] = {}

    def slot(self, probe: Probe) -> tuple[int, int, int]:
        """(start, stop, layout) of the probe's region (see ``_holds``)."""
        keys = probe.keys
        found = self.slots.get(id(keys))
        if found is not None and found[0] is keys:
            return found[1:]
        layout, region = (probe.layout, keys) if probe.layout >= 0 else \
            kernel_layout(keys, len(probe.bound))
        if self.size + len(region) > len(self.data):
            grown = np.zeros(max(2 * len(self.data), self.size + len(region)), dtype=np.int64)
            grown[:self.size] = self.data[:self.size]
            self.data = grown
        at = self.size
        self.data[at:at + len(region)] = region
        self.size += len(region)
        self.slots[id(keys)] = (keys, at, at + len(region), layout)
        return at, at + len(region), layout


SORTED, DENSE, GROUPED, MASKED, LISTS = 0, 1, 2, 3, 4


def kernel_layout(keys: np.ndarray, n_bound: int) -> tuple[int, np.ndarray]:
    """How a probe's keys are stored for the kernels.

    DENSE (one variable): a 0/1 flag per id up to the largest key. GROUPED (two
    variables): ``[n, ptr_0..ptr_n-1, second ids...]``, the second variable's ids of
    first-variable id v at ``ptr[v]:ptr[v+1]`` (a plane has few partners, so a short
    scan). MASKED (two variables, when every first id's partners lie within 63 ids of
    its smallest one, as planes of one scene have neighbouring ids): ``[lo_0..lo_n-1,
    mask_0..mask_n-1]``, partner w of v iff bit ``w - lo[v]`` of ``mask[v]`` is set (one
    load instead of a scan). SORTED: the keys themselves, bisected. The first three are
    used when they are not much larger than the keys. LISTS (``intersect/2`` only, made
    by ``_intersect_probe``): the items of every list symbol, two lists' items merged.
    """
    if not len(keys) or n_bound not in (1, 2):
        return SORTED, keys
    first = keys >> KEY_BITS if n_bound == 2 else keys
    top = int(first[-1])
    if top >= max(4096, 16 * len(keys)):
        return SORTED, keys
    if n_bound == 1:
        region = np.zeros(top + 1, dtype=np.int64)
        region[keys] = 1
        return DENSE, region
    ptr = np.searchsorted(first, np.arange(top + 2))
    second = keys & (2 ** KEY_BITS - 1)
    lo = np.full(top + 1, 0, dtype=np.int64)
    starts = ptr[:-1][ptr[:-1] < ptr[1:]]
    lo[first[starts]] = second[starts]
    offset = second - lo[first]
    if len(keys) and offset.max() < 63:      # each id's partners within 63 ids of its first
        mask = np.zeros(top + 1, dtype=np.int64)
        np.bitwise_or.at(mask, first, np.left_shift(1, offset))
        return MASKED, np.concatenate([lo, mask])
    return GROUPED, np.concatenate([[len(ptr)], ptr, second])


def probe_spec(rows: Rows, probe: Probe, arena: Arena) -> list[int]:
    """A probe as the kernels read it: start, stop, layout, n, then the n key columns."""
    start, stop, layout = arena.slot(probe)
    cols = [rows.index[v] for v in probe.bound]
    return [start, stop, layout, len(cols), *cols] + [0] * (MAX_KEY_VARS - len(cols))


UNKNOWN, ENGINE = -1, -2     # a spec row not computed yet / a literal only the engine answers
SPEC_WIDTH = 4 + MAX_KEY_VARS
NO_CONDITION = np.full(SPEC_WIDTH, -1, dtype=np.int64)
ALL_ROWS = np.full(1, -1, dtype=np.int64)


def child_counts(rows: Rows, specs: list[list[int]], arena: Arena, is_pos: np.ndarray,
                 given: list[int] | None = None) -> np.ndarray:
    """(positives, negatives) covered by each probe (``probe_spec``) added to ``rows``.

    ``given``: only rows for which this probe holds count (the node's own last literal,
    so the node's table need not be built to score its children).
    """
    pre = NO_CONDITION if given is None else np.asarray(given, dtype=np.int64)
    specs = np.array(specs, dtype=np.int64).reshape(-1, SPEC_WIDTH)
    return count_hits(rows.m, is_pos, specs, np.arange(len(specs)), arena.data, pre,
                      ALL_ROWS)[0]


def hit_rows(rows: Rows, spec: list[int], arena: Arena) -> Rows:
    """The rows for which a probe (``probe_spec``) holds, in order."""
    return Rows(selected_rows(rows.m, np.asarray(spec, dtype=np.int64), arena.data)[1],
                rows.vars)


def join_rows(rows: Rows, probe: Probe, starts: np.ndarray | None = None) -> Rows:
    """Every row extended by each solution's free variables (row order kept).

    ``starts``: ``key_starts(probe.keys)`` of a one-variable probe, to find a value's
    solutions by index instead of by bisection (the same solutions in the same order).
    """
    cols = np.array([rows.index[v] for v in probe.bound], dtype=np.int64)
    if starts is not None:
        return Rows(_join_direct(rows.m, cols[0], starts, probe.outs), rows.vars + probe.free)
    return Rows(_join(rows.m, cols, probe.keys, probe.outs), rows.vars + probe.free)


def key_starts(keys: np.ndarray) -> np.ndarray | None:
    """Sorted one-variable keys as offsets: value v's solutions are ``starts[v]`` to
    ``starts[v + 1]`` (None when the values are too sparse for that)."""
    top = int(keys[-1]) if len(keys) else 0
    if top >= max(4096, 16 * len(keys)):
        return None
    return np.searchsorted(keys, np.arange(top + 2))


@njit(cache=True, inline="always")
def _row_key(m, r, cols, n):
    key = 0
    for j in range(n):
        key = (key << KEY_BITS) | m[r, cols[j]]
    return key


@njit(cache=True, inline="always")
def _lower(data, lo, hi, key):
    while lo < hi:
        mid = (lo + hi) >> 1
        if data[mid] < key:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, inline="always")
def _holds(m, r, s, data):
    """Does the probe with spec s (see probe_spec) have a solution for row r?"""
    lo, hi = s[0], s[1]
    if lo == hi:
        return False
    if s[2] == DENSE:
        return _dense_holds(m, r, s, data)
    if s[2] == GROUPED:
        v = m[r, s[4]]
        n = data[lo]
        if v >= n - 1:
            return False
        w = m[r, s[5]]
        base = lo + 1 + n
        for at in range(base + data[lo + 1 + v], base + data[lo + 2 + v]):
            if data[at] == w:
                return True
        return False
    if s[2] == MASKED:
        return _masked_holds(m, r, s, data)
    if s[2] == LISTS:
        return _share_item(data, lo, m[r, s[4]], m[r, s[5]])
    key = _row_key(m, r, s[4:], s[3])
    at = _lower(data, lo, hi, key)
    return at < hi and data[at] == key


@njit(cache=True, inline="always")
def _dense_holds(m, r, s, data):
    v = m[r, s[4]]
    return v < s[1] - s[0] and data[s[0] + v] != 0


@njit(cache=True, inline="always")
def _masked_holds(m, r, s, data):
    v = m[r, s[4]]
    half = (s[1] - s[0]) >> 1
    if v >= half:
        return False
    d = m[r, s[5]] - data[s[0] + v]
    return 0 <= d < 63 and (data[s[0] + half + v] >> d) & 1 != 0


@njit(cache=True, inline="always")
def scan_hits(m, rows, after, t, stop, s, data, limit):
    """Examples of ``rows[t:stop]`` with a row the probe (spec s) holds for, counted
    until more than ``limit``: (count, where the scan stopped). ``after[t]``: where the
    next example's rows start. The two common layouts get a loop of their own, so the
    layout is tested once, not per row."""
    if s[0] == s[1]:
        return 0, stop
    if s[2] == MASKED:
        return _scan(_masked_holds, m, rows, after, t, stop, s, data, limit)
    if s[2] == DENSE:
        return _scan(_dense_holds, m, rows, after, t, stop, s, data, limit)
    return _scan(_holds, m, rows, after, t, stop, s, data, limit)


@njit(cache=True, inline="always")
def _scan(holds, m, rows, after, t, stop, s, data, limit):
    hits = 0
    while t < stop:
        if holds(m, rows[t], s, data):
            hits += 1
            if hits > limit:
                return hits, t
            t = after[t]
        else:
            t += 1
    return hits, t


@njit(cache=True, inline="always")
def _share_item(data, lo, a, b):
    """Are lists a and b different and do they share an item (region ``LISTS``)?"""
    n = data[lo]
    if a == b or a >= n or b >= n:
        return False
    base = lo + 2 + n
    i, i_end = base + data[lo + 1 + a], base + data[lo + 2 + a]
    j, j_end = base + data[lo + 1 + b], base + data[lo + 2 + b]
    while i < i_end and j < j_end:
        if data[i] == data[j]:
            return True
        if data[i] < data[j]:
            i += 1
        else:
            j += 1
    return False


@njit(cache=True, inline="always")
def condition_rows(m, data, pre, sel):
    """The rows of ``sel`` (``ALL_ROWS``: every row) for which ``pre`` holds
    (``NO_CONDITION``: all), as an array whose first ``total`` entries they are."""
    if len(sel) == 1 and sel[0] < 0:
        rows = np.arange(m.shape[0])
    else:
        rows = sel.copy()      # (a copy: numba's loops after this run twice as fast)
    total = len(rows)
    if pre[0] >= 0:
        total = 0
        for t in range(len(rows)):
            r = rows[t]
            if _holds(m, r, pre, data):
                rows[total] = r
                total += 1
    return rows, total


@njit(cache=True)
def count_hits(m, is_pos, specs, kids, data, pre, sel):
    """Per literal ``kids[i]``: distinct positive and negative examples with a row its
    probe (row ``specs[kids[i]]``, see ``probe_spec``) holds for.

    Returns the counts; a status: -1 if a spec is UNKNOWN (nothing counted), else how
    many are ENGINE (their counts are -1); and the rows that counted: those of ``sel``
    (``ALL_ROWS``: every row) for which ``pre`` holds (``NO_CONDITION``: all). Rows come
    grouped by example, so a probe's scan of an example stops at its first hit
    (``after[t]``: where the next example's rows start).
    """
    out = np.zeros((len(kids), 2), dtype=np.int64)
    status = 0
    for i in range(len(kids)):
        if specs[kids[i], 0] == UNKNOWN:
            return out, -1, sel[:0]
        if specs[kids[i], 0] < 0:
            status += 1
    rows, total = condition_rows(m, data, pre, sel)
    after = np.empty(total, dtype=np.int64)
    end = total
    for t in range(total - 1, -1, -1):
        if t + 1 < total and m[rows[t + 1], 0] != m[rows[t], 0]:
            end = t + 1
        after[t] = end
    for i in range(len(kids)):
        s = specs[kids[i]]
        if s[0] < 0:
            out[i, 0] = out[i, 1] = -1
            continue
        t = 0
        while t < total:
            r = rows[t]
            if _holds(m, r, s, data):
                if is_pos[m[r, 0]]:
                    out[i, 0] += 1
                else:
                    out[i, 1] += 1
                t = after[t]
            else:
                t += 1
    return out, status, rows[:total]


def take(m: np.ndarray, rows: np.ndarray | None, cols: np.ndarray | None = None) -> np.ndarray:
    """``m[rows][:, cols]`` (None: all) as a new C-ordered array, in one compiled copy
    (NumPy's fancy indexing of the search's tables costs more than the search's tests)."""
    return _take(m, np.arange(len(m)) if rows is None else rows,
                 np.arange(m.shape[1]) if cols is None else cols)


@njit(cache=True)
def _take(m, rows, cols):
    out = np.empty((len(rows), len(cols)), dtype=m.dtype)
    for t in range(len(rows)):
        for j in range(len(cols)):
            out[t, j] = m[rows[t], cols[j]]
    return out


@njit(cache=True)
def selected_rows(m, spec, data):
    """The indices of the rows of m for which the probe holds, in order, and those rows."""
    keep = np.empty(m.shape[0], dtype=np.int64)
    total = 0
    for r in range(m.shape[0]):
        if _holds(m, r, spec, data):
            keep[total] = r
            total += 1
    out = np.empty((total, m.shape[1]), dtype=m.dtype)
    for t in range(total):
        for j in range(m.shape[1]):
            out[t, j] = m[keep[t], j]
    return keep[:total], out


@njit(cache=True)
def _first_in_groups(m):
    """``first_rows`` when the non-example columns pack into 63 bits, else ``[-1]``."""
    n = m.shape[0]
    bits = np.zeros(m.shape[1] - 1, dtype=np.int64)
    for j in range(len(bits)):
        top = 1
        for r in range(n):
            top = max(top, m[r, 1 + j])
        while top >> bits[j]:
            bits[j] += 1
    if bits.sum() > 63:
        return np.full(1, -1, dtype=np.int64)
    keys = np.zeros(n, dtype=np.int64)
    for j in range(len(bits)):
        for r in range(n):
            keys[r] = (keys[r] << bits[j]) | m[r, 1 + j]
    keep = np.zeros(n, dtype=np.bool_)
    start = 0
    while start < n:
        end = start + 1
        while end < n and m[end, 0] == m[start, 0]:
            end += 1
        if end - start <= 16:
            for r in range(start, end):
                first = True
                for q in range(start, r):
                    if keys[q] == keys[r]:
                        first = False
                        break
                keep[r] = first
        else:
            order = np.argsort(keys[start:end], kind="mergesort")
            keep[start + order[0]] = True
            for t in range(1, end - start):
                if keys[start + order[t]] != keys[start + order[t - 1]]:
                    keep[start + order[t]] = True
        start = end
    return np.flatnonzero(keep)


@njit(cache=True)
def _join_direct(m, col, starts, outs):
    n = len(starts) - 1
    lo = np.zeros(m.shape[0], dtype=np.int64)
    hi = np.zeros(m.shape[0], dtype=np.int64)
    total = 0
    for r in range(m.shape[0]):
        v = m[r, col]
        if 0 <= v < n:
            lo[r], hi[r] = starts[v], starts[v + 1]
            total += hi[r] - lo[r]
    return _extended(m, outs, lo, hi, total)


@njit(cache=True)
def _join(m, cols, keys, outs):
    n = len(cols)
    lo = np.empty(m.shape[0], dtype=np.int64)
    hi = np.empty(m.shape[0], dtype=np.int64)
    total = 0
    for r in range(m.shape[0]):
        key = _row_key(m, r, cols, n)
        lo[r] = _lower(keys, 0, len(keys), key)
        hi[r] = _lower(keys, lo[r], len(keys), key + 1)
        total += hi[r] - lo[r]
    return _extended(m, outs, lo, hi, total)


@njit(cache=True, inline="always")
def _extended(m, outs, lo, hi, total):
    """Each row r of m once per solution s in lo[r]:hi[r], followed by outs[s]."""
    width = m.shape[1]
    out = np.empty((total, width + outs.shape[1]), dtype=m.dtype)
    at = 0
    for r in range(m.shape[0]):
        for s in range(lo[r], hi[r]):
            for j in range(width):
                out[at, j] = m[r, j]
            for j in range(outs.shape[1]):
                out[at, width + j] = outs[s, j]
            at += 1
    return out
