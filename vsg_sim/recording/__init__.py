"""Rerun recordings: writing them, reading them back, reviewing them headless or in the browser.

* :mod:`~vsg_sim.recording.writer`: the layout of a recording (entity paths, timeline,
  blueprint) and :func:`write_recording` of :class:`EpisodeRecord` s.
* :mod:`~vsg_sim.recording.reader`: :func:`read_recording` with Rerun's own reader, refusing
  partial or foreign files.
* :mod:`~vsg_sim.recording.review`: a text summary and a PNG of the curves, no display needed.
* :mod:`~vsg_sim.recording.web`: serving a recording to Rerun's web viewer.
"""

from __future__ import annotations
