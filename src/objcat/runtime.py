"""Every process-wide setting objcat makes, in one place, made only when asked.

Importing ``objcat`` changes nothing in the process. The ``objcat`` command calls
:func:`configure` before it runs a command, and every Dask worker of an
:class:`objcat.parallel.Executor` runs it when it starts (a worker set-up callback); a
program that uses objcat as a library calls it once at start, before it imports a
stage (the tests do so in ``tests/conftest.py``, the benchmarks at their top):

- Numba's threading layer and pool width (environment variables Numba reads once, when it
  is imported; so before any stage is);
- the LLVM options under which the normal kernels vectorise (:func:`configure_llvm`,
  called by ``objcat.geometry.normals`` before its kernels compile: they must hold
  whenever those compile, since a kernel compiled without them would be cached so, and
  loading LLVM only for that keeps ``objcat --version`` fast);
- the Dask settings of the local clusters ``--workers N`` starts (:data:`DASK_CONFIG`);
- no cyclic garbage collection while the ILP cover loop runs (:func:`gc_paused`).

Thread-pool limits that matter only around one call (BLAS inside the scene pipeline's
small products) stay ``threadpoolctl`` blocks at that call.
"""

from __future__ import annotations

import gc
import os
from collections.abc import Iterator
from contextlib import contextmanager

#: numba tries TBB first and warns when the installed TBB is too old; OpenMP (libgomp,
#: installed by scripts/setup.sh) is as good for our kernels, and the fallback order stays.
NUMBA_THREADING_LAYER_PRIORITY = "omp tbb workqueue"

#: The stencil loop of the normals reads 36 samples at run-time offsets and writes the
#: surfels, so LLVM must check at run time that the output does not overlap the input:
#: about 40 pointer checks, while its defaults allow 8 and leave the loop scalar (2x
#: slower). Raising the limits (process-wide, at compile time only) lets it vectorise;
#: the checks cost a few comparisons per run of pixels, and they keep every loop correct.
LLVM_OPTIONS = ("-runtime-memory-check-threshold=512", "-vectorize-memory-check-threshold=1024")

#: Dask settings of the local clusters that ``--workers N`` starts (measured in
#: docs/dask.md, "Where the time went"). The nanny's default MALLOC_TRIM_THRESHOLD_=65536
#: also turns off glibc's growing mmap threshold, so every array above 128 KiB (a view's
#: rays, depth maps, the 64^3 voxel grid) is a fresh mmap whose pages fault in again:
#: 40x the page faults and about 15% more CPU per model than in this process. The
#: statistical profiler (every 10 ms), the event-loop health tick (20 ms), the memory
#: monitors (100 ms, in the workers and in their nannies here) and the system monitor
#: that feeds the dashboard (500 ms) wake the event loops, which then compete with the
#: tasks for the two cores: 3.5% of a core while idle, 1.4% with these settings.
DASK_CONFIG = {
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}

_llvm_done = False


def configure() -> None:
    """Make the process-wide settings that must precede the stages' imports
    (idempotent). Numba's variables only take effect if Numba is not imported yet; an
    explicit ``NUMBA_*`` variable wins."""
    from objcat.threads import limit_numba  # reads OMP_NUM_THREADS once (objcat.threads)

    os.environ.setdefault("NUMBA_THREADING_LAYER_PRIORITY", NUMBA_THREADING_LAYER_PRIORITY)
    limit_numba()  # one thread per Dask worker process, as OMP_NUM_THREADS says


def configure_llvm() -> None:
    """Set :data:`LLVM_OPTIONS` in this process's LLVM (once; before kernels compile)."""
    global _llvm_done
    if _llvm_done:
        return
    import llvmlite.binding as llvm

    for option in LLVM_OPTIONS:
        llvm.set_option("", option)
    _llvm_done = True


@contextmanager
def gc_paused() -> Iterator[None]:
    """No cyclic garbage collection inside the block: a search allocates hundreds of
    thousands of small tuples (open-list entries, table keys) that make no cycles, and the
    collector walking them costs more than they ever hold."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()

