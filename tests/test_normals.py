"""Normals and curvature: image-space (organized) and kNN PCA (unorganized)."""

from __future__ import annotations

import numpy as np
import pytest
from scenes import FACE_X, FACE_Z, FLOOR, box_on_floor

from objcat.camera import Intrinsics
from objcat.errors import InputError
from objcat.geometry.normals import knn_normals, organized_normals, organized_surfels_and_curvature

CAMERA = Intrinsics(320, 240, 262.5, 262.5, 159.5, 119.5)


def angles_deg(normals: np.ndarray, truth: np.ndarray) -> np.ndarray:
    dots = normals @ truth if truth.ndim == 1 else np.einsum("ij,ij->i", normals, truth)
    return np.degrees(np.arccos(np.clip(dots, -1.0, 1.0)))


def test_organized_normals_of_noisy_box_scene_match_truth():
    cloud, truth = box_on_floor(noise=0.0012)
    normals, curvature = organized_normals(cloud.points)
    labels = cloud.labels
    for label in (FLOOR, FACE_X, FACE_Z):
        n = normals[labels == label]
        n = n[np.isfinite(n).all(axis=1)]
        assert len(n) > 1000
        err = angles_deg(n, truth[label])  # sign included: they face the sensor
        assert np.median(err) < 5.0, label
    assert np.nanmedian(curvature[labels == FLOOR]) < 0.02


def test_normals_face_the_sensor_and_are_unit():
    cloud, _ = box_on_floor()
    normals, _ = organized_normals(cloud.points)
    ok = np.isfinite(normals).all(axis=-1)
    assert np.allclose(np.linalg.norm(normals[ok], axis=1), 1.0, atol=1e-5)
    assert (np.einsum("ij,ij->i", normals[ok], cloud.points[ok]) < 0).all()


def test_no_normals_across_a_depth_jump():
    # a wall at 1 m on the left half, one at 2 m on the right: exact, no noise
    depth = np.where(np.arange(CAMERA.width)[None, :] < 160, 1.0, 2.0)
    depth = np.broadcast_to(depth, (CAMERA.height, CAMERA.width))
    points = CAMERA.backproject(depth)
    normals, curvature = organized_normals(points)
    ok = np.isfinite(normals).all(axis=-1)
    assert ok[:, 150:170].all()  # one-sided differences at the jump, not across it
    assert np.allclose(normals[ok], [0, 0, -1], atol=1e-4)
    assert np.nanmax(curvature) < 1e-6


def test_curvature_is_higher_on_a_sphere_than_on_a_plane():
    v, u = np.mgrid[0:CAMERA.height, 0:CAMERA.width]
    rays = np.stack([(u - CAMERA.cx) / CAMERA.fx, (v - CAMERA.cy) / CAMERA.fy,
                     np.ones(u.shape)], axis=-1)
    centre, radius = np.array([0.0, 0.0, 1.0]), 0.3
    a = (rays**2).sum(-1)
    b = -2 * rays @ centre
    disc = b**2 - 4 * a * (centre @ centre - radius**2)
    with np.errstate(invalid="ignore"):
        t = (-b - np.sqrt(disc)) / (2 * a)
    depth = np.where(disc > 0, t, 0.0)
    points = CAMERA.backproject(depth)
    normals, curvature = organized_normals(points)
    inner = np.linalg.norm(rays[..., :2] * depth[..., None], axis=-1) < 0.2
    inner &= np.isfinite(normals).all(axis=-1)
    radial = points[inner] - centre
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    assert np.median(angles_deg(normals[inner], radial)) < 2.0
    assert np.nanmedian(curvature[inner]) > 1e-4


def test_knn_normals_on_unorganized_points():
    cloud, truth = box_on_floor()
    flat = cloud.select(cloud.labels == FLOOR)
    rng = np.random.default_rng(1)
    pts = flat.points[rng.permutation(flat.size)[:20000]]
    normals, curvature = knn_normals(pts, k=16)
    assert np.median(angles_deg(normals, truth[FLOOR])) < 5.0
    assert (np.einsum("ij,ij->i", normals, pts) < 0).all()
    assert curvature.shape == (len(pts),) and np.nanmax(curvature) <= 1 / 3 + 1e-6


def test_knn_normals_keep_nan_points_nan():
    pts = np.array([[0, 0, 1], [0.01, 0, 1], [0, 0.01, 1], [0.01, 0.01, 1], [np.nan] * 3])
    normals, _ = knn_normals(pts, k=3)
    assert np.isnan(normals[-1]).all() and np.isfinite(normals[:-1]).all()


@pytest.mark.parametrize("kwargs", [{"min_px": 0}, {"max_px": 1, "min_px": 2},
                                    {"scale_per_m": -1.0}, {"max_depth_change": 0.0}])
def test_bad_normal_parameters_are_input_errors(kwargs):
    with pytest.raises(InputError):
        organized_normals(np.zeros((4, 4, 3), np.float32), **kwargs)


@pytest.mark.parametrize("band", [0, 2])
def test_other_sample_bands_also_match_truth(band):
    # the presets' band 1 runs an unrolled loop; other bands run the general one
    cloud, truth = box_on_floor(noise=0.0012)
    normals, _ = organized_normals(cloud.points, band=band)
    for label in (FLOOR, FACE_X, FACE_Z):
        n = normals[cloud.labels == label]
        n = n[np.isfinite(n).all(axis=1)]
        assert len(n) > 1000
        assert np.median(angles_deg(n, truth[label])) < 5.0, label


def test_compact_curvature_plane_is_the_surfel_channel():
    cloud, _ = box_on_floor(noise=0.0012)
    surfels, curvature = organized_surfels_and_curvature(cloud.points)
    assert curvature.shape == (surfels.shape[0] * surfels.shape[1],)
    np.testing.assert_array_equal(curvature, surfels[..., 6].ravel())
    assert np.isnan(surfels[0]).all() and np.isnan(surfels[:, -1]).all()  # invalid border
