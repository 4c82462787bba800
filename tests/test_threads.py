"""objcat's own thread pools follow OMP_NUM_THREADS, as Dask sets it in its workers."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import objcat
from objcat.threads import process_threads

SOURCES = str(Path(objcat.__file__).parents[1])  # this objcat, not another installed one


@pytest.mark.parametrize(("value", "threads"), [(None, 0), ("1", 1), ("3", 3), ("", 0),
                                                ("two", 0), ("-2", 0), ("0", 0)])
def test_process_threads_reads_omp_num_threads(monkeypatch, value, threads):
    if value is None:
        monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    else:
        monkeypatch.setenv("OMP_NUM_THREADS", value)
    assert process_threads() == threads


@pytest.mark.parametrize(("omp", "numba_threads"), [("1", 1), (None, os.cpu_count())])
def test_numba_pool_follows_omp_num_threads(omp, numba_threads):
    """Numba reads its own variable once, at import: objcat.runtime.configure() (which
    the CLI and every Dask worker call first) sets it."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS")} | {"PYTHONPATH": SOURCES}
    if omp is not None:
        env["OMP_NUM_THREADS"] = omp
    out = subprocess.run([sys.executable, "-c",
                          "import objcat.runtime as r; r.configure(); import numba; "
                          "print(numba.get_num_threads())"],
                         env=env, capture_output=True, text=True, check=True)
    assert int(out.stdout) == numba_threads
