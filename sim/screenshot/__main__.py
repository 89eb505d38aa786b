"""``python -m workcycle.sim.screenshot``."""

import sys

from workcycle.sim.screenshot.cli import main

sys.exit(main())
