"""The package builds both ways: colcon (ament_python) and a plain pip install."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from asrc_ros.entry import COMMANDS

ROOT = Path(__file__).resolve().parents[1]
EXECUTABLES = tuple(COMMANDS)
BIN = Path(sys.executable).parent
#: an installed copy's run, on the Python kernels: its subject is the layout, and a fresh copy
#: has no compiled kernels (numba would compile them, a minute, for a 1 s run)
NO_JIT = {'ASRC_JIT': '0'}


def run(cmd, **kw):
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300,
                          stdin=subprocess.DEVNULL, **kw)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc


def check_layout(prefix: Path):
    assert (prefix / 'share/ament_index/resource_index/packages/asrc_ros').is_file()
    assert (prefix / 'share/asrc_ros/package.xml').is_file()
    for name in ('asrc1', 'asrc2', 'asmc', 'pid', 'pioneer3'):
        assert (prefix / f'share/asrc_ros/config/{name}.yaml').is_file()
    assert (prefix / 'share/asrc_ros/config/fastdds_localhost.xml').is_file()   # dds.py's


@pytest.mark.skipif(shutil.which('colcon', path=str(BIN)) is None, reason='colcon not installed')
def test_colcon_build_installs_an_ament_package(tmp_path):
    env = dict(os.environ, AMENT_PREFIX_PATH=str(Path(sys.prefix)),
               PATH=f'{BIN}{os.pathsep}{os.environ["PATH"]}')
    run([str(BIN / 'colcon'), '--log-base', str(tmp_path / 'log'), 'build',
         '--base-paths', str(ROOT), '--build-base', str(tmp_path / 'build'),
         '--install-base', str(tmp_path / 'install')], cwd=tmp_path, env=env)
    prefix = tmp_path / 'install' / 'asrc_ros'
    check_layout(prefix)
    for name in EXECUTABLES:
        exe = prefix / 'lib' / 'asrc_ros' / name               # where `ros2 run` looks
        assert exe.is_file() and os.access(exe, os.X_OK), name
    site = next(prefix.glob('lib/python3*/site-packages'))
    exe = prefix / 'lib' / 'asrc_ros' / 'asrc_run'
    proc = run([str(exe), '--params-file', 'asrc1', '--duration', '1', '--json'], cwd=tmp_path,
               env=dict(env, PYTHONPATH=str(site), AMENT_PREFIX_PATH=str(prefix), **NO_JIT))
    assert '"rms_ep_m"' in proc.stdout


def test_pip_install_puts_data_files_under_the_prefix(tmp_path):
    had_dev_install = (BIN / 'asrc_run').exists()
    # --ignore-installed: never uninstall the environment's own (editable) copy first
    run([sys.executable, '-m', 'pip', 'install', '--quiet', '--no-deps', '--no-build-isolation',
         '--ignore-installed',
         '--prefix', str(tmp_path / 'prefix'), str(ROOT)], cwd=tmp_path)
    prefix = tmp_path / 'prefix'
    check_layout(prefix)
    assert (prefix / 'bin' / 'asrc_run').is_file()
    assert (BIN / 'asrc_run').exists() == had_dev_install     # the environment's copy survives
    for name in EXECUTABLES:                                  # `ros2 run` finds them here
        exe = prefix / 'lib' / 'asrc_ros' / name
        assert exe.is_file() and os.access(exe, os.X_OK), name
    site = next(prefix.glob('lib/python3*/site-packages'))
    env = dict(os.environ, PYTHONPATH=str(site), PATH=f'{BIN}{os.pathsep}{os.environ["PATH"]}',
               **NO_JIT)
    proc = run([str(prefix / 'lib' / 'asrc_ros' / 'asrc_run'), '--params-file', 'asrc1',
                '--duration', '1', '--json'], cwd=tmp_path, env=env)
    assert '"rms_ep_m"' in proc.stdout
