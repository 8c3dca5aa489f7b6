"""
A sweep's pictures: heatmaps over two swept parameters, percentile bands, distributions, Pareto.

Each function writes one PNG into the sweep's directory and returns its path (None when the
sweep has nothing to draw, e.g. no heatmap without two grid axes).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from .report import label, pareto_front

__all__ = ['heatmaps', 'bands', 'distribution', 'pareto', 'draw_all']


def _plt():
    """Return pyplot on Agg, imported at the first figure (a Drawing's workers import it)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return path


def heatmaps(rows: Sequence[dict], axes: Sequence[str], metric: str, out: Path) -> Path | None:
    """Draw the median of ``metric`` over the draws on two grid axes, one panel per law."""
    if len(axes) < 2:
        return None
    ax_x, ax_y = f'grid.{axes[0]}', f'grid.{axes[1]}'
    ok = [r for r in rows if not r.get('error')]
    laws = sorted({label(r) for r in ok})
    if not laws:
        return None
    xs = sorted({r[ax_x] for r in ok})
    ys = sorted({r[ax_y] for r in ok})
    plt = _plt()
    fig, panels = plt.subplots(1, len(laws), figsize=(4.6 * len(laws), 3.8), squeeze=False)
    for panel, law in zip(panels[0], laws):
        grid = np.full((len(ys), len(xs)), np.nan)
        for i, y in enumerate(ys):
            for j, x in enumerate(xs):
                vals = [r[metric] for r in ok if label(r) == law and r[ax_x] == x
                        and r[ax_y] == y and r.get(metric) is not None]
                if vals:
                    grid[i, j] = np.median(vals)
        im = panel.imshow(grid, origin='lower', aspect='auto', cmap='viridis')
        panel.set_xticks(range(len(xs)), [f'{v:g}' if isinstance(v, float) else str(v)
                                          for v in xs])
        panel.set_yticks(range(len(ys)), [f'{v:g}' if isinstance(v, float) else str(v)
                                          for v in ys])
        for i in range(len(ys)):
            for j in range(len(xs)):
                if np.isfinite(grid[i, j]):
                    panel.text(j, i, f'{grid[i, j]:.3g}', ha='center', va='center',
                               color='w', fontsize=7)
        panel.set_xlabel(axes[0])
        panel.set_ylabel(axes[1])
        panel.set_title(f'{law}: median {metric}')
        fig.colorbar(im, ax=panel)
    return _save(fig, out / 'heatmap.png')


def bands(rows: Sequence[dict], series: dict[int, dict], out: Path,
          error_label: str) -> Path | None:
    """Draw the 5-95 % and 25-75 % bands and the median of the error and torque norm."""
    laws = sorted({label(r) for r in rows if r['run'] in series})
    if not laws:
        return None
    plt = _plt()
    fig, (ax_e, ax_t) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']
    for color, law in zip(colors * 4, laws):
        runs = [r['run'] for r in rows if label(r) == law and r['run'] in series]
        n = min(len(series[k]['t']) for k in runs)
        t = series[runs[0]]['t'][:n]
        for ax, kind in ((ax_e, 'error'), (ax_t, 'norm_tau')):
            data = np.stack([series[k][kind][:n] for k in runs]).astype(float)
            p5, p25, p50, p75, p95 = np.nanpercentile(data, (5, 25, 50, 75, 95), axis=0)
            ax.fill_between(t, p5, p95, color=color, alpha=0.15, lw=0)
            ax.fill_between(t, p25, p75, color=color, alpha=0.3, lw=0)
            ax.plot(t, p50, color=color, lw=1, label=f'{law} (median, {len(runs)} runs)')
    ax_e.set_ylabel(error_label)
    ax_t.set_ylabel('||tau||')
    ax_t.set_xlabel('t [s]')
    ax_e.legend(fontsize=8)
    ax_e.set_title('5-95 % and 25-75 % bands across the runs')
    return _save(fig, out / 'bands.png')


def distribution(rows: Sequence[dict], metric: str, out: Path) -> Path | None:
    """Draw the distribution of ``metric`` per law."""
    ok = [r for r in rows if not r.get('error') and r.get(metric) is not None]
    laws = sorted({label(r) for r in ok})
    if not laws:
        return None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.8))
    data = [np.asarray([r[metric] for r in ok if label(r) == law]) for law in laws]
    ax.violinplot(data, showmedians=True)
    for i, d in enumerate(data, start=1):
        ax.scatter(np.full(len(d), i) + np.linspace(-0.08, 0.08, len(d)), d, s=4,
                   color='k', alpha=0.5)
    ax.set_xticks(range(1, len(laws) + 1), laws)
    ax.set_ylabel(metric)
    ax.set_title(f'Distribution of {metric} per law')
    return _save(fig, out / 'distribution.png')


def pareto(rows: Sequence[dict], metric: str, out: Path) -> Path | None:
    """``metric`` against RMS ``||tau||`` (colour: chattering), the non-dominated runs marked."""
    ok = [r for r in rows if not r.get('error') and r.get('bounded')]
    if not ok:
        return None
    pts = np.array([[r[metric], r['rms_tau']] for r in ok])
    front = pareto_front(pts)
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    laws = sorted({label(r) for r in ok})
    markers = 'os^Dv<>'
    chatter = np.array([r['chatter_hz'] for r in ok])
    sc = None
    for marker, law in zip(markers * 4, laws):
        m = np.array([label(r) == law for r in ok])
        sc = ax.scatter(pts[m, 0], pts[m, 1], c=chatter[m], marker=marker, s=18,
                        cmap='plasma', vmin=chatter.min(), vmax=max(chatter.max(), 1e-9),
                        label=law)
    order = np.argsort(pts[front, 0])
    ax.plot(pts[front, 0][order], pts[front, 1][order], 'k-', lw=1,
            label=f'Pareto front ({int(front.sum())} runs)')
    ax.scatter(pts[front, 0], pts[front, 1], facecolors='none', edgecolors='k', s=60)
    if sc is not None:
        fig.colorbar(sc, ax=ax, label='chatter [1/s]')
    ax.set_xlabel(metric)
    ax.set_ylabel('rms_tau')
    ax.legend(fontsize=8)
    ax.set_title('Tracking against torque')
    return _save(fig, out / 'pareto.png')


def draw_all(rows: Sequence[dict], series: dict[int, dict], axes: Sequence[str], metric: str,
             out: Path, drawing=None) -> list[Path]:
    """Draw every figure that applies (by ``drawing``'s workers if given); return the files."""
    from ..drawing import Drawing
    draw = (drawing or Drawing(0)).draw
    error_label = 'E_p [m]' if metric == 'rms_ep_m' else '||e|| [rad]'
    made = [draw(heatmaps, rows, axes, metric, out), draw(bands, rows, series, out, error_label),
            draw(distribution, rows, metric, out), draw(pareto, rows, metric, out)]
    return [p for p in (m.result() for m in made) if p is not None]
