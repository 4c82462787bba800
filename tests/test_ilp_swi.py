"""Differential tests: our coverage engine against SWI-Prolog on the same programs."""

from __future__ import annotations

import numpy as np
import pytest
from ilp_swi import SWIPL, head_var, program, rules_program, run

from objcat.ilp import KnowledgeBase, induce, parse_mode, saturate, synthetic
from objcat.ilp.probes import Arena, Rows, child_counts, hit_rows, join_rows, make_probe, probe_spec
from objcat.prolog import Struct, Var

pytestmark = pytest.mark.skipif(SWIPL is None, reason="swipl not installed")

ANGLES = ["0+-15", "30+-15", "60+-15", "90+-15", "180+-15", "999+-15"]
DIRS = ["north", "south", "east", "west", "connected"]


def random_clause(rng: np.random.Generator, n_lits: int):
    """A random body in the plane-set mode language (bound outputs, shared constants,
    repeated variables and sub-sets included)."""
    head, a = head_var("c")
    sets, planes, consts, body = [a], [], [], []
    fresh = iter(Var(f"V{k}") for k in range(100))
    for _ in range(n_lits):
        kind = rng.choice(["member", "member", "angle", "dir", "incl", "n_of_parts",
                           "subset", "intersect"])
        if kind != "member" and kind not in ("subset", "n_of_parts") and not planes \
                or kind == "subset" and len(sets) > 2:
            kind = "member"
        if kind == "member":
            out = planes[rng.integers(len(planes))] if planes and rng.random() < 0.2 \
                else next(fresh)
            body.append(Struct("member", (out, sets[rng.integers(len(sets))])))
            planes.append(out)
        elif kind == "subset":
            sub = next(fresh)
            body.append(Struct("subset", (sub, sets[rng.integers(len(sets))])))
            sets.append(sub)
        elif kind == "intersect":
            body.append(Struct("intersect", (sets[rng.integers(len(sets))],
                                             sets[rng.integers(len(sets))])))
        elif kind == "n_of_parts":
            n = next(fresh) if rng.random() < 0.3 else int(rng.integers(1, 5))
            body.append(Struct("n_of_parts", (sets[rng.integers(len(sets))], n)))
        else:
            p, q = (planes[rng.integers(len(planes))] for _ in range(2))
            pool = ANGLES if kind in ("angle", "incl") else DIRS
            if consts and rng.random() < 0.2:
                value = consts[rng.integers(len(consts))]
            elif rng.random() < 0.2:
                value = next(fresh)
                consts.append(value)
            else:
                value = str(rng.choice(pool))
            if kind == "incl":
                body.append(Struct("incl", (p, value)))
            else:
                name = "angle" if kind == "angle" else str(rng.choice(["dr_xy", "dr_xz"]))
                body.append(Struct(name, (p, q, value)))
    return head, body


@pytest.fixture(scope="module")
def data():
    return synthetic.generate(60, seed=3, clutter=2)


def test_random_clauses_cover_what_swi_proves(data, tmp_path):
    rng = np.random.default_rng(7)
    kb = KnowledgeBase()
    for fact in data.facts:
        kb.add_fact(fact)
    examples = [s for _, s in data.examples]
    rows = kb.intern_examples([Struct("c", (s,)) for s in examples])
    queries = [random_clause(rng, int(rng.integers(1, 6))) for _ in range(2500)]
    expected = run(program(data.facts, examples, queries), tmp_path)
    split = [rng.random(len(examples)) < 0.5, np.ones(len(examples), bool)]
    parts = [set(np.flatnonzero(s).tolist()) for s in split]
    mismatches = []
    for k, (head, body) in enumerate(queries):
        ours = set(np.flatnonzero(kb.covers(head, body, rows)).tolist())
        table = kb.head_table(head, rows)           # the search's path: existence test
        for lit in body[:-1]:
            table = kb.join(table, lit)
        by_exists = set(table.ex[kb.exists(table, body[-1])].tolist())
        by_probes = _probe_counts(kb, head, body, rows, split)
        want = [(len(expected[k] & part), len(expected[k] - part)) for part in parts]
        if ours != expected[k] or by_exists != expected[k] or by_probes != want:
            mismatches.append((k, body, sorted(ours ^ expected[k]),
                               sorted(by_exists ^ expected[k]), by_probes, want))
    assert len(expected) == len(queries)
    assert not mismatches, mismatches[:3]
    covered = [len(v) for v in expected.values()]
    assert 0 < np.mean(covered) < len(examples)     # the test is not trivially all/none


def _probe_counts(kb, head, body, rows, splits) -> list[tuple[int, int]]:
    """(P, N) of the clause by the search's compiled path (objcat.ilp.probes): joins and
    filters through probes, the last literal counted by the kernel, once on the full table
    and once with the literal before it as the kernel's row condition."""
    arena = Arena()
    table = Rows.of(kb.head_table(head, rows))
    tables = [table]
    for j, lit in enumerate(body[:-1]):
        probe = make_probe(kb, lit, table)
        if probe is None:
            table = Rows.of(kb.join(table.table(), lit))
        elif probe.free:
            table = join_rows(table, probe)
        else:
            table = hit_rows(table, probe_spec(table, probe, arena), arena)
        table = table.project(frozenset(_variables(body[j + 1:])))   # drops duplicates
        tables.append(table)
    answers = []
    for is_pos in splits:
        last = make_probe(kb, body[-1], table)
        counts = child_counts(table, [probe_spec(table, last, arena)], arena, is_pos)
        answers.append(tuple(counts[0].tolist()))
        if len(body) > 1:      # the fused path: condition on the literal before the last
            before, prior = tables[-2], make_probe(kb, body[-2], tables[-2])
            if prior is not None and not prior.free:    # a filter: same variables
                last = make_probe(kb, body[-1], before)
                fused = child_counts(before, [probe_spec(before, last, arena)], arena,
                                     is_pos, probe_spec(before, prior, arena))
                assert tuple(fused[0].tolist()) == answers[-1], body
    return answers


def _variables(terms) -> set:
    found = set()
    for term in terms:
        if isinstance(term, Var):
            found.add(term)
        elif isinstance(term, Struct):
            found |= _variables(term.args)
    return found


def _swi_theory_cover(data, theories_rules, target, examples, tmp_path) -> set[int]:
    atoms = [Struct(target, (s,)) for s in examples]
    return run(rules_program(data.facts, theories_rules, atoms), tmp_path)[0]


def test_learned_theories_cover_what_swi_proves(data, tmp_path):
    examples = [s for _, s in data.examples]
    for cls in synthetic.CLASSES:
        problem = synthetic.problem(data, cls, clauselength=5, nodes=2000)
        theory = induce(problem)
        ours = theory.decision(problem.background, [Struct(cls, (s,)) for s in examples]) > 0
        rules = [(r.head, r.body) for r in theory.rules]
        assert set(np.flatnonzero(ours).tolist()) == \
            _swi_theory_cover(data, rules, cls, examples, tmp_path), cls


def test_step_as_background_for_staircase(tmp_path):
    """The paper's section 4 mechanics: a learned ``step`` theory as background for
    ``staircase`` via subset/2 and intersect/2; rules and coverage agree with SWI."""
    data = synthetic.generate(60, seed=5, clutter=1)
    step = induce(synthetic.problem(data, "step", clauselength=5))
    problem = synthetic.problem(data, "staircase", clauselength=6, i=2, nodes=300)
    step.add_to(problem.background)
    problem.modes = [m for m in problem.modes if m.head] + [parse_mode(m) for m in (
        "modeb(*, subset(-part, +planeset))", "modeb(1, step(+part))",
        "modeb(1, intersect(+part, +part))")]
    bottom = saturate(problem.background, problem.positives[0], problem.head_mode,
                      problem.body_modes(), 2)
    steps = [b.literal for b in bottom.literals if b.literal.functor == "step"]
    assert len(steps) >= 2 and any(b.literal.functor == "intersect" for b in bottom.literals)
    stairs = induce(problem)
    examples = [s for _, s in data.examples]
    ours = stairs.decision(problem.background, [Struct("staircase", (s,)) for s in examples])
    rules = [(r.head, r.body) for r in step.rules] + [(r.head, r.body) for r in stairs.rules]
    swi = _swi_theory_cover(data, rules, "staircase", examples, tmp_path)
    assert set(np.flatnonzero(ours > 0).tolist()) == swi
    truth = {k for k, (c, _) in enumerate(data.examples) if c == "staircase"}
    assert truth <= swi     # the cover loop never leaves a positive uncovered
    # a step literal really tests the learned rule: compare with SWI on each sub-set
    sub_rules = [(r.head, r.body) for r in step.rules]
    assert _swi_theory_cover(data, sub_rules, "step", examples, tmp_path) == set(
        np.flatnonzero(step.decision(problem.background,
                                     [Struct("step", (s,)) for s in examples]) > 0).tolist())


def test_papers_two_step_staircase_rule_needs_two_different_steps(tmp_path):
    """``staircase(B) :- subset(C,B), step(C), subset(D,B), step(D), intersect(C,D)``
    (paper, section 4) with a learned ``step``: as intersect/2 needs two different sets,
    a single step (C = D) no longer makes a staircase. Every staircase is covered, no step
    object, and SWI-Prolog proves exactly the same examples."""
    data = synthetic.generate(60, seed=5, clutter=1)
    step = induce(synthetic.problem(data, "step", clauselength=5))
    problem = synthetic.problem(data, "staircase")
    step.add_to(problem.background)
    b, c, d = Var("B"), Var("C"), Var("D")
    rule = (Struct("staircase", (b,)), (
        Struct("subset", (c, b)), Struct("step", (c,)), Struct("subset", (d, b)),
        Struct("step", (d,)), Struct("intersect", (c, d))))
    examples = [s for _, s in data.examples]
    atoms = [Struct("staircase", (s,)) for s in examples]
    ours = problem.background.covers(*rule, problem.background.intern_examples(atoms))
    covered = set(np.flatnonzero(ours).tolist())
    rules = [(r.head, r.body) for r in step.rules] + [rule]
    assert covered == _swi_theory_cover(data, rules, "staircase", examples, tmp_path)
    by_class = {cls: {k for k, (name, _) in enumerate(data.examples) if name == cls}
                for cls in synthetic.CLASSES}
    assert by_class["staircase"] <= covered
    assert not covered & by_class["step"]


def test_step_in_generator_is_the_papers_subset_and_step(tmp_path):
    """``step_in(S, A) :- subset(S, A), step(S)`` (objcat.ilp.problem.part_rule), the
    concept-reuse experiment's generator: the staircase rule written with it covers what
    the paper's ``subset(C,B), step(C), subset(D,B), step(D), intersect(C,D)`` covers, in
    our engine, through the search's compiled probes and in SWI-Prolog."""
    from objcat.ilp.problem import part_rule

    data = synthetic.generate(60, seed=5, clutter=1)
    step = induce(synthetic.problem(data, "step", clauselength=5))
    kb = synthetic.problem(data, "staircase").background
    step.add_to(kb)
    kb.add_rule(*part_rule("step"))
    b, c, d = Var("B"), Var("C"), Var("D")
    head = Struct("staircase", (b,))
    papers = (Struct("subset", (c, b)), Struct("step", (c,)), Struct("subset", (d, b)),
              Struct("step", (d,)), Struct("intersect", (c, d)))
    fused = (Struct("step_in", (c, b)), Struct("step_in", (d, b)), Struct("intersect", (c, d)))
    examples = [s for _, s in data.examples]
    rows = kb.intern_examples([Struct("staircase", (s,)) for s in examples])
    ours = set(np.flatnonzero(kb.covers(head, fused, rows)).tolist())
    assert ours == set(np.flatnonzero(kb.covers(head, papers, rows)).tolist())
    is_pos = np.array([cls == "staircase" for cls, _ in data.examples])
    want = (len(ours & set(np.flatnonzero(is_pos))), len(ours - set(np.flatnonzero(is_pos))))
    assert _probe_counts(kb, head, fused, rows, [is_pos])[0] == want
    rules = [(r.head, r.body) for r in step.rules] + [part_rule("step"), (head, fused)]
    assert ours == _swi_theory_cover(data, rules, "staircase", examples, tmp_path)
    assert 0 < len(ours) < len(examples)


def test_concept_reuse_learns_staircase_from_step_as_swi_proves_it(tmp_path):
    """``Problem.reuse_concept`` (``objcat learn --concept``): a learned ``step`` gives the
    staircase search the modes ``step(+planeset)``, ``step_in(-planeset, +planeset)`` and
    ``intersect/2``; in that language alone (the paper's staircase from step rules) the
    bottom clause holds them, the learned rules use them, and SWI-Prolog proves exactly
    the examples our engine says the theory covers."""
    from objcat.ilp.problem import part_rule

    data = synthetic.generate(60, seed=5, clutter=1)
    step = induce(synthetic.problem(data, "step", clauselength=5))
    problem = synthetic.problem(data, "staircase", clauselength=5, nodes=500, noise=10)
    step.add_to(problem.background)
    problem.modes = [m for m in problem.modes if m.head]
    problem.reuse_concept("step")
    assert {m.key for m in problem.body_modes()} == {("step", 1), ("step_in", 2),
                                                     ("intersect", 2)}
    bottom = saturate(problem.background, problem.positives[0], problem.head_mode,
                      problem.body_modes(), 2)
    assert {"step_in", "intersect"} <= {b.literal.functor for b in bottom.literals}
    stairs = induce(problem)
    assert any("step_in(" in r.clause for r in stairs.rules)
    examples = [s for _, s in data.examples]
    ours = stairs.decision(problem.background, [Struct("staircase", (s,)) for s in examples])
    rules = [(r.head, r.body) for r in step.rules] + [part_rule("step")] + \
        [(r.head, r.body) for r in stairs.rules]
    assert set(np.flatnonzero(ours > 0).tolist()) == \
        _swi_theory_cover(data, rules, "staircase", examples, tmp_path)
