"""Packed batches of the set policy give the full rows' outputs (issue 23: training speed)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from vsg_sim.envs.observation import flat_feature_names  # noqa: E402
from vsg_sim.rl.policy import VISITED  # noqa: E402
from vsg_sim.rl.set_batching import MASKED, kept_objects, pack  # noqa: E402
from vsg_sim.rl.set_policy import SetPointerNetwork, SetPolicyConfig  # noqa: E402

F = len(flat_feature_names(True))


def _scenes(k: int, m: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(K, M * F + 1) observations of scenes of 1..M objects (padding after them, some
    visited), (K, M) masks (valid and unvisited), (K, M, M) distances."""
    g = np.random.default_rng(seed)
    x = np.zeros((k, m, F), np.float32)
    sizes = g.integers(1, m + 1, k)
    valid = np.arange(m)[None] < sizes[:, None]
    x[..., 0] = valid
    x[..., VISITED] = valid & (g.random((k, m)) < 0.3)
    x[..., 2] = x[..., VISITED] * (g.random((k, m)) < 0.5)
    x[..., 3] = g.random((k, m)) * 8 * valid
    x[np.arange(k)[:, None], np.arange(m), 6 + g.integers(0, 41, (k, m))] = valid
    x[..., -3:] = g.random((k, m, 3)) * valid[..., None]
    goal = g.integers(1, 4, (k, 1)).astype(np.float32)
    obs = np.concatenate([x.reshape(k, -1), goal], 1)
    mask = valid & (x[..., VISITED] < 0.5)
    none_left = ~mask.any(1)
    mask[none_left, 0] = True  # an ended episode's row: some action still accepted
    pts = g.random((k, m, 2)) * 6
    dist = np.linalg.norm(pts[:, :, None] - pts[:, None], axis=-1).astype(np.float32)
    return obs, mask, dist


def _full(net: SetPointerNetwork, obs: np.ndarray, mask: np.ndarray, dist: np.ndarray):  # type: ignore[no-untyped-def]
    """The reference: the network on every object row, masked."""
    with torch.no_grad():
        logits, value = net(torch.from_numpy(obs), torch.from_numpy(dist))
    return logits.masked_fill(~torch.from_numpy(mask), MASKED), value


@pytest.mark.parametrize("layers", [0, 1, 2])
@pytest.mark.parametrize("overhead", [0.0, 64.0, 1e9])
def test_packed_groups_give_the_full_rows_logits_and_values(layers: int, overhead: float) -> None:
    net = SetPointerNetwork(SetPolicyConfig(F, hidden=32, heads=4, layers=layers))
    obs, mask, dist = _scenes(40, 12)
    want_logits, want_value = _full(net, obs, mask, dist)
    groups = pack(obs, mask, dist, np.arange(40), F, overhead)
    assert sorted(np.concatenate([g.rows for g in groups]).tolist()) == list(range(40))
    assert all(g.kept.shape[1] <= 12 for g in groups)
    with torch.no_grad():
        for g in groups:
            logits, value = net(torch.from_numpy(g.obs), torch.from_numpy(g.dist))
            got = logits.numpy()
            for j, row in enumerate(g.rows):
                cols = g.index[j, g.allowed[j]]
                assert set(cols.tolist()) == set(np.flatnonzero(mask[row]).tolist())
                np.testing.assert_allclose(
                    got[j, g.allowed[j]], want_logits[row, cols].numpy(), atol=1e-5, rtol=1e-5
                )
            np.testing.assert_allclose(value.numpy(), want_value[g.rows].numpy(), atol=1e-5)


def test_kept_objects_are_the_allowed_and_the_open_ones() -> None:
    obs, mask, _ = _scenes(10, 6, seed=2)
    x = obs[:, :-1].reshape(10, 6, F)
    open_ = (x[..., 0] > 0.5) & (x[..., VISITED] < 0.5)
    np.testing.assert_array_equal(kept_objects(obs, mask, F), mask | open_)


def test_positions_map_actions_to_the_groups_columns() -> None:
    obs, mask, dist = _scenes(30, 9, seed=4)
    actions = np.array([np.flatnonzero(r)[-1] for r in mask])
    for g in pack(obs, mask, dist, np.arange(30), F, 7.0):
        pos = g.positions(actions)
        np.testing.assert_array_equal(g.index[np.arange(len(g.rows)), pos], actions[g.rows])
        assert g.allowed[np.arange(len(g.rows)), pos].all()


def test_act_draws_what_the_full_rows_draw() -> None:
    """The rollout's actions, log-probs and values: as with the full rows (same torch seed)."""
    from vsg_sim.rl.set_ppo import _act

    net = SetPointerNetwork(SetPolicyConfig(F, hidden=32, layers=1))
    obs, mask, dist = _scenes(64, 15, seed=5)
    logits, value = _full(net, obs, mask, dist)
    m = int((15 - np.argmax(mask[:, ::-1], axis=1)).max())
    for greedy in (True, False):
        torch.manual_seed(7)
        action, logp, v = _act(net, obs, mask, dist, greedy=greedy)
        torch.manual_seed(7)
        crop = logits[:, :m]
        want = crop.argmax(-1) if greedy else torch.distributions.Categorical(logits=crop).sample()
        np.testing.assert_array_equal(action, want.numpy())
        ref = torch.log_softmax(crop, -1).gather(1, want[:, None])[:, 0]
        np.testing.assert_allclose(logp, ref.numpy(), atol=1e-5)
        np.testing.assert_allclose(v, value.numpy(), atol=1e-5)


def test_minibatch_terms_equal_the_full_rows() -> None:
    """The PPO terms of a minibatch of a rollout: the full rows' (log-prob of the taken
    action, entropy, value), in the order the packing returns."""
    from vsg_sim.rl import set_ppo

    net = SetPointerNetwork(SetPolicyConfig(F, hidden=32, layers=1))
    t, b, m = 3, 8, 12
    obs, mask, dist = _scenes(t * b, m, seed=6)
    roll = set_ppo._Rollout(t, b, obs.shape[1], m)
    roll.obs[:], roll.mask[:] = obs.reshape(t, b, -1), mask.reshape(t, b, m)
    g = np.random.default_rng(0)
    roll.act[:] = np.array([g.choice(np.flatnonzero(r)) for r in mask]).reshape(t, b)
    roll.live[:] = g.random((t, b)) < 0.8
    roll.episode[:] = np.arange(t * b).reshape(t, b)[::-1]
    roll.matrices = list(dist[::-1])
    idx = np.flatnonzero(roll.live.ravel())
    matrices = np.stack(roll.matrices)
    order, logp, entropy, value = set_ppo._minibatch_terms(net, roll, idx, matrices)
    assert sorted(order.tolist()) == idx.tolist()
    d = roll.obs.shape[-1]
    full_obs = roll.obs.reshape(-1, d)[order]
    full_mask = roll.mask.reshape(-1, roll.mask.shape[-1])[order]
    logits, want_value = _full(net, full_obs, full_mask, matrices[roll.episode.ravel()[order]])
    logp_all = torch.log_softmax(logits, -1)
    want_logp = logp_all.gather(1, torch.from_numpy(roll.act.ravel()[order])[:, None])[:, 0]
    want_entropy = -(logp_all.exp() * logp_all.clamp(min=-1e8)).sum(-1)
    np.testing.assert_allclose(logp.detach().numpy(), want_logp.numpy(), atol=1e-5)
    np.testing.assert_allclose(entropy.detach().numpy(), want_entropy.numpy(), atol=1e-5)
    np.testing.assert_allclose(value.detach().numpy(), want_value.numpy(), atol=1e-5)


def _losses(out: Path) -> list[dict[str, float]]:
    lines = [json.loads(x) for x in (out / "progress.jsonl").read_text().splitlines()]
    drop = {"steps_per_s", "setup_s"}
    return [{k: v for k, v in r.items() if k not in drop} for r in lines]


@pytest.mark.slow
def test_training_with_a_fixed_seed_is_deterministic_on_one_thread(
    synthetic_root: Path, tmp_path: Path
) -> None:
    from vsg_sim.rl.set_ppo import tiny_config, train_set_ppo

    cfg = tiny_config(
        dataset=str(synthetic_root), variability=None, split="train", timesteps=1024, threads=1
    )
    train_set_ppo(cfg, tmp_path / "a", progress=False)
    train_set_ppo(cfg, tmp_path / "b", progress=False)
    assert _losses(tmp_path / "a") == _losses(tmp_path / "b")
    a = torch.load(tmp_path / "a" / "last.pt", weights_only=True)["state_dict"]
    b = torch.load(tmp_path / "b" / "last.pt", weights_only=True)["state_dict"]
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_split_by_count_covers_every_row_in_sorted_ranges() -> None:
    from vsg_sim.rl.set_batching import split_by_count

    counts = np.random.default_rng(8).integers(1, 30, 200)
    for overhead, n_groups in ((0.0, len(np.unique(counts))), (1e9, 1), (64.0, None)):
        groups = split_by_count(counts, overhead)
        rows = np.concatenate(groups)
        assert sorted(rows.tolist()) == list(range(200))
        assert np.all(np.diff(counts[rows]) >= 0)  # contiguous ranges of the sorted counts
        if n_groups is not None:
            assert len(groups) == n_groups


def test_split_pointer_layer_equals_the_mlp_on_the_concatenation() -> None:
    """The pointer head's first layer, split by input, is the same function."""
    net = SetPointerNetwork(SetPolicyConfig(F, hidden=16, layers=1))
    g = torch.Generator().manual_seed(0)
    h, mean, goal = torch.randn(3, 5, 16, generator=g), torch.randn(3, 16), torch.randn(3, 1)
    with torch.no_grad():
        want = net.pointer(
            torch.cat([h, mean[:, None].expand(3, 5, 16), goal[:, None].expand(3, 5, 1)], -1)
        )
        got = net._pointer(h, mean, goal)
    torch.testing.assert_close(got, want[..., 0], atol=1e-6, rtol=1e-6)
