"""asrc_run as a user runs it: output, files, and one clear line for every mistake."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from asrc_ros.cli.run import main

ROOT = Path(__file__).resolve().parents[1]


def asrc_run(*args, cwd=ROOT):
    return subprocess.run([sys.executable, '-m', 'asrc_ros.cli.run', *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


def test_json_metrics_and_time_series(tmp_path):
    out = tmp_path / 'run'
    proc = asrc_run('--params-file', 'config/asrc1.yaml', '--duration', '5', '--json',
                    '--set', 'asrc.varpi=0.3', '--out', str(out))
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads(proc.stdout)
    for key in ('rms_ep_m', 'rms_tau', 'max_ep_m', 'rms_ep_truth_m'):
        assert metrics[key] > 0.0
    assert metrics['samples'] == 250 and metrics['controller'] == 'asrc'
    assert metrics['plant'] == 'pioneer3' and metrics['max_e_rad'] >= metrics['rms_e_rad']
    assert json.loads((out / 'metrics.json').read_text()) == metrics
    with (out / 'timeseries.csv').open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 250
    for col in ('t', 'e_r', 'e_f_l', 'norm_xi', 'tau_r', 'theta_hat_0', 'theta_hat_1', 'gamma',
                'rho_hat', 'branch', 'payload_on', 'x_truth', 'E_p', 'E_p_truth'):
        assert col in rows[0]
    assert float(rows[1]['t']) == pytest.approx(0.02)


def test_bare_config_name_is_the_shipped_file_and_set_changes_the_run(capsys):
    def metrics(*args):
        assert main([*args, '--duration', '3', '--json']) == 0
        return json.loads(capsys.readouterr().out)

    by_path = metrics('--params-file', 'config/asrc1.yaml')
    assert metrics('--params-file', 'asrc1') == by_path
    assert metrics('--params-file', 'asrc1', '--set', 'asrc.varpi=0.1')['rms_ep_m'] != \
        by_path['rms_ep_m']


def test_paper_mode_prints_table(capsys):
    assert main(['--paper', '--duration', '2']) == 0
    out = capsys.readouterr().out
    assert 'ASRC1 varpi=0.1' in out and 'ASMC' in out and '0.053' in out


@pytest.mark.parametrize('args, fragment', [
    (['--params-file', 'config/asrc1.yaml', '--set', 'asrc.varpy=0.3'],
     "did you mean 'asrc.varpi'"),
    (['--params-file', 'config/asrc1.yaml', '--set', 'varpi=0.3'], 'now asrc.varpi'),
    (['--params-file', 'config/asrc1.yaml', '--duration', '-1'], 'must be a number of seconds'),
    (['--params-file', 'config/asrc1.yaml', '--set', 'asrc.gamma0=0.05'],
     'asrc.gamma0 = 0.05: must be > asrc.beta'),
    (['--params-file', 'config/asrc1.yaml', '--set', 'asrc.varpi=0'],
     'asrc.varpi = 0.0: must be in [0.001, 10]'),
    (['--params-file', 'config/asrc1.yaml', '--set', 'asrc_simulator.plant=arm2'],
     "joints = ['right_wheel_joint', 'left_wheel_joint']: must be the arm2 plant's joints"),
    (['--params-file', 'no/such.yaml'], 'cannot read parameter file'),
    (['--params-file', 'config/asrc1.yaml', '--out', '/proc/nope/x'], 'cannot write'),
    ([], 'give --params-file'),
])
def test_mistakes_give_one_line_and_exit_2(args, fragment):
    proc = asrc_run(*args, '--duration', '1') if '--duration' not in args else asrc_run(*args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith('asrc_run: error: ') and fragment in lines[0]
    assert 'Traceback' not in proc.stderr


def test_malformed_yaml_file(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('asrc_controller:\n  ros__parameters:\n    asrc.varpi: [0.5\n')
    proc = asrc_run('--params-file', str(bad), '--duration', '1')
    assert proc.returncode == 2 and 'malformed YAML' in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_paper_mode_writes_one_directory_per_run(tmp_path):
    assert main(['--paper', '--duration', '1', '--json', '--out', str(tmp_path)]) == 0
    dirs = sorted(p.name for p in tmp_path.iterdir())
    assert dirs == ['asmc', 'asrc1_varpi0.1', 'asrc1_varpi0.3', 'asrc1_varpi0.5', 'asrc2']
    for d in tmp_path.iterdir():
        assert (d / 'timeseries.csv').stat().st_size > 0
        assert json.loads((d / 'metrics.json').read_text())['samples'] == 50


@pytest.mark.parametrize('config', ['asrc1', 'arm2'])
def test_result_from_arrays_rebuilds_a_runs_metrics(config):
    # what asrc_experiment and asrc_analyze do with recorded samples, without ROS
    from asrc_ros.core.config.files import load_params
    from asrc_ros.core.loop.experiment import result_from_arrays, run, settling_band
    from asrc_ros.core.config.schema import validate
    params = load_params([ROOT / 'config' / f'{config}.yaml'])
    c, sim = params['asrc_controller'], params['asrc_simulator']
    ref = run(c, sim, 2.0)
    s, names = ref.signals, ref.state_names
    stamps = np.array([int(round(t * 1e9)) for t in s['t']])
    table = np.column_stack([s[n] for n in names])
    poses = np.column_stack([s.get(k, np.zeros(len(stamps)))
                             for k in ('x_truth', 'y_truth', 'phi_truth')])
    order = np.arange(len(stamps))[::-1]                      # the order comes from the stamps
    n = len(stamps) // 2
    got = result_from_arrays(stamps[order], names, table[order], validate(
        'asrc_simulator', sim).plant, c['controller'], stamps[order], poses[order], n=n,
        band=settling_band(c)).metrics
    want = run(c, sim, n * (s['t'][1] - s['t'][0])).metrics
    assert got.samples == want.samples == n and got.plant == want.plant == sim['plant']
    numbers = {k: v for k, v in want.as_dict().items() if isinstance(v, float)}
    assert {k: got[k] for k in numbers} == pytest.approx(numbers, rel=1e-12)
    assert (got.controller, got.settling_s) == (want.controller, want.settling_s)


# --------------------------------------------------------------------------- every example shown

#: the commands whose --set examples must run, by their module in asrc_ros.cli
EXAMPLE_PROGS = {'asrc_run': 'run', 'asrc_experiment': 'experiment', 'asrc_sweep': 'sweep',
                 'asrc_whatif': 'whatif'}
#: a concrete NAME=VALUE in a help text (the metavars, NAME=VALUE, are upper case)
ASSIGNMENT = r'\b([a-z][\w.]*=[^\s,;)\]]+)'


def _cli(prog: str):
    import importlib
    return importlib.import_module(f'asrc_ros.cli.{EXAMPLE_PROGS[prog]}')


def help_examples() -> list[tuple[str, str]]:
    """Every NAME=VALUE example of each command's --help, as a command line of that command."""
    import re
    lines = []
    for prog in EXAMPLE_PROGS:
        text = ' '.join(_cli(prog)._parser().format_help().split())
        for example in re.findall(ASSIGNMENT, text):
            bag = ' BAG --out NEWBAG' if prog == 'asrc_whatif' else ''
            lines.append((f'{prog} --help', f'{prog} --params-file asrc1 --set {example}{bag}'))
    return lines


def shown_command_lines() -> list[tuple[str, str]]:
    """
    Every command line of the four commands in their module docstrings and the docs' code.

    The docs' code blocks and inline code with --set; synopses ([...], ...) left out.
    """
    import re
    texts = [(f'asrc_ros/cli/{module}.py', _cli(prog).__doc__, False)
             for prog, module in EXAMPLE_PROGS.items()]
    texts += [(str(f.relative_to(ROOT)), f.read_text(), True)
              for f in (ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md')))]
    lines = []
    for where, text, markdown in texts:
        text = re.sub(r'\\{1,2}\n\s*', ' ', text)              # continued lines
        found = [line.strip() for line in text.splitlines()]
        if markdown:
            found += [span for span in re.findall(r'`([^`\n]+)`', text) if '--set' in span]
        lines += [(where, line) for line in found
                  if line.split(' ', 1)[0] in EXAMPLE_PROGS and ' --' in line and
                  '...' not in line and '[' not in line]
    return lines


def refusal(line: str) -> str | None:
    """
    Why the command ``line`` is refused (its parser, its files, --set, --compare ...); None if not.

    Parsed by the command's own parser, then validated as the command validates it: a sweep's
    plan and preflight (one 0.1 s run per law), anything else as asrc_run's 0.1 s run of the
    same files and overrides (asrc1 when it names none: the paper bags' what-if default).
    """
    import contextlib
    import io
    import shlex
    from asrc_ros.core.params.errors import AsrcError
    words = shlex.split(line, comments=True)
    cli, err = _cli(words[0]), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            args = cli._parser().parse_args(words[1:])
        except SystemExit:
            return err.getvalue().strip().splitlines()[-1]
        if words[0] == 'asrc_sweep':
            try:
                cli.preflight(cli._plan(args))
            except AsrcError as exc:
                return str(exc)
            return None
        paper = getattr(args, 'paper', False)
        argv = [a for f in (args.params_file or ([] if paper else ['asrc1']))
                for a in ('--params-file', f)]
        argv += [a for text in args.overrides for a in ('--set', text)]
        argv += ['--paper'] * paper + ['--duration', '0.1', '--json']
        if main(argv) != 0:
            return err.getvalue().strip()
    return None


def test_every_set_example_the_help_texts_and_docs_show_is_accepted(monkeypatch):
    monkeypatch.chdir(ROOT)                       # the docs name config/ relatively
    examples = help_examples()
    shown = shown_command_lines()
    assert {line.split()[0] for _, line in examples} == set(EXAMPLE_PROGS)
    assert len(examples) >= 6 and len(shown) >= 20
    assert sum('--set' in line for _, line in shown) >= 6
    refused = [f'{where}: {line}: {why}' for where, line in examples + shown
               if (why := refusal(line)) is not None]
    assert refused == []


def test_the_example_check_refuses_a_refused_form():
    """The check would have caught asrc_run --help's old example, and a wrong option."""
    assert 'now asrc.varpi' in refusal('asrc_run --params-file asrc1 --set varpi=0.3')
    assert "did you mean 'asrc.varpi'" in refusal(
        'asrc_sweep --params-file pioneer3 --compare asrc1@asrc.varpy=0.1')
    assert 'unrecognized arguments: --rate' in refusal('asrc_whatif BAG --out X --rate 2')
    assert refusal('asrc_experiment --params-file arm2 --set asmc.epsilon=0.5') is None
