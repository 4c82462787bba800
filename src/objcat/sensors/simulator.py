"""The ray-casting depth simulator: triangle meshes in, an organized Cloud with ground truth out.

One ray per pixel is cast through Open3D's Embree-backed ``RaycastingScene`` (all pixels in
one call). Meshes are moved into the sensor's optical frame first (x right, y down,
z forward), and each pixel's ray direction is ((u - cx) / fx, (v - cy) / fy, 1), so the hit
distance Open3D returns *is* the depth z. Sensors with an emitter away from the optical
centre (a structured-light projector, the second camera of a stereo pair) get a second
ray per hit point, towards the emitter, to find the points in its shadow.

Labels follow the mOSD convention so that real and simulated frames share loaders and
evaluation code: 0 = no measurement; 1-9 = a support surface (floor), ``1 + part``
(capped at 9); object k (its object id, k >= 0) gets ``20 + 10 k + part``, the units digit
being the part index capped at 9, so object k owns labels 20 + 10 k .. 29 + 10 k and
``label // 10 - 2`` recovers k.
"""

from __future__ import annotations

import functools
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from objcat.camera import Intrinsics
from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.geometry.mesh import Mesh
from objcat.sensors.noise import NoiseModel, Surface
from objcat.threads import THREADS

if TYPE_CHECKING:
    import open3d as o3d

#: relative shortening of a shadow ray so that it does not hit its own surface point
_SHADOW_EPS = 1e-4


@dataclass(frozen=True, eq=False)
class Rendering:
    """A simulated frame with per-pixel ground truth.

    cloud:       organized (H, W) Cloud in the sensor's optical frame, NaN where the sensor
                 gives no measurement, ``labels`` in the mOSD convention, ``normals`` the
                 true normals (towards the sensor), ``intrinsics`` and ``pose`` set.
    depth:       (H, W) float32 measured depth z, NaN where missing.
    true_depth:  (H, W) float32 noise-free depth of the first surface, NaN where none.
    object_id:   (H, W) int32 object id of the surface each pixel measured, -1 where no
                 surface; defined even where the sensor dropped the measurement.
    part_id:     (H, W) int32 part index within that object's mesh, -1 where no surface.
    true_normal: (H, W, 3) float32 unit face normal towards the sensor, NaN where none.
    classes:     object id -> class name (when given).
    part_names:  object id -> that object's part names.
    """

    cloud: Cloud
    depth: np.ndarray
    true_depth: np.ndarray
    object_id: np.ndarray
    part_id: np.ndarray
    true_normal: np.ndarray
    classes: dict[int, str] = field(default_factory=dict)
    part_names: dict[int, tuple[str, ...]] = field(default_factory=dict)


@functools.lru_cache(maxsize=8)
def pixel_rays(intrinsics: Intrinsics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(H, W, 3) ray directions in the optical frame with unit z (so hit distance = depth),
    their (H, W) lengths, and the (H, W, 6) float32 origin + direction rays to cast; cached
    per camera, since a dataset renders thousands of frames through one (read-only)."""
    u = (np.arange(intrinsics.width, dtype=np.float64) - intrinsics.cx) / intrinsics.fx
    v = (np.arange(intrinsics.height, dtype=np.float64) - intrinsics.cy) / intrinsics.fy
    dirs = np.empty((intrinsics.height, intrinsics.width, 3))
    dirs[..., 0] = u[None, :]
    dirs[..., 1] = v[:, None]
    dirs[..., 2] = 1.0
    rays = np.concatenate([np.zeros_like(dirs), dirs], axis=-1).astype(np.float32)
    length = np.linalg.norm(dirs, axis=-1)
    for array in (dirs, length, rays):
        array.flags.writeable = False
    return dirs, length, rays


def look_at(eye: Sequence[float], target: Sequence[float],
            up: Sequence[float] = (0.0, 0.0, 1.0)) -> np.ndarray:
    """Sensor-to-world pose of a camera at ``eye`` whose optical axis (z) points at
    ``target`` and whose image y axis points away from ``up`` (y down in the image)."""
    eye, target, up = (np.asarray(a, dtype=np.float64) for a in (eye, target, up))
    z = target - eye
    if np.linalg.norm(z) == 0:
        raise InputError("look_at", "eye and target coincide")
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        raise InputError("look_at", "viewing direction is parallel to up")
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    pose[:3, 3] = eye
    return pose


def mosd_labels(object_id: np.ndarray, part_id: np.ndarray, measured: np.ndarray,
                support_ids: Collection[int] = ()) -> np.ndarray:
    """uint32 labels in the mOSD convention (see the module docstring)."""
    part = np.clip(part_id, 0, 9).astype(np.int64)
    labels = 20 + 10 * object_id.astype(np.int64) + part
    support = np.isin(object_id, np.fromiter(support_ids, dtype=np.int64, count=-1))
    labels = np.where(support, 1 + np.minimum(part, 8), labels)
    return np.where(measured & (object_id >= 0), labels, 0).astype(np.uint32)


def _check_pose(pose: np.ndarray) -> np.ndarray:
    pose = np.asarray(pose, dtype=np.float64)
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
        raise InputError("pose", f"must be a finite 4 x 4 matrix, got shape {pose.shape}")
    rotation = pose[:3, :3]
    if not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-6):
        raise InputError("pose", "rotation part is not orthonormal")
    return pose


def _build_scene(meshes: Sequence[Mesh], pose: np.ndarray) -> o3d.t.geometry.RaycastingScene:
    """A ray-casting scene of the meshes moved into the sensor frame; geometry id = index."""
    import open3d as o3d  # 0.9 s to import: only when a frame is rendered

    world_to_sensor = np.linalg.inv(pose)
    scene = o3d.t.geometry.RaycastingScene(nthreads=THREADS)
    for index, mesh in enumerate(meshes):
        if len(mesh.faces) == 0:
            raise InputError(f"mesh {index}", "has no faces")
        vertices = mesh.transformed(world_to_sensor).vertices.astype(np.float32)
        gid = scene.add_triangles(o3d.core.Tensor(vertices),
                                  o3d.core.Tensor(mesh.faces.astype(np.uint32)))
        assert gid == index  # Open3D numbers geometries in insertion order
    return scene


def _shadow(scene, points: np.ndarray, hit: np.ndarray, emitter: tuple) -> np.ndarray:
    """Hit points that the emitter at ``emitter`` (sensor frame) cannot see."""
    import open3d as o3d

    origin = np.asarray(emitter, dtype=np.float32)
    rays = np.empty((int(hit.sum()), 6), dtype=np.float32)
    rays[:, :3] = origin
    rays[:, 3:] = points[hit] - origin
    occluded = scene.test_occlusions(o3d.core.Tensor(rays), tnear=0.0, tfar=1.0 - _SHADOW_EPS,
                                     nthreads=THREADS).numpy()
    shadow = np.zeros(hit.shape, dtype=bool)
    shadow[hit] = occluded
    return shadow


def _first_hits(scene, meshes: list[Mesh], ids: list[int], dirs: np.ndarray,
                length: np.ndarray, rays: np.ndarray) -> tuple[np.ndarray, ...]:
    """Cast every pixel's ray: depth (NaN where none), object id and part id (-1 where
    none), the hit face's normal turned towards the sensor (NaN where none) and the |cos|
    of the incidence angle (NaN where none)."""
    import open3d as o3d

    cast = scene.cast_rays(o3d.core.Tensor(rays), nthreads=THREADS)
    t_hit = cast["t_hit"].numpy().astype(np.float64)
    hit = np.isfinite(t_hit)
    geometry = np.where(hit, cast["geometry_ids"].numpy().astype(np.int64), 0)
    primitive = np.where(hit, cast["primitive_ids"].numpy().astype(np.int64), 0)
    first_face = np.cumsum([0] + [len(m.faces) for m in meshes])
    face_part = np.concatenate([m.face_parts if m.face_parts is not None
                                else np.zeros(len(m.faces), dtype=np.int32) for m in meshes])
    object_id = np.where(hit, np.asarray(ids)[geometry], -1)
    part_id = np.where(hit, face_part[first_face[geometry] + primitive], -1)
    normal = cast["primitive_normals"].numpy()
    facing = np.einsum("hwc,hwc->hw", normal, rays[..., 3:])
    normal = np.where((facing > 0)[..., None], -normal, normal)
    normal[~hit] = np.nan
    cos_incidence = np.where(hit, np.abs(facing) / length, np.nan)
    return np.where(hit, t_hit, np.nan), object_id, part_id, normal, cos_incidence


def render(meshes: Sequence[Mesh], intrinsics: Intrinsics, pose: np.ndarray,
           noise: NoiseModel | None = None, seed: int = 0,
           object_ids: Sequence[int] | None = None,
           class_names: Sequence[str] | None = None,
           support_ids: Collection[int] | None = None) -> Rendering:
    """Render world-frame meshes seen by a sensor at ``pose`` (4 x 4 sensor-to-world).

    ``object_ids[i]`` (default ``i``) is the object id of ``meshes[i]`` and
    ``class_names[i]`` its class. ``support_ids`` are the object ids labelled as
    support (1-9); by default those whose class is ``"floor"``. ``noise=None`` renders
    the exact geometry with no range limits; otherwise all randomness comes from
    ``np.random.default_rng(seed)``.
    """
    meshes = list(meshes)
    if not meshes:
        raise InputError("render", "no meshes to render")
    ids = list(range(len(meshes))) if object_ids is None else [int(i) for i in object_ids]
    if len(ids) != len(meshes) or min(ids) < 0:
        raise InputError("object_ids", f"need {len(meshes)} ids >= 0, got {ids}")
    if class_names is not None and len(class_names) != len(meshes):
        raise InputError("class_names", f"need {len(meshes)} names, got {len(class_names)}")
    if support_ids is None:
        support_ids = {i for i, c in zip(ids, class_names or [], strict=False) if c == "floor"}
    pose = _check_pose(pose)
    scene = _build_scene(meshes, pose)
    dirs, length, rays = pixel_rays(intrinsics)
    depth, object_id, part_id, normal, cos_incidence = _first_hits(scene, meshes, ids, dirs,
                                                                   length, rays)
    source = np.arange(depth.size).reshape(depth.shape)
    measured = depth
    if noise is not None:
        hit = np.isfinite(depth)
        emitter = noise.emitter_offset
        shadow = (_shadow(scene, dirs * depth[..., None], hit, emitter)
                  if emitter is not None else np.zeros(hit.shape, dtype=bool))
        surface = Surface(depth, depth * length, cos_incidence, shadow,
                          np.where(hit, object_id * 1000 + part_id, -1))
        result = noise.apply(surface, np.random.default_rng(seed))
        measured, source = result.depth, result.source
    object_id = object_id.reshape(-1)[source].astype(np.int32)
    part_id = part_id.reshape(-1)[source].astype(np.int32)
    normal = normal.reshape(-1, 3)[source].astype(np.float32)
    valid = np.isfinite(measured)
    measured = np.where(valid, measured, np.nan).astype(np.float32)
    cloud = Cloud(points=intrinsics.backproject(measured),
                  labels=mosd_labels(object_id, part_id, valid, support_ids),
                  normals=np.where(valid[..., None], normal, np.nan),
                  intrinsics=intrinsics, pose=pose)
    classes = {} if class_names is None else dict(zip(ids, class_names, strict=True))
    part_names = {i: mesh.part_names for i, mesh in zip(ids, meshes, strict=True)}
    return Rendering(cloud=cloud, depth=measured, true_depth=depth.astype(np.float32),
                     object_id=object_id, part_id=part_id, true_normal=normal,
                     classes=classes, part_names=part_names)
