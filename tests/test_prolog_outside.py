"""Prolog from outside: what the reader and the learner's loader do with odd but valid
Prolog, and with Prolog that would mean something else here than in SWI-Prolog. Each is
read as SWI-Prolog reads it, or refused as one line naming file:line and the reason."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from objcat.cli import main
from objcat.errors import InputError
from objcat.prolog import (
    Struct,
    Var,
    format_term,
    is_ground,
    list_items,
    make_list,
    parse_text,
    read_file,
    substitute,
    term_vars,
)

SWIPL = shutil.which("swipl")
HEADER = """:- op(500, fy, #).
:- modeh(1, c(+planeset)).
:- modeb(*, member(-plane, +planeset)).
:- modeb(1, big(+plane)).
:- determination(c/1, member/2).
:- determination(c/1, big/1).
:- set(nodes, 200).
"""


def problem(tmp_path, extra: str = "", positives=None, name: str = "p"):
    stem = tmp_path / name
    stem.with_suffix(".b").write_text(HEADER + extra + "big(p1).\nbig(p2).\n")
    positives = positives or ["[p1,q1]", "[p2,q2]"]
    stem.with_suffix(".f").write_text("".join(f"c({p}).\n" for p in positives))
    stem.with_suffix(".n").write_text("c([q3]).\n")
    return stem


def learn(stem, capsys, *more) -> tuple[int, str]:
    code = main(["learn", str(stem), "--out", str(stem.with_suffix(".rules.pl")), *more])
    return code, capsys.readouterr().err


# ---- item 3: the reader and the term walks never crash


def test_an_example_of_thousands_of_planes_learns(tmp_path, capsys):
    many = "[p1," + ",".join(f"x{k}" for k in range(3000)) + "]"
    code, err = learn(problem(tmp_path, positives=[many, "[p2,q2]"]), capsys)
    assert code == 0, err
    deep = parse_text(f"c({many}).", "t")[0].term
    assert is_ground(deep) and len(list_items(deep.args[0])) == 3001
    assert format_term(substitute(deep, {})) == format_term(deep) and term_vars(deep) == {}


def test_long_operator_chains_and_deep_terms(tmp_path):
    body = ", ".join(f"b{k}" for k in range(20000))
    rule = parse_text(f"a :- {body}.", "chain.pl")[0].term
    assert format_term(rule).count(",") == 19999
    deep = tmp_path / "deep.pl"
    deep.write_text("t(" + "f(" * 10000 + "a" + ")" * 10000 + ").\n"
                    "t(" + "- " * 10000 + "a).\n"
                    "t(" + "[" * 10000 + "]" * 10000 + ").\n")
    nested, prefixed, lists = (c.term.args[0] for c in read_file(deep))  # read, as SWI does
    for term, functor in ((nested, "f"), (prefixed, "-"), (lists, "[|]")):
        depth = 0
        while isinstance(term, Struct):
            assert term.functor == functor
            term, depth = term.args[0], depth + 1
        # the innermost [] of 10,000 brackets is the empty list
        assert (depth, term) == ((10000, "a") if functor != "[|]" else (9999, "[]"))
        assert is_ground(nested) and term_vars(nested) == {}
    assert format_term(nested) == "f(" * 10000 + "a" + ")" * 10000
    assert format_term(substitute(prefixed, {})) == "- " * 9999 + "-a"  # not --a


def test_learning_with_deep_terms_and_long_integers(tmp_path, capsys):
    """The engine's symbol table and the resolution walks take what the reader reads."""
    deep = "f(" * 5000 + "a" + ")" * 5000
    stem = problem(tmp_path, f"d({deep}).\nw(p1, {'9' * 5000}).\n")
    stem.with_suffix(".n").write_text(f"c([q3,{deep}]).\n")
    code, err = learn(stem, capsys)
    assert code == 0, err
    assert "big(B)" in stem.with_suffix(".rules.pl").read_text()


def test_operator_atoms_read_as_in_swi():
    """SWI-Prolog decides an operator name after a prefix operator by priority."""
    text = ":- op(650, fy, ~).\n" + "".join(f"t(({t})).\n" for t in (
        "- ^", "\\+ ^ - a", "- = a", "\\+ ; b", "- \\+ ; b", "a = \\+", "^ ** ^",
        "[a '|' b]", "{:- '|'}", "- {a}"))
    got = [c.term.args[0] for c in parse_text(text, "ops.pl")[1:]]
    S = Struct
    assert got == [S("-", ("^",)), S("\\+", (S("-", ("^", "a")),)), S("=", ("-", "a")),
                   S(";", ("\\+", "b")), S(";", (S("-", ("\\+",)), "b")), S("=", ("a", "\\+")),
                   S("**", ("^", "^")), make_list([S("|", ("a", "b"))]),
                   S("{}", (S(":-", ("|",)),)), S("-", (S("{}", ("a",)),))]
    for bad in ("\\+ = a", "- ^ a", "(a, :- , b)", "~ '|'", "- =", "-{a}", "a{}"):
        with pytest.raises(InputError) as caught:
            parse_text(f":- op(650, fy, ~).\nt(({bad})).", "ops.pl")
        assert caught.value.source.startswith("ops.pl:2:")


def test_postfix_operators_read_as_in_swi():
    clauses = parse_text(":- op(200, xf, done).\nt(a done).\nt(- a done).\nt(a done + b).",
                         "post.pl")
    assert [format_term(c.term) for c in clauses[1:]] == [
        "t(done(a))", "t(-done(a))", "t(done(a) + b)"]


def test_integers_of_any_length_read_and_write_back():
    """SWI-Prolog's integers are unbounded (Python's str/int refuse 4300 digits)."""
    digits = "9" * 5000 + "1" * 3000
    (clause,) = parse_text(f"t({digits}, -{digits}, 0x{'f' * 5000}).", "n.pl")
    big, negative, hexa = clause.term.args
    assert big == (10 ** 5000 - 1) * 10 ** 3000 + (10 ** 3000 - 1) // 9
    assert negative == -big and hexa == 16 ** 5000 - 1
    assert format_term(big) == digits and format_term(negative) == "-" + digits
    assert parse_text(format_term(clause.term) + ".", "again.pl")[0].term == clause.term


def test_a_clause_that_is_one_atom_number_or_variable_reads():
    clauses = parse_text("a.\nX.\n1.\n'q'.\n", "leaf.pl")
    assert [c.term for c in clauses[:1] + clauses[2:]] == ["a", 1, "q"]
    assert isinstance(clauses[1].term, Var) and clauses[1].term.name == "X"


def test_a_long_integer_out_of_place_is_a_syntax_error():
    """The message names it by its length (repr refuses 4300 digits and more)."""
    with pytest.raises(InputError, match="expected '\\)', found an integer of 4500 digits"):
        parse_text("t(a " + "9" * 4500 + ").", "long.pl")
    with pytest.raises(InputError, match="operator expected, found an integer of 4500 digits"):
        parse_text("a " + "9" * 4500 + ".", "long.pl")


@pytest.mark.parametrize("text, problem", [
    ("t('\\8').", "undefined escape"),
    ("t('\\x110000\\').", "bad \\\\x escape"),
    ("t(1.0e400).", "out of range"),
])
def test_numbers_and_escapes_beyond_the_reader_are_refused(text, problem):
    with pytest.raises(InputError, match=problem) as caught:
        parse_text(text, "n.pl")
    assert caught.value.source.startswith("n.pl:1:")


@pytest.mark.parametrize("extra, problem", [
    ("foo :- 1.\n", "not callable"),
    (":- set(nodes, 1e20).\n", "set(nodes) must be an integer from 1"),
])
def test_bad_clauses_and_settings_name_the_line(tmp_path, capsys, extra, problem):
    stem = problem and problem_stem(tmp_path, extra)
    code, err = learn(stem, capsys)
    assert code == 2 and problem in err and f"{stem}.b:8:" in err


def problem_stem(tmp_path, extra):
    return problem(tmp_path, extra)


@pytest.mark.parametrize("kind", ["not UTF-8", "a directory"])
def test_background_rules_that_are_not_text(tmp_path, capsys, kind):
    rules = tmp_path / "rules.pl"
    if kind == "a directory":
        rules.mkdir()
    else:
        rules.write_bytes(b"c(X) :- big(\xff).\n")
    code, err = learn(problem(tmp_path), capsys, "--background", str(rules))
    assert code == 2 and str(rules) in err and err.count("\n") == 1


# ---- item 2: what would mean something else than in SWI-Prolog is refused


@pytest.mark.parametrize("extra, problem", [
    (":- [other].\n", "loading other files"),
    (":- include(other).\n", "loading other files"),
    (":- consult('missing.pl').\n", "loading other files"),
    ("wrapped(X) :- helper(X).\n", "helper/1, which no clause defines"),
    ("wrapped(X) :- big(X), !.\n", "cut"),
    ("wrapped(X) :- (big(X) ; X = p3).\n", "disjunction"),
    (":- set(train_pos, 'other.f').\n", "set(train_pos"),
])
def test_what_swi_would_do_otherwise_is_refused(tmp_path, capsys, extra, problem):
    (tmp_path / "other.pl").write_text("big(p3).\n")
    stem = problem_stem(tmp_path, extra)
    code, err = learn(stem, capsys)
    assert code == 2 and problem in err and f"{stem}.b:8:" in err, err


@pytest.mark.skipif(SWIPL is None, reason="needs SWI-Prolog")
def test_swi_raises_an_existence_error_for_an_undefined_predicate(tmp_path):
    """The reference behaviour the refusal above stands for."""
    program = tmp_path / "u.pl"
    program.write_text("wrapped(X) :- helper(X).\n")
    done = subprocess.run([SWIPL, "-q", "-g", "catch(wrapped(a), E, (print(E), nl))", "-t",
                           "halt", str(program)], capture_output=True, text=True, timeout=60)
    assert "existence_error(procedure,helper/1)" in done.stdout.replace(" ", "")


# ---- item 11: the engine's errors name the file


def test_engine_errors_name_the_file(tmp_path, capsys):
    stem = problem(tmp_path, ":- modeb(1, wrapped(+plane)).\n"
                   ":- determination(c/1, wrapped/1).\n"
                   "wrapped(X) :- holds(f(X)).\nholds(f(p1)).\n")
    code, err = learn(stem, capsys)
    assert code == 2 and err.startswith(f"objcat learn: error: {stem}.b")
    assert isinstance(Struct("a", ()), Struct)
