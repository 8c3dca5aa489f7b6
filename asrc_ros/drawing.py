"""
Figures drawn in worker processes forked from one that imported matplotlib at the start.

matplotlib's import and a figure's drawing are most of what a report costs. A
:class:`Drawing` forks a server process at once: it imports matplotlib (:mod:`asrc_ros._agg`)
on the other core while the command reads its bags or runs its sweep, then forks its figure
workers from itself, matplotlib in place (one import, not one per worker, and no new
interpreter to start). ``draw(fn, *args)`` sends one figure (a module-level function and
picklable arguments) and returns a future of what ``fn`` returns. With ``processes=0``, or
where there is no ``fork``, each figure is drawn at once in this process.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import threading
import traceback
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from functools import partial
from multiprocessing.connection import Connection
from typing import Any, Callable

__all__ = ['Drawing']

#: how long a server may take to stop on SIGTERM before it is killed [s]
STOP_S = 5.0

_SIGNALS = {signal.SIGINT, signal.SIGTERM}


def _detach() -> None:
    """In a server or worker: Ctrl-C is the command's; it ends with its parent, even on SIGKILL."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # SIGTERM stops it, whatever handler the command had (a node's, or SIG_IGN) when it forked
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:                                # Linux
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)     # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _worker(server_end: int) -> None:
    """Start a figure worker: as the server, and without the server's end of the pipe.

    The command then sees the pipe close when the server ends, whatever its workers do.
    """
    _detach()
    os.close(server_end)


def _serve(conn: Connection, processes: int, parent: int) -> None:
    """Serve as the figures' server: import matplotlib, then draw what ``conn`` sends."""
    if os.getppid() != parent:          # the command died before PR_SET_PDEATHSIG was set
        return
    import asrc_ros._agg  # noqa: F401
    sending = threading.Lock()

    def reply(key: int, done: Future) -> None:
        error = done.exception()
        try:
            with sending:
                conn.send((key, error, None if error else done.result()))
        except Exception as exc:        # an error that does not pickle: its text
            with sending:
                conn.send((key, RuntimeError(f'{type(error).__name__}: {error} ({exc})'),
                           None))

    context = multiprocessing.get_context('fork')
    with ProcessPoolExecutor(processes, mp_context=context, initializer=_worker,
                             initargs=(conn.fileno(),)) as pool:
        while True:
            try:
                job = conn.recv()
            except (EOFError, OSError):
                break
            if job is None:
                break
            key, fn, args = job
            pool.submit(fn, *args).add_done_callback(partial(reply, key))


class Drawing:
    """A figure server and its workers; a context manager (its exit waits for the figures)."""

    def __init__(self, processes: int = 2) -> None:
        self._conn: Connection | None = None
        self._pid = 0
        self._futures: dict[int, Future] = {}
        self._sent = 0
        if processes > 0 and 'fork' in multiprocessing.get_all_start_methods():
            self._conn, theirs = multiprocessing.Pipe()
            parent = os.getpid()
            # held until the server has its own dispositions: a stop or Ctrl-C at once is
            # then the server's default, not the command's handler run in the server
            mask = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
            try:
                self._pid = os.fork()
            except OSError:             # no process to spare: the figures are drawn here
                self._pid = -1
            if self._pid == 0:          # the server; os._exit: none of the command's exit
                code = 1
                try:
                    _detach()
                    signal.pthread_sigmask(signal.SIG_SETMASK, mask)
                    self._conn.close()
                    _serve(theirs, processes, parent)
                    code = 0
                except BaseException:
                    traceback.print_exc()
                finally:
                    os._exit(code)
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)
            theirs.close()
            if self._pid < 0:
                self._conn.close()
                self._conn = None
                return
            self._reader = threading.Thread(target=self._read, name='drawing', daemon=True)
            self._reader.start()

    def _read(self) -> None:
        """Settle each figure's future as its result comes; fail the rest if the server ends."""
        assert self._conn is not None
        while True:
            try:
                key, error, value = self._conn.recv()
            except (EOFError, OSError):
                break
            done = self._futures.pop(key)
            if error is not None:
                done.set_exception(error)
            else:
                done.set_result(value)
        for done in list(self._futures.values()):
            if not done.done():
                done.set_exception(BrokenProcessPool('the figures\' server ended'))

    def draw(self, fn: Callable[..., Any], *args: Any) -> Future:
        """Send ``fn(*args)`` to a worker; return the future of its result."""
        done: Future = Future()
        if self._conn is None:
            done.set_result(fn(*args))
            return done
        key = self._sent
        self._sent += 1
        self._futures[key] = done
        try:
            self._conn.send((key, fn, args))
        except OSError as exc:
            self._futures.pop(key, None)
            done.set_exception(BrokenProcessPool(f'the figures\' server ended ({exc})'))
        except Exception as exc:        # arguments that do not pickle
            self._futures.pop(key, None)
            done.set_exception(exc)
        return done

    def close(self, at_once: bool = False) -> None:
        """Wait for the figures sent, then stop the server and its workers.

        With ``at_once`` (an error, Ctrl-C) or when no figure was sent, the server is stopped
        without waiting (its workers end with it); the figures still due then fail.
        """
        if self._conn is None:
            return
        if at_once or not self._sent:
            os.kill(self._pid, signal.SIGTERM)
            self._reader.join(STOP_S)
            if self._reader.is_alive():     # not stopped (a signal blocked): it must end
                os.kill(self._pid, signal.SIGKILL)
        else:
            try:
                self._conn.send(None)
            except OSError:
                pass
        self._reader.join()
        self._conn.close()
        self._conn = None
        try:
            os.waitpid(self._pid, 0)
        except ChildProcessError:       # reaped by someone else
            pass

    def __enter__(self) -> Drawing:
        return self

    def __exit__(self, kind, *exc) -> None:
        self.close(at_once=kind is not None)
