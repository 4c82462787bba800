"""The heavy jobs on a real Dask cluster give the serial results, byte for byte.

One ``distributed.LocalCluster`` (two worker processes) serves the whole module. Each job
runs serially and on the cluster from the same inputs: simulated scenes (files), a dataset
build (examples.json, facts.pl) on real mOSD and simulated scenes, a cross-validation of
that dataset (metrics and rules), and a model-database build (the SQLite file). One build
has a worker process killed with SIGKILL while it runs a task; Dask reruns the task
elsewhere and the database comes out the same, no model lost or stored twice.
"""

from __future__ import annotations

import os
import signal
import sqlite3
import time
from pathlib import Path

import pytest

from objcat.cli import main
from objcat.errors import InputError
from objcat.experiments.crossval import crossvalidate
from objcat.experiments.data import Dataset
from objcat.experiments.problems import make_problems, plane_sets
from objcat.parallel import SCHEDULER_ENV, Executor
from objcat.relational.dataset import ARENA_OPTIONS, EXAMPLES_FILE, FACTS_FILE, build_dataset
from objcat.scenes.commands import write_scene
from objcat.shape.classes import load_class_table
from objcat.shape.database import BuildConfig, build
from objcat.shape.sources import procedural_models

MODEL_CLASSES = ["bottle", "can", "cereal_box"]


@pytest.fixture(scope="module")
def cluster():
    with Executor(workers=2) as executor:
        yield executor


def _files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.fixture(scope="module")
def simulated(tmp_path_factory, cluster):
    """Four arena scenes written serially and by the cluster's workers."""
    serial = tmp_path_factory.mktemp("sim_serial")
    dask = tmp_path_factory.mktemp("sim_dask")
    args = ("arena", "kinect", 5, True)
    counts_serial = Executor().map(write_scene, range(4), *args, serial, False)
    counts_dask = cluster.map(write_scene, range(4), *args, dask, False)
    return serial, dask, counts_serial, counts_dask


def test_simulated_scenes_are_byte_identical(simulated):
    serial, dask, counts_serial, counts_dask = simulated
    assert counts_dask == counts_serial
    assert len(_files(serial)) == 8  # a .pcd and a .json per scene
    assert _files(dask) == _files(serial)


@pytest.fixture(scope="module")
def datasets(tmp_path_factory, mosd_learn, simulated, cluster):
    """Datasets of six real mOSD and four simulated scenes, built serially and by the cluster."""
    scenes = [mosd_learn / f"learn{i}.pcd" for i in range(6)]
    scenes += sorted(simulated[0].glob("*.pcd"))
    out = tmp_path_factory.mktemp("datasets")
    serial = build_dataset(scenes, out / "serial")
    dask = build_dataset(scenes, out / "dask", executor=cluster)
    return scenes, out, serial, dask


def test_dataset_build_is_byte_identical(datasets):
    scenes, out, (serial_set, _, _), (_, _, results) = datasets
    assert [r.key for r in results] == [p.stem for p in scenes]
    assert len(serial_set.examples) >= 20
    for name in (EXAMPLES_FILE, FACTS_FILE):
        assert (out / "dask" / name).read_bytes() == (out / "serial" / name).read_bytes()


def test_crossvalidation_metrics_are_equal(datasets, cluster):
    examples, facts, _ = datasets[2]
    dataset = Dataset(examples, facts)
    labels = [e.cls for e in examples.examples]
    problems = make_problems(facts, plane_sets(dataset), labels)
    classes = ["box", "pitch_ramp", "staircase"]
    runs = [crossvalidate(problems, classes, folds=2, seed=1, groups=dataset.groups("scene"),
                          executor=executor) for executor in (None, cluster)]
    serial, dask = ({k: v for k, v in run.to_dict().items() if k != "seconds"} for run in runs)
    assert dask == serial
    assert set(serial["classes"]) == set(classes)
    assert serial["classes"]["box"]["tp"] > 0
    assert [f.theory.to_prolog() for f in runs[1].folds] == \
        [f.theory.to_prolog() for f in runs[0].folds]


def _model_rows(path: Path) -> list[tuple]:
    with sqlite3.connect(path) as db:
        return db.execute("""SELECT m.name, m.class, v.view, v.points, v.descriptor
                             FROM views v JOIN models m ON m.id = v.model_id
                             ORDER BY m.id, v.view""").fetchall()


@pytest.fixture(scope="module")
def model_entries():
    return procedural_models(MODEL_CLASSES, 2, seed=3)


@pytest.fixture(scope="module")
def serial_database(tmp_path_factory, model_entries) -> Path:
    path = tmp_path_factory.mktemp("models") / "serial.sqlite"
    stored = list(build(path, model_entries, load_class_table(), BuildConfig()))
    assert len(stored) == len(model_entries)
    return path


def test_model_database_is_byte_identical(serial_database, model_entries, cluster, tmp_path):
    path = tmp_path / "dask.sqlite"
    stored = list(build(path, model_entries, load_class_table(), BuildConfig(), cluster))
    assert [m.name for m in stored] == [e.name for e in model_entries]
    rows = _model_rows(path)
    assert len(rows) > 20 * len(model_entries)  # most of the 24 views of every model
    assert rows == _model_rows(serial_database)
    assert path.read_bytes() == serial_database.read_bytes()


def _busy_worker(client, timeout: float = 30.0) -> str:
    """Address of a worker that is running a task right now."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        busy = [addr for addr, keys in client.processing().items() if keys]
        if busy:
            return busy[0]
        time.sleep(0.02)
    raise AssertionError("no worker picked up a task")


def test_killed_worker_loses_and_duplicates_no_model(serial_database, model_entries, cluster,
                                                     tmp_path):
    client = cluster.client
    pids_before = set(client.run(os.getpid).values())
    path = tmp_path / "killed.sqlite"
    stored = []
    for model in build(path, model_entries, load_class_table(), BuildConfig(), cluster):
        stored.append(model.name)
        if len(stored) == 1:  # mid-job: five models still to come
            victim = _busy_worker(client)
            os.kill(client.run(os.getpid, workers=[victim])[victim], signal.SIGKILL)
    assert stored == [e.name for e in model_entries]
    assert path.read_bytes() == serial_database.read_bytes()
    client.wait_for_workers(2, timeout=60)
    assert set(client.run(os.getpid).values()) != pids_before  # the nanny started a new one


def test_cli_on_a_running_scheduler(simulated, cluster, tmp_path, monkeypatch):
    """``--scheduler`` and ``DASK_SCHEDULER_ADDRESS`` reach the same running cluster, with
    relative paths (the commands hand the workers absolute ones)."""
    address = cluster.client.scheduler.address
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "arena", "--scenes", "4", "--seed", "5", "--out", "sim",
                 "--scheduler", address]) == 0
    assert _files(tmp_path / "sim") == _files(simulated[0])
    monkeypatch.setenv(SCHEDULER_ENV, address)
    assert main(["dataset", "build", "sim", "--out", "ds"]) == 0
    # the command builds arena scenes with the experiments' options (ARENA_OPTIONS)
    build_dataset(sorted(simulated[0].glob("*.pcd")), tmp_path / "serial", ARENA_OPTIONS)
    # the scene files' folders differ, nothing else
    assert (tmp_path / "ds" / EXAMPLES_FILE).read_text().replace(str(tmp_path / "sim"), "S") \
        == (tmp_path / "serial" / EXAMPLES_FILE).read_text().replace(str(simulated[0]), "S")
    assert (tmp_path / "ds" / FACTS_FILE).read_bytes() == (tmp_path / "serial" / FACTS_FILE
                                                           ).read_bytes()


def test_bad_scene_file_on_a_worker_is_one_input_error(mosd_learn, cluster, tmp_path):
    truncated = tmp_path / "truncated.pcd"
    truncated.write_bytes((mosd_learn / "learn0.pcd").read_bytes()[:5000])
    with pytest.raises(InputError, match="truncated.pcd"):
        build_dataset([mosd_learn / "learn1.pcd", truncated], tmp_path / "out", executor=cluster)
    assert not (tmp_path / "out" / EXAMPLES_FILE).exists()
