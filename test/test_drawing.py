"""The figures' server and workers: results as here, errors back, never outliving the command."""

import os
import pickle
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures.process import BrokenProcessPool

import psutil
import pytest

from asrc_ros.drawing import STOP_S, Drawing


def _area(w, h):
    return w * h


def _where():
    """This process, its parent and whether matplotlib is already imported here."""
    return os.getpid(), os.getppid(), 'matplotlib.pyplot' in sys.modules


def _fail(text):
    raise ValueError(text)


def _wait(seconds):
    time.sleep(seconds)
    return seconds


def test_a_figure_drawn_by_a_worker_is_what_this_process_would_draw():
    with Drawing(2) as pool, Drawing(0) as here:
        done = [pool.draw(_area, w, 3) for w in range(5)]
        assert [f.result() for f in done] == [here.draw(_area, w, 3).result()
                                              for w in range(5)] == [0, 3, 6, 9, 12]


def test_the_workers_fork_from_one_server_that_imported_matplotlib():
    with Drawing(2) as pool:
        seen = [pool.draw(_where).result(timeout=60) for _ in range(4)]
    pids, parents, imported = zip(*seen)
    assert all(imported)                    # before the figure: the server's import, forked
    assert os.getpid() not in pids
    server, = set(parents)                  # one server, not this process, forked them all
    assert server != os.getpid()
    assert len(set(pids)) <= 2


def test_a_failing_figure_raises_its_error_and_the_others_are_still_drawn():
    with Drawing(2) as pool:
        bad, good = pool.draw(_fail, 'no such column: E_p'), pool.draw(_area, 2, 3)
        with pytest.raises(ValueError, match='no such column: E_p'):
            bad.result(timeout=60)
        assert good.result(timeout=60) == 6


def test_arguments_that_do_not_pickle_fail_their_future_alone():
    with Drawing(2) as pool:
        bad = pool.draw(_area, threading.Lock(), 1)
        with pytest.raises((TypeError, pickle.PicklingError)):
            bad.result(timeout=5)
        assert pool.draw(_area, 4, 1).result(timeout=60) == 4


def test_an_error_in_the_command_stops_the_figures_still_due():
    start = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        with Drawing(2) as pool:
            slow = pool.draw(_wait, 30.0)
            raise KeyboardInterrupt
    assert time.monotonic() - start < 20.0      # not the 30 s figure's end
    with pytest.raises(BrokenProcessPool):
        slow.result(timeout=5)


def test_the_server_and_workers_end_when_the_command_is_killed():
    code = ('import os, psutil, time\nfrom asrc_ros.drawing import Drawing\n'
            'if __name__ == "__main__":\n'
            '    d = Drawing(2)\n'
            '    d.draw(os.getpid).result(60)\n'
            '    kids = psutil.Process().children(recursive=True)\n'
            '    print(" ".join(str(p.pid) for p in kids), flush=True)\n'
            '    time.sleep(60)\n')
    proc = subprocess.Popen([sys.executable, '-c', code], stdout=subprocess.PIPE, text=True)
    pids = [int(p) for p in proc.stdout.readline().split()]
    assert len(pids) == 3                   # the server and its two workers
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.05)
    assert not any(_alive(p) for p in pids), pids


def _alive(pid: int) -> bool:
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


@pytest.mark.parametrize('inherited', [signal.SIG_IGN, lambda signum, frame: None],
                         ids=['ignored', 'a handler that returns'])
@pytest.mark.parametrize('sent', [0, 1])
def test_the_server_stops_whatever_sigterm_did_in_the_command(inherited, sent):
    before = signal.signal(signal.SIGTERM, inherited)   # as a node's spin_nodes leaves it
    try:
        start = time.monotonic()
        with Drawing(2) as pool:
            if sent:
                assert pool.draw(_area, 2, 2).result(timeout=60) == 4
        # no figure sent: SIGTERM stops it, before the fallback's SIGKILL at STOP_S
        assert time.monotonic() - start < (30.0 if sent else STOP_S)
    finally:
        signal.signal(signal.SIGTERM, before)


def test_no_process_to_fork_draws_here_and_leaves_the_signals_unblocked(monkeypatch):
    def no_fork():
        raise BlockingIOError(11, 'Resource temporarily unavailable')
    monkeypatch.setattr(os, 'fork', no_fork)
    with Drawing(2) as pool:
        assert pool.draw(_where).result(timeout=5)[0] == os.getpid()
    assert not signal.pthread_sigmask(signal.SIG_BLOCK, set()) & {signal.SIGINT, signal.SIGTERM}
