"""
The first and the last step of a sweep: refusing one whose runs cannot start, writing its results.

:func:`preflight` runs before any run of the sweep; :func:`finish` writes the table, the series,
``summary.json``, ``report.md`` and the figures from what :class:`~asrc_ros.sweep.store.SweepStore`
holds, so a resumed or an interrupted sweep can be finished again.
"""

from __future__ import annotations

import json

from ..core.config.files import apply_override
from ..core.params.errors import AsrcError
from ..core.loop.experiment import run
from ..core.config.schema import validate
from . import report
from .plan import SweepPlan
from .store import SweepStore

__all__ = ['preflight', 'finish']


def preflight(plan: SweepPlan) -> None:
    """Refuse a sweep whose runs cannot start, before any is run: one short run per law.

    Every grid value and range end is validated with its node's parameters, and the
    objectives of a tuning must be metrics of those runs.
    """
    checked = [(a.name, v) for a in plan.axes for v in a.values] + \
        [(r.name, v) for r in plan.ranges for v in (r.low, r.high)]
    known: set[str] = set()
    for config in plan.configs:
        for name, value in checked:
            params = plan.base_params(config)
            node, _ = apply_override(params, f'{name}={json.dumps(value)}')
            try:
                validate(node, params[node])
            except AsrcError as exc:
                raise AsrcError(f'{name}={value}: {exc}') from None
        spec = next(s for s in plan.runs() if s.config == config)
        params, _ = plan.params_of(spec)
        known |= set(run(params['asrc_controller'], params['asrc_simulator'],
                         min(plan.duration, 0.1)).metrics)
    known -= {'controller', 'plant'}
    for name in plan.objectives:
        if name not in known:
            raise AsrcError(f'--objectives {name}: not a metric of these runs; one of '
                            f'{", ".join(sorted(known))}')


def finish(store: SweepStore, plan: SweepPlan, planned: int, fmt: str,
           figures: bool, tuning: list | None = None, title: str = 'Sweep report',
           command: str = '', drawing=None) -> dict:
    """
    Write the table, the series, the summary, the report and (``figures``) the pictures.

    The pictures are drawn by ``drawing`` (a :class:`~asrc_ros.drawing.Drawing`), else here.
    """
    rows = store.rows()
    table = store.write_table(rows, fmt)
    series = store.series()
    store.write_series(series)
    summary = report.summarize(rows, planned)
    summary['plan'] = plan.to_dict()
    summary['table'] = table.name
    if command:
        summary['command'] = command
    if tuning is not None:
        summary['tuning'] = {'sampler': plan.sampler, 'objectives': list(plan.objectives),
                             'trials': plan.trials, 'front': tuning}
    if figures and rows:
        from .figures import draw_all
        drawn = draw_all(rows, series, [a.name for a in plan.axes], summary['metric'],
                         store.root, drawing)
        summary['figures'] = [p.name for p in drawn]
    store.write_json('summary.json', summary)
    (store.root / 'report.md').write_text(report.markdown(summary, title))
    return summary
