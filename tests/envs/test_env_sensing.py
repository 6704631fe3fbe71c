"""The change sensor: what it can see decides what it reports."""

from __future__ import annotations

import numpy as np
import pytest

from tests.envs.env_helpers import objects
from vsg_sim.data.labels import pair_labels
from vsg_sim.data.scene import ObjectSet, Scene
from vsg_sim.envs.robot import RobotConfig
from vsg_sim.envs.rooms import TRANSFORM_1, TRANSFORM_2
from vsg_sim.envs.sensing import ChangeSensor, RayCaster, SensorConfig
from vsg_sim.envs.world import (
    RoomBounds,
    WorldConfig,
    build_world,
    place_objects,
    transform_objects,
)

CFG, RC = WorldConfig(), RobotConfig()
BOUNDS = RoomBounds(np.array([0.0, 0.0]), np.array([8.0, 4.0]), 0.0, 2.5)
CHAIR = (1, "chair", (2.0, 2.0, 0.45), (0.5, 0.5, 0.9))
WARDROBE = (2, "wardrobe", (4.0, 2.0, 1.0), (0.6, 2.0, 2.0))


def _sensor(
    prior: ObjectSet, realised: ObjectSet, config: SensorConfig | None = None
) -> ChangeSensor:
    real = place_objects(realised, CFG, RC, 0.0)
    world = build_world(real, BOUNDS, CFG, RC, np.array([0.5, 0.5, 0.0]))
    body = world.model.body("robot").id
    return ChangeSensor(world, place_objects(prior, CFG, RC, 0.0), config or SensorConfig(), body)


def _eye(x: float, y: float) -> np.ndarray:
    return np.array([x, y, RC.sensor_height])


def test_unchanged_object_in_view_is_present_and_unchanged() -> None:
    objs = objects(CHAIR, WARDROBE)
    s = _sensor(objs, objs)
    r = s.sense(_eye(1.0, 2.0), 0)
    assert r.observed and r.present and not r.changed and not r.moved
    assert r.displacement == pytest.approx(0.0)


def test_moved_object_is_detected_from_its_viewpoint() -> None:
    prior = objects(CHAIR, WARDROBE)
    moved = objects((1, "chair", (2.4, 2.0, 0.45), (0.5, 0.5, 0.9)), WARDROBE)
    s = _sensor(prior, moved)
    r = s.sense(_eye(1.2, 2.0), 0)
    assert r.observed and r.present and r.moved and r.changed
    assert r.displacement == pytest.approx(0.4)


def test_a_small_shift_below_epsilon_is_not_a_change() -> None:
    prior = objects(CHAIR, WARDROBE)
    nudged = objects((1, "chair", (2.05, 2.0, 0.45), (0.5, 0.5, 0.9)), WARDROBE)
    r = _sensor(prior, nudged).sense(_eye(1.2, 2.0), 0)
    assert r.present and not r.moved and not r.changed


def test_not_sensed_beyond_the_range() -> None:
    prior = objects(CHAIR, WARDROBE)
    moved = objects((1, "chair", (2.4, 2.0, 0.45), (0.5, 0.5, 0.9)), WARDROBE)
    s = _sensor(prior, moved, SensorConfig(range=2.0))
    far = s.sense(_eye(2.0 - 2.6, 2.0), 0)  # chair probes are > 2 m away
    assert not far.observed and not far.changed
    near = s.sense(_eye(2.0 - 1.2, 2.0), 0)
    assert near.observed and near.changed


def test_not_sensed_behind_an_occluder() -> None:
    prior = objects(CHAIR, WARDROBE)
    moved = objects((1, "chair", (2.4, 2.0, 0.45), (0.5, 0.5, 0.9)), WARDROBE)
    s = _sensor(prior, moved, SensorConfig(range=3.0))
    # from behind the 2 m tall wardrobe: every ray to the chair's place is blocked
    hidden = s.sense(_eye(4.9, 2.0), 0)
    assert not hidden.observed and not hidden.changed and hidden.rays_blocked > 0
    assert hidden.rays_seen == 0


def test_removed_object_seen_missing_and_far_move_seen_elsewhere() -> None:
    prior = objects(CHAIR, WARDROBE)
    removed = objects(WARDROBE)
    r = _sensor(prior, removed).sense(_eye(1.0, 2.0), 0)
    assert r.observed and r.missing and not r.present and r.changed
    far = objects((1, "chair", (2.0, 3.3, 0.45), (0.5, 0.5, 0.9)), WARDROBE)
    r2 = _sensor(prior, far).sense(_eye(1.0, 2.3), 0)
    assert r2.observed and r2.present and r2.moved and r2.changed and r2.rays_empty > 0


def test_state_change_is_read_from_the_realised_object() -> None:
    door = (3, "door", (6.0, 2.0, 1.0), (0.1, 0.9, 2.0))
    prior = objects(CHAIR, door, states={3: frozenset({"closed"})})
    opened = objects(CHAIR, door, states={3: frozenset({"open"})})
    s = _sensor(prior, opened)
    r = s.sense(_eye(6.8, 2.0), 1)
    assert r.present and r.state_changed and r.changed and not r.moved


def test_noise_flips_decisions_with_the_given_rates() -> None:
    objs = objects(CHAIR, WARDROBE)
    with pytest.raises(ValueError, match="rng"):
        _sensor(objs, objs, SensorConfig(false_positive_rate=0.5)).sense(_eye(1.0, 2.0), 0)
    s = _sensor(objs, objs, SensorConfig(false_positive_rate=1.0))
    r = s.sense(_eye(1.0, 2.0), 0, np.random.default_rng(0))
    assert r.changed and not r.true_changed
    s = _sensor(objs, objs, SensorConfig(false_positive_rate=0.3))
    rng = np.random.default_rng(1)
    rate = np.mean([s.sense(_eye(1.0, 2.0), 0, rng).changed for _ in range(400)])
    assert 0.22 < rate < 0.38
    # an object that is not observed is never reported, whatever the noise
    r = s.sense(_eye(4.9, 2.0), 0, rng)
    assert not r.observed and not r.changed
    with pytest.raises(ValueError, match="false_negative_rate"):
        SensorConfig(false_negative_rate=1.5)


def test_ray_caster_reports_rows_walls_and_misses() -> None:
    objs = objects(CHAIR, WARDROBE)
    world = build_world(place_objects(objs, CFG, RC, 0.0), BOUNDS, CFG)
    caster = RayCaster(world)
    rows, hit, target = caster.cast(
        _eye(1.0, 2.0), np.array([[4.0, 2.0, 1.0], [1.0, 5.0, 1.2], [1.0, 2.0, 5.0]])
    )
    assert rows.tolist() == [1, -2, -1]
    assert hit[0] == pytest.approx(
        2.7 * np.hypot(3.0, 0.2) / 3.0, abs=1e-6
    )  # the near face x = 3.7
    assert np.isinf(hit[2])
    assert target[0] == pytest.approx(np.hypot(3.0, 0.2))


@pytest.mark.parametrize("pair", [(0, 1), (1, 0), (0, 2), (2, 0), (1, 2), (2, 1)])
def test_sensor_agrees_with_the_labels_for_visible_objects(
    scene: Scene, pair: tuple[int, int]
) -> None:
    scans = scene.scan_ids
    prior_id, real_id = scans[pair[0]], scans[pair[1]]
    tf = {scans[0]: np.eye(4), scans[1]: TRANSFORM_1, scans[2]: TRANSFORM_2}
    t = np.linalg.inv(tf[prior_id]) @ tf[real_id]
    prior_objs = scene.scan(prior_id).objects
    real_objs = transform_objects(scene.scan(real_id).objects, t)
    bounds = RoomBounds.from_objects([prior_objs, real_objs], CFG.room_margin)
    prior = place_objects(prior_objs, CFG, RC, bounds.floor_z)
    world = build_world(
        place_objects(real_objs, CFG, RC, bounds.floor_z), bounds, CFG, RC, np.zeros(3)
    )
    sensor = ChangeSensor(world, prior, SensorConfig(range=3.0), world.model.body("robot").id)
    labels = pair_labels(scene, prior_id, real_id)
    truth = dict(
        zip(
            labels.instance_ids.tolist(), (labels.y & labels.mask).any(axis=1).tolist(), strict=True
        )
    )
    checked = 0
    for row, iid in enumerate(prior.instance_ids):
        # look from 1.5 m beside the object, at a free side, on the room's open middle
        c = prior.centroids[row]
        for dx, dy in ((0.0, -1.3), (-1.3, 0.0), (1.3, 0.0), (0.0, 1.3)):
            r = sensor.sense(
                np.array([c[0] + dx, c[1] + dy, bounds.floor_z + RC.sensor_height]), row
            )
            if r.observed:
                assert r.changed == truth[int(iid)], (prior.labels[row], r)
                checked += 1
                break
    assert checked >= len(prior) - 3
