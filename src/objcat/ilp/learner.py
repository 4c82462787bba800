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

import heapq
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from objcat.errors import InputError
from objcat.ilp.cache import CoverCache
from objcat.ilp.engine import INTERVAL, KnowledgeBase, Table, bin_centre
from objcat.ilp.probes import (
    Rows,
)
from objcat.ilp.problem import Mode, Problem
from objcat.ilp.scoring import EVALFNS, _decide, acceptable, score
from objcat.ilp.settings import Settings
from objcat.ilp.tables import TableCache
from objcat.ilp.theory import Rule, Theory
from objcat.prolog import Struct, Var, indicator
from objcat.runtime import gc_paused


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


@dataclass
class SearchResult:
    body: tuple[int, ...] | None   # bottom literal indices; None: nothing beat the example
    pos: int
    neg: int
    score: float
    nodes: int
    good: tuple = ()               # set(good, true): every new best (body, P, N) in order


def search(kb: KnowledgeBase, bottom: Bottom, examples: np.ndarray, is_pos: np.ndarray,
           settings: Settings, on_node: Callable[[int], None] | None = None,
           composites: dict | None = None, cache: CoverCache | None = None,
           ids: np.ndarray | None = None) -> SearchResult:
    """Branch-and-bound over clauses from ``bottom`` in ALEPH's open-list order
    (``settings.search``, see the module docstring), scored on ``examples``.

    All children of a node are scored and judged in one compiled pass over its binding
    table (``_judge``: an existence test per child, no rows built, see
    ``objcat.ilp.probes``; a child's examples are counted only as far as the verdict
    needs; where that pass cannot be used, full counts and ``_decide``); a child's own
    table is built only if it is taken from the open list, from the longest cached
    prefix of its body. Sets of variables are bit masks here. ``on_node`` gets the
    number of nodes after each expansion. ``composites``: ``TableCache.composite``'s
    answers, shared by searches whose examples are a subset of the first one's.
    ``cache`` (ALEPH's ``caching``, :mod:`objcat.ilp.cache`): children of at most
    ``cache.max_length`` literals are counted from, or stored in, the coverage cache
    (``ids``: the rows of ``examples`` among the cache's examples).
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
    tables = TableCache(kb, root, lits, need, is_pos, inputs, outputs,
                         {} if composites is None else composites)
    margin = tables.margin = 1e-9 if settings.explore else 0.0
    deadline = None if settings.searchtime == float("inf") else \
        time.perf_counter() + settings.searchtime
    openlist = settings.openlist
    good: list = []
    best = SearchResult(None, 1, 0, score(ev, 1, 0, 1), 0)
    hit = np.zeros(n_ex, dtype=bool)
    hit[root.m[:, 0]] = True
    p = int(np.count_nonzero(hit & is_pos))
    n = int(np.count_nonzero(hit)) - p
    nodes = 1
    if acceptable(settings, p, n) and score(ev, p, n, 1) > best.score:
        best = SearchResult((), p, n, score(ev, p, n, 1), nodes)
        good.append(((), p, n))

    bf = settings.search == "bf"
    first = score(ev, p, n, 1)
    heap = [((1, -first) if bf else (-first, 1)) + (0, 1, (), mask(root.vars), p, n)]
    tie = 1
    code, noise, minpos = EVALFNS.get(ev, 3), float(settings.noise), int(settings.minpos)
    minacc, budget = float(settings.minacc), settings.nodes
    refinements: dict[tuple[int, int], tuple[np.ndarray, list[int]]] = {}
    while heap and nodes < budget:
        if deadline is not None and time.perf_counter() > deadline:
            break                                  # set(searchtime, T): keep the best so far
        _, _, _, length, body, bound, p, n = heapq.heappop(heap)
        if n == 0 or p < settings.minpos or \
                score(ev, p, 0, length + 1) <= best.score - margin:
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
        cached = cache is not None and clen <= cache.max_length
        verdict = None if cached else tables.judge(body, children, rules)
        if verdict is None:
            if cached:
                prefix = [lits[j].literal for j in body]
                counts = cache.counts(kb, bottom.head, [prefix + [lits[k].literal]
                                                        for k in kids],
                                      examples, ids, is_pos)
            else:
                counts = tables.child_counts(body, children)
            top, keep, scores = _decide(counts, *rules, *((margin,) if margin else ()))
            pn, scores = counts.tolist(), scores.tolist()
            verdict = (top, *pn[max(top, 0)], [(i, scores[i], *pn[i]) for i in keep.tolist()])
        top, cp, cn, kept = verdict
        if top >= 0:
            best = SearchResult(body + (kids[top],), cp, cn, score(ev, cp, cn, clen),
                                nodes + top + 1)
            good.append((best.body, cp, cn))
        for i, sc, kp, kn in kept:
            k = kids[i]
            order = (clen, -sc) if bf else (-sc, clen)
            heapq.heappush(heap, (*order, tie, clen, body + (k,), bound | outputs[k], kp, kn))
            tie += 1
        if len(heap) > openlist:                   # set(openlist, W): a beam of W
            heap = heapq.nsmallest(int(openlist), heap)
            heapq.heapify(heap)
        nodes += min(len(kids), budget - nodes)
        if on_node is not None:
            on_node(nodes)
    best.nodes = nodes
    if settings.good:
        best.good = tuple(good)
    return best


@dataclass
class InduceEvent:
    """Progress report for a display: a rule was added, or the search visited nodes."""

    rules: int
    remaining: int
    total: int
    nodes: int
    rule: Rule | None = None


@gc_paused()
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
    rng = np.random.default_rng(0)
    good: list[Rule] = []
    cache = CoverCache(len(everything), settings.cache_clauselength) \
        if settings.caching else None
    while remaining.any():
        left_ids = np.flatnonzero(remaining)
        seeds = [int(left_ids[0])]
        if settings.samplesize > 0 and len(left_ids) > 1:   # ALEPH's samplesize: best of k
            seeds = sorted(rng.choice(left_ids, min(settings.samplesize, len(left_ids)),
                                      replace=False).tolist())
        active = np.r_[remaining, np.ones(len(neg), bool)]
        done, left, shown = total_nodes, int(remaining.sum()), [0]

        def report(n, done=done, left=left, shown=shown):
            if n // 200 > shown[0]:       # about every 200 nodes
                shown[0] = n // 200
                on_event(InduceEvent(len(rules), left, len(pos), done + n))

        chosen = None
        for first in seeds:
            bottom = saturate(kb, problem.positives[first], head_mode, body_modes, settings.i)
            found = search(kb, bottom, everything[active], is_pos[active], settings,
                           report if on_event is not None else None, composites,
                           cache, np.flatnonzero(active))
            total_nodes += found.nodes
            if found.body is not None and found.score < settings.minscore:
                found.body = None                  # ALEPH's minscore: not acceptable
            if chosen is None or (found.body is not None and (
                    chosen[1].body is None or found.score > chosen[1].score)):
                chosen = (first, found, bottom)
            good += [Rule.make(bottom.head, tuple(bottom.literals[k].literal for k in b))
                     .with_cover(gp, gn) for b, gp, gn in found.good]
        first, found, bottom = chosen
        if found.body is None:
            head, body = problem.positives[first], ()
        else:
            head = bottom.head
            body = tuple(bottom.literals[k].literal for k in found.body)
        if settings.intervals and body:
            body = widen_bins(kb, head, body, everything[active], is_pos[active], settings)
        rule = Rule.make(head, body)
        covered = kb.covers(rule.head, rule.body, everything)
        rule = rule.with_cover(int(covered[:len(pos)].sum()), int(covered[len(pos):].sum()))
        newly = covered[:len(pos)] & remaining
        newly[first] = True
        remaining &= ~newly
        rules.append(rule)
        if on_event is not None:
            on_event(InduceEvent(len(rules), int(remaining.sum()), len(pos), total_nodes, rule))
    return Theory(problem.target, tuple(rules), nodes=total_nodes, good=tuple(good),
                  cache_hits=cache.hits if cache else 0,
                  cache_proofs=cache.proofs if cache else 0)


def _bin_slots(body: Sequence) -> list[tuple[int, int]]:
    """(literal, argument) positions of the body's bin constants ('2+-0.25')."""
    return [(k, j) for k, lit in enumerate(body) if isinstance(lit, Struct)
            for j, a in enumerate(lit.args) if bin_centre(a) is not None]


def _bins_of(kb: KnowledgeBase, lit: Struct, j: int) -> list[str]:
    """The bins the background has at argument ``j`` of ``lit``'s predicate, by centre."""
    rows = kb.facts(indicator(lit))
    width = lit.args[j].split("+-")[1]
    seen = {kb.symbols.term(int(v)) for v in np.unique(rows[:, j])} if len(rows) else set()
    same = [b for b in seen if bin_centre(b) is not None and b.split("+-")[1] == width]
    return sorted(same, key=bin_centre)


def widen_bins(kb: KnowledgeBase, head, body: tuple, examples: np.ndarray,
               is_pos: np.ndarray, settings: Settings) -> tuple:
    """``--intervals``: widen the clause's bin constants, one bin at a time, to intervals
    of consecutive bins while its score (the search's evalfn) on ``examples`` goes up and
    it stays acceptable, then let each interval grow over the bins that add no negative
    (:func:`_generalised`); a widened ``p(B, '2+-0.25')`` is written
    ``p(B, R), in_bins(R, '2+-0.25', '3+-0.25')``."""
    spans = {slot: _bins_of(kb, body[slot[0]], slot[1]) for slot in _bin_slots(body)}
    bounds = {slot: (b.index(body[slot[0]].args[slot[1]]),) * 2
              for slot, b in spans.items() if body[slot[0]].args[slot[1]] in b}

    def written(bnds) -> tuple:
        out = []
        for k, lit in enumerate(body):
            mine = [(j, b) for (kk, j), b in bnds.items() if kk == k and b[0] != b[1]]
            args = list(lit.args)
            for (kk, j), (lo, hi) in bnds.items():
                if kk == k and lo == hi:    # one bin: the constant itself (maybe moved)
                    args[j] = spans[(k, j)][lo]
            if not mine:
                out.append(Struct(lit.functor, tuple(args)))
                continue
            tests = []
            for j, (lo, hi) in mine:
                var = Var(f"_Bin{k}_{j}")
                args[j] = var
                tests.append(Struct(INTERVAL[0], (var, spans[(k, j)][lo], spans[(k, j)][hi])))
            out += [Struct(lit.functor, tuple(args)), *tests]
        return tuple(out)

    def covers(bnds) -> np.ndarray:
        return kb.covers(head, written(bnds), examples)

    def value(bnds) -> float | None:
        covered = covers(bnds)
        p, n = int(np.sum(covered & is_pos)), int(np.sum(covered & ~is_pos))
        return score(settings.evalfn, p, n, 1 + len(body)) if acceptable(settings, p, n) \
            else None

    best = value(bounds)
    while best is not None:
        step = None
        for slot, (lo, hi) in bounds.items():
            for new in ((lo - 1, hi), (lo, hi + 1)):
                if 0 <= new[0] and new[1] < len(spans[slot]):
                    tried = value({**bounds, slot: new})
                    if tried is not None and tried > best and (step is None or tried > step[0]):
                        step = (tried, slot, new)
        if step is None:
            break
        best, bounds = step[0], {**bounds, step[1]: step[2]}
    if best is None:
        return written(bounds)
    for slot in bounds:
        bounds = {**bounds, slot: _generalised(slot, bounds, spans[slot], covers, is_pos)}
    return written(bounds)


def _generalised(slot, bounds: dict, span: list, covers: Callable, is_pos: np.ndarray
                 ) -> tuple[int, int]:
    """The interval of ``slot`` grown, on each side, over the bins whose examples hold no
    negative the clause does not cover already: up to the last bin with a positive, then
    half-way to the first bin that would add a negative (all the way when none does).

    The score-driven steps stop at the first bin without a positive left to cover, so a
    rule learned from steps with convex-hull ratios 3-5 and 7 stays at 3-5 and misses a
    new step at 6; the bins up to the nearest negative are as much evidence for the
    class as against it, and the middle of that gap is the choice that assumes least
    (the margin of a threshold between the two classes). A bin constant is one value per
    plane, so the clause with the interval [lo, hi] covers exactly the examples that one
    of its single bins covers: the covers of each single bin (the other slots as they
    are) give every interval's without more proofs."""
    lo, hi = bounds[slot]
    single = [covers({**bounds, slot: (b, b)}) for b in range(len(span))]
    held = np.logical_or.reduce(single[lo:hi + 1])
    negatives = held & ~is_pos

    def reach(order: range) -> int:
        last_pos = blocked = None
        for b in order:
            if (single[b] & ~is_pos & ~negatives).any():
                blocked = b
                break
            if (single[b] & is_pos).any():
                last_pos = b
        start = order.start - order.step
        inner = last_pos if last_pos is not None else start
        if blocked is None:
            return order.stop - order.step if len(order) else start
        return inner + order.step * ((abs(blocked - inner) - 1 + 1) // 2)

    return reach(range(lo - 1, -1, -1)), reach(range(hi + 1, len(span)))
