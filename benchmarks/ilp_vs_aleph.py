"""Time our ILP learner against ALEPH under SWI-Prolog on the same .b/.f/.n files.

ALEPH is not a dependency: give the path of the SWI pack's ``prolog/aleph.pl`` (public
source, obtained by the user) with ``--aleph``; without it the script prints one JSON line
``{"skipped": reason}`` and exits 0. For each class stem it writes ALEPH's single-file
program (``aleph_set`` for ``set``, modes and determinations, ``begin_bg``/``end_bg``,
``begin_in_pos``/``begin_in_neg``), runs ``induce/1`` in ``swipl`` under a timeout and
reads back its theory and its wall and CPU time, runs ``objcat.ilp.induce`` on the same
files with the same settings (after one warm-up run that loads the compiled kernels), and
then lets SWI-Prolog (not our engine) compute which training examples each theory covers,
so the comparison of the two theories is independent of our code. Prints one JSON line
per class and a summary line (median speed-up in wall and in CPU time, load average);
on a busy machine the CPU-time ratio is the steadier one.
Usage: python benchmarks/ilp_vs_aleph.py --aleph /path/to/aleph.pl
           [--stem STEM | --dataset DIR] [--classes C ...] [--timeout S] [--repeats R]
           [--aleph-repeats R]
``--dataset`` takes a folder of stems (``objcat dataset export`` output) or a dataset
folder with an ``aleph/`` subfolder (``objcat dataset build --aleph``); the default stem is
the trains problem in tests/data/trains.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from objcat import runtime  # noqa: E402

runtime.configure()  # numba's threads and layer, before a stage imports numba

from objcat.ilp import Problem, induce  # noqa: E402
from objcat.prolog import Struct, format_term, parse_text, read_file  # noqa: E402  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ALEPH_DIRECTIVES = ("modeh", "modeb", "mode", "determination")
BEGIN, END = "%%THEORY-BEGIN", "%%THEORY-END"


def split_background(b_path: Path) -> tuple[list[str], list[str]]:
    """The .b file as (ALEPH directives, background clauses), each a line of Prolog.

    ``set(K, V)`` becomes ``aleph_set(K, V)``: the pack reads settings only that way.
    """
    directives, background = [], []
    for clause in read_file(b_path):
        term = clause.term
        if isinstance(term, Struct) and term.functor == ":-" and len(term.args) == 1:
            goal = term.args[0]
            if isinstance(goal, Struct) and goal.functor == "set" and len(goal.args) == 2:
                directives.append(f":- {format_term(Struct('aleph_set', goal.args))}.")
                continue
            if isinstance(goal, Struct) and goal.functor in ALEPH_DIRECTIVES:
                directives.append(f"{format_term(term)}.")
                continue
        background.append(f"{format_term(term)}.")
    return directives, background


def example_lines(path: Path) -> list[str]:
    if not path.exists():
        return []
    return [f"{format_term(c.term)}." for c in read_file(path)]


def aleph_program(aleph: Path, stem: Path) -> str:
    directives, background = split_background(stem.with_suffix(".b"))
    pos, neg = example_lines(stem.with_suffix(".f")), example_lines(stem.with_suffix(".n"))
    return "\n".join([
        f":- use_module({format_term(str(aleph))}).", ":- aleph.", *directives,
        ":- begin_bg.", *background, ":- end_bg.",
        ":- begin_in_pos.", *pos, ":- end_in_pos.",
        ":- begin_in_neg.", *neg, ":- end_in_neg.",
        "objcat_run :- get_time(W0), statistics(cputime, T0), induce(P),",
        "    statistics(cputime, T1), get_time(W1), W is W1 - W0, T is T1 - T0,",
        f"    format('~n{BEGIN}~n'), forall(member(C, P), portray_clause(C)),",
        f"    format('{END} ~w ~w~n', [W, T]).", ""])


def run_aleph(aleph: Path, stem: Path, work: Path, timeout: float) -> dict:
    """ALEPH's wall and CPU time for induce/1 and its theory (None on timeout)."""
    program = work / f"{stem.name}_aleph.pl"
    program.write_text(aleph_program(aleph, stem))
    try:
        out = subprocess.run(["swipl", "-q", str(program)], input="objcat_run.\n",
                             capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"seconds": None, "cpu_seconds": None, "theory": None}
    text = out.stdout
    if BEGIN not in text or END not in text:
        raise RuntimeError(f"ALEPH failed on {stem}: {out.stderr[-2000:]}")
    body = text.split(BEGIN, 1)[1]
    theory, tail = body.split(END, 1)
    wall, cpu = (float(x) for x in tail.split()[:2])
    return {"seconds": wall, "cpu_seconds": cpu, "theory": theory.strip()}


def swipl_coverage(stem: Path, theory: str, work: Path, tag: str) -> dict:
    """Which .f/.n examples SWI-Prolog proves from the background plus ``theory``."""
    _, background = split_background(stem.with_suffix(".b"))
    pos, neg = example_lines(stem.with_suffix(".f")), example_lines(stem.with_suffix(".n"))
    target = next(iter(parse_text(pos[0]))).term
    name, arity = (target.functor, len(target.args)) if isinstance(target, Struct) \
        else (target, 0)
    facts = [f"pos_ex({e[:-1]})." for e in pos] + [f"neg_ex({e[:-1]})." for e in neg]
    program = work / f"{stem.name}_{tag}_cover.pl"
    program.write_text("\n".join([
        ":- use_module(library(time)).", f":- dynamic {format_term(name)}/{arity}.",
        ":- style_check(-singleton).", ":- style_check(-discontiguous).",
        *background, theory, *facts,
        "proved(E) :- catch(call_with_time_limit(10, once(E)), _, fail).",
        "flags(K, Fs) :- findall(F, (call(K, E), (proved(E) -> F = 1 ; F = 0)), Fs).",
        "objcat_cover :- flags(pos_ex, P), flags(neg_ex, N),",
        "    format('~w~n~w~n', [P, N]).", ""]))
    out = subprocess.run(["swipl", "-q", "-g", "objcat_cover", "-t", "halt", str(program)],
                         capture_output=True, text=True, timeout=600)
    lines = [ln for ln in out.stdout.splitlines() if ln.startswith("[")]
    if len(lines) < 2:
        raise RuntimeError(f"coverage check failed on {stem}: {out.stderr[-2000:]}")
    p, n = (json.loads(ln) for ln in lines[-2:])
    return {"pos": p, "neg": n}


def objcat_run(stem: Path) -> tuple[float, str, int, float]:
    problem = Problem.from_files(stem)
    start, cpu = time.perf_counter(), time.process_time()
    theory = induce(problem)
    seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
    return seconds, "\n".join(r.clause for r in theory.rules), len(theory.rules), cpu


def find_stems(args) -> list[Path]:
    if args.stem:
        stems = [Path(args.stem).with_suffix("")]
    else:
        folder = Path(args.dataset) if args.dataset else ROOT / "tests/data/trains"
        if (folder / "aleph").is_dir():
            folder = folder / "aleph"
        stems = sorted(p.with_suffix("") for p in folder.glob("*.b"))
    if args.classes:
        stems = [s for s in stems if s.name in args.classes]
    return stems


def count(theory: str) -> int:
    return len(parse_text(theory)) if theory.strip() else 0


def compare(stem: Path, aleph: Path, work: Path, args) -> dict:
    aleph_runs = [run_aleph(aleph, stem, work, args.timeout)
                  for _ in range(args.aleph_repeats or args.repeats)]
    ours = [objcat_run(stem) for _ in range(args.repeats)]
    line = {"class": stem.name, "aleph_seconds": None, "objcat_seconds":
            round(statistics.median(r[0] for r in ours), 4),
            "objcat_cpu_seconds": round(statistics.median(r[3] for r in ours), 4),
            "objcat_rules": ours[0][2]}
    done = [r for r in aleph_runs if r["seconds"] is not None]
    cover_ours = swipl_coverage(stem, ours[0][1], work, "objcat")
    line["objcat_cover"] = {"pos": sum(cover_ours["pos"]), "neg": sum(cover_ours["neg"]),
                            "of_pos": len(cover_ours["pos"]), "of_neg": len(cover_ours["neg"])}
    line["objcat_theory"] = ours[0][1]
    if not done:
        line["aleph_timeout"] = True
        return line
    line["aleph_seconds"] = round(statistics.median(r["seconds"] for r in done), 4)
    line["aleph_cpu_seconds"] = round(statistics.median(r["cpu_seconds"] for r in done), 4)
    line["speedup"] = round(line["aleph_seconds"] / line["objcat_seconds"], 1)
    line["cpu_speedup"] = round(line["aleph_cpu_seconds"] / line["objcat_cpu_seconds"], 1)
    line["aleph_rules"] = count(done[0]["theory"])
    cover_aleph = swipl_coverage(stem, done[0]["theory"], work, "aleph")
    line["aleph_cover"] = {"pos": sum(cover_aleph["pos"]), "neg": sum(cover_aleph["neg"])}
    line["same_coverage"] = cover_aleph == cover_ours
    line["aleph_theory"] = " ".join(done[0]["theory"].split())
    return line


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--aleph", help="path of ALEPH's aleph.pl (SWI pack version)")
    parser.add_argument("--stem", help="one ALEPH stem (STEM.b/.f/.n)")
    parser.add_argument("--dataset", help="folder of stems, or dataset folder with aleph/")
    parser.add_argument("--classes", nargs="*", help="only these class stems")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds per ALEPH run")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--aleph-repeats", type=int, help="ALEPH runs (default: --repeats)")
    args = parser.parse_args()
    if not args.aleph or not Path(args.aleph).is_file():
        print(json.dumps({"benchmark": "ilp_vs_aleph", "skipped":
                          f"no ALEPH file ({args.aleph or 'give --aleph PATH/aleph.pl'})"}))
        return
    if shutil.which("swipl") is None:
        print(json.dumps({"benchmark": "ilp_vs_aleph", "skipped": "swipl not installed"}))
        return
    stems = find_stems(args)
    if not stems:
        print(json.dumps({"benchmark": "ilp_vs_aleph", "skipped": "no .b files found"}))
        return
    aleph = Path(args.aleph).resolve()
    load_before = os.getloadavg()
    speedups, cpu_speedups, lines = [], [], []
    objcat_run(ROOT / "tests/data/trains/trains")   # load the compiled kernels once
    with tempfile.TemporaryDirectory() as tmp:
        for stem in stems:
            line = compare(stem, aleph, Path(tmp), args)
            lines.append(line)
            if "speedup" in line:
                speedups.append(line["speedup"])
                cpu_speedups.append(line["cpu_speedup"])
            print(json.dumps(line), flush=True)
    print(json.dumps({
        "benchmark": "ilp_vs_aleph", "stems": len(stems), "repeats": args.repeats,
        "median_speedup": statistics.median(speedups) if speedups else None,
        "min_speedup": min(speedups) if speedups else None,
        "median_cpu_speedup": statistics.median(cpu_speedups) if cpu_speedups else None,
        "min_cpu_speedup": min(cpu_speedups) if cpu_speedups else None,
        "aleph_timeouts": sum(1 for ln in lines if ln.get("aleph_timeout")),
        "same_coverage": sum(1 for ln in lines if ln.get("same_coverage")),
        "loadavg_before": [round(x, 2) for x in load_before],
        "loadavg_after": [round(x, 2) for x in os.getloadavg()]}))


if __name__ == "__main__":
    main()
