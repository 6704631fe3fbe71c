"""Planner colours come from the registry: declared on each class, distinct and stable."""

from __future__ import annotations

from vsg_sim.planners import PLANNERS, planner_class, planner_colour, planner_rgb


def test_every_registered_planner_declares_a_distinct_colour_and_a_label() -> None:
    colours = {name: planner_class(name).colour for name in PLANNERS}
    assert all(len(c) == 7 and c.startswith("#") for c in colours.values()), colours
    assert len(set(colours.values())) == len(colours), colours
    assert all(planner_class(name).label for name in PLANNERS)
    assert planner_colour("coverage") == planner_class("coverage").colour


def test_unknown_planner_is_stable_and_valid() -> None:
    c = planner_colour("my_new_planner")
    assert c == planner_colour("my_new_planner")
    assert len(c) == 7 and c.startswith("#")
    assert all(0 <= v <= 255 for v in planner_rgb("my_new_planner"))
    assert planner_rgb("oracle") == (0, 0, 0)
