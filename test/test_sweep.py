"""asrc_sweep: plans, common random numbers, rows equal to asrc_run, resume, Ctrl-C, Dask."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from asrc_ros.cli import run as run_cli
from asrc_ros.core.params.errors import ConfigError
from asrc_ros.sweep.plan import Axis, Perturbation, RunSpec, SweepPlan
from asrc_ros.sweep.report import label, pareto_front, summarize
from asrc_ros.sweep.runner import run_one

BIN = Path(sys.executable).parent
METRIC_KEYS = ('rms_e_rad', 'max_e_rad', 'rms_tau', 'max_tau', 'chatter_hz',
               'tau_ripple')


def _env():
    return {**os.environ, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}


# -- the plan -------------------------------------------------------------------------------

def test_grid_axes_parse_lists_and_ranges():
    assert Axis.parse('asrc.varpi=0.1,0.3,0.5').values == (0.1, 0.3, 0.5)
    assert Axis.parse('asrc.alpha3=5:20:4').values == (5.0, 10.0, 15.0, 20.0)
    assert Axis.parse('controller=asrc,asmc').values == ('asrc', 'asmc')
    axes = (Axis.parse('asrc.varpi=0.1,0.5'), Axis.parse('asrc.alpha3=5,10,20'))
    plan = SweepPlan(params_files=('asrc1',), axes=axes)
    runs = plan.runs()
    assert [r.run for r in runs] == list(range(6))
    assert [dict(r.point) for r in runs[:3]] == [{'asrc.varpi': 0.1, 'asrc.alpha3': a}
                                                 for a in (5, 10, 20)]
    assert {r.draw for r in runs} == {-1}


@pytest.mark.parametrize('parse, text, message', [
    (Axis.parse, 'asrc.varpy=0.1', "did you mean 'asrc.varpi'"),
    (Axis.parse, 'asrc.varpi', 'expected NAME=v1,v2'),
    (Axis.parse, 'asrc.varpi=0.1,0.1', 'repeated'),
    (Axis.parse, 'asrc.varpi=0.1:0.5:0', 'count N >= 1'),
    (Axis.parse, 'asrc.varpi=0.1,.nan', 'not a finite number'),
    (Axis.parse, 'asrc.varpi=0.1,big', 'asrc.varpi'),
    (Perturbation.parse, 'pioneer3.base_mass=0%', r'in \(0, 100\]'),
    (Perturbation.parse, 'pioneer3.base_mass=2:1', 'LO < HI'),
    (Perturbation.parse, 'controller=10%', 'only numbers'),
    (Perturbation.parse, 'pioneer3.base_mas=10%', "did you mean 'pioneer3.base_mass'"),
])
def test_bad_grid_axes_and_perturbations_are_refused_with_the_reason(parse, text, message):
    with pytest.raises(ConfigError, match=message):
        parse(text)


def test_draws_are_common_random_numbers_and_do_not_move_when_more_are_added():
    perturb = (Perturbation.parse('pioneer3.base_mass=20%'),
               Perturbation.parse('pioneer3.disturbance_amplitude=0:0.05'))
    small = SweepPlan(params_files=('pioneer3',), compare=('asrc1', 'asmc'),
                      axes=(Axis.parse('asrc.varpi=0.1,0.5'),), draws=3, perturb=perturb,
                      seed=7)
    big = SweepPlan(params_files=('pioneer3',), compare=('asrc1',), draws=5, perturb=perturb,
                    seed=7)
    drawn = {}
    for spec in small.runs():
        params, values = small.params_of(spec)
        assert params['asrc_simulator']['pioneer3.base_mass'] == values['pioneer3.base_mass']
        drawn.setdefault(spec.draw, []).append(values)
    assert all(v == vals[0] for vals in drawn.values() for v in vals)   # every law and point
    for spec in big.runs()[:3]:
        assert big.params_of(spec)[1] == drawn[spec.draw][0]
    masses = [d[0]['pioneer3.base_mass'] for d in drawn.values()]
    assert len(set(masses)) == 3 and all(7.2 <= m <= 10.8 for m in masses)
    amps = drawn[0][0]['pioneer3.disturbance_amplitude']
    assert len(amps) == 2 and amps[0] != amps[1] and all(0 <= a <= 0.05 for a in amps)
    other = SweepPlan(params_files=('pioneer3',), draws=1, perturb=perturb, seed=8)
    assert other.params_of(other.runs()[0])[1] != drawn[0][0]


def test_draws_fill_their_range_uniformly():
    # +-P % means the whole of [v (1 - P), v (1 + P)], as --perturb's help says
    rng = np.random.default_rng(5)
    rel = np.array([Perturbation.parse('pioneer3.base_mass=20%').draw(9.0, rng)
                    for _ in range(4000)])
    assert rel.min() < 9.0 * 0.805 and rel.max() > 9.0 * 1.195 and 7.2 <= rel.min()
    assert np.std(rel) == pytest.approx(9.0 * 0.2 / np.sqrt(3.0), rel=0.05)   # uniform's
    span = np.array([Perturbation.parse('pioneer3.slip_ratio=0.1:0.5').draw(0.0, rng)
                     for _ in range(4000)])
    assert span.min() < 0.105 and span.max() > 0.495 and 0.1 <= span.min()
    assert np.std(span) == pytest.approx(0.4 / np.sqrt(12.0), rel=0.05)


def test_a_plan_round_trips_through_json_and_draws_need_perturbations():
    plan = SweepPlan(params_files=('asrc1',), axes=(Axis.parse('asrc.varpi=0.1,0.5'),),
                     draws=2, perturb=(Perturbation.parse('pioneer3.base_mass=1:2'),), seed=3)
    again = SweepPlan.from_dict(json.loads(json.dumps(plan.to_dict())))
    assert again == plan and again.fingerprint() == plan.fingerprint()
    assert again.runs() == plan.runs()
    with pytest.raises(ConfigError, match='needs --monte-carlo'):
        SweepPlan(params_files=('asrc1',), perturb=plan.perturb)
    with pytest.raises(ConfigError, match='needs at least one --perturb'):
        SweepPlan(params_files=('asrc1',), draws=3)


# -- a row is asrc_run ------------------------------------------------------------------------

def _asrc_run(capsys, files, sets, duration):
    argv = [a for f in files for a in ('--params-file', f)] + \
        [a for s in sets for a in ('--set', s)] + ['--duration', str(duration), '--json']
    assert run_cli.main(argv) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize('files, compare, grid, perturb', [
    (('pioneer3',), ('asrc1', 'asmc'), 'asrc.varpi=0.2,0.4',
     ('pioneer3.base_mass=20%', 'pioneer3.coulomb_friction=50%')),
    (('arm2',), ('arm2', 'arm2_asmc'), 'asrc.alpha=3.0,6.0',
     ('arm2.link_masses=10%', 'arm2.coulomb_friction=30%')),
], ids=['pioneer3', 'arm2'])
def test_every_sampled_row_equals_asrc_run_with_its_parameters(capsys, files, compare, grid,
                                                               perturb):
    plan = SweepPlan(params_files=files, compare=compare, axes=(Axis.parse(grid),), draws=2,
                     perturb=tuple(Perturbation.parse(p) for p in perturb), seed=11,
                     duration=1.5)
    specs = plan.runs()
    assert len(specs) == 8
    # the draws act: two draws of one law and grid point track differently
    assert run_one(plan, specs[0])[0]['rms_e_rad'] != run_one(plan, specs[1])[0]['rms_e_rad']
    for spec in (specs[1], specs[6]):                 # one lane of each law
        row, series = run_one(plan, spec)
        assert row['error'] == '' and row['bounded']
        sets = [f'{n}={json.dumps(v)}' for n, v in spec.point] + \
            [f'{n}={json.dumps(v)}' for n, v in plan.params_of(spec)[1].items()]
        ref = _asrc_run(capsys, (*files, spec.config), sets, plan.duration)
        for key, value in ref.items():
            if isinstance(value, float):
                assert row[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
            else:
                assert row[key] == value, key
        period = 0.02 if files == ('pioneer3',) else 1e-3
        assert series['t'][0] == 0.0
        assert series['t'][-1] == pytest.approx(1.5 - period, abs=1e-6)


def test_a_draw_that_breaks_a_parameter_is_a_failed_row_not_a_crash():
    plan = SweepPlan(params_files=('asrc1',), draws=40, seed=0, duration=0.2,
                     perturb=(Perturbation.parse('pioneer3.slip_ratio=0.1:0.5'),))
    rows = [run_one(plan, spec)[0] for spec in plan.runs()]
    bad = [r for r in rows if r['error']]
    assert bad and len(bad) < len(rows)           # slip_ratio drawn above slip_max = 0.2
    assert all('slip_ratio' in r['error'] and r['bounded'] is False for r in bad)
    assert all(r['draw.pioneer3.slip_ratio'] > 0.2 for r in bad)


def test_chunks_are_whole_blocks_of_lanes_about_eight_a_worker():
    from asrc_ros.core.loop.fastloop import LANES
    from asrc_ros.sweep.execute import chunk_size, chunks
    for n_runs in (1, 5, 30, 64, 70, 100, 333, 1000, 10_000):
        for workers in (1, 2, 3, 8):
            size = chunk_size(n_runs, workers)
            assert 1 <= size <= 6 * LANES
            assert size <= LANES or size % LANES == 0          # the lanes all busy
            if size < 6 * LANES:                              # about eight tasks a worker
                assert math.ceil(n_runs / size) >= min(n_runs, 8 * workers) // 2
    specs = [RunSpec(i, 'asrc1', (), i) for i in range(100)]
    parts = chunks(specs, chunk_size(100, 1))
    assert [len(p) for p in parts] == [16] * 6 + [4]
    assert [row[0] for part in parts for row in part] == list(range(100))


def test_in_this_process_the_runs_go_in_one_workers_chunks(monkeypatch):
    from asrc_ros.sweep import execute
    plan = SweepPlan(params_files=('asrc1',), draws=20, seed=0, duration=0.1,
                     perturb=(Perturbation.parse('pioneer3.base_mass=20%'),))
    sizes = []
    monkeypatch.setattr(execute, 'run_chunk', lambda data, part, series, bound: sizes.append(
        len(part)) or [({'run': r[0]}, None) for r in part])
    done = []
    with execute.Executor(workers=0) as ex:
        ex.run(plan, plan.runs(), done.extend)
    # side by side in the compiled loop as a worker runs them (before: one run a chunk)
    assert sizes == [3] * 6 + [2] and [row['run'] for row, _ in done] == list(range(20))


def test_a_chunk_runs_in_blocks_of_lanes_and_gives_each_runs_own_row(monkeypatch):
    from asrc_ros.core.loop import experiment
    from asrc_ros.core.loop.fastloop import LANES
    from asrc_ros.sweep import runner
    plan = SweepPlan(params_files=('asrc1',), draws=19, seed=0, duration=0.5,
                     perturb=(Perturbation.parse('pioneer3.slip_ratio=0.1:0.3'),
                              Perturbation.parse('pioneer3.base_mass=20%')))
    specs = plan.runs()
    blocks = []
    real = experiment.run_many

    def recorded(runs, duration, metrics_only=False):
        blocks.append((len(runs), metrics_only))
        return real(runs, duration, metrics_only)
    monkeypatch.setattr(experiment, 'run_many', recorded)
    together = runner.run_many(plan, specs)
    monkeypatch.undo()
    # only a block of runs' records at a time, and the blocks as even as they can be
    assert all(only for _, only in blocks)       # the records' metric signals alone
    blocks = [size for size, _ in blocks]
    assert blocks and max(blocks) <= LANES and max(blocks) - min(blocks) <= 1
    assert sum(blocks) == sum(1 for row, _ in together if 'error' not in row
                              or not row['error'].startswith('--perturb'))
    alone = [run_one(plan, spec) for spec in specs]
    assert any(row['error'] for row, _ in alone) and not all(row['error'] for row, _ in alone)
    for (row_a, series_a), (row_b, series_b) in zip(alone, together):
        assert list(row_b) == list(row_a)                # the same columns, in order
        assert {k: v for k, v in row_b.items() if k != 'wall_s'} == \
            {k: v for k, v in row_a.items() if k != 'wall_s'}
        assert (series_a is None) == (series_b is None)
        if series_a is not None:
            for key in series_a:
                np.testing.assert_array_equal(series_b[key], series_a[key])


# -- the report ---------------------------------------------------------------------------------

def test_the_pareto_front_is_the_non_dominated_points():
    pts = np.array([[1, 5], [2, 3], [3, 4], [4, 1], [2, 3], [5, 5], [np.nan, 0]])
    assert pareto_front(pts).tolist() == [True, True, False, True, True, False, False]


def test_wins_compare_the_same_draws_only():
    def row(law, draw, e):
        return {'run': draw, 'config': law, 'draw': draw, 'plant': 'pioneer3', 'error': '',
                'bounded': True, 'rms_ep_m': e, 'max_ep_m': e, 'rms_tau': 1.0,
                'chatter_hz': 0.0}
    rows = [row('a', 0, 1.0), row('a', 1, 3.0), row('a', 2, 1.0),
            row('b', 0, 2.0), row('b', 1, 2.0)]
    s = summarize(rows, planned=6)
    assert s['wins'] == {'a': {'b': 0.5}, 'b': {'a': 0.5}}
    assert s['laws']['a']['rms_ep_m']['p50'] == 1.0 and s['done'] == 5


# -- the command --------------------------------------------------------------------------------

def _sweep(*args, **kw):
    return subprocess.run([str(BIN / 'asrc_sweep'), *args], capture_output=True, text=True,
                          env=_env(), timeout=kw.get('timeout', 120), cwd=kw.get('cwd'))


def _interrupt(cmd, out, parts, group=False):
    """Start ``cmd``, send SIGINT once ``parts`` chunks are written; return its stderr.

    ``group``: to the whole process group, as a terminal's Ctrl-C (the run in a session).
    """
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=_env(), start_new_session=group)
    deadline = time.monotonic() + 60
    while len(list((out / 'parts').glob('*.parquet'))) < parts and time.monotonic() < deadline:
        time.sleep(0.02)
    if group:
        os.killpg(proc.pid, signal.SIGINT)
    else:
        proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    return err


def _table(out):
    return {r['run']: r for r in pq.read_table(out / 'runs.parquet').to_pylist()}


SWEEP = ('--params-file', 'asrc1', '--grid', 'asrc.varpi=0.1,0.3,0.5', '--monte-carlo', '4',
         '--perturb', 'pioneer3.base_mass=20%', '--duration', '1', '--seed', '5')


@pytest.fixture(scope='module')
def reference(tmp_path_factory):
    """The small sweep, run in this process: 12 runs, one per chunk."""
    out = tmp_path_factory.mktemp('ref') / 'sweep'
    done = _sweep(*SWEEP, '--workers', '0', '--out', str(out), '--json')
    assert done.returncode == 0, done.stderr
    return out, json.loads(done.stdout)


def test_the_sweep_writes_table_summary_report_and_figures(reference):
    out, summary = reference
    assert summary['done'] == summary['planned'] == 12 and summary['failed'] == 0
    rows = _table(out)
    assert sorted(rows) == list(range(12))
    assert {r['grid.asrc.varpi'] for r in rows.values()} == {0.1, 0.3, 0.5}
    assert all(r['bounded'] and math.isfinite(r['rms_ep_m']) for r in rows.values())
    for name in ('plan.json', 'summary.json', 'report.md', 'series.npz', 'bands.png',
                 'distribution.png', 'pareto.png'):
        assert (out / name).stat().st_size > 0, name
    assert not (out / 'heatmap.png').exists()            # one axis: no heatmap
    with np.load(out / 'series.npz') as s:
        assert s['error'].shape == (12, 50) and s['runs'].tolist() == list(range(12))
    assert summary['pareto'] and all(p['run'] in rows for p in summary['pareto'])


def test_csv_without_out_goes_to_sweeps_and_draws_no_figures(tmp_path):
    done = _sweep('--params-file', 'asrc1', '--grid', 'asrc.varpi=0.1,0.5', '--grid',
                  'asrc.alpha3=5,20', '--duration', '0.5', '--workers', '0', '--format', 'csv',
                  cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    (out,) = (tmp_path / 'sweeps').iterdir()
    assert (out / 'runs.csv').read_text().count('\n') == 5
    assert not list(out.glob('*.png'))
    assert '| asrc | 4 | 100.0 % |' in done.stdout       # the report on stdout


@pytest.mark.parametrize('args, message', [
    (('--params-file', 'asrc1', '--grid', 'asrc.varpi=-1,0.5'), 'asrc.varpi'),
    (('--params-file', 'asrc1', '--perturb', 'pioneer3.base_mass=5%'), 'needs --monte-carlo'),
    (('--params-file', 'nosuch'), 'nosuch'),
    (('--params-file', 'asrc1', '--workers', '-1'), '--workers -1'),
    (('--params-file', 'asrc1', '--monte-carlo', '2', '--perturb', 'pioneer3.base_mass=5%',
      '--seed', '-1'), '--seed -1: must be an integer >= 0'),
    (('--params-file', 'asrc1', '--scheduler', 'tcp://127.0.0.1:9', '--scheduler-timeout', '1'),
     'cannot reach the Dask'),
    (('--params-file', 'asrc1', '--scheduler-timeout', '0'), '--scheduler-timeout 0'),
])
def test_bad_sweeps_get_one_line_and_write_nothing(tmp_path, args, message):
    done = _sweep(*args, '--duration', '0.2', '--out', str(tmp_path / 's'), timeout=60)
    assert done.returncode == 2
    assert done.stderr.count('\n') == 1 and message in done.stderr, done.stderr
    assert done.stderr.startswith('asrc_sweep: error: ')


def test_another_sweep_in_the_same_out_is_refused(reference, tmp_path):
    out = tmp_path / 'sweep'
    assert _sweep(*SWEEP, '--grid', 'asrc.alpha3=5,10', '--workers', '0',
                  '--out', str(out)).returncode == 0
    done = _sweep(*SWEEP, '--workers', '0', '--out', str(out))
    assert done.returncode == 2 and 'holds another sweep' in done.stderr


def test_ctrl_c_keeps_what_is_done_and_the_same_command_resumes(reference, tmp_path):
    ref, _ = reference
    out = tmp_path / 'sweep'
    # a run a chunk, so that most of the sweep is still to come when the signal arrives
    err = _interrupt([str(BIN / 'asrc_sweep'), *SWEEP, '--workers', '0', '--chunk', '1',
                      '--out', str(out)], out, 3)
    first = _table(out)
    assert 3 <= len(first) < 12 and 'the same command resumes' in err
    stamps = {f.name: f.stat().st_mtime_ns for f in (out / 'parts').glob('*.parquet')}
    done = _sweep(*SWEEP, '--workers', '0', '--out', str(out), '--json')
    assert done.returncode == 0, done.stderr
    for name, mtime in stamps.items():                   # finished chunks were not rerun
        assert (out / 'parts' / name).stat().st_mtime_ns == mtime
    _same_rows(_table(out), _table(ref))


def test_ctrl_c_while_the_table_is_written_is_one_line_and_the_command_finishes_it(
        reference, tmp_path, monkeypatch, capsys):
    from asrc_ros.cli import sweep
    ref, _ = reference
    out = tmp_path / 'sweep'
    real = sweep.finish

    def interrupted(*args, **kw):
        raise KeyboardInterrupt
    monkeypatch.setattr(sweep, 'finish', interrupted)
    assert sweep.main([*SWEEP, '--workers', '0', '--out', str(out)]) == 130
    err = capsys.readouterr().err
    assert err == f'asrc_sweep: interrupted while writing the table and the report: 12 of 12 ' \
                  f'runs done in {out}; the same command resumes\n'
    monkeypatch.setattr(sweep, 'finish', real)
    assert sweep.main([*SWEEP, '--workers', '0', '--out', str(out), '--json']) == 0
    _same_rows(_table(out), _table(ref))


def _same_rows(rows, ref):
    assert sorted(rows) == sorted(ref)
    for run, row in rows.items():
        for key, value in ref[run].items():
            if key != 'wall_s':
                assert row[key] == value, (run, key)


def test_the_local_cluster_starts_only_for_work_that_outlasts_its_cost():
    from asrc_ros.sweep.execute import LOCAL_CLUSTER_S, WORKER_SHARE, cluster_pays
    # two workers: the cluster pays once here > LOCAL_CLUSTER_S + here / (2 WORKER_SHARE)
    even = LOCAL_CLUSTER_S / (1.0 - 1.0 / (2 * WORKER_SHARE))
    assert not cluster_pays(0.99 * even, 2) and cluster_pays(1.01 * even, 2)
    assert cluster_pays(1.01 * LOCAL_CLUSTER_S / (1.0 - 1.0 / (4 * WORKER_SHARE)), 4)
    assert not cluster_pays(1e6, 0)                     # no worker: never


def test_a_local_dask_cluster_gives_the_same_rows(reference, tmp_path):
    ref, _ = reference
    out = tmp_path / 'sweep'
    done = _sweep(*SWEEP, '--workers', '2', '--chunk', '2', '--out', str(out), '--json')
    assert done.returncode == 0, done.stderr
    _same_rows(_table(out), _table(ref))


def test_a_dask_worker_killed_mid_sweep_loses_nothing(reference, tmp_path):
    """Real `dask scheduler` and `dask worker` processes; one worker is killed while running."""
    ref, _ = reference
    sched_file = tmp_path / 'scheduler.json'
    procs = [subprocess.Popen([str(BIN / 'dask'), 'scheduler', '--host', '127.0.0.1',
                               '--port', '0', '--no-dashboard', '--scheduler-file',
                               str(sched_file)], env=_env(), stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 30
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        address = json.loads(sched_file.read_text())['address']
        for _ in range(2):
            procs.append(subprocess.Popen(
                [str(BIN / 'dask'), 'worker', address, '--nthreads', '1', '--no-nanny',
                 '--no-dashboard'], env=_env(), stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL))
        out = tmp_path / 'sweep'
        sweep = subprocess.Popen([str(BIN / 'asrc_sweep'), *SWEEP, '--monte-carlo', '8',
                                  '--scheduler', address, '--chunk', '1', '--out', str(out),
                                  '--json'], env=_env(), stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 60
        while len(list((out / 'parts').glob('*.parquet'))) < 2 and time.monotonic() < deadline:
            time.sleep(0.01)
        procs[1].kill()                                  # one worker dies mid-sweep
        stdout, stderr = sweep.communicate(timeout=120)
        assert sweep.returncode == 0, stderr
        assert json.loads(stdout)['done'] == 24
        rows, ref_rows = _table(out), _table(ref)
        assert sorted(rows) == list(range(24))
        local = SweepPlan.from_dict(json.loads((out / 'plan.json').read_text()))
        # the rows of the 4-draw reference are the first 4 draws of each grid point here
        for run, row in rows.items():
            point, draw = divmod(run, 8)
            if draw < 4:
                ref_row = ref_rows[point * 4 + draw]
                assert row['rms_ep_m'] == ref_row['rms_ep_m'] and row['draw'] == draw
        assert local.draws == 8
    finally:
        for p in procs:
            p.kill()
            p.wait(timeout=10)


def test_a_compared_file_takes_its_own_overrides():
    plan = SweepPlan(params_files=('pioneer3',), compare=('asrc1', 'asrc1@asrc.varpi=0.1',
                                                          'asmc@asmc.epsilon=0.2'))
    specs = plan.runs()
    ctrl = [plan.params_of(s)[0]['asrc_controller'] for s in specs]
    assert [c['asrc.varpi'] for c in ctrl[:2]] == [0.5, 0.1]
    assert ctrl[2]['controller'] == 'asmc' and ctrl[2]['asmc.epsilon'] == 0.2
    assert label({'config': 'config/asrc1.yaml@asrc.varpi=0.1'}) == 'asrc1@asrc.varpi=0.1'
    with pytest.raises(ConfigError, match='varpy'):
        SweepPlan(compare=('asrc1@asrc.varpy=1',)).params_of(RunSpec(0, 'asrc1@asrc.varpy=1',
                                                                     (), -1))


# -- tuning -------------------------------------------------------------------------------------

TUNE = ('--params-file', 'asrc1', '--tune', '10', '--range', 'asrc.varpi=0.05:1.0',
        '--range', 'asrc.alpha3=1:40:log', '--duration', '1', '--seed', '3', '--workers', '0')


def test_tuning_finds_a_non_dominated_front_and_resumes_after_ctrl_c(tmp_path):
    out = tmp_path / 'tune'
    _interrupt([str(BIN / 'asrc_sweep'), *TUNE, '--out', str(out)], out, 3)
    done = _sweep(*TUNE, '--out', str(out), '--json')
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    rows = _table(out)
    assert sorted(rows) == list(range(10))               # every trial once, none lost
    values = {r['run']: (r['rms_ep_m'], r['rms_tau']) for r in rows.values()}
    front = summary['tuning']['front']
    assert front and all(t['values'] == list(values[t['trial']]) for t in front)
    on = {t['trial'] for t in front}
    for t in on:                                         # nobody dominates a front trial
        assert not any(all(a <= b for a, b in zip(values[o], values[t])) and
                       values[o] != values[t] for o in values)
    for o in set(values) - on:                           # every other trial is dominated
        assert any(all(a <= b for a, b in zip(values[t], values[o])) for t in on)
    for r in rows.values():
        assert 0.05 <= r['grid.asrc.varpi'] <= 1.0 and 1.0 <= r['grid.asrc.alpha3'] <= 40.0
    assert '## Tuning: the non-dominated trials (tpe, 10 trials' in \
        (out / 'report.md').read_text()


@pytest.mark.parametrize('args, message', [
    (('--tune', '4'), 'needs at least one --range'),
    (('--range', 'asrc.varpi=0.1:1'), 'needs --tune N'),
    (('--tune', '4', '--range', 'asrc.varpi=1:0.1'), 'LO < HI'),
    (('--tune', '4', '--range', 'asrc.varpi=0:1:log'), 'LO > 0'),
    (('--tune', '4', '--range', 'asrc.varpi=0.1:1e9'), "outside asrc.varpi's range"),
    (('--tune', '4', '--range', 'asrc.varpi=0.1:1', '--objectives', 'rms_ep'),
     '--objectives rms_ep: not a metric'),
    (('--tune', '4', '--range', 'asrc.varpi=0.1:1', '--grid', 'asrc.alpha3=1,2'),
     'give no --grid'),
])
def test_bad_tunings_get_one_line(tmp_path, args, message):
    done = _sweep('--params-file', 'asrc1', *args, '--workers', '0', '--duration', '0.2',
                  '--out', str(tmp_path / 's'), timeout=60)
    assert done.returncode == 2 and done.stderr.count('\n') == 1, done.stderr
    assert message in done.stderr


@pytest.mark.parametrize('sampler', ['nsga2', 'random'])
def test_every_sampler_runs_its_trials_through_the_executor(tmp_path, sampler):
    from asrc_ros.sweep.execute import Executor
    from asrc_ros.sweep.plan import Range
    from asrc_ros.sweep.store import SweepStore
    from asrc_ros.sweep.tune import tune
    plan = SweepPlan(params_files=('asrc1',), duration=0.3, trials=6, sampler=sampler,
                     ranges=(Range('asrc.varpi', 0.1, 1.0),), seed=1,
                     objectives=('rms_ep_m', 'rms_tau'), draws=2,
                     perturb=(Perturbation.parse('pioneer3.base_mass=10%'),))
    store = SweepStore(tmp_path / 'tune')
    store.open(plan)
    with Executor() as ex:
        front = tune(plan, store, lambda s: ex.run(plan, s, store.write_part), batch=4)
    rows = store.rows()
    assert [r['run'] for r in rows] == list(range(12))   # 6 trials x 2 draws
    for t in front:                                      # the median over the trial's draws
        mine = [r for r in rows if r['run'] // 2 == t['trial']]
        assert {r['draw'] for r in mine} == {0, 1}
        assert t['values'][0] == pytest.approx(np.median([r['rms_ep_m'] for r in mine]))
        assert mine[0]['grid.asrc.varpi'] == t['params']['asrc.varpi']


def test_two_local_clusters_at_once_say_nothing_of_ports():
    import warnings
    from asrc_ros.sweep.execute import Executor
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter('always')
        with Executor(workers=1) as one, Executor(workers=1) as two:
            addresses = {ex.cluster.scheduler.http_server.port for ex in (one, two)}
    assert len(addresses) == 2 and 8787 not in addresses
    assert not [w for w in seen if 'already in use' in str(w.message)], \
        [str(w.message) for w in seen]


def test_ctrl_c_to_the_terminal_stops_a_dask_sweep_in_one_line(tmp_path):
    """SIGINT to the whole process group (as a terminal's Ctrl-C): the workers ignore it."""
    out = tmp_path / 'sweep'
    cmd = [str(BIN / 'asrc_sweep'), '--params-file', 'asrc1', '--monte-carlo', '60',
           '--perturb', 'pioneer3.base_mass=20%', '--duration', '300', '--workers', '2',
           '--chunk', '2', '--out', str(out)]
    err = _interrupt(cmd, out, 5, group=True)
    assert err.count('\n') == 1 and 'the same command resumes' in err, err  # no traceback
    done = _sweep(*cmd[1:], '--json', timeout=180)
    assert done.returncode == 0, done.stderr
    assert sorted(_table(out)) == list(range(60))


def _faults_of_tables(n: int = 20) -> tuple[str | None, int]:
    """In a worker: allocate and drop n run tables (3000 x 60 floats); the page faults."""
    import os
    import resource
    import numpy as np
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(n):
        np.ones((3000, 60)).sum()
    return os.environ.get('MALLOC_MMAP_THRESHOLD_'), \
        resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before


def test_local_workers_keep_a_runs_table_on_the_heap():
    """Dask's nanny sets MALLOC_TRIM_THRESHOLD_=64 KiB, so glibc mapped every run's table anew
    (20 tables: 7041 page faults, measured); our local workers reuse the heap (about one
    table's faults for 20), and the driver's own environment is left as it was."""
    import os
    from asrc_ros.sweep.execute import Executor
    environ = dict(os.environ)
    with Executor(workers=1) as ex:
        (threshold, faults), = ex.client.run(_faults_of_tables).values()
        assert dict(os.environ) == environ
    assert threshold == str(32 << 20)
    assert faults < 1000, faults
