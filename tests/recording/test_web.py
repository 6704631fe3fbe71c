"""The web viewer server: the viewer rerun-sdk ships, served on 127.0.0.1, stopped with us."""

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.recording.test_recording import PLANNERS, episodes
from vsg_sim.cli.review import main as review_main
from vsg_sim.recording.web import ViewerError, serve_web_viewer, viewer_url
from vsg_sim.recording.writer import write_recording

REPO = Path(__file__).resolve().parents[2]


def nothing_listens(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        return s.connect_ex(("127.0.0.1", port)) != 0


def wait_until_closed(port: int, seconds: float = 10.0) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if nothing_listens(port):
            return True
        time.sleep(0.1)
    return False


@pytest.fixture
def recording(tmp_path: Path) -> Path:
    return write_recording(tmp_path / "b.rrd", episodes(), PLANNERS, "# summary")


def test_serves_the_bundled_viewer(recording: Path) -> None:
    with serve_web_viewer(recording, web_port=0, grpc_port=0) as viewer:
        assert viewer.url == viewer_url(viewer.web_port, viewer.grpc_port)
        assert "rerun%2Bhttp%3A%2F%2F127.0.0.1%3A" in viewer.url
        base = f"http://127.0.0.1:{viewer.web_port}"
        page = urllib.request.urlopen(base + "/", timeout=10).read()
        assert b"re_viewer.js" in page  # the page, the JS and the Wasm come from rerun-sdk
        with urllib.request.urlopen(base + "/re_viewer_bg.wasm", timeout=10) as wasm:
            assert wasm.status == 200
        with pytest.raises(ViewerError, match=rf"port {viewer.web_port} .* is in use"):
            serve_web_viewer(recording, web_port=viewer.web_port, grpc_port=0)
    assert viewer.process.poll() is not None
    assert wait_until_closed(viewer.web_port) and wait_until_closed(viewer.grpc_port)


def test_bad_arguments(recording: Path, tmp_path: Path, capsys) -> None:
    with pytest.raises(ViewerError, match="must differ"):
        serve_web_viewer(recording, web_port=9191, grpc_port=9191)
    with pytest.raises(ViewerError, match="recording not found"):
        serve_web_viewer(tmp_path / "none.rrd")
    assert review_main([str(recording), "--web", "--port", "70000"]) == 2
    assert "--port must be a TCP port" in capsys.readouterr().err
    cut = tmp_path / "cut.rrd"
    cut.write_bytes(recording.read_bytes()[:2000])
    assert review_main([str(cut), "--web", "--port", "0"]) == 2  # refused before serving
    assert "truncated" in capsys.readouterr().err


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _ignored_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # what a shell's background job inherits


def start_cli(
    recording: Path, sigint: Callable[[], None] = _default_sigint
) -> tuple[subprocess.Popen[str], str]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    args = [sys.executable, "-m", "vsg_sim.review", str(recording), "--web", "--port", "0"]
    proc = subprocess.Popen(
        [*args, "--grpc-port", "0"],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
        cwd=REPO,
        preexec_fn=sigint,  # SIGINT's disposition as the CLI inherits it
    )
    assert proc.stdout is not None
    for line in proc.stdout:  # the summary table, then the URL
        if line.startswith("web viewer: "):
            return proc, line.split(": ", 1)[1].strip()
    proc.kill()
    raise AssertionError("no URL printed")


@pytest.mark.parametrize("sigint", [_default_sigint, _ignored_sigint], ids=["tty", "background"])
def test_cli_serves_until_interrupted(recording: Path, sigint: Callable[[], None]) -> None:
    # also as a background job, which inherits SIGINT ignored: the CLI installs its own handler
    proc, url = start_cli(recording, sigint)
    web_port = int(url.split(":")[2].split("/")[0])
    assert urllib.request.urlopen(url, timeout=10).status == 200
    try:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=15) == 0  # it stops the server (SIGKILL after 5 s) and exits
        assert wait_until_closed(web_port)
    finally:
        proc.kill()  # no-op when it exited; never leave a CLI (and its server) behind


def test_sigterm_stops_the_server_and_exits_143(recording: Path) -> None:
    proc, url = start_cli(recording)
    web_port = int(url.split(":")[2].split("/")[0])
    try:
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=15) == 143
        assert wait_until_closed(web_port)
    finally:
        proc.kill()


def test_server_dies_with_a_killed_cli(recording: Path) -> None:
    proc, url = start_cli(recording)
    web_port = int(url.split(":")[2].split("/")[0])
    proc.kill()  # SIGKILL: no cleanup code runs, the server gets its parent-death signal
    proc.wait(timeout=10)
    assert wait_until_closed(web_port), "the rerun server outlived the killed review command"
