"""Every template (in every state) compiles into a world with the base and steps without warnings."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from tests.envs.env_helpers import objects
from vsg_sim.envs.robot import RobotConfig
from vsg_sim.envs.templates import (
    TEMPLATE_CLASSES,
    TEMPLATE_KINDS,
    build_template,
    class_rgba,
    template_kind,
)
from vsg_sim.envs.world import RoomBounds, WorldConfig, build_world, place_objects

STATES = (
    frozenset(),
    frozenset({"open"}),
    frozenset({"half open/closed"}),
    frozenset({"on"}),
    frozenset({"seat up"}),
    frozenset({"messy"}),
    frozenset({"dirty"}),
)


def _label_of(kind: str) -> str:
    return next(lab for lab, k in TEMPLATE_CLASSES.items() if k == kind)


@pytest.mark.parametrize("kind", TEMPLATE_KINDS)
def test_template_fits_its_box_and_probes_lie_inside(kind: str) -> None:
    ext = np.array([0.9, 0.6, 1.1])
    for states in STATES:
        shape = build_template(kind, ext, states)
        assert shape.vertices.shape[1] == 3 and shape.faces.shape[1] == 3
        assert len(shape.probes) >= 1
        # closed shapes stay inside their box; probes always do (open panels may swing out)
        assert (np.abs(shape.probes) <= ext / 2 + 1e-9).all()
        if not states & {"open", "half open/closed"}:
            assert (np.abs(shape.vertices) <= ext / 2 + 1e-6).all()


def test_every_template_kind_compiles_and_steps_one_second_without_warnings() -> None:
    cfg, rc = WorldConfig(), RobotConfig()
    items, states = [], {}
    iid = 1
    for k, kind in enumerate(TEMPLATE_KINDS):
        for j, st in enumerate(STATES):
            items.append((iid, _label_of(kind), (1.2 * j, 1.5 * k, 0.5), (0.8, 0.6, 1.0)))
            states[iid] = st
            iid += 1
    objs = objects(*items, states=states)
    bounds = RoomBounds.from_objects([objs], cfg.room_margin)
    placement = place_objects(objs, cfg, rc, bounds.floor_z)
    assert set(placement.kinds) == set(TEMPLATE_KINDS)
    start = np.array([bounds.lo[0] + 0.3, bounds.lo[1] + 0.3, 0.0])
    world = build_world(placement, bounds, cfg, rc, start)
    m, d = world.model, world.data
    d.ctrl[:] = [0.5, 0.5, 1.0]
    mujoco.mj_step(m, d, round(1.0 / m.opt.timestep))
    assert d.time == pytest.approx(1.0)
    assert world.warnings() == {}
    assert np.isfinite(d.qpos).all()


def test_class_colours_are_stable_and_lit_states_glow() -> None:
    assert class_rgba("chair") == class_rgba("chair")
    assert class_rgba("chair") != class_rgba("table")
    assert class_rgba("lamp", frozenset({"on"})) != class_rgba("lamp", frozenset({"off"}))
    assert template_kind("toilet") == "toilet" and template_kind("cup") is None


def test_unknown_template_kind_names_the_known_ones() -> None:
    with pytest.raises(KeyError, match="known kinds"):
        build_template("spaceship", np.ones(3))


def test_template_boxes_are_closed_with_outward_normals() -> None:
    shape = build_template("table", np.array([1.2, 0.8, 0.75]))
    mesh = shape.to_trimesh()
    # every part is a closed box: the mesh's volume is the sum of positive part volumes
    assert mesh.volume > 0
    parts = mesh.split(only_watertight=False)
    assert all(p.is_watertight and p.volume > 0 for p in parts)
