"""Rerun recordings: written atomically and deterministically, read back with Rerun's reader,
refused when truncated or partial."""

import subprocess
from pathlib import Path

import numpy as np
import pytest

from vsg_sim.cli.review import main as review_main
from vsg_sim.recording.reader import read_recording
from vsg_sim.recording.web import rerun_executable
from vsg_sim.recording.writer import (
    HEADING_SPACING,
    OBJECTS,
    PATH_LIFT,
    EpisodeRecord,
    RecordingError,
    _heading_poses,
    floor_origin,
    mean_curves,
    variability_colours,
    write_recording,
)

PLANNERS = ["coverage", "vsg"]


def room_episode(rng: np.random.Generator, e: int, floor_top: float = 0.0) -> EpisodeRecord:
    """A 4 x 3 m room (floor, two walls, a ceiling) with ``4 + e`` objects and two planners."""
    n = 4 + e
    labels = ("floor", "wall", "wall", "ceiling", *["chair"] * n)
    centroids = np.vstack(
        [
            [2.0, 1.5, floor_top - 0.025],
            [2.0, 0.0, floor_top + 1.25],
            [0.0, 1.5, floor_top + 1.25],
            [2.0, 1.5, floor_top + 2.5],
            np.column_stack([rng.uniform(0.5, 3.5, n), rng.uniform(0.5, 2.5, n), np.full(n, 0.4)]),
        ]
    )
    extents = np.vstack(
        [[4, 3, 0.05], [4, 0.1, 2.5], [0.1, 3, 2.5], [4, 3, 0.05], np.full((n, 3), 0.4)]
    )
    structural = np.array([True] * 4 + [False] * n)
    changed = np.zeros((len(labels), 3), dtype=bool)
    changed[4 : 5 + e, 1] = True  # e + 1 chairs moved
    changed[4, 0] = True
    traj = {
        "coverage": np.column_stack(
            [np.linspace(0.5, 3.5, 40), np.full(40, 1.0), np.linspace(-3.1, 3.1, 40)]
        ),
        "vsg": np.column_stack([np.full(9, 1.0), np.linspace(0.5, 2.5, 9), np.zeros(9)]),
    }
    return EpisodeRecord(
        episode=10 * e + 3,
        scene_id=f"scene-{e}",
        prior_id="a",
        realised_id="b",
        centroids=centroids,
        extents=extents,
        rotations=np.tile(np.eye(3), (len(labels), 1, 1)),
        labels=labels,
        structural=structural,
        variability=rng.random(len(labels)),
        changed=changed,
        trajectories=traj,
        distances={
            "coverage": np.cumsum(rng.random(e + 1) + 1),
            "vsg": np.cumsum(rng.random(e + 1)),
        },
    )


def episodes(seed: int = 0, count: int = 3) -> list[EpisodeRecord]:
    rng = np.random.default_rng(seed)
    return [room_episode(rng, e) for e in range(count)]


def test_round_trip(tmp_path: Path) -> None:
    eps = episodes()
    path = write_recording(tmp_path / "b.rrd", eps, PLANNERS, "# summary")
    s = read_recording(path)
    assert s.episodes == (3, 13, 23) and s.planners == ("coverage", "vsg")
    # structure (floor, walls) is drawn apart; the ceiling is not drawn at all
    assert s.objects_per_episode == {3: 4, 13: 5, 23: 6}
    assert s.changes_per_episode == {3: 1, 13: 2, 23: 3}
    np.testing.assert_allclose(s.curves[(23, "vsg")], eps[2].distances["vsg"])
    np.testing.assert_allclose(s.mean_curves["coverage"], mean_curves(eps, "coverage"))
    # the mean at k averages the episodes that found k changes
    assert s.mean_curves["coverage"][0] == pytest.approx(
        np.mean([e.distances["coverage"][0] for e in eps])
    )
    assert len(s.mean_curves["coverage"]) == 3
    np.testing.assert_allclose(s.origins[3], [2.0, 1.5, 0.0])
    assert s.summary_markdown == "# summary" and s.has_blueprint
    assert not list(tmp_path.glob(".*tmp"))


def test_trajectories_lie_just_above_the_floor(tmp_path: Path) -> None:
    """(x, y, yaw) rows become points at the base's floor: z is never the yaw."""
    rng = np.random.default_rng(1)
    eps = [room_episode(rng, 0), room_episode(rng, 1, floor_top=-1.3)]
    s = read_recording(write_recording(tmp_path / "b.rrd", eps, PLANNERS))
    for (e, p), pts in s.trajectories.items():
        above = pts[:, 2] - s.origins[e][2]
        assert (above > 0).all() and (above < 0.5).all(), (e, p)
        ep = next(x for x in eps if x.episode == e)
        np.testing.assert_allclose(pts[:, :2], ep.trajectories[p][:, :2], atol=1e-5)
    z0 = s.trajectories[(3, "coverage")][:, 2]
    assert z0.min() == pytest.approx(PATH_LIFT) and np.ptp(z0) == 0.0


def test_heading_marks_every_metre() -> None:
    traj = np.column_stack([np.linspace(0, 3.5, 36), np.zeros(36), np.full(36, 0.5)])
    poses = _heading_poses(traj, HEADING_SPACING)
    np.testing.assert_allclose(poses[:, 0], [0.0, 1.0, 2.0, 3.0, 3.5], atol=1e-9)
    assert len(_heading_poses(np.zeros((0, 3)), 1.0)) == 0


def test_floor_origin_without_a_floor_object() -> None:
    ep = room_episode(np.random.default_rng(2), 0)
    keep = [i for i, lab in enumerate(ep.labels) if lab != "floor"]
    no_floor = EpisodeRecord(
        episode=0,
        scene_id="s",
        prior_id="a",
        realised_id="b",
        centroids=ep.centroids[keep],
        extents=ep.extents[keep],
        rotations=ep.rotations[keep],
        labels=tuple(ep.labels[i] for i in keep),
        structural=ep.structural[keep],
        variability=ep.variability[keep],
        changed=ep.changed[keep],
    )
    assert floor_origin(no_floor)[2] == pytest.approx(0.0)  # the lowest box bottom (the walls')


def test_same_episodes_same_recording(tmp_path: Path) -> None:
    """Nothing time-dependent in the file: `rerun rrd compare` finds two writes equal."""
    a = write_recording(tmp_path / "a.rrd", episodes(), PLANNERS, "# s", recording_id="r")
    b = write_recording(tmp_path / "b.rrd", episodes(), PLANNERS, "# s", recording_id="r")
    c = write_recording(tmp_path / "c.rrd", episodes(seed=1), PLANNERS, "# s", recording_id="r")
    compare = [str(rerun_executable()), "rrd", "compare"]
    assert subprocess.run([*compare, str(a), str(b)], capture_output=True).returncode == 0
    assert subprocess.run([*compare, str(a), str(c)], capture_output=True).returncode != 0


def test_truncated_recording_is_an_error(tmp_path: Path, capsys) -> None:
    path = write_recording(tmp_path / "b.rrd", episodes(), PLANNERS)
    data = path.read_bytes()
    cut = tmp_path / "cut.rrd"
    for keep in (len(data) // 3, len(data) - 40):
        cut.write_bytes(data[:keep])
        with pytest.raises(RecordingError, match=r"truncated recording .* of 3 episodes readable"):
            read_recording(cut)
    assert review_main([str(cut)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "truncated" in err and "Traceback" not in err


def test_partial_recording_is_an_error(tmp_path: Path) -> None:
    """A whole file (footer intact) that lacks an entity its manifest promises."""
    path = write_recording(tmp_path / "b.rrd", episodes(), PLANNERS)
    partial = tmp_path / "partial.rrd"
    subprocess.run(
        [str(rerun_executable()), "rrd", "filter", "--drop-entity", f"/{OBJECTS}", str(path)],
        stdout=partial.open("wb"),
        stderr=subprocess.DEVNULL,
        check=True,
    )
    with pytest.raises(RecordingError, match=r"partial recording: episodes \[3, 13, 23\]"):
        read_recording(partial)


def test_foreign_and_bad_files(tmp_path: Path, capsys) -> None:
    import rerun as rr

    (tmp_path / "g.rrd").write_bytes(b"not a recording at all")
    with pytest.raises(RecordingError, match="not a readable Rerun recording"):
        read_recording(tmp_path / "g.rrd")
    plain = tmp_path / "plain.rrd"
    rec = rr.RecordingStream("other_app", recording_id="x")
    rec.save(plain)
    rec.log("points", rr.Points3D([[0, 0, 0]]))
    rec.disconnect()
    with pytest.raises(RecordingError, match="not a vsg_sim benchmark recording"):
        read_recording(plain)
    assert review_main([str(tmp_path / "missing.rrd")]) == 2
    assert "recording not found" in capsys.readouterr().err
    with pytest.raises(OSError, match="does not exist"):
        write_recording(tmp_path / "nope" / "b.rrd", [], [])


def test_record_shapes_are_checked() -> None:
    ep = room_episode(np.random.default_rng(0), 0)
    with pytest.raises(ValueError, match=r"changed has shape \(8,\), expected \(8, 3\)"):
        EpisodeRecord(**{**ep.__dict__, "changed": ep.changed.any(axis=1)})
    with pytest.raises(ValueError, match=r"trajectory of 'vsg'.*rows of x, y, yaw"):
        EpisodeRecord(**{**ep.__dict__, "trajectories": {"vsg": np.zeros((5, 2))}})
    with pytest.raises(ValueError, match="distinct"):
        write_recording(Path("/tmp") / "never.rrd", [ep, ep], PLANNERS)


def test_review_cli(tmp_path: Path, capsys) -> None:
    write_recording(tmp_path / "b.rrd", episodes(1), PLANNERS)
    assert review_main([str(tmp_path / "b.rrd"), "--png", str(tmp_path / "r.png")]) == 0
    out = capsys.readouterr().out
    assert "episodes: 3" in out and "coverage" in out
    assert (tmp_path / "r.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert review_main([str(tmp_path / "b.rrd"), "--json"]) == 0
    assert '"planners": [\n  "coverage",\n  "vsg"\n ]' in capsys.readouterr().out


def test_variability_colours() -> None:
    c = variability_colours(np.array([0.0, 0.5, 1.0, 2.0]))
    assert c.dtype == np.uint8 and c.shape == (4, 3)
    assert c[0, 0] < c[1, 0] < c[2, 0] and (c[3] == c[2]).all()


@pytest.mark.parametrize("how", ["empty", "truncated", "foreign"])
def test_review_of_a_lying_recording_is_one_error_line(tmp_path: Path, how: str, capsys) -> None:
    """Issue 25 part 4: RecordingError (a ValueError) naming the file; ``review`` exits 2."""
    from vsg_sim.learning.prediction import DEFAULT_CHECKPOINT

    path = tmp_path / f"{how}.rrd"
    if how == "empty":
        path.write_bytes(b"")
    elif how == "truncated":
        data = write_recording(tmp_path / "b.rrd", episodes(), PLANNERS).read_bytes()
        path.write_bytes(data[: len(data) // 2])
    else:  # another format under the name
        path.write_bytes(DEFAULT_CHECKPOINT.read_bytes())
    with pytest.raises(RecordingError) as info:
        read_recording(path)
    assert isinstance(info.value, ValueError) and str(info.value).startswith(f"{path}: ")
    assert review_main([str(path)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {path}: "), err
