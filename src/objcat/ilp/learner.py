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
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from objcat.ilp.engine import KnowledgeBase, Table
from objcat.ilp.probes import (
    Arena,
    Probe,
    Rows,
    child_counts,
    first_rows,
    hit_rows,
    join_rows,
    make_probe,
    probe_spec,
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


def score(evalfn: str, p: int, n: int, length: int) -> float:
    """ALEPH's evalfn of a clause covering p positives and n negatives, length literals."""
    if evalfn == "coverage":
        return p - n
    if evalfn == "compression":
        return p - n - length + 1
    if evalfn == "accuracy":
        return p / (p + n) if p + n else 0.0
    return (p + 1) / (p + n + 2)


def acceptable(settings: Settings, p: int, n: int) -> bool:
    return (n <= settings.noise and p >= settings.minpos
            and (p / (p + n) if p + n else 0.0) >= settings.minacc)


@dataclass
class SearchResult:
    body: tuple[int, ...] | None   # bottom literal indices; None: nothing beat the example
    pos: int
    neg: int
    score: float
    nodes: int


def search(kb: KnowledgeBase, bottom: Bottom, examples: np.ndarray, is_pos: np.ndarray,
           settings: Settings, on_node: Callable[[int], None] | None = None) -> SearchResult:
    """Best-first branch-and-bound over clauses from ``bottom``, scored on ``examples``.

    All children of a node are scored in one compiled pass over its binding table (an
    existence test per child, no rows built, see ``objcat.ilp.probes``); a child's own
    table is built only if it is taken from the open list, from the longest cached
    prefix of its body.
    """
    ev, maxlen = settings.evalfn, settings.clauselength
    need = bottom.later_inputs()
    lits = bottom.literals
    inputs = [lit.inputs for lit in lits]
    n_ex = len(examples)
    is_pos = np.ascontiguousarray(is_pos, dtype=np.bool_)

    root = Rows.of(kb.head_table(bottom.head, examples).project(need[0]))
    tables = _TableCache(kb, root, lits, need, is_pos)
    best = SearchResult(None, 1, 0, score(ev, 1, 0, 1), 0)
    hit = np.zeros(n_ex, dtype=bool)
    hit[root.m[:, 0]] = True
    p = int(np.count_nonzero(hit & is_pos))
    n = int(np.count_nonzero(hit)) - p
    nodes = 1
    if acceptable(settings, p, n) and score(ev, p, n, 1) > best.score:
        best = SearchResult((), p, n, score(ev, p, n, 1), nodes)

    def key(value: float, length: int) -> tuple:
        return (length, -value) if settings.search == "bf" else (-value, length)

    heap = [(*key(score(ev, p, n, 1), 1), 0, 1, (), frozenset(root.vars), p, n)]
    tie = 1
    while heap and nodes < settings.nodes:
        *_, length, body, bound, p, n = heapq.heappop(heap)
        if score(ev, p, 0, length + 1) <= best.score or n == 0 or p < settings.minpos:
            continue
        start = body[-1] + 1 if body else 0
        children = [k for k in range(start, len(lits)) if inputs[k] <= bound]
        if not children:
            continue
        clen = length + 1
        for k, (cp, cn) in zip(children, tables.child_counts(body, children), strict=True):
            nodes += 1
            cbody = body + (k,)
            cscore = score(ev, cp, cn, clen)
            if acceptable(settings, cp, cn) and cscore > best.score:
                best = SearchResult(cbody, cp, cn, cscore, nodes)
            if on_node is not None:
                on_node(nodes)
            if clen < maxlen and cn > 0 and cp >= settings.minpos \
                    and score(ev, cp, 0, clen + 1) > best.score:
                heapq.heappush(heap, (*key(cscore, clen), tie, clen, cbody,
                                      bound | lits[k].outputs, cp, cn))
                tie += 1
            if nodes >= settings.nodes:
                break
    best.nodes = nodes
    return best


class _TableCache:
    """Binding tables of recently expanded clauses (bounded in rows), and child scoring.

    A body literal whose outputs no later body literal uses is applied as an existence
    filter, not a join (its outputs stay unbound: *deferred*); a refinement that uses
    them joins it then. ``member(B,A), member(C,A), member(D,A)`` thus costs one row per
    example instead of n^3, and coverage is unchanged (the literal's answers are only
    needed where a later literal reads them).
    """

    def __init__(self, kb: KnowledgeBase, root: Rows, lits, need, is_pos: np.ndarray,
                 max_rows: int = 2_000_000):
        self.kb, self.lits, self.need, self.max_rows = kb, lits, need, max_rows
        self.is_pos = is_pos
        self.cache: dict[tuple, Rows] = {((), ()): root}
        self.rows = len(root)
        self.arena = Arena()
        self.probes: dict = {}
        self.uses = [lit.inputs | lit.outputs for lit in lits]
        self.outputs = [lit.outputs for lit in lits]
        self.layouts: dict[tuple, int] = {}
        self.fixed_specs: dict[tuple[int, int], list[int]] = {}
        self.flags: dict = {}

    def probe(self, k: int, rows: Rows) -> Probe | None:
        """Literal k's probe for tables over ``rows.vars`` (memoised while valid)."""
        bound = self.uses[k].intersection(rows.index)
        found = self.probes.get((k, bound))
        if found is None or not found.valid_for(rows):
            found = make_probe(self.kb, self.lits[k].literal, rows)
            if found is not None and (found.fixed or found.done is not None):
                self.probes[(k, bound)] = found
        return found

    def spec(self, k: int, rows: Rows) -> list[int] | None:
        """Literal k's probe over ``rows`` as the kernels read it (None: use the engine).

        Kept per table (its values are fixed, so the answers a built-in computed for them
        stay valid), and for ground facts per column layout, shared by all tables.
        """
        found = rows.specs.get(k, False)
        if found is False:
            if rows.layout < 0:
                rows.layout = self.layouts.setdefault(rows.vars, len(self.layouts))
            found = self.fixed_specs.get((k, rows.layout), False)
            if found is False:
                probe = self.probe(k, rows)
                found = None if probe is None else probe_spec(rows, probe, self.arena)
                if probe is not None and probe.fixed:
                    self.fixed_specs[(k, rows.layout)] = found
            rows.specs[k] = found
        return found

    def filter(self, rows: Rows, k: int) -> Rows:
        """The rows for which literal k has a solution (its free variables not added)."""
        spec = self.spec(k, rows)
        if spec is None:
            return rows.take(self.kb.exists(rows.table(), self.lits[k].literal))
        return hit_rows(rows, spec, self.arena)

    def join(self, rows: Rows, k: int) -> Rows:
        """Every row extended by each solution of literal k."""
        probe = self.probe(k, rows)
        if probe is None:
            return Rows.of(self.kb.join(rows.table(), self.lits[k].literal))
        if not probe.free:
            return self.filter(rows, k)
        joined = join_rows(rows, probe)
        if not probe.distinct:
            first = first_rows(joined.m)
            if len(first) < len(joined):
                joined = Rows(joined.m[first], joined.vars)
        return joined

    def child_counts(self, body: tuple[int, ...], children: list[int]) -> list:
        """(P, N) of ``body`` plus each child literal, in the order of ``children``.

        Children that read no deferred literal's outputs are scored on the table of the
        body without its last literal, counting only rows where that literal holds (it is
        always an existence filter there: nothing after it reads its outputs), so the
        node's own table is built only when one of its children is expanded.
        """
        flags = self.deferrable(body)
        deferred = [k for k, f in zip(body, flags, strict=True) if f]
        if not deferred:
            scopes = {(): range(len(children))}
        else:
            scopes: dict[tuple, list[int]] = {}
            for i, k in enumerate(children):
                used = self.uses[k]
                uses = tuple(d for d in deferred if not self.outputs[d].isdisjoint(used))
                scopes.setdefault(uses, []).append(i)
        out = [None] * len(children)
        for uses, members in scopes.items():
            scope, given = self._scope(body, flags, uses)
            specs = [self.spec(children[i], scope) for i in members]
            if given is not None and None in specs:    # rare: use the node's own table
                scope, given = self.table(body, flags), None
                specs = [self.spec(children[i], scope) for i in members]
            fast = [(i, p) for i, p in zip(members, specs, strict=True) if p is not None]
            for i, spec in zip(members, specs, strict=True):
                if spec is None:
                    hit = self.kb.exists(scope.table(), self.lits[children[i]].literal)
                    out[i] = self._counts(scope.m[hit, 0])
            if fast:
                counts = child_counts(scope, [p for _, p in fast], self.arena, self.is_pos,
                                      given)
                for (i, _), c in zip(fast, counts.tolist(), strict=True):
                    out[i] = c
        return out

    def _scope(self, body, flags, uses) -> tuple[Rows, list[int] | None]:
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
            k = body[-1]
            used = self.uses[k]
            found = tuple(f and self.outputs[j].isdisjoint(used) for j, f in
                          zip(body[:-1], self.deferrable(body[:-1]), strict=True))
            found = self.flags[body] = found + (bool(self.outputs[k]),)
        return found

    def table(self, body: tuple[int, ...], flags: tuple[bool, ...]) -> Rows:
        """The binding table of ``body`` with these literals deferred (from the cache)."""
        found = self.cache.get((body, flags))
        if found is not None:
            return found
        cut = len(body)
        while (body[:cut], flags[:cut]) not in self.cache:
            cut -= 1
        table = self.cache[(body[:cut], flags[:cut])]
        keep = frozenset().union(*(self.lits[k].inputs for k, f in
                                   zip(body[:cut], flags[:cut], strict=True) if f))
        for j in range(cut, len(body)):
            k = body[j]
            if flags[j]:      # its inputs must survive projection until it is joined
                table = self.filter(table, k)
                keep = keep | self.lits[k].inputs
            else:
                table = self.join(table, k).project(self.need[k + 1] | keep)
            self._put((body[:j + 1], flags[:j + 1]), table)
        return table

    def _put(self, key: tuple, table: Rows) -> None:
        while self.rows + len(table) > self.max_rows and len(self.cache) > 1:
            oldest = next(k for k in self.cache if k[0])
            self.rows -= len(self.cache.pop(oldest))
        self.cache[key] = table
        self.rows += len(table)


@dataclass
class InduceEvent:
    """Progress report for a display: a rule was added, or the search visited nodes."""

    rules: int
    remaining: int
    total: int
    nodes: int
    rule: Rule | None = None


def induce(problem: Problem, on_event: Callable[[InduceEvent], None] | None = None) -> Theory:
    """ALEPH's cover loop on ``problem``; returns the theory (rules in the order found)."""
    kb, settings = problem.background, problem.settings
    head_mode, body_modes = problem.head_mode, problem.body_modes()
    pos = kb.intern_examples(problem.positives)
    neg = kb.intern_examples(problem.negatives).reshape(-1, pos.shape[1])
    everything = np.concatenate([pos, neg])
    is_pos = np.r_[np.ones(len(pos), bool), np.zeros(len(neg), bool)]
    remaining = np.ones(len(pos), dtype=bool)
    rules: list[Rule] = []
    total_nodes = 0
    while remaining.any():
        first = int(np.flatnonzero(remaining)[0])
        bottom = saturate(kb, problem.positives[first], head_mode, body_modes, settings.i)
        active = np.r_[remaining, np.ones(len(neg), bool)]
        done, left = total_nodes, int(remaining.sum())

        def report(n, done=done, left=left):
            if on_event is not None and n % 200 == 0:
                on_event(InduceEvent(len(rules), left, len(pos), done + n))

        found = search(kb, bottom, everything[active], is_pos[active], settings, report)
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
