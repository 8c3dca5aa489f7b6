"""
Where a sweep's chunks run: in this process, on a local Dask cluster, or on a Dask scheduler.

The runs are cut into chunks (several runs per task, so the scheduling costs stay small next
to the work); each finished chunk is handed to ``on_done`` in the driver, which writes it, so
a worker that dies only loses the chunk it was running, and Dask runs that again elsewhere.
"""

from __future__ import annotations

import logging
import math
import os
from typing import Callable, Sequence

from ..core.errors import AsrcError
from .plan import RunSpec, SweepPlan
from .runner import DEFAULT_BOUND_RAD, run_chunk

__all__ = ['default_workers', 'chunk_size', 'chunks', 'execute']

OnDone = Callable[[list], None]


def default_workers() -> int:
    """Return the machine's cores (those this process may use)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def chunk_size(n_runs: int, workers: int) -> int:
    """Return the runs per task: about eight tasks per worker, at most 50 runs each."""
    return max(1, min(50, math.ceil(n_runs / max(1, 8 * workers))))


def chunks(specs: Sequence[RunSpec], size: int) -> list[list[tuple]]:
    """Return the runs as tuples (what a task pickles), ``size`` per chunk."""
    rows = [(s.run, s.config, [list(p) for p in s.point], s.draw) for s in specs]
    return [rows[i:i + size] for i in range(0, len(rows), size)]


def execute(plan: SweepPlan, specs: Sequence[RunSpec], on_done: OnDone, *, workers: int = 0,
            scheduler: str | None = None, chunk: int | None = None, series: bool = True,
            bound: float = DEFAULT_BOUND_RAD) -> None:
    """
    Run ``specs`` and hand each finished chunk's results to ``on_done``.

    ``workers`` 0 runs in this process; N > 0 starts a local Dask cluster of N single-threaded
    worker processes; ``scheduler`` (``tcp://host:8786``) uses a running cluster instead. A
    KeyboardInterrupt cancels what is left and propagates, after every chunk finished so far
    has been handed over.
    """
    if not specs:
        return
    data = plan.to_dict()
    if not scheduler and workers <= 0:
        for part in chunks(specs, chunk or 1):
            on_done(run_chunk(data, part, series, bound))
        return
    from dask.distributed import Client, LocalCluster, as_completed
    cluster = None
    try:
        if scheduler:
            try:
                client = Client(scheduler, timeout='5s')
            except (OSError, TimeoutError, ValueError) as exc:
                raise AsrcError(f'--scheduler {scheduler}: cannot reach the Dask scheduler '
                                f'({exc})') from None
        else:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.ERROR)
            client = Client(cluster)
        n_workers = max(1, len(client.scheduler_info().get('workers', {})) or workers)
        parts = chunks(specs, chunk or chunk_size(len(specs), n_workers))
        futures = client.map(run_chunk, [data] * len(parts), parts, [series] * len(parts),
                             [bound] * len(parts), pure=False, retries=2)
        try:
            for future in as_completed(futures):
                on_done(future.result())
        except BaseException:
            client.cancel(futures)
            raise
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()
