"""Procedural objects by class name: the registry, ``make_object`` and the size table.

Importing this module registers every class of :mod:`objcat.scenes.arena` (rescue arena)
and :mod:`objcat.scenes.home` (household). Each object comes in its own frame: z up, base
on z = 0, footprint centred on the z axis, front facing -x; ``size`` is its (x, y, z)
extent in metres.
"""

from __future__ import annotations

import numpy as np

from objcat.errors import InputError, lookup
from objcat.scenes import arena, home  # noqa: F401  (registers the classes)
from objcat.scenes.nist import CATALOGUES, NIST_CLASSES
from objcat.scenes.registry import OBJECT_CLASSES, ObjectClass, SceneObject

__all__ = ["OBJECT_CLASSES", "ObjectClass", "SceneObject", "class_size_ranges",
           "classes_of", "get_class", "make_object"]


def get_class(class_name: str) -> ObjectClass:
    return lookup(OBJECT_CLASSES, class_name, "class", "object class")


def make_object(class_name: str, rng: np.random.Generator,
                catalogue: str = "random") -> SceneObject:
    """A new instance of ``class_name`` with dimensions drawn from ``rng``; with
    ``catalogue="nist"`` the arena classes are the NIST arena's standard elements
    (:mod:`objcat.scenes.nist`), the others as always."""
    if catalogue not in CATALOGUES:
        raise InputError("catalogue", f"must be one of {', '.join(CATALOGUES)}, "
                         f"got {catalogue!r}")
    if catalogue == "nist" and class_name in NIST_CLASSES:
        return NIST_CLASSES[class_name](rng)
    return get_class(class_name)(rng)


def classes_of(family: str) -> list[str]:
    """The class names of one family ('arena' or 'home'), in registration order."""
    names = [n for n, c in OBJECT_CLASSES.items() if c.family == family]
    if not names:
        raise InputError("family", f"unknown family {family!r} (known: arena, home)")
    return names


def class_size_ranges() -> dict[str, dict]:
    """For every class: its family and the min and max (x, y, z) extents in metres."""
    return {name: {"family": c.family, "min": list(c.size_min), "max": list(c.size_max)}
            for name, c in OBJECT_CLASSES.items()}
