"""ALEPH's settings: one table of names, types, defaults and bounds.

``Settings`` is read from ``set(Name, Value)`` directives, taken as keyword arguments by
the estimators and the ``learn`` command, and checked here once. This module imports
nothing heavy so that the CLI can build its flags from it.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

from objcat.errors import InputError

EVALFNS = ("coverage", "compression", "accuracy", "laplace")
SEARCHES = ("bf", "heuristic")


@dataclass(frozen=True)
class Settings:
    """ALEPH's settings with ALEPH's defaults (``set(Name, Value)`` in the ``.b`` file)."""

    i: int = 2
    clauselength: int = 4
    noise: int = 0
    minpos: int = 1
    minacc: float = 0.0
    nodes: int = 5000
    evalfn: str = "coverage"
    search: str = "bf"
    verbosity: int = 1

    def with_(self, source: str = "settings", **changes) -> Settings:
        known = {f.name: f.type for f in fields(self)}
        clean = {}
        for name, value in changes.items():
            if value is None:
                continue
            if name not in known:
                raise InputError(source, f"unknown setting {name!r}")
            clean[name] = coerce_setting(name, value, source)
        return replace(self, **clean)


#: The settings that steer the search: every ``Settings`` field but ``verbosity``; the
#: estimators' parameters and the CLI's flags.
SEARCH_PARAMS = tuple(f.name for f in fields(Settings) if f.name != "verbosity")


def coerce_setting(name: str, value, source: str):
    if name in ("evalfn", "search"):
        allowed = EVALFNS if name == "evalfn" else SEARCHES
        if value not in allowed:
            raise InputError(source, f"set({name}) must be one of {', '.join(allowed)}, "
                             f"got {value!r}")
        return value
    if name == "minacc":
        if not isinstance(value, int | float) or not 0 <= value <= 1:
            raise InputError(source, f"set(minacc) must be in [0, 1], got {value!r}")
        return float(value)
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    lowest = {"i": 1, "clauselength": 1, "noise": 0, "minpos": 1, "nodes": 1,
              "verbosity": 0}[name]
    if not isinstance(value, int) or isinstance(value, bool) or value < lowest:
        raise InputError(source, f"set({name}) must be an integer >= {lowest}, got {value!r}")
    return value
