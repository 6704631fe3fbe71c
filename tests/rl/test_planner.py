"""The ``ppo`` planner sees what the env's flat observation shows; bad policy files are named."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from vsg_sim.data.scene import Dataset, Scan
from vsg_sim.envs.change_detection import VSGChangeDetectionEnv
from vsg_sim.envs.inspection import planning_problem
from vsg_sim.envs.observation import flat_feature_names
from vsg_sim.planners import Observation, PlanningProblem
from vsg_sim.planners.random_valid import RandomValidPlanner
from vsg_sim.rl.planner import PolicyError, PPOPlanner, load_policy
from vsg_sim.rl.policy import ObjectSetNetwork
from vsg_sim.rl.training import POLICY_FORMAT

MAX = 24


def _variability(scan: Scan) -> tuple[np.ndarray, np.ndarray]:
    ids = scan.objects.instance_ids
    return ids, (ids[:, None] % 5 + np.arange(3)[None, :]) / 8.0


def _problem(env: VSGChangeDetectionEnv, n: int) -> PlanningProblem:
    """The episode's problem as the benchmark builds it, with the env's predictions."""
    return replace(planning_problem(env, env.distance_matrix(), n, 0), change_probs=env.variability)


def _network(seed: int = 0) -> ObjectSetNetwork:
    torch.manual_seed(seed)
    net = ObjectSetNetwork(len(flat_feature_names(True)), True, hidden=16)
    for p in net.parameters():
        torch.nn.init.normal_(p, std=0.3)
    return net.eval()


def test_planner_scores_equal_the_network_on_the_envs_observation(dataset: Dataset) -> None:
    env = VSGChangeDetectionEnv(
        dataset, max_objects=MAX, observation="flat", variability=_variability, n=2
    )
    flat, info = env.reset(seed=3)
    net = _network()
    planner = PPOPlanner(network=net)
    problem = _problem(env, info["n_required"])
    planner.reset(problem)
    obs = Observation.initial(problem.n_objects)
    n = problem.n_objects
    for _ in range(3):
        with torch.no_grad():
            env_logits = net(torch.from_numpy(flat)[None, :])[0][0, :n].numpy()
        np.testing.assert_allclose(planner.scores(obs), env_logits, rtol=1e-5, atol=1e-5)
        target = planner.next_target(obs)
        assert target is not None and not obs.visited[target]
        flat, _, term, trunc, step = env.step(target)
        obs = obs.after_visit(target, bool(step["reading"].changed), step["distance"])
        if term or trunc:
            break


def test_random_valid_planner_never_repeats(dataset: Dataset) -> None:
    env = VSGChangeDetectionEnv(dataset, max_objects=MAX, variability=_variability)
    env.reset(seed=0)
    problem = _problem(env, 1)
    planner = RandomValidPlanner()
    planner.reset(problem)
    obs = Observation.initial(problem.n_objects)
    seen = []
    while (t := planner.next_target(obs)) is not None:
        seen.append(t)
        obs = obs.after_visit(t, False, 0.0)
    assert sorted(seen) == list(range(problem.n_objects))


def _write(tmp: Path, net: ObjectSetNetwork, card: dict | None = None) -> Path:
    path = tmp / "p.pt"
    torch.save(net.state_dict(), path)
    card = card or {
        "format": POLICY_FORMAT,
        "network": {"object_features": net.object_features, "with_variability": True, "hidden": 16},
    }
    path.with_suffix(".json").write_text(json.dumps(card))
    return path


def test_policy_files_load_and_bad_ones_are_named(tmp_path: Path) -> None:
    net = _network()
    path = _write(tmp_path, net)
    loaded = load_policy(path)
    x = torch.rand(1, MAX * net.object_features + 1)
    torch.testing.assert_close(loaded(x)[0], net(x)[0])
    with pytest.raises(PolicyError, match="does not exist"):
        load_policy(tmp_path / "missing.pt")
    path.with_suffix(".json").unlink()
    with pytest.raises(PolicyError, match="card"):
        load_policy(path)
    bad = _network()
    with torch.no_grad():
        next(bad.parameters())[0, 0] = float("nan")
    with pytest.raises(PolicyError, match="not finite"):
        load_policy(_write(tmp_path, bad))
    card = {"format": 99, "network": {}}
    with pytest.raises(PolicyError, match="format"):
        load_policy(_write(tmp_path, net, card))


@pytest.mark.parametrize(
    "how", ["truncated", "empty", "wrong architecture", "non-finite", "foreign"]
)
def test_a_lying_policy_is_one_error_naming_it(tmp_path: Path, how: str, capsys) -> None:
    """Issue 25 part 4: PolicyError (a ValueError) naming the file; ``rl evaluate`` prints it
    on one line with exit status 2, before it makes any env."""
    from vsg_sim.cli.rl import main as rl_main

    net = _network()
    if how == "non-finite":
        with torch.no_grad():
            next(net.parameters())[0, 1] = float("inf")
    path = _write(tmp_path, net)
    data = path.read_bytes()
    if how == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif how == "empty":
        path.write_bytes(b"")
    elif how == "wrong architecture":  # the card promises a wider network than the weights
        card = json.loads(path.with_suffix(".json").read_text())
        card["network"]["hidden"] = 32
        path.with_suffix(".json").write_text(json.dumps(card))
    elif how == "foreign":  # a DeltaVSG checkpoint where the policy should be
        from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT

        path.write_bytes(DEFAULT_CHECKPOINT.read_bytes())
    expect = {
        "truncated": "cannot read its weights",
        "empty": r"cannot read its weights \(0 bytes",
        "wrong architecture": "do not fit the network its card describes.*size mismatch",
        "non-finite": "is not finite",
        "foreign": "do not fit the network its card describes",
    }[how]
    with pytest.raises(PolicyError, match=expect) as info:
        load_policy(path)
    assert isinstance(info.value, ValueError) and str(path) in str(info.value)
    status = rl_main(["evaluate", "--planners", "ppo", "--policy", str(path), "--episodes", "1"])
    err = capsys.readouterr().err.splitlines()
    assert status == 2 and len(err) == 1 and err[0].startswith(f"error: policy {path}: "), err
