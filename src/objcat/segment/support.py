"""Support planes (floor, tables, counters) by RANSAC with an orientation prior.

With a robot description the floor is almost known before the frame arrives: the two
wheel contact points lie on it, so each hypothesis needs only one sampled point (the
other two are the wheels), and the camera's height and tilt say which way is up. Without
one (a tabletop dataset such as mOSD) we constrain the hypotheses' normals to lie within a
generous angle of a prior "up" direction (the camera's -y axis, which a camera looking
down at a table tilts by a few tens of degrees) and keep the plane with most inliers.

Hypotheses are drawn and solved together (vectorised cross products) and all scored on
one fixed random sample of the points by a compiled loop; the winner is refined by PCA
on its inliers among all points.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit

from objcat.errors import InputError, check_positive
from objcat.geometry.plane import Plane, fit_plane, hull_measures, plane_basis, plane_id

CAMERA_UP = np.array([0.0, -1.0, 0.0])  # "up" of an untilted camera in the optical frame


@dataclass(frozen=True)
class RobotGeometry:
    """Where the floor is relative to a robot's camera.

    camera_height:  height of the optical centre above the floor (metres).
    tilt:           downward pitch of the optical axis (degrees; 0 = looking level).
    wheel_contacts: (2, 3) points where two wheels touch the floor, in the camera's optical
                    frame (x right, y down, z forward, metres).
    """

    camera_height: float
    tilt: float
    wheel_contacts: np.ndarray

    @property
    def up(self) -> np.ndarray:
        """World up in the camera frame: -y pitched by ``tilt`` about the x axis."""
        t = np.radians(self.tilt)
        return np.array([0.0, -np.cos(t), -np.sin(t)])

    def floor(self) -> tuple[np.ndarray, float]:
        """The expected floor plane (normal towards the camera, offset)."""
        return self.up, float(self.camera_height)

    @classmethod
    def from_pose(cls, pose: np.ndarray, wheel_base: float = 0.4,
                  wheel_offset: float = 0.0) -> RobotGeometry:
        """The robot of a sensor-to-world pose over a floor at world z = 0 (a simulated
        frame): wheels ``wheel_base`` apart, ``wheel_offset`` ahead of the camera."""
        pose = np.asarray(pose, dtype=float)
        rotation, position = pose[:3, :3], pose[:3, 3]
        forward = rotation[:, 2]
        ahead = np.array([forward[0], forward[1], 0.0])
        ahead = ahead / np.linalg.norm(ahead) if np.linalg.norm(ahead) > 1e-9 else np.eye(3)[0]
        side = np.array([-ahead[1], ahead[0], 0.0])
        foot = np.array([position[0], position[1], 0.0]) + wheel_offset * ahead
        wheels = np.stack([foot + side * wheel_base / 2, foot - side * wheel_base / 2])
        in_camera = (wheels - position) @ rotation  # R^T (p - t), row-wise
        tilt = float(np.degrees(np.arcsin(np.clip(-forward[2], -1.0, 1.0))))
        return cls(float(position[2]), tilt, in_camera)

    @classmethod
    def from_json_file(cls, path: str | Path) -> RobotGeometry:
        """Read ``{"camera_height": m, "tilt": deg, "wheel_contacts": [[x,y,z],[x,y,z]]}``."""
        try:
            data = json.loads(Path(path).read_text())
            wheels = np.asarray(data["wheel_contacts"], dtype=float)
            robot = cls(float(data["camera_height"]), float(data.get("tilt", 0.0)), wheels)
        except FileNotFoundError:
            raise InputError(path, "no such file") from None
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            raise InputError(path, f"not a robot description JSON file ({exc})") from None
        if wheels.shape != (2, 3) or not np.isfinite(wheels).all():
            raise InputError(path, f"wheel_contacts must be two [x, y, z] points, got {wheels}")
        if robot.camera_height <= 0:
            raise InputError(path, f"camera_height must be > 0, got {robot.camera_height}")
        if np.linalg.norm(wheels[0] - wheels[1]) < 1e-3:
            raise InputError(path, "the two wheel contact points coincide")
        return robot


@dataclass(frozen=True)
class PlaneFit:
    """A RANSAC result: unit normal towards the sensor, offset (n . p + d = 0), inlier mask."""

    normal: np.ndarray
    offset: float
    inliers: np.ndarray

    def height(self, points: np.ndarray) -> np.ndarray:
        """Signed distance of (N, 3) points from the plane, positive on the sensor's side."""
        return points @ self.normal + self.offset


def _orient(normals: np.ndarray, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flip (normal, offset) pairs so that the sensor at the origin is on the positive side."""
    sign = np.where(offsets < 0, -1.0, 1.0)
    return normals * sign[:, None], offsets * sign


def inlier_tolerance(points: np.ndarray, threshold: float, depth_noise: float) -> np.ndarray:
    """Per-point inlier distance: ``threshold``, widened to ``depth_noise * z^2`` where a
    depth camera's noise (which grows with the square of the depth) is larger."""
    if depth_noise <= 0:
        return np.full(len(points), threshold)
    return np.maximum(threshold, depth_noise * points[:, 2] ** 2)


def ransac_plane(points: np.ndarray, *, threshold: float = 0.01, iterations: int = 300,
                 prior: np.ndarray | None = CAMERA_UP, max_angle: float = 60.0,
                 fixed: np.ndarray | None = None, sample: int = 4000, refine: int = 2,
                 depth_noise: float = 0.0, seed: int = 0) -> PlaneFit | None:
    """The plane with most inliers among ``iterations`` hypotheses, or None.

    points:    (N, 3) finite points.
    threshold: inlier distance (metres); with ``depth_noise`` > 0 it grows as
               ``depth_noise * z^2`` beyond where that exceeds it (see inlier_tolerance).
    prior:     unit direction the plane normal (towards the sensor) must be within
               ``max_angle`` degrees of; None for no constraint.
    fixed:     (2, 3) points every hypothesis passes through (wheel contacts); then one
               point is sampled per hypothesis instead of three.
    sample:    points used to score hypotheses (a seeded random subset).
    refine:    rounds of PCA refitting on the inliers among ``5 * sample`` strided points.
    """
    check_positive("threshold", threshold)
    check_positive("iterations", iterations)
    points = np.asarray(points, dtype=np.float64)
    if len(points) < 3:
        return None
    rng = np.random.default_rng(seed)
    if fixed is None:
        picks = points[rng.integers(0, len(points), size=(iterations, 3))]
    else:
        one = points[rng.integers(0, len(points), size=iterations)]
        fixed = np.asarray(fixed, dtype=np.float64)
        picks = np.stack([np.broadcast_to(fixed[0], one.shape),
                          np.broadcast_to(fixed[1], one.shape), one], axis=1)
    normals = np.cross(picks[:, 1] - picks[:, 0], picks[:, 2] - picks[:, 0])
    length = np.linalg.norm(normals, axis=1)
    ok = length > 1e-9
    normals = normals[ok] / length[ok, None]
    offsets = -np.einsum("ij,ij->i", normals, picks[ok, 0])
    normals, offsets = _orient(normals, offsets)
    if prior is not None:
        ok = normals @ np.asarray(prior, dtype=float) >= np.cos(np.radians(max_angle))
        normals, offsets = normals[ok], offsets[ok]
    if len(normals) == 0:
        return None
    scored = points[rng.choice(len(points), size=min(sample, len(points)), replace=False)]
    best = int(np.argmax(_inlier_counts(scored, normals, offsets,
                                        inlier_tolerance(scored, threshold, depth_noise))))
    normal, offset = normals[best], float(offsets[best])
    subset = _strided(points, 5 * sample)  # refitting on a sample is as precise and cheaper
    subset_tol = inlier_tolerance(subset, threshold, depth_noise)
    for _ in range(refine):
        near = np.abs(subset @ normal + offset) < subset_tol
        if near.sum() < 3:
            break
        normal, offset, _, _ = fit_plane(subset[near])
    inliers = np.abs(points @ normal + offset) < inlier_tolerance(points, threshold, depth_noise)
    return PlaneFit(normal=normal, offset=offset, inliers=inliers)


def detect_support(points: np.ndarray, robot: RobotGeometry | None = None, *,
                   threshold: float = 0.01, iterations: int = 300, max_angle: float = 60.0,
                   robot_max_angle: float = 15.0, depth_noise: float = 0.0,
                   seed: int = 0) -> PlaneFit | None:
    """The main support plane of a frame: the floor under a robot, or the dominant
    upward-facing plane (the table of a tabletop scene) when no robot is described."""
    if robot is None:
        return ransac_plane(points, threshold=threshold, iterations=iterations,
                            prior=CAMERA_UP, max_angle=max_angle, depth_noise=depth_noise,
                            seed=seed)
    return ransac_plane(points, threshold=threshold, iterations=iterations, prior=robot.up,
                        max_angle=robot_max_angle, fixed=robot.wheel_contacts,
                        depth_noise=depth_noise, seed=seed)


@njit(cache=True)
def _inlier_counts(points: np.ndarray, normals: np.ndarray, offsets: np.ndarray,
                   tolerance: np.ndarray) -> np.ndarray:
    """Inliers of every hypothesis among the scoring sample (one pass, no (S, M) matrix)."""
    counts = np.zeros(len(normals), dtype=np.int64)
    for m in range(len(normals)):
        a, b, c, d = normals[m, 0], normals[m, 1], normals[m, 2], offsets[m]
        n = 0
        for i in range(len(points)):
            if abs(points[i, 0] * a + points[i, 1] * b + points[i, 2] * c + d) < tolerance[i]:
                n += 1
        counts[m] = n
    return counts


def _strided(points: np.ndarray, count: int) -> np.ndarray:
    """About ``count`` evenly strided rows: a deterministic sample that keeps the spread."""
    return points[:: max(1, len(points) // count)]


def hull_survivors(points_2d: np.ndarray, directions: int = 16) -> np.ndarray:
    """The 2D points that can be convex-hull vertices (Akl-Toussaint): the extremes along
    ``directions`` directions span a polygon, and points strictly inside it are dropped."""
    angles = np.linspace(0.0, np.pi, directions, endpoint=False)
    axes = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    pts = np.ascontiguousarray(points_2d, dtype=np.float64)
    corners = pts[np.unique(_extremes(pts, axes))]
    if len(corners) < 3:
        return pts
    centre = corners.mean(axis=0)
    corners = corners[np.argsort(np.arctan2(*(corners - centre).T[::-1]))]
    edges = np.roll(corners, -1, axis=0) - corners
    inward = np.stack([-edges[:, 1], edges[:, 0]], axis=1)  # left normals (CCW polygon)
    limits = np.einsum("kd,kd->k", corners, inward)
    return pts[_outside_any(pts, inward, limits)]


@njit(cache=True)
def _extremes(pts: np.ndarray, axes: np.ndarray) -> np.ndarray:
    d = len(axes)
    best = np.zeros(2 * d, dtype=np.int64)
    hi = np.full(d, -np.inf)
    lo = np.full(d, np.inf)
    for i in range(len(pts)):
        for k in range(d):
            v = pts[i, 0] * axes[k, 0] + pts[i, 1] * axes[k, 1]
            if v > hi[k]:
                hi[k], best[k] = v, i
            if v < lo[k]:
                lo[k], best[d + k] = v, i
    return best


@njit(cache=True)
def _outside_any(pts: np.ndarray, inward: np.ndarray, limits: np.ndarray) -> np.ndarray:
    out = np.zeros(len(pts), dtype=np.bool_)
    for i in range(len(pts)):
        for k in range(len(inward)):
            if pts[i, 0] * inward[k, 0] + pts[i, 1] * inward[k, 1] - limits[k] <= 1e-12:
                out[i] = True
                break
    return out


def support_plane(points: np.ndarray, indices: np.ndarray, index: int,
                  scene: int | str = 0, sample: int = 20000) -> Plane:
    """A :class:`Plane` for a large region (a floor, a table) at a fraction of the cost of
    fitting every point: PCA on a strided sample, the exact hull from the points that can
    be hull vertices, the exact bounding box."""
    normal, offset, centroid, rms = fit_plane(_strided(points, sample))
    basis = plane_basis(normal)
    hull, diameter, width, area = hull_measures(hull_survivors((points - centroid) @ basis.T))
    lo, hi = _bounds(np.ascontiguousarray(points, dtype=np.float64))
    return Plane(
        id=plane_id(scene, index), index=index, normal=normal, offset=offset,
        centroid=centroid, indices=np.asarray(indices, dtype=np.int64), rms=rms,
        bbox_min=lo, bbox_max=hi, basis=basis, hull=hull,
        hull_diameter=diameter, hull_width=width, area=area,
    )


@njit(cache=True)
def _bounds(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-axis min and max of (N, 3) points in one pass (numpy's axis-0 reductions over
    3 columns are an order of magnitude slower)."""
    lo = points[0].copy()
    hi = points[0].copy()
    for i in range(1, len(points)):
        for a in range(3):
            v = points[i, a]
            if v < lo[a]:
                lo[a] = v
            elif v > hi[a]:
                hi[a] = v
    return lo, hi


def frame_robot(path: Path, robot: RobotGeometry | None) -> RobotGeometry | None:
    """The given robot, else the one a simulator's sidecar describes, else None."""
    from objcat.scenes.record import camera_pose

    if robot is not None:
        return robot
    pose = camera_pose(path)
    if pose is None:
        return None
    try:
        return RobotGeometry.from_pose(pose)
    except (TypeError, ValueError):
        return None
