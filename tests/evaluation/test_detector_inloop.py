"""The in-loop detector study: candidates fitted on loop windows, scored per decision and with
the detector-trigger policy, the choice of the bundled variant and its report section."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from handover_gym.detectors import DETECTOR_CLASSES
from handover_gym.detectors import decision_labels as dlab
from handover_gym.detectors import recording as rec
from handover_gym.detectors.pipeline import make_paper_detector
from handover_gym.detectors.streaming import StreamingDetector
from handover_gym.detectors.train import fit_detector
from handover_gym.detectors.window_stream import WindowStreamingDetector
from handover_gym.evaluation import detector_inloop as il
from handover_gym.evaluation import detector_loop as dl
from handover_gym.evaluation.suites import BUILTIN_SUITES, load_suite
from handover_gym.policies.scripted import DetectorTriggerPolicy

#: Short episodes with firm grasps and bumps: every class appears in a few decisions.
SHORT: dict[str, Any] = {
    "behaviours": ["firm_grasp", "bump"],
    "obstacles": ["none"],
    "max_episode_steps": 170,
}
COUNTS = {"collision": 4, "grasp": 4, "noise": 8}


@pytest.fixture(scope="module")
def loop() -> rec.LoopDataset:
    """Three training and two held-out short episodes."""
    return dl.record_loop_dataset(3, 2, seed=3, progress=False, env_kwargs=SHORT)


def _row(met: int, recall: float, fp: float, delay: float) -> dict[str, Any]:
    keys = list(il.TRIGGER_TARGETS)
    return {
        "decisions": {"macro_recall": recall},
        "trigger": {
            "targets_met": {k: i < met for i, k in enumerate(keys)},
            "false_positive_release": fp,
            "median_delay_from_contact_s": delay,
        },
    }


def test_choose_ranks_targets_then_fp_then_delay_then_recall() -> None:
    table = {
        "a": _row(2, 0.99, 0.0, 0.3),
        "b": _row(3, 0.50, 0.1, 0.9),
        "c": _row(3, 0.60, 0.1, math.nan),
        "d": _row(3, 0.60, 0.05, 0.8),
    }
    assert il.choose(table) == "d"  # fewer false positives beat a higher recall
    del table["d"]
    assert il.choose(table) == "b"  # a measured delay beats none, whatever the recall
    table["b"]["trigger"]["median_delay_from_contact_s"] = math.nan
    assert il.choose(table) == "c"  # then the recall decides
    with pytest.raises(ValueError, match="no candidates"):
        il.choose({})


def test_targets_are_the_issues_and_nan_never_meets() -> None:
    assert il.meets("false_positive_release", 0.01) and not il.meets("false_positive_release", 0.02)
    assert il.meets("firm_handed_over", 0.95) and not il.meets("firm_handed_over", 0.9)
    assert il.meets("median_delay_from_contact_s", 0.45)
    assert not il.meets("median_delay_from_contact_s", math.nan)


def test_trigger_seeds_are_outside_every_suite() -> None:
    seeds = set(il.TRIGGER_SEEDS)
    for name in BUILTIN_SUITES:
        assert not seeds & {ep.seed for ep in load_suite(name).episodes}, name
    assert not seeds & set(dl.TRAIN_SEEDS[:1000]) and il.TRIGGER_SEEDS[-1] < dl.TRAIN_SEEDS[0]


def test_as_streaming_uses_the_compiled_plan_for_rvms_only(loop: rec.LoopDataset) -> None:
    train = loop.windows("train", per_class=COUNTS, contact_noise=2)
    # the windows carry the recording code's digest under the key model cards use
    assert train.meta["env_code_digest"] == loop.meta["env_code_digest"]
    assert len(train.meta["env_code_digest"]) == 64
    rvm, _ = fit_detector(make_paper_detector(use_level=True, scale="standard"), train)
    assert isinstance(il.as_streaming(rvm), StreamingDetector)
    thr, _ = fit_detector(il.BASELINES["force threshold"](), train)
    assert isinstance(il.as_streaming(thr), WindowStreamingDetector)


def test_compare_scores_in_the_loop_and_the_report_names_the_bundled(
    loop: rec.LoopDataset,
) -> None:
    estimators = {"E+S+L": make_paper_detector(use_level=True, scale="standard")}
    table = il.compare(
        loop,
        estimators,
        per_class=COUNTS,
        contact_noise=2,
        trigger_seeds=list(il.TRIGGER_SEEDS[:1]),
        env_kwargs={"max_episode_steps": 60},
        progress=False,
    )
    row = table["E+S+L"]
    assert row["n_train"] == sum(COUNTS.values()) and row["n_vectors"] >= 1
    dec = row["decisions"]
    assert set(dec["per_class"]) == set(DETECTOR_CLASSES)
    n_test = sum(int(np.sum(ep.labels != "")) for ep in loop.episodes if ep.part == "test")
    assert dec["n_decisions"] == n_test == sum(map(sum, dec["confusion"]))
    trig = row["trigger"]
    assert trig["n"] == 1 and len(row["trigger_rows"]) == 1
    assert set(trig["targets_met"]) == set(il.TRIGGER_TARGETS)
    meta = {
        "command": "handover-gym detector-report --out X",
        "n_train_episodes": 3,
        "n_test_episodes": 2,
        "n_trigger": 1,
        "per_class": COUNTS,
        "contact_noise": 2,
        "trigger_seeds": (il.TRIGGER_SEEDS[0], il.TRIGGER_SEEDS[0]),
        "grasp_share": dlab.GRASP_SHARE,
        "collision_hold": dlab.COLLISION_HOLD,
    }
    text = il.markdown(table, chosen="E+S+L", meta=meta)
    assert "**E+S+L** (bundled)" in text and "handover-gym detector-report --out X" in text
    assert text.count("| **E+S+L** (bundled) |") == 2  # both tables
    # rows of the trigger table only (the bundled file with the policy's gated defaults)
    meta["extra_trigger_rows"] = {"bundled file, gated": trig}
    gated = il.markdown(table, chosen="E+S+L", meta=meta)
    assert gated.count("| bundled file, gated |") == 1
    assert gated.count("| **E+S+L** (bundled) |") == 2
    # the detectors are compared on their own calls: the selection policy has no gate, and
    # keeps the grasp threshold the bundled detector was chosen with (not today's default)
    assert il.SELECTION_POLICY == {"load_share": None, "threshold": 0.8}
    assert DetectorTriggerPolicy(**il.SELECTION_POLICY).collision_threshold == 0.8
