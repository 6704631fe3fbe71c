"""Independent futures: more rescan outcomes of the same references from the same change process.

A written rescan is ONE draw of the change process (:mod:`vsg_sim.synth.change`) for its
reference. :func:`sample_outcomes` replays the generator's drafts and probabilities from the
data set's :class:`~vsg_sim.synth.config.SynthConfig` (a few seconds) and draws, for every
reference -> rescan pair, ``count`` further outcomes with
:func:`~vsg_sim.synth.realise.draw_outcome`, the exact draw the generator makes (removal
cascades, riding along, doors, states that cannot change): what else that rescan could have
looked like. Only the outcomes are drawn, not the geometry: they are the labels of the pair
(reference scene graph as input), in :class:`~vsg_sim.synth.ground_truth.PairTruth` layout.

Future ``k`` of rescan ``j`` of scene ``i`` uses its own generator seeded with
``(data seed, seed, i, j, k)``, so the first ``m`` of ``count`` futures are the same for every
``count >= m`` and nothing depends on the order of sampling.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np

from vsg_sim.data.scene import BoolArray, IntArray
from vsg_sim.data.taxonomy import Taxonomy, default_taxonomy
from vsg_sim.synth.change import change_probabilities
from vsg_sim.synth.config import SynthConfig, SynthError
from vsg_sim.synth.drafts import draft_scenes
from vsg_sim.synth.realise import alternative_states, draw_outcome


@dataclass(frozen=True)
class PairSampledOutcomes:
    """Further outcomes of one reference -> rescan pair (``K`` futures, ``N`` objects).

    Attributes:
        reference_id, rescan_id: the pair.
        instance_ids: (N,) sorted reference instance ids (the label row order).
        has_state: (N,) the object carries a state.
        outcomes: (K, N, 3) bool (state changed, moved, removed); state and position are
            False for removed objects.
    """

    reference_id: str
    rescan_id: str
    instance_ids: IntArray
    has_state: BoolArray
    outcomes: BoolArray

    def labels(self) -> tuple[BoolArray, BoolArray]:
        """(K, N, 3) labels and masks as :func:`vsg_sim.data.labels.pair_labels` defines them:
        state where the object survives with a state, position where it survives, instance
        always."""
        alive = ~self.outcomes[:, :, 2]
        mask = np.stack([alive & self.has_state[None, :], alive, np.ones_like(alive)], axis=2)
        return self.outcomes & mask, mask


@dataclass(frozen=True)
class SampledOutcomes:
    """``count`` further outcomes of every reference -> rescan pair of a synthetic set."""

    count: int
    seed: int
    pairs: dict[tuple[str, str], PairSampledOutcomes]

    def __len__(self) -> int:
        return len(self.pairs)

    def __iter__(self) -> Iterator[PairSampledOutcomes]:
        return iter(self.pairs.values())

    def pair(self, reference_id: str, rescan_id: str) -> PairSampledOutcomes:
        try:
            return self.pairs[(reference_id, rescan_id)]
        except KeyError:
            raise KeyError(
                f"no futures for pair ({reference_id}, {rescan_id}); {len(self.pairs)} pairs known"
            ) from None


def sample_outcomes(
    config: SynthConfig,
    count: int,
    seed: int = 0,
    taxonomy: Taxonomy | None = None,
    scenes: Iterable[str] | None = None,
) -> SampledOutcomes:
    """``count`` independent futures of every reference -> rescan pair (module docstring).

    Args:
        config: the configuration the data set was generated with
            (:func:`vsg_sim.synth.read_config`).
        count: futures per pair (>= 0).
        seed: the futures' seed (with the data seed).
        scenes: only these reference ids (all when ``None``).
    """
    if isinstance(count, bool) or not isinstance(count, int) or count < 0:
        raise SynthError(f"futures count must be an integer >= 0, got {count!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SynthError(f"futures seed must be a non-negative int, got {seed!r}")
    taxonomy = taxonomy or default_taxonomy()
    drafts = draft_scenes(config, np.random.default_rng(config.seed), taxonomy)
    probs = change_probabilities(
        drafts,
        taxonomy,
        config.state_change_rate,
        strength=config.context_strength,
        rate_scale=config.class_rate_scale,
    )
    wanted = None if scenes is None else set(scenes)
    pairs: dict[tuple[str, str], PairSampledOutcomes] = {}
    for i, (d, p) in enumerate(zip(drafts, probs, strict=True)):
        if wanted is not None and d.scene_id not in wanted:
            continue
        objs = d.builder.objs
        order = np.argsort([o.iid for o in objs], kind="stable")
        ids = np.array([objs[k].iid for k in order], dtype=np.int64)
        has_state = np.array([bool(objs[k].states) for k in order], dtype=bool)
        can_change = np.array([bool(alternative_states(o, taxonomy)) for o in objs])
        for j, rescan_id in enumerate(d.rescan_ids):
            out = np.zeros((count, len(objs), 3), dtype=bool)
            for k in range(count):
                rng = np.random.default_rng(np.random.SeedSequence([config.seed, seed, i, j, k]))
                o = draw_outcome(d, p, rng)
                changed = o.state_changed & can_change
                out[k] = np.stack([changed[order] & has_state, o.moved[order], o.removed[order]], 1)
            pairs[(d.scene_id, rescan_id)] = PairSampledOutcomes(
                d.scene_id, rescan_id, ids, has_state, out
            )
    if wanted is not None and (missing := wanted - {k[0] for k in pairs}):
        raise SynthError(f"scenes {sorted(missing)[:3]} are not in this generator config")
    return SampledOutcomes(count, seed, pairs)
