"""ALEPH's settings: every one of its manual is read; those that change induce work."""

from __future__ import annotations

import shutil
from dataclasses import replace
from pathlib import Path

import pytest

from objcat.cli import main
from objcat.errors import InputError
from objcat.ilp import Problem, Settings, induce
from objcat.ilp.settings import ALEPH_SETTINGS, IGNORED_SETTINGS

TRAINS = Path(__file__).parent / "data" / "trains" / "trains"
TEXTBOOK = "eastbound(A) :- has_car(A,B), short(B), closed(B)."


def _stem(tmp_path: Path, settings: str) -> Path:
    """The trains problem with extra ``:- set(...)`` lines, as a user's ALEPH file."""
    for suffix in (".f", ".n"):
        shutil.copy(TRAINS.with_suffix(suffix), tmp_path / f"t{suffix}")
    text = TRAINS.with_suffix(".b").read_text()
    (tmp_path / "t.b").write_text(settings + "\n" + text)
    return tmp_path / "t"


def test_alephs_example_settings_load_and_give_alephs_theory(tmp_path):
    stem = _stem(tmp_path, ":- set(good, true).\n:- set(minscore, 2).\n:- set(caching, true).\n"
                 ":- set(explore, false).\n:- set(depth, 10).\n:- set(verbosity, 0).\n"
                 ":- set(openlist, 1e10).\n:- set(samplesize, 0).\n:- set(searchtime, 600).\n"
                 ":- set(lookahead, 2).\n:- set(lookahead, 3).\n:- set(portray_search, false).")
    problem = Problem.from_files(stem)
    s = problem.settings
    assert (s.good, s.minscore, s.caching, s.depth, s.verbosity) == (True, 2.0, True, 10, 0)
    assert s.openlist == float("inf") and s.searchtime == 600.0
    assert len(problem.notes) == 2          # one line per ignored setting, naming it
    assert "lookahead" in problem.notes[0] and "portray_search" in problem.notes[1]
    assert problem.notes[0].startswith(f"{stem}.b:10:")
    theory = induce(problem)
    assert [r.clause for r in theory.rules] == [TEXTBOOK]
    assert TEXTBOOK in [r.clause for r in theory.good]     # good clauses are kept


def test_unknown_settings_stay_errors(tmp_path):
    stem = _stem(tmp_path, ":- set(colour, blue).")
    with pytest.raises(InputError, match="unknown setting colour") as err:
        Problem.from_files(stem)
    assert str(err.value).startswith(f"{stem}.b:1:")
    with pytest.raises(InputError, match="true or false"):
        Problem.from_files(_stem(tmp_path, ":- set(explore, maybe)."))


def test_every_setting_of_alephs_manual_is_known():
    assert len(ALEPH_SETTINGS) == 86
    implemented = {"minscore", "depth", "explore", "caching", "searchtime", "openlist",
                   "samplesize", "good", "verbosity", "i", "clauselength", "noise", "minpos",
                   "minacc", "nodes", "evalfn", "search", "goodfile"}
    assert implemented <= ALEPH_SETTINGS and not implemented & IGNORED_SETTINGS


def test_minscore_keeps_the_seed_when_no_clause_scores_enough():
    problem = Problem.from_files(TRAINS)
    strict = induce(replace(problem, settings=replace(problem.settings, minscore=6)))
    assert all(not r.body for r in strict.rules)          # coverage 5 - 0 < 6: no clause
    assert len(strict.rules) == len(problem.positives)


def test_openlist_and_explore_and_samplesize_change_the_search():
    problem = Problem.from_files(TRAINS, nodes=5000)
    base = induce(problem)
    beam = induce(replace(problem, settings=replace(problem.settings, openlist=1)))
    assert beam.nodes < base.nodes                       # a beam of one explores less
    assert [r.clause for r in beam.rules] != [r.clause for r in base.rules]
    explore = induce(replace(problem, settings=replace(problem.settings, explore=True)))
    assert explore.nodes >= base.nodes
    assert [r.clause for r in explore.rules] == [TEXTBOOK]
    sampled = induce(replace(problem, settings=replace(problem.settings, samplesize=3)))
    assert [r.clause for r in sampled.rules] == [TEXTBOOK]
    assert sampled.nodes > base.nodes                    # three searches, best one kept


def test_searchtime_stops_a_search_with_the_best_so_far():
    problem = Problem.from_files(TRAINS)
    quick = induce(replace(problem, settings=replace(problem.settings, searchtime=1e-9)))
    assert quick.rules and quick.nodes <= len(quick.rules) * 2


def test_cli_warns_once_per_ignored_setting_and_writes_goodfile(tmp_path, capsys):
    good = tmp_path / "good.pl"
    stem = _stem(tmp_path, f":- set(lookahead, 2).\n:- set(good, true).\n"
                 f":- set(goodfile, '{good}').")
    assert main(["learn", str(stem), "--out", str(tmp_path / "r.pl")]) == 0
    captured = capsys.readouterr()
    assert captured.err.count("lookahead") == 1
    assert TEXTBOOK in good.read_text()
    stem = _stem(tmp_path, ":- set(verbosity, 0).")
    assert main(["learn", str(stem), "--out", str(tmp_path / "r.pl")]) == 0
    assert "[Rule" not in capsys.readouterr().out


def test_settings_defaults_are_alephs():
    s = Settings()
    assert (s.depth, s.minscore, s.explore, s.caching, s.openlist, s.samplesize, s.good) == \
        (10, -1e10, False, False, float("inf"), 0, False)


@pytest.mark.parametrize("cls", ["staircase", "box"])
def test_caching_reuses_coverages_across_searches_and_changes_no_result(cls):
    """set(caching, true): clauses met again in another seed's search are answered from
    the cache (hits, fewer clauses proved than looked up) and the theory, its covers and
    the node count stay exactly those without the cache."""
    from objcat.ilp import synthetic

    data = synthetic.generate(120, seed=3)
    for changes in ({}, {"noise": 2}, {"samplesize": 3}):
        problem = synthetic.problem(data, cls, clauselength=4, minpos=2, nodes=400,
                                    **changes)
        plain = induce(problem)
        cached = induce(replace(problem, settings=replace(problem.settings, caching=True)))
        assert [(r.clause, r.pos, r.neg) for r in cached.rules] == \
            [(r.clause, r.pos, r.neg) for r in plain.rules]
        assert cached.nodes == plain.nodes
        assert plain.cache_hits == plain.cache_proofs == 0
        assert cached.cache_hits > 0 and cached.cache_proofs > 0


def test_caching_on_alephs_trains_with_samplesize():
    problem = Problem.from_files(TRAINS, samplesize=3, caching=True)
    theory = induce(problem)
    assert [r.clause for r in theory.rules] == [TEXTBOOK]
    assert theory.cache_hits > 0          # the three seeds' searches share short clauses
    short = induce(replace(problem, settings=replace(problem.settings, cache_clauselength=1)))
    assert short.cache_hits == short.cache_proofs == 0   # only the head: nothing cached
