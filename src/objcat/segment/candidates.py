"""Object candidates standing on support planes (Wohlkinger & Vincze, section V).

The pass: find a support plane; cluster the points above it; keep the clusters inside
its convex hull (region prior) that touch it (supported filter). Then the second pass:
a cluster that itself contains a large plane parallel to the support (a table standing on
the floor, a counter) turns that plane into a new support plane; the objects lying wholly
above it are the next pass's clusters, and the rest (the table itself) stays a candidate.
With the ``patches`` segmenter every other cluster is split into objects by surface-patch
grouping (:mod:`objcat.segment.patches`: stacked and touching objects part, an occluded
object's pieces join). Each candidate remembers its support plane, whose frame also
orients the candidate's bounding box (up = the plane normal).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit
from scipy import ndimage
from threadpoolctl import threadpool_limits

from objcat.cloud import Cloud
from objcat.errors import InputError, check_positive
from objcat.geometry.plane import Plane, hull_measures
from objcat.segment.clusters import (
    edge_distance,
    euclidean_clusters,
    inside_fraction,
    occluded_foot,
    points_in_polygon,
)
from objcat.segment.filters import box_filter_mask
from objcat.segment.params import KINECT_PARAMS, SegmentationParams
from objcat.segment.patches import PatchGrouper, join_occluded
from objcat.segment.support import (
    RobotGeometry,
    detect_support,
    hull_survivors,
    inlier_tolerance,
    ransac_plane,
    support_plane,
)
from objcat.threads import numba_threads


@dataclass(frozen=True)
class OrientedBox:
    """A box in the sensor frame: centre, rows of ``axes`` are its unit directions
    (length, width, up) and ``size`` the full extents along them (metres)."""

    center: np.ndarray
    axes: np.ndarray
    size: np.ndarray

    def corners(self) -> np.ndarray:
        """The 8 corners (8, 3)."""
        signs = np.array([[x, y, z] for z in (-1, 1) for y in (-1, 1) for x in (-1, 1)], float)
        return self.center + (signs * (self.size / 2)) @ self.axes

    def to_dict(self) -> dict:
        corners = self.corners()
        return {"center": self.center.tolist(), "axes": self.axes.tolist(),
                "size": self.size.tolist(), "min": corners.min(axis=0).tolist(),
                "max": corners.max(axis=0).tolist()}


def support_box(points: np.ndarray, plane: Plane) -> OrientedBox:
    """The smallest-footprint box standing on ``plane`` that holds the (N, 3) points.

    The footprint is the minimum-area rectangle of the points' projection (one side lies
    on a convex-hull edge); the box reaches from the plane up to the highest point, so an
    object whose foot is hidden still gets its full height.
    """
    return _support_box(points, plane, points @ plane.normal + plane.offset)[0]


def _support_box(points: np.ndarray, plane: Plane, heights: np.ndarray
                 ) -> tuple[OrientedBox, np.ndarray]:
    """:func:`support_box` given the points' heights over the plane; also returns the
    footprint (the 2D hull of the points in the plane's coordinates)."""
    up = plane.normal
    flat = (points - plane.centroid) @ plane.basis.T
    hull, _, _, _ = hull_measures(hull_survivors(flat))
    top = float(heights.max())
    if len(hull) < 3:
        edges = np.array([[1.0, 0.0]])
    else:
        edges = np.roll(hull, -1, axis=0) - hull
        edges = edges[np.linalg.norm(edges, axis=1) > 0]
        edges /= np.linalg.norm(edges, axis=1, keepdims=True)
    pts = hull if len(hull) else flat
    along = pts @ edges.T  # (K, E)
    across = pts @ np.stack([-edges[:, 1], edges[:, 0]], axis=1).T
    areas = np.ptp(along, axis=0) * np.ptp(across, axis=0)
    best = int(np.argmin(areas))
    e = edges[best]
    sides = np.stack([e, [-e[1], e[0]]])
    lo = np.array([along[:, best].min(), across[:, best].min()])
    hi = np.array([along[:, best].max(), across[:, best].max()])
    if hi[0] - lo[0] < hi[1] - lo[1]:  # length first
        sides, lo, hi = sides[::-1], lo[::-1], hi[::-1]
    in_plane = sides @ plane.basis  # (2, 3) directions in the sensor frame
    foot = plane.centroid + ((lo + hi) / 2) @ plane.basis - up * (plane.centroid @ up
                                                                   + plane.offset)
    center = foot + up * top / 2
    return OrientedBox(center=center, axes=np.vstack([in_plane, up]),
                       size=np.array([hi[0] - lo[0], hi[1] - lo[1], top])), hull


@dataclass(frozen=True)
class Candidate:
    """Points of one object candidate.

    indices:  flat row-major indices into the organized cloud (point indices otherwise).
    support:  id of the support plane it stands on.
    box:      its :class:`OrientedBox` on that plane.
    inside:   fraction of its points over the plane's convex hull (region prior).
    gap:      height of its lowest point above the plane (supported filter).
    hidden_foot: fraction of its bottom edge hidden behind nearer points (organized
              clouds; 0 otherwise): an occluded object may float and still stand.
    hull_gap: distance of its projected centroid from the plane's hull (0 inside).
    cluster_gap: height above the plane of the lowest point of the Euclidean cluster it
              was split from (patches segmenter; None when not split): a box standing
              on another box touches its support through the one below.
    cut_off:  fraction of its image columns whose lowest pixel lies on the image's
              bottom rows (organized clouds): its foot is out of view.
    """

    indices: np.ndarray
    support: str
    box: OrientedBox
    inside: float
    gap: float
    hidden_foot: float = 0.0
    hull_gap: float = 0.0
    cluster_gap: float | None = None
    cut_off: float = 0.0


@dataclass(frozen=True)
class Extraction:
    """What the extractor found in one frame, with the clusters it dropped and why."""

    supports: list[Plane]
    candidates: list[Candidate]
    rejected: list[tuple[Candidate, str]] = field(default_factory=list)
    timings_ms: dict[str, float] = field(default_factory=dict)


SEGMENTERS = ("clusters", "patches")
FLOATING = "not touching its support plane"


class CandidateExtractor:
    """Support planes and the object candidates on them.

    tolerance:        Euclidean clustering distance (metres; the paper's 5 cm kernel).
    min_height:       points closer than this to a support plane belong to it.
    max_height:       points higher than this above a support plane are ignored.
    max_range:        points farther from the sensor than this are not clustered (they
                      still count for support planes): beyond a depth camera's reliable
                      range (about 4 m for a Kinect) surfaces break into noisy fragments.
    min_points:       smallest cluster kept as a candidate.
    min_inside:       region prior: least fraction of a cluster over the plane's hull.
    hull_margin:      region prior: a point counts as over the hull only this far inside
                      its boundary (metres; keeps out walls that stand on the edge).
    max_gap:          supported filter: highest a cluster's lowest point may float.
    min_hidden_foot:  supported filter, organized clouds: a cluster that floats higher is
                      still kept when at least this fraction of its bottom edge is hidden
                      behind nearer points (an occluded object); None: the paper's filter.
    max_extent:       clusters longer than this (walls, furniture) are not candidates.
    rehome_reach:     a cluster touching a support plane's level stands on it when its
                      centroid is within this of the plane's (visible) hull (metres).
    plane_threshold:  RANSAC inlier distance of support planes.
    depth_noise:      the inlier distance (and ``min_height``) grow to ``depth_noise * z^2``
                      where a depth camera's noise exceeds them (Kinect: ~0.003).
    iterations:       RANSAC hypotheses per plane.
    max_angle:        without a robot: largest angle of the main support's normal from
                      the camera's up (-y) direction (degrees).
    parallel_angle:   second pass: largest angle of a further support plane's normal from
                      its parent's (degrees).
    min_support_area: second pass: smallest hull area of a further support plane (m^2).
    passes:           how many levels of support planes (1 = no second pass).
    filter_reach, filter_neighbours: the box outlier filter (None reach = no filter).
    segmenter:        ``clusters``: the paper's Euclidean clusters are the objects;
                      ``patches``: each cluster is split further into groups of convexly
                      joined surface patches (:mod:`objcat.segment.patches`; organized
                      clouds only, an unorganized cloud keeps its clusters).
    grouper:          the :class:`PatchGrouper` (default parameters when None).
    join_margin, join_fraction: reassembly: a part below a floating part (or under a
                      table's top) joins it when this fraction of its points projects
                      into the upper part's footprint widened by the margin (metres).
    join_slack:       reassembly: how far the lower part may reach above the upper's
                      bottom (metres).
    leg_width:        reassembly: under a table's top only parts at most this wide
                      (their box's second side) join: legs, not objects under it.
    join_size:        reassembly: a part kept for its hidden foot takes part too (as a
                      floating one) when its footprint is at least this long (metres):
                      furniture, not a tabletop object behind another.
    host_span:        second pass: a part on a nested support reaching across this
                      fraction of it (along the part's longest direction) belongs to the
                      host (an armchair's back cushion on its seat), not on it.
    border_rows, out_of_view_reach: organized clouds: a part whose bottom edge lies
                      mostly (``min_hidden_foot``) on the image's last ``border_rows``
                      rows has its foot out of view: it counts as supported, and as over
                      the support when within ``out_of_view_reach`` of its hull (the
                      floor right in front of the camera is out of view too).
    wall_depth, wall_height: a part at most ``wall_depth`` deep and at least
                      ``wall_height`` high is a piece of wall, not an object (metres).
    min_support_height: second pass: a further support plane lies at least this high
                      above its parent (a pedestal's foot plate is part of the table).
    raised_window, raised_height: second pass, organized clouds: points of a nested
                      support's band whose mean height over a window of this many pixels
                      (a side) exceeds ``raised_height + depth_noise / 8 * z^2`` belong
                      to an object on it (a plate); window 1: off.

    segmentation:     plane segmentation parameters of the patches (Kinect preset).
    seed:             RANSAC seed.
    """

    def __init__(self, tolerance: float = 0.05, min_height: float = 0.01,
                 max_height: float = 2.0, max_range: float = 4.0, min_points: int = 200,
                 min_inside: float = 0.5, hull_margin: float = 0.01,
                 max_gap: float = 0.05, min_hidden_foot: float | None = 0.5,
                 max_extent: float = 2.0, rehome_reach: float = 0.15,
                 plane_threshold: float = 0.01, depth_noise: float = 0.003,
                 iterations: int = 300, max_angle: float = 60.0,
                 parallel_angle: float = 10.0, min_support_area: float = 0.1,
                 passes: int = 2, filter_reach: float | None = 2.0,
                 filter_neighbours: int = 4, segmenter: str = "patches",
                 grouper: PatchGrouper | None = None,
                 segmentation: SegmentationParams | None = None, join_margin: float = 0.08,
                 join_fraction: float = 0.6, join_slack: float = 0.02,
                 leg_width: float = 0.12, min_support_height: float = 0.1,
                 raised_window: int = 7, raised_height: float = 0.0025,
                 join_size: float = 0.4, wall_depth: float = 0.1, wall_height: float = 1.2,
                 host_span: float = 0.8, border_rows: int = 3,
                 out_of_view_reach: float = 0.5, seed: int = 0):
        if segmenter not in SEGMENTERS:
            raise InputError("segmenter", f"must be one of {', '.join(SEGMENTERS)}, "
                                          f"got {segmenter!r}")
        for name in ("tolerance", "min_height", "max_height", "max_range", "max_gap",
                     "max_extent", "plane_threshold", "iterations", "max_angle",
                     "parallel_angle", "min_support_area", "passes"):
            check_positive(name, locals()[name])
        self.tolerance = tolerance
        self.min_height = min_height
        self.max_height = max_height
        self.max_range = max_range
        self.min_points = min_points
        self.min_inside = min_inside
        self.hull_margin = hull_margin
        self.max_gap = max_gap
        self.min_hidden_foot = min_hidden_foot
        self.max_extent = max_extent
        self.rehome_reach = rehome_reach
        self.plane_threshold = plane_threshold
        self.depth_noise = depth_noise
        self.iterations = iterations
        self.max_angle = max_angle
        self.parallel_angle = parallel_angle
        self.min_support_area = min_support_area
        self.passes = passes
        self.filter_reach = filter_reach
        self.filter_neighbours = filter_neighbours
        self.segmenter = segmenter
        self.grouper = grouper
        self.segmentation = segmentation
        self.join_margin = join_margin
        self.join_fraction = join_fraction
        self.join_slack = join_slack
        self.leg_width = leg_width
        self.min_support_height = min_support_height
        self.raised_window = raised_window
        self.join_size = join_size
        self.wall_depth = wall_depth
        self.wall_height = wall_height
        self.host_span = host_span
        self.border_rows = border_rows
        self.out_of_view_reach = out_of_view_reach
        self.raised_height = raised_height
        self.seed = seed

    # ------------------------------------------------------------------ public
    def extract(self, cloud: Cloud, robot: RobotGeometry | None = None,
                scene: int | str = 0) -> Extraction:
        """Support planes and candidates of one frame (indices into ``cloud``).

        BLAS is held to one thread: every product here is thin (N x 3 by 3 x k), where
        threads only add start-up and, on a busy machine, contention (40x slower). So is
        Numba: the patches' normals of a crop take 4 ms on one thread and 12-40 ms of
        CPU on two under load (helper threads spinning for a core).
        """
        with threadpool_limits(1, user_api="blas"), numba_threads(1):
            return self._extract(cloud, robot, scene)

    def _extract(self, cloud: Cloud, robot: RobotGeometry | None,
                 scene: int | str) -> Extraction:
        timings: dict[str, float] = {}
        clock = time.perf_counter()
        if self.filter_reach is None:
            keep = cloud.valid
        else:
            keep = box_filter_mask(cloud, self.filter_reach, self.filter_neighbours)
        index = np.flatnonzero(keep.reshape(-1))
        grid = cloud.points if cloud.is_organized else None
        points = cloud.flat()[index].astype(np.float64)
        if len(points) < self.min_points:
            ahead = float(np.mean(cloud.flat()[cloud.valid.reshape(-1)][:, 2] > 0)
                          ) if cloud.n_valid else 1.0
            if ahead < 0.5:
                raise InputError("cloud", "most points have z <= 0: not in the sensor's "
                                          "optical frame (x right, y down, z forward)")
            raise InputError("cloud", f"only {len(points)} valid points after filtering")
        timings["filter"] = _lap(clock)

        clock = time.perf_counter()
        fit = detect_support(points, robot, threshold=self.plane_threshold,
                             iterations=self.iterations, max_angle=self.max_angle,
                             depth_noise=self.depth_noise, seed=self.seed)
        timings["support"] = _lap(clock)
        supports: list[Plane] = []
        candidates: list[Candidate] = []
        rejected: list[tuple[Candidate, str]] = []
        if fit is None:
            return Extraction(supports, candidates, rejected, timings)
        clock = time.perf_counter()
        main = support_plane(points[fit.inliers], index[fit.inliers], 0, scene)
        supports.append(main)
        timings["support"] += _lap(clock)

        near = np.flatnonzero(np.einsum("ij,ij->i", points, points) < self.max_range**2)
        timings["cluster"] = timings["filters"] = timings["second_pass"] = 0.0
        clock = time.perf_counter()
        work = [(main, self._clusters_above(points, near, main), 1)]
        timings["cluster"] += _lap(clock)
        found: list[tuple[np.ndarray, Plane, np.ndarray | None]] = []  # (members, plane,
        #   the cluster it was split from); first the hosts of nested supports
        loose: list[tuple[np.ndarray, Plane]] = []  # clusters that may hold several objects
        host_tops: list[Plane] = []  # the nested support of each host, in found's order
        while work:
            plane, clusters, level = work.pop(0)
            clock = time.perf_counter()
            hosts: list[tuple[list[np.ndarray], Plane]] = []
            rest: list[np.ndarray] = []
            for members in clusters:
                nested = None
                if level < self.passes:
                    nested = self._nested_support(points, members, index, plane,
                                                  len(supports), scene)
                if nested is not None:
                    supports.append(nested)
                    host, objects = self._host_and_objects(
                        points, members, nested, index[members], cloud.shape
                        if cloud.is_organized else None)
                    hosts.append(([host], nested))
                    work.append((nested, objects, level + 1))
                else:
                    rest.append(members)
            for members in rest:
                under = next((parts for parts, top in hosts
                              if self._under(points[members], top)), None)
                if under is not None:
                    under.append(members)  # a table's leg, seen apart from its top
                else:
                    loose.append((members, plane))
            found += [(np.concatenate(parts), plane, None) for parts, _ in hosts]
            host_tops += [top for _, top in hosts]
            timings["second_pass"] += _lap(clock)
        clock = time.perf_counter()
        if self.segmenter == "patches" and grid is not None and loose:
            found += self._split_by_patches(cloud, index, loose)
        else:
            found += [(members, plane, None) for members, plane in loose]
        timings["patches"] = _lap(clock)
        clock = time.perf_counter()
        parts = [_Part(members, plane, whole, host_tops[k:k + 1])
                 for k, (members, plane, whole) in enumerate(found)]
        for part in parts:
            self._judge(part, points, index, grid, supports)
        parts = self._reassemble(parts, points, index, grid, supports)
        for part in parts:
            if part.reason is None:
                candidates.append(part.cand)
            else:
                rejected.append((part.cand, part.reason))
        timings["filters"] = _lap(clock)
        return Extraction(supports, candidates, rejected, timings)

    # ----------------------------------------------------------------- helpers
    def _judge(self, part: _Part, points: np.ndarray, index: np.ndarray,
               grid: np.ndarray | None, supports: list[Plane]) -> None:
        """Fill in a part's support, candidate and rejection reason."""
        pts = points[part.members]
        support = self._lowest_support(pts, part.found_on, supports, part.tops)
        cand, part.hull = self._candidate_and_footprint(pts, index[part.members], support,
                                                        grid)
        if part.whole is not None and len(part.whole) > len(part.members):
            cand = replace(cand, cluster_gap=float(
                (points[part.whole] @ support.normal + support.offset).min()))
        part.support, part.cand = support, cand
        part.reason = self._rejection(cand)
        if part.reason == FLOATING and part.stands_on is not None:
            part.reason = None

    def _reassemble(self, parts: list[_Part], points: np.ndarray, index: np.ndarray,
                    grid: np.ndarray | None, supports: list[Plane]) -> list[_Part]:
        """Join the pieces of one object that clustering cut apart vertically, and let a
        floating object stand on the thing below it.

        A part that floats (not touching its support, no hidden foot) is either the upper
        piece of an object whose middle is hidden or too thin to see (a chair's backrest
        above the table that hides its seat, its legs below; an office chair's seat over
        its base, the gas lift a few pixels wide; a pedestal table's top over its
        column), or an object standing on something whose top was not seen as a support
        (a box on a table seen edge-on). A piece wholly below it joins it when the
        piece's footprint lies mostly inside its own (widened by ``join_margin``: legs,
        a column, a base), or when its own footprint lies mostly over the piece's and
        the piece's top stays more than ``max_gap`` under its bottom (a backrest over
        the legs). When the piece's top reaches its bottom instead, it stands on the
        piece (a box on a table). A host (a table with its top) or any kept part at
        least ``join_size`` long takes the thin parts under its footprint: legs the
        top's edge cut off.
        """
        order = sorted(range(len(parts)), key=lambda k: -len(parts[k].members))
        gone: set[int] = set()
        samples = [points[p.members][:: max(1, len(p.members) // 300)] for p in parts]
        hulls: dict[tuple[int, str, int], np.ndarray] = {}

        def footprint(k: int, plane: Plane) -> np.ndarray:
            if parts[k].support is plane and parts[k].hull is not None:
                return parts[k].hull  # the box's footprint, found by _judge
            key = (k, plane.id, len(parts[k].members))
            if key not in hulls:
                hulls[key] = _footprint(points[parts[k].members], plane)
            return hulls[key]

        for u in order:
            upper = parts[u]
            floating = upper.reason == FLOATING or self._lifted(upper)
            big = upper.reason is None and upper.cand.box.size[0] >= self.join_size
            if u in gone or not (floating or upper.tops or big):
                continue
            plane = upper.support
            sample_u = samples[u]
            hull = footprint(u, plane)
            if len(hull) < 3:
                continue
            reach = 2 * self.join_margin  # prefilter: footprints this far apart never join
            lo, hi = hull.min(axis=0) - reach, hull.max(axis=0) + reach
            bottom = float(upper.cand.gap)
            if floating:
                level = bottom
            elif upper.tops:
                level = max(float(t.centroid @ plane.normal + plane.offset)
                            for t in upper.tops)
            else:
                level = float(upper.cand.box.size[2])
            joined, stands = [], False
            for j in order:
                lower = parts[j]
                if j == u or j in gone or (lower.tops and not floating):
                    continue
                sample = samples[j]
                top = float((sample @ plane.normal + plane.offset).max())
                if top > level + self.join_slack:
                    continue
                flat = (sample - plane.centroid) @ plane.basis.T
                if (flat.max(axis=0) < lo).any() or (flat.min(axis=0) > hi).any():
                    continue  # footprints apart
                if not floating:
                    if (lower.cand.box.size[1] <= self.leg_width
                            and _within(sample, plane, hull, self.join_margin)
                            >= self.join_fraction):
                        joined.append(j)
                    continue
                if _within(sample, plane, hull, self.join_margin) >= self.join_fraction:
                    joined.append(j)
                    continue
                hull_l = footprint(j, plane)
                if len(hull_l) < 3 or _within(sample_u, plane, hull_l, self.join_margin
                                              ) < self.join_fraction:
                    continue
                if top >= bottom - self.max_gap:
                    stands = True
                else:
                    joined.append(j)
            if joined:
                gone.update(joined)
                group = [upper] + [parts[j] for j in joined]
                upper.members = np.sort(np.concatenate([p.members for p in group]))
                wholes = [p.whole for p in group if p.whole is not None]
                upper.whole = (np.unique(np.concatenate(wholes + [upper.members]))
                               if wholes else None)
                upper.tops = [t for p in group for t in p.tops]
                self._judge(upper, points, index, grid, supports)
                samples[u] = points[upper.members][:: max(1, len(upper.members) // 300)]
            if stands and upper.reason == FLOATING:
                upper.stands_on = True
                upper.reason = None
        return [p for k, p in enumerate(parts) if k not in gone]

    def _lifted(self, part: _Part) -> bool:
        """Whether a kept part of furniture size floats above its support (kept for its
        hidden foot: a chair's backrest behind the seat that hides its foot)."""
        cand = part.cand
        gap = cand.gap if cand.cluster_gap is None else min(cand.gap, cand.cluster_gap)
        return (part.reason is None and gap > self.max_gap
                and cand.box.size[0] >= self.join_size)

    def _clusters_above(self, points: np.ndarray, subset: np.ndarray,
                        plane: Plane) -> list[np.ndarray]:
        """Clusters (as indices into ``points``) of the subset's points above the plane."""
        above = _above(points, subset, plane.normal, float(plane.offset), self.min_height,
                       self.depth_noise, self.max_height)
        labels = euclidean_clusters(points[above], self.tolerance, self.min_points)
        count = int(labels.max(initial=-1)) + 1
        order, starts = _group_by_label(labels, count)
        return [above[order[starts[k]:starts[k + 1]]] for k in range(count)]

    def _host_and_objects(self, points: np.ndarray, members: np.ndarray, nested: Plane,
                          pixels: np.ndarray | None = None,
                          shape: tuple[int, int] | None = None
                          ) -> tuple[np.ndarray, list[np.ndarray]]:
        """Split a cluster holding a nested support (a table, a chair seat) into its host
        and the objects standing on that support.

        Without the support plane's own points the cluster falls apart: the objects on
        the top lie wholly above it, while every part of the host (legs, a chair's
        backrest, which joins the rear legs) reaches below its level. A part above the
        top that touches the parts below is the host's unless it stands mostly over
        the top (a can by the table's edge touches the edge face). The host keeps
        the plane, its parts and the small bits above it; it is a candidate of its own,
        standing on the parent support (the paper: candidates are not modified).

        Organized clouds: flat things on the top (a plate's well lies 5 mm above the
        table, inside its inlier band) are found by height, not by the band: where the
        mean height of the band's points in a small image window stands clearly above
        the plane (:func:`_raised`), those points are above it too.
        """
        pts = points[members]
        heights = pts @ nested.normal + nested.offset
        floor = inlier_tolerance(pts, self.min_height, self.depth_noise)
        raised = np.zeros(len(pts), dtype=bool)
        if shape is not None and self.raised_window > 1:
            raised = _raised(heights, floor, pts[:, 2], pixels, shape, self.raised_window,
                             self.raised_height, self.depth_noise / 8, self.min_points // 2)
        above = np.flatnonzero((heights > floor) | raised)
        below = np.flatnonzero(heights < -floor)
        objects = []
        is_host = np.ones(len(members), dtype=bool)
        # components above the top; one that reaches the host's parts below the top
        # (a backrest joining the rear legs) belongs to the host, unless it stands
        # mostly over the top (a can near the table's edge touches the edge face)
        labels = euclidean_clusters(pts[above], self.tolerance)
        joined = self._touches(pts[above], labels, pts[below])
        for k in range(int(labels.max(initial=-1)) + 1):
            part = above[labels == k]
            if len(part) < self.min_points:
                continue
            if joined[k] and inside_fraction(pts[part], nested.centroid, nested.basis,
                                             nested.hull, self.hull_margin) < self.min_inside:
                continue
            if _spans(pts[part], nested, self.host_span):
                continue  # an armchair's back cushion or armrest lying on its seat
            high = heights[part] < self.max_height
            objects.append(members[part[high]])
            is_host[part] = False
        return members[is_host], objects

    def _touches(self, upper: np.ndarray, labels: np.ndarray, lower: np.ndarray
                 ) -> np.ndarray:
        """Per label of ``upper``'s components: whether one of its points lies within
        the clustering tolerance of a point of ``lower``."""
        count = int(labels.max(initial=-1)) + 1
        out = np.zeros(count, dtype=bool)
        if count == 0 or len(lower) == 0:
            return out
        joint = euclidean_clusters(np.vstack([upper, lower]), self.tolerance)
        lower_groups = np.unique(joint[len(upper):])
        hit = np.isin(joint[:len(upper)], lower_groups)
        valid = labels >= 0
        np.logical_or.at(out, labels[valid], hit[valid])
        return out

    def _under(self, pts: np.ndarray, top: Plane) -> bool:
        """Whether a cluster lies wholly below a nested support and mostly under its
        hull: a table's leg, cut off from the top by the top's edge."""
        heights = pts @ top.normal + top.offset
        if heights.max() > inlier_tolerance(pts[:1], self.min_height, self.depth_noise)[0]:
            return False
        return inside_fraction(pts, top.centroid, top.basis, top.hull, 0.0) >= self.min_inside

    def _split_by_patches(self, cloud: Cloud, index: np.ndarray,
                          clusters: list[tuple[np.ndarray, Plane]]
                          ) -> list[tuple[np.ndarray, Plane, np.ndarray]]:
        """Each cluster split into its objects by patch grouping (organized clouds).

        Planes are segmented only in the clusters' image bounding box (with a margin
        wider than the normals' stencil): objects cover a small part of a frame.
        """
        from objcat.segment.region_growing import plane_labels

        h, w = cloud.shape
        pixels = np.concatenate([index[members] for members, _ in clusters])
        rows, cols = np.divmod(pixels, w)
        margin = 16
        r0, r1 = max(int(rows.min()) - margin, 0), min(int(rows.max()) + margin + 1, h)
        c0, c1 = max(int(cols.min()) - margin, 0), min(int(cols.max()) + margin + 1, w)
        grid = np.ascontiguousarray(cloud.points[r0:r1, c0:c1])
        cw = c1 - c0

        def local(flat: np.ndarray) -> np.ndarray:
            r, c = np.divmod(flat, w)
            return (r - r0) * cw + (c - c0)

        image = np.full(grid.shape[0] * cw, -1, dtype=np.int64)
        for k, (members, _) in enumerate(clusters):
            image[local(index[members])] = k
        planes = plane_labels(Cloud(points=grid), self.segmentation or KINECT_PARAMS)
        grouper = self.grouper or PatchGrouper()
        groups = grouper.split(grid, planes, image.reshape(grid.shape[:2])).reshape(-1)
        parts = []
        for members, plane in clusters:
            ids = groups[local(index[members])]
            order = np.argsort(ids, kind="stable")
            cuts = np.flatnonzero(np.diff(ids[order])) + 1
            for part in np.split(members[order], cuts):
                if len(part) >= self.min_points:
                    parts.append((np.sort(part), plane, members))
        out = []
        for group in join_occluded(grid, planes, [local(index[p[0]]) for p in parts]):
            if len(group) == 1:
                out.append(parts[group[0]])
                continue
            members = np.sort(np.concatenate([parts[k][0] for k in group]))
            whole = np.unique(np.concatenate([parts[k][2] for k in group]))
            out.append((members, parts[group[0]][1], whole))
        return out

    def _nested_support(self, points: np.ndarray, members: np.ndarray, index: np.ndarray,
                        parent: Plane, number: int, scene: int | str) -> Plane | None:
        """A large plane parallel to ``parent`` inside a cluster (a table top), or None."""
        pts = points[members]
        flat = pts @ parent.basis.T
        if len(pts) < 3 * self.min_points or np.prod(np.ptp(flat, axis=0)) < self.min_support_area:
            return None  # too few points, or a footprint too small to hold such a plane
        fit = ransac_plane(pts, threshold=self.plane_threshold, iterations=self.iterations,
                           prior=parent.normal, max_angle=self.parallel_angle,
                           depth_noise=self.depth_noise, seed=self.seed + number)
        if fit is None or fit.inliers.sum() < 2 * self.min_points:
            return None
        plane = support_plane(pts[fit.inliers], index[members[fit.inliers]], number, scene)
        if plane.normal @ parent.normal < np.cos(np.radians(self.parallel_angle)):
            return None  # the refit followed a wall the hypothesis cut through
        if plane.centroid @ parent.normal + parent.offset < self.min_support_height:
            return None  # a pedestal's foot or a chair's base plate, not a table

        return plane if plane.area >= self.min_support_area else None

    def _lowest_support(self, pts: np.ndarray, found_on: Plane,
                        supports: list[Plane], own: list[Plane] | None = None) -> Plane:
        """The support a cluster stands on: of the planes it lies above, the nearest below
        it that it is over (region prior) or that it touches next to its visible part.

        A cluster cut off from the table it stands on (its foot hidden behind a chair) is
        found in the floor's pass, yet stands on the table; and the table's visible part
        may be too small for its hull to reach under the object.
        """
        if len(supports) == 1:
            return found_on
        best, best_gap = found_on, np.inf
        for plane in supports:
            if own and any(plane is t for t in own):
                continue  # a table does not stand on its own top (or foot)
            heights = pts @ plane.normal + plane.offset
            gap = float(heights.min())
            if gap < -2 * self.plane_threshold or gap >= best_gap:
                continue
            inside = inside_fraction(pts, plane.centroid, plane.basis, plane.hull,
                                     self.hull_margin)
            if inside >= self.min_inside or (gap <= self.max_gap and _hull_gap(
                    pts, plane, self.max_gap, heights) <= self.rehome_reach):
                best, best_gap = plane, gap  # as _over, the hull gap only when needed
        return best

    def _candidate(self, pts: np.ndarray, flat_indices: np.ndarray, plane: Plane,
                   grid: np.ndarray | None) -> Candidate:
        """The candidate of a cluster on ``plane``; ``grid``: the organized cloud's points
        (for the hidden-foot test), None for unorganized clouds."""
        return self._candidate_and_footprint(pts, flat_indices, plane, grid)[0]

    def _candidate_and_footprint(self, pts: np.ndarray, flat_indices: np.ndarray,
                                 plane: Plane, grid: np.ndarray | None
                                 ) -> tuple[Candidate, np.ndarray]:
        """:meth:`_candidate` and the footprint of its box (the 2D hull in ``plane``)."""
        heights = pts @ plane.normal + plane.offset
        gap = float(heights.min())
        hidden = 0.0
        if gap > self.max_gap and grid is not None and self.min_hidden_foot is not None:
            hidden = occluded_foot(grid, flat_indices)
        box, hull = _support_box(pts, plane, heights)
        cut = 0.0
        if grid is not None:
            cut = _cut_off(flat_indices, grid.shape[0], grid.shape[1], self.border_rows)
        return Candidate(
            indices=np.sort(flat_indices), support=plane.id, box=box,
            inside=inside_fraction(pts, plane.centroid, plane.basis, plane.hull,
                                   self.hull_margin),
            gap=gap, hidden_foot=hidden,
            hull_gap=_hull_gap(pts, plane, self.max_gap, heights), cut_off=cut,
        ), hull

    def _over(self, inside: float, gap: float, hull_gap: float) -> bool:
        """Region prior: over the plane's hull, or touching the plane's level right next
        to its visible part (a support is often seen only in part)."""
        return inside >= self.min_inside or (gap <= self.max_gap
                                             and hull_gap <= self.rehome_reach)

    def _rejection(self, cand: Candidate) -> str | None:
        """Why a cluster is not a candidate (None: it is one)."""
        out_of_view = (self.min_hidden_foot is not None
                       and cand.cut_off >= self.min_hidden_foot)
        if not (self._over(cand.inside, cand.gap, cand.hull_gap)
                or (out_of_view and cand.hull_gap <= self.out_of_view_reach)):
            return "outside the support plane's hull"
        gap = cand.gap if cand.cluster_gap is None else min(cand.gap, cand.cluster_gap)
        if gap > self.max_gap and not out_of_view and (
                self.min_hidden_foot is None or cand.hidden_foot < self.min_hidden_foot):
            return FLOATING
        if cand.box.size.max() > self.max_extent:
            return "larger than an object"
        if cand.box.size[1] <= self.wall_depth and cand.box.size[2] >= self.wall_height:
            return "a wall"
        return None


def _spans(pts: np.ndarray, plane: Plane, fraction: float) -> bool:
    """Whether (N, 3) points on a support plane reach across at least ``fraction`` of
    the plane's hull along their own longest direction in the plane: part of the
    furniture whose top it is (a back cushion spans its seat), not a thing on it."""
    flat = (pts[:: max(1, len(pts) // 500)] - plane.centroid) @ plane.basis.T
    if len(flat) < 3 or len(plane.hull) < 3:
        return False
    centred = flat - flat.mean(axis=0)
    _, vectors = np.linalg.eigh(centred.T @ centred)
    axis = vectors[:, -1]
    own = np.ptp(flat @ axis)
    return bool(own >= fraction * np.ptp(plane.hull @ axis))


@njit(cache=True)
def _above(points: np.ndarray, subset: np.ndarray, normal: np.ndarray, offset: float,
           min_height: float, depth_noise: float, max_height: float) -> np.ndarray:
    """The ``subset`` rows of (N, 3) ``points`` above a plane's inlier band
    (:func:`inlier_tolerance`) and below ``max_height``: one pass instead of numpy's
    three gathers of the frame's points."""
    out = np.empty(len(subset), dtype=np.int64)
    k = 0
    for i in subset:
        h = (points[i, 0] * normal[0] + points[i, 1] * normal[1]
             + points[i, 2] * normal[2]) + offset
        band = min_height
        if depth_noise > 0:
            band = max(min_height, depth_noise * points[i, 2] ** 2)
        if h > band and h < max_height:
            out[k] = i
            k += 1
    return out[:k]


@njit(cache=True)
def _group_by_label(labels: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """(order, starts): the positions of label 0's points, then label 1's, ... (each in
    increasing position, as a stable argsort gives them) and where each label starts;
    label -1 is left out. A counting sort: labels are few."""
    starts = np.zeros(count + 1, dtype=np.int64)
    for lab in labels:
        if lab >= 0:
            starts[lab + 1] += 1
    for k in range(count):
        starts[k + 1] += starts[k]
    fill = starts[:-1].copy()
    order = np.empty(starts[count], dtype=np.int64)
    for i in range(len(labels)):
        lab = labels[i]
        if lab >= 0:
            order[fill[lab]] = i
            fill[lab] += 1
    return order, starts


def _cut_off(flat_indices: np.ndarray, h: int, w: int, rows: int) -> float:
    """Fraction of a part's image columns whose lowest pixel lies in the image's last
    ``rows`` rows: the part goes on below the picture (its foot out of view)."""
    r, c = np.divmod(np.asarray(flat_indices, dtype=np.int64), w)
    lowest = np.full(w, -1, dtype=np.int64)
    np.maximum.at(lowest, c, r)
    seen = lowest >= 0
    return float(np.mean(lowest[seen] >= h - rows)) if seen.any() else 0.0


def _hull_gap(pts: np.ndarray, plane: Plane, foot: float,
              heights: np.ndarray | None = None, sample: int = 200) -> float:
    """Distance in the plane from a cluster's foot (its points within ``foot`` of its
    lowest) to the plane's hull: 0 when part of the foot is over the hull.

    The foot, not the centroid: a table at the far end of the visible floor hides the
    floor under it, so its centroid lies well outside the floor's hull while its front
    legs stand inside it.
    """
    if heights is None:
        heights = pts @ plane.normal + plane.offset
    low = pts[heights <= heights.min() + foot]
    flat = (low[:: max(1, len(low) // sample)] - plane.centroid) @ plane.basis.T
    if len(plane.hull) < 3 or points_in_polygon(flat, plane.hull).any():
        return 0.0
    return float(edge_distance(flat, plane.hull).min())


def _within(pts: np.ndarray, plane: Plane, hull: np.ndarray, margin: float) -> float:
    """Fraction of (N, 3) points whose projection into ``plane`` lies inside the 2D
    ``hull`` or within ``margin`` of it."""
    flat = (pts - plane.centroid) @ plane.basis.T
    inside = points_in_polygon(flat, hull)
    if (~inside).any():
        inside[~inside] = edge_distance(flat[~inside], hull) <= margin
    return float(inside.mean())


def _raised(heights: np.ndarray, band: np.ndarray, depth: np.ndarray, pixels: np.ndarray,
            shape: tuple[int, int], window: int, base: float, noise: float,
            min_pixels: int) -> np.ndarray:
    """Which points of a support's band (``|heights| <= band``) lie in a raised flat
    region: the mean height of the band's points in a ``window`` x ``window`` image
    window exceeds ``base + noise * depth^2``, in a connected region of at least
    ``min_pixels`` such points.

    A plate's well lies 5 mm above the table; the Kinect's noise there (1-2.5 m) is
    2-6 mm per pixel, so no single pixel tells, while the mean over 49 of them is 7x
    steadier. Only band points enter the mean, so the walls of a mug standing on the
    table do not raise the table around it.
    """
    out = np.zeros(len(heights), dtype=bool)
    flat_band = np.abs(heights) <= band
    if not flat_band.any():
        return out
    rows, cols = np.divmod(pixels, shape[1])
    r0, c0 = int(rows.min()), int(cols.min())
    h, w = int(rows.max()) - r0 + 1, int(cols.max()) - c0 + 1
    r, c = rows - r0, cols - c0
    value = np.zeros((h, w))
    count = np.zeros((h, w))
    value[r[flat_band], c[flat_band]] = heights[flat_band]
    count[r[flat_band], c[flat_band]] = 1.0
    mean = ndimage.uniform_filter(value, window, mode="constant") / np.maximum(
        ndimage.uniform_filter(count, window, mode="constant"), 1e-9)
    high = flat_band & (mean[r, c] > base + noise * depth**2)
    if not high.any():
        return out
    mask = np.zeros((h, w), dtype=bool)
    mask[r[high], c[high]] = True
    labels, n = ndimage.label(mask, structure=np.ones((3, 3)))
    sizes = np.bincount(labels.reshape(-1), minlength=n + 1)
    big = sizes >= min_pixels
    big[0] = False
    out[high] = big[labels[r[high], c[high]]]
    return out


def _footprint(pts: np.ndarray, plane: Plane) -> np.ndarray:
    """The 2D convex hull of (N, 3) points projected into ``plane``."""
    hull, _, _, _ = hull_measures(hull_survivors((pts - plane.centroid) @ plane.basis.T))
    return hull


@dataclass
class _Part:
    """One object in the making: its points (indices into the frame's filtered points),
    the support it was found on, the cluster it was split from, the nested support it
    hosts (a table's top), and once judged its support, candidate and rejection."""

    members: np.ndarray
    found_on: Plane
    whole: np.ndarray | None = None
    tops: list[Plane] = field(default_factory=list)
    support: Plane | None = None
    cand: Candidate | None = None
    reason: str | None = None
    stands_on: bool | None = None
    hull: np.ndarray | None = None  # the candidate's footprint on ``support``


def _lap(start: float) -> float:
    return (time.perf_counter() - start) * 1000.0
