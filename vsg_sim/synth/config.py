"""Configuration of the synthetic generator and the real 3RScan figures it is calibrated to.

:class:`SynthConfig` holds everything that determines a data set besides the generator version
(:data:`GENERATOR_VERSION`); the ``REAL_*`` constants are change statistics of the real 3RScan
data set, computed for this project from the public ``3RScan.json`` metadata (478 references,
1004 rescans) and the 3DSSG labels of the 47 validation references: rescans per reference,
splits, change rates, per-class rates of the 47 validation scenes.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

GENERATOR_VERSION = 1
GROUND_TRUTH_FILE = "synthetic_ground_truth.json"
#: The longest visit sequence the generator writes, and the defaults of its knobs (chosen so
#: that the real cross-rescan persistence statistic is matched: docs/long_term.md).
MAX_VISITS = 20
DEFAULT_VISITS = 5
DEFAULT_HABIT_SPREAD = 1.0
DEFAULT_TIDY_FACTOR = 4.0
CONFIG_FILE = "synthetic_config.json"

#: Real 3RScan figures (module docstring): rescans per reference.
REAL_RESCAN_HISTOGRAM: tuple[tuple[int, int], ...] = (
    (1, 194), (2, 160), (3, 68), (4, 31), (5, 8), (6, 7), (7, 7), (9, 1), (11, 2),
)  # fmt: skip
REAL_SPLITS: tuple[int, int, int] = (385, 47, 46)
REAL_MOVED_RATE = 0.097
REAL_REMOVED_RATE = 0.0213
REAL_NONRIGID_RATE = 0.0136
PAPER_STATE_CHANGE_RATE = 0.21
#: label -> (n reference-rescan pairs, moved, removed, nonrigid) of the 47 validation scenes.
REAL_CLASS_RATES: dict[str, tuple[int, float, float, float]] = {
    "wall": (503, 0.0, 0.0, 0.0), "pillow": (239, 0.13, 0.075, 0.008),
    "chair": (171, 0.462, 0.029, 0.0), "plant": (136, 0.059, 0.037, 0.0),
    "cabinet": (134, 0.007, 0.007, 0.0), "shelf": (130, 0.031, 0.008, 0.0),
    "ceiling": (124, 0.0, 0.0, 0.0), "floor": (112, 0.0, 0.0, 0.0),
    "picture": (106, 0.009, 0.009, 0.0), "lamp": (100, 0.01, 0.02, 0.0),
    "curtain": (94, 0.0, 0.0, 0.245), "door": (92, 0.13, 0.0, 0.0),
    "object": (80, 0.05, 0.025, 0.0), "box": (78, 0.141, 0.026, 0.0),
    "table": (77, 0.286, 0.052, 0.0), "cushion": (73, 0.082, 0.014, 0.0),
    "window": (72, 0.0, 0.0, 0.0), "item": (72, 0.0, 0.028, 0.0),
    "blanket": (45, 0.022, 0.067, 0.222), "vase": (45, 0.0, 0.0, 0.0),
    "doorframe": (45, 0.0, 0.0, 0.0), "light": (43, 0.0, 0.023, 0.0),
    "kitchen cabinet": (42, 0.0, 0.0, 0.0), "decoration": (39, 0.0, 0.051, 0.0),
    "sink": (37, 0.108, 0.0, 0.0), "tv": (35, 0.0, 0.0, 0.0),
    "couch": (33, 0.394, 0.0, 0.0), "ottoman": (31, 0.645, 0.097, 0.0),
    "heater": (30, 0.0, 0.0, 0.0), "armchair": (29, 0.793, 0.069, 0.0),
    "tv stand": (29, 0.0, 0.0, 0.0), "bag": (29, 0.034, 0.034, 0.103),
    "side table": (28, 0.286, 0.214, 0.0), "radiator": (27, 0.0, 0.0, 0.0),
    "sofa": (27, 0.296, 0.0, 0.0), "commode": (26, 0.192, 0.0, 0.0),
    "trash can": (23, 0.522, 0.043, 0.0), "clutter": (23, 0.0, 0.087, 0.0),
    "coffee table": (19, 0.842, 0.0, 0.0), "stool": (19, 0.158, 0.0, 0.0),
    "clock": (19, 0.0, 0.0, 0.0), "bench": (18, 0.222, 0.0, 0.0),
    "toilet": (17, 0.529, 0.0, 0.0), "couch table": (17, 0.529, 0.118, 0.0),
    "desk": (16, 0.062, 0.0, 0.0), "bath cabinet": (15, 0.067, 0.0, 0.0),
    "shower wall": (15, 0.0, 0.0, 0.0), "towel": (15, 0.0, 0.0, 0.667),
    "flowers": (14, 0.071, 0.071, 0.0), "wardrobe": (13, 0.0, 0.0, 0.0),
    "printer": (13, 0.0, 0.0, 0.0), "windowsill": (13, 0.0, 0.0, 0.0),
    "clothes": (13, 0.0, 0.231, 0.0), "stove": (12, 0.0, 0.0, 0.0),
    "frame": (12, 0.0, 0.0, 0.0), "kitchen counter": (12, 0.0, 0.0, 0.0),
    "pack": (12, 0.0, 0.0, 0.0), "fireplace": (11, 0.0, 0.0, 0.0),
    "oven": (11, 0.0, 0.0, 0.0), "stand": (11, 0.091, 0.0, 0.0),
    "monitor": (11, 0.0, 0.0, 0.0), "menu": (10, 0.0, 0.0, 0.0),
    "showcase": (10, 0.0, 0.0, 0.0),
}  # fmt: skip


class SynthError(ValueError):
    """The synthetic generator was given an impossible request."""


# ---------------------------------------------------------------------------------------------
# Config
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SynthConfig:
    """Everything that determines a synthetic data set (with the generator version).

    Attributes:
        num_scenes: reference scans (3RScan: 478).
        splits: (train, validation, test) reference counts summing to ``num_scenes``; ``None``
            scales 3RScan's (385, 47, 46).
        rescan_histogram: ((rescans per reference, references), ...) of 3RScan; scaled to
            ``num_scenes`` by largest remainders.
        objects_per_scan: mean objects of a reference scan (3RScan: 32.3).
        min_objects, max_objects: bounds of a scan's object count (3RScan: 8, 81).
        activity_sigma: log-normal spread of the per-scene activity level.
        added_per_rescan: mean new objects per rescan (Poisson).
        min_move: smallest displacement of a moved object, metres (epsilon is 0.1).
        scan_noise: std of the centroid noise of non-moved objects, metres (clipped at 1.5 cm).
        state_change_rate: target share of state changes among objects carrying a state.
        seed: the one seed of all randomness.
        context_strength: ``s``, the power every object's context factors are raised to
            before the per-class scales are solved (:mod:`vsg_sim.synth.change`): 1 is the
            calibrated default, 0 leaves only the class rates (and what the support cascade
            implies), above 1 strengthens every factor; the per-class marginals are matched
            at every ``s``. The scene activity's spread is ``activity_sigma``.
        class_rate_scale: every class's target change rates (moved, removed and state change,
            :func:`vsg_sim.synth.change.change_probabilities`) multiplied by this factor
            before the per-class scales are solved (each target capped at 0.9): a per-class
            rate shift, as the misspecification study's test sets use (x0.5, x2). 1 (the
            default) leaves the calibrated rates, bit for bit. The drafted rooms do not
            depend on it.
        visits: 0 (default) for the single-visit form: every reference has its rescans drawn
            independently from it, as many as ``rescan_histogram`` says. ``T >= 1``: every
            reference has exactly ``T`` rescans, the visits of a chained change process (visit
            ``t + 1`` is drawn from the realised scene of visit ``t`` with the context
            recomputed; :mod:`vsg_sim.synth.visits`).
        habit_spread: log-normal spread ``sigma_h`` of the per-object habit factor of a visit
            sequence (mean 1; it multiplies the object's move and state-change factors at every
            visit and is not visible from the scene graph): 0 means no habit. Used only when
            ``visits >= 1``.
        tidy_factor: a sequence's object displaced from its home (its reference pose) is that
            many times as likely to move as the same object at home, and a displaced object
            that moves is put back home (where it fits) with probability
            :data:`vsg_sim.synth.visits.PUT_BACK`. Used only when ``visits >= 1``.
        visit_interval_days: mean days between two visits (the visit times of a sequence are
            cumulative exponential gaps with this mean). Used only when ``visits >= 1``.
    """

    num_scenes: int = 478
    splits: tuple[int, int, int] | None = None
    rescan_histogram: tuple[tuple[int, int], ...] = REAL_RESCAN_HISTOGRAM
    objects_per_scan: float = 32.3
    min_objects: int = 8
    max_objects: int = 81
    activity_sigma: float = 0.4
    added_per_rescan: float = 0.4
    min_move: float = 0.25
    scan_noise: float = 0.004
    state_change_rate: float = PAPER_STATE_CHANGE_RATE
    seed: int = 0
    context_strength: float = 1.0
    class_rate_scale: float = 1.0
    visits: int = 0
    habit_spread: float = DEFAULT_HABIT_SPREAD
    tidy_factor: float = DEFAULT_TIDY_FACTOR
    visit_interval_days: float = 7.0

    def __post_init__(self) -> None:
        if not isinstance(self.num_scenes, int) or self.num_scenes < 1:
            raise ValueError(
                f"SynthConfig.num_scenes must be a positive int, got {self.num_scenes!r}"
            )
        if self.splits is not None:
            if len(self.splits) != 3 or any(int(x) < 0 for x in self.splits):
                raise ValueError(
                    f"SynthConfig.splits must be 3 non-negative counts, got {self.splits}"
                )
            if sum(self.splits) != self.num_scenes:
                raise ValueError(
                    f"SynthConfig.splits {self.splits} sum to {sum(self.splits)}, "
                    f"not num_scenes={self.num_scenes}"
                )
        if not self.rescan_histogram or any(k < 1 or n < 0 for k, n in self.rescan_histogram):
            raise ValueError(
                "SynthConfig.rescan_histogram must be ((rescans >= 1, count >= 0), ...), "
                f"got {self.rescan_histogram}"
            )
        if sum(n for _, n in self.rescan_histogram) == 0:
            raise ValueError("SynthConfig.rescan_histogram holds no references")
        if not 1 <= self.min_objects <= self.max_objects:
            raise ValueError(
                f"SynthConfig needs 1 <= min_objects <= max_objects, got {self.min_objects}, "
                f"{self.max_objects}"
            )
        if not self.min_objects <= self.objects_per_scan <= self.max_objects:
            raise ValueError(
                f"SynthConfig.objects_per_scan={self.objects_per_scan} is outside "
                f"[{self.min_objects}, {self.max_objects}]"
            )
        if self.min_objects < 8:
            raise ValueError("SynthConfig.min_objects must be >= 8 (the room shell alone has 6+)")
        for name in ("activity_sigma", "added_per_rescan", "scan_noise"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"SynthConfig.{name} must be a finite number >= 0, got {v}")
        if self.scan_noise > 0.01:
            raise ValueError(f"SynthConfig.scan_noise must be <= 0.01 m, got {self.scan_noise}")
        if not (math.isfinite(self.min_move) and 0.15 <= self.min_move <= 1.0):
            raise ValueError(f"SynthConfig.min_move must be in [0.15, 1.0] m, got {self.min_move}")
        if not 0.0 <= self.state_change_rate <= 0.9:
            raise ValueError(
                f"SynthConfig.state_change_rate must be in [0, 0.9], got {self.state_change_rate}"
            )
        if not (
            isinstance(self.context_strength, int | float)
            and math.isfinite(self.context_strength)
            and 0.0 <= self.context_strength <= 4.0
        ):
            raise ValueError(
                f"SynthConfig.context_strength must be in [0, 4], got {self.context_strength!r}"
            )
        v = self.class_rate_scale
        if not (isinstance(v, int | float) and math.isfinite(v) and 0.0 < v <= 4.0):
            raise ValueError(f"SynthConfig.class_rate_scale must be in (0, 4], got {v!r}")
        if not isinstance(self.visits, int) or not 0 <= self.visits <= MAX_VISITS:
            raise ValueError(
                f"SynthConfig.visits must be an int in [0, {MAX_VISITS}] (0: single-visit form), "
                f"got {self.visits!r}"
            )
        for name, top in (("habit_spread", 2.0), ("tidy_factor", 20.0)):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and 0.0 <= v <= top):
                raise ValueError(f"SynthConfig.{name} must be in [0, {top:g}], got {v!r}")
        if self.tidy_factor < 1.0:
            raise ValueError(f"SynthConfig.tidy_factor must be >= 1, got {self.tidy_factor!r}")
        v = self.visit_interval_days
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise ValueError(f"SynthConfig.visit_interval_days must be > 0, got {v!r}")
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"SynthConfig.seed must be a non-negative int, got {self.seed!r}")

    def split_counts(self) -> tuple[int, int, int]:
        """(train, validation, test) reference counts."""
        if self.splits is not None:
            return (int(self.splits[0]), int(self.splits[1]), int(self.splits[2]))
        c = _scale_counts(list(REAL_SPLITS), self.num_scenes)
        return (c[0], c[1], c[2])

    def rescan_counts(self) -> dict[int, int]:
        """Rescans per reference -> number of references, scaled to ``num_scenes`` (a visit
        sequence set: ``visits`` rescans for every reference)."""
        if self.visits:
            return {self.visits: self.num_scenes}
        keys = [k for k, _ in self.rescan_histogram]
        scaled = _scale_counts([n for _, n in self.rescan_histogram], self.num_scenes)
        return {k: n for k, n in zip(keys, scaled, strict=True) if n > 0}

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        d["rescan_histogram"] = [list(x) for x in self.rescan_histogram]
        d["splits"] = list(self.splits) if self.splits is not None else None
        if self.context_strength == 1.0:
            del d["context_strength"]  # keeps the files of version-1 defaults byte-identical
        if self.class_rate_scale == 1.0:
            del d["class_rate_scale"]  # likewise
        if self.visits == 0:  # likewise: the sequence knobs mean nothing without visits
            for name in ("visits", "habit_spread", "tidy_factor", "visit_interval_days"):
                del d[name]
        return d

    @staticmethod
    def from_json(d: dict[str, Any]) -> SynthConfig:
        """The inverse of :meth:`to_json` (unknown keys raise ``ValueError`` naming them)."""
        known = {f.name for f in fields(SynthConfig)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"unknown SynthConfig fields {unknown}")
        kw = dict(d)
        if "rescan_histogram" in kw:
            kw["rescan_histogram"] = tuple((int(a), int(b)) for a, b in kw["rescan_histogram"])
        if kw.get("splits") is not None:
            kw["splits"] = tuple(int(x) for x in kw["splits"])
        return SynthConfig(**kw)


def _scale_counts(counts: list[int], total: int) -> list[int]:
    """Scale ``counts`` to sum to ``total`` by largest remainders (deterministic)."""
    s = sum(counts)
    raw = [c * total / s for c in counts]
    out = [math.floor(r) for r in raw]
    order = sorted(range(len(raw)), key=lambda i: (-(raw[i] - out[i]), i))
    for i in order[: total - sum(out)]:
        out[i] += 1
    return out


def read_config(root: Path | str) -> SynthConfig:
    """The :class:`SynthConfig` a synthetic data set was generated with (its
    ``synthetic_config.json``); raises :class:`SynthError` naming the file if it is missing,
    malformed or from another generator version."""
    path = Path(root) / CONFIG_FILE
    try:
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
    except FileNotFoundError:
        raise SynthError(f"{path}: not found; is {root} a synthetic data set?") from None
    except json.JSONDecodeError as exc:
        raise SynthError(f"{path}: malformed JSON ({exc.msg} at line {exc.lineno})") from None
    try:
        version = int(doc["generator_version"])
        config = SynthConfig.from_json(doc["config"])
    except (KeyError, TypeError, ValueError) as exc:
        raise SynthError(f"{path}: malformed generator config ({exc})") from None
    if version != GENERATOR_VERSION:
        raise SynthError(
            f"{path}: written by generator version {version}, this is version "
            f"{GENERATOR_VERSION}; regenerate the set to replay it"
        )
    return config
