"""The perception model: perceived scene graphs of true scans (vsg_sim.data.perception)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vsg_sim.data.labels import INSTANCE, pair_labels
from vsg_sim.data.perception import (
    PERCEPTION_LEVELS,
    REALISTIC,
    PerceptionConfig,
    perceive,
    perceive_dataset,
    read_confusions,
)
from vsg_sim.data.scene import Dataset, Scan
from vsg_sim.data.taxonomy import TaxonomyError, default_taxonomy

TAX = default_taxonomy()


@pytest.fixture(scope="module")
def dataset() -> Dataset:
    from vsg_sim.synth import SynthConfig, generate

    return generate(SynthConfig(num_scenes=12, seed=3))[0]


def assert_scans_equal(a: Scan, b: Scan) -> None:
    assert a.scan_id == b.scan_id
    oa, ob = a.objects, b.objects
    for f in ("instance_ids", "class_ids", "attributes", "centroids", "extents", "rotations"):
        assert np.array_equal(getattr(oa, f), getattr(ob, f)), f
    assert oa.labels == ob.labels and oa.states == ob.states
    for f in ("subjects", "objects", "predicates"):
        assert np.array_equal(getattr(a.relationships, f), getattr(b.relationships, f)), f


def scans_equal(a: Scan, b: Scan) -> bool:
    try:
        assert_scans_equal(a, b)
    except AssertionError:
        return False
    return True


def test_level_none_is_the_identity(dataset: Dataset) -> None:
    rng = np.random.default_rng(0)
    before = rng.bit_generator.state
    for scene in dataset:
        out = perceive(scene.reference, "none", rng)
        assert_scans_equal(out, scene.reference)
    assert rng.bit_generator.state == before  # nothing drawn
    assert perceive_dataset(dataset, "none", seed=5) is dataset


def test_realistic_misses_small_objects_more_than_large(dataset: Dataset) -> None:
    small, large = [], []
    for seed in range(60):
        rng = np.random.default_rng(seed)
        for scene in dataset:
            ref = scene.reference.objects
            kept = set(perceive(scene.reference, "realistic", rng).objects.instance_ids.tolist())
            size = ref.extents.max(axis=1)
            hit = np.array([int(i) in kept for i in ref.instance_ids])
            small.extend(hit[size <= REALISTIC.small_size].tolist())
            large.extend(hit[size >= REALISTIC.large_size].tolist())
    assert len(small) > 300 and len(large) > 3000
    p_small, p_large = float(np.mean(small)), float(np.mean(large))
    assert p_small < p_large - 0.2
    # the configured rates, within 4 binomial standard errors
    for p, target, n in ((p_small, 0.6, len(small)), (p_large, 0.95, len(large))):
        assert abs(p - target) < 4 * np.sqrt(target * (1 - target) / n), (p, target)


def test_confusions_only_among_the_tables_pairs(dataset: Dataset) -> None:
    table = read_confusions()
    allowed = table.allowed()
    seen = set()
    for seed in range(20):
        rng = np.random.default_rng(seed)
        for scene in dataset:
            true = scene.reference.objects
            out = perceive(scene.reference, "poor", rng).objects
            row = true.index_of()
            for i, label, cid in zip(out.instance_ids, out.labels, out.class_ids, strict=True):
                assert TAX.classes[int(cid)].label == label
                t = true.labels[row[int(i)]]
                if t != label:
                    assert (t, label) in allowed, (t, label)
                    seen.add((t, label))
    assert len(seen) >= 5  # confusions do happen


def test_same_seed_same_output_different_seed_different(dataset: Dataset) -> None:
    a = perceive_dataset(dataset, "realistic", seed=1)
    b = perceive_dataset(dataset, "realistic", seed=1)
    c = perceive_dataset(dataset, "realistic", seed=2)
    for sa, sb in zip(a, b, strict=True):
        assert_scans_equal(sa.reference, sb.reference)
    assert not all(scans_equal(sa.reference, sc.reference) for sa, sc in zip(a, c, strict=True))
    scan = dataset.scenes[0].reference
    one = perceive(scan, "poor", np.random.default_rng(7))
    assert_scans_equal(one, perceive(scan, "poor", np.random.default_rng(7)))
    assert not scans_equal(one, perceive(scan, "poor", np.random.default_rng(8)))


@pytest.mark.parametrize("level", sorted(PERCEPTION_LEVELS))
def test_output_validates_and_rescans_stay_true(dataset: Dataset, level: str) -> None:
    out = perceive_dataset(dataset, level, seed=0)
    for scene, true in zip(out, dataset, strict=True):
        scene.validate(TAX.num_attributes, TAX.num_relationships)
        assert all(a is b for a, b in zip(scene.rescans, true.rescans, strict=True))
        ids = scene.reference.objects.instance_ids
        assert set(ids.tolist()) <= set(true.reference.objects.instance_ids.tolist())
        rel = scene.reference.relationships
        assert np.isin(rel.subjects, ids).all() and np.isin(rel.objects, ids).all()
        assert not ((rel.subjects == rel.objects).any())
        # a detected object's instance label is the true one: the ids line up
        for rescan in scene.rescans:
            got = pair_labels(scene, scene.scene_id, rescan.scan_id)
            want = pair_labels(true, true.scene_id, rescan.scan_id)
            rows = np.searchsorted(want.instance_ids, got.instance_ids)
            assert np.array_equal(got.y[:, INSTANCE], want.y[rows, INSTANCE])


def test_poor_perception_changes_what_it_should(dataset: Dataset) -> None:
    true = dataset.scenes[0].reference
    out = perceive(true, "poor", np.random.default_rng(3))
    assert len(out.objects) < len(true.objects)
    row = true.objects.index_of()
    rows = [row[int(i)] for i in out.objects.instance_ids]
    moved = np.linalg.norm(out.objects.centroids - true.objects.centroids[rows], axis=1)
    assert 0.05 < float(np.median(moved)) < 0.5
    assert (out.objects.extents >= 0).all()
    assert np.array_equal(out.objects.rotations, true.objects.rotations[rows])


def test_bad_level_is_a_clear_value_error(dataset: Dataset) -> None:
    scan = dataset.scenes[0].reference
    with pytest.raises(ValueError, match=r"argument 'level'.*Did you mean 'realistic'"):
        perceive(scan, "realistc", np.random.default_rng(0))
    with pytest.raises(ValueError, match="argument 'level'"):
        perceive_dataset(dataset, "great", seed=0)
    with pytest.raises(ValueError, match="detect_small must lie in"):
        PerceptionConfig("x", detect_small=1.5)
    with pytest.raises(ValueError, match="small_size < large_size"):
        PerceptionConfig("x", small_size=2.0)


def test_the_shipped_table_reads_and_its_bases_hold() -> None:
    table = read_confusions()
    assert len(table.pairs) >= 40
    for a, b in (("chair", "stool"), ("table", "desk"), ("cabinet", "wardrobe"),
                 ("pillow", "cushion"), ("cabinet", "shelf"), ("chair", "armchair")):  # fmt: skip
        assert (a, b) in table.allowed()
    for ids, p in table.partners.values():
        assert len(ids) == len(set(ids.tolist())) and np.isclose(p.sum(), 1.0)
    path = Path(__file__).resolve().parents[2] / "assets" / "taxonomy" / "confusions.tsv"
    for line in path.read_text().splitlines():
        cells = line.split("\t")
        if line.startswith("#") or cells[0] == "class_a":
            continue
        first, second = (TAX.classes[TAX.class_id(x)] for x in cells[:2])
        if cells[3] in ("nyu40", "rio27"):
            assert getattr(first, cells[3]) == getattr(second, cells[3]), cells


HEADER = "class_a\tclass_b\tweight\tbasis\n"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "first row must be the header"),
        ("a\tb\n", "first row must be the header"),
        (HEADER, "holds no rows"),
        (HEADER + "chair\tstool\t1\n", "line 2: expected 4 tab-separated fields"),
        (HEADER + "chair\tstoool\t1\tshape\n", "line 2: unknown class label 'stoool'"),
        (HEADER + "chair\tchair\t1\tshape\n", "paired with itself"),
        (HEADER + "chair\tstool\tmany\tshape\n", "weight must be a positive number"),
        (HEADER + "chair\tstool\t-1\tshape\n", "weight must be a positive number"),
        (HEADER + "chair\tstool\t1\tvibes\n", "basis must be one of"),
        (HEADER + "chair\tstool\t1\tshape\n# note\nstool\tchair\t1\tshape\n", "line 4: the pair"),
    ],
)
def test_a_malformed_confusion_table_is_a_clear_error(
    tmp_path: Path, text: str, message: str
) -> None:
    path = tmp_path / "confusions.tsv"
    path.write_text(text)
    with pytest.raises(TaxonomyError, match=message) as exc:
        read_confusions(path)
    assert str(path) in str(exc.value)
    with pytest.raises(TaxonomyError, match="cannot read"):
        read_confusions(tmp_path / "missing.tsv")
