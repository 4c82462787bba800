"""ALEPH's settings: one table of names, types, defaults and bounds.

``Settings`` is read from ``set(Name, Value)`` directives, taken as keyword arguments by
the estimators and the ``learn`` command, and checked here once. This module imports
nothing heavy so that the CLI can build its flags from it.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

from objcat.errors import InputError, lookup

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
    depth: int = 10
    searchtime: float = float("inf")
    minscore: float = -1e10
    explore: bool = False
    caching: bool = False
    cache_clauselength: int = 3
    openlist: float = float("inf")
    samplesize: int = 0
    good: bool = False
    goodfile: str = ""
    intervals: bool = False
    """objcat's own (not ALEPH's): a learned clause's bin constants may widen to an
    interval of consecutive bins, ``p(B, R), in_bins(R, Lo, Hi)`` (``--intervals``)."""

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

    def search_params(self) -> dict[str, object]:
        """The settings that steer the search, by name (:data:`SEARCH_PARAMS`)."""
        return {name: getattr(self, name) for name in SEARCH_PARAMS}


#: The settings the estimators take as parameters (ALEPH's classic search settings; the
#: others are set in files or on ``objcat learn``'s command line).
SEARCH_PARAMS = ("i", "clauselength", "noise", "minpos", "minacc", "nodes", "evalfn",
                 "search")

BOOLEAN_SETTINGS = ("explore", "caching", "good", "intervals")

#: Every setting of ALEPH's manual (its ``set_def/6`` table, Aleph 5).
ALEPH_SETTINGS = frozenset("""
abduce best cache_clauselength caching check_redundant check_good check_useless classes
clauselength_distribution clauselength clauses condition confidence construct_bottom depth
evalfn explore good goodfile gsamplesize i interactive language lazy_negs
lazy_on_contradiction lazy_on_cost lookahead m max_abducibles max_features minacc mingain
minpos minposfrac minscore moves newvars nodes noise nreduce_bottom openlist
optimise_clauses permute_bottom portray_examples portray_hypothesis portray_literals
portray_search print prior proof_strategy prooftime prune_tree recordfile record refineop
refine resample rls_type rulefile samplesize scs_percentile scs_prob scs_sample search
searchstrat searchtime skolemvars splitvars stage store_bottom subsample subsamplesize
temperature test_neg test_pos threads train_neg train_pos tree_type tries typeoverlap
uniform_sample updateback verbosity version walk""".split())

#: ALEPH's settings that do not change what this learner does: read, and each named in
#: one warning (``Problem.notes``).
IGNORED_SETTINGS = ALEPH_SETTINGS - {f.name for f in fields(Settings)}

PRESETS: dict[str, Settings] = {
    "aleph": Settings(),
    "paper": Settings(clauselength=8, minpos=2, nodes=5000),
    "quick": Settings(clauselength=6, minpos=2, nodes=1000),
}
"""Named settings. ``aleph``: ALEPH's own defaults (an ALEPH ``.b`` file without
``set/2``). For plane sets (ours): i = 2 gives the two variable layers a member/angle
chain needs and minpos 2 stops single-example rules; ``paper`` has clauselength 8, which
fits the paper's longest rules (a head, three members and four relations), and 5000
nodes; ``quick`` clauselength 6 (a head, two or three members and two or three
relations, the length of most of the paper's rules) and 1000 nodes: on the ~900-example
arena set a staircase theory takes about 7 s instead of 25 s, of about the same accuracy
(docs/experiments.md has the measurement)."""

DEFAULT_PRESET = "quick"
"""The one default of everything that learns from plane-set datasets: ``objcat learn
DATASET``, ``objcat crossval``, ``objcat experiment``, and the ``set/2`` lines of the
``.b`` files ``objcat dataset export`` writes."""


def preset(name: str) -> Settings:
    """The named :data:`PRESETS` entry (InputError naming ``--preset`` otherwise)."""
    return lookup(PRESETS, name, "--preset", "preset")


MAX_INT_SETTING = 2**31 - 1
"""set(nodes, 1e20) and the like: refused rather than overflowing the search's counters."""


def coerce_setting(name: str, value, source: str):
    if name in BOOLEAN_SETTINGS:
        if isinstance(value, bool):
            return value
        if value not in ("true", "false"):
            raise InputError(source, f"set({name}) must be true or false, got {value!r}")
        return value == "true"
    if name == "goodfile":
        if not isinstance(value, str):
            raise InputError(source, f"set(goodfile) must be a file name, got {value!r}")
        return value
    if name == "openlist":
        if isinstance(value, int | float) and not isinstance(value, bool) and value >= 1e10:
            return float("inf")
        if value in ("inf", float("inf")):
            return float("inf")
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise InputError(source, f"set(openlist) must be an integer >= 1 or inf, got "
                             f"{value!r}")
        return value
    if name == "minscore":
        if not isinstance(value, int | float) or isinstance(value, bool):
            raise InputError(source, f"set(minscore) must be a number, got {value!r}")
        return float(value)
    if name == "searchtime":
        if not isinstance(value, int | float) or isinstance(value, bool) or value <= 0:
            raise InputError(source, f"set(searchtime) must be a number > 0, got {value!r}")
        return float(value)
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
              "verbosity": 0, "depth": 1, "samplesize": 0, "cache_clauselength": 1}[name]
    if not isinstance(value, int) or isinstance(value, bool) or not \
            lowest <= value <= MAX_INT_SETTING:  # the search counts in 32-bit integers
        raise InputError(source, f"set({name}) must be an integer from {lowest} to "
                         f"{MAX_INT_SETTING}, got {value!r}")
    return value
