"""
The Pioneer 3's body: what every model of it shares, its split into chassis and wheels, its URDF.

:class:`Pioneer3Body` holds the body, drive, payload and encoder parameters the paper's model
(``pioneer3``) and the MuJoCo twin (``pioneer3_mujoco``) both take; each adds its own (the
slip law; the contact). :func:`chassis` splits the body's mass properties between the chassis
and two wheels of ``wheel_mass`` (the P3-DX's by default), so that together they are the
body's; :func:`body_urdf` draws the robot from them.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..params.checks import joint_names, param, payload_schedule, validate_fields
from ..params.paper import CM_OFFSET, TRACK_WIDTH, WHEEL_JOINTS, WHEEL_RADIUS
from .pioneer3_model import DECK_HALF_LENGTH
from .urdf import document, wheeled

__all__ = ['Pioneer3Body', 'chassis', 'body_urdf', 'WHEEL_MASS', 'WHEEL_SPIN_INERTIA',
           'CASTER_POSITIONS', 'CASTER_RADIUS', 'DECK_HEIGHT', 'CM_OFFSET_MAX']

#: the P3-DX's drive wheels' mass [kg] and their own inertia about the axle [kg m^2]
WHEEL_MASS = 0.4
WHEEL_SPIN_INERTIA = 0.002
#: its ball casters [m ahead of the axle], a rear one and a front one, and their radius [m]
CASTER_POSITIONS = (-0.2, 0.2)
CASTER_RADIUS = 0.04
#: the deck's height above the axle, where the payload's CM sits [m] (P3-DX: 0.237 m tall)
DECK_HEIGHT = 0.19
#: the largest CM offset the chassis between the casters holds [m]
CM_OFFSET_MAX = 0.15


@dataclass(frozen=True)
class Pioneer3Body:
    """
    The Pioneer 3's body, drive, payload and encoders: what every model of it shares.

    The defaults are the default profile, ``config/pioneer3.yaml``: every field is documented,
    with its reasoning, in that file; the ranges are what the simulator accepts (physically
    meaningful, finite). The paper's reduced model (:class:`PlantParams`) adds its slip law,
    the MuJoCo twin (``pioneer3_mujoco``) its contact.
    """

    joints: tuple[str, ...] = param(WHEEL_JOINTS, 'string_array',
                                    'JointState names of the wheels (right, left).',
                                    read_only=True)
    wheel_radius: float = param(WHEEL_RADIUS, 'double', 'Wheel radius r_w (manufacturer: 0.097).',
                                lo=0.01, hi=1.0, unit='m', read_only=True)
    track_width: float = param(TRACK_WIDTH, 'double', 'Robot width b between the wheels '
                               '(manufacturer: 0.381).', lo=0.05, hi=5.0, unit='m',
                               read_only=True)
    cm_offset: float = param(CM_OFFSET, 'double', 'd: CM ahead of the axle midpoint, bare robot '
                             '(manufacturer: 0.02).', lo=-0.3, hi=0.3, unit='m')
    base_mass: float = param(9.0, 'double', 'Mass of the bare robot.', lo=0.1, hi=1000.0,
                             unit='kg')
    base_inertia: float = param(0.264, 'double', 'Yaw inertia of the bare robot about its CM.',
                                lo=1e-4, hi=1000.0, unit='kg m^2')
    wheel_inertia: float = param(0.012, 'double', 'I_w: wheel plus reflected motor inertia.',
                                 lo=1e-5, hi=10.0, unit='kg m^2')
    torque_limit_nm: float = param(3.0, 'double', 'Motor saturation: the largest wheel torque '
                                   'the drive delivers (P3-DX: 25 % grade with its 17 kg '
                                   'payload).', lo=1e-3, hi=1e4, unit='N m')
    viscous_friction: float = param(0.02, 'double', 'Viscous friction per wheel.', lo=0.0,
                                    hi=100.0, unit='N m s/rad')
    coulomb_friction: float = param(0.1, 'double', 'Coulomb (rolling) friction per wheel, bare '
                                    'robot.', lo=0.0, hi=100.0, unit='N m')
    stribeck_friction: float = param(0.007, 'double', 'Extra static friction at rest '
                                     '(Stribeck).', lo=0.0, hi=100.0, unit='N m')
    stribeck_velocity: float = param(0.1, 'double', 'Stribeck velocity.', lo=1e-4, hi=100.0,
                                     unit='rad/s')
    friction_smoothing_velocity: float = param(0.01, 'double', 'tanh width of Coulomb '
                                               'friction through zero.', lo=1e-5, hi=100.0,
                                               unit='rad/s')
    disturbance_amplitude: tuple[float, float] = param(
        (0.007, 0.007), 'double_array', 'Amplitudes of d_s (right, left).', lo=-100.0,
        hi=100.0, size=2, unit='N m')
    disturbance_frequency: tuple[float, float] = param(
        (0.5, 0.3), 'double_array', 'Frequencies of d_s (right, left).', lo=0.0, hi=1000.0,
        size=2, unit='Hz')
    payload_mass: float = param(3.5, 'double', 'Periodic payload (paper: 3.5).', lo=0.0,
                                hi=1000.0, unit='kg')
    payload_inertia: float = param(0.03, 'double', 'Payload yaw inertia about its own CM.',
                                   lo=0.0, hi=1000.0, unit='kg m^2')
    payload_first_on: float = param(5.0, 'double', 'Time the payload is first put on.',
                                    lo=0.0, hi=1e6, unit='s')
    payload_on_time: float = param(5.0, 'double', 'Time the payload stays on (paper: 5).',
                                   lo=0.0, hi=1e6, unit='s')
    payload_off_time: float = param(5.0, 'double', 'Time the payload stays off (paper: 5).',
                                    lo=0.0, hi=1e6, unit='s')
    payload_positions: tuple[float, ...] = param(
        (0.10, -0.12, 0.0, 0.15, -0.05), 'double_array', 'Deck positions ahead of the axle, '
        'used in turn.', lo=-DECK_HALF_LENGTH, hi=DECK_HALF_LENGTH, unit='m')
    velocity_window: float = param(0.02, 'double', 'Encoder rates are count differences over '
                                   'the latest interval at least this long (one 20 ms period '
                                   'at 50 Hz).', lo=1e-4, hi=1.0, unit='s')
    encoder_ppr: int = param(500, 'integer', 'Encoder lines per motor revolution (paper: 500).',
                             lo=1, hi=1_000_000, read_only=True)
    encoder_quadrature: int = param(4, 'integer', 'Counted edges per line (quadrature: 4).',
                                    lo=1, hi=4, read_only=True)
    gear_ratio: float = param(38.3, 'double', 'Motor to wheel gear ratio.', lo=1e-3, hi=1e4,
                              read_only=True)
    integration_rate_hz: float = param(1000.0, 'double', 'Fixed integration rate, >= 1000.',
                                       lo=1000.0, hi=1e6, unit='Hz', read_only=True)

    def __post_init__(self) -> None:
        validate_fields(self)
        joint_names('joints', self.joints, 2)
        payload_schedule(self.payload_mass, self.payload_on_time, self.payload_off_time)

    @property
    def counts_per_rev(self) -> float:
        """Encoder counts per wheel revolution."""
        return self.encoder_ppr * self.encoder_quadrature * self.gear_ratio


def chassis(p: Pioneer3Body, wheel_mass: float = WHEEL_MASS,
            wheel_spin_inertia: float = WHEEL_SPIN_INERTIA) -> tuple[float, float, float, float]:
    """
    ``(m_c, x_c, I_t, J_c)``: the chassis' mass, CM ahead of the axle and yaw inertia.

    Chosen so that chassis plus wheels have ``pioneer3``'s mass properties: mass
    ``base_mass``, CM ``cm_offset`` ahead of the axle, yaw inertia ``base_inertia`` about it
    (``I_t``: a wheel's inertia about a diameter, a thin disc's ``I_spin / 2``).
    """
    m, d, mw = p.base_mass, p.cm_offset, wheel_mass
    m_c = m - 2.0 * mw
    x_c = m * d / m_c                              # the wheels sit on the axle
    i_t = 0.5 * wheel_spin_inertia
    wheels = 2.0 * (i_t + mw * (0.25 * p.track_width ** 2 + d * d))
    return m_c, x_c, i_t, p.base_inertia - m_c * (x_c - d) ** 2 - wheels


def body_urdf(name: str, p: Pioneer3Body, wheel_mass: float | None = WHEEL_MASS,
              wheel_spin_inertia: float = WHEEL_SPIN_INERTIA,
              casters=CASTER_POSITIONS, caster_radius: float = CASTER_RADIUS,
              mujoco: bool = False) -> str:
    """
    Return the robot of body ``p`` as URDF (:func:`~asrc_ros.core.plants.urdf.wheeled`).

    ``wheel_mass`` None, or a split :func:`chassis` cannot make (a CM beyond
    :data:`CM_OFFSET_MAX`): the whole body in ``base_link``, the wheels massless.
    """
    split = chassis(p, wheel_mass, wheel_spin_inertia) \
        if wheel_mass is not None and abs(p.cm_offset) <= CM_OFFSET_MAX else None
    if split is not None and split[0] > 0.0 and split[3] > 0.0:
        m_c, x_c, i_t, j_c = split
        body = (m_c, (x_c, 0.0, 0.05), (j_c, j_c, j_c))
        wheel = (wheel_mass, (0.0, 0.0, 0.0), (i_t, wheel_spin_inertia, i_t))
    else:
        body = (p.base_mass, (p.cm_offset, 0.0, 0.05), (p.base_inertia,) * 3)
        wheel = None
    robot = wheeled(name, p.joints, p.wheel_radius, p.track_width, body, wheel, casters,
                    min(caster_radius, p.wheel_radius), DECK_HEIGHT)
    return document(robot, mujoco)
