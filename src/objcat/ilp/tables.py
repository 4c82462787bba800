"""The search's binding tables: the rows of recently expanded clauses, and child scoring.

A module of its own because it is the search's memory and its cost model; the cover
loop (:mod:`objcat.ilp.learner`) asks it for the verdict on a node's children.
"""

from __future__ import annotations

import bisect

import numpy as np

from objcat.ilp.engine import KnowledgeBase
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
    count_hits,
    first_rows,
    join_rows,
    kernel_layout,
    key_starts,
    make_probe,
    pack_keys,
    probe_spec,
    selected_rows,
    take,
)
from objcat.ilp.scoring import _judge
from objcat.prolog import Struct, Var


class TableCache:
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
        self.margin = 0.0                           # > 0: ALEPH's explore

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
            extra = (self.margin,) if self.margin else ()    # explore only: same call else
            status, top, p, n, keep, scores, rows = _judge(
                scope.m, self.is_pos, specs, kids, self.arena.data, pre, sel, *rules, *extra)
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
