"""The classic ALEPH input files per class: ``<class>.b``, ``<class>.f``, ``<class>.n``.

``.b`` holds the mode declarations, determinations and settings as ``:-`` directives,
the definitions of the plane-set predicates (``n_of_parts/2``, an enumerating
``subset/2``, ``intersect/2``) and the background facts of every plane that appears in an
example; ``.f`` the class's examples (``box([pl00_1,pl00_2]).``), ``.n`` every other
class's examples (one-vs-rest).

The files load in plain SWI-Prolog without warnings (``member/2`` comes from SWI's
library(lists)). SWI's library subset/2 only *tests* sub-sets; ours enumerates them, as
the paper's ``subset(-planeset, +planeset)`` needs, so the ``.b`` file first runs
``abolish(subset/2)``: SWI documents that abolishing an imported predicate only removes
the import link, so our definition is the one used whether or not library(lists) was
imported (or subset/2 autoloaded) before, and no "overrides weak import" warning appears.
``#`` is declared a prefix operator exactly as ALEPH itself declares it
(``op(500, fy, #)``), so the mode declarations read the same with or without ALEPH.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from objcat.errors import InputError
from objcat.ilp.engine import KnowledgeBase
from objcat.ilp.problem import Mode, Problem, python_term, read_background
from objcat.ilp.settings import DEFAULT_PRESET, PRESETS, Settings
from objcat.io.atomic import atomic_write_text
from objcat.prolog import (
    ReadClause,
    Struct,
    conjunction,
    format_directive,
    format_term,
    make_list,
    parse_text,
)
from objcat.relational.dataset import load_dataset
from objcat.relational.examples import Example, ExampleSet
from objcat.relational.facts import Fact, FactBase

PLANE_MODES = tuple(Mode.of(recall, name, *args) for recall, name, *args in (
    ("*", "member", "-plane", "+planeset"),
    (1, "n_of_parts", "+planeset", "#int"),
    (1, "distributed_along", "+plane", "#axis"),
    (1, "ratio_xy", "+plane", "#ratiobin"),
    (1, "ratio_yz", "+plane", "#ratiobin"),
    (1, "ratio_xz", "+plane", "#ratiobin"),
    (1, "ch_ratio", "+plane", "#ratiobin"),
    (1, "normal_spherical_theta", "+plane", "#thetabin"),
    (1, "normal_spherical_phi", "+plane", "#phibin"),
    (1, "size", "+plane", "#sizebin"),
    ("*", "angle", "+plane", "+plane", "#anglebin"),
    ("*", "dr_xy", "+plane", "+plane", "#drelation"),
    ("*", "dr_xz", "+plane", "+plane", "#drelation"),
))
"""The body modes of the plane language, as :class:`~objcat.ilp.problem.Mode` values
(written to ``.b`` files as ``:- modeb(...)`` terms, never parsed back)."""
OPTIONAL_PREDICATES = ("size",)
"""Predicates beyond the paper's language, written only when the description made them
(``DescriptionParams.size_centres``); their modes are left out otherwise."""


def absent_optional(facts: FactBase) -> tuple[str, ...]:
    """The optional predicates without facts in ``facts``: no modes for them."""
    present = {p for p, _ in facts.signatures()}
    return tuple(p for p in OPTIONAL_PREDICATES if p not in present)


INTERSECT_MODE = Mode.of(1, "intersect", "+planeset", "+planeset")
SUBSET_MODES = (Mode.of("*", "subset", "-planeset", "+planeset"), INTERSECT_MODE)
WRITTEN_SETTINGS = ("i", "clauselength", "minpos", "noise", "nodes")
"""The settings every .b file states with ``set/2`` (the others stay ALEPH's defaults);
their values come from a :data:`objcat.ilp.settings.PRESETS` entry, by default
:data:`~objcat.ilp.settings.DEFAULT_PRESET`."""


def settings_lines(settings: Settings) -> list[tuple[str, object]]:
    """(name, value) of the ``set/2`` directives a .b file gets for ``settings``."""
    return [(name, getattr(settings, name)) for name in WRITTEN_SETTINGS]

DEFINITIONS = """\
% n_of_parts(+PlaneSet, -N): the number of planes in a plane set.
n_of_parts(PlaneSet, N) :-
    length(PlaneSet, N).

% subset(-Sub, +PlaneSet): enumerates every sub-set of PlaneSet (order kept, 2^n answers).
% library(lists) subset/2 only tests; abolish/1 drops an import link so this one is used.
:- abolish(subset/2).
subset([], []).
subset([Plane|Sub], [Plane|PlaneSet]) :-
    subset(Sub, PlaneSet).
subset(Sub, [_|PlaneSet]) :-
    subset(Sub, PlaneSet).

% intersect(+PlaneSet1, +PlaneSet2): two different plane sets that share a plane
% (with intersect(S, S) true, the paper's two-step staircase rule would need one step).
intersect(PlaneSet1, PlaneSet2) :-
    PlaneSet1 \\== PlaneSet2,
    member(Plane, PlaneSet1),
    memberchk(Plane, PlaneSet2), !.
"""


@dataclass(frozen=True)
class AlephFiles:
    cls: str
    background: Path
    positives: Path
    negatives: Path
    n_pos: int
    n_neg: int
    n_facts: int


def head_mode(cls: str) -> Mode:
    """``modeh(1, cls(+planeset))``: the target of a one-vs-rest problem."""
    return Mode.of(1, cls, "+planeset", head=True)


def example_term(cls: str, plane_ids: Sequence[str]) -> str:
    """``box([pl00_1,pl00_2])`` — an example as ALEPH reads it."""
    return format_term(Struct(cls, (make_list(plane_ids),)))


@dataclass(frozen=True)
class Directive:
    """``:- goal.`` of a ``.b`` file, kept as a term (written, never parsed back)."""

    goal: object


def background_parts(cls: str, facts: FactBase, *, subsets: bool = False,
                     settings: Settings | None = None) -> list[str | Directive]:
    """The ``.b`` file of ``cls`` before its facts, in order: text (comments, blank lines,
    the plane-set definitions) and directives as terms. :func:`background_text` writes
    it; :func:`dataset_problem` hands the same directives to the learner as terms."""
    absent = absent_optional(facts)
    modes = tuple(m for m in PLANE_MODES if m.name not in absent) + \
        (SUBSET_MODES if subsets else ())
    target = Struct("/", (cls, 1))
    settings = PRESETS[DEFAULT_PRESET] if settings is None else settings
    parts: list[str | Directive] = [
        f"% ALEPH background for class {cls} (objcat relational description).",
        Directive(Struct("op", (500, "fy", "#"))), "", Directive(head_mode(cls).term()), ""]
    parts += [Directive(m.term()) for m in modes] + [""]
    parts += [Directive(Struct("determination", (target, Struct("/", m.key))))
              for m in modes] + [""]
    parts += [Directive(Struct("set", (name, value)))
              for name, value in settings_lines(settings)]
    parts += ["", DEFINITIONS]
    present = set(facts.signatures())
    missing = [Struct("/", m.key) for m in PLANE_MODES[2:] if m.key not in present]
    if missing:  # a mode on a predicate without facts must fail, not raise
        parts += [Directive(Struct("dynamic", (conjunction(missing),))), ""]
    return parts


def background_text(cls: str, facts: FactBase, *, subsets: bool = False,
                    settings: Settings | None = None) -> str:
    """The ``.b`` file of ``cls``: directives, definitions, then facts grouped by predicate.

    ``subsets`` adds the modes for subset/2 and intersect/2 (the paper's concept reuse,
    where a learned class such as ``step`` is then added as background by the learner).
    """
    lines = [format_directive(p.goal) if isinstance(p, Directive) else p
             for p in background_parts(cls, facts, subsets=subsets, settings=settings)]
    return "\n".join(lines) + "\n" + facts.to_prolog()


def background_clauses(parts: Sequence[str | Directive], source: str) -> list[ReadClause]:
    """The clauses of :func:`background_parts` as the reader would give them, at the
    lines of the written file; the directives stay the terms they are built as, and
    only the fixed definitions text is read (once)."""
    out, line = [], 1
    for part in parts:
        if isinstance(part, Directive):
            out.append(ReadClause(Struct(":-", (part.goal,)), line, 1))
            line += 1
            continue
        if part == DEFINITIONS:
            out += [ReadClause(c.term, c.line + line - 1, c.col)
                    for c in _definitions(source)]
        line += part.count("\n") + 1
    return out


@lru_cache(maxsize=8)
def _definitions(source: str) -> tuple[ReadClause, ...]:
    return tuple(parse_text(DEFINITIONS, source))


def examples_text(cls: str, examples: Iterable[Sequence[str]]) -> str:
    return "".join(example_term(cls, ids) + ".\n" for ids in examples)


def facts_for_planes(facts: FactBase, planes: set[str]) -> FactBase:
    """The facts whose plane arguments all lie in ``planes`` (keeps the .b lean)."""
    return FactBase(f for f in facts if all(a in planes for a in f.args[:_plane_args(f)]))


def _plane_args(fact: Fact) -> int:
    return 2 if fact.arity == 3 else 1


def split_one_vs_rest(dataset: ExampleSet, cls: str) -> tuple[list[Example], list[Example]]:
    """(positives, negatives) of ``cls``: its examples, and everyone else's."""
    pos = [e for e in dataset.examples if e.cls == cls]
    neg = [e for e in dataset.examples if e.cls != cls]
    return pos, neg


def write_aleph(dataset: ExampleSet, facts: FactBase, out_dir: str | os.PathLike[str],
                classes: Sequence[str] | None = None, *, subsets: bool = False,
                settings: Settings | None = None) -> list[AlephFiles]:
    """Write ``<class>.b/.f/.n`` per class (all classes of the dataset by default)."""
    known = dataset.classes
    classes = list(classes) if classes else known
    for cls in classes:
        if cls not in known:
            raise InputError("--class", f"no examples of class {cls!r} (classes: "
                             f"{', '.join(known) or 'none'})")
    used = {pid for e in dataset.examples for pid in dataset.plane_ids(e)}
    missing = sorted(used - {f.args[0] for f in facts.get("plane")})
    if missing:
        raise InputError("facts", f"examples name planes without facts: {missing[:5]}")
    background = facts_for_planes(facts, used)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for cls in classes:
        pos, neg = split_one_vs_rest(dataset, cls)
        stem = out / _file_stem(cls)
        files = AlephFiles(cls, stem.with_suffix(".b"), stem.with_suffix(".f"),
                           stem.with_suffix(".n"), len(pos), len(neg), len(background))
        atomic_write_text(files.background, background_text(cls, background,
                                                            subsets=subsets,
                                                            settings=settings))
        atomic_write_text(files.positives, examples_text(cls, map(dataset.plane_ids, pos)))
        atomic_write_text(files.negatives, examples_text(cls, map(dataset.plane_ids, neg)))
        written.append(files)
    return written


def _file_stem(cls: str) -> str:
    safe = "".join(ch if ch.isalnum() or ch in "_-" else "_" for ch in cls)
    return safe or "class"


def dataset_problem(folder: str | os.PathLike[str], target: str, *, subsets: bool = False,
                    **settings) -> Problem:
    """One-vs-rest ILP problem for class ``target`` of an objcat dataset folder.

    Uses this module's ALEPH header (modes, determinations, settings, plane-set
    definitions), so learning from the folder equals learning from the ``.b/.f/.n`` files
    that :func:`write_aleph` writes for it. Here, not in ``objcat.ilp``, so that the
    learner knows nothing of planes.
    """
    dataset, facts = load_dataset(folder)
    if target not in dataset.classes:
        raise InputError(folder, f"no examples of class {target!r} (classes: "
                         f"{', '.join(dataset.classes) or 'none'})")
    source = f"{folder}[{target}.b]"
    kb = KnowledgeBase()
    header = background_clauses(background_parts(target, FactBase(), subsets=subsets),
                                source)
    modes, dets, values = read_background(header, kb, source)
    for fact in facts:
        args = tuple(python_term(a) for a in fact.args)
        kb.add_fact(Struct(fact.pred, args) if args else fact.pred)
    pos, neg = split_one_vs_rest(dataset, target)
    atoms = [[Struct(target, (make_list(dataset.plane_ids(e)),)) for e in group]
             for group in (pos, neg)]
    base = Settings().with_(source, **values)
    return Problem(kb, atoms[0], atoms[1], modes, base.with_("options", **settings), dets,
                   source)
