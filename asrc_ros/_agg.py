"""Imported by the figures' server (:mod:`asrc_ros.drawing`) before it forks its workers."""

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot  # noqa: E402

# the first text's fonts and the mathtext grammar, built once here and not in every worker
_figure = matplotlib.pyplot.figure(figsize=(1, 1))
_figure.text(0.5, 0.5, r'$\|s\|$ 0.1')
_figure.canvas.draw()
matplotlib.pyplot.close(_figure)
