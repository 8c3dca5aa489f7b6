# Slotine-Li adaptive control (J.-J. E. Slotine, W. Li, IJRR 1987; "Applied Nonlinear
# Control" ch. 9) on the paper's wheeled robot, a baseline beside ASRC and ASMC:
#   s = e_dot + Lambda e, tau = Y theta_hat - K_D s, theta_hat_dot = -Gamma Y^T s
# with the reduced model's regressor (C = 0, M_R constant symmetric, viscous and Coulomb
# friction): theta = [m11, m12, m22, f_v, f_c] in the paper's torque units (docs/calibration.md,
# 'Slotine-Li'). Combines with config/pioneer3.yaml as config/asmc.yaml does; alone:
#   asrc_run --params-file config/slotine_li.yaml --json
/**/asrc_controller:
  ros__parameters:
    controller: slotine_li
    rate_hz: 50.0
    # The paper's torque is a command unit: the law commands in it, the wire carries N m
    # (docs/calibration.md, 'Calibration'); the motors' limit, 3.0 N m (config/pioneer3.yaml).
    command_units_per_nm: 300.0
    torque_limit: [3.0]
    slotine_li:
      regressor: robot
      Lambda: [5.0]
      K_D: [150.0]
      Gamma: [10.0, 10.0, 10.0, 10.0, 10.0]
      theta_hat0: [0.0]
      theta_hat_min: [0.0, -50.0, 0.0, 0.0, 0.0]
      theta_hat_max: [100.0, 50.0, 100.0, 50.0, 100.0]
    trajectory:
      kind: circle           # theta_r^d = 4t + pi/10, theta_l^d = 3t + pi/10
      circle_rates: [4.0, 3.0]
      offset: [0.3141592653589793, 0.3141592653589793]
