"""Scene pipeline: outlier filter, support planes, clustering, candidates, evaluation, CLI.

Geometry is checked against independent references (a k-d tree for box counts, the
connected components of the exact radius graph for clustering, matplotlib's polygon
test); extraction on real mOSD frames and on a simulated frame with known ground truth.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from matplotlib.path import Path as MplPath
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from objcat.camera import Intrinsics
from objcat.cli import main
from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.io import read_cloud
from objcat.scene.evaluate import (
    classification_table,
    evaluate_frame,
    extraction_table,
    ground_truth,
    pr_curves,
)
from objcat.scene.pipeline import ScenePipeline
from objcat.segment.candidates import CandidateExtractor, support_box
from objcat.segment.clusters import (
    edge_distance,
    euclidean_clusters,
    occluded_foot,
    points_in_polygon,
)
from objcat.segment.filters import box_counts, box_filter_mask
from objcat.segment.support import (
    RobotGeometry,
    hull_survivors,
    ransac_plane,
    support_plane,
)

KINECT = Intrinsics(640, 480, 525.0, 525.0, 319.5, 239.5)


# --------------------------------------------------------------------------- fixtures
def tabletop(seed: int = 0, tilt: float = 35.0, height: float = 0.8) -> Cloud:
    """An analytic organized frame: a table plane seen from ``height`` with the camera
    pitched by ``tilt``, two boxes standing on it, 1 mm depth noise; labels mOSD-style."""
    rng = np.random.default_rng(seed)
    v, u = np.mgrid[0:480, 0:640].astype(np.float64)
    rays = np.stack([(u - KINECT.cx) / KINECT.fx, (v - KINECT.cy) / KINECT.fy,
                     np.ones_like(u)], axis=-1)
    t = np.radians(tilt)
    up = np.array([0.0, -np.cos(t), -np.sin(t)])
    depth_plane = -height / (rays @ up)  # ray . up * s = -height on the plane
    depth = np.where(depth_plane > 0, depth_plane, np.inf)
    labels = np.where(np.isfinite(depth), 1, 0)
    # each box is its front face: an upright rectangle standing on the table, facing us
    forward = np.cross(up, [1.0, 0.0, 0.0])  # horizontal, away from the camera
    for k, (x, dist, width, tall) in enumerate([(-0.2, 1.2, 0.15, 0.25), (0.2, 1.4, 0.2, 0.2)]):
        foot = np.array([x, 0.0, 0.0]) + dist * forward - height * up
        normal = -forward
        s = (foot @ normal) / (rays @ normal)
        hit = s[..., None] * rays
        rel = hit - foot
        lateral = np.abs(rel[..., 0]) < width / 2
        rise = rel @ up
        on = lateral & (rise > 0) & (rise < tall) & (s > 0) & (s < depth)
        depth = np.where(on, s, depth)
        labels = np.where(on, 20 + 10 * k, labels)
    depth = np.where(np.isfinite(depth) & (depth < 4), depth, np.nan)
    depth = depth + rng.normal(0, 0.001, depth.shape)
    points = rays * depth[..., None]
    return Cloud(points=points, labels=np.where(np.isfinite(depth), labels, 0),
                 intrinsics=KINECT)


@pytest.fixture(scope="module")
def mosd_frames(mosd_learn):
    return {i: read_cloud(mosd_learn / f"learn{i}.pcd") for i in (0, 35)}


# ---------------------------------------------------------------------- box filter
def test_box_counts_match_kdtree():
    rng = np.random.default_rng(1)
    pts = np.concatenate([rng.random((3000, 3)) * [1, 1, 0.01], rng.random((50, 3))])
    half = 0.02
    expected = cKDTree(pts).query_ball_point(pts, half, p=np.inf, return_length=True)
    np.testing.assert_array_equal(box_counts(pts, half), expected)


def test_box_filter_drops_isolated_points_keeps_surfaces():
    cloud = tabletop()
    pts = cloud.points.copy()
    rng = np.random.default_rng(2)
    rows, cols = rng.integers(0, 480, 300), rng.integers(0, 640, 300)
    # flying pixels: pushed half-way to the camera, away from every neighbour
    pts[rows, cols] *= 0.6
    noisy = cloud.with_(points=pts)
    keep = box_filter_mask(noisy)
    flying = np.zeros((480, 640), bool)
    flying[rows, cols] = True
    flying &= noisy.valid
    assert keep[flying].mean() < 0.05
    assert keep[noisy.valid & ~flying].mean() > 0.98
    # the same cloud unorganized: the voxel-hash path agrees on the flying pixels
    flat_keep = box_filter_mask(noisy.select(noisy.valid))
    assert flat_keep[flying[noisy.valid]].mean() < 0.05


def test_box_filter_rejects_bad_parameters():
    with pytest.raises(InputError, match="reach"):
        box_filter_mask(tabletop(), reach=0)


# ------------------------------------------------------------------ support planes
def test_ransac_finds_table_under_unknown_tilt_and_is_seeded():
    cloud = tabletop(tilt=40.0)
    pts = cloud.valid_points().astype(np.float64)
    fit = ransac_plane(pts, seed=3)
    t = np.radians(40.0)
    up = np.array([0.0, -np.cos(t), -np.sin(t)])
    assert np.degrees(np.arccos(fit.normal @ up)) < 0.5
    assert abs(fit.offset - 0.8) < 0.005
    table = cloud.labels.reshape(-1)[cloud.valid.reshape(-1)] == 1
    assert (fit.inliers == table).mean() > 0.98
    again = ransac_plane(pts, seed=3)
    assert np.array_equal(again.inliers, fit.inliers) and np.array_equal(again.normal,
                                                                        fit.normal)


def test_ransac_orientation_prior_rejects_walls():
    rng = np.random.default_rng(4)
    wall = np.column_stack([rng.uniform(-1, 1, 20000), rng.uniform(-1, 1, 20000),
                            np.full(20000, 2.0)])  # faces the camera: normal -z
    floor = np.column_stack([rng.uniform(-1, 1, 5000), np.full(5000, 0.7),
                             rng.uniform(1, 2, 5000)])
    pts = np.concatenate([wall, floor])
    fit = ransac_plane(pts, max_angle=45.0)
    assert fit.normal @ np.array([0, -1.0, 0]) > 0.99  # the floor, though the wall is 4x
    assert ransac_plane(pts, prior=None).normal @ np.array([0, 0, -1.0]) > 0.99


def test_robot_prior_wheels_on_the_floor(tmp_path):
    pose = np.eye(4)
    base = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    t = np.radians(25.0)
    tilt = np.array([[1, 0, 0], [0, np.cos(t), np.sin(t)], [0, -np.sin(t), np.cos(t)]])
    pose[:3, :3] = base @ tilt
    pose[:3, 3] = (0, 0, 0.9)
    robot = RobotGeometry.from_pose(pose)
    assert robot.camera_height == pytest.approx(0.9)
    assert robot.tilt == pytest.approx(25.0)
    up, offset = robot.floor()
    np.testing.assert_allclose(robot.wheel_contacts @ up + offset, 0, atol=1e-9)
    # a floor under this camera, plus a tabletop-sized distractor plane nearer the camera
    cloud = tabletop(tilt=25.0, height=0.9)
    pts = cloud.valid_points().astype(np.float64)
    fit = ransac_plane(pts, prior=robot.up, max_angle=15.0, fixed=robot.wheel_contacts)
    assert np.degrees(np.arccos(np.clip(fit.normal @ up, -1, 1))) < 0.5
    path = tmp_path / "robot.json"
    path.write_text(json.dumps({"camera_height": 0.9, "tilt": 25.0,
                                "wheel_contacts": robot.wheel_contacts.tolist()}))
    assert RobotGeometry.from_json_file(path).tilt == 25.0
    path.write_text(json.dumps({"camera_height": 0.9, "wheel_contacts": [[0, 0, 1]]}))
    with pytest.raises(InputError, match="wheel_contacts"):
        RobotGeometry.from_json_file(path)


def test_hull_survivors_keep_every_hull_vertex():
    from scipy.spatial import ConvexHull

    rng = np.random.default_rng(5)
    pts = rng.normal(size=(20000, 2)) * [1.0, 0.3]
    kept = hull_survivors(pts)
    assert len(kept) < len(pts) / 10
    full = {tuple(p) for p in pts[ConvexHull(pts).vertices]}
    assert full == {tuple(p) for p in kept[ConvexHull(kept).vertices]}
    plane = support_plane(np.column_stack([pts, np.zeros(len(pts))]), np.arange(len(pts)), 0)
    assert plane.area == pytest.approx(ConvexHull(pts).volume, rel=1e-9)


# ---------------------------------------------------------------------- clustering
def radius_graph_labels(pts: np.ndarray, tol: float) -> np.ndarray:
    pairs = cKDTree(pts).query_pairs(tol, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])),
                       shape=(len(pts), len(pts)))
    return connected_components(graph, directed=False)[1]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_euclidean_clusters_equal_radius_graph_components(seed):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0, 1, (12, 3))
    pts = np.concatenate([c + rng.normal(0, 0.02, (300, 3)) for c in centres])
    pts = np.concatenate([pts, rng.uniform(0, 1, (200, 3))])
    ours = euclidean_clusters(pts, 0.05)
    ref = radius_graph_labels(pts, 0.05)
    # the same partition: a bijection between labels
    pairs = set(zip(ours.tolist(), ref.tolist(), strict=True))
    assert len(pairs) == len(set(ours.tolist())) == len(set(ref.tolist()))
    sizes = np.bincount(ours)
    assert (np.diff(sizes) <= 0).all()  # numbered by decreasing size


def test_euclidean_clusters_min_size_marks_small_clusters():
    pts = np.array([[0, 0, 0], [0.01, 0, 0], [0.02, 0, 0], [1, 1, 1.0]])
    np.testing.assert_array_equal(euclidean_clusters(pts, 0.05, min_size=2), [0, 0, 0, -1])
    assert len(euclidean_clusters(np.zeros((0, 3)))) == 0


def test_points_in_polygon_matches_matplotlib():
    rng = np.random.default_rng(6)
    angles = np.sort(rng.uniform(0, 2 * np.pi, 9))
    polygon = np.column_stack([np.cos(angles), np.sin(angles)]) * rng.uniform(0.5, 1, (9, 1))
    pts = rng.uniform(-1, 1, (5000, 2))
    expected = MplPath(polygon).contains_points(pts)
    ours = points_in_polygon(pts, polygon)
    near_edge = edge_distance(pts, polygon) < 1e-9
    assert (ours == expected)[~near_edge].all()


def test_edge_distance_matches_densely_sampled_edges():
    rng = np.random.default_rng(7)
    angles = np.sort(rng.uniform(0, 2 * np.pi, 7))
    polygon = np.column_stack([np.cos(angles), np.sin(angles)]) * rng.uniform(0.5, 1, (7, 1))
    pts = rng.uniform(-1.5, 1.5, (400, 2))
    t = np.linspace(0, 1, 20001)[:, None]
    ends = zip(polygon, np.roll(polygon, -1, 0), strict=True)
    samples = np.vstack([a + t * (b - a) for a, b in ends])
    expected, _ = cKDTree(samples).query(pts)
    assert np.allclose(edge_distance(pts, polygon), expected, atol=2e-4)


def test_occluded_foot_sees_the_occluder():
    z = np.full((20, 10, 3), np.nan)
    z[2:8, 2:8] = [0, 0, 2.0]  # far object, bottom edge at row 7
    z[8:12, 0:10] = [0, 0, 1.0]  # a nearer object right under it
    idx = np.flatnonzero(~np.isnan(z[..., 2]) & (z[..., 2] == 2.0))
    assert occluded_foot(z, idx) == 1.0
    z[8:12] = np.nan  # nothing under it: nothing hides its foot
    assert occluded_foot(z, idx) == 0.0


def test_support_box_stands_on_the_plane():
    rng = np.random.default_rng(7)
    plane_pts = np.column_stack([rng.uniform(-1, 1, 4000), rng.uniform(-1, 1, 4000),
                                 np.zeros(4000)]) + [0, 0, 2.0]
    plane = support_plane(plane_pts, np.arange(4000), 0)
    # a rotated 0.3 x 0.1 footprint, points from 5 cm to 0.25 m above the plane
    a = np.radians(30)
    local = rng.uniform([-0.15, -0.05, 0.05], [0.15, 0.05, 0.25], (3000, 3))
    rot = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    pts = local @ rot.T
    pts[:, 2] = 2.0 - local[:, 2]  # above the plane = towards the sensor at the origin
    box = support_box(pts, plane)
    np.testing.assert_allclose(box.size, [0.3, 0.1, 0.25], atol=0.01)
    assert abs(abs(box.axes[0] @ rot[:, 0]) - 1) < 1e-3


# ----------------------------------------------------------- candidates, real data
def test_synthetic_tabletop_objects_extracted():
    cloud = tabletop()
    result = ScenePipeline().run(cloud)
    truth = ground_truth(cloud, "synthetic.pcd")
    score = evaluate_frame(result, truth)
    assert [o[4] >= 0 for o in score.objects] == [True, True]
    assert min(o[3] for o in score.objects) > 0.9
    assert len(result.supports) == 1


def test_mosd_boxes_and_cylinders_extracted(mosd_frames, mosd_learn):
    extractor = CandidateExtractor(tolerance=0.04)
    for number, expected in ((0, 2), (35, 3)):
        cloud = mosd_frames[number]
        result = ScenePipeline(extractor).run(cloud)
        score = evaluate_frame(result, ground_truth(cloud, mosd_learn / f"learn{number}.pcd"))
        assert len(score.objects) == expected
        assert all(o[3] >= 0.7 for o in score.objects), score.objects
        assert sum(d[2] == 0 for d in score.detections) <= 1  # few false candidates
        table = cloud.labels.reshape(-1)[result.supports[0].indices]
        assert (table < 10).mean() > 0.98


def test_same_seed_same_json(mosd_frames):
    a = ScenePipeline().run(mosd_frames[0]).to_dict()
    b = ScenePipeline().run(mosd_frames[0]).to_dict()
    a.pop("ms"), b.pop("ms")
    assert json.dumps(a) == json.dumps(b)


def test_simulated_home_scene_second_pass_finds_tables():
    from objcat.scenes.generate import simulate_scene
    from objcat.sensors.presets import get_sensor

    rendering, record = simulate_scene("home", get_sensor("kinect"), 0, 2)
    robot = RobotGeometry.from_pose(np.asarray(record["camera"]["pose"]))
    result = ScenePipeline().run(rendering.cloud, robot)
    floor = result.supports[0]
    assert abs(floor.offset - record["camera"]["height"]) < 0.03
    ids = rendering.cloud.labels.reshape(-1) // 10
    tables = [o["labels"][0] // 10 for o in record["objects"] if o["class"] == "table"]
    nested = [p for p in result.supports[1:]
              if np.isin(ids[p.indices], tables).mean() > 0.5]
    covered = {int(np.bincount(ids[p.indices]).argmax()) for p in nested}
    assert covered == set(tables)  # each table top became a support plane
    on_tables = {d.candidate.support for d in result.detections} & {p.id for p in nested}
    assert on_tables  # and objects were found on them


def _home_extraction(seed: int, index: int, **params):
    """(candidates' IoU with every object id, the frame's object ids, record, result) of
    one simulated home scene."""
    from objcat.scene.evaluate import overlaps
    from objcat.scenes.generate import simulate_scene
    from objcat.sensors.presets import get_sensor

    rendering, record = simulate_scene("home", get_sensor("kinect"), seed, index)
    robot = RobotGeometry.from_pose(np.asarray(record["camera"]["pose"]))
    result = CandidateExtractor(**params).extract(rendering.cloud, robot)
    ids = (rendering.cloud.labels.reshape(-1) // 10).astype(np.int64)
    iou, _ = overlaps(ids, [c.indices for c in result.candidates])
    return iou, ids, record, result


def test_pedestal_tables_are_one_candidate_each():
    # seed 1 scene 2: two round pedestal tables whose tops float over their columns
    # (separate clusters) and whose foot plates are large enough to look like supports
    iou, ids, record, result = _home_extraction(1, 2)
    tables = [o["labels"][0] // 10 for o in record["objects"] if o["class"] == "table"]
    assert len(tables) == 2
    for t in tables:
        assert iou[:, t].max() >= 0.85  # top, column and foot in one candidate
        assert np.sort(iou[:, t])[-2] < 0.1  # and no second piece of it
    own = {p.id: int(np.bincount(ids[p.indices]).argmax()) for p in result.supports}
    for cand in result.candidates:  # no table stands on its own top or foot
        obj = int(np.bincount(ids[cand.indices]).argmax())
        assert obj not in tables or own[cand.support] != obj


def test_office_chair_seat_joins_its_base():
    # seed 1 scene 11: two office chairs seen from behind, the gas lift too thin to join
    # the seat and backrest to the star base; a bowl on a table seen edge-on floats
    iou, _, record, _ = _home_extraction(1, 11)
    for obj in record["objects"]:
        if obj["class"] in ("office_chair", "bowl"):
            assert iou[:, obj["labels"][0] // 10].max() >= 0.5, obj["class"]


def test_plate_well_inside_the_tables_band_is_extracted():
    # seed 1 scene 6: a 29 cm plate whose well lies 5 mm above the table, two thirds of
    # its points inside the table's inlier band; found by the raised mean height
    iou, _, record, _ = _home_extraction(1, 6)
    plate = max((o for o in record["objects"] if o["class"] == "plate"),
                key=lambda o: o["points"])["labels"][0] // 10
    assert iou[:, plate].max() >= 0.8
    iou, *_ = _home_extraction(1, 6, raised_window=1)  # the band alone: the rim only
    assert iou[:, plate].max() < 0.5


# ------------------------------------------------------------------------ evaluation
def test_evaluation_counts():
    from objcat.scene.pipeline import Detection, SceneResult
    from objcat.segment.candidates import Candidate, OrientedBox

    ids = np.array([0, 1, 1, 2, 2, 2, 2, 3, 3, 3])
    box = OrientedBox(np.zeros(3), np.eye(3), np.ones(3))

    def det(idx, label, score):
        cand = Candidate(np.array(idx), "pl00_0", box, 1.0, 0.0)
        return Detection(cand, label, score, {label: score}, {})

    result = SceneResult([], [det([3, 4, 5], "mug", 0.9), det([7], "mug", 0.4),
                              det([1, 2], "box", 0.8)], [], {})
    from objcat.scene.evaluate import GroundTruth

    truth = GroundTruth(ids, {2: "cylindric", 3: "box"}, category="cylindric",
                        class_map={"mug": "cylindric", "box": "box"})
    frame = evaluate_frame(result, truth, "f")
    assert [(o[0], o[4]) for o in frame.objects] == [(2, 0), (3, -1)]  # 3/4 IoU, 1/3 IoU
    row = extraction_table([frame])[0]
    assert (row["extracted"], row["objects"], row["candidates"]) == (1, 2, 3)
    assert row["precision"] == pytest.approx(1 / 3)
    assert classification_table([frame])[0] == {"class": "cylindric", "extracted": 1,
                                                "correct": 1, "accuracy": 1.0}
    curves = pr_curves([frame])
    assert curves["cylindric"]["precision"][0] == 1.0
    assert curves["cylindric"]["average_precision"] == pytest.approx(1.0)
    assert curves["box"]["average_precision"] == 0.0  # its only object was not extracted


# ------------------------------------------------------------------------------- CLI
def test_cli_scene_file_and_folder(tmp_path, mosd_learn, capsys):
    out = tmp_path / "out"
    assert main(["scene", str(mosd_learn / "learn0.pcd"), "--out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) >= {"support_planes", "detections", "ms"}
    assert set(data["detections"][0]) >= {"class", "score", "bbox", "indices", "support"}
    assert (out / "learn0.png").stat().st_size > 10000
    folder = tmp_path / "frames"
    folder.mkdir()
    for n in (0, 35):
        (folder / f"learn{n}.pcd").symlink_to(mosd_learn / f"learn{n}.pcd")
    assert main(["scene", str(folder), "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert {r["category"] for r in summary["extraction"]} == {"boxes", "cylindric", "all"}
    assert (out / "pr_curves.png").exists() and (out / "evaluation.json").exists()


def test_cli_scene_bad_input(tmp_path, capsys):
    assert main(["scene", str(tmp_path / "missing.pcd")]) == 2
    assert "missing.pcd" in capsys.readouterr().err
    bad = tmp_path / "robot.json"
    bad.write_text("{not json")
    cloud = tmp_path / "c.npz"
    from objcat.io import write_cloud

    write_cloud(tabletop(), cloud)
    assert main(["scene", str(cloud), "--robot", str(bad)]) == 2
    assert "robot.json" in capsys.readouterr().err
    assert main(["scene", str(cloud), "--db", str(tmp_path / "none.db")]) == 2
    assert "none.db" in capsys.readouterr().err
    assert main(["scene", str(tmp_path), "--out", str(tmp_path / "o")]) == 0  # c.npz only


# --------------------------------------------------------------- classification
@pytest.fixture(scope="module")
def tiny_db(tmp_path_factory):
    """One procedural model per class, rendered and described as `objcat models build`
    would: the smallest database that still has to tell a mug from a box or a bowl."""
    from objcat.shape.classes import load_class_table
    from objcat.shape.database import BuildConfig, build
    from objcat.shape.sources import procedural_models

    path = tmp_path_factory.mktemp("db") / "models.db"
    classes = ["mug", "cup", "bowl", "cereal_box", "bottle"]
    for _ in build(path, procedural_models(classes, 1, seed=0), load_class_table(),
                   BuildConfig()):
        pass
    return path


def test_stereo_mug_found_on_the_table_and_named(data_dir, tiny_db):
    from objcat.scene.classify import DatabaseClassifier

    cloud = read_cloud(data_dir / "pcl" / "table_scene_mug_stereo_textured.pcd")
    result = ScenePipeline(classifiers=[DatabaseClassifier(tiny_db)]).run(cloud)
    table = result.supports[0]
    assert table.normal @ np.array([0, -1.0, 0]) > 0.7  # the table, seen from above
    mugs = [d for d in result.detections if d.label in ("mug", "cup")]
    assert len(mugs) == 1
    mug = mugs[0]
    assert mug.candidate.support == table.id
    assert 0.07 < mug.candidate.box.size[2] < 0.2  # a mug's height
    assert mug.explanation["shape"]["neighbours"][0]["class"] in ("mug", "cup")
    assert "cereal_box" in mug.explanation["shape"]["size_prior_dropped"] or mug.score > 0.5


def test_cli_scene_with_database(tmp_path, mosd_learn, tiny_db, capsys):
    out = tmp_path / "out"
    code = main(["scene", str(mosd_learn / "learn0.pcd"), "--db", str(tiny_db),
                 "--out", str(out), "--json"])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert {d["class"] for d in data["detections"]} <= {"mug", "cup", "bowl", "cereal_box",
                                                        "bottle", "unknown"}
    assert all(0 < d["score"] <= 1 for d in data["detections"])
    assert all("shape" in d["explanation"] for d in data["detections"])


def test_extraction_by_class_counts_hits_per_ground_truth_class():
    from objcat.scene.evaluate import FrameScore, extraction_by_class

    frame = FrameScore("f", "home", [(2, "table", 900, 0.7, 0), (3, "mug", 50, 0.2, -1),
                                     (4, "mug", 60, 0.8, 1), (5, "unknown", 9, 0.0, -1)],
                       [("table", {}, 2, 0.7), ("mug", {}, 4, 0.8)])
    rows = {r["class"]: r for r in extraction_by_class([frame])}
    assert set(rows) == {"table", "mug"}
    assert (rows["mug"]["objects"], rows["mug"]["extracted"]) == (2, 1)
    assert rows["table"]["recall"] == 1.0


def test_a_part_spanning_its_support_belongs_to_the_host():
    from objcat.segment.candidates import _spans
    from objcat.segment.support import support_plane

    gx, gz = np.meshgrid(np.linspace(-0.3, 0.3, 40), np.linspace(1.5, 2.0, 40))
    seat = np.stack([gx.ravel(), np.full(gx.size, 0.5), gz.ravel()], axis=1)
    plane = support_plane(seat, np.arange(len(seat)), 1)
    cushion = np.stack([np.linspace(-0.28, 0.28, 200), np.full(200, 0.4),
                        np.full(200, 1.95)], axis=1)
    box = cushion[80:120] + [0.0, 0.0, -0.2]
    assert _spans(cushion, plane, 0.8)  # a back cushion across the seat: the host's
    assert not _spans(box, plane, 0.8)  # a 12 cm thing on it: an object


def test_cut_off_sees_a_foot_below_the_picture():
    from objcat.segment.candidates import _cut_off

    h, w = 480, 640
    rows, cols = np.mgrid[300:480, 100:110]  # a pole reaching the bottom edge
    pole = (rows * w + cols).ravel()
    rows, cols = np.mgrid[200:300, 300:340]  # an object standing inside the picture
    box = (rows * w + cols).ravel()
    assert _cut_off(pole, h, w, 3) == 1.0
    assert _cut_off(box, h, w, 3) == 0.0
