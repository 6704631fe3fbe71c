"""Where the web viewer listens: 127.0.0.1 only by default, another address only when asked.

The listening sockets of the real ``rerun`` server are read with psutil; skipped where the
rerun executable (rerun-sdk's ``rerun_cli``) is not installed.
"""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

from tests.recording.test_recording import PLANNERS, episodes
from vsg_sim.cli.review import build_parser
from vsg_sim.cli.review import main as review_main
from vsg_sim.recording.web import HOST, ViewerError, rerun_executable, serve_web_viewer
from vsg_sim.recording.writer import write_recording

psutil = pytest.importorskip("psutil")


@pytest.fixture
def recording(tmp_path: Path) -> Path:
    try:
        rerun_executable()
    except (ImportError, ViewerError) as exc:
        pytest.skip(f"no rerun web viewer executable: {exc}")
    return write_recording(tmp_path / "b.rrd", episodes(), PLANNERS, "# summary")


def listening(pid: int) -> set[tuple[str, int]]:
    """(address, port) of every TCP socket the process (and its children) listens on."""
    procs = [psutil.Process(pid), *psutil.Process(pid).children(recursive=True)]
    return {
        (c.laddr.ip, c.laddr.port)
        for p in procs
        for c in p.net_connections(kind="inet")
        if c.status == psutil.CONN_LISTEN
    }


def other_addresses() -> list[str]:
    """IPv4 addresses of this machine's non-loopback interfaces."""
    return [
        a.address
        for addrs in psutil.net_if_addrs().values()
        for a in addrs
        if a.family == socket.AF_INET and not a.address.startswith("127.")
    ]


def refused(address: str, port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.settimeout(2.0)
        return s.connect_ex((address, port)) != 0


def test_default_binds_loopback_only(recording: Path) -> None:
    assert build_parser().parse_args(["r.rrd"]).host == HOST == "127.0.0.1"
    with serve_web_viewer(recording, web_port=0, grpc_port=0) as viewer:
        sockets = listening(viewer.process.pid)
        ports = {viewer.web_port, viewer.grpc_port}
        assert ports <= {port for _, port in sockets}, sockets
        assert {ip for ip, _ in sockets} == {"127.0.0.1"}, sockets  # no 0.0.0.0, no ::
        for address in other_addresses():  # not reachable through another interface
            assert all(refused(address, port) for port in ports), address
        assert not refused("127.0.0.1", viewer.web_port)


def test_host_is_passed_to_the_server(recording: Path) -> None:
    """``host`` binds another address (127.0.0.2: a loopback, so nothing is exposed)."""
    with serve_web_viewer(recording, web_port=0, grpc_port=0, host="127.0.0.2") as viewer:
        assert {ip for ip, _ in listening(viewer.process.pid)} == {"127.0.0.2"}
        assert viewer.url.startswith(f"http://127.0.0.2:{viewer.web_port}/")
        assert refused("127.0.0.1", viewer.web_port)


def test_bad_host_is_one_line(recording: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert review_main([str(recording), "--web", "--host", "example.org"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --host must be an IP address") and err.count("\n") == 1
