"""The scene stacker: geometric features in the support frame, the exported forest, the
stacker's calibrated decision with an unknown class, and its fit on simulated scenes
(``objcat models calibrate --scenes``) used by the scene pipeline's classifier."""

from __future__ import annotations

import json

import numpy as np
import pytest

from objcat.segment.candidates import OrientedBox
from objcat.shape.calibration import Calibration
from objcat.shape.geometric import FEATURES, fit_circle, geometric_features
from objcat.shape.stacking import Forest, Stacker, fit_stacker

UP = np.eye(3)


def wall(r_bottom: float, r_top: float, height: float, n: int = 800, seed: int = 0,
         arc: float = np.pi) -> np.ndarray:
    """Points on the front half (``arc``) of a straight or tapered wall, z up from 0."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(0, height, n)
    a = rng.uniform(-arc / 2, arc / 2, n)
    r = r_bottom + (r_top - r_bottom) * z / height
    return np.column_stack([r * np.cos(a), r * np.sin(a), z])


def features(points: np.ndarray) -> dict[str, float]:
    lo, hi = points.min(axis=0), points.max(axis=0)
    size = hi - lo
    size[2] = hi[2]  # from the support plane (z = 0) up
    centre = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2] / 2])
    order = np.argsort(-size[:2])
    axes = np.vstack([UP[order[0]], UP[order[1]], UP[2]])
    box = OrientedBox(centre, axes, np.array([size[order[0]], size[order[1]], size[2]]))
    return dict(zip(FEATURES, geometric_features(points, box.center, box.axes, box.size),
                    strict=True))


def test_circle_fit_recovers_a_partial_circle():
    a = np.linspace(-1.2, 1.2, 50)
    centre, radius = fit_circle(np.column_stack([0.3 + 0.04 * np.cos(a),
                                                 -0.1 + 0.04 * np.sin(a)]))
    assert radius == pytest.approx(0.04, rel=1e-6)
    assert centre == pytest.approx([0.3, -0.1], abs=1e-6)


def test_features_tell_a_can_a_cup_a_mug_and_a_box_apart():
    can = features(wall(0.04, 0.04, 0.12))
    cup = features(wall(0.032, 0.04, 0.09))
    handle = np.column_stack([np.full(120, 0.065), np.random.default_rng(1).uniform(
        -0.004, 0.004, 120), np.random.default_rng(2).uniform(0.02, 0.08, 120)])
    mug = features(np.vstack([wall(0.04, 0.04, 0.1), handle]))
    rng = np.random.default_rng(3)
    face = np.column_stack([rng.uniform(-0.1, 0.1, 800), np.zeros(800),
                            rng.uniform(0, 0.3, 800)])
    side = np.column_stack([np.full(400, 0.1), rng.uniform(0, 0.06, 400),
                            rng.uniform(0, 0.3, 400)])
    box = features(np.vstack([face, side]))
    assert can["circle_residual"] < 0.02 and abs(can["taper"]) < 0.03
    assert cup["taper"] > 0.08  # wider at the rim (log 0.038 / 0.034 between the thirds)
    assert mug["outside"] > 0.05 > can["outside"]
    assert box["circle_residual"] > 5 * can["circle_residual"]
    assert can["log_height"] == pytest.approx(np.log(0.12), abs=0.01)
    assert all(np.isfinite(list(f.values())).all() for f in (can, cup, mug, box))


def test_features_of_a_degenerate_candidate_are_finite():
    f = geometric_features(np.zeros((3, 3)), np.zeros(3), UP, np.zeros(3))
    assert f.shape == (len(FEATURES),) and np.isfinite(f).all()


def test_exported_forest_predicts_as_scikit_learn():
    from sklearn.ensemble import RandomForestClassifier

    rng = np.random.default_rng(0)
    x = rng.normal(size=(300, 6))
    y = np.where(x[:, 0] + x[:, 1] ** 2 > 1, "mug", np.where(x[:, 2] > 0, "cup", "unknown"))
    sk = RandomForestClassifier(30, min_samples_leaf=2, random_state=0).fit(x, y)
    forest = Forest.from_sklearn(sk)
    queries = rng.normal(size=(50, 6))
    ours = np.array([forest.predict_proba(q) for q in queries])
    assert ours == pytest.approx(sk.predict_proba(queries), abs=1e-9)
    again = Forest.from_dict(json.loads(json.dumps(forest.to_dict())))
    assert again.predict_proba(queries[0]) == pytest.approx(ours[0], abs=1e-5)


def test_stacker_names_unknown_and_calibrates_the_winner():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(400, 3))
    y = np.where(x[:, 0] > 0.5, "mug", np.where(x[:, 0] < -0.5, "cup", "unknown"))
    groups = np.arange(400) // 10
    stacker = fit_stacker(x, y, groups, ["cup", "mug"], views=7, folds=4)
    assert stacker.report["samples"] == 400 and stacker.report["raw"]["accuracy"] > 0.8
    assert stacker.report["calibrated"]["ece"] < 0.1
    label, p, scores = stacker.predict(np.array([2.0, 0.0, 0.0]))
    assert label == "mug" and 0.5 < p <= 1 and scores["mug"] == p
    assert set(scores) == {"cup", "mug"}  # unknown is no class score
    assert stacker.predict(np.array([0.0, 0.0, 0.0]))[0] == "unknown"
    back = Stacker.loads(stacker.dumps())
    assert back.predict(np.array([2.0, 0.0, 0.0]))[1] == pytest.approx(p, abs=1e-5)
    assert back.views == 7 and back.classes == ("cup", "mug")
    assert isinstance(back.calibration, Calibration)


def test_bad_stacker_entry_is_an_input_error():
    from objcat.errors import InputError

    with pytest.raises(InputError, match="bad scene stacker"):
        Stacker.loads('{"forest": {}}', "db.sqlite")


@pytest.mark.slow
def test_calibrate_with_scenes_fits_the_stacker_the_pipeline_uses(tmp_path, capsys):
    """Two simulated home scenes, a database of their tabletop classes: the stacker is
    fitted, stored, reported out of fold, and names the pipeline's candidates."""
    from objcat.cli import main
    from objcat.io import read_cloud
    from objcat.scene.classify import DatabaseClassifier
    from objcat.scene.pipeline import ScenePipeline
    from objcat.shape.classes import load_class_table
    from objcat.shape.database import BuildConfig, ModelDatabase, build
    from objcat.shape.sources import procedural_models
    from objcat.shape.views import ViewParams

    db = tmp_path / "m.sqlite"
    config = BuildConfig(views=ViewParams(azimuths=4, elevations=(), ranges=(1.8,),
                                          range_elevations=(25.0,)))
    list(build(db, procedural_models(["bowl", "bottle", "table", "ball"], 2, seed=1),
               load_class_table(), config))
    scenes = tmp_path / "scenes"
    assert main(["simulate", "home", "--scenes", "2", "--seed", "5", "--out",
                 str(scenes)]) == 0
    capsys.readouterr()
    out = tmp_path / "cal"
    assert main(["models", "calibrate", str(db), "--scenes", str(scenes), "--out",
                 str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["stacker"]["samples"] > 5
    assert 0 <= summary["stacker"]["ece_calibrated"] <= 1
    assert (out / "reliability.png").read_bytes()[:4] == b"\x89PNG"
    with ModelDatabase.open(db) as opened:
        assert opened.stacker() is not None
    classifier = DatabaseClassifier(db)
    assert classifier.stacker is not None
    assert DatabaseClassifier(db, stacked=False).stacker is None
    frame = sorted(scenes.glob("*.pcd"))[0]
    result = ScenePipeline(classifiers=[classifier], min_score=0.5).run(read_cloud(frame))
    assert result.detections
    for d in result.detections:
        assert d.explanation["shape"]["stacked"] is True
        assert d.label == "unknown" or d.score >= 0.5
