"""
The real ROS 2 command line for the tests: ``ros2`` from the Jazzy wheels or a ROS install.

:func:`find_ros2` installs the wheels of ``../shared/ros2cli`` (the real ros2cli, launch and
launch_ros, built from their jazzy branches; ``ASRC_ROS2CLI`` names another folder) into the
test's virtual environment with their own ``install`` script, once, or takes a ``ros2``
already on PATH (a full ROS install). The package itself never imports them.

:class:`Ros2` runs ``ros2 VERB ...`` as a user would, in a private ROS_DOMAIN_ID with
localhost discovery and ``AMENT_PREFIX_PATH`` set to the environment (where the wheels' and
this package's ament index live). The verbs that look at the graph go through a daemon of the
helper's own, as in a user's shell: :class:`Ros2` starts it (``ros2 daemon start``) before its
first such command and stops it in :meth:`Ros2.close`, so none outlives a test. Without one,
each command discovers the graph itself in the ``--spin-time`` it is given, and here that
failed often (``ros2 lifecycle get`` with ``--spin-time 1`` said "Node not found" of a node
running for seconds in 5 of 8 tries, and in 3 of 8 with 2 s): the lifecycle test made 20
commands for its 7 and took 37-60 s. ``Ros2(..., daemon=False)`` gives every such verb
``--no-daemon`` instead.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from asrc_ros.dds import localhost_profile

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
#: verbs that accept --no-daemon (the others never use the daemon)
NO_DAEMON = {('param', v) for v in ('set', 'get', 'describe', 'dump', 'load', 'list')} | {
    ('topic', 'echo'), ('topic', 'list'), ('topic', 'info'), ('node', 'list'),
    ('node', 'info'), ('lifecycle', 'set'), ('lifecycle', 'get'), ('lifecycle', 'nodes'),
    ('service', 'list')}
#: verbs that wait (--timeout) for the node to appear
WAITS = {('param', v) for v in ('set', 'get', 'describe', 'dump', 'load')}
#: verbs that may be made again after a hang: the same parameter values again, or queries
REPEATABLE = WAITS | {('param', 'list'), ('node', 'list'), ('node', 'info'), ('topic', 'list'),
                      ('topic', 'info'), ('service', 'list'), ('lifecycle', 'get'),
                      ('lifecycle', 'nodes'), ('pkg', 'prefix'), ('pkg', 'executables')}
#: every command of the session that hung, with what it had printed (the summary shows them)
HUNG: list[str] = []
#: the domains of the helpers closed so far (none of them may have a daemon left)
CLOSED: list[int] = []
#: what a command prints when discovery has not caught up yet: try again
NOT_YET = ('Node not found', 'Unable to find node', 'does not appear to be published yet',
           'not available',
           'Could not determine the type', 'Waiting for service')


def find_ros2() -> tuple[Path | None, str]:
    """
    Return the ``ros2`` executable to test with, and how it was found (or why there is none).

    The install holds a lock on a file of the environment: the two xdist workers (or two
    runs) never install at once, nor take a half-installed ``ros2``.
    """
    import fcntl
    exe = BIN / 'ros2'
    wheels = Path(os.environ.get('ASRC_ROS2CLI', ROOT.parent / 'shared' / 'ros2cli'))
    installer = wheels / 'install'
    with open(Path(sys.prefix) / '.asrc_ros2cli.lock', 'w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if exe.exists():
            return exe, f'ros2 of {sys.prefix}'
        if installer.is_file():
            proc = subprocess.run([str(installer), sys.prefix], capture_output=True,
                                  text=True, timeout=600, stdin=subprocess.DEVNULL)
            if proc.returncode != 0 or not exe.exists():
                raise RuntimeError(f'{installer} {sys.prefix} failed:\n{proc.stdout}'
                                   f'{proc.stderr}')
            return exe, f'installed from {wheels}'
    on_path = shutil.which('ros2')
    if on_path:
        return Path(on_path), f'ros2 on PATH ({on_path})'
    return None, f'no ros2: neither {wheels}/install (the Jazzy ros2cli wheels) nor a ros2 ' \
                 'on PATH'


def _text(data) -> str:
    """Return what a killed command had printed (bytes or str, or nothing)."""
    if data is None:
        return ''
    return data.decode(errors='replace') if isinstance(data, bytes) else data


class Ros2:
    """``ros2`` commands in one private domain."""

    def __init__(self, exe: Path, domain: int, daemon: bool = True) -> None:
        self.exe = str(exe)
        self.domain = domain
        ament = os.environ.get('AMENT_PREFIX_PATH', '')
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(domain),
                        ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                        AMENT_PREFIX_PATH=os.pathsep.join(p for p in (sys.prefix, ament) if p),
                        PATH=f'{BIN}{os.pathsep}{os.environ.get("PATH", "")}')
        localhost_profile(self.env)            # on loopback alone (asrc_ros/dds.py)
        self.procs: list[subprocess.Popen] = []
        #: whether the graph verbs use a daemon, and whether it was started
        self.use_daemon = daemon
        self._daemon = False
        #: the commands that hung and were killed (and tried again)
        self.hangs: list[str] = []

    def _argv(self, args) -> list[str]:
        args = [str(a) for a in args]
        verb = tuple(args[:2])
        if verb in NO_DAEMON and '--no-daemon' not in args:
            if self.use_daemon and not self._daemon:
                self.daemon()
            if not self._daemon:
                # discovery without a daemon: spin a while to see the other nodes
                args[2:2] = ['--no-daemon', '--spin-time', '1']
        if verb in WAITS:
            args[2:2] = ['--timeout', '10']      # wait for the node's services to appear
        return [self.exe, *args]

    def run(self, *args, timeout: float = 20.0, attempts: int = 5, check: bool = True,
            cwd: Path | None = None, patience: float = 20.0) -> subprocess.CompletedProcess:
        """``ros2 ARGS``, again while discovery has not caught up or the command hangs.

        At least ``attempts`` tries, and for up to ``patience`` seconds: a verb's own node
        discovers the services of the others in a second or two, but on a loaded 2-core
        machine (the soak beside the suite) it took more than five once.

        An attempt still running after ``timeout`` seconds is killed and made again, as a
        user would Ctrl-C it and retry. ``ros2 param`` waits for the node's reply with no
        timeout (``spin_until_future_complete(node, future)`` in ros2param's api), so a reply
        lost while the two nodes were still discovering each other leaves it waiting forever:
        one ``ros2 param set`` of a CI run did, and the run's next test found the value that
        set's test would have put back. Only the verbs in :data:`REPEATABLE` are made
        again; a hung ``lifecycle set`` or ``topic pub`` fails the test at once (a repeat
        could change what it tests).
        """
        deadline = time.monotonic() + patience
        attempt = 0
        hung: list[str] = []
        while True:
            argv = self._argv(args)
            attempt += 1
            try:
                proc = subprocess.run(argv, capture_output=True, text=True, timeout=timeout,
                                      env=self.env, stdin=subprocess.DEVNULL, cwd=cwd)
            except subprocess.TimeoutExpired as exc:
                printed = f'{_text(exc.stdout)}{_text(exc.stderr)}'.strip()
                hung.append(f'attempt {attempt} still running after {timeout:g} s, killed; '
                            f'it had printed: {printed}'.strip())
                self.hangs.append(' '.join(argv))
                HUNG.append(f'ros2 {" ".join(map(str, args))} (domain {self.domain}): hung '
                            f'{timeout:g} s, killed, having printed {printed!r}')
                if attempt >= attempts or tuple(map(str, args[:2])) not in REPEATABLE:
                    raise AssertionError(f'ros2 {" ".join(map(str, args))} hung:\n'
                                         + '\n'.join(hung)) from None
                continue
            out = proc.stdout + proc.stderr
            if not any(s in out for s in NOT_YET) or \
                    (attempt >= attempts and time.monotonic() > deadline):
                break
            time.sleep(1.0)
        if check:
            assert proc.returncode == 0, f'ros2 {" ".join(map(str, args))}:\n{out}'
        return proc

    def run_all(self, commands, timeout: float = 20.0) -> list[subprocess.CompletedProcess]:
        """Independent ``ros2`` commands at once (each one's discovery takes seconds here).

        Each again while discovery has not caught up. Returned in order, not checked.
        """
        from concurrent.futures import ThreadPoolExecutor
        with ThreadPoolExecutor(len(commands)) as pool:
            return list(pool.map(lambda args: self.run(*args, timeout=timeout, check=False),
                                 commands))

    def start(self, *args, log: Path, cwd: Path | None = None) -> subprocess.Popen:
        """``ros2 ARGS`` in the background, in a process group of its own, output to ``log``."""
        proc = subprocess.Popen(self._argv(args), env=self.env, stdout=open(log, 'w'),
                                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True, cwd=cwd)
        proc.log_path = log  # type: ignore[attr-defined]
        self.procs.append(proc)
        return proc

    @staticmethod
    def interrupt(proc: subprocess.Popen, timeout: float = 20.0, group: bool = True) -> int:
        """Ctrl-C as a terminal sends it (to the whole process group), then wait."""
        if proc.poll() is None:
            if group:
                os.killpg(proc.pid, signal.SIGINT)
            else:
                proc.send_signal(signal.SIGINT)
        try:
            return proc.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            raise AssertionError(f'{proc.args} did not stop on SIGINT within {timeout:g} s')

    def daemon(self) -> 'Ros2':
        """Start this domain's daemon for the graph verbs (stopped by :meth:`close`)."""
        if not self._daemon:
            self.run('daemon', 'start')
            self._daemon = True
        return self

    def close(self) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGINT)
                    proc.wait(20)
                except (subprocess.TimeoutExpired, ProcessLookupError):
                    try:
                        os.killpg(proc.pid, signal.SIGKILL)
                    except ProcessLookupError:
                        pass
                    proc.wait()
        CLOSED.append(self.domain)
        if self._daemon:
            # `ros2 daemon stop` asks the daemon to shut down and returns; it exits a moment
            # later (it was still there once when looked for at once)
            self.run('daemon', 'stop', check=False)
            self._daemon = False
            if not _gone(self.domain, 5.0):
                for pid in daemons([self.domain]):   # a stop that did not reach it
                    try:
                        os.kill(pid, signal.SIGKILL)
                    except ProcessLookupError:
                        pass
                _gone(self.domain, 5.0)


def _gone(domain: int, timeout: float) -> bool:
    """Wait up to ``timeout`` s for no daemon of ``domain`` to be left; whether none is."""
    deadline = time.monotonic() + timeout
    while daemons([domain]):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def daemons(domains) -> list[int]:
    """Pids of the ros2 daemons of any of ``domains``.

    Jazzy's daemon runs as ``python -c "from ros2cli.daemon.daemonize import main; main()"
    --name ros2-daemon --ros-domain-id N ...`` (older ones as ``_ros2_daemon``, their domain in
    the environment).
    """
    wanted = {str(d) for d in domains}
    found = []
    for proc in Path('/proc').iterdir():
        if not proc.name.isdigit():
            continue
        try:
            argv = (proc / 'cmdline').read_bytes().decode(errors='replace').split('\0')
            if not any('ros2cli.daemon' in a or '_ros2_daemon' in a for a in argv):
                continue
            if '--ros-domain-id' in argv[:-1]:
                domain = argv[argv.index('--ros-domain-id') + 1]
            else:
                domain = dict(kv.split('=', 1) for kv in (proc / 'environ').read_bytes()
                              .decode(errors='replace').split('\0') if '=' in kv
                              ).get('ROS_DOMAIN_ID', '0')
        except OSError:
            continue
        if domain in wanted:
            found.append(int(proc.name))
    return found
