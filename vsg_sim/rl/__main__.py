"""``python -m vsg_sim.rl``: the parser is :mod:`vsg_sim.cli.rl`."""

import sys

from vsg_sim.cli.rl import main

if __name__ == "__main__":
    sys.exit(main())
