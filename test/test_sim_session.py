"""The simulator session alone (no clock, no DDS): its timing decisions on made-up times."""

from __future__ import annotations

import pytest

from asrc_ros.core.params.errors import ParameterError
from asrc_ros.core.loop.simulator import LOCKSTEP_RESEND, WAITING_SAID, SimulatorSession

T = 0.02                                 # the default 50 Hz period [s]
T_NS = 20_000_000
WAIT = 5.0                               # the longest wait for a controller [s]
SILENCE = 'no command on /wheel_torques for 0.25 s: zero torque until one comes'
BACK = 'commands back on /wheel_torques'


def session(**values) -> SimulatorSession:
    return SimulatorSession(values, WAIT)


def texts(report) -> list[str]:
    return [e.text for e in report.events]


def label(k: int) -> str:
    """The label of the command answering the sample of period ``k`` (50 Hz)."""
    sec, nanosec = divmod(k * T_NS, 1_000_000_000)
    return f'wheel {sec}.{nanosec:09d}'


def free(**values) -> SimulatorSession:
    """A free-running session started at wall 0, no controller waited for."""
    s = session(wait_for_subscribers=0, **values)
    first = s.start(0.0, 0, 0, stamp_ns=0)
    assert s.started and first.sample.k == 0
    return s


def lockstep(**values) -> SimulatorSession:
    """A lockstep session started at wall 0, its sample of t = 0 out."""
    s = session(lockstep=True, wait_for_subscribers=0, **values)
    first = s.start(0.0, 0, 1)
    assert first.sample.stamp == (0, 0) and not first.again
    return s


# ----------------------------------------------------------------------------- lockstep

def test_lockstep_steps_exactly_once_per_answering_command():
    s = lockstep()
    r = s.on_command([1.0, -1.0], label(0), 0.001)
    assert r.sample.k == 1 and r.sample.stamp == (0, T_NS) and r.sample.effort == [1.0, -1.0]
    assert s.plant.t == pytest.approx(T)
    # the same answer again, a command for another sample, an unlabelled one: no step
    for lab in (label(0), label(2), ''):
        r = s.on_command([2.0, 2.0], lab, 0.002)
        assert r.sample is None and s.k == 1
    r = s.on_command([0.5, 0.5], label(1), 0.003)
    assert r.sample.k == 2 and r.sample.stamp == (0, 2 * T_NS)
    assert s.plant.t == pytest.approx(2 * T) and s.missed_commands == 0


def test_lockstep_resends_an_unanswered_sample_and_waits_for_the_first_answer():
    s = lockstep(lockstep_timeout=0.5)
    assert s.watchdog(LOCKSTEP_RESEND).sample is None          # exactly 0.2 s: not yet
    r = s.watchdog(0.25)
    assert r.again and r.sample.stamp == (0, 0) and s.resent == 1
    # before the first answer the plant waits as long as it takes, never with zero torque
    for wall in (0.5, 1.0, 1.5, 2.5, 3.0):
        r = s.watchdog(wall)
        assert r.again and r.sample.k == 0
    assert s.k == 0 and s.missed_commands == 0 and s.resent == 6
    # waiting more than 2 s is said, at most once per 5 s
    said = [t for wall in (2.5, 3.0) for t in texts(s.watchdog(wall + 0.25))]
    assert said == []                                # said at 2.5 already (above)
    # the answer to the resent sample is applied, not zero torque
    r = s.on_command([1.0, -1.0], label(0), 3.5)
    assert r.sample.k == 1 and r.sample.effort == [1.0, -1.0]


def test_lockstep_waiting_for_the_first_command_is_said_after_2_s_once_per_5_s():
    s = lockstep()
    said = {wall: texts(s.watchdog(wall)) for wall in (1.0, 2.25, 3.0, 7.0, 7.5)}
    want = ['lockstep: waiting for the first command on /wheel_torques']
    assert said == {1.0: [], 2.25: want, 3.0: [], 7.0: [], 7.5: want}


def test_lockstep_timeout_after_the_first_answer_at_exactly_the_boundary():
    s = lockstep(lockstep_timeout=0.5)
    s.on_command([1.0, -1.0], label(0), 1.0)           # sample 1 out at wall 1.0
    r = s.watchdog(1.5)                                 # exactly lockstep_timeout: waits
    assert s.k == 1 and s.missed_commands == 0 and r.again
    r = s.watchdog(1.5000001)                           # beyond it: zero torque, a step
    assert s.k == 2 and s.missed_commands == 1
    assert r.sample.k == 2 and r.sample.effort == [0.0, 0.0]
    assert texts(r) == ['lockstep: no command for t = 0.020000000 s within 0.5 s: zero torque']


def test_lockstep_reset_sends_the_sample_of_t_0_again():
    s = lockstep()
    s.on_command([1.0, -1.0], label(0), 0.1)
    r = s.reset(0.2)
    assert r.sample.k == 0 and r.sample.stamp == (0, 0) and r.sample.position == [0.0, 0.0]
    assert texts(r) == ['reset: pioneer3 at its start state, t = 0']
    assert s.on_command([0.0, 0.0], label(0), 0.3).sample.k == 1      # it awaits its answer


# ----------------------------------------------------------------------------- start

def test_the_start_waits_for_the_subscribers_and_says_so_every_10_s():
    s = session(wait_for_subscribers=2)
    said = [t for wall in (0.0, 5.0, WAITING_SAID, 15.0, 2 * WAITING_SAID)
            for t in texts(s.start(wall, 1, 1))]
    assert not s.started
    assert said == ['waiting for 2 subscriber(s) on /joint_states: 1 so far'] * 2
    r = s.start(21.0, 2, 1)
    assert s.started and r.sample.k == 0 and texts(r) == []


def test_a_lockstep_start_waits_for_a_command_writer_for_as_long_as_it_takes():
    s = session(lockstep=True, wait_for_subscribers=0)
    assert s.start(100.0, 0, 0).sample is None and not s.started
    assert s.start(101.0, 0, 1).sample.k == 0


def test_a_start_without_a_command_writer_waits_match_wait_then_says_why():
    s = session(wait_for_subscribers=1)
    assert s.start(1.0, 1, 0).sample is None
    assert s.start(1.0 + WAIT - 0.5, 1, 0).sample is None
    r = s.start(1.0 + WAIT, 1, 0)
    assert r.sample.k == 0
    assert texts(r) == [f'starting although no /wheel_torques publisher has matched within '
                        f'{WAIT:g} s']


def test_a_start_waits_for_recorded_writers_to_match_their_readers():
    s = session(wait_for_subscribers=1)
    assert s.start(0.0, 1, 1, ['/odom']).sample is None
    r = s.start(WAIT, 1, 1, ['/odom'])
    assert texts(r) == [f'starting although /odom has not matched every reader within '
                        f'{WAIT:g} s']
    s = session(wait_for_subscribers=1)                   # with them matched: at once
    r = s.start(0.0, 1, 1)
    assert r.sample.k == 0 and texts(r) == []


# ----------------------------------------------------------------------------- first sample

def test_a_controller_s_first_command_is_awaited_with_the_first_sample_held():
    s = session(wait_for_subscribers=1)
    first = s.start(0.0, 1, 1, stamp_ns=7 * T_NS).sample
    held = [s.tick(k * T, stamp_ns=(7 + k) * T_NS) for k in range(1, 76)]    # 1.5 s
    assert all(r.again and r.sample == first for r in held)
    assert s.k == 0 and s.resent == 75 and s.plant.t == 0.0
    waiting = 'waiting for the first command on /wheel_torques (its writer has not matched ' \
        'this reader yet)'
    assert [t for r in held for t in texts(r)] == [waiting]          # after 1 s, once in 5 s
    s.on_command([1.0, -1.0], '', 1.51)
    r = s.tick(1.52, stamp_ns=83 * T_NS)
    assert not r.again and r.sample.k == 1 and r.sample.stamp.ns == 83 * T_NS
    assert texts(r) == ['the first command arrived 1.52 s after the first sample: stepping '
                        'from now']
    assert s.plant.t == pytest.approx(T)                 # one period, not the 1.5 s held


def test_a_held_first_sample_steps_after_match_wait_without_a_command():
    s = session(wait_for_subscribers=1)
    s.start(0.0, 1, 1)
    assert s.tick(WAIT - T).again
    r = s.tick(WAIT)
    assert not r.again and r.sample.k == 1 and r.sample.effort == [0.0, 0.0]
    assert texts(r) == [f'stepping although no command has arrived within {WAIT:g} s']


@pytest.mark.parametrize('values, publishers', [
    ({'wait_for_subscribers': 1}, 0),                    # no controller there
    ({'wait_for_subscribers': 0}, 1),                    # none waited for
    ({'wait_for_subscribers': 1, 'publish_clock': True}, 1)])    # simulated time
def test_the_first_sample_is_held_only_for_a_controller_on_wall_clock_stamps(values,
                                                                             publishers):
    s = session(**values)
    s.start(0.0, 1, publishers)
    s.start(WAIT, 1, publishers)                         # started, at once or after WAIT
    r = s.tick(WAIT + T)
    assert not r.again and r.sample.k == 1


# ----------------------------------------------------------------------------- free-running

def test_free_running_steps_by_the_wall_time_and_stamps_with_the_node_clock():
    s = free()
    s.on_command([1.0, -1.0], '', 0.01)
    r = s.tick(0.03, stamp_ns=123_456_789_000)
    assert r.sample.stamp == (123, 456_789_000) and r.sample.effort == [1.0, -1.0]
    assert s.plant.t == pytest.approx(0.03)              # the time since the last step
    s.tick(10.0)                                         # at most command_timeout at once
    assert s.plant.t == pytest.approx(0.03 + 0.2)


def test_with_simulated_stamps_a_tick_is_one_period_and_the_stamp_its_time():
    s = session(publish_clock=True, wait_for_subscribers=0)
    s.start(0.0, 0, 0, stamp_ns=999)
    r = s.tick(0.5, stamp_ns=999)
    assert r.sample.stamp == (0, T_NS) and s.plant.t == pytest.approx(T)


def test_command_timeout_at_exactly_its_value_holds_the_command_beyond_gives_zero():
    s = free(command_timeout=0.25)
    s.on_command([1.0, -1.0], '', 1.0)
    r = s.tick(1.25)                                     # exactly command_timeout: held
    assert r.sample.effort == [1.0, -1.0] and texts(r) == []
    r = s.tick(1.2500001)                                # beyond it: zero torque, said
    assert r.sample.effort == [0.0, 0.0] and texts(r) == [SILENCE]


def test_no_command_is_said_once_per_silence_then_commands_back():
    s = free(command_timeout=0.25)
    said = []
    wall = 0.0
    for step in range(200):                   # 1 s of commands, 1.5 s without, 1 s with
        wall = step * T
        if step < 50 or step >= 125:
            s.on_command([0.5, 0.5], '', wall)
        said += texts(s.tick(wall + T / 2))
    assert said == [SILENCE, BACK]
    for step in range(40):                    # silent again: said again, once
        said += texts(s.tick(wall + (step + 1) * T))
    assert said == [SILENCE, BACK, SILENCE]


def test_zero_torque_before_any_command_is_not_a_silence():
    s = free()
    assert [t for k in range(1, 50) for t in texts(s.tick(k * T))] == []
    assert s.sample.effort == [0.0, 0.0] and s.answered_periods == s.late_periods == 0


def test_periods_stepped_with_the_answer_to_the_last_sample_are_counted():
    s = free()
    s.on_command([0.0, 0.0], 'wheel 0.000000000', 0.01)   # the answer to the first sample
    s.tick(T, stamp_ns=T_NS)
    s.tick(2 * T, stamp_ns=2 * T_NS)                       # its sample was not answered
    s.on_command([0.0, 0.0], 'wheel 0.040000000', 2 * T + 0.01)
    s.tick(3 * T, stamp_ns=3 * T_NS)
    assert (s.answered_periods, s.late_periods) == (2, 1)


def test_a_tick_more_than_half_a_period_late_re_phases_the_timer():
    s = free()
    assert not s.tick(0.9 * T).rephase                    # early: kept
    assert not s.tick(0.9 * T + 1.5 * T).rephase          # exactly 1.5 periods: kept
    assert s.tick(0.9 * T + 1.5 * T + 1.8 * T).rephase    # 1.8 periods: re-phased
    assert s.overrun_periods == 1 and s.k == 3            # every tick stepped the plant


def test_under_a_players_clock_lateness_is_on_that_clock_not_the_wall():
    s = session(wait_for_subscribers=0)
    s.start(0.0, 0, 0, timer=10.0, on_ros=True)
    r = s.tick(2 * T, timer=10.0 + T, on_ros=True)        # two periods of wall: on time
    assert not r.rephase
    r = s.tick(3 * T, timer=10.0 + 2.6 * T, on_ros=True)  # 1.6 periods of ROS time: late
    assert r.rephase and s.overrun_periods == 1
    r = s.tick(100.0)                # use_sim_time off: the wall is not compared with ROS time
    assert not r.rephase and s.overrun_periods == 1
    assert s.tick(100.0 + 1.8 * T).rephase                # and on the wall again


# ----------------------------------------------------------------------------- the end

def test_lockstep_ends_after_duration_periods_and_then_does_nothing():
    s = lockstep(duration=0.1)
    reports = [s.on_command([0.0, 0.0], label(k), 0.01 * k) for k in range(5)]
    assert [r.ended for r in reports] == [False] * 4 + [True]
    assert reports[-1].sample is None and texts(reports[-1]) == [
        'duration reached: 5 periods simulated']
    assert s.done and s.k == 5
    assert s.watchdog(100.0).sample is None and s.k == 5


def test_free_running_ends_once_the_plant_s_time_reaches_the_duration():
    s = free(duration=0.1)
    assert not s.tick(0.06).ended                        # 3 periods of wall time at once
    r = s.tick(0.1)
    assert r.ended and r.sample is None and s.k == 2
    assert texts(r) == ['duration reached: 2 periods simulated']
    r = s.tick(0.12)
    assert not r.ended and r.sample is None and s.k == 2


# ----------------------------------------------------------------------------- the wire

def test_command_joints_reorder_the_command_to_the_plant_s_joints():
    s = lockstep(command_joints=['left_wheel_joint', 'right_wheel_joint'])
    r = s.on_command([1.0, -2.0], label(0), 0.01)        # left 1, right -2
    assert s.plant.tau_applied == [-2.0, 1.0]            # the plant's order: right, left
    assert r.sample.effort == [-2.0, 1.0]                # joint_states: the plant's order


def test_joint_state_names_list_extra_joints_at_rest_in_their_order():
    names = ['caster_swivel_joint', 'left_wheel_joint', 'caster_wheel_joint',
             'right_wheel_joint']
    s = lockstep(joint_state_names=names, command_joints=['left_wheel_joint',
                                                          'right_wheel_joint'])
    assert s.names == names
    for k in range(10):
        r = s.on_command([1.0, 2.0], label(k), 0.01 * k)
    sample = r.sample
    (qr, ql), (wr, wl) = sample.q, sample.w
    assert ql != qr and wl > 0 and wr > 0
    assert sample.position == [0.0, ql, 0.0, qr]
    assert sample.velocity == [0.0, wl, 0.0, wr]
    assert sample.effort == [0.0, 1.0, 0.0, 2.0]


def test_a_bad_command_is_ignored_and_said_at_most_every_2_s():
    s = lockstep()
    bad = 'ignoring /wheel_torques [1.0]: need 2 finite numbers'
    said = [t for wall in (0.0, 1.0, 2.0) for t in texts(s.on_command([1.0], label(0), wall))]
    assert said == [bad, bad]
    r = s.on_command([float('nan'), 0.0], label(0), 5.0)
    assert texts(r) == ['ignoring /wheel_torques [nan, 0.0]: need 2 finite numbers']
    assert s.k == 0 and r.sample is None


def test_torque_beyond_the_motors_is_saturated_and_said_at_most_every_2_s():
    s = free()
    said = []
    for k in range(1, 150):
        s.on_command([1e3, -1e3], '', k * T - 0.01)
        said += texts(s.tick(k * T))
    limit = s.plant.params.torque_limit_nm
    assert said == [f"torque [1000.0, -1000.0] beyond the motors' limit {limit} N m: "
                    'saturated'] * 2
    assert s.sample.effort == [limit, -limit]


def test_the_arm_s_commands_are_joint_torques():
    s = session(plant='arm2', lockstep=True, wait_for_subscribers=0)
    s.start(0.0, 0, 1)
    assert not s.mobile and s.names == list(s.plant.joints)
    r = s.on_command([0.0, 0.0], 'joint 0.000000000', 0.01)
    assert r.sample.k == 1
    assert texts(s.on_command([0.0], '', 0.02)) == [
        'ignoring /joint_torques [0.0]: need 2 finite numbers']


@pytest.mark.parametrize('values, message', [
    ({'command_timeout': 0.001},
     'command_timeout = 0.001: must be >= one period, 1 / rate_hz = 0.02 s'),
    ({'rate_hz': 0.5}, 'rate_hz = 0.5: must be in [1, 10000]'),
    ({'plant': 'arm2', 'arm2.link_masses': [1.0, -1.0]},
     'arm2.link_masses = [1.0, -1.0]: every entry must be in [0.01, 1000]'),
    ({'arm2.link_masses': [1.0, -1.0]},             # the plant not simulated, checked too
     'arm2.link_masses = [1.0, -1.0]: every entry must be in [0.01, 1000]'),
    ({'command_joints': ['left_wheel_joint']},
     "command_joints = ['left_wheel_joint']: must be the plant's joints "
     "['right_wheel_joint', 'left_wheel_joint'] in some order"),
    ({'joint_state_names': ['caster', 'left_wheel_joint']},
     "joint_state_names = ['caster', 'left_wheel_joint']: must be different names "
     "including the plant's joints ['right_wheel_joint', 'left_wheel_joint']")])
def test_a_bad_configuration_is_refused_in_one_line(values, message):
    with pytest.raises(ParameterError) as err:
        SimulatorSession(values, WAIT)
    assert str(err.value) == message
