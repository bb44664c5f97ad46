"""The Receive detector's labels on hand-built truths, its recordings' file round trip, and the
bundled ``receive-wpt-rvm``: it loads without unpickling, its classes say what they are, and it
fills the env's detector slots in their order."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from handover_gym.detectors import DETECTOR_CLASSES
from handover_gym.detectors import recording as rec
from handover_gym.detectors.decision_labels import COLLISION_HOLD, decision_indices
from handover_gym.detectors.model_io import load_detector, load_spec, model_files
from handover_gym.detectors.receive_labels import (
    RECEIVE_CLASSES,
    RELEASED_HORIZON,
    label_receive_decisions,
)
from handover_gym.detectors.slots import SLOTS, SlotDetector, slot_order, slotted_spec

IDX = decision_indices(4000)  # decisions at 1.04 ... 4.0 s with t0 = 0.001
T0 = 0.001
TIMES = T0 + IDX / 1000.0


def _labels(release: float, retract: float, hits: tuple[float, ...] = ()) -> np.ndarray:
    return label_receive_decisions(
        IDX, t0=T0, giver_release_time=release, retract_time=retract, collision_times=hits
    )


def test_released_for_the_horizon_then_ignored_until_and_after_the_retract() -> None:
    labels = _labels(2.0, 3.0)
    released = TIMES[labels == "released"]
    assert released.min() == pytest.approx(2.0)  # from the decision at the release
    assert released.max() < 2.0 + RELEASED_HORIZON + 1e-9  # ten 50 Hz decisions
    assert released.size == round(RELEASED_HORIZON * 50) + 1
    assert set(labels[TIMES < 2.0 - 1e-9]) == {"noise"}  # the approach, the grip
    assert set(labels[TIMES > 2.0 + RELEASED_HORIZON + 1e-9]) == {""}  # unanswered, retracted


def test_a_quick_retract_ends_the_event_and_everything_after_is_ignored() -> None:
    labels = _labels(2.0, 2.06)
    assert TIMES[labels == "released"].max() == pytest.approx(2.06)
    assert set(labels[TIMES > 2.06 + 1e-9]) == {""}


def test_a_giver_that_keeps_the_object_gives_noise_until_the_give_back() -> None:
    labels = _labels(math.inf, 3.0)
    assert set(labels[TIMES <= 3.0 + 1e-9]) == {"noise"}
    assert set(labels[TIMES > 3.0 + 1e-9]) == {""}
    assert set(_labels(math.inf, math.inf)) == {"noise"}


def test_collisions_follow_handovers_hold_rule_and_the_release_wins() -> None:
    labels = _labels(math.inf, math.inf, (1.5,))
    hit = TIMES[labels == "collision"]
    assert hit.min() == pytest.approx(1.5) and hit.max() < 1.5 + COLLISION_HOLD
    both = _labels(1.6, math.inf, (1.5,))
    assert both[np.isclose(TIMES, 1.6)][0] == "released"  # as HandOver's grasp over collision


def test_class_names_say_what_they_are_and_fill_the_env_slots_in_order() -> None:
    assert RECEIVE_CLASSES == ("collision", "released", "noise")
    assert SLOTS[RECEIVE_CLASSES] == {
        "collision": "collision",
        "released": "grasp",
        "noise": "noise",
    }
    assert slot_order(("noise", "released", "collision")) == (2, 1, 0)
    with pytest.raises(ValueError, match="fill no env detector slots"):
        slot_order(("collision", "grasp", "released"))


def _receive_episode(seed: int, part: str) -> rec.LoopEpisode:
    stream = np.random.default_rng(seed).normal(size=(4000, 6)).astype(np.float32)
    events = {
        "giver_release_time": 2.0,
        "retract_time": 2.1,
        "collision_times": [1.2],
        "first_contact_time": 1.9,
        "outcome": "received",
    }
    return rec.LoopEpisode(
        seed=seed,
        part=part,
        scenario={},
        stream=stream,
        t0=T0,
        decision_index=IDX,
        labels=_labels(2.0, 2.1, (1.2,)),
        truth={"robot_touch_time": 1.9},
        robot={},
        randomisation={},
        events=events,
        actions=np.zeros(200, np.int8),
        load_share=np.zeros(200, np.float32),
    )


def test_receive_recordings_round_trip_and_cut_windows_of_their_own_classes(
    tmp_path: Path,
) -> None:
    episodes = [_receive_episode(1, "train"), _receive_episode(2, "test")]
    meta = {"protocol": "receive-loop", "counts": rec.decision_counts(episodes, RECEIVE_CLASSES)}
    data = rec.LoopDataset(episodes, meta)
    assert data.classes == RECEIVE_CLASSES
    assert meta["counts"]["train"]["released"] == 6  # 2.0 to 2.1 s
    path = rec.save_loop_dataset(tmp_path / "r", data)
    back = rec.load_loop_dataset(path)
    np.testing.assert_array_equal(back.episodes[0].labels, episodes[0].labels)
    counts = {"collision": 3, "released": 3, "noise": 4}
    w = back.windows("train", per_class=counts, contact_noise=2)
    assert sorted(set(w.labels)) == ["collision", "noise", "released"]
    with pytest.raises(ValueError, match="classes must be among"):
        back.windows("train", classes=("grasp",))
    # labels that do not follow from the stored events are refused, by the Receive rule
    episodes[0].events["giver_release_time"] = 2.5
    bad = rec.save_loop_dataset(tmp_path / "bad", rec.LoopDataset(episodes, meta))
    with pytest.raises(ValueError, match="do not follow from the stored event times"):
        rec.load_loop_dataset(bad)


def test_an_unknown_protocol_is_refused() -> None:
    with pytest.raises(ValueError, match="protocol must be one of"):
        _ = rec.LoopDataset([], {"protocol": "other"}).classes


def test_the_bundled_model_loads_without_pickles_and_names_its_classes() -> None:
    npz, js = model_files("receive-wpt-rvm")
    assert npz.stat().st_size < 200_000 and js.stat().st_size < 50_000
    spec = load_spec("receive-wpt-rvm")
    assert spec.classes == RECEIVE_CLASSES  # in the file, in the env's slot order
    card = spec.metadata
    assert card["protocol"] == "receive-loop" and card["env_slots"]["released"] == "grasp"
    assert len(card["decisions"]["confusion"]) == 3
    det = load_detector("receive-wpt-rvm")
    assert isinstance(det, SlotDetector)
    assert det.classes_ == DETECTOR_CLASSES and det.event_classes == RECEIVE_CLASSES
    assert isinstance(det.fresh(), SlotDetector)


def test_the_slotted_model_gives_each_class_the_same_probability() -> None:
    spec = load_spec("receive-wpt-rvm")
    shuffled = slotted_spec(spec)  # already in slot order: the same spec
    assert shuffled is spec
    import dataclasses

    order = [2, 0, 1]
    other = dataclasses.replace(
        spec,
        coef=spec.coef[order],
        intercept=spec.intercept[order],
        classes=tuple(spec.classes[i] for i in order),
    )
    window = np.random.default_rng(0).normal(0.0, 3.0, (spec.n_channels, spec.n_samples))
    p = SlotDetector(spec).decide(window)
    q = SlotDetector(slotted_spec(other)).decide(window)
    np.testing.assert_allclose(p, q, rtol=0, atol=1e-12)
