"""What a refused ``--resume`` names (:func:`vsg_sim.runtime.journal.differing_options`)."""

from __future__ import annotations

from typing import Any

from vsg_sim.runtime.journal import differing_options


def test_a_change_past_the_first_task_is_named() -> None:
    old: dict[str, Any] = {
        "seed": 0,
        "tasks": [{"config": {"k": 1, "epochs": 1}}, {"config": {"k": 3, "epochs": 1}}],
    }
    new = {
        "seed": 0,
        "tasks": [{"config": {"k": 1, "epochs": 1}}, {"config": {"k": 2, "epochs": 1}}],
    }
    assert differing_options(old, new) == [("tasks[*].config.k", (3, 2))]
    every = {
        "seed": 1,
        "tasks": [{"config": {"k": 1, "epochs": 2}}, {"config": {"k": 3, "epochs": 2}}],
    }
    assert differing_options(old, every) == [("seed", (0, 1)), ("tasks[*].config.epochs", (1, 2))]
    longer = {**old, "tasks": [*old["tasks"], {"config": {"k": 5, "epochs": 1}}]}
    assert differing_options(old, longer) == [
        ("tasks[*].config.epochs", (None, 1)),
        ("tasks[*].config.k", (None, 5)),
    ]
