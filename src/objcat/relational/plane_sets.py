"""Object candidates made of planes: the plane adjacency graph of a frame, without its floor.

The tabletop pipeline (support plane + clustering) assumes objects stand on a table;
in a rescue arena the objects are the scene's structure (walls, ramps, stairs), so here a
candidate is a set of planes, as the relational learner's examples are:

1. **Floor.** The largest plane whose normal lies within ``floor_angle_deg`` (30) of the
   up direction (the robot's pose where known, else the camera's -y axis), at the
   lowest level of such planes holding at least a quarter of the largest one's points
   (a ramp's slope may be larger than the floor in view, but stands on it), is the floor
   and takes part in no candidate (nor does any other plane coplanar with it at the
   floor's level: the floor often breaks into pieces).
2. **Adjacency.** Two planes are adjacent when their bounding boxes come within
   ``gap`` of each other on every axis: the relation the description computes for the
   directional facts (:func:`objcat.relational.relations.adjacency`, the description's
   ``adjacency_gap``), so a candidate's planes are related exactly as in training.
3. **Connected groups.** Each connected component of the graph is a candidate, and so is
   each plane with its adjacent planes (its closed neighbourhood) and each single plane:
   components merge objects that touch (a box against a wall), the smaller sets keep
   such objects apart; the scoring decides which set a class's rules claim.
4. **Maximal runs** (classes of repeated parts, staircases): chains of parallel parts
   of one kind (risers, or treads), each higher than the last by a rise and at most a
   run further away (:func:`part_runs`), with the planes touching them at their heights.
   Seen from below its treads a staircase shows only risers, which do not touch one
   another: only the run joins them, as the dataset builder's runs of consecutive steps
   join a staircase's steps.

Candidates are deduplicated (the same plane set found twice is one candidate); their
order is deterministic.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from objcat.geometry.plane import Plane
from objcat.relational.relations import adjacency

CAMERA_UP = np.array([0.0, -1.0, 0.0])
"""Up in the optical frame (x right, y down, z forward) for a camera held level."""


@dataclass(frozen=True)
class PlaneSetParams:
    """floor_angle_deg: largest angle between the floor's normal and up. floor_level_m:
    other planes parallel to the floor within this height of it are floor too.
    floor_share: upward planes with at least this share of the largest one's points
    compete for the floor, the lowest wins (a ramp's slope lies above the floor).
    gap: adjacency tolerance (m; the description's ``adjacency_gap``). horizontal_deg /
    vertical_deg: a tread's normal within this angle of up, a riser's within this
    angle of horizontal. parallel_deg / rise_m / run_m: the parts of a run are parallel
    within this angle, each next one higher by a rise in this range (m) and at most a
    run further away (m; stairs: rises 10-30 cm, runs 22-35 cm). neighbourhoods /
    singles: also offer each plane with its neighbours, and each plane alone.
    max_component: components with more planes give no neighbourhood sets (a room fused
    into one group would give hundreds)."""

    floor_angle_deg: float = 30.0
    floor_level_m: float = 0.05
    floor_share: float = 0.25
    gap: float = 0.05
    horizontal_deg: float = 20.0
    vertical_deg: float = 20.0
    parallel_deg: float = 15.0
    rise_m: tuple[float, float] = (0.05, 0.45)
    run_m: float = 0.6
    neighbourhoods: bool = True
    singles: bool = True
    max_component: int = 40


@dataclass(frozen=True)
class PlaneSet:
    """A candidate: the planes' positions in the frame's plane list and how it was made
    (``component``, ``neighbourhood``, ``single`` or ``run``)."""

    members: tuple[int, ...]
    kind: str


def up_in_sensor(pose: np.ndarray | None) -> np.ndarray:
    """World up (+z) in the sensor frame from a sensor-to-world pose (4 x 4); the camera's
    -y axis when the pose is unknown."""
    if pose is None:
        return CAMERA_UP.copy()
    up = np.asarray(pose, dtype=np.float64)[:3, :3].T @ np.array([0.0, 0.0, 1.0])
    return up / np.linalg.norm(up)


def _cos_up(planes: Sequence[Plane], up: np.ndarray) -> np.ndarray:
    return np.array([float(np.dot(p.normal, up)) for p in planes])


def find_floor(planes: Sequence[Plane], up: np.ndarray,
               params: PlaneSetParams = PlaneSetParams()) -> list[int]:
    """Positions of the floor's planes: the largest plane facing up within the angle
    at the lowest level such a plane of at least ``floor_share`` of the largest one's
    points reaches, and the planes parallel to it at its level (empty when no plane
    qualifies). The level matters on ramps: a ramp's 15 degree slope seen from a mast
    camera is often the largest upward plane in view, above the floor it stands on."""
    if not planes:
        return []
    cos_up = _cos_up(planes, up)  # normals face the sensor; a floor below it faces up
    limit = np.cos(np.radians(params.floor_angle_deg))
    facing = np.flatnonzero(cos_up >= limit)
    if not len(facing):
        return []
    counts = np.array([planes[k].count for k in facing])
    large = facing[counts >= params.floor_share * counts.max()]
    heights = np.array([float(np.dot(planes[k].centroid, up)) for k in large])
    lowest = heights.min()
    level_ok = large[heights <= lowest + params.floor_level_m]
    floor = int(level_ok[np.argmax([planes[k].count for k in level_ok])])
    level = float(np.dot(planes[floor].centroid, up))
    return [int(k) for k in facing
            if k == floor or abs(float(np.dot(planes[k].centroid, up)) - level)
            <= params.floor_level_m]


def adjacency_matrix(planes: Sequence[Plane], gap: float) -> np.ndarray:
    """(N, N) bool: the description's adjacency (bounding boxes within ``gap``)."""
    if not planes:
        return np.zeros((0, 0), dtype=bool)
    lo = np.array([p.bbox_min for p in planes], dtype=np.float64)
    hi = np.array([p.bbox_max for p in planes], dtype=np.float64)
    return adjacency(lo, hi, gap)


def components(adjacent: np.ndarray, keep: np.ndarray) -> list[list[int]]:
    """Connected components (position lists) of the graph restricted to ``keep``."""
    nodes = np.flatnonzero(keep)
    if not len(nodes):
        return []
    sub = adjacent[np.ix_(nodes, nodes)]
    n, labels = connected_components(csr_matrix(sub), directed=False)
    return [sorted(int(nodes[i]) for i in np.flatnonzero(labels == c)) for c in range(n)]


def _horizontal(vectors: np.ndarray, up: np.ndarray) -> np.ndarray:
    return vectors - np.outer(vectors @ up, up)


def part_runs(planes: Sequence[Plane], members: Sequence[int], adjacent: np.ndarray,
              up: np.ndarray, params: PlaneSetParams = PlaneSetParams()) -> list[list[int]]:
    """Maximal runs of repeated parts (a staircase's risers, or its treads): chains of
    parallel planes of one kind (treads: facing up; risers: vertical) where each next
    part is higher by a rise (``rise_m``) and no further away horizontally than a run
    (``run_m``), and where vertical parts overlap sideways. A chain of at least two parts
    gives the plane set of its parts and of the planes adjacent to them at the chain's
    heights (a tread between two risers, a side wall): on a staircase seen from below
    its treads, the risers are not adjacent to each other and only the run joins them."""
    members = list(members)
    if len(members) < 2:
        return []
    cos_up = _cos_up(planes, up)
    tread_cos = np.cos(np.radians(params.horizontal_deg))
    riser_sin = np.sin(np.radians(params.vertical_deg))
    centre = np.array([planes[k].centroid for k in range(len(planes))])
    height = centre @ up
    lo_rise, hi_rise = params.rise_m
    runs: list[list[int]] = []
    for kind in ("tread", "riser"):
        nodes = [k for k in members if (cos_up[k] >= tread_cos if kind == "tread"
                                        else abs(cos_up[k]) <= riser_sin)]
        nodes.sort(key=lambda k: (height[k], k))
        links: dict[int, list[int]] = {k: [] for k in nodes}
        for i, a in enumerate(nodes):
            for b in nodes[i + 1:]:
                rise = height[b] - height[a]
                if not lo_rise <= rise <= hi_rise:
                    continue
                if float(np.dot(planes[a].normal, planes[b].normal)) < np.cos(
                        np.radians(params.parallel_deg)):
                    continue
                step = _horizontal((centre[b] - centre[a])[None], up)[0]
                if kind == "riser":  # split into along the normal (run) and sideways
                    normal = _horizontal(planes[a].normal[None], up)[0]
                    normal /= max(np.linalg.norm(normal), 1e-9)
                    if abs(float(step @ normal)) > params.run_m or not _side_overlap(
                            planes[a], planes[b], np.cross(up, normal)):
                        continue
                elif np.linalg.norm(step) > params.run_m:
                    continue
                links[a].append(b)
        targets = {b for a in nodes for b in links[a]}
        for start in nodes:
            if start in targets:
                continue  # chains start at a part no lower part leads to
            stack = [[start]]
            while stack:  # depth-first; a frame has a handful of such parts
                chain = stack.pop()
                following = links[chain[-1]]
                if not following and len(chain) >= 2:
                    runs.append(chain)
                stack += [chain + [b] for b in following]
    out = []
    for chain in runs:
        top, bottom = height[chain].max() + hi_rise, height[chain].min() - hi_rise
        joined = [k for k in members if k not in chain and bottom <= height[k] <= top
                  and any(adjacent[k, c] for c in chain)]
        out.append(sorted(set(chain) | set(joined)))
    return _maximal(out)


def _side_overlap(a: Plane, b: Plane, side: np.ndarray) -> bool:
    """Whether the two planes' extents overlap along the horizontal direction ``side``."""
    pa = a.hull @ a.basis @ side + float(a.centroid @ side) if len(a.hull) else \
        np.array([float(a.centroid @ side)])
    pb = b.hull @ b.basis @ side + float(b.centroid @ side) if len(b.hull) else \
        np.array([float(b.centroid @ side)])
    return bool(pa.min() <= pb.max() and pb.min() <= pa.max())


def _maximal(sets: list[list[int]]) -> list[list[int]]:
    unique = sorted({tuple(s) for s in sets}, key=lambda s: (-len(s), s))
    kept: list[tuple[int, ...]] = []
    for s in unique:
        if not any(set(s) <= set(k) for k in kept):
            kept.append(s)
    return [list(s) for s in kept]


def plane_set_candidates(planes: Sequence[Plane], up: np.ndarray,
                         params: PlaneSetParams = PlaneSetParams()
                         ) -> tuple[list[PlaneSet], list[int]]:
    """(candidates, the floor's plane positions) of one frame's planes."""
    floor = find_floor(planes, up, params)
    keep = np.ones(len(planes), dtype=bool)
    keep[floor] = False
    adjacent = adjacency_matrix(planes, params.gap)
    found: dict[tuple[int, ...], str] = {}

    def add(members: Sequence[int], kind: str) -> None:
        key = tuple(sorted(members))
        if key and key not in found:
            found[key] = kind

    for run in part_runs(planes, np.flatnonzero(keep).tolist(), adjacent, up, params):
        add(run, "run")
    for group in components(adjacent, keep):
        add(group, "component")
        if len(group) == 1:
            continue
        if params.neighbourhoods and len(group) <= params.max_component:
            for k in group:
                add([k, *(j for j in group if adjacent[k, j])], "neighbourhood")
        if params.singles:
            for k in group:
                add([k], "single")
    return [PlaneSet(m, kind) for m, kind in found.items()], floor
