"""Every command line's flags against its config dataclass: one source of defaults.

For each command with a config dataclass:

* with no flags, every field of the config built from the parsed arguments has the dataclass
  default (so every flag's default is its field's, whatever conversion sits between them);
* every field is either reached by a flag (setting the flag changes that field to the value
  given) or listed, with a reason, in the command module's ``FIELDS_WITHOUT_FLAGS``.

Nested configs are checked field by field (``embedding.level``, ``expected.draws``). A new field
without a flag or a listed reason fails here, as does a hand-written default that drifts.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from vsg_sim.benchmark import BenchmarkConfig
from vsg_sim.benchmark.protocol import PROTOCOLS
from vsg_sim.cli import benchmark as benchmark_cli
from vsg_sim.cli import data as data_cli
from vsg_sim.cli import experiments as experiments_cli
from vsg_sim.cli import experiments_args
from vsg_sim.cli import rl as rl_cli
from vsg_sim.cli import train as train_cli
from vsg_sim.cli.common import field_default
from vsg_sim.data.labels import LabelConfig
from vsg_sim.learning.experiments import Plan
from vsg_sim.learning.experiments.real_study import RealPlan
from vsg_sim.learning.experiments.studies import StudyPlan
from vsg_sim.learning.training import TrainConfig
from vsg_sim.rl.evaluation import EvalConfig
from vsg_sim.rl.training import PPOConfig
from vsg_sim.synth import SynthConfig

#: flag arguments -> the value the field takes
Reach = dict[str, tuple[list[str], Any]]


@dataclass(frozen=True)
class Command:
    """One command line and the config it builds."""

    name: str
    parser: Callable[[], argparse.ArgumentParser]
    base: list[str]  # the required arguments
    build: Callable[[argparse.Namespace], Any]
    config: type
    nested: tuple[str, ...]  # fields that are configs themselves, checked field by field
    reach: Reach
    without_flags: dict[str, str]

    def parse(self, extra: list[str]) -> Any:
        return self.build(self.parser().parse_args([*self.base, *extra]))


TRAIN_REACH: Reach = {
    "model": (["--model", "mlp"], "mlp"),
    "model_kwargs": (["--model-arg", "hidden_channels=8"], {"hidden_channels": 8}),
    "epochs": (["--epochs", "7"], 7),
    "batch_size": (["--batch-size", "4"], 4),
    "lr": (["--lr", "0.01"], 0.01),
    "weight_decay": (["--weight-decay", "0.001"], 0.001),
    "gamma": (["--gamma", "1.5"], 1.5),
    "pos_weight": (["--pos-weight", "none"], "none"),
    "sampling": (["--sampling", "positives"], "positives"),
    "patience": (["--patience", "2"], 2),
    "validation_fraction": (["--validation-fraction", "0.3"], 0.3),
    "seed": (["--seed", "3"], 3),
    "calibration": (["--calibration", "none"], "none"),
    "futures": (["--futures", "3"], 3),
    "future_weight": (["--future-weight", "future"], "future"),
    "pairs": (["--pairs", "reference"], "reference"),
    "perception": (["--perception", "poor"], "poor"),
    "perception_seed": (["--perception-seed", "5"], 5),
    "embedding.level": (["--level", "nyu40"], "nyu40"),
    "embedding.encoding": (["--encoding", "pca"], "pca"),
    "embedding.dim": (["--dim", "48"], 48),
    "embedding.tau_m": (["--tau", "1.5"], 1.5),
    "embedding.tau_percentile": (["--tau-percentile", "50"], 50.0),
    "embedding.edge_frame": (["--edge-frame", "scan"], "scan"),
    "embedding.use_attributes": (["--no-attributes"], False),
    "embedding.node_geometry": (["--node-geometry"], True),
    "embedding.edge_relations": (["--edge-relations", "both"], "both"),
    "labels.epsilon": (["--epsilon", "0.2"], 0.2),
    "labels.position_rule": (["--position-rule", "centroid"], "centroid"),
}

BENCHMARK_REACH: Reach = {
    "data": (["--data", "some/data"], Path("some/data")),
    "split": (["--split", "validation"], "validation"),
    "planners": (["--planners", "coverage,vsg"], ("coverage", "vsg")),
    "n_values": (["--n", "1,3"], (1, 3)),
    "seed": (["--seed", "4"], 4),
    "workers": (["--workers", "2"], 2),
    "checkpoint": (["--checkpoint", "c.pt"], Path("c.pt")),
    "policy": (["--policy", "p.pt"], Path("p.pt")),
    "max_pairs": (["--max-pairs", "5"], 5),
    "record_pairs": (["--record-pairs", "0"], 0),
    "out": (["--out", "elsewhere"], Path("elsewhere")),
    "protocol": (["--protocol", "paper"], PROTOCOLS["paper"]),
    "odometry_translation_noise": (["--odometry-noise", "0.02"], 0.02),
    "odometry_rotation_noise": (["--odometry-yaw-noise", "0.01"], 0.01),
    "false_positive_rate": (["--false-positive-rate", "0.1"], 0.1),
    "false_negative_rate": (["--false-negative-rate", "0.2"], 0.2),
}

SYNTH_REACH: Reach = {
    "num_scenes": (["--scenes", "20"], 20),
    "seed": (["--seed", "2"], 2),
    "context_strength": (["--context-strength", "0"], 0.0),
    "class_rate_scale": (["--class-rate-scale", "2"], 2.0),
    "activity_sigma": (["--activity-spread", "0.2"], 0.2),
    "objects_per_scan": (["--objects-per-scan", "14"], 14.0),
    "max_objects": (["--max-objects", "60"], 60),
    "visits": (["--visits", "3"], 3),
    "habit_spread": (["--habit-spread", "0"], 0.0),
    "tidy_factor": (["--tidy-factor", "2"], 2.0),
    "visit_interval_days": (["--visit-interval", "3"], 3.0),
}

LABEL_REACH: Reach = {
    "epsilon": (["--epsilon", "0.2"], 0.2),
    "position_rule": (["--position-rule", "centroid"], "centroid"),
}

PPO_REACH: Reach = {
    "timesteps": (["--timesteps", "10"], 10),
    "seed": (["--seed", "5"], 5),
    "n_envs": (["--n-envs", "2"], 2),
    "vec": (["--vec", "subproc"], "subproc"),
    "split": (["--split", "test"], "test"),
    "n_values": (["--n-values", "1,2"], (1, 2)),
    "max_objects": (["--max-objects", "50"], 50),
    "variability": (["--variability", "none"], None),
    "dataset": (["--dataset", "some/data"], "some/data"),
    "n_steps": (["--n-steps", "64"], 64),
    "batch_size": (["--batch-size", "32"], 32),
    "n_epochs": (["--n-epochs", "2"], 2),
    "learning_rate": (["--learning-rate", "0.001"], 0.001),
    "gamma": (["--gamma", "0.9"], 0.9),
    "gae_lambda": (["--gae-lambda", "0.9"], 0.9),
    "ent_coef": (["--ent-coef", "0"], 0.0),
    "clip_range": (["--clip-range", "0.1"], 0.1),
    "hidden": (["--hidden", "32"], 32),
    "reward_scale": (["--reward-scale", "1"], 1.0),
}

EVAL_REACH: Reach = {
    "episodes": (["--episodes", "5"], 5),
    "seed": (["--seed", "7"], 7),
    "n": (["--n", "2"], 2),
    "split": (["--split", "validation"], "validation"),
    "planners": (["--planners", "coverage"], ("coverage",)),
    "policy": (["--policy", "p.pt"], "p.pt"),
    "dataset": (["--dataset", "some/data"], "some/data"),
    "max_tries": (["--max-tries", "10"], 10),
}

PLAN_REACH: Reach = {
    "seeds": (["--seeds", "3,4"], (3, 4)),
    "models": (["--models", "mlp"], ("mlp",)),
    "tables": (["--tables", "1"], ("table1",)),
    "epochs": (["--epochs", "3"], 3),
    "patience": (["--patience", "2"], 2),
    "max_train_pairs": (["--max-train-pairs", "10"], 10),
    "split": (["--split", "validation"], "validation"),
    "quick": (["--quick"], True),
}

STUDY_REACH: Reach = {
    "seeds": (["--seeds", "3"], (3,)),
    "epochs": (["--epochs", "3"], 3),
    "patience": (["--patience", "2"], 2),
    "futures": (["--futures", "2"], 2),
    "pairs": (["--pairs", "all"], "all"),
    "edge_relations": (["--edge-relations", "sender"], "sender"),
    "expected.draws": (["--draws", "10"], 10),
    "expected.bootstrap": (["--bootstrap", "20"], 20),
    "split": (["--split", "test"], "test"),
    "quick": (["--quick"], True),
}

REAL_REACH: Reach = {
    "seeds": (["--seeds", "3"], (3,)),
    "folds": (["--folds", "3"], 3),
    "epochs": (["--epochs", "3"], 3),
    "patience": (["--patience", "2"], 2),
    "bootstrap": (["--bootstrap", "20"], 20),
    "quick": (["--quick"], True),
}

COMMANDS = [
    Command(
        "train",
        train_cli.build_parser,
        [],
        train_cli.config_from_args,
        TrainConfig,
        ("embedding", "labels"),
        TRAIN_REACH,
        train_cli.FIELDS_WITHOUT_FLAGS,
    ),
    Command(
        "benchmark",
        benchmark_cli.build_parser,
        [],
        benchmark_cli.config_from_args,
        BenchmarkConfig,
        (),
        BENCHMARK_REACH,
        benchmark_cli.FIELDS_WITHOUT_FLAGS,
    ),
    Command(
        "data generate",
        data_cli.build_parser,
        ["generate", "--out", "x"],
        data_cli.synth_config_from_args,
        SynthConfig,
        (),
        SYNTH_REACH,
        data_cli.FIELDS_WITHOUT_FLAGS,
    ),
    *(
        Command(
            f"data {sub}",
            data_cli.build_parser,
            base,
            data_cli.label_config_from_args,
            LabelConfig,
            (),
            LABEL_REACH,
            {},
        )
        for sub, base in (("stats", ["stats"]), ("labels", ["labels", "--from", "a", "--to", "b"]))
    ),
    Command(
        "rl train",
        rl_cli.build_parser,
        ["train", "--out", "x"],
        rl_cli.ppo_config_from_args,
        PPOConfig,
        (),
        PPO_REACH,
        rl_cli.FIELDS_WITHOUT_FLAGS["train"],
    ),
    Command(
        "rl evaluate",
        rl_cli.build_parser,
        ["evaluate"],
        rl_cli.eval_config_from_args,
        EvalConfig,
        (),
        EVAL_REACH,
        rl_cli.FIELDS_WITHOUT_FLAGS["evaluate"],
    ),
    Command(
        "experiments (tables)",
        experiments_cli.build_parser,
        ["--out", "x"],
        experiments_args.plan_from_args,
        Plan,
        (),
        PLAN_REACH,
        experiments_args.FIELDS_WITHOUT_FLAGS["Plan"],
    ),
    Command(
        "experiments (studies)",
        experiments_cli.build_parser,
        ["--out", "x", "--table", "expected"],
        experiments_args.study_plan_from_args,
        StudyPlan,
        ("expected",),
        STUDY_REACH,
        experiments_args.FIELDS_WITHOUT_FLAGS["StudyPlan"],
    ),
    Command(
        "experiments (real)",
        experiments_cli.build_parser,
        ["--out", "x", "--table", "real", "--real-root", "r"],
        experiments_args.real_plan_from_args,
        RealPlan,
        (),
        REAL_REACH,
        experiments_args.FIELDS_WITHOUT_FLAGS["RealPlan"],
    ),
]


def field_names(cls: type, nested: tuple[str, ...]) -> list[str]:
    """The fields of ``cls``, those in ``nested`` replaced by their own (``embedding.level``)."""
    out = []
    for f in dataclasses.fields(cls):
        if f.name in nested:
            inner = type(field_default(cls, f.name))
            out += [f"{f.name}.{g.name}" for g in dataclasses.fields(inner)]
        else:
            out.append(f.name)
    return out


def value(config: Any, dotted: str) -> Any:
    for part in dotted.split("."):
        config = getattr(config, part)
    return config


def cases(pick: Callable[[Command], list[str]]) -> list[Any]:
    return [pytest.param(c, name, id=f"{c.name}: {name}") for c in COMMANDS for name in pick(c)]


@pytest.mark.parametrize("command", [pytest.param(c, id=c.name) for c in COMMANDS])
def test_every_field_has_a_flag_or_a_reason(command: Command) -> None:
    fields = set(field_names(command.config, command.nested))
    reached, listed = set(command.reach), set(command.without_flags)
    assert not reached & listed, f"both reached and listed: {sorted(reached & listed)}"
    assert fields - reached - listed == set(), "fields with neither a flag nor a listed reason"
    assert (reached | listed) - fields == set(), "names that are no field of the config"
    assert all(reason.strip() for reason in command.without_flags.values())


@pytest.mark.parametrize(("command", "name"), cases(lambda c: field_names(c.config, c.nested)))
def test_no_flags_give_the_field_default(command: Command, name: str) -> None:
    assert value(command.parse([]), name) == value(command.config(), name)


@pytest.mark.parametrize(("command", "name"), cases(lambda c: list(c.reach)))
def test_each_flag_reaches_its_field(command: Command, name: str) -> None:
    argv, expected = command.reach[name]
    assert expected != value(command.config(), name), "choose a value other than the default"
    assert value(command.parse(argv), name) == expected


@pytest.mark.parametrize("command", [pytest.param(c, id=c.name) for c in COMMANDS])
def test_no_flags_give_the_default_config(command: Command) -> None:
    assert command.parse([]) == command.config()


def test_generated_flags_take_type_and_default_from_the_field() -> None:
    parser = rl_cli.build_parser()
    args = parser.parse_args(["train", "--out", "x"])
    for name in rl_cli.PPO_FIELD_FLAGS:
        assert getattr(args, name) == field_default(PPOConfig, name)
    with pytest.raises(SystemExit):
        parser.parse_args(["train", "--out", "x", "--n-steps", "1.5"])  # int field: int flag


def test_benchmark_n_text_round_trips() -> None:
    for values in [(1, 2, 3), (1, 3, 5), (4,), tuple(range(1, 11))]:
        assert benchmark_cli.parse_n(benchmark_cli.format_n(values)) == values
    assert benchmark_cli.format_n(range(1, 11)) == "1-10"
