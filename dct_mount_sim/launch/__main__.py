"""``python -m dct_mount_sim.launch SCENARIO [options]``: see :mod:`dct_mount_sim.launch.cli_glue`."""

import sys

from .cli_glue import main

sys.exit(main())
