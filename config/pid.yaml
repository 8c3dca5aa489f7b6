# PID on each wheel, the practice the paper mentions. Tuned on the default plant profile for a
# well-damped 20 ms loop; anti-windup clamps the integral term.
/**/asrc_controller:
  ros__parameters:
    controller: pid
    rate_hz: 50.0
    # The paper's torque is a command unit: the law commands in it, the wire carries N m
    # (docs/calibration.md, 'Calibration'); the motors' limit, 3.0 N m (config/pioneer3.yaml).
    command_units_per_nm: 300.0
    torque_limit: [3.0]
    pid:
      kp: [150.0, 150.0]
      ki: [30.0, 30.0]
      kd: [60.0, 60.0]
      i_clamp: [60.0, 60.0]
    trajectory:
      kind: circle
      circle_rates: [4.0, 3.0]
      offset: [0.3141592653589793, 0.3141592653589793]
