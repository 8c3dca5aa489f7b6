"""Helpers shared by the command-line tools."""

from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ['config_dirs', 'config_path', 'fail']


def config_dirs() -> list[Path]:
    """Where shipped parameter files live: the source tree, then the install prefixes."""
    here = Path(__file__).resolve()
    dirs = [here.parents[2] / 'config',                        # the source tree
            Path(sys.prefix) / 'share' / 'asrc_ros' / 'config']
    # the prefix this copy is installed under: <prefix>/lib/pythonX.Y/site-packages/asrc_ros
    for parent in here.parents:
        if parent.name == 'lib':
            dirs.append(parent.parent / 'share' / 'asrc_ros' / 'config')
            break
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / 'share' / 'asrc_ros' / 'config')
    return dirs


def config_path(name: str) -> Path:
    """
    Resolve a parameter file: an existing path as is, else a bare name such as ``asrc1``.

    A name that is found nowhere is returned unchanged, so the reader reports it.
    """
    path = Path(name)
    if path.exists() or os.sep in name or '/' in name:
        return path
    file = name if name.endswith(('.yaml', '.yml')) else f'{name}.yaml'
    for d in config_dirs():
        if (d / file).is_file():
            return d / file
    return path


def fail(prog: str, message: str, code: int = 2) -> int:
    """Print ``prog: error: message`` on one line to stderr; return the exit code."""
    print(f'{prog}: error: {message}', file=sys.stderr)
    return code
