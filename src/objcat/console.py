"""Terminal output shared by every command: aligned tables, JSON and progress bars.

Library code never prints; commands use these so that every table looks the same and
progress bars appear only on a terminal (quiet when piped or under CI).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

if TYPE_CHECKING:
    from tqdm import tqdm

T = TypeVar("T")


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def to_json(data: Any, indent: int | None = None) -> str:
    """JSON text of plain data, NumPy scalars and arrays included."""
    return json.dumps(data, default=_jsonable, indent=indent)


def print_json(data: Any) -> None:
    print(to_json(data, indent=None))


def format_table(rows: Sequence[Sequence[Any]], headers: Sequence[str]) -> str:
    """A plain-text table with right-aligned numbers, left-aligned text."""

    def cell(v: Any) -> str:
        if isinstance(v, float | np.floating):
            return f"{v:.3f}"
        return str(v)

    cells = [[cell(v) for v in row] for row in rows]
    widths = [max([len(h)] + [len(r[i]) for r in cells]) for i, h in enumerate(headers)]
    numeric = [all(isinstance(r[i], int | float | np.number) for r in rows) if rows else False
               for i in range(len(headers))]

    def line(values: Sequence[str]) -> str:
        return "  ".join(v.rjust(w) if num else v.ljust(w)
                         for v, w, num in zip(values, widths, numeric, strict=True)).rstrip()

    out = [line(headers), line(["-" * w for w in widths])]
    out += [line(r) for r in cells]
    return "\n".join(out)


def print_table(rows: Sequence[Sequence[Any]], headers: Sequence[str]) -> None:
    print(format_table(rows, headers))


def progress(iterable: Iterable[T], desc: str, total: int | None = None) -> Iterable[T]:
    """A tqdm progress bar on a terminal (stderr), nothing when piped."""
    from tqdm import tqdm

    return tqdm(iterable, desc=desc, total=total, disable=not sys.stderr.isatty(),
                file=sys.stderr, leave=False, dynamic_ncols=True)


def counter(desc: str, total: int) -> tqdm:
    """A progress bar advanced by hand (``update(n)``, ``close()``): for results that
    arrive out of order, e.g. from a cluster. Quiet when not on a terminal."""
    from tqdm import tqdm

    return tqdm(desc=desc, total=total, disable=not sys.stderr.isatty(), file=sys.stderr,
                leave=False, dynamic_ncols=True)
