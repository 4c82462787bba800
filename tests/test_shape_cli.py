"""``objcat models build|list|query`` end to end (procedural models, a real Kinect object)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from objcat.cli import main
from objcat.cloud import Cloud
from objcat.io.clouds import write_cloud


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "home.sqlite"
    assert main(["models", "build", "--classes", "mug", "plate", "--per-class", "2",
                 "--out", str(path), "--seed", "3"]) == 0
    return path


def test_build_and_list(db, capsys):
    capsys.readouterr()
    assert main(["models", "list", str(db), "--json"]) == 0
    listing = json.loads(capsys.readouterr().out)
    assert listing["descriptor"] == "sh" and listing["sensor"] == "kinect"
    assert listing["seed"] == 3
    assert [(c["class"], c["models"], c["views"]) for c in listing["classes"]] == [
        ("mug", 2, 48), ("plate", 2, 48)]
    # building again adds nothing
    assert main(["models", "build", "--classes", "mug", "plate", "--per-class", "2",
                 "--out", str(db), "--seed", "3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["added_models"] == 0


def test_query_json_shape(db, tmp_path, capsys):
    from objcat.scenes.objects import make_object
    from objcat.sensors.presets import get_sensor
    from objcat.shape.views import ViewParams, render_views

    mug = make_object("mug", np.random.default_rng(99)).mesh
    view = render_views(mug, get_sensor("kinect"), ViewParams(), seed=5)[17]
    cloud_path = tmp_path / "mug.pcd"
    write_cloud(Cloud(view.points), cloud_path)
    capsys.readouterr()
    assert main(["models", "query", str(db), str(cloud_path), "--k", "3", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert list(result) == ["class", "score", "calibrated", "ranking", "neighbours"]
    assert result["ranking"][0]["class"] == "mug"
    assert result["calibrated"]  # models build fits the calibration at the end
    assert result["class"] == ("mug" if result["score"] >= 0.5 else "unknown")
    assert len(result["neighbours"]) == 3
    assert set(result["neighbours"][0]) == {"model", "class", "view", "distance"}
    distances = [n["distance"] for n in result["neighbours"]]
    assert distances == sorted(distances)
    assert main(["models", "query", str(db), str(cloud_path)]) == 0
    assert "rank" in capsys.readouterr().out


def test_query_a_real_kinect_object(db, mosd_learn, capsys):
    # learn35: cylindric objects on a table; object 2 is a mug-sized cylinder
    capsys.readouterr()
    assert main(["models", "query", str(db), str(mosd_learn / "learn35.pcd"),
                 "--object", "2", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["ranking"] and result["ranking"][0]["class"] in {"mug", "plate"}


@pytest.mark.parametrize("argv, message", [
    (["models", "build", "--classes", "unicorn", "--out", "{tmp}/x.sqlite"], "unicorn"),
    (["models", "build", "--classes", "mug", "--sensor", "eye", "--out", "{tmp}/x.sqlite"],
     "eye"),
    (["models", "build", "--classes", "mug", "--models", "{tmp}/none", "--out",
      "{tmp}/x.sqlite"], "no such model folder"),
    (["models", "list", "{tmp}/missing.sqlite"], "no such model database"),
    (["models", "query", "{db}", "{tmp}/missing.pcd"], "no such file"),
])
def test_user_mistakes_exit_2_with_one_line(argv, message, db, tmp_path, capsys):
    argv = [a.format(tmp=tmp_path, db=db) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_query_object_needs_labels(db, tmp_path, capsys):
    path = tmp_path / "plain.pcd"
    write_cloud(Cloud(np.random.default_rng(0).normal(size=(100, 3)).astype(np.float32)), path)
    assert main(["models", "query", str(db), str(path), "--object", "2"]) == 2
    assert "label" in capsys.readouterr().err
