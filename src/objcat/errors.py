"""Errors that the CLI turns into one clear line and exit code 2.

Library code raises these for anything a user can get wrong (a bad file, a nonsense
parameter). Everything else is a bug and is allowed to show a traceback.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping
from os import PathLike
from typing import TypeVar

T = TypeVar("T")


class ObjcatError(Exception):
    """Base class of every error objcat raises on purpose."""


class InputError(ObjcatError, ValueError):
    """Bad user input: a file that cannot be read, or a parameter out of range.

    ``source`` names the file (or parameter) so the message says where the problem is.
    """

    def __init__(self, source: str | PathLike[str] | None, problem: str):
        self.source = None if source is None else str(source)
        self.problem = problem
        super().__init__(problem if self.source is None else f"{self.source}: {problem}")


def check_positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """Validate a numeric parameter; raise InputError naming it when it is out of range."""
    if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InputError(name, f"must be a finite number {bound}, got {value!r}")
    return value


def seed_argument(text: str) -> int:
    """An argparse ``type`` for seeds: NumPy's generators take integers >= 0 only."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 0 or value >= 2**63:
        raise argparse.ArgumentTypeError(f"must be an integer from 0 to 2**63 - 1, got {text}")
    return value


def lookup(table: Mapping[str, T], name: str, source: str, kind: str) -> T:
    """``table[name]``, or an InputError from ``source`` listing the known names: the one
    way every named table (sensors, scene families, object classes, presets) refuses a
    name it does not know."""
    try:
        return table[name]
    except KeyError:
        raise InputError(source, f"unknown {kind} {name!r} (known: "
                         f"{', '.join(sorted(table))})") from None
