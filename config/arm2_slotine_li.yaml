# The two-link arm (config/arm2.yaml: the plant) under Slotine-Li adaptive control (IJRR
# 1987; "Applied Nonlinear Control" ch. 9), a baseline beside ASRC and ASMC:
#   s = e_dot + Lambda e, tau = Y(q, q_dot, q_dot_r, q_ddot_r) theta_hat - K_D s,
#   theta_hat_dot = -Gamma Y^T s, theta_hat projected onto [theta_hat_min, theta_hat_max]
# with the arm's regressor: theta = [th1, th2, th3, k1, k2, f_v1, f_v2, f_c1, f_c2]
# (M, C and g of asrc_ros/core/arm.py; viscous and Coulomb friction per joint), learned from
# zero. The true values: [0.335, 0.0122, 0.0127, 11.51, 0.460, 2.288, 0.175, 7.17, 1.734]
# (0.403, 0.046, 0.046, 12.78, 1.735 for the first five with the 0.5 kg payload). Run:
#   asrc_run --params-file config/arm2_slotine_li.yaml --json
# K_D: the 1 ms loop holds while K_D T / lambda(M) < 2, 21.8 on the elbow (docs/calibration.md).
/**/asrc_simulator:
  ros__parameters:
    plant: arm2                           # the defaults of config/arm2.yaml
    rate_hz: 1000.0

/**/asrc_controller:
  ros__parameters:
    controller: slotine_li
    rate_hz: 1000.0
    joints: [shoulder_joint, elbow_joint]
    joint_labels: ['1', '2']
    command_units_per_nm: 1.0
    torque_limit: [150.0, 15.0]
    slotine_li:
      regressor: arm2
      Lambda: [10.0]
      K_D: [50.0, 5.0]
      Gamma: [5.0, 5.0, 5.0, 100.0, 100.0, 20.0, 20.0, 100.0, 100.0]
      theta_hat0: [0.0]
      theta_hat_min: [0.0]
      theta_hat_max: [1.0, 0.2, 0.2, 20.0, 5.0, 5.0, 1.0, 15.0, 4.0]
      coulomb_velocity: 0.05
    trajectory:
      kind: sinusoid
      offset: [0.0, 0.0]
      sinusoid_amplitude: [0.6, 0.8]
      sinusoid_frequency: [0.2, 0.3]
