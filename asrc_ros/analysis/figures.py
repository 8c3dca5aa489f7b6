"""
The paper's figures from analysed runs, as PNG files (matplotlib, Agg: no display needed).

Each function takes :class:`Trace` objects (what a figure reads of a run: small to send to a
worker process, and no import of the core there) and a path, draws one figure and returns
the path. What each figure shows follows Section III of the paper:

- Fig. 1: desired vs actual path of an ASRC run (the actual from the encoders, as the paper,
  and the ground truth);
- Fig. 2: ``E_p`` and ``||tau||`` over time, ASRC vs ASMC;
- Fig. 3: ASMC: ``K`` with ``||s||`` and ``epsilon``;
- Fig. 4: ASRC: ``theta_hat_0``, ``theta_hat_1``, ``gamma`` with ``||e_R||``, shaded where
  ``||e_f|| < varpi`` (the gains are held);
- Fig. 5: ``rho_hat`` with magnified windows at 1-5 s and 20-25 s;
- Figs. 7-8: ASRC1 vs ASRC2 (and ASMC), and the gains of ASRC2 (drawn as Fig. 4).

For a plant other than the robot (the two-link arm), :func:`fig_joints` draws each joint's
error and ``||tau||`` of several runs; the gains are drawn as Figs. 3 and 4.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple, Sequence

import numpy as np

__all__ = ['PLOTTED', 'Trace', 'fig_path', 'fig_compare', 'fig_asmc_gain', 'fig_asrc_gains',
           'fig_rho', 'fig_joints']


#: the series the figures read, those of each joint (``e_r``) besides
PLOTTED = ('t', 'x_des', 'y_des', 'x_enc', 'y_enc', 'x_truth', 'y_truth', 'E_p', 'norm_tau',
           'norm_e', 'norm_e_f', 'K', 'theta_hat_0', 'theta_hat_1', 'theta_hat_2', 'gamma',
           'rho_hat')


class Trace(NamedTuple):
    """What the figures draw of one run."""

    name: str
    #: the controller's recorded parameters (``asrc.varpi``, ``asmc.epsilon``, ...)
    controller: dict[str, Any]
    #: the run's series among :data:`PLOTTED` and the joints' errors, by name
    columns: dict[str, np.ndarray]
    #: the joint labels (``('r', 'l')``)
    joints: tuple[str, ...]

    @classmethod
    def of(cls, run) -> Trace:
        """Return the trace of a :class:`~asrc_ros.analysis.bag.RecordedRun`."""
        from ..core.loop.experiment import joint_labels
        joints = joint_labels(list(run.result.signals))
        columns = run.result.columns()
        return cls(run.name, dict(run.controller),
                   {n: columns[n] for n in (*PLOTTED, *(f'e_{j}' for j in joints))
                    if n in columns}, joints)


def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _column(plt, rows: int, figsize: tuple[float, float]):
    """Return a figure and a column of ``rows`` axes sharing t, the margins fixed in inches.

    A stack of time plots needs no layout solver (constrained_layout took about a third of a
    figure's drawing): room for the y labels at the left, the title above, t below.
    """
    w, h = figsize
    fig, axes = plt.subplots(rows, 1, figsize=figsize, sharex=True)
    fig.subplots_adjust(left=0.8 / w, right=1.0 - 0.2 / w, top=1.0 - 0.35 / h,
                        bottom=0.5 / h, hspace=0.12 * rows / 2)
    return fig, axes


def _save(fig, out: Path, axes=()) -> Path:
    """Grid on ``axes``, write the PNG, close the figure."""
    for ax in axes:
        ax.grid(alpha=0.3)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    _plt().close(fig)
    return out


def fig_path(run: Trace, out: Path) -> Path:
    """Fig. 1: the desired and the actual (x_c, y_c) of one run."""
    plt = _plt()
    s = run.columns
    fig, ax = plt.subplots(figsize=(5.0, 4.4), constrained_layout=True)
    ax.plot(s['x_des'], s['y_des'], 'k--', lw=1.2, label='desired')
    ax.plot(s['x_enc'], s['y_enc'], 'C0', lw=1.0, label='actual (encoders)')
    if np.isfinite(s['x_truth']).any():
        ax.plot(s['x_truth'], s['y_truth'], 'C1', lw=0.8, alpha=0.8, label='ground truth')
    ax.set(xlabel='$x_c$ [m]', ylabel='$y_c$ [m]', aspect='equal',
           title=f'Fig. 1: circular path tracking, {run.name}')
    ax.legend(loc='upper right', fontsize=8)
    return _save(fig, out, (ax,))


def fig_compare(runs: Sequence[Trace], out: Path, title: str) -> Path:
    """Figs. 2 and 7: ``E_p`` and ``||tau||`` over time for several runs."""
    plt = _plt()
    fig, (a1, a2) = _column(plt, 2, (7.0, 5.0))
    for i, run in enumerate(runs):
        s = run.columns
        a1.plot(s['t'], s['E_p'], f'C{i}', lw=1.0, label=run.name)
        a2.plot(s['t'], s['norm_tau'], f'C{i}', lw=0.8, label=run.name)
    a1.set(ylabel='$E_p$ [m]', title=title)
    a2.set(xlabel='t [s]', ylabel=r'$E_\tau = \|\tau\|$')
    a1.legend(fontsize=8)
    return _save(fig, out, (a1, a2))


def fig_asmc_gain(run: Trace, out: Path) -> Path:
    """Fig. 3: the ASMC switching gain ``K`` with ``||s||`` and ``epsilon``."""
    plt = _plt()
    s = run.columns
    eps = run.controller.get('asmc.epsilon')
    fig, (a1, a2) = _column(plt, 2, (7.0, 4.6))
    a1.plot(s['t'], s['K'], 'C3', lw=1.0)
    a1.set(ylabel='$K$', title=f'Fig. 3: switching gain of ASMC, {run.name}')
    a2.plot(s['t'], s['norm_e_f'], 'C0', lw=0.8, label=r'$\|s\|$')
    if eps:
        a2.axhline(eps, color='k', ls='--', lw=1.0, label=rf'$\epsilon = {eps:g}$')
    a2.set(xlabel='t [s]', ylabel=r'$\|s\|$')
    a2.legend(fontsize=8)
    return _save(fig, out, (a1, a2))


def fig_asrc_gains(run: Trace, out: Path, title: str) -> Path:
    """Figs. 4 and 8: ``theta_hat_i`` and ``gamma`` with ``||e_R||``; B_varpi shaded."""
    plt = _plt()
    s = run.columns
    t = s['t']
    varpi = run.controller.get('asrc.varpi')
    fig, (a1, a2) = _column(plt, 2, (7.0, 5.0))
    for i in range(3):
        if f'theta_hat_{i}' in s:
            a1.plot(t, s[f'theta_hat_{i}'], f'C{i}', lw=1.0, label=rf'$\hat\theta_{i}$')
    a1.plot(t, s['gamma'], 'C5', lw=1.0, ls='--', label=r'$\gamma$')
    a1.set(ylabel='gains', title=title)
    a1.legend(fontsize=8)
    a2.plot(t, s['norm_e'], 'C3', lw=0.8, label=r'$\|e_R\|$')
    a2.plot(t, s['norm_e_f'], 'C4', lw=0.6, alpha=0.7, label=r'$\|e_{f_R}\|$')
    if varpi:
        a2.axhline(varpi, color='k', ls='--', lw=1.0, label=rf'$\varpi = {varpi:g}$')
        inside = s['norm_e_f'] < varpi
        for a in (a1, a2):
            a.fill_between(t, 0, 1, where=inside, transform=a.get_xaxis_transform(),
                           color='0.85', lw=0, label=None)
    a2.set(xlabel=r't [s]  (shaded: $\|e_f\| < \varpi$, gains held)', ylabel='rad')
    a2.legend(fontsize=8)
    return _save(fig, out, (a1, a2))


def fig_rho(run: Trace, out: Path) -> Path:
    """Fig. 5: ``rho_hat`` over the run, magnified at 1-5 s and 20-25 s."""
    plt = _plt()
    s = run.columns
    t, rho = s['t'], s['rho_hat']
    fig = plt.figure(figsize=(7.0, 4.6), constrained_layout=True)
    grid = fig.add_gridspec(2, 2)
    top = fig.add_subplot(grid[0, :])
    top.plot(t, rho, 'C0', lw=0.9)
    top.set(xlabel='t [s]', ylabel=r'$\hat\rho$', title=f'Fig. 5: $\\hat\\rho$ of {run.name}')
    for col, (a, b) in enumerate(((1.0, 5.0), (20.0, 25.0))):
        ax = fig.add_subplot(grid[1, col])
        window = (t >= a) & (t <= b)
        ax.plot(t[window], rho[window], 'C0', lw=0.9)
        ax.set(xlabel='t [s]', title=f'{a:g}-{b:g} s', xlim=(a, b))
        top.axvspan(a, b, color='0.9')
    return _save(fig, out, fig.axes)


def fig_joints(runs: Sequence[Trace], out: Path, title: str) -> Path:
    """Each joint's tracking error ``e_i`` and ``||tau||`` over time, for several runs."""
    plt = _plt()
    labels = runs[0].joints
    fig, axes = _column(plt, len(labels) + 1, (7.0, 2.0 + 1.6 * len(labels)))
    for i, run in enumerate(runs):
        s = run.columns
        for ax, label in zip(axes, labels):
            ax.plot(s['t'], s[f'e_{label}'], f'C{i}', lw=0.8, label=run.name)
        axes[-1].plot(s['t'], s['norm_tau'], f'C{i}', lw=0.8, label=run.name)
    for ax, label in zip(axes, labels):
        ax.set(ylabel=f'$e_{{{label}}}$ [rad]')
    axes[0].set(title=title)
    axes[0].legend(fontsize=8)
    axes[-1].set(xlabel='t [s]', ylabel=r'$\|\tau\|$')
    return _save(fig, out, axes)
