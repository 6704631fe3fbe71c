"""Screenshot of a benchmark recording in the Rerun web viewer (the README's picture).

    make demo   # writes runs/demo/benchmark.rrd
    python benchmarks/web_viewer_screenshot.py runs/demo/benchmark.rrd \
        --out benchmarks/results/web_viewer.jpg

Serves the recording with ``python -m vsg_sim.review``'s server, opens it in Debian's headless
Chromium (``make browser``), waits until the viewer holds the whole recording and the scene is
drawn, and writes the page as JPEG (or PNG, by suffix). Prints how long the viewer took.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # the browser helpers live with the tests

from tests.recording.browser_helpers import capture_viewer, colour_pixels, png_pixels  # noqa: E402
from vsg_sim.data.fileio import atomic_write_bytes  # noqa: E402
from vsg_sim.recording.reader import read_recording  # noqa: E402
from vsg_sim.recording.web import serve_web_viewer  # noqa: E402
from vsg_sim.recording.writer import CHANGE_RGB, RecordingError  # noqa: E402


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("recording", type=Path)
    parser.add_argument("--out", type=Path, default=Path("web_viewer.jpg"))
    parser.add_argument("--size", default="1600x1000", help="browser window, WxH (1600x1000)")
    parser.add_argument("--quality", type=int, default=80, help="JPEG quality (80)")
    args = parser.parse_args(argv)
    expected = read_recording(args.recording)
    width, height = (int(v) for v in args.size.split("x"))

    def whole(data: bytes) -> bool:
        with tempfile.NamedTemporaryFile(suffix=".rrd") as f:
            f.write(data)
            f.flush()
            try:
                return read_recording(f.name).episodes == expected.episodes
            except RecordingError:
                return False

    def drawn(png: bytes) -> bool:
        return colour_pixels(png_pixels(png), CHANGE_RGB) >= 200

    with serve_web_viewer(args.recording, web_port=0, grpc_port=0) as viewer:
        cap = capture_viewer(
            viewer.url, loaded=whole, viewport=(width, height), load_timeout=150, ready=drawn
        )
    data = cap.screenshot
    if args.out.suffix.lower() in (".jpg", ".jpeg"):
        import io

        from PIL import Image  # matplotlib's own dependency

        img = Image.fromarray(png_pixels(data))
        buf = io.BytesIO()
        img.save(buf, format="JPEG", quality=args.quality, optimize=True)
        data = buf.getvalue()
    atomic_write_bytes(args.out, data)
    print(
        f"{args.out}: {len(data) / 1024:.0f} KB; the viewer held the recording after "
        f"{cap.seconds_to_load:.0f} s, screenshot after {cap.seconds_total:.0f} s "
        f"({len(expected.episodes)} episodes, {args.recording.stat().st_size / 1e6:.1f} MB file)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
