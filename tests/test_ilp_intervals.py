"""Interval bins (``--intervals``): widened bin literals, checked against SWI-Prolog."""

from __future__ import annotations

import numpy as np
import pytest
from ilp_swi import SWIPL, rules_program, run

from objcat.ilp import induce, synthetic
from objcat.ilp.engine import IN_BINS_PL, INTERVAL, KnowledgeBase, bin_centre
from objcat.prolog import Struct, Var, make_list

swi = pytest.mark.skipif(SWIPL is None, reason="swipl not installed")


def _interval_literals(theory) -> list:
    return [lit for r in theory.rules for lit in r.body
            if isinstance(lit, Struct) and lit.functor == INTERVAL[0]]


def test_in_bins_compares_bin_centres():
    kb = KnowledgeBase()
    for k, b in enumerate(["1+-0.25", "1.5+-0.25", "2+-0.25", "-0.5+-0.25"]):
        kb.add_fact(Struct("ratio", (f"p{k}", b)))
    s, x, r = Var("S"), Var("X"), Var("R")
    body = (Struct("member", (x, s)), Struct("ratio", (x, r)),
            Struct("in_bins", (r, "1+-0.25", "1.5+-0.25")))
    examples = kb.intern_examples([Struct("t", (make_list([f"p{k}"]),)) for k in range(4)])
    assert kb.covers(Struct("t", (s,)), body, examples).tolist() == [True, True, False, False]
    assert bin_centre("-0.5+-0.25") == -0.5 and bin_centre("axisZ") is None


@pytest.fixture(scope="module")
def learned():
    data = synthetic.generate(150, seed=4)
    out = {}
    for flag in (False, True):
        out[flag] = {c: induce(synthetic.problem(data, c, clauselength=4, intervals=flag))
                     for c in synthetic.CLASSES}
    return data, out


def test_intervals_widen_rules_and_never_cover_less(learned):
    data, theories = learned
    widened = [lit for t in theories[True].values() for lit in _interval_literals(t)]
    assert widened, "no rule widened a bin"
    assert not any(_interval_literals(t) for t in theories[False].values())
    for lit in widened:
        assert bin_centre(lit.args[1]) < bin_centre(lit.args[2])
    for cls in synthetic.CLASSES:
        off, on = theories[False][cls], theories[True][cls]
        assert len(on.general_rules) <= len(off.general_rules) + 1, cls


@swi
def test_interval_theories_cover_what_swi_proves(learned, tmp_path):
    data, theories = learned
    kb = synthetic.problem(data, "wall").background
    checked = 0
    for cls, theory in theories[True].items():
        if not _interval_literals(theory):
            continue
        examples = [Struct(cls, (s,)) for _, s in data.examples]
        ours = set(np.flatnonzero(theory.decision(kb, examples) > 0).tolist())
        rules = [(r.head, r.body) for r in theory.rules]
        text = rules_program(data.facts, rules, examples) + IN_BINS_PL
        assert run(text, tmp_path)[0] == ours, cls
        checked += 1
    assert checked


def test_widening_crosses_empty_bins_to_half_way_to_a_negative():
    """Positives at 3, 3.5 and 5, negatives at 1 and 6: the score-driven steps stop at
    3.5 (bin 4 holds no positive), the generalisation then takes 5 and grows half-way
    over the empty bins towards each negative (5.5 up; 2.5, 2 down, not 1.5)."""
    from objcat.ilp.learner import widen_bins
    from objcat.ilp.settings import Settings

    kb = KnowledgeBase()
    centres = ["1", "1.5", "2", "2.5", "3", "3.5", "4", "4.5", "5", "5.5", "6"]
    for c in centres:
        kb.add_fact(Struct("ratio", (f"p{c}", f"{c}+-0.25")))
    sets = {"3": True, "3.5": True, "5": True, "1": False, "6": False}
    examples = kb.intern_examples([Struct("t", (make_list([f"p{c}"]),)) for c in sets])
    is_pos = np.array(list(sets.values()))
    s, x = Var("S"), Var("X")
    body = (Struct("member", (x, s)), Struct("ratio", (x, "3+-0.25")))
    wide = widen_bins(kb, Struct("t", (s,)), body, examples, is_pos,
                      Settings().with_("test", minpos=1))
    [test] = [lit for lit in wide if lit.functor == INTERVAL[0]]
    assert test.args[1:] == ("2+-0.25", "5.5+-0.25")
    assert kb.covers(Struct("t", (s,)), wide, examples).tolist() == [True, True, True,
                                                                     False, False]
