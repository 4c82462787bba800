"""Per-plane attributes of the PLOCRL description, computed for all planes at once.

All measurements are in the sensor's optical frame (x right, y down, z forward):
``distributed_along`` names the axis of the plane's largest bounding-box extent, the
``ratio_*`` facts compare those extents (dx/dy, dy/dz, dx/dz), ``ch_ratio`` is the convex
hull's diameter over its minimum width (both measured in the plane), and the normal is
given as spherical angles theta (azimuth about z) and phi (inclination from +z).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from objcat.geometry.plane import Plane
from objcat.relational.binning import angle_bins, ratio_bins, signed_ratio
from objcat.relational.facts import Fact
from objcat.relational.params import DescriptionParams

AXES = ("axisX", "axisY", "axisZ")
PLANE_PREDICATES = ("plane", "distributed_along", "ratio_xy", "ratio_yz", "ratio_xz",
                    "ch_ratio", "normal_spherical_theta", "normal_spherical_phi", "size")


def spherical_angles(normals: np.ndarray, polar_cap_deg: float) -> tuple[np.ndarray, ...]:
    """(theta, phi) in degrees of unit normals (N, 3); theta 0 within the polar caps."""
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    theta = np.degrees(np.arctan2(n[:, 1], n[:, 0]))
    phi = np.degrees(np.arccos(np.clip(n[:, 2], -1.0, 1.0)))
    polar = (phi <= polar_cap_deg) | (phi >= 180.0 - polar_cap_deg)
    return np.where(polar, 0.0, theta), phi


def plane_measurements(planes: Sequence[Plane], params: DescriptionParams) -> dict:
    """The raw (unbinned) per-plane numbers behind the facts, one array entry per plane."""
    extent = np.array([p.extent for p in planes], dtype=np.float64).reshape(-1, 3)
    normals = np.array([p.normal for p in planes], dtype=np.float64).reshape(-1, 3)
    theta, phi = spherical_angles(normals, params.polar_cap_deg)
    eps = params.min_extent
    return {
        "axis": np.argmax(extent, axis=1),
        "ratio_xy": signed_ratio(extent[:, 0], extent[:, 1], eps),
        "ratio_yz": signed_ratio(extent[:, 1], extent[:, 2], eps),
        "ratio_xz": signed_ratio(extent[:, 0], extent[:, 2], eps),
        "ch_ratio": signed_ratio([p.hull_diameter for p in planes],
                                 [p.hull_width for p in planes], eps),
        "theta": theta, "phi": phi,
        "size": np.array([p.hull_diameter for p in planes], dtype=np.float64),
    }


def plane_facts(planes: Sequence[Plane], params: DescriptionParams) -> list[Fact]:
    """plane/1, distributed_along/2, ratio_*/2, ch_ratio/2, normal_spherical_*/2."""
    if not planes:
        return []
    m = plane_measurements(planes, params)
    ids = [p.id for p in planes]
    binned = {key: ratio_bins(m[key], params.ratio_centres, params.ratio_tolerance)
              for key in ("ratio_xy", "ratio_yz", "ratio_xz", "ch_ratio")}
    binned["normal_spherical_theta"] = angle_bins(m["theta"], params.theta_centres,
                                                  params.normal_tolerance, period=360.0)
    binned["normal_spherical_phi"] = angle_bins(m["phi"], params.phi_centres,
                                                params.normal_tolerance)
    binned["size"] = (ratio_bins(m["size"], params.size_centres, params.size_tolerance)
                      if params.size_centres else [None] * len(planes))
    facts = [Fact("plane", (pid,)) for pid in ids]
    facts += [Fact("distributed_along", (pid, AXES[a])) for pid, a in zip(ids, m["axis"],
                                                                          strict=True)]
    for pred in PLANE_PREDICATES[2:]:
        facts += [Fact(pred, (pid, b)) for pid, b in zip(ids, binned[pred], strict=True)
                  if b is not None]
    return facts
