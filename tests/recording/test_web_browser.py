"""The web viewer in a real browser: Debian's headless Chromium, driven by Playwright, loads the
served viewer with a benchmark recording made here, and shows it.

Skipped (said plainly at the end of the run) when Chromium is not installed: ``make browser``
installs it with apt. It waits for the viewer for up to 75 s (SwiftShader renders WebGL2 on the
CPU), so it takes about a minute.
"""

import importlib.util
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from tests.recording.browser_helpers import capture_viewer, chromium_path, colour_pixels, png_pixels
from vsg_sim.benchmark import BenchmarkConfig, run_benchmark
from vsg_sim.planners.palette import planner_rgb
from vsg_sim.recording.reader import RecordingSummary, read_recording
from vsg_sim.recording.web import serve_web_viewer
from vsg_sim.recording.writer import CHANGE_RGB, RecordingError

PLANNERS = ("coverage", "class_prior", "oracle")
CHROMIUM = chromium_path()
HAS_PLAYWRIGHT = importlib.util.find_spec("playwright") is not None

pytestmark = [
    pytest.mark.skipif(
        CHROMIUM is None,
        reason="no Chromium found (`make browser` installs Debian's chromium with apt)",
    ),
    pytest.mark.skipif(not HAS_PLAYWRIGHT, reason="the playwright package is not installed"),
]


def scene_view(png: bytes) -> np.ndarray:
    """The pixels of the 3D view: the blueprint gives it the left 3/5, above the time panel."""
    px = png_pixels(png)
    h, w = px.shape[:2]
    return px[int(0.07 * h) : int(0.7 * h), : int(0.58 * w)]


def whole(expected: RecordingSummary) -> Callable[[bytes], bool]:
    """f(rrd bytes): the viewer's copy holds every episode, planner and box of the file."""

    def check(data: bytes) -> bool:
        with tempfile.NamedTemporaryFile(suffix=".rrd") as f:
            f.write(data)
            f.flush()
            try:
                seen = read_recording(f.name)
            except RecordingError:
                return False
        return (seen.episodes, seen.planners, seen.objects_per_episode) == (
            expected.episodes,
            expected.planners,
            expected.objects_per_episode,
        )

    return check


def test_viewer_shows_the_recording(synthetic_root: Path, tmp_path: Path, record_property) -> None:
    t0 = time.monotonic()
    config = BenchmarkConfig(
        data=synthetic_root, planners=PLANNERS, n_values=(1, 2), max_pairs=2, out=tmp_path
    )
    run_benchmark(config, progress=False)
    expected = read_recording(tmp_path / "benchmark.rrd")
    assert expected.episodes and set(expected.planners) == set(PLANNERS)

    def rendered(png: bytes) -> bool:
        return colour_pixels(scene_view(png), CHANGE_RGB) >= 30

    with serve_web_viewer(tmp_path / "benchmark.rrd", web_port=0, grpc_port=0) as viewer:
        capture = capture_viewer(viewer.url, loaded=whole(expected), ready=rendered)
    (tmp_path / "viewer.png").write_bytes(capture.screenshot)
    total = time.monotonic() - t0
    record_property("load_s", capture.seconds_to_load)
    record_property("total_s", total)

    # the viewer holds the recording's entities: its own copy reads back whole
    assert whole(expected)(capture.recording)
    # nothing was fetched from outside (only the page's web font and examples list were asked for)
    assert all("127.0.0.1" not in u for u in capture.blocked)
    view = scene_view(capture.screenshot)
    background = np.median(view.reshape(-1, 3), axis=0)
    drawn = np.abs(view.astype(np.int16) - background.astype(np.int16)).max(axis=-1) > 12
    assert drawn.mean() > 0.15, f"the 3D view is nearly blank ({drawn.mean():.1%} drawn)"
    assert len(np.unique(view.reshape(-1, 3), axis=0)) > 300
    assert colour_pixels(view, CHANGE_RGB) >= 30, "the true changes' wireframes are not drawn"
    paths = {p: colour_pixels(view, planner_rgb(p)) for p in PLANNERS}
    assert max(paths.values()) >= 20, f"no driven path is drawn: {paths}"
