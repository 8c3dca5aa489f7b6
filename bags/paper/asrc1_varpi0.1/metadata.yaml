rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    asrc_ros.log_time: sim
    asrc_ros.parameters: "asrc_controller:\n  ros__parameters:\n    asmc.K0: 35.0\n\
      \    asmc.K_bar: 10.0\n    asmc.K_max: 350.0\n    asmc.Omega:\n    - 1.0\n \
      \   asmc.beta: 0.1\n    asmc.epsilon: 0.5\n    asrc.G:\n    - 1.0\n    asrc.Omega:\n\
      \    - 1.0\n    asrc.alpha:\n    - 10.0\n    - 10.0\n    asrc.alpha3: 10.0\n\
      \    asrc.beta: 0.1\n    asrc.gamma0: 20.0\n    asrc.gamma_max: 100.0\n    asrc.structure:
      special\n    asrc.theta_hat0:\n    - 20.0\n    - 20.0\n    asrc.theta_hat_max:\n\
      \    - 150.0\n    asrc.varpi: 0.1\n    asrc.varsigma: 10.0\n    autostart: true\n\
      \    cm_offset: 0.02\n    cmd_vel.max_wheel_acceleration: 10.0\n    cmd_vel.stamped:
      true\n    cmd_vel.timeout: 0.5\n    command_units_per_nm: 300.0\n    controller:
      asrc\n    diagnostics.rate_hz: 1.0\n    diagnostics.window: 5.0\n    joint_labels:\n\
      \    - r\n    - l\n    joints:\n    - right_wheel_joint\n    - left_wheel_joint\n\
      \    left_wheel_names:\n    - left_wheel_joint\n    max_joint_jump: 0.5\n  \
      \  monitor_rate_hz: 0.0\n    pid.i_clamp:\n    - 60.0\n    pid.kd:\n    - 60.0\n\
      \    pid.ki:\n    - 30.0\n    pid.kp:\n    - 150.0\n    preview.enabled: true\n\
      \    preview.horizon: 10.0\n    preview.params_file: ''\n    preview.plant:
      ''\n    publish_on: joint_state\n    rate_hz: 50.0\n    reanchor_time: 1.0\n\
      \    reference: internal\n    right_wheel_names:\n    - right_wheel_joint\n\
      \    sensor_timeout: 0.1\n    slotine_li.Gamma:\n    - 10.0\n    slotine_li.K_D:\n\
      \    - 60.0\n    slotine_li.Lambda:\n    - 2.0\n    slotine_li.coulomb_velocity:
      0.05\n    slotine_li.regressor: robot\n    slotine_li.theta_hat0:\n    - 0.0\n\
      \    slotine_li.theta_hat_max:\n    - 1000.0\n    slotine_li.theta_hat_min:\n\
      \    - -1000.0\n    start_type_description_service: true\n    torque_limit:\n\
      \    - 3.0\n    trajectory.circle_rates:\n    - 4.0\n    - 3.0\n    trajectory.kind:
      circle\n    trajectory.lawnmower_leg_time: 6.0\n    trajectory.lawnmower_ramp_time:
      0.5\n    trajectory.lawnmower_rate: 3.0\n    trajectory.lawnmower_turn_time:
      3.0\n    trajectory.offset:\n    - 0.3141592653589793\n    - 0.3141592653589793\n\
      \    trajectory.sinusoid_amplitude:\n    - 0.6\n    - 0.8\n    trajectory.sinusoid_frequency:\n\
      \    - 0.2\n    - 0.3\n    trajectory.straight_rate: 3.0\n    use_sim_time:
      false\n    wheel_radius: 0.097\n    wheel_separation: 0.381\nasrc_simulator:\n\
      \  ros__parameters:\n    arm2.com_distances:\n    - 0.0983\n    - 0.0229\n \
      \   arm2.coulomb_friction:\n    - 7.17\n    - 1.734\n    arm2.disturbance_amplitude:\n\
      \    - 0.5\n    - 0.1\n    arm2.disturbance_frequency:\n    - 0.5\n    - 0.3\n\
      \    arm2.encoder_counts: 262144\n    arm2.friction_smoothing_velocity: 0.01\n\
      \    arm2.integration_rate_hz: 4000.0\n    arm2.joints:\n    - shoulder_joint\n\
      \    - elbow_joint\n    arm2.link_inertias:\n    - 0.1213\n    - 0.0116\n  \
      \  arm2.link_lengths:\n    - 0.26\n    - 0.26\n    arm2.link_masses:\n    -
      6.5225\n    - 2.0458\n    arm2.payload_first_on: 5.0\n    arm2.payload_mass:
      0.5\n    arm2.payload_off_time: 5.0\n    arm2.payload_on_time: 5.0\n    arm2.torque_limit_nm:\n\
      \    - 150.0\n    - 15.0\n    arm2.velocity_window: 0.001\n    arm2.viscous_friction:\n\
      \    - 2.288\n    - 0.175\n    arm2_mujoco.com_distances:\n    - 0.0983\n  \
      \  - 0.0229\n    arm2_mujoco.coulomb_friction:\n    - 7.17\n    - 1.734\n  \
      \  arm2_mujoco.disturbance_amplitude:\n    - 0.5\n    - 0.1\n    arm2_mujoco.disturbance_frequency:\n\
      \    - 0.5\n    - 0.3\n    arm2_mujoco.encoder_counts: 262144\n    arm2_mujoco.friction_smoothing_velocity:
      0.01\n    arm2_mujoco.integration_rate_hz: 4000.0\n    arm2_mujoco.joints:\n\
      \    - shoulder_joint\n    - elbow_joint\n    arm2_mujoco.link_inertias:\n \
      \   - 0.1213\n    - 0.0116\n    arm2_mujoco.link_lengths:\n    - 0.26\n    -
      0.26\n    arm2_mujoco.link_masses:\n    - 6.5225\n    - 2.0458\n    arm2_mujoco.payload_first_on:
      5.0\n    arm2_mujoco.payload_mass: 0.5\n    arm2_mujoco.payload_off_time: 5.0\n\
      \    arm2_mujoco.payload_on_time: 5.0\n    arm2_mujoco.torque_limit_nm:\n  \
      \  - 150.0\n    - 15.0\n    arm2_mujoco.velocity_window: 0.001\n    arm2_mujoco.viscous_friction:\n\
      \    - 2.288\n    - 0.175\n    base_frame: base_link\n    command_joints: []\n\
      \    command_timeout: 0.2\n    duration: 60.0\n    joint_state_names: []\n \
      \   lockstep: true\n    lockstep_timeout: 1.0\n    monitor_rate_hz: 0.0\n  \
      \  odom_frame: odom\n    path_length: 600\n    pioneer3.base_inertia: 0.264\n\
      \    pioneer3.base_mass: 9.0\n    pioneer3.cm_offset: 0.02\n    pioneer3.coulomb_friction:
      0.1\n    pioneer3.disturbance_amplitude:\n    - 0.007\n    - 0.007\n    pioneer3.disturbance_frequency:\n\
      \    - 0.5\n    - 0.3\n    pioneer3.encoder_ppr: 500\n    pioneer3.encoder_quadrature:
      4\n    pioneer3.friction_smoothing_velocity: 0.01\n    pioneer3.gear_ratio:
      38.3\n    pioneer3.integration_rate_hz: 1000.0\n    pioneer3.joints:\n    -
      right_wheel_joint\n    - left_wheel_joint\n    pioneer3.payload_first_on: 5.0\n\
      \    pioneer3.payload_inertia: 0.03\n    pioneer3.payload_mass: 3.5\n    pioneer3.payload_off_time:
      5.0\n    pioneer3.payload_on_time: 5.0\n    pioneer3.payload_positions:\n  \
      \  - 0.1\n    - -0.12\n    - 0.0\n    - 0.15\n    - -0.05\n    pioneer3.slip_max:
      0.2\n    pioneer3.slip_per_nm: 0.02\n    pioneer3.slip_ratio: 0.005\n    pioneer3.stribeck_friction:
      0.007\n    pioneer3.stribeck_velocity: 0.1\n    pioneer3.torque_limit_nm: 3.0\n\
      \    pioneer3.track_width: 0.381\n    pioneer3.velocity_coupling: false\n  \
      \  pioneer3.velocity_window: 0.02\n    pioneer3.viscous_friction: 0.02\n   \
      \ pioneer3.wheel_inertia: 0.012\n    pioneer3.wheel_radius: 0.097\n    pioneer3_mujoco.base_inertia:
      0.264\n    pioneer3_mujoco.base_mass: 9.0\n    pioneer3_mujoco.caster_positions:\n\
      \    - -0.2\n    - 0.2\n    pioneer3_mujoco.caster_radius: 0.04\n    pioneer3_mujoco.cm_offset:
      0.02\n    pioneer3_mujoco.contact_time_constant: 0.005\n    pioneer3_mujoco.coulomb_friction:
      0.1\n    pioneer3_mujoco.disturbance_amplitude:\n    - 0.007\n    - 0.007\n\
      \    pioneer3_mujoco.disturbance_frequency:\n    - 0.5\n    - 0.3\n    pioneer3_mujoco.encoder_ppr:
      500\n    pioneer3_mujoco.encoder_quadrature: 4\n    pioneer3_mujoco.floor_friction:
      1.0\n    pioneer3_mujoco.friction_smoothing_velocity: 0.01\n    pioneer3_mujoco.gear_ratio:
      38.3\n    pioneer3_mujoco.integration_rate_hz: 1000.0\n    pioneer3_mujoco.joints:\n\
      \    - right_wheel_joint\n    - left_wheel_joint\n    pioneer3_mujoco.payload_first_on:
      5.0\n    pioneer3_mujoco.payload_inertia: 0.03\n    pioneer3_mujoco.payload_mass:
      3.5\n    pioneer3_mujoco.payload_off_time: 5.0\n    pioneer3_mujoco.payload_on_time:
      5.0\n    pioneer3_mujoco.payload_positions:\n    - 0.1\n    - -0.12\n    - 0.0\n\
      \    - 0.15\n    - -0.05\n    pioneer3_mujoco.stribeck_friction: 0.007\n   \
      \ pioneer3_mujoco.stribeck_velocity: 0.1\n    pioneer3_mujoco.torque_limit_nm:
      3.0\n    pioneer3_mujoco.track_width: 0.381\n    pioneer3_mujoco.velocity_window:
      0.02\n    pioneer3_mujoco.viscous_friction: 0.02\n    pioneer3_mujoco.wheel_inertia:
      0.012\n    pioneer3_mujoco.wheel_mass: 0.4\n    pioneer3_mujoco.wheel_radius:
      0.097\n    pioneer3_mujoco.wheel_spin_inertia: 0.002\n    plant: pioneer3\n\
      \    publish_clock: false\n    rate_hz: 50.0\n    start_type_description_service:
      true\n    use_sim_time: false\n    wait_for_subscribers: 3\n"
  duration:
    nanoseconds: 59980000000
  files:
  - duration:
      nanoseconds: 59980000000
    message_count: 33082
    path: asrc1_varpi0.1.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 33082
  relative_file_paths:
  - asrc1_varpi0.1.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 2
    topic_metadata:
      name: /parameter_events
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: rcl_interfaces/msg/ParameterEvent
      type_description_hash: 
        RIHS01_043e627780fcad87a22d225bc2a037361dba713fca6a6b9f4b869a5aa0393204
  - message_count: 1
    topic_metadata:
      name: /robot_description
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/String
      type_description_hash: 
        RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18
  - message_count: 0
    topic_metadata:
      name: /asrc_controller/preview/current
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 0
          sec: 1
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: nav_msgs/msg/Path
      type_description_hash: 
        RIHS01_1957a5bb3cee5da65c4e52e52b65a93df227efce4c20f8458b36e73066ca334b
  - message_count: 0
    topic_metadata:
      name: /asrc_controller/preview/candidate
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 0
          sec: 1
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: nav_msgs/msg/Path
      type_description_hash: 
        RIHS01_1957a5bb3cee5da65c4e52e52b65a93df227efce4c20f8458b36e73066ca334b
  - message_count: 3000
    topic_metadata:
      name: /joint_states
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 3000
    topic_metadata:
      name: /asrc_simulator/payload
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 3000
    topic_metadata:
      name: /odom
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 0
          sec: 1
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  - message_count: 3000
    topic_metadata:
      name: /ground_truth
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 0
          sec: 1
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  - message_count: 6000
    topic_metadata:
      name: /live/transforms
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: system_default
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: foxglove_msgs/msg/FrameTransforms
      type_description_hash: 
        RIHS01_315904b719ab379b8e3bc70505f544519c1df6e7daf394be91891cd73e165086
  - message_count: 3008
    topic_metadata:
      name: /wheel_torques
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64MultiArray
      type_description_hash: 
        RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
  - message_count: 3000
    topic_metadata:
      name: /asrc_controller/state
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 0
          sec: 1
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 71
    topic_metadata:
      name: /live/scene
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: system_default
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: foxglove_msgs/msg/SceneUpdate
      type_description_hash: 
        RIHS01_48c640ae3c3c25188e497ddea0ea11c2e189b50db3ef425f2c518d2355e5ff60
  - message_count: 3000
    topic_metadata:
      name: /live/tracking
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: system_default
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: asrc_ros/msg/Tracking
      type_description_hash: 
        RIHS01_95e1ec1b20c7e838789bafe13dd14d7207aa7820b3ad214f776ec899d9eba369
  - message_count: 3000
    topic_metadata:
      name: /live/law
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: system_default
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: asrc_ros/msg/LawSignals
      type_description_hash: 
        RIHS01_0c6c213feecabfa98feb4442c5a5a870369db37062b2251bbcf195cba0b0b6b5
  - message_count: 3000
    topic_metadata:
      name: /desired_joint_states
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: transient_local
        history: unknown
        lifespan:
          nsec: 0
          sec: 1
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  version: 9
