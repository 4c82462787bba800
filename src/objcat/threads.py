"""How wide this process's own thread pools may be.

Dask starts every worker process with ``OMP_NUM_THREADS=1`` (``dask worker`` and local
clusters alike), so that N single-threaded workers on N cores do not each run a pool as
wide as the machine. NumPy's BLAS follows that variable by itself; objcat makes its other
pools follow it too: Open3D's ray casting and scene building (TBB), and Numba's parallel
loops. Two workers whose ray casts each wait for a TBB helper thread that the other
worker's task has taken the core from lose more wall time than the helper saves (see
docs/dask.md, "Where the time went"). Unset, every pool uses all cores as before.
"""

from __future__ import annotations

import os

ENV = "OMP_NUM_THREADS"


def process_threads() -> int:
    """The thread count ``OMP_NUM_THREADS`` asks for, or 0 (the libraries' own default:
    all cores) when it is unset or not a positive integer."""
    try:
        threads = int(os.environ.get(ENV, ""))
    except ValueError:
        return 0
    return max(threads, 0)


#: The width as this process started, read once when this module is first imported (by
#: ``objcat.runtime.configure``, a stage that sizes a pool, or an Executor before it starts
#: a cluster; as BLAS and Numba read theirs when they load): a local cluster's nannies put
#: ``OMP_NUM_THREADS=1`` into this process's environment for the workers they spawn, which
#: must not narrow the pools of the process that started them.
THREADS = process_threads()


def limit_numba() -> None:
    """Give Numba's pool the width ``OMP_NUM_THREADS`` asks for; must run before Numba is
    imported (Numba reads ``NUMBA_NUM_THREADS`` once, and ignores the OpenMP variable)."""
    if THREADS:
        os.environ.setdefault("NUMBA_NUM_THREADS", str(min(THREADS, os.cpu_count() or 1)))
