"""``python -m vsg_sim.experiments``: kept for the documented command; the parser is :mod:`vsg_sim.cli.experiments`."""

import sys

from vsg_sim.cli.main import main as _vsg_sim

if __name__ == "__main__":
    sys.exit(_vsg_sim(["experiments", *sys.argv[1:]]))  # checks --out before importing torch
