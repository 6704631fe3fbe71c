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


def test_seeds_train_evaluate_and_summarise(synthetic_root: Path, tmp_path: Path, capsys) -> None:
    """Two seeds with tiny budgets: every seed reported, their mean with a clustered interval,
    the same evaluation episodes for both; a resume of the finished run trains nothing."""
    out = tmp_path / "seeds"
    args = ["seeds", "--seeds", "1,2", "--timesteps", "64", "--n-envs", "1", "--dataset",
            str(synthetic_root), "--train-split", "train", "--evaluations", "1,3,30000",
            "--planners", "coverage", "--out", str(out), "--no-progress"]  # fmt: skip
    assert main(args) == 0
    doc = json.loads((out / "seeds.json").read_text())
    (setting,) = doc["summary"]["settings"]
    against = setting["against"]["coverage"]
    assert len(against["per_seed_minus_m"]) == 2 and setting["episodes"] == 3
    mean = against["mean_minus_m"]["value"]
    assert mean == pytest.approx(sum(against["per_seed_minus_m"]) / 2, abs=2e-3)
    assert setting["intervals"]["unit"] == "scene" and doc["selected_on"] == "none"
    assert (out / "seed1" / "policy.pt").exists() and (out / "seed2" / "policy.pt").exists()
    assert "| 1 | 3 | coverage |" in (out / "seeds.md").read_text()
    capsys.readouterr()
    assert main([*args, "--resume"]) == 0
    assert json.loads((out / "seeds.json").read_text())["summary"] == doc["summary"]
