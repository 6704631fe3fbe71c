"""The benchmark with localisation and sensing errors (issue 24, part 3).

Noise-free runs are pinned by ``test_golden.py`` (unmodified); here: the noise reaches the
env, the recording shows the believed beside the true path, bad rates are refused, and the
journal fingerprint of a noise-free run is the one before the noise fields existed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vsg_sim.benchmark import BenchmarkConfig, BenchmarkError, run_benchmark
from vsg_sim.benchmark.config import NOISE_FIELDS
from vsg_sim.benchmark.episodes import WorkerContext, WorkerSpec
from vsg_sim.benchmark.protocol import PROTOCOLS
from vsg_sim.benchmark.runner import config_fingerprint
from vsg_sim.cli.benchmark import main
from vsg_sim.recording.reader import read_recording

PLANNERS = ("coverage", "oracle")


def _config(root: Path, out: Path, **kw: object) -> BenchmarkConfig:
    return BenchmarkConfig(
        data=root, planners=PLANNERS, n_values=(1, 2), max_pairs=2, out=out, **kw
    )  # type: ignore[arg-type]


def test_noisy_run_records_believed_and_true_paths(synthetic_root: Path, tmp_path: Path) -> None:
    clean = run_benchmark(_config(synthetic_root, tmp_path / "clean"), progress=False)
    config = _config(
        synthetic_root,
        tmp_path / "noisy",
        odometry_translation_noise=0.05,
        odometry_rotation_noise=0.02,
        false_positive_rate=0.2,
        false_negative_rate=0.1,
        record_pairs=2,
    )
    doc = run_benchmark(config, progress=False)
    assert doc["summary"]["noise"] == {n: getattr(config, n) for n in NOISE_FIELDS}
    assert "noise" not in clean["summary"]
    assert "Noise (issue 24" in (tmp_path / "noisy" / "summary.md").read_text()
    assert doc["config"]["false_positive_rate"] == 0.2
    dist = lambda d: [e["distance"] for e in d["episodes"]]  # noqa: E731
    assert dist(doc) != dist(clean)  # the noise acts
    s = read_recording(tmp_path / "noisy" / "benchmark.rrd")
    assert s.believed and set(s.believed) <= set(s.trajectories)
    for key, believed in s.believed.items():
        true = s.trajectories[key]
        assert believed.shape[1] == 3 and len(believed) > 1
        # the same drawing height; the believed path leaves the true one as the drift grows
        assert np.allclose(believed[:, 2], true[0, 2])
    gaps = [np.linalg.norm(b[-1, :2] - s.trajectories[k][-1, :2]) for k, b in s.believed.items()]
    assert max(gaps) > 0.01
    assert not read_recording(tmp_path / "clean" / "benchmark.rrd").believed


def test_noise_reaches_the_env_only_when_set(synthetic_root: Path, tmp_path: Path) -> None:
    from vsg_sim.envs.config import EnvConfig

    rates = np.zeros((200, 3))
    plain = WorkerContext(WorkerSpec(_config(synthetic_root, tmp_path), str(synthetic_root), rates))
    assert plain.env.config == EnvConfig(split="test", max_objects=256, cache_size=0)
    noisy = _config(
        synthetic_root, tmp_path, odometry_translation_noise=0.01, false_negative_rate=0.3
    )
    env = WorkerContext(WorkerSpec(noisy, str(synthetic_root), rates)).env
    assert env.config.odometry.translation_noise == 0.01
    assert env.config.odometry.rotation_noise == 0.0
    assert env.config.sensor.false_negative_rate == 0.3
    assert env.config.sensor.false_positive_rate == 0.0


def test_noise_free_fingerprint_is_unchanged(synthetic_root: Path, tmp_path: Path) -> None:
    _, options = config_fingerprint(_config(synthetic_root, tmp_path), str(synthetic_root))
    assert not set(NOISE_FIELDS) & set(options)  # journals from before issue 24 resume
    _, noisy = config_fingerprint(
        _config(synthetic_root, tmp_path, false_positive_rate=0.1), str(synthetic_root)
    )
    assert noisy["false_positive_rate"] == 0.1


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"odometry_translation_noise": -0.01}, "odometry_translation_noise must be"),
        ({"odometry_rotation_noise": float("nan")}, "odometry_rotation_noise must be"),
        ({"false_positive_rate": 1.2}, "false_positive_rate must be"),
        ({"false_negative_rate": True}, "false_negative_rate must be"),
        (
            {"false_positive_rate": 0.1, "protocol": PROTOCOLS["paper"]},
            "sensing 'label' reveals the labels",
        ),
        (
            {"odometry_translation_noise": 0.1, "protocol": PROTOCOLS["paper"]},
            "odometry noise needs a base that drives",
        ),
    ],
)
def test_bad_noise_is_refused(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(BenchmarkError, match=match):
        BenchmarkConfig(**kwargs)  # type: ignore[arg-type]


def test_cli_refuses_noise_with_the_long_term_run(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    code = main(["--visits", "2", "--odometry-noise", "0.1", "--out", str(tmp_path / "x")])
    assert code != 0
    assert "--odometry-noise" in capsys.readouterr().err
