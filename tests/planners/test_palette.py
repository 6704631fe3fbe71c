"""Planner colours are fixed, distinct and stable."""

from __future__ import annotations

from vsg_sim.planners.palette import PLANNER_COLOURS, planner_colour, planner_rgb


def test_known_planners_have_distinct_colours() -> None:
    assert len(set(PLANNER_COLOURS.values())) == len(PLANNER_COLOURS)
    assert planner_colour("coverage") == PLANNER_COLOURS["coverage"]


def test_unknown_planner_is_stable_and_valid() -> None:
    c = planner_colour("my_new_planner")
    assert c == planner_colour("my_new_planner")
    assert len(c) == 7 and c.startswith("#")
    assert all(0 <= v <= 255 for v in planner_rgb("my_new_planner"))
    assert planner_rgb("oracle") == (0, 0, 0)
