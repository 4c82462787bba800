"""Domain simulation: a model rendered from 24 viewpoints as the robot's sensor sees it.

8 azimuths x 3 elevations in 45 degree steps (-45, 0, +45 degrees: a sphere of views as
in the paper, the poles left out because a rotation-invariant descriptor sees the 8 top
views as one), each a 100 x 100 depth image through the simulator with the target
sensor's noise model.

Two distances matter and they are kept apart. Noise depends on the real depth, so the
camera stands where a robot would see the object: where its bounding sphere spans half
the real sensor's image height, clamped to the sensor's working range. The
100 x 100 window is then a zoomed virtual camera whose focal length makes the model cover
about half the window (5000 measured points): a first pass, zoomed so that the bounding
box fits, counts the measured points and finds the silhouette; the second pass zooms by
the square root of the shortfall, as far as the silhouette stays inside the window
(thin objects such as chairs cannot fill half of it, and get fewer points). Points are
in the sensor's optical frame (x right, y down, z forward).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from objcat.camera import Intrinsics
from objcat.errors import InputError
from objcat.geometry.mesh import Mesh
from objcat.scenes.shapes import box


@dataclass(frozen=True)
class ViewParams:
    """azimuths: number of azimuth steps around the up (+z) axis; elevations (degrees);
    window: image side in pixels; fill: fraction of the window the model should cover.

    ranges: empty (the default): one zoomed view per angle as above. Otherwise the
    robot's distances (metres) the model is also seen from as a candidate: standing on
    a support plane, from each azimuth and each of ``range_elevations`` (a robot looks
    down on what stands on a table or the floor, never up from under it), through the
    sensor's own focal length, so that the points are as many and as noisy as a real
    candidate's at that range (a mug 2 m away is a few hundred points with centimetre
    depth steps, not 5000 clean ones), with the mixed pixels and shadows the plane
    causes, and cut 1 cm above the plane as the candidate extractor cuts. Views are
    numbered range-major: the zoomed views first, then each range's."""

    azimuths: int = 8
    elevations: tuple[float, ...] = (-45.0, 0.0, 45.0)
    window: int = 100
    fill: float = 0.5
    ranges: tuple[float, ...] = ()
    range_elevations: tuple[float, ...] = (15.0, 35.0)

    @property
    def count(self) -> int:
        return self.azimuths * (len(self.elevations)
                                + len(self.range_elevations) * len(self.ranges))

    def range_angles(self) -> list[tuple[float, float]]:
        """(azimuth, elevation) in degrees of each range's views, elevation-major."""
        step = 360.0 / self.azimuths
        return [(a * step, e) for e in self.range_elevations for a in range(self.azimuths)]

    def angles(self) -> list[tuple[float, float]]:
        """(azimuth, elevation) in degrees per view, elevation-major (one range)."""
        step = 360.0 / self.azimuths
        return [(a * step, e) for e in self.elevations for a in range(self.azimuths)]

    def to_dict(self) -> dict:
        """Plain data for a database's meta table; ``ranges`` only when set, so that
        databases built before it existed keep their settings string."""
        out = {"azimuths": self.azimuths, "elevations": list(self.elevations),
               "window": self.window, "fill": self.fill}
        if self.ranges:
            out["ranges"] = list(self.ranges)
            out["range_elevations"] = list(self.range_elevations)
        return out

    @classmethod
    def from_dict(cls, data: dict) -> ViewParams:
        data = dict(data)
        data["elevations"] = tuple(data["elevations"])
        data["ranges"] = tuple(data.get("ranges", ()))
        if "range_elevations" in data:
            data["range_elevations"] = tuple(data["range_elevations"])
        return cls(**data)


@dataclass(frozen=True, eq=False)
class View:
    """One rendered view: points (N, 3) float32 in the sensor frame (valid pixels only)."""

    index: int
    azimuth: float
    elevation: float
    distance: float
    focal: float
    points: np.ndarray


def look_at(azimuth_deg: float, elevation_deg: float, distance: float) -> np.ndarray:
    """Sensor-to-world pose of a camera on a sphere about the origin, looking at it, with
    the image's up (-y) towards world +z."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    position = distance * np.array([math.cos(el) * math.cos(az),
                                    math.cos(el) * math.sin(az), math.sin(el)])
    forward = -position / distance
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = right, down, forward, position
    return pose


def viewing_distance(radius: float, sensor) -> float:
    """Where the robot's sensor sees the object's bounding sphere span half its image
    height, inside its working range (with the whole sphere beyond min_range)."""
    natural = sensor.intrinsics.fy * radius / (sensor.intrinsics.height / 4)
    low, high = sensor.min_range + radius, sensor.max_range - radius
    return float(min(max(natural, low), max(high, low)))


def window_intrinsics(side: int, focal: float) -> Intrinsics:
    c = (side - 1) / 2
    return Intrinsics(side, side, focal, focal, c, c)


def render_views(mesh: Mesh, sensor, params: ViewParams = ViewParams(), seed: int = 0,
                 noise: bool = True) -> list[View]:
    """The model (z up; centred here on its bounding box) from every viewpoint; ``seed``
    fixes the noise.

    View i uses noise seed ``[seed, i]``. Views that see nothing are kept with no
    points (the caller decides; a database skips them)."""
    from objcat.sensors.simulator import render

    lo, hi = mesh.bounds
    radius = float(np.linalg.norm(hi - lo) / 2)
    if not radius > 0:
        raise InputError("model", "has no extent to render")
    centre = np.eye(4)
    centre[:3, 3] = -(lo + hi) / 2
    mesh = mesh.transformed(centre)
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) \
        * (hi - lo) / 2
    distance = viewing_distance(radius, sensor)
    target = params.fill * params.window ** 2
    model = sensor.noise if noise else None
    views = []
    for index, (azimuth, elevation) in enumerate(params.angles()):
        pose = look_at(azimuth, elevation, distance)
        seed_i = [seed, index]
        # Probe at a focal length that keeps the whole bounding box in the window.
        focal = 0.8 * _longest_focal(corners, pose, params.window)
        probe = render([mesh], window_intrinsics(params.window, focal), pose, model, seed_i)
        silhouette = np.isfinite(probe.true_depth)
        measured = int(np.isfinite(probe.depth).sum())
        if measured:
            # Zooming about the principal point scales pixel offsets by the focal ratio:
            # grow the measured points to the target, keeping the silhouette inside.
            v, u = np.nonzero(silhouette)
            c = (params.window - 1) / 2
            spread = max(np.abs(u - c).max(), np.abs(v - c).max()) + 0.5
            longest = focal * (params.window / 2 - 0.5) / spread
            focal = min(focal * math.sqrt(target / measured), longest)
            probe = render([mesh], window_intrinsics(params.window, focal), pose, model,
                           seed_i)
        views.append(View(index, azimuth, elevation, distance, focal,
                          probe.cloud.valid_points()))
    index = len(views)
    if params.ranges:
        bottom = float(-(hi - lo)[2] / 2)
        reach = 3.0 * radius
        plane = box((-reach, -reach, bottom - 0.03), (reach, reach, bottom), "top")
        for far in params.ranges:
            for azimuth, elevation in params.range_angles():
                views.append(_range_view(mesh, plane, bottom, sensor, model, index, azimuth,
                                         elevation, far, radius, [seed, index]))
                index += 1
    return views


#: points lower than this above the support are cut away, as CandidateExtractor's
#: min_height does
CUT_HEIGHT = 0.01


def _range_view(mesh: Mesh, plane: Mesh, bottom: float, sensor, model, index: int,
                azimuth: float, elevation: float, distance: float, radius: float,
                seed) -> View:
    """One view of the model standing on ``plane`` from ``distance`` (inside the sensor's
    range) at the sensor's own focal length, the window just large enough for the
    bounding sphere but no larger than the sensor's image (a table 1.8 m away does not
    fit a Kinect's frame either); only the model's points higher than CUT_HEIGHT above
    the plane."""
    from objcat.sensors.simulator import render

    distance = float(min(max(distance, sensor.min_range + radius),
                         max(sensor.max_range - radius, sensor.min_range + radius)))
    focal = float(sensor.intrinsics.fy)
    side = int(math.ceil(2.2 * radius * focal / max(distance - radius, 1e-3))) + 4
    side = min(side, max(sensor.intrinsics.width, sensor.intrinsics.height))
    pose = look_at(azimuth, elevation, distance)
    shot = render([mesh, plane], window_intrinsics(side, focal), pose, model, seed,
                  object_ids=[0, 1], class_names=["object", "floor"])
    points = shot.cloud.points.reshape(-1, 3)
    labels = shot.cloud.labels.reshape(-1)
    world_z = points @ pose[2, :3] + pose[2, 3]
    keep = (labels // 10 == 2) & np.isfinite(points).all(axis=1) \
        & (world_z > bottom + CUT_HEIGHT)
    return View(index, azimuth, elevation, distance, focal,
                points[keep].astype(np.float32))


def _longest_focal(corners: np.ndarray, pose: np.ndarray, window: int) -> float:
    """The longest focal length (pixels) that keeps the model's bounding box, seen from
    ``pose``, inside the window with a pixel to spare."""
    local = (corners - pose[:3, 3]) @ pose[:3, :3]
    lateral = np.abs(local[:, :2]).max(axis=1)
    limit = np.where(lateral > 0, local[:, 2] / np.maximum(lateral, 1e-12), np.inf)
    return float((window / 2 - 1) * limit.min())
