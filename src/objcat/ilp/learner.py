"""ALEPH's learning loop: saturate, search the subsumption lattice, cover, repeat.

``induce`` follows ALEPH's ``induce/0``: take the first positive not yet covered,
saturate it into the most specific clause of the mode language (the bottom clause, to
variable depth ``i``), run a branch-and-bound search over clauses built from the bottom
clause's literals (each literal's input variables bound by the head or by an earlier
literal, at most ``clauselength`` literals with the head), keep the best clause by
``evalfn`` that is acceptable (``noise``, ``minpos``, ``minacc``), add it to the theory
and drop the positives it covers. When no clause beats the example itself, the example
is added as a ground fact, as ALEPH's ``find_clause`` does (its search starts from the
seed as the selected clause; ``minpos`` only bars a clause from replacing it).

The open list is ordered as ALEPH's: ``search=bf`` (its default) takes shorter clauses
first and, among clauses of one length, the best scored; ``search=heuristic`` the best
scored first and, among equal scores, the shorter. Equal keys leave in the order they
came in, as ALEPH's assert/retract queue does.

The search is exact for the given node budget: clauses are enumerated canonically
(literals in bottom-clause order, so each clause is built once), each child's coverage
comes from one join on its parent's binding table, and a child is only kept open when
its optimistic score (all of its positives, no negatives) can beat the best so far.
"""

from __future__ import annotations

import bisect
import gc
import heapq
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
from numba import njit

from objcat.errors import InputError
from objcat.ilp.engine import KnowledgeBase, Table
from objcat.ilp.probes import (
    ALL_ROWS,
    ENGINE,
    KEY_BITS,
    MAX_KEY_VARS,
    NO_CONDITION,
    SPEC_WIDTH,
    UNKNOWN,
    Arena,
    Probe,
    Rows,
    condition_rows,
    count_hits,
    first_rows,
    join_rows,
    kernel_layout,
    key_starts,
    make_probe,
    pack_keys,
    probe_spec,
    scan_hits,
    selected_rows,
    take,
)
from objcat.ilp.problem import Mode, Problem, Settings
from objcat.ilp.terms import Struct, Var
from objcat.ilp.theory import Rule, Theory


@dataclass(frozen=True)
class BottomLiteral:
    literal: Struct
    inputs: frozenset
    outputs: frozenset


@dataclass(frozen=True)
class Bottom:
    head: Struct
    literals: tuple[BottomLiteral, ...]

    def later_inputs(self) -> list[frozenset]:
        """Variables still needed after literal k: those of literals k+1..end."""
        need, acc = [], frozenset()
        for lit in reversed(self.literals):
            need.append(acc)
            acc = acc | lit.inputs | lit.outputs
        need.reverse()
        return [acc] + need     # index 0: after the head only


def saturate(kb: KnowledgeBase, example, head_mode: Mode, body_modes: list[Mode],
             depth: int) -> Bottom:
    """The bottom clause of ``example``: every mode literal true of it, to depth ``depth``."""
    sym = kb.symbols
    var_of: dict[int, Var] = {}
    types: dict[Var, set] = {}
    var_depth: dict[Var, int] = {}

    def var_for(sid: int, typ: str, d: int) -> Var:
        var = var_of.get(sid)
        if var is None:
            var = var_of[sid] = Var(f"V{len(var_of)}")
            var_depth[var] = d
        types.setdefault(var, set()).add(typ)
        return var

    head_args = []
    for arg, spec in zip(example.args, head_mode.args, strict=True):
        head_args.append(arg if spec.kind == "#" else var_for(sym.intern(arg), spec.type, 0))
    head = Struct(example.functor, tuple(head_args))
    literals: list[BottomLiteral] = []
    seen: set = set()
    for d in range(1, depth + 1):
        frontier = {v: t for v, t in types.items()}
        for mode in body_modes:
            inpos = [p for p, a in enumerate(mode.args) if a.kind == "+"]
            pools = [[v for v, t in frontier.items() if mode.args[p].type in t
                      and var_depth[v] < d] for p in inpos]
            if any(not pool for pool in pools):
                continue
            combos = [c for c in _combinations(pools)     # at least one input is new
                      if d == 1 or max(var_depth[v] for v in c) == d - 1]
            if not combos:
                continue
            sid_of = {v: s for s, v in var_of.items()}
            slots = [Var(f"_S{p}") for p in range(len(mode.args))]
            table = Table(np.arange(len(combos)),
                          {slots[p]: np.array([sid_of[c[k]] for c in combos], dtype=np.int64)
                           for k, p in enumerate(inpos)})
            result = kb.join(table, Struct(mode.name, tuple(slots)))
            counts: dict[int, int] = {}
            for row in range(len(result)):
                ex = int(result.ex[row])
                if mode.recall is not None and counts.get(ex, 0) >= mode.recall:
                    continue
                counts[ex] = counts.get(ex, 0) + 1
                args, outs = [], set()
                for p, spec in enumerate(mode.args):
                    sid = int(result.cols[slots[p]][row])
                    if spec.kind == "+":
                        args.append(combos[ex][inpos.index(p)])
                    elif spec.kind == "#":
                        args.append(sym.term(sid))
                    else:
                        var = var_for(sid, spec.type, d)
                        args.append(var)
                        outs.add(var)
                lit = Struct(mode.name, tuple(args))
                if lit in seen:
                    continue
                seen.add(lit)
                ins = frozenset(combos[ex])
                literals.append(BottomLiteral(lit, ins, frozenset(outs) - ins))
    return Bottom(head, tuple(literals))


def _combinations(pools) -> list[tuple]:
    out = [()]
    for pool in pools:
        out = [c + (v,) for c in out for v in pool]
    return out


EVALFNS = {"coverage": 0, "compression": 1, "accuracy": 2}    # anything else: laplace


def score(evalfn: str, p: int, n: int, length: int) -> float:
    """ALEPH's evalfn of a clause covering p positives and n negatives, length literals."""
    if evalfn == "coverage":
        return p - n
    if evalfn == "compression":
        return p - n - length + 1
    if evalfn == "accuracy":
        return p / (p + n) if p + n else 0.0
    return (p + 1) / (p + n + 2)


@njit(cache=True, inline="always")
def _score(ev, p, n, length):
    """``score`` with the evalfn as its code in EVALFNS (3: laplace), as a float."""
    if ev == 0:
        return float(p - n)
    if ev == 1:
        return float(p - n - length + 1)
    if ev == 2:
        return p / (p + n) if p + n else 0.0
    return (p + 1) / (p + n + 2)


def acceptable(settings: Settings, p: int, n: int) -> bool:
    return (n <= settings.noise and p >= settings.minpos
            and (p / (p + n) if p + n else 0.0) >= settings.minacc)


@njit(cache=True)
def _decide(counts, ev, length, maxlen, noise, minpos, minacc, best, budget):
    """The search's verdict on a node's children (``counts``: their P, N), in order.

    Child i (of the first ``budget``) becomes the best clause when it is acceptable and
    beats ``best``, and is kept open when it may still be refined into a better one than
    the best so far. Returns the index of the last new best (-1: none), the children kept
    open, and every child's score.
    """
    top = -1
    keep = np.empty(min(len(counts), budget), dtype=np.int64)
    kept = 0
    scores = np.empty(len(keep))
    for i in range(len(keep)):
        p, n = counts[i, 0], counts[i, 1]
        s = _score(ev, p, n, length)
        scores[i] = s
        if _beats(ev, p, n, length, noise, minpos, minacc, best):
            top, best = i, s
        if length < maxlen and n > 0 and p >= minpos and _score(ev, p, 0, length + 1) > best:
            keep[kept] = i
            kept += 1
    return top, keep[:kept], scores


@njit(cache=True, inline="always")
def _beats(ev, p, n, length, noise, minpos, minacc, best):
    """Is a clause covering (p, n) acceptable and better than ``best``? (Once false, it
    stays false as n grows.)"""
    return n <= noise and p >= minpos and (p / (p + n) if p + n else 0.0) >= minacc \
        and _score(ev, p, n, length) > best


@njit(cache=True, inline="always")
def _most_negatives(ev, p, length, noise, minpos, minacc, best):
    """The most negatives a clause covering p positives may cover and still be the best
    clause (-1: none; at most ``noise``)."""
    q = -1
    while q + 1 <= noise and _beats(ev, p, q + 1, length, noise, minpos, minacc, best):
        q += 1
    return q


@njit(cache=True)
def _judge(m, is_pos, specs, kids, data, pre, sel, ev, length, maxlen, noise, minpos,
           minacc, best, budget):
    """``count_hits`` and ``_decide`` in one pass that counts only what the verdict needs.

    Rows come grouped by example, positives first (else status -2: use the two-step
    path). A child's positives are counted; if they could make it worth keeping open its
    negatives are counted too (a kept child's counts go on the open list), else only
    until it can no longer be the best clause (with noise 0: its first negative). The
    verdict is the one ``_decide`` gives on the full counts. Returns status (-1: an
    UNKNOWN spec, n > 0: n ENGINE specs; nothing judged), the last new best (-1: none)
    and its P, N, the children kept open (rows: index, P, N) and their scores, and the
    rows that counted (as ``count_hits``).
    """
    empty = np.zeros(0, dtype=np.int64)
    status = 0
    for i in range(len(kids)):
        if specs[kids[i], 0] == UNKNOWN:
            return -1, -1, 0, 0, np.zeros((0, 3), np.int64), np.zeros(0), empty
        if specs[kids[i], 0] < 0:
            status += 1
    rows, total = condition_rows(m, data, pre, sel)
    if status:
        return status, -1, 0, 0, np.zeros((0, 3), np.int64), np.zeros(0), rows[:total]
    after = np.empty(total, dtype=np.int64)
    end = total
    split = total      # the first row of a negative example
    positive = False
    for t in range(total - 1, -1, -1):
        if t + 1 < total and m[rows[t + 1], 0] != m[rows[t], 0]:
            end = t + 1
        after[t] = end
        if is_pos[m[rows[t], 0]]:
            positive = True
        elif positive:
            return -2, -1, 0, 0, np.zeros((0, 3), np.int64), np.zeros(0), rows[:total]
        else:
            split = t
    n = min(len(kids), budget)
    keep = np.empty((n, 3), dtype=np.int64)
    scores = np.empty(n)
    top, top_p, top_n, kept = -1, 0, 0, 0
    for i in range(n):
        s = specs[kids[i]]
        p, t = scan_hits(m, rows, after, 0, split, s, data, total)
        opens = length < maxlen and p >= minpos and _score(ev, p, 0, length + 1) > best
        most = total if opens else _most_negatives(ev, p, length, noise, minpos, minacc, best)
        if most < 0:
            continue            # neither the best nor kept open, whatever its negatives
        q, t = scan_hits(m, rows, after, t, total, s, data, most)
        if t < total:
            continue            # stopped early: not the best, not kept open
        if _beats(ev, p, q, length, noise, minpos, minacc, best):
            top, top_p, top_n, best = i, p, q, _score(ev, p, q, length)
        if opens and q > 0 and _score(ev, p, 0, length + 1) > best:
            keep[kept, 0], keep[kept, 1], keep[kept, 2] = i, p, q
            scores[kept] = _score(ev, p, q, length)
            kept += 1
    return 0, top, top_p, top_n, keep[:kept], scores[:kept], rows[:total]


@dataclass
class SearchResult:
    body: tuple[int, ...] | None   # bottom literal indices; None: nothing beat the example
    pos: int
    neg: int
    score: float
    nodes: int


def search(kb: KnowledgeBase, bottom: Bottom, examples: np.ndarray, is_pos: np.ndarray,
           settings: Settings, on_node: Callable[[int], None] | None = None,
           composites: dict | None = None) -> SearchResult:
    """Branch-and-bound over clauses from ``bottom`` in ALEPH's open-list order
    (``settings.search``, see the module docstring), scored on ``examples``.

    All children of a node are scored and judged in one compiled pass over its binding
    table (``_judge``: an existence test per child, no rows built, see
    ``objcat.ilp.probes``; a child's examples are counted only as far as the verdict
    needs; where that pass cannot be used, full counts and ``_decide``); a child's own
    table is built only if it is taken from the open list, from the longest cached
    prefix of its body. Sets of variables are bit masks here. ``on_node`` gets the
    number of nodes after each expansion. ``composites``: ``_TableCache.composite``'s
    answers, shared by searches whose examples are a subset of the first one's.
    """
    ev, maxlen = settings.evalfn, settings.clauselength
    need = bottom.later_inputs()
    lits = bottom.literals
    n_ex = len(examples)
    is_pos = np.ascontiguousarray(is_pos, dtype=np.bool_)

    root = Rows.of(kb.head_table(bottom.head, examples).project(need[0]))
    bits: dict[Var, int] = {}

    def mask(variables) -> int:
        return sum(bits.setdefault(v, 1 << len(bits)) for v in variables)

    inputs = [mask(lit.inputs) for lit in lits]
    outputs = [mask(lit.outputs) for lit in lits]
    tables = _TableCache(kb, root, lits, need, is_pos, inputs, outputs,
                         {} if composites is None else composites)
    best = SearchResult(None, 1, 0, score(ev, 1, 0, 1), 0)
    hit = np.zeros(n_ex, dtype=bool)
    hit[root.m[:, 0]] = True
    p = int(np.count_nonzero(hit & is_pos))
    n = int(np.count_nonzero(hit)) - p
    nodes = 1
    if acceptable(settings, p, n) and score(ev, p, n, 1) > best.score:
        best = SearchResult((), p, n, score(ev, p, n, 1), nodes)

    bf = settings.search == "bf"
    first = score(ev, p, n, 1)
    heap = [((1, -first) if bf else (-first, 1)) + (0, 1, (), mask(root.vars), p, n)]
    tie = 1
    code, noise, minpos = EVALFNS.get(ev, 3), float(settings.noise), int(settings.minpos)
    minacc, budget = float(settings.minacc), settings.nodes
    refinements: dict[tuple[int, int], tuple[np.ndarray, list[int]]] = {}
    while heap and nodes < budget:
        _, _, _, length, body, bound, p, n = heapq.heappop(heap)
        if n == 0 or p < settings.minpos or score(ev, p, 0, length + 1) <= best.score:
            continue
        start = body[-1] + 1 if body else 0
        found = refinements.get((start, bound))
        if found is None:
            kids = [k for k in range(start, len(lits)) if not inputs[k] & ~bound]
            found = refinements[(start, bound)] = (np.array(kids, dtype=np.int64), kids)
        children, kids = found
        if not kids:
            continue
        clen = length + 1
        rules = (code, clen, maxlen, noise, minpos, minacc, float(best.score), budget - nodes)
        verdict = tables.judge(body, children, rules)
        if verdict is None:
            counts = tables.child_counts(body, children)
            top, keep, scores = _decide(counts, *rules)
            pn, scores = counts.tolist(), scores.tolist()
            verdict = (top, *pn[max(top, 0)], [(i, scores[i], *pn[i]) for i in keep.tolist()])
        top, cp, cn, kept = verdict
        if top >= 0:
            best = SearchResult(body + (kids[top],), cp, cn, score(ev, cp, cn, clen),
                                nodes + top + 1)
        for i, sc, kp, kn in kept:
            k = kids[i]
            order = (clen, -sc) if bf else (-sc, clen)
            heapq.heappush(heap, (*order, tie, clen, body + (k,), bound | outputs[k], kp, kn))
            tie += 1
        nodes += min(len(kids), budget - nodes)
        if on_node is not None:
            on_node(nodes)
    best.nodes = nodes
    return best


class _TableCache:
    """Binding tables of recently expanded clauses (bounded in rows), and child scoring.

    A body literal whose outputs no later body literal uses is applied as an existence
    filter, not a join (its outputs stay unbound: *deferred*); a refinement that uses
    them joins it then. ``member(B,A), member(C,A), member(D,A)`` thus costs one row per
    example instead of n^3, and coverage is unchanged (the literal's answers are only
    needed where a later literal reads them). A child that reads a deferred literal's
    outputs is tested through a *composite* probe instead of a join: "the child holds for
    some values of those outputs", keyed by the variables the table binds and computed
    once from the root table (``composite``).
    """

    def __init__(self, kb: KnowledgeBase, root: Rows, lits, need, is_pos: np.ndarray,
                 inputs: list[int], outputs: list[int], composites: dict,
                 max_rows: int = 2_000_000):
        self.kb, self.lits, self.need, self.max_rows = kb, lits, need, max_rows
        self.root, self.shared = root, composites
        self.plans: dict[tuple, tuple | None] = {}   # (layout, groups): composite specs
        self.composite_specs: dict[tuple, list[int] | None] = {}   # (layout, k, uses)
        self.composite_probes: dict[tuple, Probe | None] = {}       # (k, uses, its vars)
        self.undeferred: dict[tuple, Rows | None] = {}          # uses: root joined with them
        self.is_pos = is_pos
        self.cache: dict[tuple, Rows] = {((), ()): root}
        self.rows = len(root)
        self.arena = Arena()
        self.probes: dict = {}
        self.uses = [lit.inputs | lit.outputs for lit in lits]
        self.reads = [i | o for i, o in zip(inputs, outputs, strict=True)]   # as bit masks
        self.writes = outputs
        self.layouts: dict[tuple, int] = {}
        self.probe_keys: dict[tuple[int, int], tuple] = {}   # (k, layout): probes' key
        self.templates: list[np.ndarray] = []     # per column layout: the fixed specs known
        self.flags: dict = {}
        self.deferred: dict[tuple, tuple] = {}    # per body: its deferred literals
        self.groups: dict = {}
        self.selected: dict[tuple[int, int], tuple[Rows, np.ndarray]] = {}
        self.selected_rows = 0
        self.starts: dict[int, tuple[np.ndarray, np.ndarray | None]] = {}
        self.keeps: dict[tuple, frozenset] = {}     # per table: deferred literals' inputs

    def probe(self, k: int, rows: Rows) -> Probe | None:
        """Literal k's probe for tables over ``rows.vars`` (memoised while valid)."""
        key = self.probe_keys.get((k, self.layout(rows)))
        if key is None:
            key = self.probe_keys[(k, rows.layout)] = (k, self.uses[k].intersection(rows.vars))
        found = self.probes.get(key)
        if found is None or not found.valid_for(rows):
            found = make_probe(self.kb, self.lits[k].literal, rows)
            if found is not None and found.cacheable:
                self.probes[key] = found
        return found

    def spec(self, k: int, rows: Rows) -> np.ndarray | None:
        """Literal k's probe over ``rows`` as the kernels read it (None: use the engine).

        Kept per table (its values are fixed, so the answers a built-in computed for them
        stay valid; the rows of ``rows.specs``), and for ground facts per column layout,
        shared by all tables.
        """
        found = self.specs(rows)[k]
        if found[0] == UNKNOWN:
            fixed = self.templates[rows.layout][k]
            if fixed[0] != UNKNOWN:
                found[:] = fixed
            else:
                probe = self.probe(k, rows)
                if probe is None:
                    found[0] = ENGINE
                else:
                    found[:] = probe_spec(rows, probe, self.arena)
                    if probe.fixed:
                        fixed[:] = found
        return None if found[0] == ENGINE else found

    def specs(self, rows: Rows) -> np.ndarray:
        """The spec rows of ``rows`` (UNKNOWN where not asked for yet)."""
        if rows.specs is None:
            rows.specs = self.templates[self.layout(rows)].copy()
        return rows.specs

    def layout(self, rows: Rows) -> int:
        """The search's id of ``rows.vars`` (its column layout)."""
        if rows.layout < 0:
            rows.layout = self.layouts.setdefault(rows.vars, len(self.layouts))
            if rows.layout == len(self.templates):
                self.templates.append(np.full((len(self.lits), SPEC_WIDTH), UNKNOWN,
                                              dtype=np.int64))
        return rows.layout

    def filter(self, rows: Rows, k: int) -> Rows:
        """The rows for which literal k has a solution (its free variables not added)."""
        found = self.selected.get((k, id(rows)))
        if found is not None and found[0] is rows:
            return Rows(take(rows.m, found[1]), rows.vars)
        spec = self.spec(k, rows)
        if spec is None:
            return rows.take(self.kb.exists(rows.table(), self.lits[k].literal))
        selected, m = selected_rows(rows.m, spec, self.arena.data)
        self._select(rows, k, selected)
        return Rows(m, rows.vars)

    def join(self, rows: Rows, k: int) -> Rows:
        """Every row extended by each solution of literal k."""
        probe = self.probe(k, rows)
        if probe is None:
            return Rows.of(self.kb.join(rows.table(), self.lits[k].literal))
        if not probe.free:
            return self.filter(rows, k)
        starts = None
        if len(probe.bound) == 1:
            found = self.starts.get(id(probe.keys))
            if found is None or found[0] is not probe.keys:
                found = self.starts[id(probe.keys)] = (probe.keys, key_starts(probe.keys))
            starts = found[1]
        joined = join_rows(rows, probe, starts)
        if not probe.distinct:
            first = first_rows(joined.m)
            if len(first) < len(joined):
                joined = Rows(take(joined.m, first), joined.vars)
        return joined

    def child_counts(self, body: tuple[int, ...], children: np.ndarray) -> np.ndarray:
        """(P, N) of ``body`` plus each child literal, in the order of ``children``.

        Children that read no deferred literal's outputs are scored on the table of the
        body without its last literal, counting only rows where that literal holds (it is
        always an existence filter there: nothing after it reads its outputs), so the
        node's own table is built only when one of its children is expanded.
        """
        flags = self.deferrable(body)
        if True not in flags:
            scope, given = self._scope(body, flags, ())
            return self._score(body, flags, scope, given, children)
        out = np.empty((len(children), 2), dtype=np.int64)
        for uses, _, members in self._groups(self.deferred[body], children):
            scope, given = self._scope(body, flags, uses)
            out[members] = self._score(body, flags, scope, given, children[members])
        return out

    def judge(self, body: tuple[int, ...], children: np.ndarray, rules: tuple):
        """``_judge``'s verdict on the children of ``body`` (``rules``: ``_decide``'s
        arguments after the counts), or None where the children need exact counts first
        (a literal has no probe, or, scored on more than one table, a child is the new
        best: the verdicts of the others depend on the order).

        Children scored on different tables are judged per table against the same best
        so far, which is exact as long as none of them beats it.
        """
        flags = self.deferrable(body)
        if True not in flags:
            return self._verdict(body, flags, (), children, rules)
        groups = self._groups(self.deferred[body], children)
        if len(groups) == 1 and not groups[0][0]:
            return self._verdict(body, flags, (), children, rules)
        verdict = self._composite_verdict(body, flags, groups, children, rules)
        if verdict is not None:
            return verdict
        if len(groups) == 1:
            return self._verdict(body, flags, groups[0][0], groups[0][1], rules)
        kept = []
        for uses, members, positions in groups:
            budget = bisect.bisect_left(positions, rules[-1])
            verdict = self._verdict(body, flags, uses, members, (*rules[:-1], budget))
            if verdict is None or verdict[0] >= 0:
                return None
            kept += [(positions[i], *rest) for i, *rest in verdict[3]]
        return -1, 0, 0, sorted(kept)

    def _verdict(self, body, flags, uses, children: np.ndarray, rules: tuple):
        """``_judge`` on the table children reading ``uses`` are scored on (None: a
        literal has no probe)."""
        scope, given = self._scope(body, flags, uses)
        return self._judged(body, scope, given, children, rules)

    def _composite_verdict(self, body, flags, groups, children: np.ndarray, rules: tuple):
        """``_judge`` on all children in one pass over the table the children reading no
        deferred outputs are scored on; a child reading the outputs of deferred literals
        is tested through its composite probe (``composite``). None: a composite is not
        available, or the children need exact counts (as ``judge``)."""
        scope, given = self._scope(body, flags, ())
        plan = (self.layout(scope), id(groups))
        found = self.plans.get(plan)
        if found is None:
            at, specs, plain = [], [], []
            for uses, members, positions in groups:
                if not uses:
                    plain += members.tolist()
                for k, i in zip(members.tolist(), positions, strict=True) if uses else ():
                    at.append(i)
                    specs.append(self.composite(k, uses, scope))
            found = self.plans[plan] = None if any(s is None for s in specs) else \
                (np.array(at), np.array(specs), np.arange(len(children)), plain)
        if found is None:
            return None
        return self._judged(body, scope, given, children, rules, found)

    def _judged(self, body, scope: Rows, given, children: np.ndarray, rules: tuple,
                plan: tuple | None = None):
        """``_judge`` of ``children`` on ``scope`` (rows where ``given`` holds), their
        specs computed where not known yet; ``plan``: the positions of children tested
        through composites, their specs, the kernel's child indices, the other children."""
        sel, pre = self._condition(body, scope, given)
        for _ in range(2):
            specs, kids, plain = self.specs(scope), children, children.tolist()
            if plan is not None:
                at, composites, kids, plain = plan
                specs = specs[children]
                specs[at] = composites
            status, top, p, n, keep, scores, rows = _judge(
                scope.m, self.is_pos, specs, kids, self.arena.data, pre, sel, *rules)
            if status != -1:
                break
            for k in plain:
                self.spec(k, scope)
        if pre is given and status != -1:
            self._select(scope, body[-1], rows)
        if status:
            return None
        return top, p, n, [(i, sc, kp, kn) for (i, kp, kn), sc in
                           zip(keep.tolist(), scores.tolist(), strict=True)] if len(keep) else []

    def composite(self, k: int, uses: tuple[int, ...], rows: Rows) -> list[int] | None:
        """The spec over ``rows`` of "literal k holds for some values of the outputs of the
        deferred literals ``uses``" (None: not available), so a child reading deferred
        outputs is scored without joining them into the table.

        Its probe is keyed by the variables of those literals that ``rows`` binds; its
        keys come from the search's root table joined with ``uses`` and literal k, so they
        hold for every table of this search and of later searches on fewer examples.
        """
        at = (rows.layout, k, uses)
        if at in self.composite_specs:
            return self.composite_specs[at]
        literals = [self.lits[d].literal for d in uses] + [self.lits[k].literal]
        names: dict[Var, int] = {}
        for lit in literals:
            for arg in (lit.args if isinstance(lit, Struct) else ()):
                if isinstance(arg, Var) and arg in rows.index:
                    names.setdefault(arg, len(names))
        bound = tuple(names)
        probe = self.composite_probes.get((k, uses, bound), False)
        if probe is False:
            probe = self.composite_probes[(k, uses, bound)] = \
                self._composite_probe(k, uses, literals, names)
        spec = self.composite_specs[at] = None if probe is None else \
            probe_spec(rows, probe, self.arena)
        return spec

    def _composite_probe(self, k: int, uses, literals, names: dict[Var, int]) -> Probe | None:
        """Literal k's composite through ``uses``, keyed by the variables of ``names``
        (those the table binds), from the cover loop's shared store (None: not available).
        """
        bound = tuple(names)
        if not bound or len(bound) > MAX_KEY_VARS:
            return None
        key = (tuple(_renamed(lit, names) for lit in literals), len(bound),
               tuple(names.get(v) for v in self.root.vars))
        found = self.shared.get(key, False)
        if found is False:
            keys = self._composite_keys(uses, k, bound)
            found = self.shared[key] = None if keys is None else \
                kernel_layout(keys, len(bound))
        if found is None:
            return None
        layout, region = found      # kept as the kernels read it, made once
        return Probe(bound, (), region, np.zeros((0, 0), np.int64), True, layout=layout)

    def _composite_keys(self, uses, k: int, bound: tuple[Var, ...]) -> np.ndarray | None:
        """Sorted packed values of ``bound`` in the root table joined with the literals
        ``uses`` and k (None: too large, or a literal other than ground facts would be
        asked with an input unbound)."""
        if uses not in self.undeferred:
            table = self.root
            for d in uses:
                table = self._joined(table, d)
                if table is None:
                    break
            self.undeferred[uses] = table
        table = self.undeferred[uses]
        if table is not None:
            table = self._joined(table, k)
        if table is None or len(self.kb.symbols) >= 2 ** KEY_BITS:
            return None
        return np.unique(pack_keys(table.m[:, [table.index[v] for v in bound]]))

    def _joined(self, rows: Rows, k: int) -> Rows | None:
        """``join`` for ``_composite_keys`` (None: see there)."""
        if not self.lits[k].inputs <= rows.index.keys() and \
                not self.kb.facts_only(self.lits[k].literal):
            return None
        joined = self.join(rows, k)
        return joined if len(joined) <= self.max_rows // 8 else None

    def _groups(self, deferred: tuple[int, ...], children: np.ndarray) -> list:
        """Children by the deferred literals whose outputs they read (in order of first
        appearance), as (those literals, the children, their positions). (``children``
        is one of the search's cached refinement arrays, alive as long as this cache.)"""
        key = (deferred, id(children))
        found = self.groups.get(key)
        if found is None:
            groups: dict[tuple, list[int]] = {}
            for i, k in enumerate(children.tolist()):
                used = self.reads[k]
                uses = tuple([d for d in deferred if self.writes[d] & used])
                groups.setdefault(uses, []).append(i)
            found = self.groups[key] = [(u, children[m], m) for u, m in groups.items()]
        return found

    def _score(self, body, flags, scope: Rows, given, children: np.ndarray) -> np.ndarray:
        """(P, N) of each child on ``scope`` (rows where ``given`` holds), probes first."""
        specs = self.specs(scope)
        sel, pre = self._condition(body, scope, given)
        counts, status, rows = count_hits(scope.m, self.is_pos, specs, children,
                                          self.arena.data, pre, sel)
        if status < 0:
            kids = children.tolist()
            engine = [i for i, k in enumerate(kids) if self.spec(k, scope) is None]
            if engine and given is not None:    # rare: use the node's own table
                return self._score(body, flags, self.table(body, flags), None, children)
            counts, status, rows = count_hits(scope.m, self.is_pos, specs, children,
                                              self.arena.data, pre, sel)
        if pre is given:
            self._select(scope, body[-1], rows)
        if status:
            for i in np.flatnonzero(counts[:, 0] < 0).tolist():
                hit = self.kb.exists(scope.table(), self.lits[int(children[i])].literal)
                counts[i] = self._counts(scope.m[hit, 0])
        return counts

    def _condition(self, body, scope: Rows, given) -> tuple[np.ndarray, np.ndarray]:
        """(rows, row condition) the kernels score ``scope`` on: the rows the node's last
        literal kept when they are known (``_select``), else all rows with ``given``."""
        if given is None:
            return ALL_ROWS, NO_CONDITION
        found = self.selected.get((body[-1], id(scope)))
        if found is not None and found[0] is scope:
            return found[1], NO_CONDITION
        return ALL_ROWS, given

    def _select(self, rows: Rows, k: int, selected: np.ndarray) -> None:
        """Keep the rows of ``rows`` literal k holds for (bounded), for ``filter``: the
        children of a node are scored on its parent's table with its last literal as the
        row condition, so when one of them is expanded, the node's own table is those rows.
        """
        while self.selected_rows + len(selected) > self.max_rows // 2 and self.selected:
            self.selected_rows -= len(self.selected.pop(next(iter(self.selected)))[1])
        old = self.selected.pop((k, id(rows)), None)
        if old is not None:
            self.selected_rows -= len(old[1])
        self.selected[(k, id(rows))] = (rows, selected)
        self.selected_rows += len(selected)

    def _scope(self, body, flags, uses) -> tuple[Rows, np.ndarray | None]:
        """The table children reading ``uses`` are scored on, and a row condition."""
        if not uses and body:
            prefix = self.table(body[:-1], flags[:-1])
            given = self.spec(body[-1], prefix)
            if given is not None:
                return prefix, given
        scope = self.table(body, flags)
        for d in uses:
            scope = self.join(scope, d)
        return scope, None

    def _counts(self, ex: np.ndarray) -> tuple[int, int]:
        hit = np.zeros(len(self.is_pos), dtype=bool)
        hit[ex] = True
        p = int(np.count_nonzero(hit & self.is_pos))
        return p, int(np.count_nonzero(hit)) - p

    def deferrable(self, body: tuple[int, ...]) -> tuple[bool, ...]:
        """Per body literal: are its outputs unused by the literals after it?"""
        found = self.flags.get(body)
        if found is None:
            if not body:
                return ()
            parent = self.flags.get(body[:-1]) or self.deferrable(body[:-1])
            k = body[-1]
            used, writes = self.reads[k], self.writes
            found = self.flags[body] = tuple([
                f and not writes[j] & used for j, f in zip(body, parent, strict=False)
            ]) + (bool(writes[k]),)
            self.deferred[body] = tuple([j for j, f in zip(body, found, strict=True) if f])
        return found

    def table(self, body: tuple[int, ...], flags: tuple[bool, ...]) -> Rows:
        """The binding table of ``body`` with these literals deferred (from the cache)."""
        found = self.cache.get((body, flags))
        if found is not None:
            return found
        cut = len(body)
        while (body[:cut], flags[:cut]) not in self.cache:
            cut -= 1
        key = (body[:cut], flags[:cut])
        table, keep = self.cache[key], self.keeps.get(key)
        if keep is None:
            keep = frozenset().union(*(self.lits[k].inputs for k, f in
                                       zip(*key, strict=True) if f))
        for j in range(cut, len(body)):
            k = body[j]
            if flags[j]:      # its inputs must survive projection until it is joined
                table = self.filter(table, k)
                keep = keep | self.lits[k].inputs
            else:
                table = self.join(table, k).project(self.need[k + 1] | keep)
            key = (body[:j + 1], flags[:j + 1])
            self._put(key, table)
            self.keeps[key] = keep
        return table

    def _put(self, key: tuple, table: Rows) -> None:
        while self.rows + len(table) > self.max_rows and len(self.cache) > 1:
            oldest = next(k for k in self.cache if k[0])
            self.rows -= len(self.cache.pop(oldest))
        self.cache[key] = table
        self.rows += len(table)


def _renamed(term, names: dict[Var, int]):
    """``term`` with its variables numbered by first appearance (``names``, extended),
    so literals of different bottom clauses that say the same compare equal."""
    if isinstance(term, Var):
        return names.setdefault(term, len(names))
    if isinstance(term, Struct):
        return (term.functor, *(_renamed(a, names) for a in term.args))
    return ("const", type(term).__name__, term)


@contextmanager
def _gc_paused():
    """No cyclic garbage collection while the cover loop runs: a search allocates
    hundreds of thousands of small tuples (open-list entries, table keys) that make no
    cycles, and the collector walking them costs more than they ever hold."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


@dataclass
class InduceEvent:
    """Progress report for a display: a rule was added, or the search visited nodes."""

    rules: int
    remaining: int
    total: int
    nodes: int
    rule: Rule | None = None


@_gc_paused()
def induce(problem: Problem, on_event: Callable[[InduceEvent], None] | None = None) -> Theory:
    """ALEPH's cover loop on ``problem``; returns the theory (rules in the order found).
    The engine's errors (a background clause it cannot answer) name the problem's file."""
    try:
        return _induce(problem, on_event)
    except InputError as exc:
        if exc.source is not None:
            raise
        raise InputError(problem.source, exc.problem) from None


def _induce(problem: Problem, on_event: Callable[[InduceEvent], None] | None) -> Theory:
    kb, settings = problem.background, problem.settings
    head_mode, body_modes = problem.head_mode, problem.body_modes()
    pos = kb.intern_examples(problem.positives)
    neg = kb.intern_examples(problem.negatives).reshape(-1, pos.shape[1])
    everything = np.concatenate([pos, neg])
    is_pos = np.r_[np.ones(len(pos), bool), np.zeros(len(neg), bool)]
    remaining = np.ones(len(pos), dtype=bool)
    rules: list[Rule] = []
    total_nodes = 0
    composites: dict = {}     # valid for every search: their examples only shrink
    while remaining.any():
        first = int(np.flatnonzero(remaining)[0])
        bottom = saturate(kb, problem.positives[first], head_mode, body_modes, settings.i)
        active = np.r_[remaining, np.ones(len(neg), bool)]
        done, left, shown = total_nodes, int(remaining.sum()), [0]

        def report(n, done=done, left=left, shown=shown):
            if n // 200 > shown[0]:       # about every 200 nodes
                shown[0] = n // 200
                on_event(InduceEvent(len(rules), left, len(pos), done + n))

        found = search(kb, bottom, everything[active], is_pos[active], settings,
                       report if on_event is not None else None, composites)
        total_nodes += found.nodes
        if found.body is None:
            head, body = problem.positives[first], ()
        else:
            head = bottom.head
            body = tuple(bottom.literals[k].literal for k in found.body)
        rule = Rule.make(head, body)
        covered = kb.covers(rule.head, rule.body, everything)
        rule = rule.with_cover(int(covered[:len(pos)].sum()), int(covered[len(pos):].sum()))
        newly = covered[:len(pos)] & remaining
        newly[first] = True
        remaining &= ~newly
        rules.append(rule)
        if on_event is not None:
            on_event(InduceEvent(len(rules), int(remaining.sum()), len(pos), total_nodes, rule))
    return Theory(problem.target, tuple(rules), nodes=total_nodes)
