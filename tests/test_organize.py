"""Organizing unorganized clouds from intrinsics, on real and constructed data."""

from __future__ import annotations

import numpy as np
import pytest

from objcat.camera import Intrinsics
from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.io.pcd import read_pcd
from objcat.sensors.organize import organize, virtual_intrinsics

KINECT = Intrinsics(640, 480, 525.0, 525.0, 319.5, 239.5)
SMALL = Intrinsics(8, 6, 10.0, 10.0, 3.5, 2.5)


def test_real_kinect_scene_goes_back_to_its_pixels(mosd_learn):
    """mOSD was recorded with the Kinect's default intrinsics: the valid points of a scene,
    shuffled and organized again, land exactly in the pixels they came from."""
    cloud = read_pcd(mosd_learn / "learn7.pcd")
    order = np.random.default_rng(0).permutation(cloud.n_valid)
    shuffled = cloud.select(cloud.valid).select(order)
    again = organize(shuffled, KINECT)
    assert again.shape == (480, 640) and again.intrinsics == KINECT
    assert np.array_equal(again.valid, cloud.valid)
    assert np.array_equal(again.points, cloud.points, equal_nan=True)
    assert np.array_equal(again.labels, np.where(cloud.valid, cloud.labels, 0))
    assert np.array_equal(again.colors[again.valid], cloud.colors[cloud.valid])


def test_nearest_point_wins_a_pixel():
    ray = np.array([0.15, 0.05, 1.0])  # through the centre of pixel (row 3, col 5)
    points = np.array([ray * 3.0, ray * 1.2, ray * 2.0], dtype=np.float32)
    cloud = Cloud(points=points, labels=np.array([1, 2, 3]),
                  fields={"w": np.array([0.5, 0.25, 0.75], np.float32)})
    out = organize(cloud, SMALL)
    assert out.n_valid == 1
    (row, col), = np.argwhere(out.valid)
    assert (row, col) == (3, 5)
    assert out.labels[row, col] == 2 and out.fields["w"][row, col] == 0.25
    assert np.isnan(out.fields["w"][0, 0]) and out.labels[0, 0] == 0


def test_points_behind_or_outside_are_dropped():
    points = np.array([[0, 0, -1.0], [10, 0, 1.0], [0, 0, np.nan], [0, 0, 1.0]], np.float32)
    out = organize(Cloud(points=points), SMALL)
    assert out.n_valid == 1
    assert np.array_equal(out.valid_points(), [[0, 0, 1.0]])


def test_virtual_camera_sees_every_point(data_dir):
    cloud = read_pcd(data_dir / "pcl" / "region_growing_tutorial.pcd")
    camera = virtual_intrinsics(cloud.flat(), width=320)
    out = organize(cloud, camera)
    assert camera.width == 320
    # Every point projects into the image (none dropped for being outside); pixels
    # shared by several points keep one each.
    u, v = camera.project(cloud.valid_points())
    assert u.min() >= -0.5 and u.max() < 320 - 0.5 + 1e-6
    assert v.min() >= -0.5 and v.max() < camera.height - 0.5 + 1e-6
    assert 0 < out.n_valid <= cloud.n_valid


def test_virtual_camera_needs_points_in_front():
    with pytest.raises(InputError, match="in front"):
        virtual_intrinsics(np.array([[0, 0, -1.0]]))
