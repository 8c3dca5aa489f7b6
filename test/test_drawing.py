"""The figures' worker processes: results as in this process, and never outliving the command."""

import os
import signal
import subprocess
import sys
import time

from asrc_ros.drawing import Drawing


def _area(w, h):
    return w * h


def test_a_figure_drawn_by_a_worker_is_what_this_process_would_draw():
    with Drawing(2) as pool, Drawing(0) as here:
        done = [pool.draw(_area, w, 3) for w in range(5)]
        assert [f.result() for f in done] == [here.draw(_area, w, 3).result()
                                              for w in range(5)] == [0, 3, 6, 9, 12]


def test_the_workers_end_when_the_command_is_killed():
    code = ('import os, time\nfrom asrc_ros.drawing import Drawing\nd = Drawing(2)\n'
            'print(" ".join(str(p) for p in d._pool._processes), flush=True)\ntime.sleep(60)\n')
    proc = subprocess.Popen([sys.executable, '-c', code], stdout=subprocess.PIPE, text=True)
    workers = [int(p) for p in proc.stdout.readline().split()]
    assert len(workers) == 2
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and any(_alive(p) for p in workers):
        time.sleep(0.05)
    assert not any(_alive(p) for p in workers), workers


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        with open(f'/proc/{pid}/stat') as fh:       # a zombie is gone, only not reaped
            return fh.read().split(') ')[-1][0] != 'Z'
    except FileNotFoundError:
        return False
