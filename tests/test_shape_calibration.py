"""Score calibration (isotonic map fitted on held-out model views), the reliability
diagram and ECE, ``objcat models calibrate``, ``--min-score``, and class-table checks."""

from __future__ import annotations

import json

import numpy as np
import pytest

from objcat.cli import main
from objcat.errors import InputError
from objcat.shape.calibration import (
    Calibration,
    fit_database,
    isotonic,
    plot_reliability,
    reliability,
)
from objcat.shape.classes import load_class_table
from objcat.shape.database import BuildConfig, ModelDatabase, build
from objcat.shape.knn import ShapeClassifier, calibrated_ranking
from objcat.shape.sources import procedural_models
from objcat.shape.views import ViewParams

FAST = BuildConfig(views=ViewParams(azimuths=4, elevations=(-45.0, 45.0)))


def test_isotonic_recovers_a_known_curve():
    rng = np.random.default_rng(0)
    raw = rng.random(4000)
    right = rng.random(4000) < raw ** 2  # overconfident scores: truth is raw^2
    cal = isotonic(raw, right)
    assert all(b >= a for a, b in zip(cal.y, cal.y[1:], strict=False))  # monotone
    fresh = rng.random(4000)
    truth = rng.random(4000) < fresh ** 2
    assert reliability(fresh, truth)["ece"] > 0.15
    assert reliability(cal(fresh), truth)["ece"] < 0.04
    assert abs(cal(0.5) - 0.25) < 0.08


def test_reliability_by_hand():
    # bin 0.9-1.0: four answers at 0.95, two right -> gap 0.45; bin 0.5-0.6: one right
    rel = reliability([0.95, 0.95, 0.95, 0.95, 0.55], [1, 1, 0, 0, 1])
    assert [b["count"] for b in rel["bins"]] == [1, 4]
    assert rel["ece"] == pytest.approx((4 * 0.45 + 1 * 0.45) / 5)


def test_calibration_round_trip_and_bad_data():
    cal = Calibration((0.2, 0.6, 1.0), (0.1, 0.5, 0.9), 30, 100)
    assert Calibration.from_dict(cal.to_dict()) == cal
    with pytest.raises(InputError, match="ascending"):
        Calibration.from_dict({"x": [0.5, 0.1], "y": [0.1, 0.2]})
    with pytest.raises(InputError, match="bad calibration"):
        Calibration.from_dict({"x": [0.5]})


def test_calibrated_ranking_keeps_order_and_mass():
    cal = Calibration((0.0, 1.0), (0.0, 0.6))
    out = calibrated_ranking([("mug", 0.8), ("cup", 0.15), ("can", 0.05)], cal)
    assert out[0] == ("mug", pytest.approx(0.48))
    assert sum(s for _, s in out) == pytest.approx(1.0)
    assert out[1][1] > out[2][1]
    # a unanimous vote: the rest is nobody's (scores sum below 1)
    assert calibrated_ranking([("mug", 1.0)], cal) == [("mug", pytest.approx(0.6))]


@pytest.fixture(scope="module")
def small_db(tmp_path_factory):
    path = tmp_path_factory.mktemp("cal") / "m.sqlite"
    list(build(path, procedural_models(["mug", "plate", "bottle"], 3, seed=1),
               load_class_table(), FAST))
    return path


def test_fit_database_stores_a_calibration_the_classifier_uses(small_db):
    calibration, report = fit_database(small_db)
    assert report["views"] == 3 * 3 * 8
    assert 0.0 <= report["calibrated"]["ece"] <= 1.0
    with ModelDatabase.open(small_db) as db:
        assert db.calibration() == calibration
        clf = ShapeClassifier.from_database(db)
        raw = ShapeClassifier.from_database(db, calibrate=False)
        table = db.view_table()
    assert clf.calibration_ == calibration and raw.calibration_ is None
    result = clf.classify(table.descriptors[0], exclude_model=str(table.models[0]))
    share = raw.classify(table.descriptors[0], exclude_model=str(table.models[0]))
    assert result.label == share.label
    assert result.ranking[0][1] == pytest.approx(calibration(share.ranking[0][1]))
    # a query unlike every view (clutter) scores 0 rather than a confident class
    assert np.isfinite(calibration.max_distance)
    far = clf.classify(table.descriptors[0] + 5.0 * calibration.max_distance
                       / np.sqrt(table.descriptors.shape[1]))
    assert far.ranking and max(s for _, s in far.ranking) == 0.0


def test_a_grown_database_drops_its_stale_calibration(small_db, tmp_path):
    import shutil

    path = tmp_path / "grown.sqlite"
    shutil.copy(small_db, path)
    fit_database(path)
    list(build(path, procedural_models(["can"], 1, seed=1), load_class_table(), FAST))
    with ModelDatabase.open(path) as db:
        assert db.calibration() is not None
        assert ShapeClassifier.from_database(db).calibration_ is None


def test_calibrate_command_writes_diagram_and_json(small_db, tmp_path, capsys):
    out = tmp_path / "rel"
    assert main(["models", "calibrate", str(small_db), "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert set(summary) >= {"ece_raw", "ece_calibrated", "calibration", "reliability"}
    assert (out / "reliability.png").read_bytes()[:4] == b"\x89PNG"
    assert json.loads((out / "calibration.json").read_text())["views"] == summary["views"]


def test_plot_reliability_writes_png(tmp_path):
    rel = reliability([0.2, 0.7, 0.9], [0, 1, 1])
    plot_reliability({"x": rel}, tmp_path / "r.png")
    assert (tmp_path / "r.png").read_bytes()[:4] == b"\x89PNG"


# ------------------------------------------------------------------ class tables

def _table(tmp_path, classes) -> str:
    path = tmp_path / "classes.json"
    path.write_text(json.dumps({"classes": classes}) if not isinstance(classes, str)
                    else classes)
    return str(path)


GOOD = {"size_min": [0.05, 0.04, 0.04], "size_max": [0.15, 0.12, 0.15]}


@pytest.mark.parametrize("classes, message", [
    ("{not json", "not JSON (line 1"),
    ({}, "defines no classes"),
    ({"Tea Box": GOOD}, "class 'Tea Box': a class name is lower-case"),
    ({"tea_box": {"size_min": [0.1, 0.1]}}, "size_min must be 3 numbers"),
    ({"tea_box": {"size_max": [0.1, 0.1, 0.1]}}, "size_min missing"),
    ({"tea_box": {"size_min": [0.2, 0.1, 0.1], "size_max": [0.1, 0.1, 0.1]}},
     "size_min exceeds size_max in width"),
    ({"tea_box": {**GOOD, "up": "w"}}, "up must be one of x, y, z"),
    ({"tea_box": {**GOOD, "colour": "red"}}, "unknown key(s) colour"),
    ({"tea_box": {"size_min": [1, 1, 1], "size_max": [50, 50, 50]}}, "exceeds 20 m"),
])
def test_class_table_mistakes_name_file_class_and_problem(tmp_path, classes, message):
    path = _table(tmp_path, classes)
    with pytest.raises(InputError) as err:
        load_class_table(path)
    assert message in str(err.value) and path in str(err.value)


def test_user_class_table_builds_and_keeps_its_up_axis(tmp_path, capsys):
    import trimesh

    folder = tmp_path / "models" / "tea_box"
    folder.mkdir(parents=True)
    trimesh.creation.box((16, 7, 8)).export(folder / "t.stl")  # y is its up axis here
    table = _table(tmp_path, {"tea_box": {**GOOD, "up": "y"}})
    db = tmp_path / "t.sqlite"
    assert main(["models", "build", "--classes", "tea_box", "--models",
                 str(tmp_path / "models"), "--class-table", table, "--out", str(db),
                 "--no-calibrate", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["added_models"] == 1
    with ModelDatabase.open(db) as mdb:
        (x, _, z), = list(mdb.model_boxes().values())
    # the 16 x 7 x 8 box stood on its 16 x 8 face: after turning y up, 7 is the height
    assert x / z == pytest.approx(16 / 7, rel=1e-3)


def test_bad_class_table_on_the_command_line_is_one_line(tmp_path, capsys):
    table = _table(tmp_path, {"tea_box": {"size_min": [0.1, 0.1]}})
    assert main(["models", "build", "--classes", "tea_box", "--class-table", table,
                 "--out", str(tmp_path / "x.sqlite")]) == 2
    err = capsys.readouterr().err.strip()
    assert "size_min must be 3 numbers" in err and len(err.splitlines()) == 1


# ------------------------------------------------------------------ range views

def test_range_views_stand_on_a_plane_at_the_robots_distance():
    from objcat.scenes.objects import make_object
    from objcat.sensors.presets import get_sensor
    from objcat.shape.views import CUT_HEIGHT, look_at, render_views

    mesh = make_object("can", np.random.default_rng(2)).mesh
    params = ViewParams(azimuths=2, elevations=(0.0,), ranges=(2.0,),
                        range_elevations=(30.0,))
    views = render_views(mesh, get_sensor("kinect"), params, seed=4)
    assert len(views) == params.count == 4
    near, far = views[1], views[2]
    assert far.distance == pytest.approx(2.0) and far.elevation == 30.0
    # the sensor's own resolution: a can 2 m away is a few hundred points, not 5000
    assert 50 < len(far.points) < 0.3 * len(near.points)
    lo, hi = mesh.bounds
    pose = look_at(far.azimuth, far.elevation, far.distance)
    world = far.points.astype(float) @ pose[:3, :3].T + pose[:3, 3]
    bottom = -(hi - lo)[2] / 2
    assert world[:, 2].min() > bottom + CUT_HEIGHT - 1e-6  # the support plane is cut away
    assert world[:, 2].max() < (hi - lo)[2] / 2 + 0.03


def test_view_params_keep_old_databases_settings():
    old = {"azimuths": 8, "elevations": [-45.0, 0.0, 45.0], "window": 100, "fill": 0.5}
    assert ViewParams().to_dict() == old
    assert ViewParams.from_dict(old) == ViewParams()
    ranged = ViewParams(ranges=(1.5,))
    assert ViewParams.from_dict(ranged.to_dict()) == ranged


def test_one_model_per_class_cannot_be_calibrated(tmp_path, capsys):
    path = tmp_path / "one.sqlite"
    list(build(path, procedural_models(["mug", "plate"], 1, seed=1), load_class_table(), FAST))
    with pytest.raises(InputError, match="at least 2 models per class, and mug, plate have"):
        fit_database(path)
    assert main(["models", "calibrate", str(path)]) == 2
    assert "at least 2 models" in capsys.readouterr().err
    with ModelDatabase.open(path) as db:
        assert db.calibration() is None


# ------------------------------------------------------------------ loss decomposition

def test_decomposition_separates_extraction_from_naming():
    from objcat.experiments.naming import CHAIR_META, Sample, confusion, decomposition

    pts, box = np.zeros((3, 3)), np.ones(3)

    def sample(truth, kind):
        return Sample("f", 2, truth, kind, pts, box, 1.0)

    samples = [sample("mug", "oracle"), sample("mug", "extracted"),  # extracted, named cup
               sample("mug", "oracle"),                             # never extracted
               sample("armchair", "oracle"), sample("armchair", "extracted"),
               sample("unknown", "false")]
    labels = ["mug", "cup", "mug", "dining_chair", "dining_chair", "ball"]
    rows = {r["class"]: r for r in decomposition(samples, labels)}
    assert (rows["mug"]["objects"], rows["mug"]["extracted"], rows["mug"]["named"],
            rows["mug"]["oracle_named"]) == (2, 1, 0, 2)
    assert rows["all"]["extraction_recall"] == pytest.approx(2 / 3)
    meta = {r["class"]: r for r in decomposition(samples, labels, class_map=CHAIR_META)}
    assert meta["chair"]["named"] == 1 and meta["chair"]["oracle_named"] == 1
    assert confusion(["mug", "mug"], ["cup", "mug"]) == {"mug": {"cup": 1, "mug": 1}}
