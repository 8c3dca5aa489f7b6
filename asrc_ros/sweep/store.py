"""
A sweep's directory: the plan, one part per finished chunk, the table and the series.

::

    DIR/plan.json             the sweep (a resumed sweep must be the same one)
    DIR/parts/000040.parquet  the rows of the chunk starting at run 40, written atomically
    DIR/parts/000040.npz      its series (t, error, norm_tau per run)
    DIR/runs.parquet          every finished row, by run (runs.csv with --format csv)
    DIR/series.npz            t, and error / norm_tau as (runs, points) arrays
    DIR/summary.json          the plan, counts, percentiles, Pareto front, comparisons

The parts are the record: a chunk is written once its runs are done, so an interrupted or
killed sweep keeps every finished chunk and re-running it computes only the rest.
"""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..core.params.errors import AsrcError
from .plan import SweepPlan

__all__ = ['SweepStore']


def _atomic(path: Path, write) -> None:
    tmp = path.with_name(f'.{path.name}.tmp')
    write(tmp)
    os.replace(tmp, path)


class SweepStore:
    """The directory of one sweep (see the module's docstring)."""

    def __init__(self, root: Path | str) -> None:
        self.root = Path(root)
        self.parts = self.root / 'parts'

    def open(self, plan: SweepPlan) -> None:
        """Create the directory for ``plan``, or check that it holds the same sweep."""
        try:
            self.parts.mkdir(parents=True, exist_ok=True)
            plan_file = self.root / 'plan.json'
            if plan_file.exists():
                old = SweepPlan.from_dict(json.loads(plan_file.read_text()))
                if old.fingerprint() != plan.fingerprint():
                    raise AsrcError(f'--out {self.root}: holds another sweep (its plan.json '
                                    'differs); give a new --out, or the same command to resume')
            else:
                _atomic(plan_file, lambda p: p.write_text(
                    json.dumps(plan.to_dict(), indent=2, sort_keys=True) + '\n'))
        except OSError as exc:
            raise AsrcError(f'--out {self.root}: cannot write ({exc.strerror})') from None
        except (ValueError, KeyError, TypeError) as exc:
            raise AsrcError(f'--out {self.root}: plan.json is not a sweep plan ({exc})') from None

    # -- parts --------------------------------------------------------------------------------

    def _part_files(self) -> list[Path]:
        return sorted(self.parts.glob('*.parquet')) if self.parts.is_dir() else []

    def done(self) -> set[int]:
        """Return the runs whose chunk is written."""
        return {int(r) for f in self._part_files()
                for r in pq.read_table(f, columns=['run']).column('run').to_pylist()}

    def write_part(self, results: list[tuple[dict, dict | None]]) -> None:
        """Write one finished chunk's rows and series."""
        if not results:
            return
        first = min(row['run'] for row, _ in results)
        name = f'{first:06d}'
        table = _table([row for row, _ in results])
        series = {f'{kind}_{row["run"]}': s[kind] for row, s in results if s is not None
                  for kind in ('t', 'error', 'norm_tau')}
        try:
            _atomic(self.parts / f'{name}.npz', lambda p: np.savez(p.open('wb'), **series))
            _atomic(self.parts / f'{name}.parquet', lambda p: pq.write_table(table, p))
        except OSError as exc:
            raise AsrcError(f'--out {self.root}: cannot write ({exc.strerror})') from None

    def rows(self) -> list[dict[str, Any]]:
        """Every finished row, by run."""
        rows = [r for f in self._part_files() for r in pq.read_table(f).to_pylist()]
        return sorted(rows, key=lambda r: r['run'])

    def series(self) -> dict[int, dict[str, np.ndarray]]:
        """Every finished run's series, by run."""
        out: dict[int, dict[str, np.ndarray]] = {}
        for f in self._part_files():
            with np.load(f.with_suffix('.npz')) as data:
                for key in data.files:
                    kind, run = key.rsplit('_', 1)
                    out.setdefault(int(run), {})[kind] = data[key]
        return out

    # -- the table ----------------------------------------------------------------------------

    def write_table(self, rows: list[dict], fmt: str = 'parquet') -> Path:
        """Write the table of ``rows`` (``runs.parquet`` or ``runs.csv``); return its path."""
        columns = _columns(rows)
        try:
            if fmt == 'csv':
                path = self.root / 'runs.csv'

                def write(p: Path) -> None:
                    with p.open('w', newline='') as fh:
                        w = csv.DictWriter(fh, columns, restval='')
                        w.writeheader()
                        w.writerows(rows)
                _atomic(path, write)
            else:
                path = self.root / 'runs.parquet'
                table = _table(rows)
                _atomic(path, lambda p: pq.write_table(table, p))
        except OSError as exc:
            raise AsrcError(f'--out {self.root}: cannot write ({exc.strerror})') from None
        return path

    def write_series(self, series: dict[int, dict[str, np.ndarray]]) -> Path | None:
        """Write ``series.npz``: ``t``, ``runs`` and ``error`` / ``norm_tau`` (runs, points)."""
        if not series:
            return None
        runs = sorted(series)
        n = min(len(series[r]['t']) for r in runs)
        path = self.root / 'series.npz'
        _atomic(path, lambda p: np.savez_compressed(
            p.open('wb'), runs=np.array(runs), t=series[runs[0]]['t'][:n],
            error=np.stack([series[r]['error'][:n] for r in runs]),
            norm_tau=np.stack([series[r]['norm_tau'][:n] for r in runs])))
        return path

    def write_json(self, name: str, data: dict) -> Path:
        """Write ``name`` as indented JSON."""
        path = self.root / name
        _atomic(path, lambda p: p.write_text(json.dumps(data, indent=2, sort_keys=True,
                                                        default=str) + '\n'))
        return path


def _table(rows: list[dict]) -> pa.Table:
    """Return a table of rows whose keys differ (a failed run has no metrics): None fills."""
    columns = _columns(rows)
    return pa.Table.from_pydict({c: [r.get(c) for r in rows] for c in columns})


def _columns(rows: Iterable[dict]) -> list[str]:
    seen: dict[str, None] = {}
    for row in rows:
        for key in row:
            seen.setdefault(key, None)
    return list(seen)
