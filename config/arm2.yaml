# A planar two-link arm in the vertical plane (node asrc_simulator, plant: arm2) under the
# general ASRC law (node asrc_controller): the paper's theory with C(q, q_dot) != 0, gravity
# and friction, which the wheeled robot (C = 0) never exercises. Run it with
#   asrc_run --params-file config/arm2.yaml --json
#   asrc_experiment --params-file arm2              # the same two nodes over DDS, lockstep
#
# The plant: the Pelican prototype of Kelly, Santibanez and Loria, "Control of Robot
# Manipulators in Joint Space", Springer 2005, ch. 5 (Table 5.1: lengths, masses, centres of
# mass, inertias; Table 5.2 / Section 5.3: friction; its motors' torque limits). q_1 is the
# shoulder from the downward vertical, q_2 the elbow relative to link 1 (the book's
# convention). These are the defaults built into the code (asrc_ros.core.arm.Arm2Params); a
# test keeps the two equal. M(q) has eigenvalues in [0.0109, 0.361] kg m^2 without the
# payload, [0.0282, 0.513] with it: the elbow is 33 times lighter than the shoulder.
/**/asrc_simulator:
  ros__parameters:
    plant: arm2
    rate_hz: 1000.0            # joint_states at 1 kHz, a manipulator's servo rate
    arm2:
      joints: [shoulder_joint, elbow_joint]
      link_lengths: [0.26, 0.26]          # l1, l2 [m]
      link_masses: [6.5225, 2.0458]       # m1, m2 [kg]
      com_distances: [0.0983, 0.0229]     # lc1, lc2 [m]
      link_inertias: [0.1213, 0.0116]     # I1, I2 about each centre of mass [kg m^2]
      viscous_friction: [2.288, 0.175]    # [N m s/rad] (the book's identified values)
      coulomb_friction: [7.17, 1.734]     # [N m]
      friction_smoothing_velocity: 0.01   # tanh width through zero [rad/s]
      torque_limit_nm: [150.0, 15.0]      # the direct-drive motors' limits [N m]
      # a bounded disturbance d_s (assumed): A sin(2 pi f t) on the shoulder, cos on the elbow
      disturbance_amplitude: [0.5, 0.1]   # [N m]
      disturbance_frequency: [0.5, 0.3]   # [Hz]
      # the payload: 0.5 kg picked at the tip at 5 s, held 5 s, put down 5 s, and so on (as
      # the robot's 3.5 kg): M, C and g change at each switch
      payload_mass: 0.5                   # [kg]
      payload_first_on: 5.0               # [s]
      payload_on_time: 5.0                # [s]
      payload_off_time: 5.0               # [s]
      # Encoders (assumed; the book gives none): 18-bit absolute joint encoders, rates from
      # count differences over the last 1 ms period (24 mrad/s resolution).
      encoder_counts: 262144
      velocity_window: 0.001              # [s]
      integration_rate_hz: 4000.0         # RK4, four steps per 1 ms control period

# The general law: Y = [1, ||xi||, ||xi||^2], eqs. (input), (rho), (gain 11) - (init). In the
# arm's own units (N m, command_units_per_nm 1). Calibrated on this plant (docs/calibration.md,
# 'The two-link arm'): the sampled loop holds while (rho_hat / varpi + g) T / lambda_min(M) < 2, that is
# rho_hat / varpi < 21.8 at 1 ms (g ~ 1, the elbow's G); the projection bounds keep
# rho_hat(||xi|| = varpi) within 4.8, k = 16 at varpi = 0.3. G = diag(100, 1) carries the
# shoulder's gravity (up to 14.5 N m with the payload) on the PD part; Omega = 10 I.
/**/asrc_controller:
  ros__parameters:
    controller: asrc
    rate_hz: 1000.0
    joints: [shoulder_joint, elbow_joint]
    joint_labels: ['1', '2']              # q_1, tau_2 ... in ~/state
    command_units_per_nm: 1.0
    torque_limit: [150.0, 15.0]
    asrc:
      structure: general
      G: [100.0, 1.0]                     # diagonal
      Omega: [10.0]                       # 10 I
      varpi: 0.3
      theta_hat0: [1.0, 1.0, 1.0]
      theta_hat_max: [2.0, 2.0, 2.0]
      gamma0: 1.0
      gamma_max: 2.0
      alpha: [10.0, 10.0, 10.0]           # as the paper's robot
      alpha3: 10.0
      beta: 0.1
      varsigma: 10.0
    trajectory:
      kind: sinusoid                      # q^d_i = amplitude_i (1 - cos(2 pi f_i t)), from rest
      offset: [0.0, 0.0]                  # hanging down
      sinusoid_amplitude: [0.6, 0.8]      # [rad]: the shoulder to 69 deg, the elbow to 92 deg
      sinusoid_frequency: [0.2, 0.3]      # [Hz]
