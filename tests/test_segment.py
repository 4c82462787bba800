"""Plane segmentation on simulated frames with exact ground truth, and its API contract."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from scenes import FACE_X, FACE_Z, FLOOR, TOP, box_on_floor

from objcat.cli import main
from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.geometry.plane import hull_measures, plane_from_points
from objcat.geometry.plane_attributes import hull_measures_fast, planes_from_labels
from objcat.io import read_cloud, write_cloud
from objcat.segment import (
    KINECT_FAR_PARAMS,
    KINECT_PARAMS,
    STEREO_PARAMS,
    SegmentationParams,
    segment_planes,
)


@pytest.fixture(scope="module")
def box_scene():
    cloud, normals = box_on_floor(seed=3)
    return cloud, normals, segment_planes(cloud, scene=7)


def best_region(segmentation, mask):
    labels = segmentation.labels[mask]
    labels = labels[labels >= 0]
    counts = np.bincount(labels)
    return int(np.argmax(counts)), counts.max() / mask.sum()


@pytest.mark.parametrize("label", [FLOOR, FACE_X, FACE_Z, TOP])
def test_each_true_plane_is_one_region_with_the_true_normal(box_scene, label):
    cloud, normals, seg = box_scene
    mask = cloud.labels == label
    region, coverage = best_region(seg, mask)
    # the normal stencil (about 10 px at 1.6 m) blurs the creases; the rims it leaves
    # unassigned cost a narrow face up to 15% of its pixels
    assert coverage > (0.95 if label == FLOOR else 0.8)
    plane = seg.planes[region]
    assert plane.normal @ normals[label] > np.cos(np.radians(2))
    inside = cloud.labels.reshape(-1)[plane.indices]
    assert np.mean(inside == label) > 0.99  # no bleeding into the neighbours


def test_labels_planes_and_ids_agree(box_scene):
    cloud, _, seg = box_scene
    assert seg.labels.shape == cloud.shape and seg.labels.dtype == np.int32
    assert len(seg.planes) == seg.labels.max() + 1
    flat = seg.labels.reshape(-1)
    for k, plane in enumerate(seg.planes):
        assert plane.index == k and plane.id == f"pl07_{k}"
        assert np.array_equal(plane.indices, np.flatnonzero(flat == k))
        assert plane.count >= KINECT_PARAMS.min_region_size
    counts = [p.count for p in seg.planes]
    assert counts == sorted(counts, reverse=True)
    assert set(seg.timings_ms) == {"normals", "region_growing", "attributes", "total"}


def test_segmentation_is_deterministic(box_scene):
    cloud, _, seg = box_scene
    again = segment_planes(cloud, scene=7)
    assert np.array_equal(seg.labels, again.labels)


def test_depth_jump_separates_coplanar_looking_surfaces():
    # two parallel walls 5 cm apart in depth, side by side: same normal, no shared plane
    cloud, _ = box_on_floor(noise=0.0)
    pts = cloud.points.copy()
    pts[:, 320:] *= 1.05  # push the right half 5% deeper (a jump, same orientation)
    seg = segment_planes(cloud.with_(points=pts))
    left, right = seg.labels[400, 100], seg.labels[400, 540]
    assert left >= 0 and right >= 0 and left != right


def test_curved_surface_is_not_one_plane():
    cam = box_on_floor()[0].intrinsics
    v, u = np.mgrid[0:cam.height, 0:cam.width]
    x = (u - cam.cx) / cam.fx
    # a cylinder of radius 0.15 m, axis vertical at z = 1 m: z = 1 - sqrt(r^2 - X^2)
    a = 1 + x**2
    disc = 4 - 4 * a * (1 - 0.15**2)
    with np.errstate(invalid="ignore"):
        depth = np.where(disc > 0, (2 - np.sqrt(disc)) / (2 * a), 0.0)
    seg = segment_planes(Cloud(points=cam.backproject(depth)))
    valid = depth > 0
    largest = max((p.count for p in seg.planes), default=0)
    assert largest < 0.6 * valid.sum()


def test_unorganized_cloud_uses_the_knn_path(box_scene):
    cloud, normals, _ = box_scene
    rng = np.random.default_rng(0)
    sub = cloud.select(rng.permutation(np.flatnonzero(cloud.valid))[:30000])
    assert sub.intrinsics is None and not sub.is_organized
    seg = segment_planes(sub, dataclasses.replace(KINECT_PARAMS, min_region_size=100))
    assert seg.labels.shape == (30000,)
    floor = sub.labels == FLOOR
    region, coverage = best_region(seg, floor)
    assert coverage > 0.85
    assert seg.planes[region].normal @ normals[FLOOR] > np.cos(np.radians(3))


@pytest.mark.parametrize("points", [np.zeros((0, 3)), np.full((5, 3), np.nan),
                                    np.full((48, 64, 3), np.nan)])
def test_empty_and_all_nan_clouds_give_no_planes(points):
    seg = segment_planes(Cloud(points=points))
    assert seg.planes == [] and seg.labels.shape == points.shape[:-1]
    assert (seg.labels == -1).all()


@pytest.mark.parametrize("change", [{"angle_deg": -1.0}, {"distance_base_m": -0.01},
                                    {"min_region_size": 0}, {"angle_deg": 95.0},
                                    {"normal_max_px": 1}, {"knn": 2},
                                    {"max_depth_change": float("nan")},
                                    {"min_region_size": 2.5}, {"eight_connected": 1}])
def test_nonsense_parameters_are_input_errors(change):
    with pytest.raises(InputError):
        dataclasses.replace(KINECT_PARAMS, **change)


def test_presets_are_valid_and_distinct():
    assert isinstance(STEREO_PARAMS, SegmentationParams) and STEREO_PARAMS != KINECT_PARAMS
    with pytest.raises(dataclasses.FrozenInstanceError):
        KINECT_PARAMS.angle_deg = 3.0  # type: ignore[misc]


def test_batch_plane_attributes_match_plane_from_points(mosd_learn):
    cloud = read_cloud(mosd_learn / "learn13.pcd")
    seg = segment_planes(cloud, scene=13)
    flat = cloud.flat().astype(np.float64)
    for fast in seg.planes[:8]:
        ref = plane_from_points(flat[fast.indices], fast.indices, fast.index, 13)
        assert fast.id == ref.id and np.array_equal(fast.indices, ref.indices)
        assert abs(fast.normal @ ref.normal) > 1 - 1e-9 and fast.normal @ ref.normal > 0
        np.testing.assert_allclose(fast.offset, ref.offset, atol=1e-6)
        np.testing.assert_allclose(fast.centroid, ref.centroid, atol=1e-6)
        np.testing.assert_allclose(fast.rms, ref.rms, rtol=1e-4, atol=1e-7)
        np.testing.assert_allclose(fast.bbox_min, ref.bbox_min, atol=1e-6)
        np.testing.assert_allclose(fast.bbox_max, ref.bbox_max, atol=1e-6)
        # the hull of the row/column extremes: equal up to the points' residuals
        np.testing.assert_allclose(fast.hull_diameter, ref.hull_diameter, rtol=0.01)
        np.testing.assert_allclose(fast.hull_width, ref.hull_width, rtol=0.02)
        np.testing.assert_allclose(fast.area, ref.area, rtol=0.02)


def test_planes_from_labels_unorganized_hull_is_exact():
    rng = np.random.default_rng(5)
    pts = np.c_[rng.uniform(-1, 1, (500, 2)), 2 + 0.001 * rng.normal(size=500)]
    labels = np.zeros(500, np.int32)
    labels[::3] = -1
    (plane,) = planes_from_labels(pts.astype(np.float32), labels, scene="s")
    ref = plane_from_points(pts[labels == 0].astype(np.float32).astype(np.float64),
                            np.flatnonzero(labels == 0), 0, "s")
    assert plane.id == "pls_0"
    np.testing.assert_allclose(plane.hull_diameter, ref.hull_diameter, rtol=1e-6)
    np.testing.assert_allclose(plane.area, ref.area, rtol=1e-6)


@pytest.mark.parametrize("n", [1, 2, 3, 10, 200])
def test_fast_hull_measures_match_scipy(n):
    pts = np.random.default_rng(n).normal(size=(n, 2))
    hull, *measures = hull_measures_fast(pts)
    ref_hull, *ref = hull_measures(pts)
    np.testing.assert_allclose(measures, ref, rtol=1e-9, atol=1e-12)
    assert len(hull) == len(ref_hull)


def test_segment_command_writes_png_json_and_prints_issue_shape(tmp_path, capsys):
    cloud, _ = box_on_floor(seed=1)
    path = tmp_path / "box4.pcd"
    write_cloud(cloud, path)
    assert main(["segment", str(path), "--out", str(tmp_path / "out"), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"planes", "ms"}
    assert set(data["ms"]) == {"normals", "region_growing", "attributes", "total"}
    keys = {"id", "normal", "offset", "centroid", "count", "indices", "bbox",
            "hull_diameter", "hull_width", "rms"}
    assert data["planes"] and all(set(p) == keys for p in data["planes"])
    assert data["planes"][0]["id"] == "pl04_0"
    png = tmp_path / "out" / "box4_planes.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    saved = json.loads((tmp_path / "out" / "box4_planes.json").read_text())
    assert saved["planes"] == data["planes"]
    assert main(["segment", str(path), "--out", str(tmp_path / "out"), "--preset",
                 "stereo"]) == 0
    assert "pl04_0" in capsys.readouterr().out


def test_segment_command_bad_file_is_one_line_exit_2(tmp_path, capsys):
    bad = tmp_path / "broken.pcd"
    bad.write_bytes(b"VERSION .7\nFIELDS x y\n")
    assert main(["segment", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "broken.pcd" in err and len(err.strip().splitlines()) == 1


def test_closed_form_smallest_eigenvector_matches_lapack():
    from objcat.segment.region_growing import _smallest_eigenvector

    rng = np.random.default_rng(2)
    for _ in range(200):
        pts = rng.normal(size=(50, 3)) * rng.uniform(0.001, 1.0, 3)
        cov = np.cov(pts.T)
        ok, *vec = _smallest_eigenvector(cov[0, 0], cov[0, 1], cov[0, 2], cov[1, 1],
                                         cov[1, 2], cov[2, 2])
        assert ok
        assert abs(np.dot(vec, np.linalg.eigh(cov)[1][:, 0])) > 1 - 1e-6
    assert not _smallest_eigenvector(1.0, 0.0, 0.0, 1.0, 0.0, 1.0)[0]  # isotropic


def _fragmented_floor(drop_rows: range) -> Cloud:
    """The box scene's floor with rows of pixels lost (grazing-angle dropout bands)."""
    cloud, _ = box_on_floor(noise=0.0)
    pts = cloud.points.copy()
    pts[cloud.labels != FLOOR] = np.nan
    for row in drop_rows:
        pts[row:row + 2] = np.nan
    return cloud.with_(points=pts)


def test_merging_joins_coplanar_islands_of_one_plane():
    cloud = _fragmented_floor(range(360, 480, 20))  # the floor 1.3-3 m away
    islands = segment_planes(cloud, KINECT_PARAMS)
    merged = segment_planes(cloud, dataclasses.replace(KINECT_PARAMS, merge_angle_deg=10.0))
    assert len(islands.planes) >= 5
    assert len(merged.planes) == 1
    assert merged.planes[0].count == sum(p.count for p in islands.planes)
    assert [p.index for p in merged.planes] == list(range(len(merged.planes)))


def test_merging_keeps_parallel_planes_at_different_heights_apart():
    # the right half 5 % deeper: parallel, adjacent, but not on one plane (a step edge)
    cloud, _ = box_on_floor(noise=0.0)
    pts = cloud.points.copy()
    pts[:, 320:] *= 1.05
    params = dataclasses.replace(KINECT_PARAMS, merge_angle_deg=10.0)
    seg = segment_planes(cloud.with_(points=pts), params)
    assert seg.labels[400, 100] != seg.labels[400, 540]


def test_far_preset_merges_and_is_valid():
    assert KINECT_FAR_PARAMS.merge_angle_deg > 0 and KINECT_PARAMS.merge_angle_deg == 0
    with pytest.raises(InputError):
        dataclasses.replace(KINECT_PARAMS, merge_angle_deg=-1.0)
