"""Procedural scenes seen by a robot-mounted depth sensor, with exact ground truth.

World frame: z up, the floor at z = 0, the robot at the origin looking along +x (so +y is
to its left). The camera sits ``height`` above the floor, tilted down by ``tilt``, with an
optional ``roll`` (uneven ground); its pose is the usual sensor-to-world 4 x 4 from the
sensor's optical frame (x right, y down, z forward). Objects stand on the floor (or on a
table's top) at varied distances and bearings inside the field of view, turned to face
the robot give or take ``yaw_spread`` (sometimes any way round), and never intersect:
their rotated footprints (plus a margin) are tested for overlap. Small clutter lies on the
floor and poles stand between the robot and the objects as occluders; a room of up to
three walls closes the background, as in real frames.

Labels (mOSD convention, see :mod:`objcat.sensors.simulator`): 0 no measurement;
1 floor, 2-4 the room's walls (support/background, 1 + part index); object k (k = 0, 1,
... in the order of the JSON sidecar's ``objects``, clutter included) gets 20 + 10 k + part
index (units digit capped at 9), i.e. labels 20 + 10 k .. 29 + 10 k.

Every draw comes from one ``np.random.Generator`` per scene, seeded with
``(seed, scene_index)``, so scenes are independent and the output is byte-identical for
the same seed.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from objcat.errors import lookup
from objcat.geometry.mesh import Mesh
from objcat.scenes.arena import floor_mesh
from objcat.scenes.objects import SceneObject, make_object
from objcat.scenes.shapes import box, combine, lathe, rotation_z, translation
from objcat.sensors.presets import SensorModel
from objcat.sensors.simulator import Rendering, render

WORLD_FRAME = ("z up, floor z = 0, robot at the origin looking along +x, +y to its left; "
               "object frames: z up, base on z = 0, front facing -x")
LABELS = ("0 no measurement; 1 + part (1 floor, 2-4 walls) for the room (support); "
          "20 + 10 k + min(part, 9) for object k")
ROOM_PARTS = ("floor", "wall_back", "wall_left", "wall_right")


@dataclass(frozen=True)
class SceneConfig:
    """How a family's scenes are drawn (ranges are uniform (lo, hi))."""

    family: str
    floor_classes: tuple[str, ...]
    objects: tuple[int, int]
    distance: tuple[float, float]
    yaw_spread_deg: float = 40.0
    any_yaw: float = 0.15
    camera_height: tuple[float, float] = (0.3, 0.8)
    tilt_deg: tuple[float, float] = (5.0, 30.0)
    roll_deg: tuple[float, float] = (0.0, 0.0)
    clutter: tuple[int, int] = (0, 3)
    occluders: tuple[int, int] = (0, 1)
    wall_probability: float = 0.7
    tables: tuple[int, int] = (0, 0)
    table_distance: tuple[float, float] = (1.0, 2.5)
    tabletop_classes: tuple[str, ...] = ()
    tabletop_objects: tuple[int, int] = (0, 0)
    instances: int = 0
    """> 0: floor objects are drawn from a fixed pool of this many physical instances per
    class (the same object seen in many scenes, recorded as ``params["instance"]``), for
    leave-one-instance-out evaluation; 0: every object is new."""
    instance_seed: int = 0
    catalogue: str = "random"
    """Which generators make the floor objects: ``random`` (the wide ranges of
    :mod:`objcat.scenes.arena`) or ``nist`` (the NIST arena's standard elements,
    :mod:`objcat.scenes.nist`)."""
    aim: bool = False
    """True: the camera's tilt is chosen to look at the floor objects, as a robot with
    its sensor on a mast or arm does: the angle down to one floor object (drawn at random),
    +-8 degrees, clipped to ``tilt_deg``. False: drawn from ``tilt_deg``."""
    approach: bool = False
    """True: the robot has driven up to the (first) floor object and stopped where all of
    it is in view, as a robot approaching a staircase to climb it does: the object faces
    the robot +- ``yaw_spread_deg``, straight ahead give or take a tenth of the field of
    view, at the nearest distance at which its bounding box fills at most
    :data:`APPROACH_FILL` of the field of view in both directions, plus up to
    :data:`APPROACH_BACKOFF` m more (clipped to the sensor's range), and the camera's tilt
    centres it vertically (``tilt_deg`` is not used). Nothing stands between: the other
    floor objects and occluders are not drawn; floor clutter still is."""


ARENA = SceneConfig(
    family="arena",
    floor_classes=("staircase", "step", "spiral_staircase", "wall", "wall_corner", "box",
                   "pitch_ramp", "roll_ramp"),
    objects=(2, 4), distance=(1.2, 4.0), tilt_deg=(0.0, 20.0), roll_deg=(-8.0, 8.0))
HOME = SceneConfig(
    family="home",
    floor_classes=("dining_chair", "office_chair", "armchair", "ball", "box"),
    objects=(1, 3), distance=(1.0, 3.5), camera_height=(0.8, 1.5), tilt_deg=(15.0, 40.0),
    tables=(1, 2), table_distance=(1.0, 2.2), tabletop_objects=(2, 5),
    tabletop_classes=("mug", "cup", "bowl", "plate", "bottle", "can", "cereal_box", "ball"))
CAMERAS = {"low": {}, "mast": {"camera_height": (0.7, 1.5), "tilt_deg": (20.0, 60.0),
                               "aim": True, "distance": (0.5, 4.0)}}
"""Camera mounts of the arena scenes (SceneConfig changes): ``low``, the sensor 0.3-0.8 m
up and pitched 0-20 degrees (the default ``ARENA``); ``mast``, the sensor on a rescue
robot's mast or arm, 0.7-1.5 m up, pitched 20-60 degrees down towards the objects, which
stand 0.5-4 m away."""
NIST_ARENA = replace(ARENA, catalogue="nist", **CAMERAS["mast"])
"""The experiments' arena (``objcat simulate nist-arena``): NIST elements seen from a mast
camera; its records say family ``arena``, so ``objcat dataset build`` treats them alike."""
CAMERAS["approach"] = {"camera_height": (0.7, 1.5), "approach": True, "any_yaw": 0.0}
"""``approach``: the mast camera's heights, the robot stopped in front of one object so
that all of it is in view (:attr:`SceneConfig.approach`)."""
CONFIGS = {"arena": ARENA, "nist-arena": NIST_ARENA, "home": HOME}
APPROACH_FILL = 0.85
"""Largest share of the field of view (each direction) an approached object fills."""
APPROACH_BACKOFF = 1.0
"""The robot stops up to this much (m, uniform) farther than the nearest full view."""

_MARGIN = 0.08  # free space kept around every footprint (m)
_ROBOT = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])  # robot's footprint


@dataclass(frozen=True, eq=False)
class Placed:
    """An object in the scene: its object-to-world pose and what it stands on
    (None: the floor; k: object k's top)."""

    obj: SceneObject
    pose: np.ndarray
    on: int | None = None

    @property
    def mesh(self) -> Mesh:
        return self.obj.mesh.transformed(self.pose)


@dataclass(frozen=True, eq=False)
class Scene:
    family: str
    objects: tuple[Placed, ...]
    room: Mesh
    camera_pose: np.ndarray
    camera: dict = field(default_factory=dict)


def camera_pose(height: float, tilt_deg: float, roll_deg: float = 0.0,
                yaw_deg: float = 0.0) -> np.ndarray:
    """Sensor-to-world pose of a camera at (0, 0, height) looking along +x (yawed by
    ``yaw_deg`` about z), tilted down by ``tilt_deg`` and rolled by ``roll_deg`` about its
    optical axis (positive: clockwise as seen from behind the camera)."""
    base = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # cols: x y z
    t, r = math.radians(tilt_deg), math.radians(roll_deg)
    tilt = np.array([[1, 0, 0], [0, math.cos(t), math.sin(t)], [0, -math.sin(t), math.cos(t)]])
    roll = np.array([[math.cos(r), -math.sin(r), 0], [math.sin(r), math.cos(r), 0], [0, 0, 1]])
    pose = np.eye(4)
    pose[:3, :3] = rotation_z(math.radians(yaw_deg))[:3, :3] @ base @ tilt @ roll
    pose[:3, 3] = (0.0, 0.0, height)
    return pose


def footprint(obj: SceneObject, pose: np.ndarray, margin: float = _MARGIN) -> np.ndarray:
    """(4, 2) world x-y corners of the object's footprint rectangle grown by ``margin``."""
    hx, hy = obj.size[0] / 2 + margin, obj.size[1] / 2 + margin
    corners = np.array([[-hx, -hy, 0, 1], [hx, -hy, 0, 1], [hx, hy, 0, 1], [-hx, hy, 0, 1]])
    return (corners @ pose.T)[:, :2]


def rectangles_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Separating-axis test for two convex quadrilaterals given as (4, 2) corners."""
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        for nx, ny in np.column_stack([-edges[:, 1], edges[:, 0]]):
            pa, pb = a @ (nx, ny), b @ (nx, ny)
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


def _pose(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    return translation((x, y, z)) @ rotation_z(yaw)


def _uniform(rng: np.random.Generator, bounds: tuple[float, float]) -> float:
    return float(rng.uniform(*bounds))


def _count(rng: np.random.Generator, bounds: tuple[int, int]) -> int:
    return int(rng.integers(bounds[0], bounds[1] + 1))


def _place_on_floor(obj: SceneObject, taken: list[np.ndarray], rng: np.random.Generator,
                    distance: tuple[float, float], half_fov: float, yaw_spread: float,
                    any_yaw: float, attempts: int = 60) -> np.ndarray | None:
    """A pose at a free spot in view, or None when none was found."""
    for _ in range(attempts):
        d = _uniform(rng, distance)
        bearing = _uniform(rng, (-0.8 * half_fov, 0.8 * half_fov))
        yaw = (bearing + rng.uniform(-yaw_spread, yaw_spread) if rng.random() >= any_yaw
               else rng.uniform(-math.pi, math.pi))
        pose = _pose(d * math.cos(bearing), d * math.sin(bearing), 0.0, yaw)
        corners = footprint(obj, pose)
        if not any(rectangles_overlap(corners, t) for t in [_ROBOT, *taken]):
            return pose
    return None


def _inside_top(table: SceneObject, corners: np.ndarray) -> bool:
    hx, hy = table.size[0] / 2, table.size[1] / 2
    if table.params.get("shape") == "round":
        return bool(np.all(np.linalg.norm(corners, axis=1) <= hx))
    return bool(np.all(np.abs(corners[:, 0]) <= hx) and np.all(np.abs(corners[:, 1]) <= hy))


def _place_on_table(obj: SceneObject, table: Placed, taken: list[np.ndarray],
                    rng: np.random.Generator, attempts: int = 40) -> np.ndarray | None:
    """A pose on the table's top, inside its outline and clear of the other things on it."""
    hx, hy = table.obj.size[0] / 2, table.obj.size[1] / 2
    for _ in range(attempts):
        local = _pose(rng.uniform(-hx, hx), rng.uniform(-hy, hy), table.obj.size[2],
                      rng.uniform(-math.pi, math.pi))
        if not _inside_top(table.obj, footprint(obj, local, 0.01)):
            continue
        pose = table.pose @ local
        corners = footprint(obj, pose, 0.01)
        if not any(rectangles_overlap(corners, t) for t in taken):
            return pose
    return None


def clutter_object(rng: np.random.Generator, occluder: bool) -> SceneObject:
    """Debris (a small box lying on the floor) or an occluding pole (a thin cylinder)."""
    if occluder:
        radius, height = round(float(rng.uniform(0.02, 0.05)), 3), round(float(
            rng.uniform(0.6, 1.8)), 3)
        mesh = lathe([(0, 0), (radius, 0), (radius, height), (0, height)], ["pole"] * 3, 16)
        params = {"kind": "pole", "radius": radius, "height": height}
    else:
        size = [round(float(rng.uniform(0.05, 0.3)), 3) for _ in range(2)]
        size.append(round(float(rng.uniform(0.03, 0.15)), 3))
        mesh = box((-size[0] / 2, -size[1] / 2, 0), (size[0] / 2, size[1] / 2, size[2]),
                   "debris")
        params = {"kind": "debris", "size": size}
    return SceneObject("clutter", mesh, mesh.extent, params)


def room_mesh(placed: list[Placed], rng: np.random.Generator, reach: float,
              wall_probability: float) -> Mesh:
    """The floor (a square of side 2 ``reach`` around the robot) and up to three walls
    (back, left, right), turned by a small random yaw and kept clear of every object."""
    yaw = rng.uniform(-math.radians(20), math.radians(20))
    frame = rotation_z(yaw)
    corners = np.concatenate([footprint(p.obj, p.pose) for p in placed] or [np.zeros((1, 2))])
    local = corners @ frame[:2, :2]  # world x-y -> room x-y (inverse rotation)
    back = max(local[:, 0].max(), 1.0) + rng.uniform(0.3, 2.5)
    left = max(local[:, 1].max(), 0.5) + rng.uniform(0.3, 2.5)
    right = min(local[:, 1].min(), -0.5) - rng.uniform(0.3, 2.5)
    height = rng.uniform(2.2, 3.0)
    parts = [floor_mesh(2 * reach, 2 * reach)]
    walls = [("wall_back", (back, -reach, 0), (back + 0.1, reach, height)),
             ("wall_left", (-reach, left, 0), (reach, left + 0.1, height)),
             ("wall_right", (-reach, right - 0.1, 0), (reach, right, height))]
    for name, lo, hi in walls:
        if rng.random() < wall_probability:
            parts.append(box(lo, hi, name))
    mesh = combine(parts)
    # the same part numbers in every scene (floor 0, back 1, left 2, right 3)
    index = np.array([ROOM_PARTS.index(n) for n in mesh.part_names], dtype=np.int32)
    return Mesh(mesh.vertices @ frame[:3, :3].T, mesh.faces, index[mesh.face_parts],
                ROOM_PARTS)


def floor_object(config: SceneConfig, rng: np.random.Generator) -> SceneObject:
    """A floor object of a random class: new, or one of the class's fixed instances."""
    name = str(rng.choice(config.floor_classes))
    if not config.instances:
        return make_object(name, rng, config.catalogue)
    k = int(rng.integers(config.instances))
    obj = make_object(name, np.random.default_rng(
        [config.instance_seed, zlib.crc32(name.encode()), k]), config.catalogue)
    return replace(obj, params={**obj.params, "instance": f"{name}/{k}"})


def _view_span(obj: SceneObject, pose: np.ndarray, height: float) -> tuple[float, ...]:
    """Elevation (lowest, highest) and bearing (smallest, largest) in radians of the
    object's bounding-box corners seen from (0, 0, height)."""
    hx, hy, top = obj.size[0] / 2, obj.size[1] / 2, obj.size[2]
    corners = np.array([[x, y, z, 1.0] for x in (-hx, hx) for y in (-hy, hy)
                        for z in (0.0, top)]) @ pose.T
    ground = np.hypot(corners[:, 0], corners[:, 1])
    elevation = np.arctan2(corners[:, 2] - height, ground)
    bearing = np.arctan2(corners[:, 1], corners[:, 0])
    return (float(elevation.min()), float(elevation.max()), float(bearing.min()),
            float(bearing.max()))


def approach_view(obj: SceneObject, rng: np.random.Generator, config: SceneConfig,
                  sensor: SensorModel) -> tuple[np.ndarray, dict] | None:
    """The object's pose and the camera (height, tilt, roll) of a robot that has driven up
    to it and stopped where all of it is in view (:attr:`SceneConfig.approach`); None
    when it does not fit inside the sensor's range."""
    intr = sensor.intrinsics
    half_h = math.atan2(intr.width / 2, intr.fx)
    half_v = math.atan2(intr.height / 2, intr.fy)
    height = _uniform(rng, config.camera_height)
    roll = _uniform(rng, config.roll_deg)
    bearing = rng.uniform(-0.1, 0.1) * half_h
    yaw = bearing + rng.uniform(-1.0, 1.0) * math.radians(config.yaw_spread_deg)
    backoff = rng.uniform(0.0, APPROACH_BACKOFF)
    far = sensor.max_range - 0.6
    for d in np.arange(0.5, far, 0.05):
        pose = _pose(d * math.cos(bearing), d * math.sin(bearing), 0.0, yaw)
        low, high, left, right = _view_span(obj, pose, height)
        if (high - low <= 2 * APPROACH_FILL * half_v
                and right - left <= 2 * APPROACH_FILL * half_h):
            d = min(d + backoff + obj.size[0] / 2, far) - obj.size[0] / 2
            pose = _pose(d * math.cos(bearing), d * math.sin(bearing), 0.0, yaw)
            low, high, _, _ = _view_span(obj, pose, height)
            tilt = -math.degrees((low + high) / 2)
            return pose, {"height": height, "tilt_deg": tilt, "roll_deg": roll}
    return None


def _approach_scene(config: SceneConfig, sensor: SensorModel,
                    rng: np.random.Generator) -> Scene:
    """One floor object in full view of a robot stopped in front of it, floor clutter
    around, the room behind (:attr:`SceneConfig.approach`)."""
    intr = sensor.intrinsics
    half_fov = math.atan2(intr.width / 2, intr.fx)
    for _ in range(20):
        obj = floor_object(config, rng)
        view = approach_view(obj, rng, config, sensor)
        if view is not None:
            break
    else:
        raise ValueError(f"no {obj.class_name} fits the sensor's view within its range")
    pose, camera = view
    placed, taken = [Placed(obj, pose)], [footprint(obj, pose)]
    distance = (1.0, float(np.linalg.norm(pose[:2, 3])) + obj.size[0])
    for _ in range(_count(rng, config.clutter)):
        clutter = clutter_object(rng, occluder=False)
        spot = _place_on_floor(clutter, taken, rng, distance, half_fov, math.pi, 1.0)
        if spot is not None:
            taken.append(footprint(clutter, spot))
            placed.append(Placed(clutter, spot))
    room = room_mesh(placed, rng, sensor.max_range + 2.0, config.wall_probability)
    return Scene(config.family, tuple(placed), room,
                 camera_pose(camera["height"], camera["tilt_deg"], camera["roll_deg"]),
                 camera)


def generate_scene(config: SceneConfig, sensor: SensorModel,
                   rng: np.random.Generator) -> Scene:
    """Draw one scene: camera, tables with tabletop objects, floor objects, clutter, room."""
    if config.approach:
        return _approach_scene(config, sensor, rng)
    intr = sensor.intrinsics
    half_fov = math.atan2(intr.width / 2, intr.fx)
    far = min(config.distance[1], sensor.max_range - 0.6)
    distance = (min(config.distance[0], far - 0.2), far)
    spread = math.radians(config.yaw_spread_deg)
    placed: list[Placed] = []
    taken: list[np.ndarray] = []

    def floor_place(obj: SceneObject, dist: tuple[float, float], yaw_spread: float,
                    any_yaw: float) -> Placed | None:
        pose = _place_on_floor(obj, taken, rng, dist, half_fov, yaw_spread, any_yaw)
        if pose is None:
            return None
        taken.append(footprint(obj, pose))
        placed.append(Placed(obj, pose))
        return placed[-1]

    for _ in range(_count(rng, config.tables)):
        table = floor_place(make_object("table", rng), config.table_distance, spread, 0.5)
        if table is None:
            continue
        k = len(placed) - 1
        on_top: list[np.ndarray] = []
        for _ in range(_count(rng, config.tabletop_objects)):
            obj = make_object(str(rng.choice(config.tabletop_classes)), rng)
            pose = _place_on_table(obj, table, on_top, rng)
            if pose is not None:
                on_top.append(footprint(obj, pose, 0.01))
                placed.append(Placed(obj, pose, on=k))
    for _ in range(_count(rng, config.objects)):
        floor_place(floor_object(config, rng), distance, spread, config.any_yaw)
    for _ in range(_count(rng, config.clutter)):
        floor_place(clutter_object(rng, occluder=False), distance, math.pi, 1.0)
    nearest = min((float(np.linalg.norm(p.pose[:2, 3])) for p in placed), default=2.0)
    for _ in range(_count(rng, config.occluders)):
        if nearest > 1.4:
            floor_place(clutter_object(rng, occluder=True), (0.8, nearest - 0.4), 0.0, 0.0)
    camera = {"height": _uniform(rng, config.camera_height),
              "tilt_deg": _uniform(rng, config.tilt_deg),
              "roll_deg": _uniform(rng, config.roll_deg)}
    tables = [p for p in placed if p.obj.class_name == "table"]
    objects = [float(np.linalg.norm(p.pose[:2, 3])) for p in placed
               if p.obj.class_name != "clutter"]
    if config.aim and objects:  # look down at one object, as a mast-mounted sensor does
        target = objects[int(rng.integers(len(objects)))]
        aim = math.degrees(math.atan2(camera["height"], target))
        camera["tilt_deg"] = float(np.clip(aim + rng.uniform(-8.0, 8.0), *config.tilt_deg))
    if tables:  # look at the first table's top, as a robot looking for objects would
        top = tables[0]
        aim = math.degrees(math.atan2(camera["height"] - top.obj.size[2],
                                      float(np.linalg.norm(top.pose[:2, 3]))))
        camera["tilt_deg"] = float(np.clip(aim + rng.uniform(-8.0, 8.0), *config.tilt_deg))
    pose = camera_pose(camera["height"], camera["tilt_deg"], camera["roll_deg"])
    room = room_mesh(placed, rng, sensor.max_range + 2.0, config.wall_probability)
    return Scene(config.family, tuple(placed), room, pose, camera)


def render_scene(scene: Scene, sensor: SensorModel, seed: int, noise: bool = True
                 ) -> Rendering:
    """Render the scene through the sensor; the room is the last id and the support."""
    meshes = [p.mesh for p in scene.objects] + [scene.room]
    classes = [p.obj.class_name for p in scene.objects] + ["floor"]
    room_id = len(scene.objects)
    return render(meshes, sensor.intrinsics, scene.camera_pose,
                  sensor.noise if noise else None, seed=seed,
                  object_ids=list(range(room_id + 1)), class_names=classes,
                  support_ids={room_id})


def scene_record(scene: Scene, rendering: Rendering, sensor: SensorModel, index: int,
                 seed: int, noise: bool) -> dict:
    """The JSON sidecar: camera, label convention and every object's ground truth."""
    labels = rendering.cloud.labels
    objects = []
    for k, p in enumerate(scene.objects):
        objects.append({
            "id": k, "class": p.obj.class_name, "labels": [20 + 10 * k, 29 + 10 * k],
            "pose": p.pose.round(9).tolist(), "size": p.obj.size.round(6).tolist(),
            "on": "floor" if p.on is None else p.on, "params": p.obj.params,
            "parts": [{"index": i, "name": n, "label": 20 + 10 * k + min(i, 9)}
                      for i, n in enumerate(p.obj.mesh.part_names)],
            "points": int(np.count_nonzero(labels // 10 == k + 2)),
        })
    room_parts = sorted({int(i) for i in np.unique(scene.room.face_parts)})
    return {
        "format": "objcat-simulated-scene/1", "family": scene.family, "scene": index,
        "seed": seed, "sensor": sensor.name, "noise": noise, "world_frame": WORLD_FRAME,
        "label_convention": LABELS,
        "camera": {**{k: round(v, 9) for k, v in scene.camera.items()},
                   "pose": scene.camera_pose.round(12).tolist(),
                   "intrinsics": asdict(sensor.intrinsics)},
        "support": {"class": "floor", "parts": [{"index": i, "name": ROOM_PARTS[i],
                                                 "label": 1 + i} for i in room_parts]},
        "objects": objects,
        "valid_points": int(np.count_nonzero(labels)),
    }


def check_family(family: str) -> SceneConfig:
    return lookup(CONFIGS, family, "family", "scene family")


def scene_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of scene ``index`` of a run seeded with ``seed``."""
    return np.random.default_rng([seed, index])


def simulate_scene(family: str, sensor: SensorModel, seed: int, index: int,
                   noise: bool = True) -> tuple[Rendering, dict]:
    """Generate and render scene ``index`` of a run; returns the frame and its sidecar."""
    rng = scene_rng(seed, index)
    scene = generate_scene(check_family(family), sensor, rng)
    rendering = render_scene(scene, sensor, int(rng.integers(2**31)), noise)
    return rendering, scene_record(scene, rendering, sensor, index, seed, noise)
