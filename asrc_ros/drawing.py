"""
Figures drawn in worker processes forked at a command's start, each with matplotlib imported.

matplotlib's import and a figure's drawing are most of what a report costs. A
:class:`Drawing` forks its workers at once: they import matplotlib on the other core while
the command reads its bags or runs its sweep, and then draw the figures side by side.
``draw(fn, *args)`` queues one figure (a module-level function and picklable arguments) and
returns a future of what ``fn`` returns. With ``processes=0``, or where there is no ``fork``,
each figure is drawn at once in this process.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any, Callable

__all__ = ['Drawing']


def _warm(parent: int) -> None:
    """Start a worker: it ends with the command; Ctrl-C is the command's; matplotlib now."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:                                # Linux: killed when the command dies, even by SIGKILL
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)     # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:          # the command died before the line above ran
        os._exit(0)
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot  # noqa: F401


class Drawing:
    """Worker processes that draw figures; a context manager (its exit waits for them)."""

    def __init__(self, processes: int = 2) -> None:
        self._pool: ProcessPoolExecutor | None = None
        self._queued = 0
        if processes > 0 and 'fork' in multiprocessing.get_all_start_methods():
            self._pool = ProcessPoolExecutor(processes, initializer=_warm,
                                             initargs=(os.getpid(),),
                                             mp_context=multiprocessing.get_context('fork'))
            for _ in range(processes):
                self._pool.submit(int)          # one task each: every worker forks now

    def draw(self, fn: Callable[..., Any], *args: Any) -> Future:
        """Queue ``fn(*args)``; return the future of its result."""
        if self._pool is not None:
            self._queued += 1
            return self._pool.submit(fn, *args)
        done: Future = Future()
        done.set_result(fn(*args))
        return done

    def close(self) -> None:
        """Wait for the figures queued, then stop the workers (at once if none was)."""
        if self._pool is None:
            return
        if not self._queued:            # an error or Ctrl-C: no wait for matplotlib's import
            for proc in list(getattr(self._pool, '_processes', {}).values()):
                proc.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._pool = None

    def __enter__(self) -> Drawing:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
