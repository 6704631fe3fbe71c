"""``vsg-sim``: one console script for every command of the testbed.

::

    vsg-sim --version
    vsg-sim data stats [DIR] [--json]
    vsg-sim train --seed 0 --out runs/m.pt
    vsg-sim benchmark --quick

``vsg-sim COMMAND ARGS`` is the same as ``python -m vsg_sim.COMMAND ARGS``: the rest of the
command line goes to that command's own parser (``vsg-sim COMMAND --help`` lists its flags).
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from vsg_sim.runtime.out_lock import OutputKind

#: command -> (module with ``main(argv)``, one-line summary).
COMMANDS: dict[str, tuple[str, str]] = {
    "data": ("vsg_sim.cli.data", "generate, validate, summarise and label 3RScan-format data"),
    "train": ("vsg_sim.cli.train", "train a change-prediction model, write a checkpoint"),
    "evaluate": ("vsg_sim.cli.evaluate", "metrics of a checkpoint on a split"),
    "predict": ("vsg_sim.cli.predict", "a scan's per-object change probabilities"),
    "experiments": ("vsg_sim.cli.experiments", "the paper's tables, PR curves, reliability"),
    "benchmark": ("vsg_sim.cli.benchmark", "planners compared in the simulated robot"),
    "review": ("vsg_sim.cli.review", "review a Rerun recording headlessly"),
    "rl": ("vsg_sim.cli.rl", "train / evaluate the MaskablePPO baseline on the env"),
    "demo": ("vsg_sim.cli.demo", "the main job on the embedded default (make demo)"),
}


#: Commands whose modules import torch (seconds): their ``--out`` is checked first, by kind.
EARLY_OUTPUT_CHECK: dict[str, OutputKind] = {"train": "file", "experiments": "folder"}


def usage() -> str:
    width = max(len(c) for c in COMMANDS)
    rows = "\n".join(f"  {c:<{width}}  {summary}" for c, (_, summary) in COMMANDS.items())
    return (
        "usage: vsg-sim [--version] COMMAND [ARGS ...]\n\n"
        "The VSG active change detection testbed.\n\ncommands:\n"
        f"{rows}\n\n`vsg-sim COMMAND --help` shows the flags of a command."
    )


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print(usage())
        return 0 if args else 2
    if args[0] == "--version":
        from vsg_sim import __version__

        print(f"vsg-sim {__version__}")
        return 0
    command = args[0]
    if command not in COMMANDS:
        from vsg_sim.suggestions import suggest

        print(f"error: {suggest(command, list(COMMANDS), 'command')}", file=sys.stderr)
        print(usage(), file=sys.stderr)
        return 2
    if command in EARLY_OUTPUT_CHECK:
        from vsg_sim.cli.common import precheck_output

        status = precheck_output(args[1:], EARLY_OUTPUT_CHECK[command])
        if status is not None:
            return status
    module = importlib.import_module(COMMANDS[command][0])
    return int(module.main(args[1:]))


if __name__ == "__main__":
    sys.exit(main())
