"""Checkpoints are checked on load (issue 15 part 2): finite weights, calibration slopes > 0,
thresholds in [0, 1], the taxonomy wherever a checkpoint is used; NaN predictions are errors."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from tests.learning.toy import make_scan
from vsg_sim.data.taxonomy import Taxonomy, default_taxonomy
from vsg_sim.learning.checkpoint import CheckpointError, load_checkpoint
from vsg_sim.learning.inference import PredictionError, predictions_from_logits
from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT, Predictor

TAX = default_taxonomy()


def tampered(tmp_path: Path, change: Callable[[dict[str, Any]], None]) -> Path:
    """A copy of the shipped checkpoint with ``change`` applied to its plain dict."""
    raw = torch.load(DEFAULT_CHECKPOINT, map_location="cpu", weights_only=True)
    change(raw)
    out = tmp_path / "tampered.pt"
    torch.save(raw, out)
    return out


def first_weight(raw: dict[str, Any]) -> str:
    return next(
        k for k, v in raw["state_dict"].items() if v.is_floating_point() and k != "calibration"
    )


def test_shipped_checkpoint_passes_every_check() -> None:
    ck = load_checkpoint(DEFAULT_CHECKPOINT)  # the default taxonomy is checked
    assert (ck.model.calibration[0] > 0).all()
    assert all(0.0 <= t <= 1.0 for t in ck.thresholds)


def test_nan_weights_are_refused(tmp_path: Path) -> None:
    def poison(raw: dict[str, Any]) -> None:
        raw["state_dict"][first_weight(raw)].view(-1)[3] = float("nan")

    path = tampered(tmp_path, poison)
    with pytest.raises(CheckpointError, match=r"tampered.pt: weight '.+' holds 1 non-finite value"):
        load_checkpoint(path)


def test_infinite_calibration_is_refused(tmp_path: Path) -> None:
    path = tampered(
        tmp_path, lambda raw: raw["state_dict"]["calibration"].__setitem__((1, 2), float("inf"))
    )
    with pytest.raises(CheckpointError, match=r"weight 'calibration' holds 1 non-finite value"):
        load_checkpoint(path)


@pytest.mark.parametrize("slope", [-1.0, 0.0])
def test_calibration_slope_must_be_positive(tmp_path: Path, slope: float) -> None:
    path = tampered(
        tmp_path, lambda raw: raw["state_dict"]["calibration"].__setitem__((0, 1), slope)
    )
    with pytest.raises(
        CheckpointError, match=rf"calibration slope must be > 0 .*position {slope:g}"
    ):
        load_checkpoint(path)


def test_thresholds_must_be_probabilities(tmp_path: Path) -> None:
    path = tampered(tmp_path, lambda raw: raw.__setitem__("thresholds", [0.5, float("nan"), 0.5]))
    with pytest.raises(CheckpointError, match=r"thresholds .* are not all in \[0, 1\]"):
        load_checkpoint(path)


def test_taxonomy_is_checked_by_default_where_the_benchmark_loads(tmp_path: Path) -> None:
    """``Predictor.from_checkpoint`` without a taxonomy (what the benchmark calls) checks the
    project's taxonomy, the one the benchmark's data is read with."""
    path = tampered(tmp_path, lambda raw: raw.__setitem__("taxonomy_digest", "0" * 64))
    with pytest.raises(CheckpointError, match=r"trained with taxonomy 000000000000"):
        Predictor.from_checkpoint(path)
    with pytest.raises(CheckpointError, match=r"trained with taxonomy"):
        load_checkpoint(path)
    other = Taxonomy(TAX.classes[:-1], TAX.attributes, TAX.relationships)
    with pytest.raises(CheckpointError, match=r"taxonomy"):
        Predictor.from_checkpoint(DEFAULT_CHECKPOINT, other)


def test_benchmark_refuses_a_foreign_checkpoint(tmp_path: Path, tiny_root: Path, capsys) -> None:
    from vsg_sim.cli.benchmark import main

    path = tampered(tmp_path, lambda raw: raw.__setitem__("taxonomy_digest", "0" * 64))
    argv = [
        "--quick",
        "--data",
        str(tiny_root),
        "--checkpoint",
        str(path),
        "--out",
        str(tmp_path / "b"),
    ]
    assert main(argv) == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith("error: ") and "trained with taxonomy 000000000000" in last


def test_nan_prediction_is_an_error() -> None:
    """Even in the state column of objects without a state, which predict() sets to 0."""
    predictor = Predictor.from_checkpoint()
    rng = np.random.default_rng(0)
    scan = make_scan(
        "nan-scan", [int(c) for c in rng.integers(0, 30, 6)], rng.uniform(0, 4, (6, 3)).tolist()
    )
    assert np.isfinite(predictor.predict(scan).probabilities).all()
    with torch.no_grad():
        for p in predictor.model.parameters():
            p.fill_(float("nan"))
    with pytest.raises(
        PredictionError, match=r"scan nan-scan: the model predicted NaN for 6 of 6 objects"
    ):
        predictor.predict(scan)


def test_nan_in_batched_predictions_is_an_error() -> None:
    logits = torch.zeros(4, 3)
    logits[2, 0] = float("nan")
    y = torch.zeros(4, 3)
    gid = torch.tensor([0, 0, 1, 1])
    assert predictions_from_logits(torch.full((4, 3), float("inf")), y, y, gid).prob.max() == 1.0
    with pytest.raises(PredictionError, match=r"NaN for 1 of 4 objects \(first in graph 1\)"):
        predictions_from_logits(logits, y, y, gid)


def _lying_checkpoint(tmp_path: Path, how: str) -> Path:
    """The shipped checkpoint made to lie: cut, emptied, given other sizes, poisoned."""
    data = DEFAULT_CHECKPOINT.read_bytes()
    out = tmp_path / f"{how}.pt"
    if how == "truncated":
        out.write_bytes(data[: len(data) // 2])
    elif how == "empty":
        out.write_bytes(b"")
    elif how == "wrong architecture":  # the same weights, a model twice as wide
        raw = torch.load(DEFAULT_CHECKPOINT, map_location="cpu", weights_only=True)
        raw["hparams"] = {
            **raw["hparams"],
            "hidden_channels": 2 * raw["hparams"]["hidden_channels"],
        }
        torch.save(raw, out)
    else:
        raw = torch.load(DEFAULT_CHECKPOINT, map_location="cpu", weights_only=True)
        raw["state_dict"][first_weight(raw)].view(-1)[0] = float("inf")
        torch.save(raw, out)
    return out


LIES = {
    "truncated": "truncated or not a vsg_sim checkpoint",
    "empty": r"\(0 bytes; truncated",
    "wrong architecture": r"wrong architecture for its weights.*size mismatch",
    "non-finite": "non-finite value",
}


@pytest.mark.parametrize("how", list(LIES))
def test_a_lying_checkpoint_is_one_error_naming_it(tmp_path: Path, how: str, capsys) -> None:
    """Issue 25 part 4: the Python API raises a ValueError naming the file; the command line
    prints it on one line with exit status 2 (``evaluate`` reads the checkpoint first)."""
    from vsg_sim.cli.evaluate import main as evaluate_main

    path = _lying_checkpoint(tmp_path, how)
    with pytest.raises(CheckpointError, match=LIES[how]) as info:
        load_checkpoint(path)
    assert isinstance(info.value, ValueError) and str(info.value).startswith(f"{path}: ")
    assert evaluate_main(["--checkpoint", str(path)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {path}: "), err
