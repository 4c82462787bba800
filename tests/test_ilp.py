"""The ILP learner: Prolog I/O, problems, the trains problem, estimators, CLI, bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from sklearn.base import clone

from objcat.cli import main
from objcat.errors import InputError
from objcat.ilp import (
    OneVsRestRules,
    Problem,
    RuleClassifier,
    induce,
    parse_theory,
    read_theory,
    synthetic,
)
from objcat.ilp.probes import ALL_ROWS, NO_CONDITION, Arena, Probe, Rows, count_hits, probe_spec
from objcat.prolog import Struct, Var, format_term, list_items, parse_term, parse_text
from objcat.relational.aleph import dataset_problem

TRAINS = Path(__file__).parent / "data" / "trains" / "trains"
TEXTBOOK = "eastbound(A) :- has_car(A,B), short(B), closed(B)."


# ---------------------------------------------------------------- Prolog terms

@pytest.mark.parametrize("text", [
    "angle(pl00_1,pl00_2,'90+-15')", "f('it''s', 'a\\nb', 'A b', [], '[|]', x)",
    "g(-1, - 1, a - -1, 1 - (2 - 3), 1 - 2 - 3, 2 ** 3, -(-(1)), 1.5e3)",
    "h((a :- b, c ; d -> e), \\+ p(X), X is Y + 1, [a,b|T], \"str\", 0'a)",
    "modeb(*, angle(+plane, +plane, #angle))", "k(',', '|', (a, b), {x}, 'hello world')",
])
def test_terms_round_trip(text):
    term = parse_term(text)
    assert parse_term(format_term(term)) == term


def test_parser_reads_values_and_positions():
    clauses = parse_text("% c\n:- set(noise, 3).\nbox([pl00_1,pl00_2]).\n"
                         "p(X) :- q(X, 'a b', -2.5e1, 0'x).\n", "f.b")
    assert [(c.line, c.col) for c in clauses] == [(2, 1), (3, 1), (4, 1)]
    assert list_items(clauses[1].term.args[0]) == ("pl00_1", "pl00_2")
    body = clauses[2].term.args[1]
    assert body == Struct("q", (Var("X"), "a b", -25.0, ord("x")))


@pytest.mark.parametrize("text, where", [
    ("a(b.\n", "f.b:1:4"), ("a(b).\nc(d e).\n", "f.b:2:5"), ("x('open).\n", "f.b:1:3"),
    ("a :- .\n", "f.b:1:6"), ("p(X) :- q(X)\n", "f.b:2:1"),
])
def test_syntax_errors_name_file_line_column(text, where):
    with pytest.raises(InputError, match="syntax error") as err:
        parse_text(text, "f.b")
    assert err.value.source == where


# ---------------------------------------------------------------- learning

def test_trains_learns_the_textbook_rule():
    problem = Problem.from_files(TRAINS)
    assert problem.settings.clauselength == 4 and len(problem.positives) == 5
    theory = induce(problem)
    assert [r.clause for r in theory.rules] == [TEXTBOOK]
    assert (theory.rules[0].pos, theory.rules[0].neg) == (5, 0)


def test_theory_file_round_trip(tmp_path):
    theory = induce(Problem.from_files(TRAINS))
    theory.write(tmp_path / "r.pl")
    text = (tmp_path / "r.pl").read_text()
    assert "% [Rule 1] [Pos cover = 5 Neg cover = 0]" in text
    (back,) = read_theory(tmp_path / "r.pl")
    assert back.rules == theory.rules and back.target == ("eastbound", 1)


def test_noise_admits_negatives_and_settings_override():
    noisy = induce(Problem.from_files(TRAINS, clauselength=3, noise=3))
    assert [(r.pos, 0 < r.neg <= 3) for r in noisy.rules] == [(5, True)]
    strict = induce(Problem.from_files(TRAINS, clauselength=3))
    assert len(strict.rules) > 1 and all(r.neg == 0 for r in strict.rules)


def test_synthetic_classes_learn_accurate_rules():
    train = synthetic.generate(300, seed=1)
    test = synthetic.generate(300, seed=2)
    for cls in synthetic.CLASSES:
        model = RuleClassifier(synthetic.problem(train, cls).background,
                               [f"modeh(1, {cls}(+planeset))", *synthetic.MODES],
                               clauselength=5)
        X = [Struct(cls, (s,)) for _, s in train.examples]
        model.fit(X, [c == cls for c, _ in train.examples])
        kb = model.kb_
        for fact in test.facts:
            kb.add_fact(fact)
        Xt = [Struct(cls, (s,)) for _, s in test.examples]
        accuracy = np.mean(model.predict(Xt) == np.array([c == cls for c, _ in test.examples]))
        assert accuracy > 0.9, (cls, accuracy)


def test_estimators_clone_and_one_vs_rest():
    data = synthetic.generate(150, seed=4)
    kb = synthetic.problem(data, "wall").background
    model = OneVsRestRules(kb, ["modeh(1, cls(+planeset))", *synthetic.MODES],
                           clauselength=4)
    assert clone(model).get_params()["clauselength"] == 4
    X = [s for _, s in data.examples]
    y = [c for c, _ in data.examples]
    model.fit(X, y)
    assert sorted(model.theories_) == sorted(synthetic.CLASSES)
    assert np.mean(model.predict(X) == np.array(y, dtype=object)) > 0.9


def test_decision_names_the_covering_rule():
    problem = Problem.from_files(TRAINS)
    model = RuleClassifier(problem.background, problem.modes, problem.determinations)
    model.fit(problem.positives + problem.negatives, [True] * 5 + [False] * 5)
    assert model.decision(problem.positives + problem.negatives).tolist() == [1] * 5 + [0] * 5


# ---------------------------------------------------------------- bad input

def _copy_trains(tmp_path: Path) -> Path:
    for suffix in (".b", ".f", ".n"):
        shutil.copy(TRAINS.with_suffix(suffix), tmp_path / f"t{suffix}")
    return tmp_path / "t"


@pytest.mark.parametrize("edit, message", [
    (lambda b: b + ":- modeb(1, heavy(+car)).\n", "undefined predicate heavy/1"),
    (lambda b: b + ":- modeb(1, short(+wagon)).\n", "type clash"),
    (lambda b: b + ":- set(noise, -1).\n", "noise"),
    (lambda b: b + ":- set(evalfn, magic).\n", "evalfn"),
    (lambda b: b + "short(car_11\n", "syntax error"),
    (lambda b: b.replace(":- modeh(1, eastbound(+train)).", ""), "no modeh"),
])
def test_bad_background_is_one_input_error(tmp_path, edit, message):
    stem = _copy_trains(tmp_path)
    stem.with_suffix(".b").write_text(edit(stem.with_suffix(".b").read_text()))
    with pytest.raises(InputError, match=message):
        Problem.from_files(stem)


def test_no_positives_and_bad_examples(tmp_path):
    stem = _copy_trains(tmp_path)
    stem.with_suffix(".f").write_text("% none\n")
    with pytest.raises(InputError, match="no positive examples"):
        Problem.from_files(stem)
    stem.with_suffix(".f").write_text("eastbound(X).\n")
    with pytest.raises(InputError, match="not a ground atom"):
        Problem.from_files(stem)
    stem.with_suffix(".f").write_text("westbound(west6).\n")
    with pytest.raises(InputError, match="eastbound/1"):
        Problem.from_files(stem)


def test_cli_learn_and_classify_json(tmp_path, capsys):
    out = tmp_path / "rules.pl"
    assert main(["learn", str(TRAINS), "--class", "eastbound", "--out", str(out),
                 "--json"]) == 0
    learned = json.loads(capsys.readouterr().out)
    assert learned["rules"] == [{"clause": TEXTBOOK, "pos": 5, "neg": 0}]
    assert learned["nodes"] > 0 and learned["seconds"] >= 0
    assert main(["classify", str(out), str(TRAINS.with_suffix(".f")),
                 str(TRAINS.with_suffix(".n")), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert (result["tp"], result["fp"], result["tn"], result["fn"]) == (5, 0, 5, 0)
    assert result["examples"][0] == {"example": "eastbound(east1)", "label": True,
                                     "predicted": True, "rule": 1}
    assert result["examples"][5]["rule"] is None
    assert parse_theory(out.read_text())[0].rules[0].clause == TEXTBOOK


def test_cli_learn_search_orders(tmp_path, capsys):
    """ALEPH's bf (default) and heuristic open-list orders both find the textbook rule;
    an unknown search is a usage error."""
    for search in ("bf", "heuristic"):
        assert main(["learn", str(TRAINS), "--search", search, "--out",
                     str(tmp_path / "r.pl"), "--json"]) == 0
        assert json.loads(capsys.readouterr().out)["rules"][0]["clause"] == TEXTBOOK
    with pytest.raises(SystemExit) as stop:
        main(["learn", str(TRAINS), "--search", "dfs", "--out", str(tmp_path / "r.pl")])
    assert stop.value.code == 2


def test_cli_bad_input_exits_2(tmp_path, capsys):
    stem = _copy_trains(tmp_path)
    stem.with_suffix(".b").write_text("p(.\n")
    assert main(["learn", str(stem), "--out", str(tmp_path / "r.pl")]) == 2
    err = capsys.readouterr().err
    assert "t.b:1:3: syntax error" in err and "Traceback" not in err
    assert main(["learn", str(TRAINS), "--class", "box", "--out", str(tmp_path / "r.pl")]) == 2
    assert main(["classify", str(tmp_path / "missing.pl"), str(TRAINS)]) == 2
    assert main(["learn", str(TRAINS), "--concept", "step", "--out",
                 str(tmp_path / "r.pl")]) == 2
    assert "concept step/1 is not defined" in capsys.readouterr().err
    assert not (tmp_path / "r.pl").exists()


PLANES_B = """\
% written like objcat.relational's ALEPH export
:- op(500, fy, #).
:- modeh(1, box(+planeset)).
:- modeb(*, member(-plane, +planeset)).
:- modeb(1, n_of_parts(+planeset, #int)).
:- modeb(*, angle(+plane, +plane, #anglebin)).
:- modeb(1, ratio_xy(+plane, #ratiobin)).
:- determination(box/1, member/2).
:- determination(box/1, n_of_parts/2).
:- determination(box/1, angle/3).
:- determination(box/1, ratio_xy/2).
:- set(minpos, 2).
n_of_parts(PlaneSet, N) :-
    length(PlaneSet, N).
:- abolish(subset/2).
subset([], []).
subset([Plane|Sub], [Plane|PlaneSet]) :- subset(Sub, PlaneSet).
subset(Sub, [_|PlaneSet]) :- subset(Sub, PlaneSet).
intersect(PlaneSet1, PlaneSet2) :-
    PlaneSet1 \\== PlaneSet2, member(Plane, PlaneSet1), memberchk(Plane, PlaneSet2), !.
:- dynamic ratio_xy/2.
angle(pl00_1,pl00_2,'90+-15'). angle(pl00_2,pl00_1,'90+-15').
angle(pl01_1,pl01_2,'90+-15'). angle(pl01_2,pl01_1,'90+-15').
angle(pl02_1,pl02_2,'0+-15'). angle(pl02_2,pl02_1,'0+-15').
angle(pl03_1,pl03_2,'0+-15'). angle(pl03_2,pl03_1,'0+-15').
"""


def test_relational_style_files(tmp_path):
    stem = tmp_path / "box"
    stem.with_suffix(".b").write_text(PLANES_B)
    stem.with_suffix(".f").write_text("box([pl00_1,pl00_2]).\nbox([pl01_1,pl01_2]).\n")
    stem.with_suffix(".n").write_text("box([pl02_1,pl02_2]).\nbox([pl03_1,pl03_2]).\n")
    problem = Problem.from_files(stem)
    assert problem.settings.minpos == 2
    theory = induce(problem)
    assert [r.clause for r in theory.rules] == [
        "box(A) :- member(B,A), member(C,A), angle(B,C,'90+-15')."]


def test_fast_fact_path_reads_like_the_full_parser():
    text = ("f(a, 'b c', -1, 2.5, [x, 'y z'], []).\nf('it''s', 0'a, 1e10, - 1).\n"
            "g(h(x)).  % nested: full parser\nf(a,b)   .\n")
    terms = [c.term for c in parse_text(text)]
    assert terms[0] == Struct("f", ("a", "b c", -1, 2.5, parse_term("[x,'y z']"), "[]"))
    assert terms[1] == Struct("f", ("it's", 97, 1e10, Struct("-", (1,))))
    assert terms[2] == Struct("g", (Struct("h", ("x",)),))
    assert terms[3] == Struct("f", ("a", "b"))
    assert [(c.line, c.col) for c in parse_text(text)] == [(1, 1), (2, 1), (3, 1), (4, 1)]


def test_dataset_folder_learns_like_its_aleph_files(tmp_path):
    """objcat.relational's dataset folder and its exported .b/.f/.n give the same theory."""
    from objcat.relational.aleph import write_aleph
    from objcat.relational.dataset import load_dataset
    from objcat.relational.examples import Example, ExampleSet, Scene, save_examples
    from objcat.relational.facts import Fact, FactBase

    data = synthetic.generate(40, seed=8, clutter=1)
    rename = {}
    for scene, (_, planes) in enumerate(data.examples):
        for k, pid in enumerate(list_items(planes)):
            rename[pid] = f"pl{scene:02d}_{k}"
    facts = FactBase(Fact("plane", (pid,)) for pid in rename.values())
    facts.extend(Fact(f.functor, tuple(rename.get(a, a) for a in f.args))
                 for f in data.facts if f.args[0] in rename)
    scenes = tuple(Scene(f"s{k}", k, f"s{k}.pcd") for k in range(len(data.examples)))
    examples = tuple(Example(cls, f"s{k}", tuple(range(len(list_items(p)))))
                     for k, (cls, p) in enumerate(data.examples))
    save_examples(ExampleSet(scenes, examples), tmp_path / "examples.json")
    (tmp_path / "facts.pl").write_text(facts.to_prolog())
    dataset, loaded = load_dataset(tmp_path)
    write_aleph(dataset, loaded, tmp_path / "aleph", ["box"])
    from_folder = induce(dataset_problem(tmp_path, "box"))
    from_files = induce(Problem.from_files(tmp_path / "aleph" / "box"))
    assert from_folder.rules == from_files.rules
    assert any(r.body for r in from_folder.rules)
    with pytest.raises(InputError, match="no examples of class 'chair'"):
        dataset_problem(tmp_path, "chair")


def test_search_scores_every_child_as_a_full_evaluation(monkeypatch):
    """Each child the search scores (compiled probes over ground facts and a background
    rule, the fused row condition, composites for children reading deferred outputs, and
    the engine's fallback for a four-input literal) covers the positives and negatives
    that evaluating the whole clause covers, and the one-pass verdict (``_judge``: which
    child is the new best, which stay open, with what counts) is the one the full counts
    give."""
    from objcat.ilp import learner, parse_mode, saturate, scoring, tables
    from objcat.ilp.problem import add_clause_term

    data = synthetic.generate(40, seed=4, clutter=2)
    rng = np.random.default_rng(0)
    quads = [Struct("quad", tuple(list_items(s)[i] for i in
                                  rng.integers(len(list_items(s)), size=4)))
             for _, s in data.examples for _ in range(4)]
    checked, verdicts, spread, composed = [], [], [], []
    scored, judged = tables.TableCache.child_counts, tables.TableCache.judge
    by_composites = tables.TableCache._composite_verdict

    def counting(self, *args):
        verdict = by_composites(self, *args)
        composed.append(verdict is not None)
        return verdict

    monkeypatch.setattr(tables.TableCache, "_composite_verdict", counting)
    for cls in synthetic.CLASSES:
        problem = synthetic.problem(data, cls, clauselength=4, nodes=300)
        kb = problem.background
        for fact in quads:
            kb.add_fact(fact)
        add_clause_term(kb, parse_text("apart(P, Q) :- angle(P, Q, A), A \\= '0+-15'.")[0]
                        .term)
        problem.modes += [parse_mode("modeb(1, quad(+plane, +plane, +plane, +plane))"),
                          parse_mode("modeb(*, apart(+plane, +plane))")]
        examples = kb.intern_examples(problem.positives + problem.negatives)
        is_pos = np.arange(len(examples)) < len(problem.positives)
        shared: dict = {}       # composites, as induce shares them between searches
        for seed in problem.positives[:3]:
            bottom = saturate(kb, seed, problem.head_mode, problem.body_modes(), 2)

            def checking(self, body, children, rules, bottom=bottom, kb=kb,
                         examples=examples, is_pos=is_pos):
                verdict = judged(self, body, children, rules)
                counts = scored(self, body, children)
                full = []
                for k, (p, n) in zip(children.tolist(), counts, strict=True):
                    lits = [bottom.literals[j].literal for j in body + (k,)]
                    covered = kb.covers(bottom.head, lits, examples)
                    full.append((int((covered & is_pos).sum()),
                                 int((covered & ~is_pos).sum())))
                    assert (p, n) == full[-1], lits
                    checked.append(lits[-1].functor)
                    spread.append(full[-1])
                if verdict is not None:
                    full = np.array(full, dtype=np.int64).reshape(-1, 2)
                    top, keep, scores = scoring._decide(full, *rules)
                    expect = (top, *(full[top].tolist() if top >= 0 else []),
                              [(i, scores[i], *full[i]) for i in keep.tolist()])
                    top, p, n, kept = verdict
                    assert (top, *([p, n] if top >= 0 else []), kept) == expect, body
                    verdicts.append(len(kept))
                return verdict

            monkeypatch.setattr(tables.TableCache, "judge", checking)
            learner.search(kb, bottom, examples, is_pos, problem.settings,
                           composites=shared)
    assert {"quad", "apart", "angle", "member", "dr_xz"} <= set(checked)
    assert sum(composed) >= 20          # verdicts through composites compared
    assert len(checked) >= 300
    assert len(verdicts) >= 40 and sum(verdicts) >= 30      # kept children compared
    assert len(set(spread)) > 10        # coverage varies: the test is not trivial


def _random_probe(rng, variables) -> Probe:
    """A ground-fact probe on one or two of ``variables`` holding for random values."""
    bound = tuple(rng.choice(variables, size=rng.integers(1, 3), replace=False).tolist())
    keys = rng.integers(0, 12, size=(rng.integers(0, 40), len(bound)))
    packed = np.unique(keys[:, 0] << 21 | keys[:, 1] if len(bound) == 2 else keys[:, 0])
    return Probe(bound, (), packed, np.zeros((len(packed), 0), np.int64), True)


def test_one_pass_verdict_is_the_verdict_of_the_full_counts():
    """``_judge`` stops counting a child once its verdict is settled; on random tables
    (rows grouped by example, positives first), probes, row conditions and search states
    it picks the same best child and keeps the same children open, with the same counts,
    as ``_decide`` on the full counts of ``count_hits``."""
    from objcat.ilp.scoring import _decide, _judge

    rng = np.random.default_rng(7)
    variables = [Var("A"), Var("B"), Var("C")]
    pruned = kept = 0
    for _ in range(400):
        n_ex = int(rng.integers(1, 25))
        is_pos = np.arange(n_ex) < rng.integers(0, n_ex + 1)
        ex = np.repeat(np.arange(n_ex), rng.integers(0, 6, size=n_ex))
        m = np.column_stack([ex, rng.integers(0, 12, size=(len(ex), 3))]).astype(np.int64)
        rows, arena = Rows(m, tuple(variables)), Arena()
        specs = np.array([probe_spec(rows, _random_probe(rng, variables), arena)
                          for _ in range(int(rng.integers(1, 9)))], dtype=np.int64)
        pre = NO_CONDITION if rng.random() < 0.5 else \
            np.array(probe_spec(rows, _random_probe(rng, variables), arena), dtype=np.int64)
        kids = np.arange(len(specs))
        rules = (int(rng.integers(0, 4)), int(rng.integers(1, 4)), int(rng.integers(2, 5)),
                 float(rng.integers(0, 3)), int(rng.integers(1, 3)),
                 float(rng.choice([0.0, 0.5])), float(rng.integers(-3, 4)) / 2,
                 int(rng.integers(1, len(kids) + 2)))
        counts = count_hits(m, is_pos, specs, kids, arena.data, pre, ALL_ROWS)[0]
        top, keep, scores = _decide(counts, *rules)
        status, *got = _judge(m, is_pos, specs, kids, arena.data, pre, ALL_ROWS, *rules)
        assert status == 0
        expect = [top, *(counts[top].tolist() if top >= 0 else got[1:3]),
                  np.c_[keep, counts[keep]], scores[keep]]
        assert [np.asarray(g).tolist() for g in got[:-1]] == \
            [np.asarray(e).tolist() for e in expect]
        kept += len(keep)
        pruned += int(np.sum(counts[:, 1] > rules[3]))
    assert kept > 100 and pruned > 300      # open children and settled ones both compared
    m = np.array([[0, 0, 0, 0], [1, 0, 0, 0]], dtype=np.int64)    # a negative row first
    assert _judge(m, np.array([False, True]), specs, kids, arena.data, NO_CONDITION,
                  ALL_ROWS, *rules)[0] == -2


def test_join_by_key_offsets_is_the_join_by_bisection():
    """A one-variable probe's solutions found by offset (``key_starts``) are the ones
    bisection finds, in the same order, for values with, without and beyond any key."""
    from objcat.ilp.probes import join_rows, key_starts

    rng = np.random.default_rng(3)
    for _ in range(50):
        keys = np.sort(rng.integers(0, 30, size=rng.integers(0, 60)))
        probe = Probe((Var("A"),), (Var("B"), Var("C")), keys,
                      rng.integers(0, 99, size=(len(keys), 2)), True)
        m = np.column_stack([np.sort(rng.integers(0, 5, size=40)),
                             rng.integers(0, 40, size=40)]).astype(np.int64)
        rows = Rows(m, (Var("A"),))
        direct = join_rows(rows, probe, key_starts(keys))
        assert direct.vars == (Var("A"), Var("B"), Var("C"))
        assert np.array_equal(direct.m, join_rows(rows, probe).m)
    assert key_starts(np.array([0, 10**6])) is None      # too sparse: bisection


def test_one_vs_rest_determinations_name_the_template_head():
    data = synthetic.generate(150, seed=4)
    kb = synthetic.problem(data, "wall").background
    allowed = {"member", "angle", "incl"}
    model = OneVsRestRules(kb, ["modeh(1, cls(+planeset))", *synthetic.MODES],
                           [(("cls", 1), (p, a)) for p, a in
                            (("member", 2), ("angle", 3), ("incl", 2))], clauselength=4)
    model.fit([s for _, s in data.examples], [c for c, _ in data.examples])
    used = {literal.indicator[0] for theory in model.theories_.values() for rule in theory.rules
            for literal in rule.body}
    assert used and used <= allowed, used
