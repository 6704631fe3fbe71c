"""Where episodes come from: the data set, its scan pairs, their transforms and ground truth.

:class:`EpisodeSource` loads the data set (default: the embedded synthetic one), draws a
(prior, realised) pair for a reset, computes the pair's ground-truth change flags and builds
(and caches) its :class:`~vsg_sim.envs.pair_world.PairWorld`. It knows nothing of rewards or steps.
"""

from __future__ import annotations

import os
from collections import OrderedDict
from collections.abc import Callable, Mapping
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal, Protocol, TypeVar

import numpy as np
import trimesh
from numpy.typing import NDArray

from vsg_sim.data.labels import pair_labels, scene_pairs
from vsg_sim.data.scene import SPLITS, Dataset, ObjectSet, Scene
from vsg_sim.data.taxonomy import Taxonomy
from vsg_sim.envs.config import EnvConfig, EpisodeError
from vsg_sim.envs.memory import world_built
from vsg_sim.envs.pair_world import PairWorld, build_pair_world
from vsg_sim.envs.world import load_backdrop

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
PairKey = tuple[str, str, str]  # (scene id, prior id, realised id)


class EpisodePair(Protocol):
    """What a reset needs of a built pair (a PairWorld, or its precomputed tables)."""

    @property
    def prior_id(self) -> str: ...
    @property
    def realised_id(self) -> str: ...
    @property
    def true_changed(self) -> BoolArray: ...


P = TypeVar("P", bound=EpisodePair)


@lru_cache(maxsize=4)
def _load_dataset(root: str, split: str) -> Dataset:
    """Only the split the env draws from is kept (a third of the memory of the whole default
    set); every split is read and checked, so the env refuses what ``validate`` refuses."""
    from vsg_sim.data.reader import load_dataset

    return load_dataset(Path(root), splits=(split,))


@lru_cache(maxsize=4)
def _sidecar_transforms(root: str) -> dict[str, FloatArray]:
    """Rescan -> reference transforms from a synthetic set's ground truth (empty if none).

    Short-form test rescans carry no transform in ``3RScan.json``; the generator's sidecar
    ``synthetic_ground_truth.json`` does, so the simulated (realised) scan can be placed.

    Raises:
        EpisodeError: the sidecar exists but cannot be read.
    """
    try:
        from vsg_sim.synth import GROUND_TRUTH_FILE, SynthError, load_ground_truth
    except ImportError:  # pragma: no cover
        return {}
    if not os.path.lexists(Path(root) / GROUND_TRUTH_FILE):
        return {}  # real 3RScan: no sidecar
    # a sidecar that is present but broken is an error, not "no transforms"
    try:
        truth = load_ground_truth(Path(root))
    except SynthError as exc:
        raise EpisodeError(f"rescan transforms: {exc}") from exc
    return {p.rescan_id: p.transform for p in truth}


class MissingTransformError(EpisodeError):
    """A scan of the pair has no transform to the scene's reference frame (and none was given)."""


def default_dataset_root() -> Path:
    """The embedded synthetic data set (generated and cached on first use by ``vsg_sim.synth``)."""
    try:
        from vsg_sim import synth
    except ImportError as exc:  # pragma: no cover - depends on the installed version
        raise EpisodeError(
            "the default data set needs vsg_sim.synth; pass dataset=<3RScan-format folder or Dataset>"
        ) from exc
    return Path(synth.default_dataset_root())


def pair_transform(
    scene: Scene,
    prior_id: str,
    realised_id: str,
    extra: Mapping[str, FloatArray] | None = None,
    unknown: Literal["error", "identity"] = "error",
) -> FloatArray:
    """(4, 4) transform taking ``realised_id`` coordinates into ``prior_id``'s frame.

    ``T = inv(T_prior->ref) @ T_realised->ref``. A scan without a transform (short-form test
    rescans) is looked up in ``extra`` (scan id -> rescan-to-reference transform, e.g. from a
    generator's ground truth); if it is not there either, ``unknown="identity"`` treats the
    frame as already aligned and ``"error"`` raises :class:`EpisodeError`.
    """
    mats = []
    for sid in (prior_id, realised_id):
        t = scene.to_reference(sid)
        if t is None and extra is not None:
            t = extra.get(sid)
        if t is None:
            if unknown == "identity":
                t = np.eye(4)
            else:
                raise MissingTransformError(
                    f"scene {scene.scene_id}: scan {sid} has no transform to the reference frame "
                    "(a short-form 3RScan test rescan); pass scan_transforms={scan_id: 4x4} or "
                    "EnvConfig(unknown_transform='identity') if its frame is already aligned"
                )
        mats.append(np.asarray(t, dtype=np.float64))
    return np.linalg.inv(mats[0]) @ mats[1]


class EpisodeSource:
    """The data set of one env and the pairs its episodes are drawn from (cached worlds).

    Args:
        dataset: a :class:`Dataset`, a 3RScan-format folder, or ``None`` (the default set).
        config: the env's options (split, max_objects, caches, transforms ...).
        taxonomy: decides which classes are structural.
        scan_transforms: scan id -> (4, 4) rescan-to-reference transform for scans without one.
    """

    def __init__(
        self,
        dataset: Dataset | str | Path | None,
        config: EnvConfig,
        taxonomy: Taxonomy,
        scan_transforms: Mapping[str, FloatArray] | None = None,
    ) -> None:
        self.config = config
        self.taxonomy = taxonomy
        self.scan_transforms: dict[str, FloatArray] = dict(scan_transforms or {})
        self._dataset: Dataset | None = None
        self._dataset_arg = dataset
        self._cache: OrderedDict[PairKey, PairWorld] = OrderedDict()
        self._unusable: dict[PairKey, tuple[str, str]] = {}  # key -> (kind, message)
        self._labels_cache: dict[PairKey, tuple[NDArray[np.int64], BoolArray]] = {}

    def set_root(self, root: str | Path) -> None:
        """Draw from another data set folder from now on (clears every cache if it differs)."""
        resolved = Path(root).resolve()
        if self._dataset_arg != resolved:
            self._dataset_arg, self._dataset = resolved, None
            self._cache.clear()
            self._labels_cache.clear()
            self._unusable.clear()

    @property
    def dataset(self) -> Dataset:
        """The data set episodes come from (loaded on first use)."""
        if self._dataset is None:
            arg = self._dataset_arg
            if isinstance(arg, Dataset):
                self._dataset = arg
            else:
                root = Path(default_dataset_root() if arg is None else arg).resolve()
                self._dataset = _load_dataset(str(root), self.config.split)
                for sid, t in _sidecar_transforms(str(root)).items():
                    self.scan_transforms.setdefault(sid, t)
        return self._dataset

    def split_scenes(self) -> tuple[Scene, ...]:
        ds = self.dataset
        scenes = ds.split(self.config.split)
        if not scenes:
            counts = {s: len(ds.split(s)) for s in SPLITS}
            raise EpisodeError(
                f"the data set holds no {self.config.split!r} scenes (scenes per split: {counts}); "
                "pass split=... or another data set"
            )
        return scenes

    # -- ground truth ----------------------------------------------------------------------------
    def inspectable(self, objects: ObjectSet) -> NDArray[np.int64]:
        """(N,) rows of the objects a robot may inspect (no floor, ceiling, structure)."""
        rows = [
            i
            for i, (lab, cid) in enumerate(zip(objects.labels, objects.class_ids, strict=True))
            if lab not in ("floor", "ceiling")
            and (self.config.include_structural or not self.taxonomy.classes[int(cid)].structural)
        ]
        return np.array(rows, dtype=np.int64)

    def true_changes(
        self, scene: Scene, prior_id: str, realised_id: str
    ) -> tuple[NDArray[np.int64], BoolArray]:
        """Inspectable prior rows and whether each truly changed (any defined label; cached)."""
        key = (scene.scene_id, prior_id, realised_id)
        hit = self._labels_cache.get(key)
        if hit is None:
            hit = self._compute_true_changes(scene, prior_id, realised_id)
            self._labels_cache[key] = hit
        return hit

    def _compute_true_changes(
        self, scene: Scene, prior_id: str, realised_id: str
    ) -> tuple[NDArray[np.int64], BoolArray]:
        labels = pair_labels(scene, prior_id, realised_id, self.config.labels)
        changed: BoolArray = np.any(labels.y & labels.mask, axis=1)
        rows = self.inspectable(scene.scan(prior_id).objects)
        m = self.config.max_objects
        if len(rows) > m:
            if self.config.too_many_objects == "error":
                raise EpisodeError(
                    f"scan {prior_id} holds {len(rows)} objects to inspect, more than max_objects={m}; "
                    "raise max_objects or pass too_many_objects='truncate'"
                )
            rows = rows[:m]
        return rows, changed[rows]

    # -- worlds ----------------------------------------------------------------------------------
    def build(self, scene: Scene, prior_id: str, realised_id: str) -> PairWorld:
        """The pair's world, built now (never cached here)."""
        cfg = self.config
        rows, true_changed = self.true_changes(scene, prior_id, realised_id)
        t = pair_transform(
            scene, prior_id, realised_id, self.scan_transforms, cfg.unknown_transform
        )
        return build_pair_world(
            scene,
            prior_id,
            realised_id,
            rows,
            true_changed,
            t,
            cfg,
            self._backdrop(realised_id, t),
        )

    def _backdrop(self, scan_id: str, transform: FloatArray) -> trimesh.Trimesh | None:
        """The realised scan's real mesh in the prior frame, when asked for and present."""
        if not self.config.backdrop or isinstance(self._dataset_arg, Dataset):
            return None
        root = Path(default_dataset_root() if self._dataset_arg is None else self._dataset_arg)
        for folder in (root / scan_id, root / "scans" / scan_id):
            mesh = load_backdrop(folder, transform)
            if mesh is not None:
                return mesh
        return None

    def world_for(self, scene: Scene, prior_id: str, realised_id: str) -> PairWorld:
        """The pair's world, from the cache or built (and cached, LRU of ``cache_size``)."""
        key = (scene.scene_id, prior_id, realised_id)
        hit = self._cache.get(key)
        if hit is not None:
            self._cache.move_to_end(key)
            return hit
        layout = self.build(scene, prior_id, realised_id)
        world_built()  # now and then, freed heap pages go back to the kernel (envs/memory.py)
        if self.config.cache_size:
            self._cache[key] = layout
            while len(self._cache) > self.config.cache_size:
                self._cache.popitem(last=False)
        return layout

    def choose(
        self,
        options: Mapping[str, Any],
        n: int | None,
        rng: np.random.Generator,
        get: Callable[[Scene, str, str], P] | None = None,
    ) -> P:
        """The pair of a reset: ``options["pair"]`` / ``["scene_id"]`` or one drawn with ``rng``.

        ``get(scene, prior_id, realised_id)`` makes what the episode runs on (default
        :meth:`world_for`; the tables backend passes its table cache's lookup)."""
        fetch: Callable[[Scene, str, str], Any] = self.world_for if get is None else get
        ds = self.dataset
        pair = options.get("pair", self.config.pair)
        scene_id = options.get("scene_id", self.config.scene_id)
        if pair is not None:
            prior_id, realised_id = (str(p) for p in pair)
            scene = ds.scene_of_scan(prior_id)
            if not scene.has_scan(realised_id):
                raise EpisodeError(
                    f"pair {pair}: scan {realised_id} is not a scan of scene {scene.scene_id}"
                )
            if scene_id is not None and scene_id != scene.scene_id:
                raise EpisodeError(f"pair {pair} belongs to scene {scene.scene_id}, not {scene_id}")
            out: P = self._checked(fetch(scene, prior_id, realised_id), n)
            return out
        if scene_id is not None:
            scenes: tuple[Scene, ...] = (ds.scene(str(scene_id)),)
        else:
            scenes = self.split_scenes()
        scene_order = rng.permutation(len(scenes))
        need = n if n is not None else 1
        too_few = 0
        failures: dict[str, str] = {}  # first message of each kind of unusable pair
        for si in scene_order:
            scene = scenes[int(si)]
            pairs = scene_pairs(scene)
            if not pairs:
                continue
            for pi in rng.permutation(len(pairs)):
                prior_id, realised_id = pairs[int(pi)]
                key = (scene.scene_id, prior_id, realised_id)
                if key in self._unusable:
                    failures.setdefault(*self._unusable[key])
                    continue
                _, changed = self.true_changes(scene, prior_id, realised_id)
                if int(changed.sum()) < need:
                    too_few += 1
                    continue
                try:
                    built: P = fetch(scene, prior_id, realised_id)
                    return built
                except EpisodeError as exc:  # e.g. no room for the base: draw another pair
                    kind = type(exc).__name__  # one example message per kind of failure
                    self._unusable[key] = (kind, str(exc))
                    failures.setdefault(kind, str(exc))
        where = f"scene {scene_id}" if scene_id is not None else f"the {self.config.split!r} split"
        if failures:
            reasons = "; ".join(failures.values())
            raise EpisodeError(
                f"no usable scan pair in {where}: {too_few} pairs have fewer than {need} "
                f"changes, the others cannot be simulated: {reasons}"
            )
        raise EpisodeError(
            f"no scan pair of {where} has at least {need} changes among its objects; lower n"
        )

    @staticmethod
    def _checked(layout: P, n: int | None) -> P:
        k = int(layout.true_changed.sum())
        if n is not None and n > k:
            raise EpisodeError(
                f"pair ({layout.prior_id}, {layout.realised_id}) has {k} changes among its objects; "
                f"n={n} is larger"
            )
        if n is None and k == 0:
            raise EpisodeError(
                f"pair ({layout.prior_id}, {layout.realised_id}) has no changes to find"
            )
        return layout


__all__ = [
    "EpisodePair",
    "EpisodeSource",
    "MissingTransformError",
    "default_dataset_root",
    "pair_transform",
]
