"""Sweeps, Monte Carlo robustness and tuning on the headless loop (``asrc_sweep``), no ROS."""
