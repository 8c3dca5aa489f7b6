# The Pioneer 3-DX in MuJoCo (node asrc_simulator, plant: pioneer3_mujoco): contact physics
# behind the same nodes. The simulator's parameters only, so it combines with any law's file:
#   asrc_run --params-file config/pioneer3_mujoco.yaml --params-file config/asrc1.yaml
#   asrc_experiment --params-file pioneer3_mujoco --params-file asmc     # over DDS, lockstep
#
# These are the defaults built into the code (asrc_ros.core.mujoco_plants.Pioneer3MujocoParams);
# a test keeps the two equal. The mass properties, friction, disturbance, payload schedule,
# encoders and motor limit are pioneer3's defaults (config/pioneer3.yaml gives their sources),
# so the two plants are comparable; the MJCF is generated from these values.
#
# What differs from pioneer3: the dynamics are MuJoCo's (a chassis on a free joint, two wheels
# on hinges, RK4 at integration_rate_hz), the wheels roll on the floor in frictional contact
# (Coulomb friction floor_friction, elliptic cones): slip comes out of the contact, there is
# no slip model, and C_R(q_dot) != 0 (the CM is off the axle) comes out of the rigid body.
/**/asrc_simulator:
  ros__parameters:
    plant: pioneer3_mujoco
    pioneer3_mujoco:
      joints: [right_wheel_joint, left_wheel_joint]
      wheel_radius: 0.097          # r_w [m], the paper's (the data sheet: 0.0975)
      track_width: 0.381           # b [m]
      cm_offset: 0.02              # d [m], CM of the bare robot ahead of the axle midpoint
      base_mass: 9.0               # [kg], chassis and both wheels
      base_inertia: 0.264          # yaw, about the CM [kg m^2]
      wheel_inertia: 0.012         # I_w about the axle: the wheel's and the rotor's [kg m^2]
      wheel_mass: 0.4              # each drive wheel, part of base_mass [kg]
      wheel_spin_inertia: 0.002    # the wheel's own share of I_w; the rest is armature
      # Ball casters, frictionless (a swivel caster's wheel turns freely): the P3-DX's rear
      # caster, and one in front, as the CM ahead of the axle (d > 0) would tip the robot.
      caster_positions: [-0.2, 0.2]   # [m ahead of the axle]
      caster_radius: 0.04          # [m]
      floor_friction: 1.0          # sliding friction coefficient, rubber on concrete
      contact_time_constant: 0.005 # MuJoCo's solref [s]: the wheels sink 0.09 mm at rest
      torque_limit_nm: 3.0         # motor saturation per wheel [N m]
      # drivetrain friction per wheel, a joint torque: pioneer3's formula and values
      viscous_friction: 0.02
      coulomb_friction: 0.1        # scaled by the robot's weight, as pioneer3's
      stribeck_friction: 0.007
      stribeck_velocity: 0.1
      friction_smoothing_velocity: 0.01
      disturbance_amplitude: [0.007, 0.007]   # d_s [N m], a joint torque
      disturbance_frequency: [0.5, 0.3]     # [Hz]
      # the payload: a body on the deck whose mass and position switch on pioneer3's timer
      payload_mass: 3.5
      payload_inertia: 0.03
      payload_first_on: 5.0
      payload_on_time: 5.0
      payload_off_time: 5.0
      payload_positions: [0.1, -0.12, 0.0, 0.15, -0.05]
      velocity_window: 0.02
      encoder_ppr: 500
      encoder_quadrature: 4
      gear_ratio: 38.3
      integration_rate_hz: 1000.0  # MuJoCo's RK4, the command held for each period
