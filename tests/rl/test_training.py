"""Training and evaluating the PPO baseline through the CLI, with tiny budgets."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vsg_sim.cli.rl import main
from vsg_sim.rl.training import PPOConfig

pytest.importorskip("sb3_contrib")


def test_config_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match="timesteps"):
        PPOConfig(timesteps=0)
    with pytest.raises(ValueError, match="n_values"):
        PPOConfig(n_values=(0,))
    with pytest.raises(ValueError, match="gamma"):
        PPOConfig(gamma=1.5)


def test_train_then_evaluate_smoke(synthetic_root: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "ppo"
    args = ["--dataset", str(synthetic_root), "--no-progress"]
    assert main(["train", "--out", str(out), "--timesteps", "64", "--n-envs", "1",
                 "--split", "train", "--n-values", "1,2", *args]) == 0  # fmt: skip
    card = json.loads((out / "policy.json").read_text())
    assert card["timesteps"] >= 64 and card["config"]["seed"] == 0
    assert (out / "policy.pt").stat().st_size < 1_000_000 and (out / "model.zip").exists()
    code = main(["evaluate", "--policy", str(out / "policy.pt"), "--episodes", "1", "--n", "1",
                 "--split", "test", "--out", str(out), *args])  # fmt: skip
    assert code == 0
    result = json.loads((out / "evaluation.json").read_text())
    assert set(result["summary"]["planners"]) == {"ppo", "random", "coverage", "expected_distance"}
    assert "| ppo |" in capsys.readouterr().out


def test_cli_errors_are_one_line(tmp_path: Path, capsys) -> None:
    assert main(["evaluate", "--policy", str(tmp_path / "none.pt"), "--episodes", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: policy") and "Traceback" not in err
