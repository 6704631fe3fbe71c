"""``python -m vsg_sim.train``: kept for the documented command; the parser is :mod:`vsg_sim.cli.train`."""

import sys

from vsg_sim.cli.main import main as _vsg_sim

if __name__ == "__main__":
    sys.exit(_vsg_sim(["train", *sys.argv[1:]]))  # checks --out before importing torch
