"""``experiments --table real``: labels of hand-built real metadata, the protocol, bad inputs,
and a tiny-budget run on the public files (``../shared``; skipped where absent)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.conftest import TINY_ROOT
from vsg_sim.cli import experiments
from vsg_sim.data import DatasetError, LabelConfig, default_taxonomy, load_dataset, pair_labels
from vsg_sim.data.labels import INSTANCE, POSITION, STATE
from vsg_sim.learning.embedding import EDGE_GEOMETRY_DIM, fit_embedding
from vsg_sim.learning.experiments.real_data import (
    REAL_EMBEDDING,
    SUBSET_FILES,
    labelled_graphs,
    load_real_data,
    real_labels,
    row_table,
)
from vsg_sim.learning.experiments.real_study import RealPlan, assign_folds, inner_validation
from vsg_sim.runtime import verify_outputs

IDENTITY = [1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0, 1.0]
#: One reference's objects: id -> label (1, 2 structural; 3-6 inspected).
OBJECTS = {"1": "floor", "2": "wall", "3": "chair", "4": "cup", "5": "table", "6": "pillow"}
RELATIONS = [[3, 1, 15, "standing on"], [5, 1, 15, "standing on"], [4, 5, 15, "standing on"]]
FAST = ["--seeds", "0", "--folds", "2", "--epochs", "2", "--patience", "1", "--bootstrap", "20"]
FAST += ["--no-progress", "--quiet"]


def _rigid(*ids: int) -> list[dict[str, Any]]:
    return [
        {"instance_reference": i, "instance_rescan": i, "symmetry": 0, "transform": IDENTITY}
        for i in ids
    ]


def _rescan(scan: str, rigid: list[int], removed: list[int]) -> dict[str, Any]:
    return {
        "reference": scan,
        "transform": IDENTITY,
        "rigid": _rigid(*rigid),
        "nonrigid": [],
        "removed": removed,
    }


def write_metadata(root: Path, references: int = 4) -> Path:
    """A hand-built 3RScan.json and 3DSSG subset file: ``references`` covered validation
    references ``ref-0`` ..., each with three rescans (one short-form), plus one train
    reference the subset does not cover. ``ref-0``'s graph is cut into two sub-graphs, and
    the subset also holds a rescan's graph (never read as a reference)."""
    root.mkdir(parents=True, exist_ok=True)
    scenes = []
    subset = []
    for r in range(references):
        ref = f"ref-{r}"
        scenes.append(
            {
                "reference": ref,
                "type": "validation",
                "ambiguity": [],
                "scans": [
                    # moved: the chair (3), the wall (2, structural: not labelled) and an
                    # object the subset lacks (99); removed: the cup (4)
                    _rescan(f"{ref}-a", [3, 2, 99] if r % 2 == 0 else [5], [4]),
                    _rescan(f"{ref}-b", [], [6] if r == 0 else []),  # nothing moved
                    {"reference": f"{ref}-c", "rigid": [3]},  # short form: skipped
                ],
            }
        )
        if r == 0:  # two sub-graphs of one reference, merged
            first = {k: OBJECTS[k] for k in ("1", "3", "5")}
            second = {k: OBJECTS[k] for k in ("1", "2", "4", "5", "6")}
            subset.append(
                {"scan": ref, "split": 0, "objects": first, "relationships": RELATIONS[:2]}
            )
            subset.append(
                {"scan": ref, "split": 1, "objects": second, "relationships": RELATIONS[2:]}
            )
        else:
            subset.append({"scan": ref, "split": 0, "objects": OBJECTS, "relationships": RELATIONS})
    subset.append({"scan": "ref-0-a", "split": 0, "objects": OBJECTS, "relationships": []})
    scenes.append(
        {"reference": "other", "type": "train", "ambiguity": [], "scans": [_rescan("o-a", [], [])]}
    )
    (root / "3RScan.json").write_text(json.dumps(scenes))
    (root / SUBSET_FILES[0]).write_text(json.dumps({"scans": subset}))
    return root


@pytest.fixture()
def metadata(tmp_path: Path) -> Path:
    return write_metadata(tmp_path / "real")


def test_labels_of_hand_built_metadata(metadata: Path) -> None:
    data = load_real_data(metadata)
    assert data.reference_ids == ["ref-0", "ref-1", "ref-2", "ref-3"]
    tax = data.taxonomy
    scene = data.scenes[0]
    ref = scene.reference
    assert ref.objects.instance_ids.tolist() == [1, 2, 3, 4, 5, 6]  # the sub-graphs merged
    assert len(ref.relationships) == 3
    assert [s.scan_id for s in scene.rescans] == ["ref-0-a", "ref-0-b"]  # no short form
    y, mask = real_labels(scene, "ref-0-a", tax)
    # rows: floor, wall (structural: never labelled), chair, cup, table, pillow
    assert mask[:, STATE].tolist() == [False] * 6  # no states in the public files
    assert mask[:, INSTANCE].tolist() == [False, False, True, True, True, True]
    assert y[:, INSTANCE].tolist() == [False, False, False, True, False, False]
    assert mask[:, POSITION].tolist() == [False, False, True, False, True, True]  # cup removed
    assert y[:, POSITION].tolist() == [False, False, True, False, False, False]  # wall masked
    y, mask = real_labels(scene, "ref-0-b", tax)
    assert not y[:, POSITION].any() and y[:, INSTANCE].tolist() == [0, 0, 0, 0, 0, 1]
    c = data.counts
    assert (c["references"], c["pairs"], c["objects"]) == (4, 8, 16)
    # per reference: pair a 4 instance entries, 3 position; pair b 4 and 4 (ref-0: 3)
    assert c["instance"] == {"entries": 32, "positives": 5}
    assert c["position"] == {"entries": 27, "positives": 4}
    assert c["listed_but_not_in_subset"] == {"moved": 2, "removed": 0}
    assert c["short_form_rescans_skipped"] == 4
    rows = row_table(data)
    assert int(rows.mask[:, POSITION].sum()) == 27 and int(rows.y[:, INSTANCE].sum()) == 5


def test_graphs_carry_classes_and_relations_only(metadata: Path) -> None:
    data = load_real_data(metadata)
    spec = fit_embedding([s.reference for s in data.scenes], data.taxonomy, REAL_EMBEDDING)
    assert not spec.layout.node_geometry and spec.layout.num_attributes == 0
    graphs = labelled_graphs(data.scenes[:1], spec, data.taxonomy)
    assert len(graphs) == 2 and graphs[0].x is graphs[1].x  # one reference graph, shared
    g = graphs[0]
    assert g.x.shape == (6, spec.layout.num_groups)
    # edges: the three related pairs, both directions, and nothing within "tau"
    pairs = {tuple(e) for e in g.edge_index.t().tolist()}
    rows = {1: 0, 3: 2, 4: 3, 5: 4}  # instance id -> row
    related = {(rows[s], rows[o]) for s, o, _, _ in RELATIONS}
    assert pairs == related | {(o, s) for s, o in related}
    assert (g.edge_attr[:, -EDGE_GEOMETRY_DIM:] == 0).all() and (g.geom == 0).all()


def test_folds_and_inner_validation() -> None:
    folds = assign_folds(47, 5, seed=0)
    assert sorted(np.bincount(folds).tolist()) == [9, 9, 9, 10, 10]
    assert (folds == assign_folds(47, 5, seed=0)).all()
    assert (folds != assign_folds(47, 5, seed=1)).any()
    train = np.flatnonzero(folds != 0)
    val = inner_validation(train, 0.15, seed=0, fold=0)
    assert len(val) == round(0.15 * len(train)) and set(val) <= set(train)
    with pytest.raises(ValueError, match="at least 5 references"):
        assign_folds(4, 5, seed=0)
    with pytest.raises(ValueError, match="folds"):
        RealPlan(folds=1)


def _run(root: Path, out: Path, *extra: str) -> dict[str, Any]:
    out.mkdir(parents=True, exist_ok=True)
    argv = ["--table", "real", "--real-root", str(root), "--out", str(out), *FAST, *extra]
    assert experiments.main(argv) == 0
    result: dict[str, Any] = json.loads((out / "real.json").read_text())
    return result


def test_study_end_to_end_and_resume(metadata: Path, tmp_path: Path) -> None:
    res = _run(metadata, tmp_path / "a", "--seeds", "0,1")
    assert set(res["rows"]) == {"deltavsg", "deltavsg_prior", "class_prior"}
    assert set(res["differences"]) == {"deltavsg - class_prior", "deltavsg_prior - class_prior"}
    assert res["interval"]["method"] == "percentile" and res["interval"]["clusters"] == 4
    assert res["selected_on"] == "validation" and res["split"].startswith("cross-validation")
    prior = res["rows"]["class_prior"]["position"]["auroc_within_class"]["values"]
    assert len(prior) == 2 and set(prior) <= {0.5, None}  # ties inside a (class, fold)
    manifest = verify_outputs(tmp_path / "a", "study-real")
    assert {"real.json", "real.md"} <= set(manifest["files"])
    # the journalled runs give the same figures again
    journal = "study-real.journal.jsonl"
    live = tmp_path / "b" / ".study-real-run"
    live.mkdir(parents=True)
    lines = (tmp_path / "a" / journal).read_bytes().splitlines(True)
    (live / journal).write_bytes(b"".join(lines[:4]))
    again = _run(metadata, tmp_path / "b", "--seeds", "0,1", "--resume")
    assert again["rows"] == res["rows"] and again["differences"] == res["differences"]
    assert not live.exists()


def _bad_roots(tmp_path: Path) -> Iterator[tuple[Path, str]]:
    """(root, the file the one-line error must name)."""
    yield tmp_path / "nowhere", "nowhere"
    empty = tmp_path / "empty"
    empty.mkdir()
    yield empty, "3RScan.json"
    no_subset = write_metadata(tmp_path / "no_subset")
    (no_subset / SUBSET_FILES[0]).unlink()
    yield no_subset, SUBSET_FILES[0]
    bad_json = write_metadata(tmp_path / "bad_json")
    (bad_json / "3RScan.json").write_text("[{")
    yield bad_json, "3RScan.json"
    bad_subset = write_metadata(tmp_path / "bad_subset")
    (bad_subset / SUBSET_FILES[0]).write_text(json.dumps({"scans": [{"scan": "ref-0"}]}))
    yield bad_subset, SUBSET_FILES[0]
    unknown = write_metadata(tmp_path / "unknown")
    doc = json.loads((unknown / SUBSET_FILES[0]).read_text())
    doc["scans"][0]["objects"]["3"] = "no such class"
    (unknown / SUBSET_FILES[0]).write_text(json.dumps(doc))
    yield unknown, SUBSET_FILES[0]
    uncovered = write_metadata(tmp_path / "uncovered")
    (uncovered / SUBSET_FILES[0]).write_text(json.dumps({"scans": []}))
    yield uncovered, SUBSET_FILES[0]
    yield TINY_ROOT, "no validation reference"  # a 3RScan-format folder without validation


def test_bad_inputs_are_one_line_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for root, name in _bad_roots(tmp_path):
        with pytest.raises(DatasetError, match=name):
            load_real_data(root)
        argv = ["--table", "real", "--real-root", str(root), "--out", str(tmp_path), *FAST]
        assert experiments.main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("error: ") and name in err and "\n" not in err, err
    for argv in (["--table", "real"], ["--real-root", str(tmp_path), "--table", "expected"]):
        assert experiments.main([*argv, "--out", str(tmp_path)]) == 2
        assert "--real-root" in capsys.readouterr().err


def test_a_3rscan_format_folder_is_reduced_to_classes_and_relations(synthetic_root: Path) -> None:
    data = load_real_data(synthetic_root)
    assert data.source.startswith("3RScan-format folder")
    assert set(data.files) == {"3RScan.json", "objects.json", "relationships.json"}
    full = load_dataset(synthetic_root, splits=("validation",)).split("validation")
    assert data.reference_ids == [s.scene_id for s in full] and full
    for scene, orig in zip(data.scenes, full, strict=True):
        ref, o = scene.reference, orig.reference
        assert (ref.objects.instance_ids == o.objects.instance_ids).all()
        assert (ref.relationships.predicates == o.relationships.predicates).all()
        assert not ref.objects.attributes.any() and not any(ref.objects.states)
        for rescan in orig.rescans:  # the real labels: 3RScan's lists, non-structural objects
            y, mask = real_labels(scene, rescan.scan_id, data.taxonomy)
            lab = pair_labels(
                orig, orig.scene_id, rescan.scan_id, LabelConfig(position_rule="annotated")
            )
            keep = mask[:, INSTANCE]
            cols = [POSITION, INSTANCE]
            assert (y[keep][:, cols] == lab.y[keep][:, cols]).all() and not mask[:, STATE].any()


def _independent_counts(root: Path) -> dict[str, int]:
    """The counts from the raw JSON, without the project's readers (structural classes from
    the project's taxonomy: what 'non-structural' means here)."""
    tax = default_taxonomy()
    skip = {c.label for c in tax.classes if c.structural} | {"floor", "ceiling"}
    subset = json.loads(next(root / n for n in SUBSET_FILES if (root / n).exists()).read_text())
    objects: dict[str, dict[int, str]] = {}
    for e in subset["scans"]:
        objects.setdefault(e["scan"], {}).update({int(k): v for k, v in e["objects"].items()})
    refs = [e for e in json.loads((root / "3RScan.json").read_text()) if e["reference"] in objects]
    out = {"references": len(refs), "pairs": 0, "objects": 0, "instance": 0, "removed": 0}
    out |= {"position": 0, "moved": 0}
    for e in refs:
        keep = [i for i, lab in objects[e["reference"]].items() if lab not in skip]
        out["objects"] += len(keep)
        for scan in e["scans"]:
            out["pairs"] += 1
            removed = set(scan["removed"])
            moved = {r["instance_reference"] for r in scan["rigid"]}
            out["instance"] += len(keep)
            out["removed"] += sum(i in removed for i in keep)
            out["position"] += sum(i not in removed for i in keep)
            out["moved"] += sum(i in moved and i not in removed for i in keep)
    return out


def test_public_metadata_tiny_budget(shared_public: Path, tmp_path: Path) -> None:
    argv = ["--table", "real", "--real-root", str(shared_public), "--out", str(tmp_path), *FAST]
    assert experiments.main(argv) == 0
    res = json.loads((tmp_path / "real.json").read_text())
    c, raw = res["data"]["counts"], _independent_counts(shared_public)
    assert (c["references"], c["pairs"], c["objects"]) == (47, 110, raw["objects"])
    assert (raw["references"], raw["pairs"]) == (47, 110)
    assert c["instance"] == {"entries": raw["instance"], "positives": raw["removed"]}
    assert c["position"] == {"entries": raw["position"], "positives": raw["moved"]}
    assert res["interval"] | {"replicates": 0} == res["interval"] | {
        "method": "percentile", "clusters": 47, "paired": True, "replicates": 0
    }  # fmt: skip
    assert "DIR" in res["command"] and str(shared_public) not in json.dumps(res)
    for per_var in res["rows"].values():
        for var in ("position", "instance"):
            assert all(c["low"] <= c["high"] for c in per_var[var].values())
    assert res["rows"]["class_prior"]["position"]["auroc_within_class"]["mean"] == 0.5
    diff = res["differences"]["deltavsg - class_prior"]["position"]["auroc"]
    assert diff["low"] <= diff["high"] and diff["replicates"] == 20
    md = (tmp_path / "real.md").read_text()
    assert "| deltavsg - class_prior |" in md
    # aggregates only: no scan id of the public files in what is written
    scans = json.loads((shared_public / "3RScan.json").read_text())
    ids = {e["reference"] for e in scans} | {s["reference"] for e in scans for s in e["scans"]}
    text = md + (tmp_path / "real.json").read_text()
    assert not [i for i in ids if i in text]
