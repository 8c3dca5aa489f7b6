"""Command-line tools of asrc_ros (thin wrappers over :mod:`asrc_ros.core`)."""
