"""The thresholds of plane segmentation, each a documented parameter with units.

Depth-dependent tolerances follow the structured-light noise model (Khoshelham & Elberink
2012; Nguyen, Izadi & Lovell 2012): axial noise grows with the square of the depth, so a
distance tolerance is ``base + per_m2 * z**2``. Dense stereo is smoother (a disparity
search over windows) but noisier in absolute terms at range; its preset widens the
distance tolerances and smooths normals over larger windows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from objcat.errors import InputError


@dataclass(frozen=True)
class SegmentationParams:
    """Parameters of :func:`objcat.segment.segment_planes` (units in each name's doc).

    normal_scale_per_m: half-width of the organized normal stencil, pixels per metre of
        depth (depth-adaptive smoothing: 6 -> 6 px at 1 m).
    normal_min_px, normal_max_px: clamp of that half-width (pixels).
    normal_band: sample pairs on 2 * band + 1 rows/columns (0 = centre row only: faster,
        noisier).
    max_depth_change: largest depth step between neighbouring pixels, as a fraction of the
        depth per pixel (m/m/px); larger steps are discontinuities: no normal is taken and
        no region grows across them.
    knn: neighbours per point for unorganized clouds (normals and the growing graph).
    knn_max_gap: unorganized clouds: largest neighbour distance joined, as a fraction of
        the point's depth (m/m).
    angle_deg: largest angle between the normals of two neighbouring points that join one
        region (degrees; the paper's criterion).
    plane_angle_deg: largest angle between a point's normal and the growing region's fitted
        plane normal (degrees): stops slow drift along gently curved surfaces.
    distance_base_m, distance_per_m2: largest distance of a point from the growing
        region's fitted plane, ``base + per_m2 * z**2`` metres at depth z metres.
    max_seed_curvature: regions start only at points with surface variation below this
        (dimensionless, 0 = flat, 1/3 = isotropic).
    min_region_size: regions with fewer points are dropped (points).
    absorb_px: after growing, unassigned points up to this many neighbour steps from a
        region that pass its depth, distance and (where they have a normal) plane-angle
        tests join it (steps; recovers the rims where normals straddle an edge).
    absorb_distance: the distance tolerance for absorbed points as a fraction of the
        growing tolerance (dimensionless): rim normals are unreliable, so distance must be
        tighter there.
    eight_connected: organized clouds: grow over the 8-neighbourhood instead of 4.
    merge_angle_deg: after growing, regions whose normals agree within this angle
        (degrees), whose centroids lie on each other's plane and whose bounding boxes
        nearly touch become one plane (:mod:`objcat.segment.merge`); 0 = no merging.
    merge_distance: centroid-to-plane tolerance of merging as a fraction of the growing
        distance tolerance at the centroid's depth (dimensionless).
    merge_gap_m: largest gap between the bounding boxes of merged regions on every axis
        (metres).
    """

    normal_scale_per_m: float = 6.0
    normal_min_px: int = 2
    normal_max_px: int = 12
    normal_band: int = 1
    max_depth_change: float = 0.02
    knn: int = 16
    knn_max_gap: float = 0.03
    angle_deg: float = 8.0
    plane_angle_deg: float = 20.0
    distance_base_m: float = 0.005
    distance_per_m2: float = 0.006
    max_seed_curvature: float = 0.05
    min_region_size: int = 150
    absorb_px: int = 8
    absorb_distance: float = 0.5
    eight_connected: bool = False
    merge_angle_deg: float = 0.0
    merge_distance: float = 0.5
    merge_gap_m: float = 0.1

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "eight_connected":
                if not isinstance(value, bool):
                    raise InputError(f.name, f"must be true or false, got {value!r}")
                continue
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(f.name, f"must be a number, got {value!r}")
            if not math.isfinite(value):
                raise InputError(f.name, f"must be finite, got {value!r}")
            if f.type == "int" and int(value) != value:
                raise InputError(f.name, f"must be a whole number, got {value!r}")
            zero_ok = f.name in ("absorb_px", "distance_base_m", "normal_band",
                                 "merge_angle_deg", "merge_gap_m")
            if value < 0 or (value == 0 and not zero_ok):
                raise InputError(f.name, f"must be {'>= 0' if zero_ok else '> 0'}, "
                                 f"got {value!r}")
        if self.normal_max_px < self.normal_min_px:
            raise InputError("normal_max_px", f"must be >= normal_min_px "
                             f"({self.normal_min_px}), got {self.normal_max_px}")
        for name in ("angle_deg", "plane_angle_deg", "merge_angle_deg"):
            if getattr(self, name) >= 90:
                raise InputError(name, f"must be < 90 degrees, got {getattr(self, name)}")
        if self.knn < 3:
            raise InputError("knn", f"must be >= 3, got {self.knn}")
        if self.max_seed_curvature > 1:
            raise InputError("max_seed_curvature", f"must be <= 1, got "
                             f"{self.max_seed_curvature}")

    def distance_tolerance(self, depth: float) -> float:
        """Largest point-to-plane distance (m) accepted at ``depth`` metres."""
        return self.distance_base_m + self.distance_per_m2 * depth * depth


KINECT_PARAMS = SegmentationParams()
"""Kinect / Xtion-class structured light at 0.5-3 m (640 x 480)."""

KINECT_FAR_PARAMS = SegmentationParams(angle_deg=15.0, plane_angle_deg=40.0,
                                       merge_angle_deg=10.0)
"""Kinect at rescue-arena distances (objects 1-4 m away). Beyond about 2 m the disparity
quantisation (3-5 cm depth steps) makes the plane a region refits from its first few
pixels point anywhere, so the 20 degree plane-angle test stops regions early; they stay
below ``min_region_size``, are dropped, and their points are lost for later regions
(on a simulated wall 3 m away 76 % of its pixels). With a 40 degree plane test and
15 degrees between neighbours, the share of visible arena object parts that become one
plane rises from 48 to 84 % for boxes and from 37 to 79 % for walls (30 simulated arena
scenes), while planes mixing two parts go from 2.4 to 5.4 %; the distance test still
keeps regions on their plane. Grazing-angle dropout breaks a low step's tread into a dozen
islands; merging coplanar neighbours (10 degrees) makes them one plane again (392 -> 327
planes on the same scenes, no more mixed planes, step parts found 58 -> 67 %)."""

STEREO_PARAMS = SegmentationParams(
    normal_scale_per_m=8.0, normal_min_px=3, normal_max_px=16, max_depth_change=0.03,
    angle_deg=10.0, plane_angle_deg=20.0, distance_base_m=0.008, distance_per_m2=0.010,
    max_seed_curvature=0.08, min_region_size=200, absorb_px=10,
)
"""Dense (textured-light) stereo: smoother but with larger absolute depth error."""
