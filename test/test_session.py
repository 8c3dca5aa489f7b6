"""The control session alone (no ROS): every case of its life cycle, the sampler, a fuzz."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from asrc_ros.core.laws.asrc import GAMMA_MAX, THETA_HAT_MAX, AsrcLaw, AsrcParams
from asrc_ros.core.params.paper import TORQUE_LIMIT_NM
from asrc_ros.core.reference.references import Reference
from asrc_ros.core.reference.references import quintic as _quintic
from asrc_ros.core.loop.session import ControlSession, JointSampler, Rejected, SessionParams
from asrc_ros.core.reference.trajectories import Circle
from asrc_ros.core.params.errors import ParameterError

T_NS = 20_000_000
PI10 = math.pi / 10


def msg(t_ns, q=(0.0, 0.0), w=(0.0, 0.0), names=('right_wheel_joint', 'left_wheel_joint')):
    """A JointState-like message, as rosbags deserializes one."""
    sec, nanosec = divmod(t_ns, 1_000_000_000)
    stamp = SimpleNamespace(sec=sec, nanosec=nanosec)
    return SimpleNamespace(header=SimpleNamespace(stamp=stamp), name=list(names),
                           position=list(q), velocity=list(w))


def session(**values):
    return ControlSession(values)


def test_first_sample_is_the_papers_start():
    s = session()
    out = s.on_sample(0, (0.0, 0.0), (0.0, 0.0))
    r = dict(zip(('t', 'qd_r', 'qd_l', 'qd_dot_r', 'qd_dot_l'), s.record()))
    assert out.kind == 'command'
    assert (r['t'], r['qd_r'], r['qd_l'], r['qd_dot_r'], r['qd_dot_l']) == \
        (0.0, PI10, PI10, 4.0, 3.0)
    # the law saw the paper's e and e_dot: the same command as the bare law, in N m on the wire
    law = AsrcLaw(AsrcParams())
    command = law.step([-PI10, -PI10], [-4.0, -3.0], 0.02)
    assert s.record()[18:20] == command
    assert list(out.tau) == [x / 300.0 for x in command]


def test_a_wheel_trajectory_starts_from_where_the_wheels_are():
    s = session()
    s.on_sample(5 * 10 ** 9, (7.0, -3.0), (0.0, 0.0))      # any stamp, any reading
    r = s.record()
    assert r[1:3] == [7.0 + PI10, -3.0 + PI10]           # q^d(0) = q + trajectory_offset
    assert r[9:11] == pytest.approx([-PI10, -PI10])      # the paper's initial error


def test_normal_samples_step_over_the_stamp_interval():
    s, ref = session(), session()
    s.on_sample(0, (0.0, 0.0), (0.0, 0.0))
    ref.on_sample(0, (0.0, 0.0), (0.0, 0.0))
    s.on_sample(30_000_000, (0.1, 0.1), (1.0, 1.0))          # 1.5 periods: a lost sample
    r = s.record()
    assert r[0] == pytest.approx(0.03)
    # the gains advanced by dt = 0.03 s: the same as the bare law stepping 0.03
    law = AsrcLaw(AsrcParams())
    law.step([-PI10, -PI10], [-4.0, -3.0], 0.02)
    law.step([0.1 - (0.12 + PI10), 0.1 - (0.09 + PI10)], [-3.0, -2.0], 0.03)
    assert s.law.state.theta_hat == pytest.approx(law.state.theta_hat, rel=1e-14)
    assert s.law.state.gamma == pytest.approx(law.state.gamma, rel=1e-14)
    assert s.reanchors == 0 and s.skipped == 0


def test_samples_faster_than_the_rate_are_skipped():
    s = session()
    s.on_sample(0, (0.0, 0.0), (0.0, 0.0))
    gains = list(s.law.state.theta_hat)
    for k in range(1, 10):                                    # every 1 ms
        assert s.on_sample(k * 1_000_000, (0.0, 0.0), (0.0, 0.0)).kind == 'skipped'
    assert s.law.state.theta_hat == gains and s.skipped == 9
    assert s.on_sample(10_000_000, (0.0, 0.0), (0.0, 0.0)).kind == 'command'   # T/2 on
    assert s.record()[0] == 0.01


@pytest.mark.parametrize('gap_ns, why', [(150_000_000, 'after the last one'),
                                         (2 ** 31 * 10 ** 9, 'after the last one'),
                                         (-200_000_000, 'restarted source')])
def test_a_gap_or_a_jump_back_reanchors_bumplessly(gap_ns, why):
    s = session()
    for k in range(50):                                       # track a while
        s.on_sample(k * T_NS, (4.0 * 0.02 * k, 3.0 * 0.02 * k), (4.0, 3.0))
    theta, gamma, t_last = list(s.law.state.theta_hat), s.law.state.gamma, s.record()[0]
    out = s.on_sample(49 * T_NS + gap_ns, (50.0, 40.0), (1.0, -2.0))
    r = s.record()
    assert out.kind == 'command' and s.reanchors == 1 and why in s.reason
    assert r[0] == pytest.approx(t_last + 0.02)              # the trajectory resumes
    assert r[9:13] == [0.0, 0.0, 0.0, 0.0]                   # e = 0, e_dot = 0
    # the gains carried over (no growth: ||e_f|| = 0 < varpi holds them)
    assert s.law.state.theta_hat == theta and s.law.state.gamma == gamma
    assert out.tau == (0.0, 0.0)


def test_the_rate_mismatch_blends_out_over_reanchor_time():
    s = session(reanchor_time=1.0)
    s.on_sample(0, (0.0, 0.0), (0.0, 0.0))
    s.on_sample(10 ** 9, (0.0, 0.0), (0.0, 0.0))              # at rest, 1 s later
    t_a = s.record()[0]
    rates, positions = [], []
    for k in range(1, 70):
        s.on_sample(10 ** 9 + k * T_NS, (0.0, 0.0), (0.0, 0.0))
        rates.append(s.record()[3])
        positions.append(s.record()[1])
    # the reference rate ramps monotonically from the robot's 0 to the trajectory's 4 rad/s
    assert np.all(np.diff(rates) >= -1e-12) and rates[0] < 0.01 and rates[-1] == 4.0
    assert rates[48] < 4.0 and rates[49] == 4.0               # done after 1 s = 50 periods
    # and the reference position is continuous through the end of the blend
    qd = Circle().sample(t_a + 0.02 * 50)[0][0]
    steps = np.diff(positions)
    assert np.all(np.abs(steps) <= 4.0 * 0.02 + 1e-9)
    assert positions[49] == pytest.approx(qd + (0.0 - Circle().sample(t_a)[0][0]) - 2.0)


def test_the_quintic_blend_known_answers():
    assert _quintic(0.0) == (0.0, 0.0, 0.0)
    assert _quintic(1.0) == (1.0, 0.0, 0.5)
    s, ds, integral = _quintic(0.5)
    assert (s, ds, integral) == (0.5, 1.875, pytest.approx(0.5 - 0.0625 * (2.5 - 1.5 + 0.25)))


def test_out_of_order_and_equal_stamps_are_refused():
    s = session()
    s.on_sample(T_NS, (0.0, 0.0), (0.0, 0.0))
    assert s.on_sample(0, (0.0, 0.0), (0.0, 0.0)).kind == 'rejected'         # 20 ms back
    assert 'not after the last one' in s.reason
    assert s.on_sample(T_NS, (0.1, 0.0), (0.0, 0.0)).kind == 'rejected'      # equal
    assert s.rejected == 2 and s.reanchors == 0


def test_a_stamp_far_in_the_future_never_locks_the_session_out():
    s = session()
    for k in range(10):
        s.on_sample(k * T_NS, (0.0, 0.0), (0.0, 0.0))
    s.on_sample((2 ** 31 - 1) * 10 ** 9, (0.0, 0.0), (0.0, 0.0))
    kinds = [s.on_sample((10 + k) * T_NS, (0.0, 0.0), (0.0, 0.0)).kind for k in range(5)]
    assert kinds == ['command'] * 5 and s.reanchors == 2 and s.rejected == 0


def test_joints_that_jump_reanchor():
    s = session()
    s.on_sample(0, (100.0, 80.0), (4.0, 3.0))
    s.on_sample(T_NS, (100.08, 80.06), (4.0, 3.0))           # moved as the rates say
    assert s.reanchors == 0
    s.on_sample(2 * T_NS, (0.0, 0.0), (0.0, 0.0))            # the encoders restarted
    assert s.reanchors == 1 and 'more than their rates explain' in s.reason
    assert s.record()[9:11] == [0.0, 0.0]


def test_disable_holds_the_law_and_enable_reanchors():
    s = session()
    s.on_sample(0, (0.0, 0.0), (0.0, 0.0))
    s.set_enabled(False)
    before = repr(s.law.state)
    assert s.on_sample(T_NS, (0.1, 0.1), (0.0, 0.0)) == ('disabled', (0.0, 0.0), '')
    assert repr(s.law.state) == before
    s.set_enabled(True)
    s.on_sample(2 * T_NS, (0.2, 0.2), (0.0, 0.0))
    assert s.reanchors == 1 and s.reason == 'enabled again'


def test_reset_restores_the_gains_and_the_trajectory_carries_on():
    s = session()
    for k in range(20):
        s.on_sample(k * T_NS, (0.0, 0.0), (0.0, 0.0))
    assert s.law.state.gamma != 20.0
    s.reset()
    s.on_sample(20 * T_NS, (0.0, 0.0), (0.0, 0.0))
    r = s.record()
    assert r[s.signal_names.index('gamma')] == 20.0 and r[0] == pytest.approx(0.4)


def test_a_live_change_takes_effect_at_the_next_sample():
    from asrc_ros.core.loop.session import ControllerConfig
    s = session()
    s.on_sample(0, (0.0, 0.0), (0.0, 0.0))
    s.update(ControllerConfig.from_values({'asrc.varpi': 0.1,
                                           'trajectory.circle_rates': [2.0, 2.0]}))
    assert s.law.params.varpi == 0.5                          # not yet
    s.on_sample(T_NS, (0.0, 0.0), (0.0, 0.0))
    assert s.law.params.varpi == 0.1
    assert s.reanchors == 1 and s.reason == 'trajectory changed'
    with pytest.raises(ParameterError, match='controller'):
        s.update(ControllerConfig.from_values({'controller': 'asmc'}))
    with pytest.raises(ParameterError, match='structure'):
        s.update(ControllerConfig.from_values({'asrc.structure': 'general'}))
    # a velocity reference's limit changes without a re-anchor (cmd_vel.* is not the trajectory)
    s.update(ControllerConfig.from_values({'asrc.varpi': 0.1,
                                           'trajectory.circle_rates': [2.0, 2.0],
                                           'cmd_vel.max_wheel_acceleration': 5.0}))
    s.on_sample(2 * T_NS, (0.0, 0.0), (0.0, 0.0))
    assert s.reanchors == 1


def test_without_velocities_the_rates_are_differenced():
    s = session()
    assert s.on_sample(0, (0.0, 0.0), None).kind == 'rejected'        # nothing to difference
    s.on_sample(T_NS, (0.08, 0.06), None)
    assert s.record()[7:9] == pytest.approx([4.0, 3.0])
    assert s.on_sample(10 * 10 ** 9, (0.1, 0.1), None).kind == 'rejected'   # too old
    assert 'no velocity' in s.reason


def test_the_torque_is_clipped_to_the_limit_and_counted():
    s = session(torque_limit=0.2)                             # N m: 60 command units
    out = s.on_sample(0, (0.0, 0.0), (0.0, 0.0))             # the paper's start: ~200 units
    assert max(map(abs, out.tau)) == pytest.approx(0.2) and s.saturated == 1
    assert max(abs(x) for x in s.record()[18:20]) == pytest.approx(60.0)
    assert s.record()[s.signal_names.index('saturated')] == 1.0


def test_repeats_are_answered_again_without_a_step():
    s = session()
    first = s.on_message(msg(0, q=(0.1, 0.2), w=(1.0, 1.0)))
    before = repr(s.law.state)
    again = s.on_message(msg(0, q=(0.1, 0.2), w=(1.0, 1.0)))
    assert again == ('repeat', first.tau, '') and repr(s.law.state) == before
    assert s.on_message(msg(0, q=(0.3, 0.2))).kind == 'rejected'      # same stamp, other data


@pytest.mark.parametrize('message, fragment', [
    (msg(0, names=('right_wheel_joint', 'left_wheel_joint', 'right_wheel_joint'),
         q=(0.0, 0.0, 1.0), w=(0.0, 0.0, 0.0)), 'duplicated joint names'),
    (msg(0, names=('right_wheel_joint\x00x', 'left_wheel_joint')), 'missing joint'),
    (msg(0, names=('right_wheel_joint', 'caster')), 'missing joint'),
    (msg(0, q=(0.0,)), 'positions for 2 names'),
    (msg(0, w=(0.0,)), 'velocities for 2 names'),
    (msg(0, q=(math.nan, 0.0)), 'position not finite'),
    (msg(0, w=(0.0, -math.inf)), 'velocity not finite'),
])
def test_the_sampler_refuses(message, fragment):
    with pytest.raises(Rejected, match=fragment):
        JointSampler(('right_wheel_joint', 'left_wheel_joint')).parse(message)


def test_the_sampler_reads_by_exact_name_in_any_order():
    m = msg(7, names=('caster', 'left_wheel_joint', 'right_wheel_joint'), q=(9.0, 1.0, 2.0),
            w=(0.0, 3.0, 4.0))
    assert JointSampler(('right_wheel_joint', 'left_wheel_joint')).parse(m) == \
        (7, (2.0, 1.0), (4.0, 3.0))
    bad = msg(0)
    bad.header.stamp.nanosec = 10 ** 9
    with pytest.raises(Rejected, match='nanosec'):
        JointSampler(('right_wheel_joint', 'left_wheel_joint')).parse(bad)


def test_session_parameters_are_checked_as_a_whole():
    with pytest.raises(ParameterError, match='one period'):
        SessionParams(sensor_timeout=0.01)
    with pytest.raises(ParameterError, match='sensor_timeout'):
        SessionParams(sensor_timeout=1e308)
    with pytest.raises(ParameterError, match='joints .* different names'):
        SessionParams(joints=('right_wheel_joint', 'right_wheel_joint'))
    with pytest.raises(ParameterError, match='joint_labels .* 3 different names'):
        SessionParams(joints=('a', 'b', 'c'), joint_labels=('r', 'l'))
    with pytest.raises(ParameterError, match='torque_limit .* 1 or 2 entries'):
        SessionParams(torque_limit=(1.0, 2.0, 3.0))
    # the laws not in use are validated too, each named by its group
    with pytest.raises(ParameterError, match=r'pid\.kp = '):
        ControlSession({'controller': 'asrc', 'pid.kp': [1e308]})
    with pytest.raises(ParameterError, match=r'asrc\.theta_hat0 = '):
        ControlSession({'controller': 'pid', 'asrc.theta_hat0': [1e308]})
    with pytest.raises(ParameterError, match=r'asmc\.K0 = 0.05: must be > asmc\.beta = 0.1'):
        ControlSession({'asmc.K0': 0.05})
    # the trajectory must fit the joints: the wheels' trajectories need the wheels by side
    with pytest.raises(ParameterError, match='trajectory.kind circle drives the wheels by side'):
        ControlSession({'joints': ['a', 'b', 'c'], 'joint_labels': ['1', '2', '3']})


def test_the_reference_without_anchor_is_the_trajectory():
    ref = Reference(Circle())
    ref.anchor(0.0, (0.0, 0.0))
    assert ref.sample(1.23) == Circle().sample(1.23)


# ----------------------------------------------------------------------------- fuzz

_value = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from([0.0, 1e308, -1e308, 5e-324, 1e-308]))
_stamp_step = st.one_of(st.just(T_NS), st.integers(-10 ** 10, 10 ** 10),
                        st.sampled_from([0, 1, T_NS // 3, 2 ** 62, -(2 ** 62)]))
_sample = st.tuples(_stamp_step, st.tuples(_value, _value),
                    st.one_of(st.none(), st.tuples(_value, _value)))


@settings(max_examples=300, deadline=None)
@given(st.lists(_sample, min_size=1, max_size=80), st.sampled_from(['asrc', 'asmc', 'pid']),
       st.booleans())
def test_no_sample_sequence_gives_a_bad_torque_or_unbounded_gains(seq, law, general):
    s = ControlSession({'controller': law, 'structure': 'general' if general else 'special'})
    stamp = 0
    for step, q, q_dot in seq:
        stamp += step
        m = msg(0, q=q, w=q_dot if q_dot is not None else ())
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp, 10 ** 9)
        if not -2 ** 31 <= m.header.stamp.sec < 2 ** 31:
            continue                                  # not a builtin_interfaces/Time
        out = s.on_message(m)
        assert out.kind in ('command', 'repeat', 'rejected', 'skipped')
        if out.tau is not None:
            assert all(math.isfinite(x) and abs(x) <= TORQUE_LIMIT_NM for x in out.tau)
        st_ = s.law.state
        if law == 'asrc':
            assert all(0.0 <= t <= THETA_HAT_MAX for t in st_.theta_hat)
            assert 0.1 <= st_.gamma <= GAMMA_MAX
        assert all(math.isfinite(x) or math.isnan(x) for x in s.record())


def test_absurd_values_are_refused_by_the_sampler_and_the_law():
    from asrc_ros.core.params.errors import InputError
    sampler = JointSampler(('right_wheel_joint', 'left_wheel_joint'))
    with pytest.raises(Rejected, match='beyond any joint'):
        sampler.parse(msg(0, w=(0.0, 1e154)))
    with pytest.raises(Rejected, match='beyond any joint'):
        sampler.parse(msg(0, q=(1e300, 0.0)))
    law = AsrcLaw(AsrcParams(structure='general'))
    before = repr(law.state)
    with pytest.raises(InputError, match='not finite'):       # ||xi||^2 overflows
        law.step([0.0, 0.0], [0.0, 1e160], 0.02)
    assert repr(law.state) == before


# (the tests below were written against mutants of the session that the suite let pass)

def test_a_negative_torque_is_clipped_to_minus_the_limit():
    s = session(torque_limit=0.2)
    s.on_sample(0, (0.0, 0.0), (0.0, 0.0))
    out = s.on_sample(T_NS, (0.08, 0.06), (20.0, 20.0))     # far too fast: brake hard
    assert list(out.tau) == [-0.2, -0.2] and s.saturated == 2


def test_what_cannot_change_while_running_is_refused_by_name():
    from asrc_ros.core.loop.session import ControllerConfig
    s = session()
    s.on_sample(0, (0.0, 0.0), (0.0, 0.0))
    for values in ({'rate_hz': 100.0}, {'joints': ['left_wheel_joint', 'right_wheel_joint']},
                   {'publish_on': 'timer'}):
        with pytest.raises(ParameterError) as info:
            s.check_update(ControllerConfig.from_values(values))
        assert info.value.name == 'rate_hz' and 'cannot change while running' in str(info.value)
    with pytest.raises(ParameterError) as info:
        s.check_update(ControllerConfig.from_values({'controller': 'pid'}))
    assert info.value.name == 'controller' and info.value.value == 'pid'
    with pytest.raises(ParameterError) as info:
        s.check_update(ControllerConfig.from_values({'asrc.structure': 'general'}))
    assert info.value.name == 'structure' and info.value.value == 'general'
    assert str(info.value).endswith('cannot change while running')


def test_enable_while_enabled_does_not_reanchor():
    s = session()
    s.on_sample(0, (0.0, 0.0), (0.0, 0.0))
    s.set_enabled(True)
    s.on_sample(T_NS, (0.0, 0.0), (0.0, 0.0))
    assert s.reanchors == 0 and s.reason == ''


def test_a_joint_trajectory_with_velocities_and_a_delay_maps_by_name():
    s = ControlSession({'reference': 'joint_trajectory'})
    s.on_sample(0, (1.0, 2.0), (0.0, 0.0))
    # points (left, right) 0.5 s and 1.0 s after now + 0.1 s, the first with its velocities
    s.command_trajectory(['left_wheel_joint', 'right_wheel_joint'], [0.5, 1.0],
                         [[3.0, 4.0], [5.0, 6.0]], [[1.0, 2.0], [0.0, 0.0]], delay=0.1)
    for k in range(1, 31):
        s.on_sample(k * T_NS, (1.0, 2.0), (0.0, 0.0))
    r = s.record()
    assert r[0] == pytest.approx(0.6)
    assert r[1:3] == pytest.approx([4.0, 3.0]) and r[3:5] == pytest.approx([2.0, 1.0])


# ----------------------------------------------------------------------------- wheels by side

def test_a_left_first_command_order_is_the_same_law_with_its_entries_swapped():
    """joints in an effort controller's order (left first): the sides decide, not the order."""
    right, left = session(), session(joints=['left_wheel_joint', 'right_wheel_joint'],
                                     torque_limit=[3.0, 0.5])
    assert left.sampler.joints == ('right_wheel_joint', 'left_wheel_joint')
    assert left.config.session.limits == (0.5, 3.0)             # given in joints order
    q, w = (0.3, 0.1), (2.0, 1.0)
    for k in range(4):
        a = right.on_message(msg(k * T_NS, q, w))
        # the same wheels, listed left first with a caster between, as a broadcaster may
        b = left.on_message(msg(k * T_NS, (q[1], 0.0, q[0]), (w[1], 0.0, w[0]),
                                names=('left_wheel_joint', 'caster', 'right_wheel_joint')))
        assert b.tau == (a.tau[1], a.tau[0])
        assert right.record() == left.record()                # signals r, l alike


@pytest.mark.parametrize('values, match', [
    ({'joints': ['left_wheel_joint', 'x']}, r"joints = \['left_wheel_joint', 'x'\]: must be "
                                            r"the wheels right_wheel_names"),
    ({'right_wheel_names': ['left_wheel_joint']}, 'one wheel per side, different from'),
    ({'right_wheel_names': ['a', 'b']}, 'one wheel per side'),
    ({'joints': ['a', 'b'], 'reference': 'cmd_vel'}, 'cmd_vel drives the wheels by side'),
    ({'joints': ['a', 'b'], 'trajectory.kind': 'lawnmower'},
     'trajectory.kind lawnmower drives the wheels by side'),
])
def test_an_inconsistent_set_of_wheels_is_refused_in_one_line(values, match):
    with pytest.raises(ParameterError, match=match) as info:
        session(**values)
    assert '\n' not in str(info.value)


def test_joints_that_name_no_wheel_run_in_their_own_order():
    s = session(joints=['shoulder', 'elbow'], joint_labels=['1', '2'],
                **{'trajectory.kind': 'sinusoid'})
    assert s.sampler.joints == ('shoulder', 'elbow') and not s.config.session.diff_drive
    assert s.on_sample(0, (0.0, 0.0), (0.0, 0.0)).kind == 'command'


@pytest.mark.parametrize('timeout_ns', [100_000_000, T_NS])
def test_a_stamp_gap_of_exactly_sensor_timeout_is_normal_and_one_ns_more_reanchors(timeout_ns):
    """The gap re-anchors when longer than sensor_timeout (which may be one period)."""
    for extra, kind, reanchors in ((0, 'command', 0), (1, 'command', 1)):
        s = session(sensor_timeout=timeout_ns * 1e-9)
        for k in range(10):
            s.on_sample(k * T_NS, (4.0 * 0.02 * k, 3.0 * 0.02 * k), (4.0, 3.0))
        gap = timeout_ns + extra
        t = 9 * T_NS + gap
        out = s.on_sample(t, (4.0 * t * 1e-9, 3.0 * t * 1e-9), (4.0, 3.0))
        assert (out.kind, s.reanchors) == (kind, reanchors), (gap, s.reason)
        assert s.record()[0] == pytest.approx(0.18 + (gap * 1e-9 if not extra else 0.02))
    # back by exactly sensor_timeout: out of order; by one ns more: a restarted source
    for extra, kind, reanchors in ((0, 'rejected', 0), (1, 'command', 1)):
        s = session(sensor_timeout=timeout_ns * 1e-9)
        s.on_sample(10 * T_NS, (0.0, 0.0), (0.0, 0.0))
        out = s.on_sample(10 * T_NS - timeout_ns - extra, (0.0, 0.0), (0.0, 0.0))
        assert (out.kind, s.reanchors) == (kind, reanchors), s.reason
