"""Driving the Rerun web viewer in Debian's headless Chromium through Playwright.

Shared by the browser test and ``benchmarks/web_viewer_screenshot.py``. The system browser is
used (``/usr/bin/chromium``, from apt; ``$VSG_SIM_CHROMIUM`` overrides it); Playwright never
downloads one. Chromium finds no GPU here and renders WebGL2 on SwiftShader, so the viewer
takes 30-60 s on two busy cores before the recording shows.

What "loaded" means is read from the viewer itself: its ``WebHandle`` (``window._handle``) can
encode the recording it holds as RRD bytes, which are read back with the project's reader.
"""

from __future__ import annotations

import base64
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)
LOCAL_PREFIXES = ("http://127.0.0.1", "http://localhost", "data:", "blob:")


def chromium_path() -> Path | None:
    """The system Chromium, or None when it is not installed."""
    override = os.environ.get("VSG_SIM_CHROMIUM")
    if override:
        return Path(override) if Path(override).is_file() else None
    found = shutil.which("chromium") or shutil.which("chromium-browser")
    return Path(found) if found else None


@dataclass
class ViewerCapture:
    """What the browser saw.

    Attributes:
        recording: RRD bytes of the recording the viewer holds (``WebHandle.save_recording``).
        screenshot: PNG bytes of the page.
        seconds_to_load: from opening the page until the viewer held the whole recording.
        seconds_total: until the screenshot was taken.
        blocked: non-local URLs the page asked for (refused: nothing is downloaded).
    """

    recording: bytes
    screenshot: bytes
    seconds_to_load: float
    seconds_total: float
    blocked: list[str]


_RECORDING_B64 = """() => {
    const h = window._handle;
    if (h === undefined) return null;
    if (h.has_panicked()) return "panic: " + h.panic_message();
    let bytes;
    try { bytes = h.save_recording(); } catch (e) { return ""; }
    let s = "";
    for (let i = 0; i < bytes.length; i += 0x8000) {
        s += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
    }
    return btoa(s);
}"""


def capture_viewer(
    url: str,
    *,
    loaded: Callable[[bytes], bool],
    viewport: tuple[int, int] = (1280, 800),
    load_timeout: float = 75.0,
    settle: float = 3.0,
    ready: Callable[[bytes], bool] | None = None,
) -> ViewerCapture:
    """Open ``url`` in headless Chromium, wait until the viewer holds the recording, screenshot.

    Args:
        url: the viewer page (``WebViewer.url``).
        loaded: ``f(rrd_bytes) -> bool``, true once the viewer's copy of the recording (polled
            every 2 s) is whole.
        viewport: browser window size (CSS pixels).
        load_timeout: seconds until the recording must be loaded.
        settle: seconds between loading and the screenshot (the last frames render).
        ready: optional ``f(png_bytes) -> bool``; screenshots are retaken (until
            ``load_timeout``) until it holds: the last frames take a while on SwiftShader.
    """
    from playwright.sync_api import sync_playwright

    exe = chromium_path()
    if exe is None:
        raise FileNotFoundError("no Chromium found (apt-get install chromium)")
    blocked: list[str] = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(exe), args=list(CHROMIUM_FLAGS))
        try:
            page = browser.new_page(
                viewport={"width": viewport[0], "height": viewport[1]}, color_scheme="light"
            )

            def route(r: Any) -> None:
                if r.request.url.startswith(LOCAL_PREFIXES):
                    r.continue_()
                else:  # web fonts and the examples manifest: nothing is fetched from outside
                    blocked.append(r.request.url)
                    r.abort()

            page.route("**/*", route)
            t0 = time.monotonic()
            page.goto(url)
            deadline = t0 + load_timeout
            data = b""
            while True:
                if time.monotonic() > deadline:
                    raise TimeoutError(
                        f"the viewer did not load the recording within {load_timeout:.0f} s "
                        f"(it holds {len(data)} bytes of RRD)"
                    )
                time.sleep(2.0)
                text = page.evaluate(_RECORDING_B64) or ""
                if text.startswith("panic"):
                    raise RuntimeError(f"the web viewer panicked: {text}")
                data = base64.b64decode(text)
                if data and loaded(data):
                    break
            seconds_to_load = time.monotonic() - t0
            time.sleep(settle)
            while True:
                png = page.screenshot(timeout=60_000)
                if ready is None or ready(png) or time.monotonic() > deadline:
                    break
                time.sleep(2.0)
            total = time.monotonic() - t0
        finally:
            browser.close()
    return ViewerCapture(data, png, seconds_to_load, total, blocked)


def png_pixels(png: bytes) -> np.ndarray:
    """(H, W, 3) uint8 pixels of PNG bytes."""
    import io

    import matplotlib.image

    img = matplotlib.image.imread(io.BytesIO(png), format="png")
    rgb = np.asarray(img)[..., :3]
    return np.round(rgb * 255).astype(np.uint8) if rgb.dtype.kind == "f" else rgb.astype(np.uint8)


def colour_pixels(pixels: np.ndarray, rgb: tuple[int, int, int], tol: int = 12) -> int:
    """How many pixels lie within ``tol`` (per channel) of ``rgb``."""
    diff = np.abs(pixels.astype(np.int16) - np.array(rgb, dtype=np.int16)).max(axis=-1)
    return int((diff <= tol).sum())
