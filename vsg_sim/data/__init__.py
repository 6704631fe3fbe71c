"""The data layer: taxonomy, the scene-graph data model, the 3RScan / 3DSSG reader and writer,
change labels of scan pairs, data-set statistics and atomic file writes.

>>> from vsg_sim.data import load_dataset, pair_labels
>>> dataset = load_dataset("path/to/3RScan")           # a Dataset of Scenes
>>> scene = dataset.scenes[0]
>>> labels = pair_labels(scene, scene.scene_id, scene.rescans[0].scan_id)  # y, mask (N, 3)

Nothing here imports the learning stack, the simulator or the generator.
"""

from __future__ import annotations

from vsg_sim.data.assets import ASSETS_DIR, AssetError, asset_path
from vsg_sim.data.fileio import (
    OutputError,
    atomic_directory,
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
)
from vsg_sim.data.formats import DatasetError, DatasetWarning
from vsg_sim.data.labels import (
    INSTANCE,
    POSITION,
    POSITION_RULES,
    STATE,
    VARIABILITIES,
    LabelConfig,
    PairLabels,
    pair_labels,
    scene_pairs,
)
from vsg_sim.data.reader import load_dataset, read_scenes_index
from vsg_sim.data.scene import (
    SPLITS,
    Dataset,
    ObjectSet,
    Relationships,
    RescanAnnotation,
    Scan,
    Scene,
    Split,
)
from vsg_sim.data.statistics import (
    class_change_counts,
    dataset_statistics,
    format_statistics,
    smoothed_class_rates,
)
from vsg_sim.data.subset import SubsetGraph, read_3dssg_subset
from vsg_sim.data.taxonomy import (
    Taxonomy,
    TaxonomyError,
    default_taxonomy,
    read_3dssg_taxonomy,
)
from vsg_sim.data.writer import write_dataset

__all__ = [
    "ASSETS_DIR",
    "INSTANCE",
    "POSITION",
    "POSITION_RULES",
    "SPLITS",
    "STATE",
    "VARIABILITIES",
    "AssetError",
    "Dataset",
    "DatasetError",
    "DatasetWarning",
    "LabelConfig",
    "ObjectSet",
    "OutputError",
    "PairLabels",
    "Relationships",
    "RescanAnnotation",
    "Scan",
    "Scene",
    "Split",
    "SubsetGraph",
    "Taxonomy",
    "TaxonomyError",
    "asset_path",
    "atomic_directory",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "class_change_counts",
    "dataset_statistics",
    "default_taxonomy",
    "format_statistics",
    "load_dataset",
    "pair_labels",
    "read_3dssg_subset",
    "read_3dssg_taxonomy",
    "read_scenes_index",
    "scene_pairs",
    "smoothed_class_rates",
    "write_dataset",
]
