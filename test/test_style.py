"""The ament_python style checks, as ``ament_flake8`` and ``ament_pep257`` run them.

flake8 with the ROS 2 line length (99) over the package, the tests, the benchmarks and the
launch file; pydocstyle with ``ament_pep257``'s convention (pep257) and its ignore list.
"""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TREES = ['asrc_ros', 'test', 'bench', 'launch']
AMENT_PEP257_IGNORE = ['D100', 'D101', 'D102', 'D103', 'D104', 'D105', 'D106', 'D107',
                       'D203', 'D212', 'D404']


def _run(module: str, *args: str) -> subprocess.CompletedProcess:
    pytest.importorskip(module)
    return subprocess.run([sys.executable, '-m', module, *args, *TREES], cwd=ROOT,
                          capture_output=True, text=True)


def test_flake8_clean():
    out = _run('flake8', '--max-line-length', '99')
    assert out.returncode == 0, out.stdout + out.stderr


def test_pep257_clean():
    out = _run('pydocstyle', '--convention=pep257',
               '--add-ignore=' + ','.join(AMENT_PEP257_IGNORE))
    assert out.returncode == 0, out.stdout + out.stderr
