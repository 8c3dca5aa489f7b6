# ASMC: the paper's baseline, eq. (asmc 1), with its gains (Section III-A): s = e_f,
# K_bar = 10, K(t0) = 35, epsilon = 0.5. The paper gives no beta for ASMC; 0.1 as ASRC's.
/**/asrc_controller:
  ros__parameters:
    controller: asmc
    rate_hz: 50.0
    # The paper's torque is a command unit: the law commands in it, the wire carries N m
    # (docs/calibration.md, 'Calibration'); the motors' limit, 3.0 N m (config/pioneer3.yaml).
    command_units_per_nm: 300.0
    torque_limit: [3.0]
    asmc:
      Omega: [1.0]           # s = e_f = e_dot + e
      K_bar: 10.0
      K0: 35.0
      epsilon: 0.5
      beta: 0.1
    trajectory:
      kind: circle           # theta_r^d = 4t + pi/10, theta_l^d = 3t + pi/10
      circle_rates: [4.0, 3.0]
      offset: [0.3141592653589793, 0.3141592653589793]
