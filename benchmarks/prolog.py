"""Time the one Prolog reader and writer (objcat.prolog) on inputs of every shape.

A fact base as ``dataset build`` writes it (flat ground facts: the reader's fast path),
3000 rules with operators (the full parser), a list of 10,000 elements, a term 10,000
levels deep and a 100,000-digit integer. Prints one JSON line per input (median of
``--repeat`` runs, milliseconds to read and to write) and works against any checkout
with ``--src`` first on PYTHONPATH (the deep inputs fail on a recursive reader).

    python benchmarks/prolog.py [--repeat N]
"""

from __future__ import annotations

import argparse
import json
import statistics
import timeit

from objcat.errors import InputError

try:
    from objcat.prolog import format_term, parse_text
except ImportError:  # a checkout from before objcat.prolog
    from objcat.ilp.prolog import parse_text
    from objcat.ilp.terms import format_term

N = 10_000


def inputs() -> dict[str, str]:
    facts = "".join(f"angle(pl{k // 20:02d}_{k % 20},pl{k // 20:02d}_{(k + 1) % 20},'90+-15').\n"
                    for k in range(5000))
    rules = "".join(f"r{k}(X, Y) :- member(Z, X), angle(Z, Y, '90+-15'), \\+ q(Y), "
                    f"X = [a, b|T], N is 1 + 2 * 3.\n" for k in range(3000))
    return {"facts 5000": facts, "rules 3000": rules,
            "list 10000": "t([" + ",".join(f"x{k}" for k in range(N)) + "]).\n",
            "nested 10000": "t(" + "f(" * N + "a" + ")" * N + ").\n",
            "integer 100000 digits": "t(" + "9" * 100_000 + ").\n"}


def median_ms(func, repeat: int) -> float:
    """Median wall time of ``repeat`` single calls, in milliseconds."""
    return round(1000 * statistics.median(timeit.repeat(func, number=1, repeat=repeat)), 2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    for name, text in inputs().items():
        record: dict = {"input": name, "chars": len(text)}
        try:
            clauses = parse_text(text, name)
        except (InputError, RecursionError, ValueError) as exc:
            record["error"] = str(exc)[:120]
            print(json.dumps(record), flush=True)
            continue
        record["read_ms"] = median_ms(lambda t=text, n=name: parse_text(t, n), args.repeat)
        record["write_ms"] = median_ms(
            lambda cs=clauses: [format_term(c.term) for c in cs], args.repeat)
        print(json.dumps(record), flush=True)


if __name__ == "__main__":
    main()
