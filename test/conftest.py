"""
Shared test set-up.

DDS discovery stays on this machine; ``ros``, a private ROS session; the soak, started at the
beginning of the session so that it runs beside the other tests.
"""

import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
# a suite started in the background of a non-interactive shell (``./scripts/test &``) inherits
# SIGINT ignored, and so does every process it starts: ``ros2 launch`` then never stops on the
# Ctrl-C the tests send (four launch tests failed so). Take it back, for us and our children
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

#: seconds the soak runs (the issue asks for at least 5 minutes)
SOAK_SECONDS = float(os.environ.get('ASRC_SOAK_SECONDS', '300'))
_soak: dict = {}


@pytest.fixture
def ros():
    """Yield a :class:`rosutil.RosSession` in its own ROS_DOMAIN_ID; its nodes stop afterwards."""
    from rosutil import RosSession
    session = RosSession()
    yield session
    session.close()


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(session, config, items):
    """Start the soak now if it was selected, in its own domain, and judge it last."""
    soak = [item for item in items if item.get_closest_marker('soak')]
    if not soak:
        return
    items[:] = [item for item in items if item not in soak] + soak
    from rosutil import RosSession
    out = Path(tempfile.mkdtemp(prefix='asrc_soak_')) / 'soak.json'
    log = open(out.with_suffix('.log'), 'w')
    driver = Path(__file__).resolve().parent / 'soak_driver.py'
    _soak['proc'] = subprocess.Popen(
        [sys.executable, str(driver), '--domain', str(RosSession.next_domain()),
         '--duration', str(SOAK_SECONDS), '--out', str(out)],
        stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    _soak['out'] = out


@pytest.fixture
def soak():
    """Return the soak driver started at collection: its process and its result file."""
    if 'proc' not in _soak:
        pytest.skip('the soak starts only when collected with the session')
    return _soak['proc'], _soak['out'], SOAK_SECONDS


def pytest_sessionfinish(session, exitstatus):
    """No soak outlives the session (an interrupted run)."""
    proc = _soak.get('proc')
    if proc is not None and proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()


def pytest_terminal_summary(terminalreporter):
    """List the ``ros2`` commands that hung and were killed (and, if repeatable, made again)."""
    helper = sys.modules.get('ros2cli')          # imported only by the tests that drive ros2
    if helper is not None and helper.HUNG:
        terminalreporter.section('ros2 commands that hung')
        for line in helper.HUNG:
            terminalreporter.line(line)
