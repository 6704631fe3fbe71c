"""The executor flags that ``benchmark`` and ``experiments`` share: ``--executor``, ``--address``
(``--workers`` is each command's own: its default differs)."""

from __future__ import annotations

import argparse

from vsg_sim.runtime import EXECUTORS, ExecutorConfig


def add_executor_arguments(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    parser.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="local",
        help="where tasks run: local processes (default) or Ray (pip install 'vsg-sim[ray]')",
    )
    parser.add_argument(
        "--address",
        default=None,
        help="Ray cluster address ('auto', 'ray://HOST:10001'); default: a local Ray instance",
    )


def executor_config_from_args(args: argparse.Namespace) -> ExecutorConfig:
    """The :class:`~vsg_sim.runtime.ExecutorConfig` of ``--executor``, ``--workers``, ``--address``."""
    return ExecutorConfig(kind=args.executor, workers=args.workers, address=args.address)
