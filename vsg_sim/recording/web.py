"""Serving a recording in the web viewer that rerun-sdk ships, on this machine only.

:func:`serve_web_viewer` starts the ``rerun`` executable bundled with rerun-sdk
(``rerun REC.rrd --serve-web``): an HTTP server for the viewer's page and Wasm (port
``web_port``) and a gRPC proxy that streams the recording to it (port ``grpc_port``), both bound
to 127.0.0.1 unless ``host`` names another address of this machine (``0.0.0.0``: every IPv4
interface; anyone who can reach the machine then sees the recording). Nothing is downloaded: the page and the Wasm come from the installed package
(the page names a web font on Google's servers; without a network the browser falls back to
its own font). No browser is opened; open :attr:`WebViewer.url`. From another machine forward
both ports over ssh (``ssh -L 9090:127.0.0.1:9090 -L 9876:127.0.0.1:9876 HOST``) and open the
same URL there.
"""

from __future__ import annotations

import ipaddress
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import IO
from urllib.parse import quote

from vsg_sim.runtime.workers import set_parent_death_signal

DEFAULT_WEB_PORT = 9090
DEFAULT_GRPC_PORT = 9876
HOST = "127.0.0.1"  #: the default bind address: this machine only


class ViewerError(RuntimeError):
    """The web viewer cannot be served (no rerun executable, a port in use, a failed start)."""


def rerun_executable() -> Path:
    """The ``rerun`` binary that rerun-sdk installs (``$RERUN_CLI_PATH`` overrides it)."""
    override = os.environ.get("RERUN_CLI_PATH")
    if override:
        exe = Path(override)
    else:
        import rerun_cli

        exe = Path(rerun_cli.__file__).parent / (
            "rerun.exe" if sys.platform == "win32" else "rerun"
        )
    if not exe.is_file():
        raise ViewerError(
            f"{exe}: the rerun executable of rerun-sdk is missing (reinstall rerun-sdk)"
        )
    return exe


def check_host(host: str) -> str:
    """``host`` if it is an IP address to bind (``127.0.0.1``, ``0.0.0.0``, ``::`` ...)."""
    try:
        ipaddress.ip_address(host)
    except ValueError:
        raise ViewerError(
            f"--host must be an IP address of this machine to bind (127.0.0.1: this machine "
            f"only, 0.0.0.0: every IPv4 interface), got {host!r}"
        ) from None
    return host


def _family(host: str) -> socket.AddressFamily:
    return socket.AF_INET6 if ":" in host else socket.AF_INET


def _netloc(host: str, port: int) -> str:
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"


def _local(host: str) -> str:
    """The address this process reaches a server bound to ``host`` at."""
    if ipaddress.ip_address(host).is_unspecified:
        return "::1" if ":" in host else HOST
    return host


def _public(host: str) -> str:
    """The address a browser opens for a server bound to ``host`` (wildcard: this host)."""
    return socket.getfqdn() if ipaddress.ip_address(host).is_unspecified else host


def free_port(host: str = HOST) -> int:
    """A TCP port on ``host`` that nothing listens on right now."""
    with socket.socket(_family(host), socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def _check_free(port: int, what: str, host: str = HOST) -> None:
    with socket.socket(_family(host), socket.SOCK_STREAM) as s:
        # as servers do: a port whose old connections linger in TIME_WAIT counts as free
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError:
            raise ViewerError(
                f"port {port} ({what}) on {host} is in use, by another viewer perhaps: "
                "choose another one"
            ) from None


def viewer_url(web_port: int, grpc_port: int, host: str = HOST) -> str:
    """The page that opens the recording streamed by the proxy on ``grpc_port``."""
    address = _public(host)
    proxy = quote(f"rerun+http://{_netloc(address, grpc_port)}/proxy", safe="")
    return f"http://{_netloc(address, web_port)}/?url={proxy}"


def _die_with_parent() -> None:  # pragma: no cover - runs in the child before exec
    """Linux: the server gets SIGTERM when the Python process dies, even by SIGKILL."""
    set_parent_death_signal(signal.SIGTERM)


@dataclass
class WebViewer:
    """A running web viewer; a context manager that stops it on exit.

    Attributes:
        url: the page to open; ``web_port`` / ``grpc_port`` its two ports.
        process: the ``rerun`` server process.
    """

    url: str
    web_port: int
    grpc_port: int
    process: subprocess.Popen[bytes]
    log: IO[bytes] = field(repr=False)
    host: str = HOST

    def wait(self) -> int:
        """Block until the server stops (Ctrl-C stops it); its exit status."""
        return self.process.wait()

    def close(self) -> None:
        """Stop the server (SIGTERM, then SIGKILL after 5 s) and close its log."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self.log.close()

    def __enter__(self) -> WebViewer:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _server_output(log: IO[bytes], lines: int = 3) -> str:
    log.flush()
    log.seek(0)
    text = log.read().decode("utf-8", "replace").strip().splitlines()
    return " | ".join(text[-lines:]) or "no output"


def serve_web_viewer(
    recording: Path | str,
    web_port: int = DEFAULT_WEB_PORT,
    grpc_port: int = DEFAULT_GRPC_PORT,
    timeout: float = 30.0,
    host: str = HOST,
) -> WebViewer:
    """Serve ``recording`` in the web viewer on ``host`` and return once the page answers.

    Args:
        recording: an ``.rrd`` file (check it with ``read_recording`` first).
        web_port: HTTP port of the viewer page; ``grpc_port`` that of the data proxy
            (0: a free port, either).
        timeout: seconds to wait for the page to answer.
        host: the address both servers bind (default 127.0.0.1: this machine only).

    Raises:
        ViewerError: a bad host, a port in use, the executable missing or a failed start.
    """
    recording = Path(recording)
    if not recording.is_file():
        raise ViewerError(f"{recording}: recording not found")
    check_host(host)
    web_port = web_port or free_port(host)
    grpc_port = grpc_port or free_port(host)
    if web_port == grpc_port:
        raise ViewerError(f"the web and gRPC ports must differ, both are {web_port}")
    _check_free(web_port, "web viewer", host)
    _check_free(grpc_port, "gRPC data proxy", host)
    command = [
        str(rerun_executable()),
        str(recording),
        "--serve-web",  # unlike --web-viewer, opens no browser
        "--web-viewer-port",
        str(web_port),
        "--port",
        str(grpc_port),
        "--bind",
        host,
    ]
    log = tempfile.TemporaryFile()
    env = {**os.environ, "RUST_LOG": os.environ.get("RUST_LOG", "warn")}
    process = subprocess.Popen(
        command,
        stdout=log,
        stderr=subprocess.STDOUT,
        stdin=subprocess.DEVNULL,
        env=env,
        preexec_fn=_die_with_parent,  # the server dies with us
    )
    viewer = WebViewer(
        viewer_url(web_port, grpc_port, host), web_port, grpc_port, process, log, host
    )
    page = f"http://{_netloc(_local(host), web_port)}/"
    deadline = time.monotonic() + timeout
    while True:
        if process.poll() is not None:
            output = _server_output(log)
            viewer.close()
            raise ViewerError(
                f"the rerun web viewer exited with status {process.returncode}: {output}"
            )
        try:
            with urllib.request.urlopen(page, timeout=2.0) as r:
                if r.status == 200:
                    return viewer
        except (urllib.error.URLError, ConnectionError, TimeoutError):
            pass
        if time.monotonic() > deadline:
            output = _server_output(log)
            viewer.close()
            raise ViewerError(
                f"the rerun web viewer did not answer within {timeout:.0f} s: {output}"
            )
        time.sleep(0.2)
