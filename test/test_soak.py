"""
The soak: a free-running pair for five minutes with the fault sequences injected on a schedule.

``conftest.py`` starts ``soak_driver.py`` when the session collects this test (so it runs beside
the rest of the suite, in its own domain); this test waits for it and judges what it wrote.
"""

import json

import pytest

from asrc_ros.core.laws.asrc import GAMMA_MAX, THETA_HAT_MAX
from asrc_ros.core.params.paper import TORQUE_LIMIT_NM

from test_faults import BOUND


@pytest.mark.soak
@pytest.mark.timeout(0)
def test_five_minutes_of_faults_without_growth_or_loss_of_control(soak):
    wait, out, seconds = soak
    wait(seconds + 180)
    result = json.loads(out.read_text())
    assert not result['problems'], result['problems']
    assert result['duration'] >= seconds
    assert result['finite'] and result['worst_tau'] <= TORQUE_LIMIT_NM
    assert result['worst_gamma'] <= GAMMA_MAX and result['worst_theta'] <= THETA_HAT_MAX
    faults = result['faults']
    assert len(faults) >= seconds // 15 - 1 and len({f['fault'] for f in faults}) == 7
    for f in faults:                          # each fault: normal tracking 3 s after it
        assert f['rms_e'] <= BOUND, f
    for node, series in result['rss'].items():
        # after the first minute (histories filled, everything imported), memory stays
        after = [kb for t, kb in series if t >= 60.0]
        assert len(after) > 10, node
        growth = (max(after[-3:]) - after[0]) / after[0]
        assert growth < 0.05, (node, after[0], after[-3:])
