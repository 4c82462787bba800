"""ROS 1 / ROS 2 bags: real mOSD frames written with the rosbags writer come back point for
point; depth images with CameraInfo give the PCD path's cloud; tf gives the pose; bad
bags give one clear error through the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from objcat.camera import fit_intrinsics
from objcat.cli import main
from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.io import read_cloud
from objcat.io.bags import BagFrames, BagWriter, pointcloud2_to_cloud, summarise_bag
from objcat.io.files import read_intrinsics
from objcat.io.frames import open_frames

BAG_NAMES = ["frames.bag", "frames_db3", "frames.mcap"]  # ROS 1, ROS 2 sqlite3, ROS 2 mcap
T0 = 1_700_000_000 * 10**9


def run(capsys, *argv) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def assert_clear_error(code: int, err: str, *fragments: str) -> None:
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


@pytest.fixture(scope="module")
def mosd_frames(mosd_learn) -> list[Cloud]:
    return [read_cloud(mosd_learn / f"learn{n}.pcd") for n in (0, 33)]


def same_cloud(a: Cloud, b: Cloud) -> bool:
    return (a.shape == b.shape and np.array_equal(a.points, b.points, equal_nan=True)
            and np.array_equal(a.labels, b.labels) and np.array_equal(a.colors, b.colors))


@pytest.mark.parametrize("name", BAG_NAMES)
def test_mosd_pointcloud2_round_trip(tmp_path, mosd_frames, name):
    path = tmp_path / name
    with BagWriter(path) as bag:
        for i, cloud in enumerate(mosd_frames):
            bag.write_cloud("/camera/depth_registered/points", cloud, T0 + i * 10**8)
    frames = list(open_frames(path))
    assert len(frames) == len(mosd_frames)
    for frame, cloud in zip(frames, mosd_frames, strict=True):
        assert np.isnan(cloud.points).any() and cloud.labels.any()
        assert same_cloud(frame.cloud, cloud)
    assert [f.stamp_ns for f in frames] == [T0, T0 + 10**8]
    assert [f.timestamp for f in frames] == [0.0, 0.1]


def test_compiled_backprojection_is_numpys(mosd_frames):
    """The bag reader's one-pass kernel gives the points of Intrinsics.backproject bit for
    bit: from uint16 millimetres (either byte order, padded rows) and float metres."""
    from objcat.geometry.backproject import backproject_units

    cloud = mosd_frames[0]
    camera = fit_intrinsics(cloud.points)
    z = cloud.points[..., 2]
    mm = np.where(np.isfinite(z), np.rint(np.nan_to_num(z) * 1000), 0).astype("<u2")
    mm[0, :5] = 65535
    reference = camera.backproject(mm.astype(np.float32) * np.float32(1e-3))
    padded = np.zeros((mm.shape[0], mm.shape[1] + 3), dtype="<u2")
    padded[:, :mm.shape[1]] = mm
    for raw in (mm, mm.astype(">u2"), padded[:, :mm.shape[1]]):
        assert np.array_equal(backproject_units(camera, raw, 1e-3), reference,
                              equal_nan=True)
    metres = z.copy()
    metres[1, :4] = (0.0, -1.0, np.inf, np.nan)
    assert np.array_equal(backproject_units(camera, metres), camera.backproject(metres),
                          equal_nan=True)
    with pytest.raises(InputError, match="does not match"):
        backproject_units(camera, mm[:-1])


@pytest.mark.parametrize("name", BAG_NAMES[:2])
def test_depth_with_camera_info_matches_pcd(tmp_path, mosd_frames, name):
    path = tmp_path / name
    with BagWriter(path) as bag:
        for i, cloud in enumerate(mosd_frames):
            cloud = cloud.with_(intrinsics=fit_intrinsics(cloud.points))
            bag.write_depth("/camera/depth/image_raw", cloud, T0 + i * 10**8,
                            encoding="16UC1" if i == 0 else "32FC1")
    frames = list(BagFrames(path, "/camera/depth/image_raw"))
    for frame, cloud in zip(frames, mosd_frames, strict=True):
        got, want = frame.cloud.points, cloud.points
        valid = np.isfinite(want).all(axis=-1)
        assert np.array_equal(np.isfinite(got).all(axis=-1), valid)
        assert np.abs(got[valid] - want[valid]).max() < 1e-3  # within 1 mm
        assert np.array_equal(frame.cloud.colors, cloud.colors)  # the aligned rgb image
        assert frame.cloud.intrinsics is not None


def test_any_pointcloud2_layout():
    """Fields out of order, padding, row padding, float64 and multi-count fields."""
    from rosbags.typesys import Stores, get_typestore

    types = get_typestore(Stores.ROS2_HUMBLE).types
    h, w = 2, 3
    rng = np.random.default_rng(0)
    layout = np.dtype({"names": ["z", "x", "y", "intensity", "hist"],
                       "formats": ["<f4", "<f4", "<f4", "<f8", ("<u2", (2,))],
                       "offsets": [0, 8, 12, 16, 28], "itemsize": 36})
    records = np.zeros(h * w, dtype=layout)
    for name in "xyz":
        records[name] = rng.normal(size=h * w)
    records["z"][4] = np.nan
    records["intensity"] = rng.normal(size=h * w)
    records["hist"] = rng.integers(0, 1000, size=(h * w, 2))
    rows = np.zeros((h, w * 36 + 4), dtype=np.uint8)  # 4 bytes of row padding
    rows[:, : w * 36] = records.view(np.uint8).reshape(h, w * 36)
    field = types["sensor_msgs/msg/PointField"]
    fields = [field(name=n, offset=o, datatype=d, count=c) for n, o, d, c in (
        ("z", 0, 7, 1), ("x", 8, 7, 1), ("y", 12, 7, 1), ("intensity", 16, 8, 1),
        ("hist", 28, 4, 2))]
    message = types["sensor_msgs/msg/PointCloud2"](
        header=None, height=h, width=w, fields=fields, is_bigendian=False, point_step=36,
        row_step=w * 36 + 4, data=rows.reshape(-1), is_dense=False)
    cloud = pointcloud2_to_cloud(message)
    assert cloud.shape == (h, w)
    want = np.stack([records[a] for a in "xyz"], axis=-1).reshape(h, w, 3)
    assert np.array_equal(cloud.points, want, equal_nan=True)
    assert np.array_equal(cloud.fields["intensity"], records["intensity"].reshape(h, w))
    assert np.array_equal(cloud.fields["hist"], records["hist"].reshape(h, w, 2))


def test_unorganized_cloud_with_normals_and_fields(tmp_path):
    rng = np.random.default_rng(1)
    cloud = Cloud(points=rng.normal(size=(50, 3)), normals=rng.normal(size=(50, 3)),
                  fields={"intensity": rng.random(50).astype(np.float32)})
    with BagWriter(tmp_path / "u.bag") as bag:
        bag.write_cloud("/scan", cloud, T0)
    (frame,) = open_frames(tmp_path / "u.bag")
    assert frame.cloud.shape == (50,)
    assert np.array_equal(frame.cloud.points, cloud.points)
    assert np.array_equal(frame.cloud.normals, cloud.normals)
    assert np.array_equal(frame.cloud.fields["intensity"], cloud.fields["intensity"])


def test_tf_pose_every_start_end(tmp_path, mosd_frames):
    cloud = mosd_frames[0]
    pose = np.eye(4)
    pose[:3, :3] = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]  # optical z forward = world y
    pose[:3, 3] = [0.5, 0.0, 1.2]
    with BagWriter(tmp_path / "tf.bag") as bag:
        for i in range(6):
            bag.write_pose(pose, T0 + i * 10**8)
            bag.write_cloud("/points", cloud, T0 + i * 10**8)
    frames = list(BagFrames(tmp_path / "tf.bag", every=2, start=0.05, end=0.45))
    assert [f.index for f in frames] == [0, 2]  # messages 1..4 in the window, every 2nd
    assert all(f.pose_source == "tf" for f in frames)
    assert np.allclose(frames[0].cloud.pose, pose)


def test_info_lists_topics(capsys, tmp_path, mosd_frames):
    with BagWriter(tmp_path / "b.bag") as bag:
        for i in range(5):
            bag.write_cloud("/points", mosd_frames[0], T0 + i * 10**8)
    code, out, _ = run(capsys, "info", tmp_path / "b.bag", "--json")
    summary = json.loads(out)
    assert code == 0 and summary["messages"] == 5
    (topic,) = summary["topics"]
    assert topic["topic"] == "/points" and topic["count"] == 5
    assert topic["rate_hz"] == pytest.approx(10.0)


def test_missing_topic_lists_the_topics(capsys, tmp_path, mosd_frames):
    with BagWriter(tmp_path / "b.bag") as bag:
        bag.write_cloud("/points", mosd_frames[0], T0)
    code, _, err = run(capsys, "segment", tmp_path / "b.bag", "--topic", "/camera/depth",
                       "--out", tmp_path / "o")
    assert_clear_error(code, err, "b.bag", "no topic '/camera/depth'",
                       "/points (PointCloud2)")


def test_depth_without_camera_info_asks_for_intrinsics(capsys, tmp_path, mosd_frames):
    from rosbags.typesys import Stores, get_typestore

    from objcat.io.bags import IMAGE, depth_image_message

    cloud = mosd_frames[0]
    with BagWriter(tmp_path / "d.bag") as bag:
        message = depth_image_message(cloud.points[..., 2], get_typestore(Stores.ROS1_NOETIC),
                                      T0, "camera")
        bag.write("/depth/image", message, IMAGE, T0)
    code, _, err = run(capsys, "segment", tmp_path / "d.bag", "--out", tmp_path / "o")
    assert_clear_error(code, err, "d.bag", "no CameraInfo", "--intrinsics")
    camera = fit_intrinsics(cloud.points)
    (tmp_path / "cam.json").write_text(camera.to_json())
    frames = list(BagFrames(tmp_path / "d.bag", intrinsics=read_intrinsics(
        tmp_path / "cam.json")))
    assert len(frames) == 1 and frames[0].cloud.n_valid == cloud.n_valid


@pytest.mark.parametrize("name", ["full.bag", "full.mcap"])
def test_truncated_bag_keeps_the_frames_before(capsys, tmp_path, mosd_frames, name):
    """A recording cut short: ROS 1 loses its index (written last), MCAP its footer."""
    with BagWriter(tmp_path / name) as bag:
        for i in range(6):
            bag.write_cloud("/points", mosd_frames[i % 2], T0 + i * 10**8)
    storage = tmp_path / name
    if storage.is_dir():  # a ROS 2 bag folder: cut its storage file, as a killed recorder
        storage = next(storage.glob("*.mcap"))
    data = storage.read_bytes()
    cut = tmp_path / ("cut" + storage.suffix)
    cut.write_bytes(data[: len(data) * 6 // 10])
    out = tmp_path / "seg"
    code, _, err = run(capsys, "segment", cut, "--out", out, "--png-every", "0")
    assert_clear_error(code, err, cut.name, "truncated or corrupt after 3 frame(s)",
                       "the frames before were processed")
    lines = (out / "cut_planes.jsonl").read_text().splitlines()
    assert [json.loads(line)["index"] for line in lines] == [0, 1, 2]


def test_not_a_bag(tmp_path):
    (tmp_path / "x.bag").write_bytes(b"hello")
    with pytest.raises(InputError, match="not a readable ROS bag"):
        summarise_bag(tmp_path / "x.bag")


def test_simulate_format_bag_matches_the_pcd_frames(tmp_path, capsys):
    args = ["simulate", "arena", "--scenes", "2", "--seed", "3", "--json"]
    assert main([*args, "--out", str(tmp_path / "pcd")]) == 0
    assert main([*args, "--format", "bag", "--out", str(tmp_path / "sim.bag")]) == 0
    capsys.readouterr()
    frames = list(BagFrames(tmp_path / "sim.bag", "/camera/depth/points"))
    depth = list(BagFrames(tmp_path / "sim.bag", "/camera/depth/image_raw"))
    assert len(frames) == len(depth) == 2
    for k, (frame, image) in enumerate(zip(frames, depth, strict=True)):
        cloud = read_cloud(tmp_path / "pcd" / f"scene_{k:04d}.pcd")
        record = json.loads((tmp_path / "pcd" / f"scene_{k:04d}.json").read_text())
        assert same_cloud(frame.cloud, cloud)
        assert frame.pose_source == "tf"
        assert np.allclose(frame.cloud.pose, record["camera"]["pose"], atol=1e-9)
        valid = cloud.valid
        assert np.array_equal(image.cloud.valid, valid)
        assert np.abs(image.cloud.points[valid] - cloud.points[valid]).max() < 1e-3


def test_imu_orientation_gives_the_rotation_without_tf(tmp_path, mosd_frames):
    from scipy.spatial.transform import Rotation

    from objcat.io.bags import IMU

    rotation = Rotation.from_euler("x", -110, degrees=True)  # looking down at the floor
    x, y, z, w = rotation.as_quat()
    with BagWriter(tmp_path / "imu.bag") as bag:
        types = bag.typestore.types
        imu = types[IMU](
            header=types["std_msgs/msg/Header"](
                seq=0, stamp=types["builtin_interfaces/msg/Time"](sec=1, nanosec=0),
                frame_id="camera"),
            orientation=types["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
            orientation_covariance=np.zeros(9), angular_velocity=types[
                "geometry_msgs/msg/Vector3"](x=0, y=0, z=0),
            angular_velocity_covariance=np.zeros(9), linear_acceleration=types[
                "geometry_msgs/msg/Vector3"](x=0, y=0, z=9.81),
            linear_acceleration_covariance=np.zeros(9))
        bag.write("/imu", imu, IMU, T0)
        bag.write_cloud("/points", mosd_frames[0], T0 + 10**7)
    (frame,) = BagFrames(tmp_path / "imu.bag")
    assert frame.pose_source == "imu"
    assert np.allclose(frame.cloud.pose[:3, :3], rotation.as_matrix())
    assert np.allclose(frame.cloud.pose[:3, 3], 0)


def test_scene_streams_a_simulated_bag(tmp_path, capsys):
    """objcat scene on a bag: one JSON line per frame with its timestamp, a picture every
    N frames, the robot's camera height from the tf pose."""
    assert main(["simulate", "home", "--scenes", "3", "--seed", "5", "--format", "bag",
                 "--out", str(tmp_path / "sim.bag"), "--json"]) == 0
    capsys.readouterr()
    out = tmp_path / "run"
    code, stdout, _ = run(capsys, "scene", tmp_path / "sim.bag", "--topic",
                          "/camera/depth/points", "--out", out, "--png-every", "2", "--json")
    summary = json.loads(stdout)
    assert code == 0 and summary["frames"] == 3 and summary["frames_per_second"] > 0
    lines = [json.loads(line) for line in (out / "detections.jsonl").read_text().splitlines()]
    assert [line["timestamp"] for line in lines] == [0.0, 0.1, 0.2]
    assert all(line["supports"] >= 1 for line in lines)
    assert sorted(p.name for p in out.glob("*.png")) == ["frame000000.png", "frame000002.png"]
