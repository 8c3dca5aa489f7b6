"""``python -m asrc_ros.core.prebuild [--force]``: the core's kernels built ahead of time.

``scripts/venv.sh`` runs it at every set-up: it builds the twins (:mod:`.aot`) of the kernels
whose source changed, and checks the others in a fraction of a second.
"""

import sys

from . import aot, fastloop, odometry, plant  # noqa: F401  (the modules that define kernels)
from .kernels import Kernel

if __name__ == '__main__':
    sys.exit(aot.main(list(Kernel.instances), fastloop.warm, '--force' in sys.argv[1:]))
