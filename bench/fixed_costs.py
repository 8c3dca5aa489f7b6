"""
What a user waits for: each command's whole wall time, against its target and a baseline.

Every row is timed ``--rounds`` times (median, min and max printed) on this checkout and on a
baseline commit (``--baseline``, default the commit before), side by side in the same rounds,
so that the host's drift (a third within minutes here) falls on both alike. The baseline is
checked out in a temporary git worktree and run from there with this venv (``PYTHONPATH``).

    python bench/fixed_costs.py                        # all rows, 5 rounds, baseline HEAD~1
    python bench/fixed_costs.py --rows run,analyze --baseline d1d1e67
    python bench/fixed_costs.py --no-baseline --rounds 3

Rows (issue 22's): ``run`` (``asrc_run`` of the 60 s paper run, ``--json``), ``mc10``,
``mc400``, ``mc2000`` (``asrc_sweep --monte-carlo N --perturb pioneer3.base_mass=20%`` into a
fresh ``--out``), ``analyze`` (``asrc_analyze`` of one 60 s bag with ``--out``), ``launch``
(``ros2 launch asrc_ros asrc_sim.launch.py`` until the first torque on ``/wheel_torques``).
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
SWEEP = ['-m', 'asrc_ros.cli.sweep', '--params-file', 'config/asrc1.yaml',
         '--perturb', 'pioneer3.base_mass=20%', '--monte-carlo']

#: row: (what, target [s], argv after python, or None for the launch)
ROWS = {
    'run': ('asrc_run --params-file config/asrc1.yaml --json (60 s run)', 0.5,
            ['-m', 'asrc_ros.cli.run', '--params-file', 'config/asrc1.yaml', '--json']),
    'mc10': ('asrc_sweep ... --monte-carlo 10 --out D', 1.5, [*SWEEP, '10']),
    'mc400': ('asrc_sweep ... --monte-carlo 400 --out D', 3.5, [*SWEEP, '400']),
    'mc2000': ('asrc_sweep ... --monte-carlo 2000 --out D', 10.0, [*SWEEP, '2000']),
    'analyze': ('asrc_analyze bags/paper/asmc --out D (one 60 s bag)', 1.0,
                ['-m', 'asrc_ros.cli.analyze', 'bags/paper/asmc']),
    'launch': ('ros2 launch asrc_ros asrc_sim.launch.py -> first torque', 2.5, None),
}


BIN = Path(PY).parent


def _env(tree: Path, domain: int) -> dict:
    return dict(os.environ, PYTHONPATH=str(tree), ROS_DOMAIN_ID=str(domain),
                ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                PATH=f'{BIN}{os.pathsep}{os.environ.get("PATH", "")}',
                AMENT_PREFIX_PATH=os.environ.get('AMENT_PREFIX_PATH') or sys.prefix)


def _timed(argv: list[str], tree: Path, env: dict) -> float:
    """Run ``argv`` in ``tree`` to its end; return its wall time [s]."""
    start = time.perf_counter()
    done = subprocess.run(argv, cwd=tree, env=env, capture_output=True, text=True,
                          timeout=600, stdin=subprocess.DEVNULL)
    took = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f'fixed_costs: {" ".join(argv)} in {tree}: exit {done.returncode}\n'
                         f'{done.stderr[-2000:]}')
    return took


class _Torques:
    """An rclpy node of this process that notes when a torque arrives on /wheel_torques."""

    def __init__(self, domain: int) -> None:
        os.environ.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
        import asrc_ros  # noqa: F401  (its DDS set-up, as the nodes': loopback alone)
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from std_msgs.msg import Float64MultiArray
        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('fixed_costs', context=self.context)
        self.first: float | None = None
        self.node.create_subscription(Float64MultiArray, '/wheel_torques', self._on, 10)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _on(self, _msg) -> None:
        if self.first is None:
            self.first = time.perf_counter()

    def time_launch(self, tree: Path, env: dict, timeout: float = 30.0) -> float:
        """Start the launch; return the seconds to the first torque; stop it."""
        ros2 = str(BIN / 'ros2')
        launch = [ros2, 'launch', 'asrc_ros', 'asrc_sim.launch.py'] if tree == ROOT else \
            [ros2, 'launch', str(tree / 'launch' / 'asrc_sim.launch.py')]
        self.first = None
        start = time.perf_counter()
        proc = subprocess.Popen(launch, cwd=tree, env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, start_new_session=True)
        try:
            while self.first is None and time.perf_counter() - start < timeout:
                self.executor.spin_once(timeout_sec=0.01)
        finally:
            os.killpg(proc.pid, signal.SIGINT)
            try:
                proc.wait(15)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        if self.first is None:
            raise SystemExit(f'fixed_costs: no torque within {timeout:g} s of {" ".join(launch)}')
        took = self.first - start
        end = time.perf_counter() + 1.0          # what the stopped nodes still had in flight
        while time.perf_counter() < end:
            self.executor.spin_once(timeout_sec=0.05)
        return took

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.context)


def _baseline(rev: str, keep: Path) -> Path:
    """Check ``rev`` out in a worktree under ``keep``; set it up as its venv.sh does; return it."""
    tree = keep / f'baseline-{rev.replace("/", "_")}'
    if not tree.exists():
        subprocess.run(['git', 'worktree', 'add', '--detach', str(tree), rev], cwd=ROOT,
                       check=True, capture_output=True)
    prebuild = next((m for m in ('loop.prebuild', 'prebuild')
                     if (tree / 'asrc_ros/core' / f"{m.replace('.', '/')}.py").exists()),
                    'fastloop')
    subprocess.run([PY, '-m', f'asrc_ros.core.{prebuild}'], cwd=tree, check=True,
                   env=_env(tree, 0), capture_output=True)
    if 'compileall' in (tree / 'scripts/venv.sh').read_text():      # as its set-up does
        subprocess.run([PY, '-m', 'compileall', '-q', '-j', '0', 'asrc_ros'], cwd=tree,
                       check=True, capture_output=True)
    return tree


def _measure(row: str, tree: Path, env: dict, scratch: Path, torques) -> float:
    argv = ROWS[row][2]
    if argv is None:
        return torques.time_launch(tree, env)
    argv = [PY, *argv]
    if row != 'run':
        out = Path(tempfile.mkdtemp(dir=scratch))
        shutil.rmtree(out)                       # a fresh --out: nothing to resume
        argv += ['--out', str(out)]
    return _timed(argv, tree, env)


def main() -> int:
    """Time the rows; print one line per row and a table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--rows', default=','.join(ROWS), help=f'of {", ".join(ROWS)}')
    ap.add_argument('--rounds', type=int, default=5)
    ap.add_argument('--baseline', default='HEAD~1', metavar='REV')
    ap.add_argument('--no-baseline', action='store_true')
    ap.add_argument('--domain', type=int, default=91, help='ROS_DOMAIN_ID of the launch row')
    args = ap.parse_args()
    rows = [r.strip() for r in args.rows.split(',') if r.strip()]
    unknown = [r for r in rows if r not in ROWS]
    if unknown:
        ap.error(f'--rows {",".join(unknown)}: not a row; one of {", ".join(ROWS)}')
    if 'launch' in rows and not (BIN / 'ros2').exists():
        ap.error(f'the launch row needs ros2 in {BIN}: ../shared/ros2cli/install {BIN.parent}')
    scratch = Path(tempfile.mkdtemp(prefix='fixed_costs-'))
    trees = {'now': ROOT}
    if not args.no_baseline:
        trees['base'] = _baseline(args.baseline, scratch)
    torques = _Torques(args.domain) if 'launch' in rows else None
    got: dict[tuple[str, str], list[float]] = {(r, t): [] for r in rows for t in trees}
    try:
        for k in range(args.rounds):
            for row in rows:
                for name, tree in (trees.items() if k % 2 == 0 else
                                   reversed(list(trees.items()))):
                    got[row, name].append(_measure(row, tree, _env(tree, args.domain),
                                                   scratch, torques))
                print(f'round {k + 1}: {row}: ' + ', '.join(
                    f'{name} {got[row, name][-1]:.2f} s' for name in trees), flush=True)
    finally:
        if torques is not None:
            torques.close()
        if 'base' in trees:
            subprocess.run(['git', 'worktree', 'remove', '--force', str(trees['base'])],
                           cwd=ROOT, capture_output=True)
        shutil.rmtree(scratch, ignore_errors=True)
    head = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=ROOT,
                          capture_output=True, text=True).stdout.strip()
    if subprocess.run(['git', 'status', '--porcelain', '--untracked-files=no'], cwd=ROOT,
                      capture_output=True, text=True).stdout.strip():
        head += ' and its uncommitted changes'
    print(f'\n{time.strftime("%Y-%m-%d %H:%M")}, {os.cpu_count()} cores, load '
          f'{os.getloadavg()[0]:.1f}; median (min-max) of {args.rounds}; now = {head}'
          + ('' if args.no_baseline else f', baseline = {args.baseline}'))
    print('| command | now [s] | target [s] | met |'
          + ('' if args.no_baseline else ' baseline [s] | now / baseline |'))
    print('|---|---|---|---|' + ('' if args.no_baseline else '---|---|'))
    for row in rows:
        what, target, _ = ROWS[row]
        cells = []
        for name in trees:
            v = got[row, name]
            cells.append(f'{statistics.median(v):.2f} ({min(v):.2f}-{max(v):.2f})')
        now = statistics.median(got[row, 'now'])
        line = f'| `{what}` | {cells[0]} | {target:g} | {"yes" if now <= target else "no"} |'
        if not args.no_baseline:
            line += f' {cells[1]} | {now / statistics.median(got[row, "base"]):.2f} |'
        print(line)
    return 0


if __name__ == '__main__':
    sys.exit(main())
