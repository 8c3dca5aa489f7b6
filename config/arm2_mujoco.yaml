# The two-link arm in MuJoCo (node asrc_simulator, plant: arm2_mujoco): arm2's links on two
# hinges in the vertical plane, the simulator's parameters only. After arm2.yaml, for its law:
#   asrc_run --params-file config/arm2.yaml --params-file config/arm2_mujoco.yaml
# These are the defaults built into the code (asrc_ros.core.mujoco_plants.Arm2MujocoParams,
# arm2's field for field; config/arm2.yaml gives their sources); a test keeps the two equal.
# Without friction and d_s, MuJoCo's arm is arm2 to the integrator's accuracy (a test).
/**/asrc_simulator:
  ros__parameters:
    plant: arm2_mujoco
    rate_hz: 1000.0
    arm2_mujoco:
      joints: [shoulder_joint, elbow_joint]
      link_lengths: [0.26, 0.26]
      link_masses: [6.5225, 2.0458]
      com_distances: [0.0983, 0.0229]
      link_inertias: [0.1213, 0.0116]
      viscous_friction: [2.288, 0.175]    # joint torques, held over each integration step
      coulomb_friction: [7.17, 1.734]
      friction_smoothing_velocity: 0.01
      torque_limit_nm: [150.0, 15.0]
      disturbance_amplitude: [0.5, 0.1]
      disturbance_frequency: [0.5, 0.3]
      payload_mass: 0.5                   # a point mass at the tip, switched on arm2's timer
      payload_first_on: 5.0
      payload_on_time: 5.0
      payload_off_time: 5.0
      encoder_counts: 262144
      velocity_window: 0.001
      integration_rate_hz: 4000.0
