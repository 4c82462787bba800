"""One ordered theory for all classes (objcat.ilp.multiclass), checked against SWI-Prolog."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest
from ilp_swi import BUILTINS_PL, SWIPL

from objcat.ilp import OneVsRestRules, synthetic
from objcat.ilp.engine import KnowledgeBase
from objcat.ilp.multiclass import PREDICATE, most_precise, order_rules
from objcat.ilp.theory import Rule, Theory
from objcat.prolog import Struct, Var, format_term, make_list

swi = pytest.mark.skipif(SWIPL is None, reason="swipl not installed")


@pytest.fixture(scope="module")
def fitted():
    data = synthetic.generate(120, seed=4)
    kb = synthetic.problem(data, "wall").background
    model = OneVsRestRules(kb, ["modeh(1, cls(+planeset))", *synthetic.MODES], clauselength=4)
    X = [s for _, s in data.examples]
    y = [c for c, _ in data.examples]
    return data, model.fit(X, y), X, y


def test_decision_list_gives_every_example_one_class_and_keeps_counts_honest(fitted):
    data, model, X, y = fitted
    dlist = order_rules(model.theories_, model.kb_, X, y)
    said = dlist.predict(model.kb_, X)
    assert all(s in synthetic.CLASSES for s in said)
    truth = np.array(y, dtype=object)
    # the counts of each entry are those of the examples no earlier entry fired on
    left = np.ones(len(X), bool)
    for entry in dlist.entries:
        theory = model.theories_[entry.cls]
        fired = Theory(theory.target, (entry.rule,)).decision(
            model.kb_, [Struct(entry.cls, (x,)) for x in X]) > 0
        assert entry.pos == int(np.sum(fired & left & (truth == entry.cls)))
        assert entry.neg == int(np.sum(fired & left & (truth != entry.cls)))
        assert entry.pos > 0
        left &= ~fired
    assert np.mean(said == truth) >= np.mean(most_precise(model.theories_, model.kb_, X) == truth)
    assert np.mean(said == truth) > 0.9


def test_order_is_by_laplace_on_what_is_left_and_default_is_the_majority_left():
    kb = KnowledgeBase()
    sets = [make_list([f"p{i}"]) for i in range(8)]
    # p0-p3: a (p3 also flagged b); p4-p5: b; p6-p7: c, covered by nothing
    for i in range(4):
        kb.add_fact(Struct("fa", (f"p{i}",)))
    for i in (3, 4, 5):
        kb.add_fact(Struct("fb", (f"p{i}",)))
    labels = ["a"] * 4 + ["b"] * 2 + ["c"] * 2
    x, s = Var("X"), Var("S")

    def theory(cls, pred):
        return Theory((cls, 1), (Rule(Struct(cls, (s,)), (Struct("member", (x, s)),
                                                          Struct(pred, (x,)))),))
    dlist = order_rules({"a": theory("a", "fa"), "b": theory("b", "fb")}, kb, sets, labels)
    # fa: 4/0 (laplace 5/6) first; fb then fires on p4, p5 only: 2/0
    assert [(e.cls, e.pos, e.neg) for e in dlist.entries] == [("a", 4, 0), ("b", 2, 0)]
    assert dlist.default == "c"
    assert dlist.predict(kb, sets).tolist() == labels


@swi
def test_written_decision_list_answers_as_swi_prolog(tmp_path, fitted):
    data, model, X, y = fitted
    dlist = order_rules(model.theories_, model.kb_, X[:80], y[:80])
    ours = dlist.predict(model.kb_, X).tolist()
    lines = [":- style_check(-singleton).", ":- style_check(-discontiguous).", BUILTINS_PL]
    lines += [f":- dynamic({p}/{n})." for p, n in (("angle", 3), ("incl", 2), ("dr_xy", 3),
                                                   ("dr_xz", 3))]
    lines += [format_term(f) + "." for f in sorted(data.facts, key=lambda f: f.functor)]
    lines.append(dlist.to_prolog())
    lines += [f"ex({k}, {format_term(x)})." for k, x in enumerate(X)]
    lines.append(f"main :- forall(ex(K, X), (once({PREDICATE}(X, C)), format('~w ~w~n', "
                 "[K, C]))).")
    path = tmp_path / "dlist.pl"
    path.write_text("\n".join(lines) + "\n")
    out = subprocess.run([SWIPL, "-q", "-g", "main", "-t", "halt", str(path)],
                         capture_output=True, text=True, timeout=120, check=True).stdout
    swi_said = dict(line.split() for line in out.splitlines())
    assert [swi_said[str(k)] for k in range(len(X))] == ours
