"""Tests of the synthetic 3RScan generator (vsg_sim.synth)."""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vsg_sim.data.labels import LabelConfig, pair_labels
from vsg_sim.data.reader import load_dataset
from vsg_sim.data.scene import Dataset, apply_transform
from vsg_sim.data.taxonomy import default_taxonomy
from vsg_sim.synth import (
    CONTEXT_FACTORS,
    GENERATOR_VERSION,
    GeneratorTruth,
    SynthConfig,
    SynthError,
    activity_blind_probabilities,
    cache,
    calibration_report,
    change,
    config,
    default_dataset_root,
    generate,
    generator,
    load_ground_truth,
    write_synthetic,
)
from vsg_sim.synth.geometry import polygons_overlap
from vsg_sim.synth.graph import PALETTES

SMALL = SynthConfig(num_scenes=20, seed=3)


@pytest.fixture(scope="module")
def small() -> tuple[Dataset, GeneratorTruth]:
    return generate(SMALL)


@pytest.fixture(scope="module")
def medium() -> tuple[Dataset, GeneratorTruth]:
    return generate(SynthConfig(num_scenes=90, seed=11))


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_synthetic(tmp_path_factory.mktemp("synth") / "data", SMALL)


def _files(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()
    }


# -- config -------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs",
    [
        {"num_scenes": 0},
        {"num_scenes": 10, "splits": (5, 5, 5)},
        {"rescan_histogram": ((0, 3),)},
        {"objects_per_scan": 200.0},
        {"min_objects": 4},
        {"min_move": 0.05},
        {"scan_noise": 0.05},
        {"state_change_rate": 1.5},
        {"seed": -1},
        {"added_per_rescan": float("nan")},
    ],
)
def test_config_rejects_bad_values(kwargs: dict[str, object]) -> None:
    with pytest.raises(ValueError, match="SynthConfig"):
        SynthConfig(**kwargs)  # type: ignore[arg-type]


def test_config_scales_splits_and_histogram() -> None:
    full = SynthConfig()
    assert full.split_counts() == (385, 47, 46)
    assert full.rescan_counts() == dict(config.REAL_RESCAN_HISTOGRAM)
    cfg = SynthConfig(num_scenes=20)
    assert sum(cfg.split_counts()) == 20
    assert sum(cfg.rescan_counts().values()) == 20
    assert cfg.rescan_counts()[1] >= cfg.rescan_counts()[2]


# -- determinism and round trip -----------------------------------------------------------------
def test_same_seed_gives_byte_identical_files(tmp_path: Path, written: Path) -> None:
    again = write_synthetic(tmp_path / "again", SMALL)
    assert _files(again) == _files(written)
    other = write_synthetic(tmp_path / "other", SynthConfig(num_scenes=20, seed=4))
    assert _files(other) != _files(written)
    with pytest.raises(OSError, match="already exists"):
        write_synthetic(again, SMALL)


def test_output_does_not_depend_on_the_hash_seed(tmp_path: Path) -> None:
    """Set iteration order varies with PYTHONHASHSEED; the generator must not depend on it."""
    code = (
        "import sys; from vsg_sim.synth import write_synthetic, SynthConfig; "
        "write_synthetic(sys.argv[1], SynthConfig(num_scenes=4, seed=9))"
    )
    for h in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": h}
        subprocess.run([sys.executable, "-c", code, str(tmp_path / h)], check=True, env=env)
    assert _files(tmp_path / "1") == _files(tmp_path / "2")


def test_written_set_reads_back(written: Path, small: tuple[Dataset, GeneratorTruth]) -> None:
    ds, truth = small
    loaded = load_dataset(written)
    assert [s.scene_id for s in loaded] == [s.scene_id for s in ds]
    assert loaded.num_scans == ds.num_scans
    for a, b in zip(loaded, ds, strict=True):
        assert a.split == b.split
        for sa, sb in zip(a.scans, b.scans, strict=True):
            np.testing.assert_array_equal(sa.objects.instance_ids, sb.objects.instance_ids)
            assert sa.objects.labels == sb.objects.labels
            assert sa.objects.states == sb.objects.states
            np.testing.assert_allclose(sa.objects.centroids, sb.objects.centroids, atol=2e-6)
            assert len(sa.relationships) == len(sb.relationships)
        for ann in a.annotations:
            assert ann.form == ("short" if a.split == "test" else "full")
    loaded_truth = load_ground_truth(written)
    assert len(loaded_truth) == len(truth) == ds.num_scans - len(ds)
    for t in loaded_truth:
        ref = loaded.scene(t.reference_id).reference.objects
        np.testing.assert_array_equal(t.instance_ids, ref.instance_ids)
        np.testing.assert_allclose(
            t.probabilities, truth.pair(t.reference_id, t.rescan_id).probabilities, atol=1e-6
        )
    cfg = json.loads((written / config.CONFIG_FILE).read_text())
    assert cfg["generator_version"] == GENERATOR_VERSION and cfg["seed"] == SMALL.seed


def test_default_root_is_cached(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cache, "_default_config", lambda seed: SynthConfig(num_scenes=3, seed=seed))
    monkeypatch.setenv(cache.CACHE_ENV, str(tmp_path / "env"))
    root = default_dataset_root(seed=2)
    assert root.parent == tmp_path / "env" and f"v{GENERATOR_VERSION}" in root.name
    stamp = (root / "3RScan.json").stat().st_mtime_ns
    assert default_dataset_root(seed=2) == root
    assert (root / "3RScan.json").stat().st_mtime_ns == stamp
    explicit = default_dataset_root(seed=2, cache_dir=tmp_path / "explicit")
    assert explicit.parent == tmp_path / "explicit"
    assert not [p for p in explicit.parent.iterdir() if p.name.startswith(".")]
    assert len(load_dataset(explicit)) == 3


# -- content ------------------------------------------------------------------------------------
def test_every_label_and_attribute_is_in_the_taxonomy() -> None:
    tax = default_taxonomy()
    for label in generator._all_labels():
        assert tax.has_class(label), label
    for palette in PALETTES.values():
        for cat, values in palette.items():
            for v in values:
                tax.attribute_id(cat, v)
    for label in change.STATE_BASE:
        assert tax.classes[tax.class_id(label)].states, label


def test_rooms_have_structure_and_stateful_objects(small: tuple[Dataset, GeneratorTruth]) -> None:
    ds, _ = small
    tax = default_taxonomy()
    for scene in ds:
        labels = scene.reference.objects.labels
        assert labels.count("floor") == 1 and labels.count("ceiling") == 1
        assert 4 <= labels.count("wall") <= 6
        assert any(scene.reference.objects.states)
        for obj_states, label in zip(scene.reference.objects.states, labels, strict=True):
            assert obj_states <= set(tax.classes[tax.class_id(label)].states)
    preds = {tax.relationships[int(p)] for s in ds for p in s.reference.relationships.predicates}
    for name in ("standing on", "lying on", "attached to", "hanging on", "close by", "left",
                 "front", "belonging to", "same as", "higher than", "bigger than"):  # fmt: skip
        assert name in preds, name


def test_furniture_footprints_do_not_interpenetrate(small: tuple[Dataset, GeneratorTruth]) -> None:
    ds, _ = small
    tax = default_taxonomy()
    standing = tax.relationship_id("standing on")
    bad = checked = 0
    for scene in ds:
        for k, scan in enumerate(scene.scans):
            objs = scan.objects
            floor = objs.instance_ids[objs.labels.index("floor")]
            r = scan.relationships
            ids = set(r.subjects[(r.objects == floor) & (r.predicates == standing)].tolist())
            rows = [
                i
                for i, x in enumerate(objs.instance_ids)
                if int(x) in ids and objs.labels[i] != "doorframe"
            ]
            polys = []
            for i in rows:
                rot = objs.rotations[i][:2, :2]
                hx, hy = objs.extents[i][:2] / 2
                local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
                polys.append(local @ rot.T + objs.centroids[i][:2])
            for a, b in itertools.combinations(range(len(polys)), 2):
                checked += 1
                # 3 mm tolerance: scan noise jitters boxes in rescans
                if polygons_overlap(polys[a], polys[b], margin=0.003 if k else 0.0):
                    assert k > 0, (
                        f"reference {scan.scan_id}: {objs.labels[rows[a]]} / {objs.labels[rows[b]]}"
                    )
                    bad += 1
    assert checked > 1000
    assert bad <= 0.005 * checked


def test_moves_are_clear_and_still_objects_stay(small: tuple[Dataset, GeneratorTruth]) -> None:
    """Listed rigid moves exceed 0.2 m in the reference frame; the rest moves < 2 cm."""
    ds, _ = small
    for scene in ds:
        ref = scene.reference.objects
        for scan, ann in zip(scene.rescans, scene.annotations, strict=True):
            if ann.form == "short":
                continue
            rows = scan.objects.index_of()
            for k, iid in enumerate(ref.instance_ids.tolist()):
                if iid not in rows:
                    assert iid in ann.removed_ids
                    continue
                p = apply_transform(ann.transform, scan.objects.centroids[rows[iid]][None])[0]
                d = float(np.linalg.norm(p - ref.centroids[k]))
                if iid in ann.rigid_ids:
                    m = (
                        ann.transform
                        @ ann.rigid_transforms[int(np.searchsorted(ann.rigid_ids, iid))]
                    )
                    np.testing.assert_allclose(
                        apply_transform(m, ref.centroids[k][None])[0], p, atol=1e-4
                    )
                    assert d > 0.2 or ref.labels[k] == "door"
                else:
                    assert d < 0.02, (ref.labels[k], d)
            labels = pair_labels(
                scene, scene.scene_id, scan.scan_id, LabelConfig(position_rule="centroid")
            )
            annotated = pair_labels(
                scene, scene.scene_id, scan.scan_id, LabelConfig(position_rule="annotated")
            )
            np.testing.assert_array_equal(labels.y, annotated.y)


def test_rescans_have_their_own_frame_and_added_objects(
    small: tuple[Dataset, GeneratorTruth],
) -> None:
    ds, truth = small
    transforms = [a.transform for s in ds for a in s.annotations if a.transform is not None]
    assert all(not np.allclose(t, np.eye(4)) for t in transforms)
    added = sum(len(t.added_ids) for t in truth)
    assert added > 0
    for t in truth:
        scan = ds.scene(t.reference_id).scan(t.rescan_id)
        assert set(t.added_ids.tolist()) == set(scan.objects.instance_ids.tolist()) - set(
            t.instance_ids.tolist()
        )


# -- ground truth -------------------------------------------------------------------------------
def test_ground_truth_matches_the_realised_changes(small: tuple[Dataset, GeneratorTruth]) -> None:
    ds, truth = small
    for t in truth:
        assert ((t.probabilities >= 0) & (t.probabilities <= 1)).all()
        assert (t.probabilities[~t.has_state, 0] == 0).all()
        scene = ds.scene(t.reference_id)
        ann = scene.annotation(t.rescan_id)
        assert ann is not None
        scan = scene.scan(t.rescan_id)
        np.testing.assert_array_equal(
            t.outcome[:, 2], ~np.isin(t.instance_ids, scan.objects.instance_ids)
        )
        np.testing.assert_array_equal(t.outcome[:, 1], np.isin(t.instance_ids, ann.rigid_ids))
        labels = pair_labels(scene, t.reference_id, t.rescan_id)
        np.testing.assert_array_equal(labels.y[:, 0] & labels.mask[:, 0], t.outcome[:, 0])
        np.testing.assert_array_equal(labels.mask[:, 0], t.has_state & ~t.outcome[:, 2])
        # impossible events never happen
        assert not (t.outcome & (t.probabilities == 0)).any()


def test_ground_truth_is_calibrated_on_average(medium: tuple[Dataset, GeneratorTruth]) -> None:
    ds, truth = medium
    rep = calibration_report(ds, truth)["ground_truth"]
    for p, y, n in zip(rep["mean_probability"], rep["realised_rate"], rep["count"], strict=True):
        se = np.sqrt(max(p * (1 - p), 1e-4) / n)
        assert abs(p - y) < 4 * se + 0.005, (p, y, n)


def test_context_changes_probabilities_within_a_class(
    medium: tuple[Dataset, GeneratorTruth],
) -> None:
    """Same class, different context: objects on tables/desks move more than inside cabinets."""
    ds, truth = medium
    tax = default_taxonomy()
    inside, standing = tax.relationship_id("inside"), tax.relationship_id("standing on")
    worky = {"table", "desk", "kitchen counter", "coffee table", "side table", "couch table"}
    p_in: list[float] = []
    p_on: list[float] = []
    chair_p: list[float] = []
    for t in truth:
        ref = ds.scene(t.reference_id).reference
        labels = dict(zip(ref.objects.instance_ids.tolist(), ref.objects.labels, strict=True))
        row = {int(i): k for k, i in enumerate(t.instance_ids)}
        r = ref.relationships
        for s, o, p in zip(
            r.subjects.tolist(), r.objects.tolist(), r.predicates.tolist(), strict=True
        ):
            if labels[s] not in ("object", "item", "box", "book", "cup", "bottle"):
                continue
            if p == inside:
                p_in.append(float(t.probabilities[row[s], 1]))
            elif p == standing and labels[o] in worky:
                p_on.append(float(t.probabilities[row[s], 1]))
        chair_p += [
            float(t.probabilities[row[i], 1]) for i, lab in labels.items() if lab == "chair"
        ]
    assert len(p_in) > 5 and len(p_on) > 5
    assert np.mean(p_on) > 2 * np.mean(p_in)
    assert np.std(chair_p) > 0.05  # a class prior cannot express this spread


def test_medium_set_is_roughly_calibrated(medium: tuple[Dataset, GeneratorTruth]) -> None:
    rep = calibration_report(*medium)
    assert 0.06 < rep["moved_rate"] < 0.14
    assert 0.008 < rep["removed_rate"] < 0.04
    assert 0.14 < rep["state_change_rate"] < 0.28
    assert 24 < rep["objects_per_scan"]["mean"] < 40


@pytest.mark.slow
def test_default_set_matches_real_3rscan() -> None:
    ds, truth = generate(SynthConfig())
    rep = calibration_report(ds, truth)
    assert ds.num_scans == 1482 and len(ds) == 478
    assert rep["split_reference_counts"] == {"train": 385, "validation": 47, "test": 46}
    assert rep["rescans_per_reference_histogram"] == {
        str(k): v for k, v in config.REAL_RESCAN_HISTOGRAM
    }
    assert abs(rep["moved_rate"] - config.REAL_MOVED_RATE) <= 0.02
    assert abs(rep["removed_rate"] - config.REAL_REMOVED_RATE) <= 0.01
    assert rep["spearman_moved"] >= 0.8 and rep["spearman_classes"] >= 30
    assert abs(rep["state_change_rate"] - config.PAPER_STATE_CHANGE_RATE) <= 0.03
    assert abs(rep["objects_per_scan"]["mean"] - 32.3) <= 3.0
    assert rep["objects_per_scan"]["min"] >= 8 and rep["objects_per_scan"]["max"] <= 81
    assert 0.10 <= rep["wall_fraction"] <= 0.16


def test_activity_blind_probabilities_replay_the_same_objects(
    small: tuple[Dataset, GeneratorTruth],
) -> None:
    _, truth = small
    blind = activity_blind_probabilities(SMALL)
    per_scene = {p.reference_id: p for p in truth}
    assert set(blind) == set(per_scene)
    moved = 0.0
    for scene_id, (ids, probs) in blind.items():
        t = per_scene[scene_id]
        np.testing.assert_array_equal(ids, t.instance_ids)
        assert probs.shape == t.probabilities.shape
        assert np.all((probs >= 0) & (probs <= 1))
        assert np.all(probs[~t.has_state, 0] == 0)
        moved += float(np.abs(probs - t.probabilities).sum())
    assert moved > 0.1  # the scene activity really is taken out


def test_activity_blind_factor_switches(small: tuple[Dataset, GeneratorTruth]) -> None:
    base = activity_blind_probabilities(SMALL)
    # the revert factor only acts on state changes
    no_revert = activity_blind_probabilities(SMALL, without=["revert"])
    assert any(not np.allclose(base[k][1][:, 0], no_revert[k][1][:, 0]) for k in base)
    for k in base:
        np.testing.assert_allclose(base[k][1][:, 1:], no_revert[k][1][:, 1:])
    assert "support" in CONTEXT_FACTORS
    with pytest.raises(SynthError, match="unknown context factors"):
        activity_blind_probabilities(SMALL, without=["weather"])
