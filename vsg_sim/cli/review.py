"""``python -m vsg_sim.review REC.rrd [--png OUT] [--json] [--web [--port P] [--grpc-port Q]
[--host H]]``.

Reads a benchmark recording back with Rerun's own reader and prints what it holds: the episodes,
the planners, each episode's distance to its last found change per planner and the mean
distance-to-k curves. ``--png`` draws those curves. ``--web`` then serves the file in the web
viewer that rerun-sdk ships, on 127.0.0.1 (nothing is downloaded), prints the URL and runs until
Ctrl-C; from another machine, forward both ports over ssh and open the same URL there
(``--host 0.0.0.0`` serves every interface instead: anyone who reaches the machine sees it).
A truncated or partial recording is an error (exit 2).
"""

from __future__ import annotations

import argparse
import ipaddress
import json
import os
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from vsg_sim.cli.common import run_command

if TYPE_CHECKING:
    from vsg_sim.recording.reader import RecordingSummary


def build_parser() -> argparse.ArgumentParser:
    from vsg_sim.recording.web import DEFAULT_GRPC_PORT, DEFAULT_WEB_PORT, HOST

    parser = argparse.ArgumentParser(
        prog="python -m vsg_sim.review", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "recording", type=Path, metavar="REC.rrd", help="a recording of the benchmark"
    )
    parser.add_argument("--png", type=Path, default=None, metavar="OUT", help="write a curve plot")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument(
        "--web", action="store_true", help="serve the web viewer on 127.0.0.1 until Ctrl-C"
    )
    parser.add_argument(
        "--port",
        type=int,
        default=DEFAULT_WEB_PORT,
        help=f"HTTP port of the web viewer ({DEFAULT_WEB_PORT}; 0: any free port)",
    )
    parser.add_argument(
        "--grpc-port",
        type=int,
        default=DEFAULT_GRPC_PORT,
        help=f"port of the viewer's data stream ({DEFAULT_GRPC_PORT}; 0: any free port)",
    )
    parser.add_argument(
        "--host",
        default=HOST,
        help=f"address the viewer binds ({HOST}: this machine only; 0.0.0.0: every IPv4 "
        "interface, so anyone who can reach this machine sees the recording)",
    )
    return parser


def _as_json(summary: RecordingSummary) -> str:
    doc = {
        "recording_id": summary.recording_id,
        "episodes": list(summary.episodes),
        "planners": list(summary.planners),
        "curves": [
            {"episode": ep, "planner": p, "distances": c.tolist()}
            for (ep, p), c in summary.curves.items()
        ],
        "mean_curves": {p: c.tolist() for p, c in summary.mean_curves.items()},
    }
    return json.dumps(doc, indent=1)


def review(args: argparse.Namespace) -> int:
    from vsg_sim.recording.reader import read_recording
    from vsg_sim.recording.review import format_recording_summary, plot_summary

    for flag, port in (("--port", args.port), ("--grpc-port", args.grpc_port)):
        if not 0 <= port <= 65535:
            raise ValueError(f"{flag} must be a TCP port in 0 ... 65535, got {port}")
    if args.web:
        from vsg_sim.recording.web import check_host

        check_host(args.host)  # before the recording is read
    summary = read_recording(args.recording)
    if args.png is not None:
        plot_summary(summary, args.png)
    if args.json:
        print(_as_json(summary))
    else:
        print(format_recording_summary(summary))
        if args.png is not None:
            print(f"plot written to {args.png}")
    if args.web:
        return serve(args.recording, args.port, args.grpc_port, args.host)
    return 0


def serve(recording: Path, web_port: int, grpc_port: int, host: str = "127.0.0.1") -> int:
    """Serve ``recording`` until Ctrl-C (or the server stops); 0 on Ctrl-C, 143 on SIGTERM.

    The stop handlers are installed explicitly (:class:`~vsg_sim.runtime.SignalGuard`): a
    background job inherits SIGINT ignored, and Python would then install no Ctrl-C handler.
    Either way the server is stopped before the command returns.
    """
    from vsg_sim.recording.web import ViewerError, serve_web_viewer
    from vsg_sim.runtime import RunInterrupted, SignalGuard

    try:
        with (
            SignalGuard(),
            serve_web_viewer(
                recording, web_port=web_port, grpc_port=grpc_port, host=host
            ) as viewer,
        ):
            print(f"\nweb viewer: {viewer.url}", flush=True)
            if ipaddress.ip_address(host).is_loopback:
                print(
                    f"from another machine: ssh -L {viewer.web_port}:{host}:{viewer.web_port} "
                    f"-L {viewer.grpc_port}:{host}:{viewer.grpc_port} THIS_HOST, then open the "
                    "URL there.",
                    flush=True,
                )
            else:
                print(f"bound to {host}: reachable from other machines.", flush=True)
            print("Ctrl-C stops the viewer.", flush=True)
            status = viewer.wait()
    except (KeyboardInterrupt, RunInterrupted) as exc:  # the server is stopped by now
        signum = exc.signum if isinstance(exc, RunInterrupted) else int(signal.SIGINT)
        return 0 if signum == signal.SIGINT else 128 + signum
    if status != 0:
        raise ViewerError(f"the rerun web viewer stopped with status {status}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    # The Rust side of rerun logs a WARN line for a truncated file, which this command reports
    # as its own one-line error; set before rerun is first imported (all imports here are lazy).
    os.environ.setdefault("RUST_LOG", "error")
    from vsg_sim.recording.web import ViewerError
    from vsg_sim.recording.writer import RecordingError

    args = build_parser().parse_args(argv)
    try:
        return run_command(review, args, out="png", kind="file")
    except (RecordingError, ViewerError) as exc:  # RecordingError is a ValueError: handled there
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
