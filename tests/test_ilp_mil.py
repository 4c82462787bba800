"""Meta-interpretive learning, metarules and recursive theories (SWI-Prolog as reference)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from ilp_swi import SWIPL, rules_program, run

from objcat.cli import main
from objcat.errors import InputError
from objcat.ilp import KnowledgeBase, Problem, Settings
from objcat.ilp.metarules import LIBRARY, library, parse_metarules, read_metarules
from objcat.ilp.mil import learn
from objcat.ilp.theory import parse_theory
from objcat.prolog import Struct, make_list, parse_term

swi = pytest.mark.skipif(SWIPL is None, reason="swipl not installed")

FAMILY = [("ann", "bob"), ("bob", "cid"), ("cid", "dan"), ("dan", "eve"), ("ann", "amy"),
          ("amy", "ada"), ("zed", "ann"), ("eve", "fay")]


def _ancestors(parents) -> set[tuple[str, str]]:
    closure = set(parents)
    while True:
        more = {(a, d) for a, b in closure for c, d in closure if b == c} - closure
        if not more:
            return closure
        closure |= more


def family_problem(**settings) -> Problem:
    people = sorted({p for pair in FAMILY for p in pair})
    truth = _ancestors(FAMILY)
    rng = np.random.default_rng(3)
    pos = sorted(truth)
    neg = [(a, b) for a in people for b in people if (a, b) not in truth]
    neg = [neg[i] for i in rng.choice(len(neg), 12, replace=False)]
    return Problem([Struct("parent", p) for p in FAMILY],
                   [Struct("ancestor", p) for p in pos[::2]],
                   [Struct("ancestor", n) for n in neg],
                   ["modeh(1, ancestor(+person, +person))",
                    "modeb(*, parent(+person, -person))"], Settings(**settings))


def test_ancestor_is_learned_exactly():
    result = learn(family_problem(), library(["identity", "chain", "tailrec", "curry"]))
    clauses = [r.clause for r in result.theory.rules]
    assert clauses == ["ancestor(A,B) :- parent(A,B).",
                       "ancestor(A,B) :- parent(A,C), ancestor(C,B)."]
    assert not result.exhausted and result.invented == ()
    # exactly the transitive closure, also on pairs it never saw
    people = sorted({p for pair in FAMILY for p in pair})
    atoms = [Struct("ancestor", (a, b)) for a in people for b in people]
    kb = family_problem().background
    covered = result.theory.decision(kb, atoms) > 0
    truth = _ancestors(FAMILY)
    assert [tuple(a.args) in truth for a in atoms] == covered.tolist()


@swi
def test_learned_recursive_program_covers_what_swi_proves(tmp_path):
    problem = family_problem()
    result = learn(problem, library(["identity", "chain", "tailrec"]))
    people = sorted({p for pair in FAMILY for p in pair})
    atoms = [Struct("ancestor", (a, b)) for a in people for b in people]
    ours = set(np.flatnonzero(result.theory.decision(problem.background, atoms)).tolist())
    rules = [(r.head, r.body) for r in result.theory.rules]
    facts = [Struct("parent", p) for p in FAMILY]
    assert run(rules_program(facts, rules, atoms), tmp_path)[0] == ours


def _chain_kb(n: int):
    kb = KnowledgeBase()
    for k in range(n):
        kb.add_fact(Struct("edge", (f"n{k}", f"n{k + 1}")))
    return kb


def test_engine_answers_recursive_background_depth_bounded():
    kb = _chain_kb(12)
    for clause in ("path(A,B) :- edge(A,B)", "path(A,B) :- edge(A,C), path(C,B)"):
        head, body = parse_term(clause).args
        kb.add_clause(head, [body] if body.functor != "," else list(body.args))
    assert kb.recursive == {("path", 2)}
    head, body = parse_term("q(A)"), [parse_term("path(n0, A)")]
    ex = kb.intern_examples([Struct("q", (f"n{k}",)) for k in range(13)])
    kb.depth = 5                       # path of length k needs k nested resolutions
    assert kb.covers(head, body, ex).tolist() == [False] + [True] * 5 + [False] * 7
    kb.depth = 20
    kb._memo.clear()
    assert kb.covers(head, body, ex).tolist() == [False] + [True] * 12


STAIRS = """
staircase([A,B,C]) :- step3(A,B,C).
staircase([A,B,C|D]) :- step3(A,B,C), staircase([C|D]).
step3(A,B,C) :- angle(A,B,'90+-15'), angle(A,C,'0+-15').
"""


def _stair_facts(rng, n_examples: int):
    """Random planes (vertical v / horizontal h) in random order, angle facts between
    every two of an example: recursive staircases and everything else."""
    facts, examples = [], []
    for e in range(n_examples):
        kinds = rng.choice(["v", "h"], size=int(rng.integers(1, 9)))
        if rng.random() < 0.4:          # a real staircase: v h v h ... v
            kinds = np.array(["v", "h"] * int(rng.integers(1, 5)) + ["v"])
        names = [f"p{e}_{k}" for k in range(len(kinds))]
        for i, a in enumerate(names):
            for j, b in enumerate(names):
                if i != j:
                    facts.append(Struct("angle", (a, b, "0+-15" if kinds[i] == kinds[j]
                                                  else "90+-15")))
        examples.append(Struct("staircase", (make_list(names),)))
    return facts, examples


@swi
def test_recursive_list_theory_decisions_are_swis(tmp_path):
    rng = np.random.default_rng(7)
    facts, examples = _stair_facts(rng, 60)
    kb = KnowledgeBase()
    for fact in facts:
        kb.add_fact(fact)
    theories = parse_theory(STAIRS)
    target = next(t for t in theories if t.target == ("staircase", 1))
    for other in theories:
        if other is not target:
            other.add_to(kb)
    ours = set(np.flatnonzero(target.decision(kb, examples)).tolist())
    rules = [(r.head, r.body) for t in theories for r in t.rules]
    swi_covered = run(rules_program(facts, rules, examples), tmp_path)[0]
    assert ours == swi_covered
    assert 10 < len(ours) < 50


def test_list_recursion_with_invented_predicate_is_learned():
    rng = np.random.default_rng(11)
    facts, examples = _stair_facts(rng, 50)
    kb = KnowledgeBase()
    for fact in facts:
        kb.add_fact(fact)
    truth = STAIRS_TRUTH(kb, examples)
    problem = Problem(kb, [e for e, t in zip(examples, truth, strict=True) if t],
                      [e for e, t in zip(examples, truth, strict=True) if not t],
                      ["modeh(1, staircase(+planeset))", "modeb(*, member(-plane, +planeset))",
                       "modeb(*, angle(+plane, +plane, #anglebin))"], Settings(clauselength=4))
    result = learn(problem, library(["list_base", "list_tailrec", "fork_curry"]))
    assert result.invented == ("staircase_1",)
    assert len(result.theory.rules) == 3
    decided = result.theory.decision(kb, examples) > 0
    assert decided.tolist() == list(truth)


def STAIRS_TRUTH(kb, examples):  # noqa: N802 - the reference program as a function
    theories = parse_theory(STAIRS)
    target = next(t for t in theories if t.target == ("staircase", 1))
    rules = [(r.head, r.body) for t in theories for r in t.rules if t is not target]
    from objcat.ilp.sld import proves_with
    prover = kb.prover(rules + [(r.head, r.body) for r in target.rules])
    return [any(proves_with(prover, (r.head, r.body), e) for r in target.rules)
            for e in examples]


def test_metarule_syntax_error_names_file_line_col(tmp_path):
    path = tmp_path / "m.pl"
    path.write_text("metarule(chain, [P,Q,R], [P,A,B], [[Q,A,C],[R,C,B]]).\n"
                    "metarule(bad, [P,Q], [P,A,B], [[Q,A,B]).\n")
    with pytest.raises(InputError) as err:
        read_metarules(path)
    assert str(err.value).startswith(f"{path}:2:")
    assert "syntax error" in str(err.value)


@pytest.mark.parametrize("text, problem", [
    ("foo(a).", "expected metarule"),
    ("metarule(x, [P], [P,A], []).", "non-empty list"),
    ("metarule(x, [Q], [P,A], [[Q,A]]).", "head's predicate"),
    ("metarule(x, [P,Q,C], [P,A], [[Q,A]]).", "does not occur"),
    ("metarule(x, [P], [P,A], [[R,A]]).", "not in the existentials"),
])
def test_malformed_metarules_are_refused_with_their_place(text, problem):
    with pytest.raises(InputError) as err:
        parse_metarules("\n" + text, "m.pl")
    assert str(err.value).startswith("m.pl:2:1") and problem in str(err.value)


def test_library_metarules_read_back():
    assert {"identity", "chain", "tailrec", "precon", "postcon", "curry"} <= set(LIBRARY)
    chain = LIBRARY["chain"]
    assert str(chain) == "chain: P(A, B) :- Q(A, C), R(C, B)"
    assert LIBRARY["curry"].constants == (LIBRARY["curry"].existential[2],)


def test_budget_exhaustion_says_so_and_keeps_the_best_program():
    result = learn(family_problem(nodes=40), library(["identity", "chain", "tailrec"]))
    assert result.exhausted
    assert "ran out of its budget" in result.message
    assert result.theory.rules          # the best program met so far
    assert result.theory.rules[0].clause == "ancestor(A,B) :- parent(A,B)."


def _write_family(tmp_path):
    problem = family_problem()
    stem = tmp_path / "fam"
    (tmp_path / "fam.b").write_text(
        ":- modeh(1, ancestor(+person, +person)).\n:- modeb(*, parent(+person, -person)).\n"
        + "".join(f"parent({a},{b}).\n" for a, b in FAMILY))
    (tmp_path / "fam.f").write_text("".join(f"{p}.\n" for p in problem.positives))
    (tmp_path / "fam.n").write_text("".join(f"{n}.\n" for n in problem.negatives))
    return stem


def test_cli_learns_and_classifies_with_mil(tmp_path, capsys):
    stem = _write_family(tmp_path)
    assert main(["learn", str(stem), "--class", "ancestor", "--method", "mil",
                 "--metarules", "identity,tailrec", "--json", "--out",
                 str(tmp_path / "r.pl")]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [r["clause"] for r in data["rules"]] == [
        "ancestor(A,B) :- parent(A,B).", "ancestor(A,B) :- parent(A,C), ancestor(C,B)."]
    assert {"seconds", "nodes"} <= set(data) and data["rules"][0]["neg"] == 0
    assert main(["classify", str(tmp_path / "r.pl"), str(stem), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["fn"] == 0 and data["fp"] == 0 and data["tp"] > 0
    bad = tmp_path / "m.pl"
    bad.write_text("metarule(x, [P,Q], [P,A,B], [[Q,A,B]]\n")
    assert main(["learn", str(stem), "--method", "mil", "--metarules", str(bad),
                 "--out", str(tmp_path / "x.pl")]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:" in err and "Traceback" not in err


def test_engine_covers_clauses_with_list_heads_as_swi_would():
    """The scene pipeline asks kb.covers rule by rule with the theory in the background."""
    rng = np.random.default_rng(5)
    facts, examples = _stair_facts(rng, 40)
    kb = KnowledgeBase()
    for fact in facts:
        kb.add_fact(fact)
    theories = parse_theory(STAIRS)
    for theory in theories:
        theory.add_to(kb)
    assert ("staircase", 1) in kb.recursive
    target = next(t for t in theories if t.target == ("staircase", 1))
    rows = kb.intern_examples(examples)
    by_rule = np.zeros(len(examples), bool)
    for rule in target.rules:
        by_rule |= kb.covers(rule.head, rule.body, rows)
    assert by_rule.tolist() == (target.decision(kb, examples) > 0).tolist()
    assert by_rule.tolist() == STAIRS_TRUTH(kb, examples)
