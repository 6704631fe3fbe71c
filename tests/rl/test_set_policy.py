"""The set-pointer policy, its masked PPO on the batched env and the ``set_ppo`` planner."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from vsg_sim.envs.observation import flat_feature_names  # noqa: E402
from vsg_sim.rl.planner import PolicyError  # noqa: E402
from vsg_sim.rl.set_policy import SetPointerNetwork, SetPolicyConfig  # noqa: E402

F = len(flat_feature_names(True))


def _batch(b: int, m: int, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor]:
    g = np.random.default_rng(seed)
    x = np.zeros((b, m, F), np.float32)
    x[..., 0] = 1.0
    x[..., 1] = g.random((b, m)) < 0.3
    x[..., 3] = g.random((b, m)) * 8
    x[np.arange(b)[:, None], np.arange(m), 6 + g.integers(0, 41, (b, m))] = 1.0
    x[..., -3:] = g.random((b, m, 3))
    obs = np.concatenate([x.reshape(b, -1), np.full((b, 1), 2.0, np.float32)], 1)
    pts = g.random((b, m, 2)) * 6
    dist = np.linalg.norm(pts[:, :, None] - pts[:, None], axis=-1).astype(np.float32)
    return torch.from_numpy(obs), torch.from_numpy(dist)


@pytest.mark.parametrize("layers", [0, 1, 2])
def test_shuffling_objects_shuffles_logits_and_keeps_the_value(layers: int) -> None:
    net = SetPointerNetwork(SetPolicyConfig(F, hidden=32, heads=4, layers=layers))
    obs, dist = _batch(3, 7)
    perm = torch.from_numpy(np.random.default_rng(1).permutation(7))
    x = obs[:, :-1].reshape(3, 7, F)[:, perm].reshape(3, -1)
    obs_p = torch.cat([x, obs[:, -1:]], 1)
    dist_p = dist[:, perm][:, :, perm]
    with torch.no_grad():
        logits, value = net(obs, dist)
        logits_p, value_p = net(obs_p, dist_p)
    assert logits.shape == (3, 7) and value.shape == (3,)
    torch.testing.assert_close(logits_p, logits[:, perm], atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(value_p, value, atol=1e-5, rtol=1e-5)


def test_padding_rows_change_nothing_for_the_real_objects() -> None:
    net = SetPointerNetwork(SetPolicyConfig(F, hidden=32, layers=1))
    obs, dist = _batch(2, 5)
    x = obs[:, :-1].reshape(2, 5, F)
    padded = torch.cat([x, torch.zeros(2, 3, F)], 1).reshape(2, -1)
    obs_pad = torch.cat([padded, obs[:, -1:]], 1)
    dist_pad = torch.zeros(2, 8, 8)
    dist_pad[:, :5, :5] = dist
    with torch.no_grad():
        a, va = net(obs, dist)
        b, vb = net(obs_pad, dist_pad)
    torch.testing.assert_close(b[:, :5], a, atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(vb, va, atol=1e-5, rtol=1e-5)


def test_masked_actions_get_zero_probability() -> None:
    from vsg_sim.rl.set_ppo import _act

    net = SetPointerNetwork(SetPolicyConfig(F, hidden=16, layers=1))
    obs, dist = _batch(64, 6, seed=3)
    mask = np.zeros((64, 6), bool)
    mask[:, [1, 4]] = True
    for greedy in (False, True):
        action, logp, _ = _act(net, obs.numpy(), mask, dist.numpy(), greedy=greedy)
        assert set(action.tolist()) <= {1, 4}
        assert np.all(logp > np.log(1e-6))  # all mass on the allowed two


def test_pairwise_network_without_distances_is_an_error() -> None:
    net = SetPointerNetwork(SetPolicyConfig(F, hidden=16, layers=1, pairwise=True))
    obs, _ = _batch(1, 4)
    with pytest.raises(ValueError, match="distances"):
        net(obs)
    with pytest.raises(ValueError, match="divide"):
        SetPolicyConfig(F, hidden=30, heads=4)


def test_tiny_training_run_writes_a_selected_checkpoint_the_planner_plays(
    synthetic_root: Path, tmp_path: Path
) -> None:
    from vsg_sim.rl.set_ppo import tiny_config, train_set_ppo

    cfg = tiny_config(
        dataset=str(synthetic_root), variability=None, split="train", timesteps=2048, threads=1
    )
    result = train_set_ppo(cfg, tmp_path, progress=False)
    assert result.timesteps >= 2048 and result.episodes > 0
    assert (tmp_path / "policy.pt").is_file() and (tmp_path / "last.pt").is_file()
    card = json.loads((tmp_path / "policy.json").read_text())
    assert card["selected_on"] == "validation" and card["selected_step"] > 0
    lines = [json.loads(x) for x in (tmp_path / "progress.jsonl").read_text().splitlines()]
    updates = [r for r in lines if r["event"] == "update"]
    assert updates and all(np.isfinite(r["distance_m"]) for r in updates)
    assert len([r for r in lines if r["event"] == "evaluate"]) == 2

    from vsg_sim.rl.evaluation import run_planner_episode
    from vsg_sim.rl.factory import make_env

    env = make_env(dataset=synthetic_root, split="validation", max_objects=96)  # predictions
    # the planner plays one episode of the env through the one episode loop
    from vsg_sim.planners import planner_class

    cls = planner_class("set_ppo")
    cls.check_policy(tmp_path / "policy.pt")
    distance, _ = run_planner_episode(env, "set_ppo", 5, 1, str(tmp_path / "policy.pt"))
    assert np.isfinite(distance) and distance >= 0


def test_planner_scores_equal_the_network_on_the_batched_env(synthetic_root: Path) -> None:
    """The planner's rows and distances are the batched env's observation (same logits)."""
    from vsg_sim.envs.batched import BatchedVectorEnv
    from vsg_sim.rl.set_planner import SetPPOPlanner

    net = SetPointerNetwork(SetPolicyConfig(len(flat_feature_names(False)), False, 16, 2, 1))
    env = BatchedVectorEnv(1, dataset=synthetic_root, split="validation", observation="flat", n=1)
    obs, _ = env.reset(seed=3)
    with torch.no_grad():
        want = net(torch.from_numpy(obs), torch.from_numpy(env.pairwise_distances()))[0][0]
    host = env.host
    host.reset(seed=3, options={"n": 1})  # the same pair and start as sub-env 0
    from vsg_sim.envs.inspection import planning_problem
    from vsg_sim.planners.base import Observation

    dist = host.distance_matrix()
    problem = planning_problem(host, np.where(np.isfinite(dist), dist, 1e4), 1, 0)
    k = problem.n_objects  # the network reads no probabilities; the planner's need wants some
    problem = dataclasses.replace(problem, change_probs=np.zeros((k, 3)))
    planner = SetPPOPlanner(network=net)
    planner.reset(problem)
    n = problem.n_objects
    got = planner.scores(Observation(0, np.zeros(n, bool), np.zeros(n, bool)))
    np.testing.assert_allclose(got, want[:n].numpy(), atol=1e-4)


def test_bad_checkpoints_are_one_clear_error(tmp_path: Path) -> None:
    from vsg_sim.rl.set_planner import SetPPOPlanner, load_set_policy

    with pytest.raises(PolicyError, match="needs a checkpoint"):
        SetPPOPlanner()
    with pytest.raises(PolicyError, match="does not exist"):
        load_set_policy(tmp_path / "none.pt")
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(PolicyError, match="cannot read"):
        load_set_policy(bad)
    other = tmp_path / "other.pt"
    torch.save({"format": "something/9"}, other)
    with pytest.raises(PolicyError, match="format"):
        load_set_policy(other)
    from vsg_sim.rl.set_ppo import SET_POLICY_FORMAT, save_checkpoint

    net = SetPointerNetwork(SetPolicyConfig(F, hidden=16, layers=1))
    save_checkpoint(tmp_path / "ok.pt", net, {"steps": 1})
    assert load_set_policy(tmp_path / "ok.pt").config == net.config
    blob = torch.load(tmp_path / "ok.pt", weights_only=True)
    blob["network"]["hidden"] = 32
    torch.save(blob, tmp_path / "wrong.pt")
    assert blob["format"] == SET_POLICY_FORMAT
    with pytest.raises(PolicyError, match="do not fit"):
        load_set_policy(tmp_path / "wrong.pt")


def test_batched_env_draws_n_from_n_values_per_episode(synthetic_root: Path) -> None:
    from vsg_sim.envs.batched import BatchedVectorEnv

    env = BatchedVectorEnv(4, dataset=synthetic_root, split="train", n_values=(1, 2))
    env.reset(seed=0)
    seen = set(env._n_required.tolist())
    for _ in range(40):
        env.step(np.argmax(env.action_masks(), axis=1))
        seen |= set(env._n_required.tolist())
    assert seen == {1, 2}
    with pytest.raises(ValueError, match="n_values"):
        BatchedVectorEnv(1, dataset=synthetic_root, n_values=(0,))
