"""Entry points: each command goes through asrc_ros.entry; Ctrl-C in its imports is one line."""

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

from asrc_ros import entry

ROOT = Path(__file__).resolve().parents[1]


def test_every_console_script_and_ros2_run_executable_goes_through_the_entry_module():
    # setup.py's console_scripts (the installed metadata may be a build's, mid-write)
    scripts = dict(re.findall(r"'(asrc_\w+) = ([\w.:]+)'", (ROOT / 'setup.py').read_text()))
    assert scripts == {name: f'asrc_ros.entry:{name}' for name in entry.COMMANDS}
    execs = {p.name: p.read_text() for p in (ROOT / 'resource' / 'exec').iterdir()}
    assert set(execs) == set(entry.COMMANDS)
    for name, text in execs.items():
        assert f'exec "$py" -m asrc_ros.entry {name} "$@"' in text, name
    for module, _ in entry.COMMANDS.values():
        assert importlib.util.find_spec(module) is not None, module


@pytest.mark.parametrize('node, code, err', [(False, 130, ['asrc_x: error: interrupted']),
                                             (True, 0, [])], ids=['a tool', 'a node'])
def test_ctrl_c_while_a_command_imports_its_module(node, code, err, tmp_path, monkeypatch,
                                                   capsys):
    (tmp_path / 'asrc_slow_import.py').write_text('raise KeyboardInterrupt\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(entry.COMMANDS, 'asrc_x', ('asrc_slow_import', node))
    assert entry.entry('asrc_x')() == code
    assert capsys.readouterr().err.splitlines() == err


def test_a_command_by_name_and_an_unknown_one():
    ok = subprocess.run([sys.executable, '-m', 'asrc_ros.entry', 'asrc_run', '--params-file',
                         'asrc1', '--duration', '0.2', '--json'], capture_output=True, text=True,
                        timeout=120)
    assert ok.returncode == 0 and '"rms_ep_m"' in ok.stdout, ok.stderr
    bad = subprocess.run([sys.executable, '-m', 'asrc_ros.entry', 'asrc_nope'],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2
    assert bad.stderr.startswith('asrc_ros.entry: error: give a command: asrc_run, ')
    assert bad.stderr.count('\n') == 1
