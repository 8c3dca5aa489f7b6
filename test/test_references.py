"""What the controller tracks: the re-anchored trajectory, cmd_vel and joint trajectories."""

from __future__ import annotations

import math

import numpy as np
import pytest

from asrc_ros.core.params.errors import ParameterError
from asrc_ros.core.reference.references import (JointTrajectoryReference, Reference,
                                                VelocityReference, wheel_rates)
from asrc_ros.core.loop.session import ControlSession, Rejected
from asrc_ros.core.reference.trajectories import Circle

T_NS = 20_000_000


def test_wheel_rates_are_eq_S_inverted_for_the_axle_midpoint():
    r, b = 0.097, 0.381
    wr, wl = wheel_rates(0.3, 0.5, r, b)
    assert (wr, wl) == pytest.approx(((0.3 + 0.5 * b / 2) / r, (0.3 - 0.5 * b / 2) / r))
    # back through eq. (S): v = r (wr + wl) / 2, phi_dot = r (wr - wl) / b
    assert r * (wr + wl) / 2 == pytest.approx(0.3) and r * (wr - wl) / b == pytest.approx(0.5)


def test_the_velocity_reference_ramps_within_its_acceleration_and_integrates():
    ref = VelocityReference(max_acceleration=10.0)
    ref.sample(0.0)
    ref.set_target((4.0, -2.0))
    q, v, a = ref.sample(0.2)
    assert v == pytest.approx((2.0, -2.0)) and a == pytest.approx((10.0, -10.0))
    assert q == pytest.approx((0.2, -0.2))                   # trapezoid of the ramp
    q, v, _ = ref.sample(0.6)
    assert v == pytest.approx((4.0, -2.0))
    ref.set_target((0.0, 0.0))                               # a stale command: to rest
    _, v, _ = ref.sample(1.0)
    assert v == pytest.approx((0.0, 0.0))
    q_rest, _, _ = ref.sample(2.0)
    assert ref.sample(3.0)[0] == q_rest                      # it holds
    with pytest.raises(ParameterError, match='finite'):
        ref.set_target((math.nan, 0.0))


def test_a_joint_trajectory_passes_through_its_points_and_holds_after():
    ref = JointTrajectoryReference()
    ref.start_at((1.0, 2.0))
    assert ref.sample(5.0) == ((1.0, 2.0), (0.0, 0.0), (0.0, 0.0))   # nothing yet: hold
    ref.follow(10.0, [1.0, 3.0], [(2.0, 2.0), (4.0, 0.0)], [(1.5, -1.0), ()])
    assert ref.sample(10.0)[0] == pytest.approx((1.0, 2.0))          # from where it was
    q, v, _ = ref.sample(11.0)
    assert q == pytest.approx((2.0, 2.0)) and v == pytest.approx((1.5, -1.0))
    assert ref.sample(13.0)[0] == pytest.approx((4.0, 0.0))
    assert ref.sample(20.0) == ((4.0, 0.0), (0.0, 0.0), (0.0, 0.0))  # holds the last point
    ts = np.linspace(10.0, 13.0, 3001)
    qs = np.array([ref.sample(t)[0] for t in ts])
    vs = np.array([ref.sample(t)[1] for t in ts])
    # continuous, and its rate is the derivative of its angle
    assert np.max(np.abs(np.diff(qs, axis=0))) < 0.01
    np.testing.assert_allclose(np.gradient(qs, ts, axis=0)[5:-5], vs[5:-5], atol=2e-3)
    with pytest.raises(ParameterError, match='increase'):
        ref.follow(0.0, [2.0, 1.0], [(0.0, 0.0), (1.0, 1.0)])


def test_an_absolute_reference_blends_back_onto_its_trajectory():
    class Absolute(Circle):
        relative = False
    ref = Reference(Absolute())
    ref.anchor(2.0, (0.5, -0.3), (-4.0, -3.0), blend=1.0)
    circle = Absolute()
    q, v, _ = ref.sample(2.0)
    assert q == pytest.approx(tuple(a + b for a, b in zip(circle.sample(2.0)[0], (0.5, -0.3))))
    assert v == pytest.approx((0.0, 0.0))                    # the robot's rate at the anchor
    assert ref.sample(3.5) == circle.sample(3.5)             # back on the trajectory
    ts = np.linspace(2.0, 3.0, 1001)
    qs = np.array([ref.sample(t)[0] for t in ts])
    assert np.max(np.abs(np.diff(qs, axis=0))) < 0.01        # no step


def test_the_session_takes_velocity_commands_only_with_reference_cmd_vel():
    s = ControlSession({'reference': 'cmd_vel'})
    s.on_sample(0, (3.0, 3.0), (0.0, 0.0))
    assert s.record()[1:3] == [3.0, 3.0]                     # starts where the wheels are
    s.command_velocity(0.3, 0.0)
    for k in range(1, 100):
        s.on_sample(k * T_NS, (3.0, 3.0), (0.0, 0.0))
    assert s.record()[3:5] == pytest.approx([0.3 / 0.097] * 2)
    with pytest.raises(Rejected, match='not finite'):
        s.command_velocity(math.inf, 0.0)
    with pytest.raises(Rejected, match='not cmd_vel'):
        ControlSession({}).command_velocity(0.1, 0.0)
    with pytest.raises(Rejected, match='not joint_trajectory'):
        s.command_trajectory(['right_wheel_joint', 'left_wheel_joint'], [1.0], [[0.0, 0.0]])


def test_the_session_maps_a_joint_trajectory_by_name():
    s = ControlSession({'reference': 'joint_trajectory'})
    s.on_sample(0, (1.0, 2.0), (0.0, 0.0))
    assert s.record()[1:3] == [1.0, 2.0] and s.record()[9:11] == [0.0, 0.0]   # holds
    s.command_trajectory(['left_wheel_joint', 'right_wheel_joint'], [1.0], [[5.0, 7.0]])
    for k in range(1, 60):
        s.on_sample(k * T_NS, (1.0, 2.0), (0.0, 0.0))
    assert s.record()[1:3] == [7.0, 5.0]                     # right, left
    with pytest.raises(Rejected, match='need'):
        s.command_trajectory(['caster'], [1.0], [[0.0]])
