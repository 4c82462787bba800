"""Stereo: simulator-rendered textured pairs through OpenCV SGBM give depth whose error
matches the stereo noise model; ``objcat stereo`` writes the cloud; ``objcat scene`` finds
the mug on a simulated table seen by the stereo pair."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image
from scipy import ndimage

from objcat.cli import main
from objcat.errors import InputError
from objcat.io import read_cloud
from objcat.scenes.shapes import box
from objcat.sensors.noise import depth_edges
from objcat.sensors.presets import get_sensor
from objcat.sensors.simulator import look_at
from objcat.sensors.stereo import (
    MatcherParams,
    StereoCalibration,
    render_stereo_pair,
    sgbm_disparity,
)

SENSOR = get_sensor("stereo")
CALIB = StereoCalibration(SENSOR.intrinsics, SENSOR.noise.baseline)


def home_scene_pair(seed: int):
    """Scene 0 of the simulator's home family for ``seed``, as a textured stereo pair
    (benchmarks/stereo.py reports seeds 1-5; the test uses another)."""
    from objcat.scenes.generate import CONFIGS, generate_scene, scene_rng

    scene = generate_scene(CONFIGS["home"], SENSOR, scene_rng(seed, 0))
    meshes = [p.mesh for p in scene.objects] + [scene.room]
    return render_stereo_pair(meshes, CALIB, scene.camera_pose, seed=seed)


@pytest.fixture(scope="module")
def scene_pair():
    return home_scene_pair(8)


def test_depth_error_matches_the_stereo_noise_model(scene_pair):
    left, right, z = scene_pair
    params = MatcherParams()
    d = sgbm_disparity(left, right, params)
    fb = CALIB.focal_baseline
    edges = ndimage.binary_dilation(depth_edges(z), iterations=3)
    with np.errstate(invalid="ignore"):
        wanted = np.isfinite(z) & (z >= 1.0) & (z <= 2.0) & ~edges
    wanted[:, : params.num_disparities] = False
    matched = wanted & np.isfinite(d)
    assert matched.sum() > 0.9 * wanted.sum() > 10_000
    error = d[matched] - fb / z[matched]
    good = np.abs(error) <= 1.0
    assert good.mean() > 0.98  # few mismatches
    z_true = z[matched][good]
    z_error = fb / d[matched][good] - z_true
    model = z_true**2 * SENSOR.noise.sigma_disparity / fb
    ratio = np.sqrt(np.mean(z_error**2) / np.mean(model**2))
    assert 0.8 < ratio < 1.2, ratio


def test_cli_stereo_writes_the_cloud(tmp_path, scene_pair, capsys):
    left, right, z = scene_pair
    Image.fromarray(left).save(tmp_path / "left.png")
    Image.fromarray(right).save(tmp_path / "right.png")
    (tmp_path / "calib.json").write_text(CALIB.to_json())
    code = main(["stereo", str(tmp_path / "left.png"), str(tmp_path / "right.png"),
                 "--calib", str(tmp_path / "calib.json"), "--out",
                 str(tmp_path / "pair.pcd"), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["valid_fraction"] > 0.6
    cloud = read_cloud(tmp_path / "pair.pcd")
    assert cloud.shape == (480, 640)
    both = np.isfinite(cloud.points[..., 2]) & np.isfinite(z)
    fb = CALIB.focal_baseline  # compare in disparity, where the error does not grow with z
    assert np.median(np.abs(fb / cloud.points[..., 2][both] - fb / z[both])) < 0.3


def test_bad_calibration_is_one_clear_error(tmp_path, capsys):
    (tmp_path / "calib.json").write_text('{"fx": 500}')
    Image.fromarray(np.zeros((4, 4), np.uint8)).save(tmp_path / "l.png")
    code = main(["stereo", str(tmp_path / "l.png"), str(tmp_path / "l.png"), "--calib",
                 str(tmp_path / "calib.json"), "--out", str(tmp_path / "o.pcd")])
    err = capsys.readouterr().err
    assert code == 2 and "calib.json" in err and "baseline" in err
    with pytest.raises(InputError, match="multiple of 16"):
        MatcherParams(num_disparities=100)


@pytest.mark.slow
def test_scene_finds_the_mug_on_a_stereo_table(tmp_path, capsys):
    """The simulated counterpart of ../shared/data/pcl/table_scene_mug_stereo_textured.pcd:
    a table with a mug seen from 0.75 m, matched by SGBM, then objcat scene with a model
    database (one procedural model per class)."""
    from objcat.scenes.objects import make_object
    from objcat.shape.classes import load_class_table
    from objcat.shape.database import BuildConfig, build
    from objcat.shape.sources import procedural_models

    rng = np.random.default_rng(7)
    table, mug = make_object("table", rng), make_object("mug", rng)
    h = table.params["height"]
    place = np.eye(4)
    if table.params["shape"] == "rectangular":
        place[:3, 3] = [-table.params["depth"] / 2, -table.params["length"] / 2, 0]
    on_top = np.eye(4)
    on_top[2, 3] = h
    meshes = [table.mesh.transformed(place), mug.mesh.transformed(on_top),
              box((-3, -3, -0.02), (3, 3, 0))]
    left, right, _ = render_stereo_pair(meshes, CALIB, look_at((-0.75, 0.1, h + 0.45),
                                                               (0, 0, h + 0.04)), seed=7)
    Image.fromarray(left).save(tmp_path / "left.png")
    Image.fromarray(right).save(tmp_path / "right.png")
    (tmp_path / "calib.json").write_text(CALIB.to_json())
    assert main(["stereo", str(tmp_path / "left.png"), str(tmp_path / "right.png"),
                 "--calib", str(tmp_path / "calib.json"), "--out",
                 str(tmp_path / "pair.pcd")]) == 0
    db = tmp_path / "models.db"
    for _ in build(db, procedural_models(["mug", "cup", "bowl", "cereal_box", "bottle"], 1,
                                         seed=0), load_class_table(), BuildConfig()):
        pass
    capsys.readouterr()
    assert main(["scene", str(tmp_path / "pair.pcd"), "--db", str(db), "--out",
                 str(tmp_path / "out"), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    mugs = [d for d in result["detections"] if d["class"] in ("mug", "cup")]
    assert len(mugs) == 1
    table_plane = next(p for p in result["support_planes"] if p["id"] == mugs[0]["support"])
    assert abs(abs(table_plane["offset"]) - 0.45) < 0.05  # the table top, not the floor


def test_folder_of_pairs_streams_like_depth(tmp_path, scene_pair, capsys):
    left, right, _ = scene_pair
    for side, image in (("left", left), ("right", right)):
        (tmp_path / side).mkdir()
        for name in ("000", "001"):
            Image.fromarray(image).save(tmp_path / side / f"{name}.png")
    (tmp_path / "calib.json").write_text(CALIB.to_json())
    code = main(["segment", str(tmp_path), "--preset", "stereo", "--out",
                 str(tmp_path / "out"), "--png-every", "0", "--json"])
    assert code == 0 and json.loads(capsys.readouterr().out)["frames"] == 2
    lines = (tmp_path / "out" / f"{tmp_path.name}_planes.jsonl").read_text().splitlines()
    assert [json.loads(line)["frame"] for line in lines] == ["000", "001"]
    assert all(json.loads(line)["planes"] for line in lines)


@pytest.mark.parametrize("name", ["pairs.bag", "pairs.mcap"])
def test_bag_of_pairs_streams_like_depth(tmp_path, scene_pair, capsys, name):
    """Left/right Image topics with their CameraInfos (baseline from the right one's P[3]),
    written by the rosbags writer into a ROS 1 and a ROS 2 bag, come back as the clouds
    of the pairs, paired by header stamp whichever image was recorded first."""
    from objcat.io.bags import IMAGE, BagWriter, colour_image_message
    from objcat.sensors.recordings import open_frames
    from objcat.sensors.stereo import stereo_cloud

    left, right, _ = scene_pair
    t0 = 1_700_000_000 * 10**9
    path = tmp_path / name
    with BagWriter(path) as bag:
        bag.write_stereo("/stereo", left, right, CALIB.intrinsics, CALIB.baseline, t0)
        late = t0 + 10**8  # its right image 50 ms later: no pair, skipped
        bag.write("/stereo/left/image_rect",
                  colour_image_message(left, bag.typestore, late, "camera"), IMAGE, late)
        bag.write("/stereo/right/image_rect",
                  colour_image_message(right, bag.typestore, late + 5 * 10**7, "camera"),
                  IMAGE, late + 5 * 10**7)
        first = t0 + 2 * 10**8  # the right image recorded before the left one
        bag.write("/stereo/right/image_rect",
                  colour_image_message(right, bag.typestore, first, "camera"), IMAGE, first)
        bag.write("/stereo/left/image_rect",
                  colour_image_message(left, bag.typestore, first, "camera"), IMAGE, first)
    frames = list(open_frames(path))
    assert [f.index for f in frames] == [0, 2]
    want = stereo_cloud(left, right, CALIB)
    valid = np.isfinite(want.points[..., 2])
    assert valid.mean() > 0.5
    for frame in frames:
        assert frame.cloud.intrinsics == CALIB.intrinsics
        got = frame.cloud.points
        assert np.array_equal(np.isfinite(got[..., 2]), valid)
        assert np.allclose(got[valid], want.points[valid], rtol=1e-6, atol=0)
    code = main(["segment", str(path), "--topic", "/stereo/left/image_rect", "--right-topic",
                 "/stereo/right/image_rect", "--preset", "stereo", "--every", "2",
                 "--out", str(tmp_path / "out"), "--png-every", "0", "--json"])
    assert code == 0 and json.loads(capsys.readouterr().out)["frames"] == 2


def test_bag_of_pairs_bad_input(tmp_path, capsys):
    from objcat.io.bags import IMAGE, BagFrames, BagWriter, colour_image_message

    grey = np.zeros((8, 16), np.uint8)
    camera = CALIB.intrinsics.scaled(0.025)
    path = tmp_path / "pairs.bag"
    with BagWriter(path) as bag:
        bag.write_stereo("/stereo", grey, grey, camera, 0.1, 0)
    with pytest.raises(InputError, match="stereo pair: open it with"):
        BagFrames(path)  # the io layer has no matcher
    bare = tmp_path / "bare.bag"
    with BagWriter(bare) as bag:
        for side in ("left", "right"):
            bag.write(f"/stereo/{side}/image_rect",
                      colour_image_message(grey, bag.typestore, 0, "camera"), IMAGE, 0)
    code = main(["segment", str(bare), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "bare.bag" in err and "need a CameraInfo each" in err
    code = main(["segment", str(path), "--right-topic", "/nope", "--out",
                 str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "'/nope' is not an Image topic" in err and "/stereo/left" in err
