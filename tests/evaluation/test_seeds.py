"""The one registry of seed ranges (``evaluation/seeds.py``): the ranges are pairwise disjoint,
every bundled suite and both selection suites keep to their declared range, and the code that
draws seeds reads the registry."""

from __future__ import annotations

import itertools
import re
import sys
from pathlib import Path

import pytest

from handover_gym.evaluation import detector_inloop, detector_loop, training
from handover_gym.evaluation import suites as suites_module
from handover_gym.evaluation.seeds import SEED_RANGES, seed_range
from handover_gym.evaluation.suites import BUILTIN_SUITES, load_suite

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "studies"))
from study_loader import load_study

SELECTION = Path(__file__).resolve().parents[2] / "docs" / "reports" / "policy-selection"


def suite_range(name: str) -> str:
    """The registry's block of a bundled suite: its family (the name without ``-vN``).

    >>> suite_range("standard-v1"), suite_range("heldout-v1"), suite_range("quick")
    ('standard', 'heldout', 'quick')
    """
    return re.sub(r"-v\d+$", "", name)


def test_the_ranges_are_pairwise_disjoint_and_named_by_their_key() -> None:
    for name, block in SEED_RANGES.items():
        assert block.name == name and block.seeds.step == 1 and len(block.seeds) > 0
        assert block.purpose
    for a, b in itertools.combinations(SEED_RANGES.values(), 2):
        assert a.seeds.stop <= b.seeds.start or b.seeds.stop <= a.seeds.start, (a.name, b.name)


def test_every_bundled_suite_keeps_to_its_range() -> None:
    assert suite_range("standard-v2") == "standard"
    for suite_name in BUILTIN_SUITES:
        seeds = [e.seed for e in load_suite(suite_name).episodes]
        block = seed_range(suite_range(suite_name)).seeds
        assert seeds[0] == block.start, suite_name  # the suite's first seed is the block's
        assert all(s in block for s in seeds), suite_name


@pytest.mark.parametrize("name", ["policy-selection-v1", "trigger-selection-v1"])
def test_the_selection_suites_keep_to_the_selection_range(name: str) -> None:
    seeds = [e.seed for e in load_suite(str(SELECTION / f"{name}.json")).episodes]
    assert seeds and all(s in seed_range("selection").seeds for s in seeds)


def test_the_code_reads_the_registry() -> None:
    assert detector_loop.TRAIN_SEEDS == SEED_RANGES["loop-train"].seeds
    assert detector_loop.TEST_SEEDS == SEED_RANGES["loop-test"].seeds
    assert suites_module.HELDOUT_SEED0 == SEED_RANGES["heldout"].seeds.start
    assert training._parser().parse_args([]).seed in SEED_RANGES["training"].seeds
    trigger = detector_inloop.TRIGGER_SEEDS
    assert trigger.start in SEED_RANGES["selection"].seeds
    assert trigger.stop - 1 in SEED_RANGES["selection"].seeds
    sensitivity = load_study("detector_sensitivity")
    plan = sensitivity.episode_plan(200)
    assert all(seed in SEED_RANGES["sensitivity"].seeds for _, seed in plan)


def test_an_unknown_range_is_named() -> None:
    with pytest.raises(ValueError, match="unknown seed range 'nope'; known: training, standard"):
        seed_range("nope")
