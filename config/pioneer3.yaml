# Default plant profile of the simulated Pioneer 3 (node asrc_simulator).
#
# Units are SI with torques in N m at the wheel (REP 103, as on the wire). The controller's law
# commands in the paper's units and divides by its command_units_per_nm (config/asrc1.yaml).
# These are the defaults built into the code (asrc_ros.core.plant.PlantParams); a test keeps
# the two equal. The key /**/asrc_simulator matches the node in any namespace. Load it with
#   asrc_run --params-file config/pioneer3.yaml --params-file config/asrc1.yaml
#   ros2 run asrc_ros asrc_simulator --ros-args --params-file config/pioneer3.yaml
#
# Assumptions of this profile:
# - The paper's reduced-order model, eq. (sys w2), is the truth: no motor electrics, no
#   velocity loop in the robot's firmware, wheels act as torque sources.
# - The paper's torque is a command unit, not N m at the wheel (the controller's
#   command_units_per_nm = 300 maps it; docs/calibration.md, 'Calibration'): with it M_R has eigenvalues
#   of about 16.3 and 14.0 kg m^2 in command units (bare robot), up to 21.5 with the payload.
# - The payload sits on the centre line of the deck, so the model's symmetric M_R still holds.
/**/asrc_simulator:
  ros__parameters:
    plant: pioneer3
    pioneer3:
      joints: [right_wheel_joint, left_wheel_joint]
      # Geometry: the manufacturer's values the paper uses (Section III-A).
      wheel_radius: 0.097          # r_w [m]
      track_width: 0.381           # b [m]
      cm_offset: 0.02              # d [m], CM of the bare robot ahead of the axle midpoint

      # Mass: Pioneer 3-DX data sheet, 9 kg; yaw inertia of a uniform 0.455 m x 0.381 m box,
      # m (a^2 + b^2) / 12 = 0.264 kg m^2. I_bar of eq. (new m) is derived from these so that
      # M_R equals the rigid body's kinetic energy (asrc_ros.core.plant.mass_properties).
      base_mass: 9.0               # [kg]
      base_inertia: 0.264          # about the CM [kg m^2]
      # I_w: a 0.4 kg, 0.195 m wheel (0.002 kg m^2) plus a ~7e-6 kg m^2 motor rotor seen through
      # the 38.3:1 gearhead (38.3^2 x 7e-6 = 0.010 kg m^2).
      wheel_inertia: 0.012         # [kg m^2]

      # Motor saturation: the drive delivers at most this wheel torque; a command beyond it is
      # clipped (and counted). From the P3-DX data sheet: it climbs a 25 % grade (14.0 deg)
      # carrying its 17 kg payload, so each of the two 12 V gearmotors (38.3:1) sustains at
      # least (9 + 17) kg x 9.81 m/s^2 x sin(14.0 deg) / 2 x 0.0975 m = 3.0 N m at the wheel.
      # No motor curve is modelled (no back-EMF, no current limit): 3.0 N m is the flat limit.
      # The controller's torque_limit is the same 3.0 N m (900 of the paper's units). The
      # paper's runs command at most 212 units per wheel (0.71 N m), far below it.
      torque_limit_nm: 3.0         # [N m] per wheel

      # Friction per wheel, f(w) = c_v w + (F_c + F_s exp(-(w/v_s)^2)) tanh(w / v_eps).
      # At the paper's circle, (4, 3) rad/s, this is 0.18 / 0.16 N m (54 / 48 units): a drag of
      # about 0.04 of the robot's weight (rolling resistance plus gearbox losses), and a steady
      # command of ~72 units, the order of the paper's RMS |tau| (67 - 90 Nm, Table 3).
      viscous_friction: 0.02       # c_v [N m s/rad]
      coulomb_friction: 0.1        # F_c [N m], bare robot; scales with the robot's weight
      stribeck_friction: 0.007     # F_s [N m], extra breakaway friction at rest
      stribeck_velocity: 0.1       # v_s [rad/s]
      friction_smoothing_velocity: 0.01   # v_eps [rad/s]: smooth through zero

      # Longitudinal slip: about 1 % at cruise, the odometry drift of rubber wheels on a floor.
      slip_ratio: 0.005            # at zero torque
      slip_per_nm: 0.02            # per N m of wheel torque
      slip_max: 0.2

      # Bounded disturbance d_s: 0.007 N m (2.1 units), slow, different on each wheel.
      disturbance_amplitude: [0.007, 0.007]   # [N m] right, left
      disturbance_frequency: [0.5, 0.3]     # [Hz]: right A sin(2 pi f t), left A cos(2 pi f t)

      # The paper's dynamic payload: 3.5 kg added for 5 s and removed for 5 s, periodically, at
      # different places on the platform. First added at 5 s, after the start-up transient.
      payload_mass: 3.5            # [kg]
      payload_inertia: 0.03        # a 0.25 m x 0.2 m box about its CM [kg m^2]
      payload_first_on: 5.0        # [s]
      payload_on_time: 5.0         # [s]
      payload_off_time: 5.0        # [s]
      payload_positions: [0.1, -0.12, 0.0, 0.15, -0.05]   # [m ahead of the axle], in turn

      # Encoders: 500-line quadrature encoders (the paper) on the motors, behind the 38.3:1
      # gearhead: 76,600 counts per wheel turn, velocity resolution 4.1 mrad/s at 20 ms.
      # The firmware's rate is the count difference over its velocity window: the last 20 ms
      # period when read at 50 Hz (read faster, a 1 ms difference would be 40 times noisier).
      velocity_window: 0.02        # [s]
      encoder_ppr: 500
      encoder_quadrature: 4
      gear_ratio: 38.3

      # Fixed-step RK4; the command is held for each 20 ms control period.
      integration_rate_hz: 1000.0

      # The paper's C_R = 0 (false), or the exact reduced dynamics of a CM off the axle, with
      # C_R(q_dot) in m d phi_dot (Fierro and Lewis; true: the Python loop, docs/calibration.md).
      velocity_coupling: false
