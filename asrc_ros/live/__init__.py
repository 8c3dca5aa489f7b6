"""
The live view: the derived channels of a running robot, for Foxglove and for the bags.

:mod:`~asrc_ros.live.derive` turns the recorded topics' CDR bytes into the contract's
``live/*`` messages (``asrc_live`` serves them, ``asrc_recorder`` writes them);
:mod:`~asrc_ros.live.schemas` defines their types; :mod:`~asrc_ros.live.server` is the
Foxglove WebSocket server of ``asrc_live``, the one module that imports ``foxglove``. Nothing
here imports rclpy.
"""
