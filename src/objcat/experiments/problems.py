"""From a dataset (plane facts + labelled plane sets) to one-vs-rest ILP problems.

The learner gets exactly what ALEPH would get from ``objcat dataset export``: the plane
facts, the plane-set built-ins and the same mode declarations (``PLANE_MODES``), only
without the detour through files. Feature ablations drop predicates from both the modes
and the background, so a dropped feature cannot come back through another route.
"""

from __future__ import annotations

import pickle
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from objcat.errors import InputError
from objcat.ilp import KnowledgeBase, Theory
from objcat.ilp.problem import Mode, concept_modes, part_rule
from objcat.ilp.settings import DEFAULT_PRESET, PRESETS, SEARCH_PARAMS
from objcat.prolog import Struct, make_list
from objcat.relational.aleph import PLANE_MODES, absent_optional, head_mode, settings_lines
from objcat.relational.facts import FactBase

if TYPE_CHECKING:
    from objcat.ilp.estimator import RuleClassifier

LEARN_SETTINGS = dict(settings_lines(PRESETS[DEFAULT_PRESET]))
"""Settings of every experiment: the default preset (``objcat.ilp.settings``), the
``set/2`` lines of the exported ``.b`` files."""

DIRECTIONAL = ("dr_xy", "dr_xz")
SHAPE = ("ratio_xy", "ratio_yz", "ratio_xz", "distributed_along")
ABLATIONS = {
    "all features": (),
    "no directional relations": DIRECTIONAL,
    "no directional, extent ratios, distributed_along": DIRECTIONAL + SHAPE,
    "no directional, extent ratios, distributed_along, ch_ratio":
        DIRECTIONAL + SHAPE + ("ch_ratio",),
}
"""The paper's Tables 5-6: feature groups removed in turn."""


def _term(value: object) -> object:
    return make_list(value) if isinstance(value, tuple) else value


def knowledge_base(facts: FactBase, drop: Sequence[str] = ()) -> KnowledgeBase:
    """The plane facts as the learner's background, without the ``drop`` predicates."""
    kb = KnowledgeBase()
    dropped = set(drop)
    for fact in facts:
        if fact.pred not in dropped:
            kb.add_fact(Struct(fact.pred, tuple(_term(a) for a in fact.args)))
    return kb


def modes(cls: str, drop: Sequence[str] = (), concepts: Sequence[str] = (),
          planes: bool = True) -> list[Mode]:
    """Mode declarations of ``cls``: the exported ``.b`` file's, less ``drop``; with
    ``concepts`` the paper's concept reuse: per learned concept C, ``C(+planeset)`` and
    the generator ``C_in(-planeset, +planeset)`` (``part_rule``), and ``intersect/2``;
    ``planes=False`` leaves only the concept language (``staircase`` from ``step``)."""
    body = [m for m in PLANE_MODES if planes and m.name not in set(drop)]
    return [head_mode(cls), *body, *concept_modes(concepts, "planeset")]


@dataclass(frozen=True)
class Problems:
    """Everything a learning task needs, small enough to send to a worker once.

    ``kb`` is the pickled knowledge base: each task unpickles its own copy, so no task
    sees symbols or caches another added, and the theory of a task is the same whichever
    process ran it, and in whatever order.
    """

    kb: bytes
    sets: tuple            # per example, its plane-set list term
    labels: tuple[str, ...]
    settings: tuple[tuple[str, object], ...]
    drop: tuple[str, ...] = ()
    concepts: tuple[str, ...] = ()
    planes: bool = True

    def knowledge_base(self) -> KnowledgeBase:
        return pickle.loads(self.kb)

    def classifier(self, cls: str, kb: KnowledgeBase) -> RuleClassifier:
        from objcat.ilp.estimator import RuleClassifier  # scikit-learn: only to learn

        return RuleClassifier(kb, modes(cls, self.drop, self.concepts, self.planes),
                              **dict(self.settings))


def make_problems(facts: FactBase, sets: Sequence, labels: Sequence[str],
                  settings: dict | None = None, drop: Sequence[str] = (),
                  background: Sequence[Theory] = (), planes: bool = True) -> Problems:
    """``background`` theories (e.g. ``step``) become rules of the knowledge base."""
    drop = tuple(drop) + tuple(p for p in absent_optional(facts) if p not in drop)
    kb = knowledge_base(facts, drop)
    for theory in background:
        theory.add_to(kb)
        kb.add_rule(*part_rule(theory.target[0]))
    merged = {**LEARN_SETTINGS, **(settings or {})}
    for name in merged:
        if name not in SEARCH_PARAMS and name != "intervals":
            raise InputError("settings", f"unknown learner setting {name!r}")
    return Problems(pickle.dumps(kb, protocol=pickle.HIGHEST_PROTOCOL), tuple(sets),
                    tuple(labels), tuple(sorted(merged.items())), tuple(drop),
                    tuple(t.target[0] for t in background), planes)


def plane_sets(dataset) -> list:
    """Each example's plane-set term ``[pl00_1, pl00_2]`` of a Dataset."""
    examples = dataset.examples
    return [make_list(examples.plane_ids(e)) for e in examples.examples]


def atoms(cls: str, sets: Sequence) -> list[Struct]:
    return [Struct(cls, (s,)) for s in sets]
