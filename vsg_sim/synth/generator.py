r"""The calibrated synthetic 3RScan generator: the project's embedded default data set.

:func:`generate` builds a seeded, deterministic set of indoor rooms (reference scans) and their
rescans; :func:`write_synthetic` writes them as a real 3RScan-format folder through
:func:`vsg_sim.data.writer.write_dataset`, with two sidecars: ``synthetic_ground_truth.json`` (the
EXACT probability of every change of every reference object in every reference -> rescan
pair: what a Bayes oracle returns) and ``synthetic_config.json`` (generator version, seed,
config). :func:`default_dataset_root` caches the default set; :func:`calibration_report`
compares a set with the real 3RScan figures.

Rooms (:mod:`vsg_sim.synth.rooms`, :mod:`vsg_sim.synth.layout`): seven types (living room,
bedroom, kitchen, bathroom, office, meeting room, studio) with walls, floor, ceiling, doors,
windows, curtains, non-interpenetrating furniture groups and small objects on support
surfaces; attributes and relationships in :mod:`vsg_sim.synth.graph`.

The change process and every constant of it: :mod:`vsg_sim.synth.change`; configuration and
the real figures: :mod:`vsg_sim.synth.config`; drafting the rooms: :mod:`vsg_sim.synth.drafts`;
realising the rescans: :mod:`vsg_sim.synth.realise`; the ground truth:
:mod:`vsg_sim.synth.ground_truth`; the cache: :mod:`vsg_sim.synth.cache`; the calibration
figures: :mod:`vsg_sim.synth.report`.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

from vsg_sim.data.fileio import OutputError
from vsg_sim.data.scene import Dataset, FloatArray, IntArray
from vsg_sim.data.taxonomy import Taxonomy, default_taxonomy
from vsg_sim.data.visits import VISITS_FILE, VisitTimes
from vsg_sim.synth.catalogue import SIZES
from vsg_sim.synth.change import CONTEXT_FACTORS, change_probabilities
from vsg_sim.synth.config import (
    CONFIG_FILE,
    GENERATOR_VERSION,
    GROUND_TRUTH_FILE,
    REAL_CLASS_RATES,
    SynthConfig,
    SynthError,
)
from vsg_sim.synth.drafts import draft_scenes
from vsg_sim.synth.ground_truth import GeneratorTruth
from vsg_sim.synth.realise import realise_scene
from vsg_sim.synth.rooms import EXTRAS
from vsg_sim.synth.visits import generate_visits


def generate(
    config: SynthConfig | None = None, taxonomy: Taxonomy | None = None
) -> tuple[Dataset, GeneratorTruth]:
    """Generate the data set and its exact ground truth (deterministic in ``config.seed``).

    With ``config.visits >= 1`` the rescans are chained visits (:mod:`vsg_sim.synth.visits`)
    and the ground truth is given per consecutive pair; :func:`generate_with_times` also
    returns their visit times.
    """
    dataset, truth, _ = generate_with_times(config, taxonomy)
    return dataset, truth


def generate_with_times(
    config: SynthConfig | None = None, taxonomy: Taxonomy | None = None
) -> tuple[Dataset, GeneratorTruth, VisitTimes | None]:
    """:func:`generate`, with the visit times of a visit-sequence set (``None`` otherwise)."""
    config = config or SynthConfig()
    taxonomy = taxonomy or default_taxonomy()
    for lab in _all_labels():
        taxonomy.class_id(lab)  # raises TaxonomyError with suggestions if a label is unknown
    rng = np.random.default_rng(config.seed)
    drafts = draft_scenes(config, rng, taxonomy)
    if config.visits:
        seq_scenes, seq_truths, times = generate_visits(drafts, config, taxonomy)
        return (
            Dataset(tuple(seq_scenes), taxonomy.digest()),
            GeneratorTruth(GENERATOR_VERSION, config.seed, tuple(seq_truths)),
            times,
        )
    probs = change_probabilities(
        drafts,
        taxonomy,
        config.state_change_rate,
        strength=config.context_strength,
        rate_scale=config.class_rate_scale,
    )
    scenes = []
    truths = []
    for d, p in zip(drafts, probs, strict=True):
        scene, pair_truths = realise_scene(d, p, config, taxonomy)
        scenes.append(scene)
        truths += pair_truths
    truth = GeneratorTruth(GENERATOR_VERSION, config.seed, tuple(truths))
    return Dataset(tuple(scenes), taxonomy.digest()), truth, None


def activity_blind_probabilities(
    config: SynthConfig | None = None,
    taxonomy: Taxonomy | None = None,
    without: Iterable[str] = (),
) -> dict[str, tuple[IntArray, FloatArray]]:
    """The change probabilities the generator would assign without the per-scene activity.

    The drafts of :func:`generate` are replayed (same seed, same rooms and objects), every
    scene's activity ``a_s`` is set to its mean 1 in the context factors, and the per-class
    scales are solved again. The result is what an observer who knows everything about the
    reference scene EXCEPT the latent ``a_s`` could at best predict (to first order: the
    object count, which scales with ``a_s ** 0.3``, still hints at it). Comparing its AUROC
    with the Bayes oracle's separates the gap no scene-graph model can close from the gap a
    model leaves. ``without`` names further context factors (:data:`CONTEXT_FACTORS`) to set
    to 1, to measure what each is worth to the oracle. Costs the draft stage of generation
    (seconds).

    Returns:
        scene id -> (sorted reference instance ids (N,), probabilities (N, 3) in
        :data:`vsg_sim.data.labels.VARIABILITIES` order, state 0 for objects without a state),
        laid out exactly like :class:`PairTruth`.
    """
    config = config or SynthConfig()
    taxonomy = taxonomy or default_taxonomy()
    neutral = frozenset(without)
    unknown = sorted(neutral - set(CONTEXT_FACTORS))
    if unknown:
        raise SynthError(f"unknown context factors {unknown}; known: {', '.join(CONTEXT_FACTORS)}")
    drafts = draft_scenes(config, np.random.default_rng(config.seed), taxonomy)
    for d in drafts:
        d.activity = 1.0
    scene_probs = change_probabilities(
        drafts,
        taxonomy,
        config.state_change_rate,
        neutral,
        config.context_strength,
        rate_scale=config.class_rate_scale,
    )
    out: dict[str, tuple[IntArray, FloatArray]] = {}
    for d, p in zip(drafts, scene_probs, strict=True):
        objs = d.builder.objs
        order = np.argsort([o.iid for o in objs], kind="stable")
        has_state = np.array([bool(objs[i].states) for i in order], dtype=bool)
        probs = np.stack([np.where(has_state, p.s[order], 0.0), p.Q[order], p.R[order]], axis=1)
        out[d.scene_id] = (np.array([objs[i].iid for i in order], dtype=np.int64), probs)
    return out


def _all_labels() -> set[str]:
    return set(SIZES) | set(EXTRAS) | set(REAL_CLASS_RATES)


def write_synthetic(
    out: Path | str, config: SynthConfig | None = None, overwrite: bool = False
) -> Path:
    """Generate and write a synthetic 3RScan-format data set (with both sidecars) to ``out``."""
    from vsg_sim.data.writer import write_dataset

    config = config or SynthConfig()
    out = Path(out)
    if out.exists() and not overwrite:
        raise OutputError(f"{out}: already exists (pass overwrite=True to replace it)")
    taxonomy = default_taxonomy()
    dataset, truth, times = generate_with_times(config, taxonomy)
    sidecars = {
        GROUND_TRUTH_FILE: truth.to_json(),
        CONFIG_FILE: {
            "generator": "vsg_sim.synth",
            "generator_version": GENERATOR_VERSION,
            "seed": config.seed,
            "config": config.to_json(),
        },
    }
    if times is not None:
        sidecars[VISITS_FILE] = times.to_json()
    write_dataset(dataset, out, taxonomy, sidecars=sidecars, overwrite=overwrite)
    return out
