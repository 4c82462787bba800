"""The execution layer: same results in-process and on a real Dask LocalCluster,
and a worker killed mid-job loses and duplicates nothing."""

from __future__ import annotations

import os
import resource
from pathlib import Path

import pytest

from objcat.parallel import Executor

#: the variable as this test process got it, before any cluster's nanny could set it here
OUTER_TRIM = os.environ.get("MALLOC_TRIM_THRESHOLD_")


def square_with_seed(item: int, offset: int) -> tuple[int, int]:
    return item, item * item + offset


def die_once(item: int, marker_dir: str) -> int:
    """Kills its own worker process the first time item 3 runs."""
    marker = Path(marker_dir) / "died"
    if item == 3 and not marker.exists():
        marker.write_text("x")
        os._exit(1)
    (Path(marker_dir) / f"done-{item}-{os.getpid()}").write_text("x")
    return item * 10


def worker_state(_item: int = 0) -> dict:
    """What a task sees in its process: thread pools, and how often building one model
    (24 views rendered and described) faults pages in."""
    import numba

    from objcat.shape.classes import load_class_table
    from objcat.shape.database import BuildConfig, model_views
    from objcat.shape.sources import procedural_models

    entry = procedural_models(["mug"], 1, seed=3)[0]
    table, config = load_class_table(), BuildConfig().resolved()
    threads = len(os.listdir("/proc/self/task"))
    model_views(entry, table, config)  # warm: imports, caches, the heap's first growth
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    model_views(entry, table, config)
    return {"trim": os.environ.get("MALLOC_TRIM_THRESHOLD_"),
            "numba_threads": numba.get_num_threads(),
            "threads_added": len(os.listdir("/proc/self/task")) - threads,
            "page_faults": resource.getrusage(resource.RUSAGE_SELF).ru_minflt - faults}


def test_in_process_map_keeps_order():
    with Executor() as executor:
        assert executor.map(square_with_seed, range(5), 1) == [(i, i * i + 1) for i in range(5)]


@pytest.fixture(scope="module")
def cluster_executor():
    with Executor(workers=2) as executor:
        yield executor


def test_local_cluster_equals_serial(cluster_executor):
    serial = Executor().map(square_with_seed, range(40), 7)
    assert cluster_executor.map(square_with_seed, range(40), 7) == serial


def test_killed_worker_loses_nothing(cluster_executor, tmp_path):
    results = cluster_executor.map(die_once, range(8), str(tmp_path))
    assert results == [i * 10 for i in range(8)]
    assert (tmp_path / "died").exists()
    # Dask may recompute a task whose result died with the worker; what the caller gets
    # (and writes) is still one result per item, in order.
    done = {int(p.name.split("-")[1]) for p in tmp_path.glob("done-*")}
    assert done == set(range(8))


def test_nested_use_keeps_the_running_cluster(cluster_executor):
    client = cluster_executor.client
    with cluster_executor as inner:  # a job called inside another job's ``with``
        assert inner.client is client
        assert inner.map(square_with_seed, range(3), 0) == [(0, 0), (1, 1), (2, 4)]
    assert cluster_executor.client is client
    assert client.status == "running"


def test_results_are_released_as_they_are_yielded(cluster_executor):
    client = cluster_executor.client
    results = cluster_executor.imap(square_with_seed, range(200), 0)
    for i, result in enumerate(results):
        assert result == (i, i * i)
        if i == 149:  # yielded results are no longer held on the cluster
            assert len(client.futures) < 100  # (all 200 if the futures were kept)
    results.close()


def test_local_workers_run_one_thread_and_reuse_their_heap(cluster_executor):
    """Two workers on two cores: no helper threads (Open3D's TBB pool, Numba's) competing
    with the other worker's task, and glibc's default heap, not the nanny's 64 KiB trim
    threshold that maps and faults in every array above 128 KiB afresh (~29000 page
    faults per model against a few hundred)."""
    for state in cluster_executor.map(worker_state, range(2)):
        assert state["trim"] == OUTER_TRIM
        assert state["numba_threads"] == 1
        assert state["threads_added"] == 0
        assert state["page_faults"] < 5000
