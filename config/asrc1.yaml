# ASRC1: the paper's ASRC gains (Section III-A), initial gains 20.
# The wheeled robot has C_R = 0, so the special-case law applies: eqs. (input), (rho1) - (init 1).
/**/asrc_controller:
  ros__parameters:
    controller: asrc
    rate_hz: 50.0            # 20 ms sampling interval
    # The paper's torque is a command unit: the law commands in it, the wire carries N m
    # (docs/calibration.md, 'Calibration'); the motors' limit, 3.0 N m (config/pioneer3.yaml).
    command_units_per_nm: 300.0
    torque_limit: [3.0]
    asrc:
      structure: special
      G: [1.0]               # G = I
      Omega: [1.0]           # Omega = I
      varpi: 0.5
      theta_hat0: [20.0, 20.0]   # theta_hat_i(t0)
      gamma0: 20.0             # gamma(t0)
      alpha: [10.0, 10.0]    # alpha_0, alpha_1
      alpha3: 10.0
      beta: 0.1
      varsigma: 10.0
    trajectory:
      kind: circle           # theta_r^d = 4t + pi/10, theta_l^d = 3t + pi/10
      circle_rates: [4.0, 3.0]
      offset: [0.3141592653589793, 0.3141592653589793]
