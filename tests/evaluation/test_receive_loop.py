"""Receive-v0 loop recordings (a few real episodes), the Receive training path's refusals, the
seed blocks, and the detector-driven Receive policy."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from handover_gym.detectors.receive_labels import RECEIVE_CLASSES, label_receive_decisions
from handover_gym.detectors.recording import LoopDataset, load_loop_dataset, save_loop_dataset
from handover_gym.envs.receive_spaces import RECEIVE_OBS, RECEIVE_OBS_SIZE
from handover_gym.envs.spaces import BIDULE_MASS, GRAVITY
from handover_gym.evaluation import receive_loop as rl
from handover_gym.evaluation.detector_train import main as train_main
from handover_gym.evaluation.detector_train import recordings
from handover_gym.evaluation.receive_detector import train_receive_model
from handover_gym.evaluation.seeds import SEED_RANGES
from handover_gym.policies.receive import RECEIVE_POLICIES
from handover_gym.policies.receive_detector import DetectorReceivePolicy


@pytest.fixture(scope="module")
def recorded() -> LoopDataset:
    """One training and one held-out episode of releasing givers (no obstacle)."""
    return rl.record_receive_dataset(
        1,
        1,
        seed=3,
        progress=False,
        env_kwargs={"givers": ["releases"], "obstacle_probability": 0.0},
    )


def test_episodes_are_recorded_with_labels_from_the_truth(recorded: LoopDataset) -> None:
    assert recorded.meta["protocol"] == "receive-loop" and recorded.classes == RECEIVE_CLASSES
    train, test = recorded.episodes
    assert train.seed in rl.TRAIN_SEEDS and test.seed in rl.TEST_SEEDS
    for ep in recorded.episodes:
        ev = ep.events
        assert ev["giver_release_time"] == ep.truth["giver_release_time"]
        np.testing.assert_array_equal(
            ep.labels,
            label_receive_decisions(
                ep.decision_index,
                t0=ep.t0,
                giver_release_time=ev["giver_release_time"],
                retract_time=ev["retract_time"],
                collision_times=ev["collision_times"],
            ),
        )
        assert len(ep.stream) == 20 * len(ep.actions)
        assert lo_hi(ep.robot["carry_share"], rl.CARRY_SHARE)
        assert lo_hi(ep.robot["pull_delay_s"], rl.PULL_DELAY_S)
        assert ep.randomisation["applied"]
    counts = recorded.meta["counts"]
    assert counts["train"]["released"] + counts["test"]["released"] > 0


def lo_hi(x: float, bounds: tuple[float, float]) -> bool:
    return bounds[0] <= x <= bounds[1]


def test_recordings_round_trip_and_are_reloaded_by_the_training_path(
    recorded: LoopDataset, tmp_path: Path
) -> None:
    path = save_loop_dataset(tmp_path / "r", recorded)
    back = recordings(str(path), protocol="receive-loop")
    np.testing.assert_array_equal(back.episodes[1].labels, recorded.episodes[1].labels)
    with pytest.raises(ValueError, match="holds 'receive-loop' recordings, not 'loop'"):
        recordings(str(path), protocol="loop")
    with pytest.raises(ValueError, match="protocol must be one of"):
        recordings(str(path), protocol="receive")
    assert load_loop_dataset(path).classes == RECEIVE_CLASSES


def test_the_training_path_refuses_handover_recordings_and_short_classes(
    recorded: LoopDataset,
) -> None:
    with pytest.raises(ValueError, match="trains on 'receive-loop' recordings"):
        train_receive_model(LoopDataset([], {"protocol": "loop"}))
    with pytest.raises(ValueError, match="'collision' decisions, fewer than"):
        train_receive_model(recorded, per_class=5, noise=10, contact_noise=5)


def test_the_cli_names_a_bad_count(capsys: pytest.CaptureFixture[str]) -> None:
    assert train_main(["--protocol", "receive-loop", "--noise", "0", "--no-progress"]) == 2
    assert "--noise must be >= 1" in capsys.readouterr().err


def test_the_seed_blocks_are_the_registrys_and_new() -> None:
    assert rl.TRAIN_SEEDS == SEED_RANGES["receive-loop-train"].seeds
    assert rl.TEST_SEEDS == SEED_RANGES["receive-loop-test"].seeds
    assert rl.TRAIN_SEEDS.stop <= rl.TEST_SEEDS.start


def _holding(carried_share: float, p_released: float) -> np.ndarray:
    """An observation of a closed, approaching gripper carrying a share of the bare weight."""
    obs = np.zeros(RECEIVE_OBS_SIZE, dtype=np.float32)
    obs[RECEIVE_OBS.time] = 2.0
    obs[RECEIVE_OBS.phase.start] = 1.0  # approach
    obs[RECEIVE_OBS.held_load] = carried_share * BIDULE_MASS * GRAVITY
    obs[RECEIVE_OBS.detector] = (0.0, p_released, 1.0 - p_released)
    return obs


def test_the_detector_policy_pulls_on_a_released_call_once_the_wrist_carries_the_gate() -> None:
    assert "receive-detector" in RECEIVE_POLICIES
    policy = RECEIVE_POLICIES["receive-detector"]()
    assert isinstance(policy, DetectorReceivePolicy)
    assert policy.env_kwargs() == {"detector": "receive-wpt-rvm"}
    assert not policy.released_call(_holding(0.6, 0.99))  # the giver still carries a share
    assert not policy.released_call(_holding(0.9, 0.9))  # no call
    assert policy.released_call(_holding(0.9, 0.97))
    far = np.zeros(RECEIVE_OBS_SIZE)
    far[RECEIVE_OBS.object_rel] = (0.2, 0.0, 0.0)  # the open gripper far from the object
    far[RECEIVE_OBS.detector] = (0.9, 0.0, 0.1)  # the detector calls a collision
    assert not policy._hit(far)  # by default the wrist rule alone decides
    assert DetectorReceivePolicy(collision_call=True)._hit(far)
    with pytest.raises(ValueError, match="threshold must be in"):
        DetectorReceivePolicy(threshold=0.0)
    with pytest.raises(ValueError, match="gate_share must be in"):
        DetectorReceivePolicy(gate_share=-1.0)
