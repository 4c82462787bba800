"""Fact bases as Prolog text (objcat.prolog): quoting, reading back, and agreement with
SWI-Prolog's own reader."""

from __future__ import annotations

import shutil
import subprocess

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from relational_helpers import box_faces

from objcat.errors import InputError
from objcat.prolog import CONS, Struct, Var, format_atom, format_term, make_list, parse_text
from objcat.relational.describe import describe
from objcat.relational.facts import Fact, FactBase, fact_from_term, read_facts

SWIPL = shutil.which("swipl")
needs_swipl = pytest.mark.skipif(SWIPL is None, reason="swipl not installed")
TRICKY = ["pl00_1", "4.5+-0.25", "-1.5+-0.25", "90+-15", "Box", "it's", "back\\slash",
          "two words", "", "a\nb", "ünïcode", "x-y", "_under", "9lives", "north"]


def read_all(text: str) -> list:
    return [c.term for c in parse_text(text)]


def swipl(goal: str, *files: str) -> subprocess.CompletedProcess:
    load = ", ".join(f"consult('{f}')" for f in files)
    return subprocess.run([SWIPL, "-q", "-f", "none", "-g", f"{load}, {goal}" if load else goal,
                           "-t", "halt"], capture_output=True, text=True, timeout=60)


def test_atoms_are_quoted_only_when_needed():
    assert format_atom("pl00_1") == "pl00_1"
    assert format_atom("4.5+-0.25") == "'4.5+-0.25'"
    assert format_atom("it's") == "'it\\'s'"
    assert format_atom("Box") == "'Box'"
    assert format_term(make_list(())) == "[]"  # one term model: the atom '[]' is the list
    assert format_term(Struct("box", (make_list(("pl00_1", "pl00_2")),))) == \
        "box([pl00_1,pl00_2])"


def test_the_atom_nil_is_the_empty_list():
    """One term model for relational and ilp: as in traditional Prolog (not SWI-Prolog
    7, where '[]' and [] differ), the atom '[]' is the empty list; a plane set is never
    named '[]'."""
    (term,) = read_all(Fact("f", ("[]", ())).to_prolog())
    assert fact_from_term(term) == Fact("f", ((), ()))


@pytest.mark.parametrize("atom", TRICKY)
def test_reader_reads_back_what_is_written(atom):
    fact = Fact("f", (atom, 3, ("a", atom)))
    (term,) = read_all(fact.to_prolog())
    assert fact_from_term(term) == fact


@settings(max_examples=200, deadline=None)
@given(st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=12))
def test_any_atom_round_trips(atom):
    (term,) = read_all(format_clause_text(atom))
    assert term == Struct("p", (atom,))


def format_clause_text(atom: str) -> str:
    return "p(" + format_atom(atom) + ").\n"


def test_reader_handles_directives_rules_and_operators():
    text = """% comment
    :- modeb(*, angle(+plane, +plane, #anglebin)).
    :- determination(box/1, member/2).
    /* block */ subset([X|S], [X|T]) :- subset(S, T).
    n(A) :- \\+ member(a, A), X is 1 - -2, length(A, X).
    """
    terms = read_all(text)
    assert terms[0] == Struct(":-", (Struct("modeb", ("*", Struct("angle", (
        Struct("+", ("plane",)), Struct("+", ("plane",)), Struct("#", ("anglebin",))))),),))
    assert terms[1].args[0].args == (Struct("/", ("box", 1)), Struct("/", ("member", 2)))
    head, body = terms[2].args
    assert head == Struct("subset", (Struct(CONS, (Var("X"), Var("S"))),
                                   Struct(CONS, (Var("X"), Var("T")))))
    assert body == Struct("subset", (Var("S"), Var("T")))
    conj = terms[3].args[1]
    assert conj.functor == "," and conj.args[0] == Struct("\\+", (Struct("member", (
        "a", Var("A"))),))
    assert conj.args[1].args[0] == Struct("is", (Var("X"), Struct("-", (1, -2))))


@pytest.mark.parametrize("bad, problem, where", [
    ("p(a", "end of file", "3:1"), ("p(a)) .", "operator expected", "2:5"),
    ("p('unterminated).", "unterminated quoted", "2:3"),
    ("p(a) q(b).", "operator expected", "2:6")])
def test_syntax_errors_name_file_and_line(tmp_path, bad, problem, where):
    """file:line:col of the spot (the end of the file where a clause is cut short)."""
    path = tmp_path / "bad.pl"
    path.write_text("ok(1).\n" + bad + "\n")
    with pytest.raises(InputError, match=problem) as err:
        read_facts(path)
    assert err.value.source == f"{path}:{where}"


def test_fact_base_round_trips_through_text_and_json(tmp_path):
    facts = describe(box_faces())
    path = tmp_path / "facts.pl"
    path.write_text(facts.to_prolog())
    assert read_facts(path) == facts
    assert list(read_facts(path)) == list(facts)  # same order, grouped by predicate
    assert FactBase.from_json(facts.to_json()) == facts
    assert facts.value("ratio_xy", "pl00_2") == "1.5+-0.25"


@needs_swipl
def test_swi_prolog_reads_our_atoms_as_we_do(tmp_path):
    facts = FactBase(Fact("atom", (a, i, (a, "x"))) for i, a in enumerate(TRICKY))
    path = tmp_path / "atoms.pl"
    path.write_text(facts.to_prolog())
    done = swipl("forall(atom(A, I, L), (writeq(atom(A, I, L)), write('.'), nl))", str(path))
    assert done.stderr == ""
    assert FactBase(fact_from_term(t) for t in read_all(done.stdout)) == facts
