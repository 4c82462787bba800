"""The relational description of one scene: planes in, facts out.

This is the step between segmentation and learning: every plane gets its attribute facts
and every pair of planes its relation facts, all as :class:`~objcat.relational.facts.Fact`
values that the ILP learner consumes directly and that print as Prolog.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from objcat.geometry.plane import Plane
from objcat.relational.facts import FactBase
from objcat.relational.features import PLANE_PREDICATES, plane_facts
from objcat.relational.frame import in_frame
from objcat.relational.params import DescriptionParams
from objcat.relational.relations import pair_facts

PAIR_PREDICATES = ("angle", "dr_xy", "dr_xz")
PREDICATES = PLANE_PREDICATES + PAIR_PREDICATES
ARITY = {**dict.fromkeys(PLANE_PREDICATES[1:], 2), "plane": 1,
         **dict.fromkeys(PAIR_PREDICATES, 3)}


def describe(planes: Sequence[Plane], params: DescriptionParams | None = None,
             pose: np.ndarray | None = None) -> FactBase:
    """All facts about ``planes`` (one scene; ids must be distinct), measured in
    ``params.frame``; ``pose`` is the cloud's sensor-to-world pose (``Cloud.pose``), which
    the gravity frame takes up from."""
    params = params or DescriptionParams()
    ids = [p.id for p in planes]
    if len(set(ids)) != len(ids):
        raise ValueError("plane ids must be distinct within a description")
    planes = in_frame(planes, params.frame, pose)
    return FactBase(plane_facts(planes, params) + pair_facts(planes, params))


def plane_rows(facts: FactBase) -> list[tuple]:
    """One row per plane with its attribute bins, for ``objcat describe``'s table."""
    return [(pid,) + tuple(facts.value(pred, pid) or "-" for pred in PLANE_PREDICATES[1:])
            for (pid,) in (f.args for f in facts.get("plane"))]


def pair_rows(facts: FactBase) -> list[tuple]:
    """One row per ordered pair with an angle or a directional relation."""
    pairs: dict[tuple[str, str], dict[str, list[str]]] = {}
    for pred in PAIR_PREDICATES:
        for f in facts.get(pred):
            pairs.setdefault(f.args[:2], {}).setdefault(pred, []).append(f.args[2])
    return [(a, b) + tuple(",".join(rel.get(pred, ["-"])) for pred in PAIR_PREDICATES)
            for (a, b), rel in pairs.items()]
