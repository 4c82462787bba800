"""PLY, depth PNG and NPZ through read_cloud / write_cloud: round trips, interop with
Open3D, and clear errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from objcat.camera import Intrinsics
from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.io.clouds import read_cloud, write_cloud
from objcat.io.files import read_intrinsics
from objcat.io.ply import FORMATS, encode_ply

CAMERA = Intrinsics(64, 48, 52.5, 52.5, 31.5, 23.5)


def rich_cloud(shape=(57,), seed=1) -> Cloud:
    """Every attribute type objcat carries, NaN holes included."""
    rng = np.random.default_rng(seed)
    points = rng.normal(size=shape + (3,)).astype(np.float32)
    points.reshape(-1, 3)[::7] = np.nan
    normals = rng.normal(size=shape + (3,)).astype(np.float32)
    return Cloud(
        points=points,
        colors=rng.integers(0, 256, shape + (3,), dtype=np.uint8),
        labels=rng.integers(0, 2**32 - 1, shape, dtype=np.uint32),
        normals=normals / np.linalg.norm(normals, axis=-1, keepdims=True),
        fields={"intensity": rng.random(shape, dtype=np.float32),
                "ring": rng.integers(-100, 100, shape).astype(np.int16),
                "t": rng.random(shape),
                "flags": rng.integers(0, 255, shape).astype(np.uint8),
                "hist": rng.random(shape + (4,)).astype(np.float32)},
        pose=np.array([[0, -1, 0, 1.5], [1, 0, 0, -2], [0, 0, 1, 0.25], [0, 0, 0, 1.0]]),
    )


def assert_same(a: Cloud, b: Cloud) -> None:
    assert a.shape == b.shape
    assert np.array_equal(a.points, b.points, equal_nan=True)
    for name in ("colors", "labels"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert (a.normals is None) == (b.normals is None)
    if a.normals is not None:
        assert np.array_equal(a.normals, b.normals, equal_nan=True)
    assert list(a.fields) == list(b.fields)
    for name, value in a.fields.items():
        assert b.fields[name].dtype == value.dtype, name
        assert np.array_equal(b.fields[name], value), name
    assert np.allclose(a.pose, b.pose)
    assert a.intrinsics == b.intrinsics


@pytest.mark.parametrize(("suffix", "encoding"),
                         [(".ply", f) for f in FORMATS] + [(".npz", None), (".pcd", None)])
def test_round_trip_every_field_type(tmp_path, encoding, suffix):
    cloud = rich_cloud()
    options = {"encoding": encoding} if encoding else {}
    write_cloud(cloud, tmp_path / f"x{suffix}", **options)
    assert_same(cloud, read_cloud(tmp_path / f"x{suffix}"))


@pytest.mark.parametrize("suffix", [".ply", ".npz"])
def test_round_trip_keeps_organized_layout_and_intrinsics(tmp_path, suffix):
    cloud = rich_cloud((48, 64)).with_(intrinsics=CAMERA)
    write_cloud(cloud, tmp_path / f"x{suffix}")
    back = read_cloud(tmp_path / f"x{suffix}")
    assert back.is_organized
    assert_same(cloud, back)


def test_ply_round_trip_of_real_scene(mosd_learn, tmp_path):
    cloud = read_cloud(mosd_learn / "learn3.pcd")
    write_cloud(cloud, tmp_path / "x.ply")
    assert_same(cloud, read_cloud(tmp_path / "x.ply"))


@pytest.mark.parametrize("encoding", ["ascii", "binary_little_endian"])
def test_open3d_reads_our_ply(tmp_path, encoding):
    import open3d as o3d

    cloud = rich_cloud()
    write_cloud(cloud, tmp_path / "x.ply", encoding=encoding)
    theirs = o3d.t.io.read_point_cloud(str(tmp_path / "x.ply"))
    assert np.array_equal(theirs.point.positions.numpy(), cloud.points, equal_nan=True)
    assert np.array_equal(theirs.point.colors.numpy(), cloud.colors)
    assert np.array_equal(theirs.point.normals.numpy(), cloud.normals)


@pytest.mark.parametrize("ascii_", [True, False])
def test_we_read_open3d_ply(tmp_path, ascii_):
    import open3d as o3d

    rng = np.random.default_rng(3)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(rng.normal(size=(40, 3))))
    pcd.colors = o3d.utility.Vector3dVector(rng.integers(0, 256, (40, 3)) / 255.0)
    pcd.normals = o3d.utility.Vector3dVector(rng.normal(size=(40, 3)))
    o3d.io.write_point_cloud(str(tmp_path / "o.ply"), pcd, write_ascii=ascii_)
    cloud = read_cloud(tmp_path / "o.ply")
    assert np.allclose(cloud.points, np.asarray(pcd.points), atol=1e-6)
    assert np.array_equal(cloud.colors, np.rint(np.asarray(pcd.colors) * 255))
    assert np.allclose(cloud.normals, np.asarray(pcd.normals), atol=1e-6)


def test_ply_with_faces_before_vertices_and_unknown_properties(tmp_path):
    # A foreign layout: a list element first, float colours, an extra property.
    header = (b"ply\nformat binary_little_endian 1.0\nelement face 2\n"
              b"property list uchar int vertex_indices\nelement vertex 2\nproperty double x\n"
              b"property double y\nproperty double z\nproperty float red\nproperty float green\n"
              b"property float blue\nproperty ushort confidence\nend_header\n")
    faces = bytes([3]) + np.array([0, 1, 1], "<i4").tobytes()
    faces += bytes([4]) + np.array([0, 1, 1, 0], "<i4").tobytes()
    vertices = np.array([(1, 2, 3, 1.0, 0.5, 0.0, 7), (4, 5, 6, 0.0, 0.0, 1.0, 9)],
                        dtype=[("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("r", "<f4"),
                               ("g", "<f4"), ("b", "<f4"), ("c", "<u2")])
    (tmp_path / "f.ply").write_bytes(header + faces + vertices.tobytes())
    cloud = read_cloud(tmp_path / "f.ply")
    assert np.array_equal(cloud.points, [[1, 2, 3], [4, 5, 6]])
    assert np.array_equal(cloud.colors, [[255, 128, 0], [0, 0, 255]])
    assert np.array_equal(cloud.fields["confidence"], [7, 9])


@pytest.mark.parametrize("damage", ["truncate", "format", "no_x", "bad_number"])
def test_bad_ply_is_a_clear_error(tmp_path, damage):
    data = encode_ply(rich_cloud(), "ascii" if damage == "bad_number" else
                      "binary_little_endian")
    data = {"truncate": lambda d: d[: len(d) - 10],
            "format": lambda d: d.replace(b"binary_little_endian", b"binary_middle_endian"),
            "no_x": lambda d: d.replace(b"float x\n", b"float q\n"),
            "bad_number": lambda d: d[:-20] + b"abc" + d[-17:]}[damage](data)
    (tmp_path / "bad.ply").write_bytes(data)
    with pytest.raises(InputError, match="bad.ply"):
        read_cloud(tmp_path / "bad.ply")


# ----------------------------------------------------------------- depth images

def depth_cloud(seed=0) -> Cloud:
    """Depth in whole millimetres, so the 16-bit PNG holds it exactly; some holes."""
    rng = np.random.default_rng(seed)
    depth = rng.integers(500, 4000, (CAMERA.height, CAMERA.width)) / 1000.0
    depth[rng.random(depth.shape) < 0.1] = 0
    return Cloud(points=CAMERA.backproject(depth), intrinsics=CAMERA)


def test_depth_png_round_trip_with_sidecar(tmp_path):
    cloud = depth_cloud()
    write_cloud(cloud, tmp_path / "frame.png")
    assert read_intrinsics(tmp_path / "frame.json") == CAMERA
    image = np.asarray(Image.open(tmp_path / "frame.png"))
    assert image.dtype == np.uint16
    expected_mm = np.rint(np.nan_to_num(cloud.points[..., 2]) * 1000)
    assert np.array_equal(image, expected_mm)
    back = read_cloud(tmp_path / "frame.png")
    assert back.intrinsics == CAMERA and back.is_organized
    assert np.array_equal(back.valid, cloud.valid)
    assert np.allclose(back.points, cloud.points, equal_nan=True, atol=1e-6)


def test_depth_png_with_explicit_intrinsics_file(tmp_path):
    mm = np.full((CAMERA.height, CAMERA.width), 1500, np.uint16)
    mm[0, 0] = 0
    Image.fromarray(mm).save(tmp_path / "d.png")
    (tmp_path / "cam.json").write_text(CAMERA.to_json())
    cloud = read_cloud(tmp_path / "d.png", intrinsics=tmp_path / "cam.json")
    assert cloud.n_valid == mm.size - 1
    # The principal point's ray (pixel (cy, cx) rounded) points almost straight ahead.
    assert np.allclose(cloud.points[24, 32], [0.5 / 52.5 * 1.5, 0.5 / 52.5 * 1.5, 1.5])


def test_depth_png_needs_intrinsics(tmp_path):
    Image.fromarray(np.ones((4, 4), np.uint16)).save(tmp_path / "d.png")
    with pytest.raises(InputError, match=r"d.png.*needs intrinsics.*d.json"):
        read_cloud(tmp_path / "d.png")


def test_depth_png_size_must_match_intrinsics(tmp_path):
    Image.fromarray(np.ones((4, 4), np.uint16)).save(tmp_path / "d.png")
    (tmp_path / "d.json").write_text(CAMERA.to_json())
    with pytest.raises(InputError, match="4 x 4 but the intrinsics are 64 x 48"):
        read_cloud(tmp_path / "d.png")


def test_colour_png_is_not_a_depth_image(tmp_path):
    Image.fromarray(np.zeros((48, 64, 3), np.uint8)).save(tmp_path / "c.png")
    (tmp_path / "c.json").write_text(CAMERA.to_json())
    with pytest.raises(InputError, match="not a 16-bit depth image"):
        read_cloud(tmp_path / "c.png")


def test_writing_depth_needs_intrinsics_and_range(tmp_path):
    cloud = depth_cloud()
    with pytest.raises(InputError, match="intrinsics"):
        write_cloud(cloud.with_(intrinsics=None), tmp_path / "a.png")
    far = cloud.points.copy()
    far[0, 0] = [0, 0, 70.0]
    with pytest.raises(InputError, match="16-bit"):
        write_cloud(cloud.with_(points=far), tmp_path / "b.png")
    assert not (tmp_path / "a.png").exists() and not (tmp_path / "b.png").exists()


def test_intrinsics_attach_to_an_organized_cloud(mosd_learn, tmp_path):
    kinect = Intrinsics(640, 480, 525.0, 525.0, 319.5, 239.5)
    path = tmp_path / "k.json"
    path.write_text(kinect.to_json())
    cloud = read_cloud(mosd_learn / "learn3.pcd", intrinsics=path)
    assert cloud.intrinsics == kinect
    with pytest.raises(InputError, match="640 x 480 but the intrinsics are 64 x 48"):
        read_cloud(mosd_learn / "learn3.pcd", intrinsics=CAMERA)


def test_unknown_suffix_and_missing_file(tmp_path):
    with pytest.raises(InputError, match=r"x.xyz.*unknown point-cloud format"):
        read_cloud(tmp_path / "x.xyz")
    with pytest.raises(InputError, match=r"gone.ply: no such file"):
        read_cloud(tmp_path / "gone.ply")


def test_intrinsics_json_in_ply_comment_is_plain_json(tmp_path):
    write_cloud(rich_cloud((48, 64)).with_(intrinsics=CAMERA), tmp_path / "x.ply")
    header = (tmp_path / "x.ply").read_bytes().split(b"end_header")[0].decode()
    line = next(x for x in header.splitlines() if "objcat intrinsics" in x)
    assert json.loads(line.split("intrinsics ", 1)[1])["fx"] == 52.5
