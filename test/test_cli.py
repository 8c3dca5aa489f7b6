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
    for key in ('rms_ep_m', 'rms_tau_nm', 'max_ep_m', 'rms_ep_truth_m'):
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
    from asrc_ros.core.config import load_params
    from asrc_ros.core.experiment import result_from_arrays, run, settling_band
    from asrc_ros.core.schema import validate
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
