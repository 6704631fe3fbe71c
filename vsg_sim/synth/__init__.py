"""The calibrated synthetic 3RScan: rooms, layouts, scene graphs and a change process with
KNOWN per-object change probabilities, written as a real 3RScan / 3DSSG folder.

>>> from vsg_sim.synth import SynthConfig, write_synthetic, default_dataset_root
>>> root = default_dataset_root()      # the embedded default set (generated once, cached)
>>> write_synthetic("out/synth", SynthConfig(num_scenes=40, seed=1))

Modules by job: :mod:`~vsg_sim.synth.config` (SynthConfig, the real 3RScan figures),
:mod:`~vsg_sim.synth.catalogue`, :mod:`~vsg_sim.synth.geometry`, :mod:`~vsg_sim.synth.objects`,
:mod:`~vsg_sim.synth.layout` and :mod:`~vsg_sim.synth.rooms` (rooms and their objects),
:mod:`~vsg_sim.synth.graph` (attributes, relationships), :mod:`~vsg_sim.synth.drafts` (the
scenes before any rescan), :mod:`~vsg_sim.synth.change` (the change process, with every
constant in its docstring), :mod:`~vsg_sim.synth.realise` (drawing and realising rescans),
:mod:`~vsg_sim.synth.generator` (generate, write), :mod:`~vsg_sim.synth.sampled_outcomes` (more
outcomes of the same rescans), :mod:`~vsg_sim.synth.ground_truth`,
:mod:`~vsg_sim.synth.cache` and :mod:`~vsg_sim.synth.report` (calibration figures).
"""

from __future__ import annotations

from vsg_sim.synth.cache import (
    CACHE_ENV,
    cache_root,
    cached_dataset_root,
    default_dataset_root,
    resolve_data_root,
)
from vsg_sim.synth.change import CONTEXT_FACTORS
from vsg_sim.synth.config import (
    CONFIG_FILE,
    GENERATOR_VERSION,
    GROUND_TRUTH_FILE,
    SynthConfig,
    SynthError,
    read_config,
)
from vsg_sim.synth.generator import activity_blind_probabilities, generate, write_synthetic
from vsg_sim.synth.ground_truth import GeneratorTruth, PairTruth, load_ground_truth
from vsg_sim.synth.report import calibration_report
from vsg_sim.synth.sampled_outcomes import PairSampledOutcomes, SampledOutcomes, sample_outcomes

__all__ = [
    "CACHE_ENV",
    "CONFIG_FILE",
    "CONTEXT_FACTORS",
    "GENERATOR_VERSION",
    "GROUND_TRUTH_FILE",
    "GeneratorTruth",
    "PairSampledOutcomes",
    "PairTruth",
    "SampledOutcomes",
    "SynthConfig",
    "SynthError",
    "activity_blind_probabilities",
    "cache_root",
    "cached_dataset_root",
    "calibration_report",
    "default_dataset_root",
    "generate",
    "load_ground_truth",
    "read_config",
    "resolve_data_root",
    "sample_outcomes",
    "write_synthetic",
]
