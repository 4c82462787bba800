"""The ray-casting simulator: exact geometry without noise, sensor noise statistics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from objcat.camera import Intrinsics
from objcat.errors import InputError
from objcat.geometry.mesh import Mesh
from objcat.scenes.generate import camera_pose
from objcat.scenes.shapes import box
from objcat.sensors.noise import Surface
from objcat.sensors.presets import SENSORS, get_sensor
from objcat.sensors.simulator import look_at, mosd_labels, render

SMALL = Intrinsics(160, 120, 130.0, 130.0, 79.5, 59.5)


def wall(z: float, half: float = 20.0) -> Mesh:
    """A square facing the sensor at depth z (sensor frame = world frame)."""
    v = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]])
    return Mesh(v, np.array([[0, 1, 2], [0, 2, 3]]))


def test_presets_have_the_documented_geometry():
    assert set(SENSORS) == {"kinect", "xtion", "stereo", "sr3000"}
    sr = get_sensor("sr3000").intrinsics
    assert (sr.width, sr.height) == (176, 144)
    assert math.degrees(2 * math.atan(sr.width / 2 / sr.fx)) == pytest.approx(47.5)
    assert math.degrees(2 * math.atan(sr.height / 2 / sr.fy)) == pytest.approx(39.6)
    assert get_sensor("kinect").intrinsics.fx == 525.0
    assert get_sensor("stereo").noise.baseline == 0.12
    with pytest.raises(InputError, match="unknown sensor 'lidar'"):
        get_sensor("lidar")


def test_fronto_parallel_plane_gives_its_distance_everywhere():
    r = render([wall(1.7)], SMALL, np.eye(4))
    np.testing.assert_allclose(r.depth, 1.7, rtol=1e-6)
    np.testing.assert_allclose(r.cloud.points[..., 2], 1.7, rtol=1e-6)
    u = np.arange(SMALL.width)
    np.testing.assert_allclose(r.cloud.points[0, :, 0], (u - SMALL.cx) / SMALL.fx * 1.7,
                               rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(r.true_normal, np.broadcast_to([0, 0, -1], r.true_normal.shape))
    assert (r.object_id == 0).all() and (r.cloud.labels == 20).all()


def test_floor_seen_by_a_tilted_camera_matches_the_analytic_depth():
    height, tilt = 0.6, 25.0
    pose = camera_pose(height, tilt, roll_deg=4.0)
    floor = Mesh(np.array([[-30, -30, 0], [30, -30, 0], [30, 30, 0], [-30, 30, 0]]),
                 np.array([[0, 1, 2], [0, 2, 3]]))
    r = render([floor], SMALL, pose)
    u, v = np.meshgrid(np.arange(SMALL.width), np.arange(SMALL.height))
    rays = np.stack([(u - SMALL.cx) / SMALL.fx, (v - SMALL.cy) / SMALL.fy, np.ones_like(u)],
                    axis=-1) @ pose[:3, :3].T
    down = rays[..., 2] < -1e-3
    expected = np.where(down, height / np.where(down, -rays[..., 2], 1), np.nan)
    hit = pose[:3, 3] + np.nan_to_num(expected)[..., None] * rays
    ok = down & (np.abs(hit[..., :2]) < 29).all(axis=-1)  # inside the 60 m patch
    np.testing.assert_allclose(r.depth[ok], expected[ok], rtol=1e-5)
    assert np.isnan(r.depth[~down]).all()
    # the true normal is the world up vector expressed in the sensor frame
    up = pose[:3, :3].T @ np.array([0, 0, 1.0])
    np.testing.assert_allclose(r.true_normal[ok], np.broadcast_to(up, (ok.sum(), 3)), atol=1e-6)


def test_box_faces_get_their_part_ids_and_normals():
    # a box in front of a camera that looks down at it from the front-right
    mesh = box((1.5, -0.25, 0), (2.0, 0.25, 0.5), {f: f for f in (
        "front", "back", "left", "right", "top", "bottom")})
    pose = camera_pose(1.2, 30.0, yaw_deg=25.0)
    pose[:3, 3] = (0.0, -0.9, 1.2)
    r = render([mesh], SMALL, pose)
    names = mesh.part_names
    seen = {names[p] for p in np.unique(r.part_id[r.part_id >= 0])}
    assert seen == {"front", "right", "top"}
    world_normal = {"front": (-1, 0, 0), "right": (0, -1, 0), "top": (0, 0, 1)}
    for name, n in world_normal.items():
        on = r.part_id == names.index(name)
        assert on.sum() > 50
        expected = pose[:3, :3].T @ np.array(n, dtype=float)
        np.testing.assert_allclose(r.true_normal[on], np.broadcast_to(expected, (on.sum(), 3)),
                                   atol=1e-6)
        # every point of the face lies on its plane
        world = r.cloud.points[on] @ pose[:3, :3].T + pose[:3, 3]
        axis = int(np.flatnonzero(n)[0])
        plane = {"front": 1.5, "right": -0.25, "top": 0.5}[name]
        np.testing.assert_allclose(world[:, axis], plane, atol=1e-5)
    assert set(np.unique(r.cloud.labels)) == {0} | {20 + names.index(f) for f in seen}


def test_mosd_labels():
    oid = np.array([-1, 0, 0, 3, 5, 5])
    part = np.array([-1, 0, 12, 2, 0, 3])
    valid = np.array([True, True, True, True, True, False])
    np.testing.assert_array_equal(mosd_labels(oid, part, valid, {5}), [0, 20, 29, 52, 1, 0])


def _wall_stats(sensor: str, z: float) -> tuple[float, float]:
    """Measured and predicted std of depth over the central part of a wall at z."""
    s = get_sensor(sensor)
    r = render([wall(z)], s.intrinsics, np.eye(4), s.noise, seed=7)
    h, w = r.depth.shape
    centre = (slice(h // 4, 3 * h // 4), slice(w // 4, 3 * w // 4))
    measured = r.depth[centre].astype(np.float64)
    truth = r.true_depth[centre].astype(np.float64)
    rays = np.sqrt(1 + ((np.arange(w) - s.intrinsics.cx) / s.intrinsics.fx)[None, :] ** 2
                   + ((np.arange(h) - s.intrinsics.cy) / s.intrinsics.fy)[:, None] ** 2)
    depth = r.true_depth.astype(np.float64)
    surface = Surface(depth, depth * rays, 1 / rays, np.zeros((h, w), bool),
                      np.zeros((h, w), np.int64))
    sigma = s.noise.depth_sigma(surface)[centre]
    ok = np.isfinite(measured)
    assert ok.mean() > 0.9
    # residuals scaled by the model's per-pixel sigma; their std times the mean sigma
    return (float(np.std((measured - truth)[ok] / sigma[ok]) * sigma[ok].mean()),
            float(sigma[ok].mean()))


@pytest.mark.parametrize("sensor", ["kinect", "xtion", "stereo", "sr3000"])
@pytest.mark.parametrize("z", [1.0, 2.0, 3.0])
def test_depth_noise_on_a_wall_matches_the_model(sensor, z):
    if sensor == "xtion" and z > 3.4:
        pytest.skip("beyond the Xtion's range")
    measured, predicted = _wall_stats(sensor, z)
    assert measured == pytest.approx(predicted, rel=0.10)


def test_kinect_axial_noise_is_nguyen_at_the_image_centre():
    s = get_sensor("kinect")
    r = render([wall(2.0)], s.intrinsics, np.eye(4), s.noise, seed=3)
    patch = r.depth[200:280, 280:360]
    assert np.std(patch) == pytest.approx(0.0012 + 0.0019 * 1.6**2, rel=0.10)
    # disparity quantisation: depths take only the values f b / (k / 8)
    fb = s.noise.focal_px * s.noise.baseline
    k = fb / patch * 8
    np.testing.assert_allclose(k, np.rint(k), atol=1e-3)


def test_noise_is_seeded():
    s = get_sensor("kinect")
    scene = [wall(2.5), box((-0.2, -0.2, 1.0), (0.2, 0.2, 1.4))]
    a = render(scene, s.intrinsics, np.eye(4), s.noise, seed=11)
    b = render(scene, s.intrinsics, np.eye(4), s.noise, seed=11)
    c = render(scene, s.intrinsics, np.eye(4), s.noise, seed=12)
    np.testing.assert_array_equal(a.depth, b.depth)
    np.testing.assert_array_equal(a.cloud.labels, b.cloud.labels)
    assert not np.array_equal(a.depth, c.depth, equal_nan=True)


def test_projector_shadow_falls_left_of_a_foreground_object():
    s = get_sensor("kinect")
    pole = box((-0.05, -1.0, 1.0), (0.05, 1.0, 1.1))  # vertical bar at 1 m before a 2.5 m wall
    r = render([wall(2.5), pole], s.intrinsics, np.eye(4), s.noise, seed=0)
    row = r.depth[240]
    cols = np.flatnonzero(r.object_id[240] == 1)
    left, right = row[cols.min() - 25:cols.min() - 3], row[cols.max() + 3:cols.max() + 25]
    assert np.isnan(left).mean() > 0.8  # shadow: about f b (1/z1 - 1/z2) = 24 px wide
    assert np.isnan(right).mean() < 0.2


def test_time_of_flight_has_flying_pixels_and_structured_light_does_not():
    scene = [wall(3.0), box((-0.3, -0.3, 1.0), (0.3, 0.3, 1.2))]
    between = {}
    for name in ("sr3000", "kinect"):
        s = get_sensor(name)
        r = render(scene, s.intrinsics, np.eye(4), s.noise, seed=5)
        d = r.depth[np.isfinite(r.depth)]
        between[name] = int(((d > 1.3) & (d < 2.7)).sum())
    assert between["sr3000"] > 20
    assert between["kinect"] == 0


def test_range_limits():
    far = [wall(6.0)]
    kinect, tof = get_sensor("kinect"), get_sensor("sr3000")
    assert np.isnan(render(far, kinect.intrinsics, np.eye(4), kinect.noise).depth).all()
    assert np.isfinite(render(far, tof.intrinsics, np.eye(4), tof.noise).depth).mean() > 0.5
    near = [wall(0.3)]
    assert np.isnan(render(near, kinect.intrinsics, np.eye(4), kinect.noise).depth).all()


def test_bad_input_is_an_input_error():
    with pytest.raises(InputError, match="no meshes"):
        render([], SMALL, np.eye(4))
    with pytest.raises(InputError, match="pose"):
        render([wall(1.0)], SMALL, np.eye(3))
    with pytest.raises(InputError, match="object_ids"):
        render([wall(1.0)], SMALL, np.eye(4), object_ids=[0, 1])
    with pytest.raises(InputError, match="no faces"):
        render([Mesh(np.zeros((3, 3)), np.zeros((0, 3)))], SMALL, np.eye(4))


@pytest.mark.parametrize("scene", [0, 36])
def test_kinect_model_against_real_mosd_table(mosd_learn, scene):
    """Render the real frame's table plane (fitted) through the Kinect model and compare
    the spread of points about the plane. The real spread also holds the Kinect's
    low-frequency depth distortion and the table's own unevenness, which a per-pixel noise
    model leaves out, so the simulation is expected a little below the real frame."""
    from objcat.io import read_pcd

    cloud = read_pcd(mosd_learn / f"learn{scene}.pcd")
    table = (cloud.labels == 1) & cloud.valid
    points = cloud.points[table].astype(np.float64)
    centre = points.mean(axis=0)
    normal = np.linalg.svd(points - centre, full_matrices=False)[2][2]
    a = np.cross(normal, [1.0, 0, 0])
    a /= np.linalg.norm(a)
    b = np.cross(normal, a)
    quad = np.array([centre + 10 * (i * a + j * b) for i, j in ((-1, -1), (1, -1), (1, 1),
                                                               (-1, 1))])
    s = get_sensor("kinect")
    r = render([Mesh(quad, np.array([[0, 1, 2], [0, 2, 3]]))], s.intrinsics, np.eye(4),
               s.noise, seed=scene)
    seen = table & r.cloud.valid
    assert seen.sum() > 0.95 * table.sum()
    simulated = np.std((r.cloud.points[seen] - centre) @ normal)
    real = np.std((points - centre) @ normal)
    assert 0.5 * real < simulated < real


def test_look_at_centres_the_target():
    target = np.array([0.3, -0.2, 0.1])
    pose = look_at((2.0, 1.0, 1.5), target)
    local = np.linalg.inv(pose) @ np.append(target, 1.0)
    np.testing.assert_allclose(local[:2], 0.0, atol=1e-12)
    assert local[2] > 0
    assert (pose[:3, :3] @ [0, 1, 0])[2] < 0  # image y points down in the world
    np.testing.assert_allclose(pose[:3, :3].T @ pose[:3, :3], np.eye(3), atol=1e-12)
    r = render([box((0.2, -0.3, 0.0), (0.4, -0.1, 0.2))], SMALL, pose)
    assert r.object_id[SMALL.height // 2, SMALL.width // 2] == 0
    with pytest.raises(InputError):
        look_at((0, 0, 1), (0, 0, 0))
