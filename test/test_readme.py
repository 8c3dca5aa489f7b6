"""The README's Python snippets run as written (the front door stays true)."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SNIPPETS = re.findall(r'```python\n(.*?)```', (ROOT / 'README.md').read_text(), re.S)


def test_the_readme_has_snippets():
    assert len(SNIPPETS) >= 2


@pytest.mark.parametrize('k', range(len(SNIPPETS)))
def test_snippet_runs(k, monkeypatch):
    monkeypatch.chdir(ROOT)                     # the snippets name config/ relatively
    scope: dict = {}
    exec(compile(SNIPPETS[k], f'README.md snippet {k}', 'exec'), scope)
    if 'law' in scope:                          # the library loop: the law adapted, finite
        signals = dict(zip(scope['law'].signal_names(), scope['law'].signals()))
        assert 0.0 < signals['rho_hat'] < 1e3
    if 'result' in scope:                       # the closed loop on the arm: it tracks
        assert scope['result'].metrics.rms_e_rad < 0.05
        assert len(scope['result'].columns()['tau_1']) == scope['result'].metrics.samples
