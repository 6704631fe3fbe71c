"""The one did-you-mean helper (``vsg_sim.suggestions``) and the messages built on it."""

from __future__ import annotations

import doctest

import pytest

import vsg_sim.suggestions
from vsg_sim.data.taxonomy import default_taxonomy
from vsg_sim.learning.models import ModelError, model_class
from vsg_sim.planners.registry import UnknownPlannerError, make_planner
from vsg_sim.suggestions import suggest


def test_docstring_examples_hold() -> None:
    assert doctest.testmod(vsg_sim.suggestions).failed == 0


def test_message_names_close_matches_and_counts_the_known_ones() -> None:
    msg = suggest("chiar", ("chair", "table", "stool"), "class label")
    assert msg == "unknown class label 'chiar'. Did you mean 'chair'? (3 known class labels)"
    assert (
        suggest("zzz", ["chair"], "class label")
        == "unknown class label 'zzz'. (1 known class labels)"
    )


def test_at_most_three_matches_best_first() -> None:
    msg = suggest("chair", ["chairs", "chair1", "chair2", "chair3", "stool"], "label")
    assert msg.count("'chair") == 4  # the name itself and three matches
    assert "stool" not in msg.split("?")[0]


def test_cutoff_and_list_known() -> None:
    known = {"coverage": 1, "ppo": 2}  # any collection of names: a registry dict is one
    assert "Did you mean" not in suggest("ppx", known, "planner", cutoff=0.9)
    msg = suggest("ppx", known, "planner", cutoff=0.5, list_known=True)
    assert msg == "unknown planner 'ppx'. Did you mean 'ppo'? Known planners: coverage, ppo"


def test_planner_registry_message_starts_as_the_helpers() -> None:
    with pytest.raises(UnknownPlannerError) as err:
        make_planner("coverag")
    assert str(err.value).startswith("unknown planner 'coverag'. Did you mean 'coverage'?")
    assert "Known planners: " in str(err.value)


def test_any_iterable_of_names() -> None:
    msg = suggest("ppx", (n for n in ("coverage", "ppo")), "planner", cutoff=0.5)
    assert msg == "unknown planner 'ppx'. Did you mean 'ppo'? (2 known planners)"


def test_taxonomy_and_model_registry_use_it() -> None:
    t = default_taxonomy()
    with pytest.raises(ValueError) as err:
        t.class_id("chiar")
    assert str(err.value) == suggest("chiar", t.labels, "class label")
    with pytest.raises(ModelError, match=r"Did you mean 'deltavsg'.*Known models: deltavsg"):
        model_class("deltavsgg")
