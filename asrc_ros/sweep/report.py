"""
What a sweep's rows say: percentiles per law, bounded shares, paired comparisons, Pareto front.

Pure functions of the rows (as :mod:`asrc_ros.sweep.store` reads them), used for
``summary.json``, ``report.md`` and the figures.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from ..core.plants.base import DEFAULT_PLANT
from .runner import primary_metric

__all__ = ['PERCENTILES', 'label', 'pareto_front', 'summarize', 'markdown']

PERCENTILES = (5, 25, 50, 75, 95)


def label(row: dict) -> str:
    """Return the law a row ran: its ``compare`` file's name, else the controller's kind."""
    config = row.get('config') or ''
    if '@' in config:
        file, sets = config.split('@', 1)
        return f"{label({'config': file})}@{sets}"
    return config.rsplit('/', 1)[-1].removesuffix('.yaml') if config else \
        str(row.get('controller') or '?')


def _finished(rows: Sequence[dict]) -> list[dict]:
    return [r for r in rows if not r.get('error')]


def pareto_front(points: np.ndarray) -> np.ndarray:
    """
    Return the mask of the non-dominated rows of ``points`` (minimize every column).

    A row is dominated when another is no worse in every column and better in one; rows with
    a NaN are never on the front.
    """
    pts = np.asarray(points, dtype=float)
    ok = np.all(np.isfinite(pts), axis=1)
    front = ok.copy()
    for i in np.flatnonzero(ok):
        others = pts[ok]
        dominated = np.any(np.all(others <= pts[i], axis=1) & np.any(others < pts[i], axis=1))
        front[i] = not dominated
    return front


def _percentiles(values: Sequence[float]) -> dict[str, float] | None:
    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if not x.size:
        return None
    return {f'p{p}': float(v) for p, v in zip(PERCENTILES, np.percentile(x, PERCENTILES))}


def _key(row: dict) -> tuple:
    return (tuple((k, row[k]) for k in sorted(row) if k.startswith('grid.')), row['draw'])


def summarize(rows: Sequence[dict], planned: int) -> dict[str, Any]:
    """
    Return the sweep's summary: counts, per-law percentiles and bounded shares, paired wins.

    ``wins[A][B]`` is the share of the (grid point, draw) pairs both finished on which A's
    tracking metric is smaller than B's: on the same plants, as the draws are common.
    """
    done = list(rows)
    finished = _finished(done)
    plant = next((r.get('plant') for r in finished if r.get('plant')), DEFAULT_PLANT)
    metric = primary_metric(plant)
    laws = sorted({label(r) for r in done})
    per_law: dict[str, Any] = {}
    for law in laws:
        mine = [r for r in done if label(r) == law]
        ok = _finished(mine)
        per_law[law] = {
            'runs': len(mine), 'failed': len(mine) - len(ok),
            'bounded_share': sum(bool(r.get('bounded')) for r in mine) / len(mine),
            **{m: _percentiles([r.get(m) for r in ok])
               for m in (metric, metric.replace('rms', 'max'), 'rms_tau', 'chatter_hz')}}
    by_law = {law: {_key(r): r.get(metric) for r in finished if label(r) == law}
              for law in laws}
    wins: dict[str, dict[str, float | None]] = {}
    for a in laws:
        wins[a] = {}
        for b in laws:
            if a == b:
                continue
            pairs = [(by_law[a][k], by_law[b][k]) for k in by_law[a].keys() & by_law[b].keys()]
            wins[a][b] = (sum(x < y for x, y in pairs) / len(pairs)) if pairs else None
    ok = [r for r in finished if r.get('bounded')]
    front = pareto_front(np.array([[r[metric], r['rms_tau']] for r in ok])) if ok else []
    pareto = sorted(({'run': r['run'], 'law': label(r), 'draw': r['draw'], metric: r[metric],
                      'rms_tau': r['rms_tau'], 'chatter_hz': r['chatter_hz'],
                      **{k: v for k, v in r.items() if k.startswith('grid.')}}
                     for r, on in zip(ok, front) if on), key=lambda p: p[metric])
    return {'planned': planned, 'done': len(done), 'failed': len(done) - len(finished),
            'unbounded': sum(not r.get('bounded') for r in done), 'plant': plant,
            'metric': metric, 'laws': per_law, 'wins': wins, 'pareto': pareto,
            'wall_s': float(sum(r.get('wall_s') or 0.0 for r in done))}


def markdown(summary: dict[str, Any], title: str = 'Sweep report') -> str:
    """Return the robustness report of a summary, as Markdown."""
    metric = summary['metric']
    unit = 'm' if metric.endswith('_m') else 'rad'
    command = f"`{summary['command']}`\n\n" if summary.get('command') else ''
    lines = [f'# {title}', '',
             f"{command}{summary['done']} of {summary['planned']} runs done, "
             f"{summary['failed']} failed, "
             f"{summary['unbounded']} not bounded; plant {summary['plant']}; "
             f"tracking metric `{metric}` [{unit}].", '',
             '## Percentiles per law (5 / 25 / 50 / 75 / 95)', '',
             '| law | runs | bounded | ' + ' | '.join(
                 f'`{m}`' for m in (metric, metric.replace('rms', 'max'), 'rms_tau',
                                    'chatter_hz')) + ' |',
             '|---|---:|---:|' + '---|' * 4]
    for law, s in summary['laws'].items():
        cells = []
        for m in (metric, metric.replace('rms', 'max'), 'rms_tau', 'chatter_hz'):
            p = s[m]
            cells.append(' / '.join(f'{p[f"p{q}"]:.4g}' for q in PERCENTILES) if p else '-')
        lines.append(f"| {law} | {s['runs']} | {100 * s['bounded_share']:.1f} % | "
                     + ' | '.join(cells) + ' |')
    if len(summary['wins']) > 1:
        laws = list(summary['wins'])
        lines += ['', f'## How often the row law beats the column law (smaller `{metric}`, '
                      'same grid point and draw)', '',
                  '| | ' + ' | '.join(laws) + ' |', '|---|' + '---:|' * len(laws)]
        for a in laws:
            cells = ['-' if a == b or summary['wins'][a].get(b) is None
                     else f"{100 * summary['wins'][a][b]:.1f} %" for b in laws]
            lines.append(f'| {a} | ' + ' | '.join(cells) + ' |')
    front = summary['pareto']
    lines += ['', f'## Pareto front: `{metric}` against `rms_tau` ({len(front)} runs)', '',
              '| run | law | draw | grid | ' + f'`{metric}` | `rms_tau` | `chatter_hz` |',
              '|---:|---|---:|---|---:|---:|---:|']
    for p in front[:40]:
        grid = ', '.join(f'{k[5:]}={v:g}' if isinstance(v, float) else f'{k[5:]}={v}'
                         for k, v in p.items() if k.startswith('grid.')) or '-'
        lines.append(f"| {p['run']} | {p['law']} | {p['draw']} | {grid} | {p[metric]:.4g} | "
                     f"{p['rms_tau']:.4g} | {p['chatter_hz']:.3g} |")
    if len(front) > 40:
        lines.append(f'| ... | {len(front) - 40} more in summary.json | | | | | |')
    tuning = summary.get('tuning')
    if tuning:
        names = [r['name'] for r in summary['plan']['ranges']]
        objs = tuning['objectives']
        lines += ['', f"## Tuning: the non-dominated trials ({tuning['sampler']}, "
                      f"{tuning['trials']} trials; medians over the draws)", '',
                  '| trial | ' + ' | '.join(f'`{n}`' for n in names + objs) + ' |',
                  '|---:|' + '---:|' * (len(names) + len(objs))]
        for t in tuning['front']:
            lines.append(f"| {t['trial']} | " + ' | '.join(
                f'{x:.4g}' for x in [t['params'][n] for n in names] + t['values']) + ' |')
    return '\n'.join(lines) + '\n'
