"""One execution layer for the heavy jobs (dataset builds, model databases, cross-validation).

Three back ends behind one ``Executor``:

- in-process (default): nothing to start, plain function calls;
- a local multi-process Dask cluster (``--workers N``);
- any running Dask cluster (``--scheduler tcp://HOST:PORT``, or the
  ``DASK_SCHEDULER_ADDRESS`` environment variable that Dask itself uses).

Results always come back in input order (``imap`` streams them in that order as soon as
each is ready), so a job that writes its output as it goes writes the same bytes whatever
ran it. Tasks get Dask retries, and Dask reschedules the tasks of a worker that dies, so a
killed worker neither loses nor duplicates work. Tasks should take small arguments (paths,
seeds, indices) and return small results; ``share`` sends a large input to every worker
once instead of with every task.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import AbstractContextManager
from typing import Any, TypeVar

from objcat import runtime
from objcat.console import counter, progress
from objcat.errors import InputError

T = TypeVar("T")
R = TypeVar("R")

SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"


def add_execution_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``--workers`` / ``--scheduler`` options every heavy command shares."""
    group = parser.add_argument_group("execution")
    group.add_argument("--workers", type=int, default=0, metavar="N",
                       help="run on a local Dask cluster of N worker processes "
                            "(default: in this process)")
    group.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run on an existing Dask cluster, e.g. tcp://10.0.0.5:8786 "
                            f"(default: ${SCHEDULER_ENV} when set)")


def executor_from_args(args: argparse.Namespace) -> Executor:
    return Executor(workers=getattr(args, "workers", 0),
                    scheduler=getattr(args, "scheduler", None))


class Executor(AbstractContextManager):
    """Maps a function over items on the chosen back end.

    Use it as a context manager to keep one cluster for several jobs; entering it again
    (a job called inside another's ``with``) reuses the running cluster, and ``imap``
    outside any ``with`` starts one just for that call."""

    def __init__(self, workers: int = 0, scheduler: str | None = None, retries: int = 2):
        if workers < 0:
            raise InputError("--workers", f"must be >= 0, got {workers}")
        self.workers = workers
        self.scheduler = scheduler or (os.environ.get(SCHEDULER_ENV) if not workers else None)
        self.retries = retries
        self._client = None
        self._cluster = None
        self._depth = 0

    @property
    def distributed(self) -> bool:
        return bool(self.workers or self.scheduler)

    @property
    def client(self):
        """The running ``distributed.Client`` (None in-process or before ``with``)."""
        return self._client

    def __enter__(self) -> Executor:
        self._depth += 1
        if self._depth > 1 or not self.distributed:
            return self
        import dask
        from distributed import Client, LocalCluster

        import objcat.threads  # noqa: F401  (reads this process's width before the nannies
        # put OMP_NUM_THREADS=1 into its environment for their workers)

        try:
            if self.scheduler:
                self._client = Client(self.scheduler, timeout="20s")
            else:
                # no dashboard; the scheduler's HTTP endpoint on a free port, so that
                # clusters of other users (default port 8787) are no obstacle. The nannies
                # read the settings once, so restarted workers get them too.
                with dask.config.set(runtime.DASK_CONFIG):
                    self._cluster = LocalCluster(
                        n_workers=self.workers, threads_per_worker=1, processes=True,
                        dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"})
                    self._client = Client(self._cluster)
            # every worker (and any that joins or restarts) sets objcat's process-wide
            # options before its first task imports a stage
            self._client.register_worker_callbacks(runtime.configure)
        except OSError as exc:
            self._depth -= 1
            if self._cluster is not None:
                self._cluster.close()
                self._cluster = None
            raise InputError(self.scheduler or "--workers",
                             f"cannot reach the Dask scheduler ({exc})") from None
        return self

    def __exit__(self, *exc_info) -> None:
        self._depth = max(self._depth - 1, 0)
        if self._depth:
            return
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()
        self._client = self._cluster = None

    def share(self, value: Any) -> Any:
        """Send a large input to every worker once; pass the result as a task argument.
        (In-process, or before the executor is entered, the value itself.)"""
        if self._client is None:
            return value
        return self._client.scatter(value, broadcast=True, hash=False)

    def imap(self, func: Callable[..., R], items: Sequence[T], *args: Any,
             desc: str = "working") -> Iterator[R]:
        """``func(item, *args)`` for each item, yielded in input order with a progress bar.

        One task per item; each result is fetched once and its future released as soon
        as it is yielded, so finished results do not pile up in the workers' memory.
        Tasks left when the caller stops early (an error, a ``break``) are cancelled."""
        items = list(items)
        with self:
            if self._client is None:
                for item in progress(items, desc, total=len(items)):
                    yield func(item, *args)
                return
            yield from self._imap_distributed(func, items, args, desc)

    def _imap_distributed(self, func: Callable[..., R], items: list[T], args: tuple,
                          desc: str) -> Iterator[R]:
        from distributed import as_completed

        futures = self._client.map(func, items, *[[a] * len(items) for a in args],
                                   pure=False, retries=self.retries)
        pending = {future.key: (i, future) for i, future in enumerate(futures)}
        completed = as_completed(futures, with_results=True)
        del futures
        ready: dict[int, R] = {}
        next_index = 0
        bar = counter(desc, len(items))
        try:
            for future, result in completed:
                ready[pending.pop(future.key)[0]] = result
                bar.update(1)
                while next_index in ready:
                    yield ready.pop(next_index)
                    next_index += 1
        finally:
            bar.close()
            if pending:
                self._client.cancel([f for _, f in pending.values()])

    def map(self, func: Callable[..., R], items: Iterable[T], *args: Any,
            desc: str = "working") -> list[R]:
        return list(self.imap(func, list(items), *args, desc=desc))
