"""Run SWI-Prolog on generated programs: the reference for what a clause covers."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from objcat.prolog import Struct, Var, format_term, indicator

SWIPL = shutil.which("swipl")

# the plane-set built-ins, defined as our engine answers them
BUILTINS_PL = r"""
subset([], []).
subset([X|R], [X|S]) :- subset(R, S).
subset(R, [_|S]) :- subset(R, S).
intersect(A, B) :- A \== B, member(X, A), memberchk(X, B), !.
n_of_parts(S, N) :- is_list(S), length(S, N).
"""


def program(facts, examples, queries) -> str:
    """Facts + ``ex(I, Term)`` + numbered clauses ``q(K, X) :- Body``; main prints covers."""
    lines = [":- style_check(-singleton).", ":- style_check(-discontiguous).",
             ":- set_prolog_flag(double_quotes, codes).", BUILTINS_PL]
    declared = {indicator(f) for f in facts} | {indicator(q[0]) for q in queries}
    lines += [f":- dynamic({n}/{a})." for n, a in sorted(declared)]
    lines += [format_term(f) + "." for f in sorted(facts, key=lambda f: indicator(f))]
    lines += [f"ex({k}, {format_term(e)})." for k, e in enumerate(examples)]
    for k, (head, body) in enumerate(queries):
        goal = " , ".join(format_term(b, 999) for b in body) if body else "true"
        lines.append(f"q({k}, {format_term(head.args[0], 999)}) :- {goal}.")
    lines.append(f"main :- forall(between(0, {len(queries) - 1}, K), (findall(E, (ex(E, X), "
                 "once(q(K, X))), L), format('~w ~w~n', [K, L]))).")
    return "\n".join(lines) + "\n"


def rules_program(facts, rules, examples) -> str:
    """Background rules as ordinary clauses; main prints which examples succeed."""
    lines = [":- style_check(-singleton).", ":- style_check(-discontiguous).", BUILTINS_PL]
    declared = {indicator(f) for f in facts} | {indicator(h) for h, _ in rules}
    lines += [f":- dynamic({n}/{a})." for n, a in sorted(declared)]
    lines += [format_term(f) + "." for f in facts]
    for head, body in rules:
        goal = " , ".join(format_term(b, 999) for b in body) if body else "true"
        lines.append(f"{format_term(head)} :- {goal}.")
    lines += [f"ex({k}, {format_term(e)})." for k, e in enumerate(examples)]
    lines.append("main :- findall(E, (ex(E, X), once(call(X))), L), format('0 ~w~n', [L]).")
    return "\n".join(lines) + "\n"


def run(text: str, tmp: Path) -> dict[int, set[int]]:
    path = tmp / "prog.pl"
    path.write_text(text)
    out = subprocess.run([SWIPL, "-q", "-g", "main", "-t", "halt", str(path)],
                         capture_output=True, text=True, timeout=120, check=True)
    result = {}
    for line in out.stdout.splitlines():
        k, items = line.split(" ", 1)
        result[int(k)] = {int(v) for v in items.strip("[]").split(",") if v}
    return result


def head_var(name: str) -> tuple[Struct, Var]:
    var = Var("A")
    return Struct(name, (var,)), var
