"""Pairwise relations: the angle between normals and 2-D directional relations.

``angle(P1, P2, Bin)`` is written for every ordered pair of distinct planes whose angle
falls in a bin. ``dr_xy`` (front view) and ``dr_xz`` (top view) are written for ordered
pairs of adjacent planes and compare the planes' bounding rectangles in that view;
``dr_v(A, B, R)`` reads "A is R of B". The views, in the optical frame (x right, y down,
z forward; with ``top_view="paper"`` the top view takes the paper's axes instead, north =
+x and east = +z):

=========  ==================  ==================  ===============================
view       east (+)            north (+)           looking
=========  ==================  ==================  ===============================
``xy``     +x (right)          -y (up)             along +z, as the sensor sees it
``xz``     +x (right)          +z (away, forward)  down onto the x-z plane
=========  ==================  ==================  ===============================

With tolerance t and rectangles A, B (per axis: min, max, mid):

- north(A, B): A.n_min >= B.n_max - t and A.n_mid > B.n_mid + t (A lies above B's upper
  edge, overlapping it by at most t); south(A, B) = north(B, A); east/west likewise on e.
- covers(A, B): B lies inside A grown by t, and A does not lie inside B grown by t;
  is_covered(A, B) = covers(B, A).
- connected(A, B): A grown by t meets B, and neither covers the other.

Several relations may hold for one pair (a box's top face is north of *and* connected to
its side face in the front view), none when the rectangles are apart and no direction is
clear.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from objcat.geometry.plane import Plane
from objcat.relational.binning import angle_bins
from objcat.relational.facts import Fact
from objcat.relational.params import DescriptionParams

DIRECTIONS = ("north", "south", "east", "west", "connected", "covers", "is_covered")
VIEWS = {"dr_xy": ((0, 1.0), (1, -1.0)), "dr_xz": ((0, 1.0), (2, 1.0))}  # (axis, sign) e, n
PAPER_TOP_VIEW = ((2, 1.0), (0, 1.0))
"""The paper's top view: X north-south (north = +x), Z east-west (east = +z)."""


def normal_angles(normals: np.ndarray) -> np.ndarray:
    """(N, N) angles in degrees between unit normals."""
    n = np.asarray(normals, dtype=np.float64)
    return np.degrees(np.arccos(np.clip(n @ n.T, -1.0, 1.0)))


def adjacency(lo: np.ndarray, hi: np.ndarray, gap: float) -> np.ndarray:
    """(N, N) bool: 3-D bounding boxes within ``gap`` of each other on every axis."""
    separation = np.maximum(lo[None, :, :] - hi[:, None, :], lo[:, None, :] - hi[None, :, :])
    near = np.all(separation <= gap, axis=2)
    np.fill_diagonal(near, False)
    return near


def view_rectangles(lo: np.ndarray, hi: np.ndarray, view: str, top_view: str = "ours"
                    ) -> tuple[np.ndarray, ...]:
    """(e_min, e_max, n_min, n_max), each (N,), of the planes' rectangles in a view."""
    out = []
    axes = PAPER_TOP_VIEW if view == "dr_xz" and top_view == "paper" else VIEWS[view]
    for axis, sign in axes:
        a, b = sign * lo[:, axis], sign * hi[:, axis]
        out += [np.minimum(a, b), np.maximum(a, b)]
    return tuple(out)


def _before(lo: np.ndarray, hi: np.ndarray, t: float) -> np.ndarray:
    """(N, N): [i, j] when rectangle i lies beyond j's upper edge along one axis."""
    mid = (lo + hi) / 2
    return (lo[:, None] >= hi[None, :] - t) & (mid[:, None] > mid[None, :] + t)


def _inside(lo: np.ndarray, hi: np.ndarray, t: float) -> np.ndarray:
    """(N, N): [i, j] when interval j lies inside interval i grown by t."""
    return (lo[None, :] >= lo[:, None] - t) & (hi[None, :] <= hi[:, None] + t)


def _meets(lo: np.ndarray, hi: np.ndarray, t: float) -> np.ndarray:
    return (lo[:, None] <= hi[None, :] + t) & (lo[None, :] <= hi[:, None] + t)


def directional_relations(lo: np.ndarray, hi: np.ndarray, view: str,
                          t: float, top_view: str = "ours") -> dict[str, np.ndarray]:
    """Per relation name an (N, N) bool matrix, [i, j] meaning "i is R of j"."""
    e_lo, e_hi, n_lo, n_hi = view_rectangles(lo, hi, view, top_view)
    north, east = _before(n_lo, n_hi, t), _before(e_lo, e_hi, t)
    contains = _inside(e_lo, e_hi, t) & _inside(n_lo, n_hi, t)
    covers = contains & ~contains.T
    meets = _meets(e_lo, e_hi, t) & _meets(n_lo, n_hi, t)
    return {"north": north, "south": north.T, "east": east, "west": east.T,
            "connected": meets & ~covers & ~covers.T, "covers": covers,
            "is_covered": covers.T}


def pair_facts(planes: Sequence[Plane], params: DescriptionParams) -> list[Fact]:
    """angle/3 for all ordered pairs, dr_xy/3 and dr_xz/3 for ordered adjacent pairs."""
    n = len(planes)
    if n < 2:
        return []
    ids = [p.id for p in planes]
    normals = np.array([p.normal for p in planes], dtype=np.float64)
    lo = np.array([p.bbox_min for p in planes], dtype=np.float64)
    hi = np.array([p.bbox_max for p in planes], dtype=np.float64)
    i, j = np.nonzero(~np.eye(n, dtype=bool))
    bins = angle_bins(normal_angles(normals)[i, j], params.angle_centres,
                      params.angle_tolerance)
    facts = [Fact("angle", (ids[a], ids[b], label))
             for a, b, label in zip(i.tolist(), j.tolist(), bins, strict=True)
             if label is not None]
    near = adjacency(lo, hi, params.adjacency_gap)
    for view in VIEWS:
        relations = directional_relations(lo, hi, view, params.dr_tolerance,
                                          params.top_view)
        held = np.stack([relations[name] & near for name in DIRECTIONS], axis=-1)
        a, b, r = np.nonzero(held)  # ordered by pair, then relation
        facts += [Fact(view, (ids[x], ids[y], DIRECTIONS[k]))
                  for x, y, k in zip(a.tolist(), b.tolist(), r.tolist(), strict=True)]
    return facts
