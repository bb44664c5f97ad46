"""The observation window a learned policy's network reads (``history`` k > 1): the window
itself, its card field, a policy that acts on it, and the trainer's wrapper and
demonstrations that must feed the network the same window.

Policy files are built by hand, as in ``test_learned_grip.py``: no training.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from test_learned_grip import grip_network, write_grip_policy

from handover_gym.envs.spaces import OBS, OBS_SIZE, ArmCommand
from handover_gym.evaluation.training import HistoryObservation
from handover_gym.evaluation.warm_start import collect_demonstrations
from handover_gym.policies import LearnedPolicy
from handover_gym.policies import policy_file as pf
from handover_gym.policies.history import (
    HISTORY_MAX,
    ObservationHistory,
    check_history,
    newest_frame,
    stacked_space,
)

GRIP_OBS = OBS_SIZE + 2


def write_window_policy(folder: Path, history: int, seed: int = 0) -> tuple[Path, Any]:
    """A grip policy of ``history`` frames (zip + card) and its network."""
    network = grip_network(seed=seed, history=history)
    return write_grip_policy(folder, network, history=history), network


def grip_observations(n: int, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(n, GRIP_OBS)).astype(np.float32)
    obs[:, OBS.released] = 0.0
    return obs


# -- the window ---------------------------------------------------------------------------------
def test_the_window_is_the_newest_frames_oldest_first_padded_with_the_first() -> None:
    history = ObservationHistory(3, 2)
    frames = [np.array([i, -i], dtype=np.float32) for i in range(1, 6)]
    windows = [history.push(f) for f in frames]
    assert windows[0].tolist() == [1, -1, 1, -1, 1, -1]
    assert windows[1].tolist() == [1, -1, 1, -1, 2, -2]
    assert windows[4].tolist() == [3, -3, 4, -4, 5, -5]
    assert newest_frame(windows[4], 2).tolist() == [5, -5]
    history.reset()
    assert history.push(np.array([9.0, 8.0])).tolist() == [9, 8] * 3
    assert windows[4].dtype == np.float32 and history.size == 6


def test_a_returned_window_is_a_copy() -> None:
    history = ObservationHistory(2, 1)
    first = history.push(np.array([1.0]))
    history.push(np.array([2.0]))
    assert first.tolist() == [1.0, 1.0]


@pytest.mark.parametrize("bad", [0, HISTORY_MAX + 1, -1, 2.0, "4", True, None])
def test_a_window_length_outside_the_range_is_refused(bad: Any) -> None:
    with pytest.raises(ValueError, match=f"in \\[1, {HISTORY_MAX}\\]"):
        check_history(bad)


@pytest.mark.parametrize("bad", [np.zeros(3), np.zeros((1, 2)), np.zeros(())])
def test_a_frame_of_the_wrong_shape_is_refused(bad: np.ndarray) -> None:
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        ObservationHistory(2, 2).push(bad)


def test_the_window_space_tiles_the_frame_bounds() -> None:
    frame = gym.spaces.Box(
        low=np.array([0.0, -1.0], np.float32), high=np.array([1.0, 5.0], np.float32)
    )
    space = stacked_space(frame, 3)
    assert space.low.tolist() == [0, -1] * 3 and space.high.tolist() == [1, 5] * 3
    with pytest.raises(ValueError, match="1-D Box"):
        stacked_space(gym.spaces.Box(0.0, 1.0, (2, 2), np.float32), 2)


# -- the card and the policy ---------------------------------------------------------------------
def test_a_window_card_records_one_frame_and_builds_the_stacked_network(tmp_path: Path) -> None:
    zip_path, _ = write_window_policy(tmp_path, 4)
    card = json.loads(pf.card_path(zip_path).read_text())
    assert card["history"] == 4 and card["observation_space"]["shape"] == [GRIP_OBS]
    policy = LearnedPolicy.load(zip_path)
    assert policy.card.history == 4 and policy.params()["history"] == 4
    assert policy.policy.observation_space.shape == (4 * GRIP_OBS,)
    assert pf.parameter_count("ppo", [8], "grip", 4) == sum(
        p.numel() for p in policy.policy.parameters()
    )


@pytest.mark.parametrize("bad", [0, 17, "4", True, 2.5])
def test_a_card_with_a_bad_history_is_refused(tmp_path: Path, bad: Any) -> None:
    zip_path, _ = write_window_policy(tmp_path, 2)
    card = json.loads(pf.card_path(zip_path).read_text())
    card["history"] = bad
    pf.card_path(zip_path).write_text(json.dumps(card))
    with pytest.raises(ValueError, match="history"):
        LearnedPolicy.load(zip_path)


def test_weights_of_another_window_length_do_not_fit_the_card(tmp_path: Path) -> None:
    zip_path, _ = write_window_policy(tmp_path, 2)
    card = json.loads(pf.card_path(zip_path).read_text())
    card["history"] = 3
    pf.card_path(zip_path).write_text(json.dumps(card))
    with pytest.raises(ValueError, match="do not fit the network"):
        LearnedPolicy.load(zip_path)


def test_the_policy_acts_as_its_network_on_the_window(tmp_path: Path) -> None:
    zip_path, network = write_window_policy(tmp_path, 3)
    policy = LearnedPolicy.load(zip_path)
    obs = grip_observations(6)
    history = ObservationHistory(3, GRIP_OBS)
    for episode in range(2):
        policy.reset()
        history.reset()
        for frame in obs[episode:]:
            got, _ = policy.predict(frame, deterministic=True)
            want, _ = network.predict(history.push(frame), deterministic=True)
            assert got.tolist() == want.tolist()


def test_episode_start_restarts_the_window(tmp_path: Path) -> None:
    zip_path, network = write_window_policy(tmp_path, 2)
    policy = LearnedPolicy.load(zip_path)
    a, b = grip_observations(2)
    policy.predict(a, deterministic=True)
    got, _ = policy.predict(b, episode_start=np.array([True]), deterministic=True)
    want, _ = network.predict(np.concatenate([b, b]), deterministic=True)
    assert got.tolist() == want.tolist()


def test_a_window_policy_refuses_a_batch(tmp_path: Path) -> None:
    zip_path, _ = write_window_policy(tmp_path, 2)
    with pytest.raises(ValueError, match="one observation at a time"):
        LearnedPolicy.load(zip_path).predict(grip_observations(3))


def test_the_gates_read_the_newest_frame(tmp_path: Path) -> None:
    """With a 3 N stop gate, *stop* waits for the newest frame's force, not the window's."""
    zip_path, _ = write_window_policy(tmp_path, 2)
    card = json.loads(pf.card_path(zip_path).read_text())
    card["stop_gate"] = 3.0
    pf.card_path(zip_path).write_text(json.dumps(card))
    policy = LearnedPolicy.load(zip_path)
    quiet, loud = grip_observations(2)
    quiet[OBS.force_peak], loud[OBS.force_peak] = 0.0, 50.0
    policy.policy.predict = lambda *a, **k: (np.array([ArmCommand.STOP, 5]), None)
    policy.predict(loud, deterministic=True)
    assert policy.predict(quiet, deterministic=True)[0][0] == ArmCommand.CONTINUE
    assert policy.predict(loud, deterministic=True)[0][0] == ArmCommand.STOP


# -- training feeds the same window --------------------------------------------------------------
class _CountingEnv(gym.Env[np.ndarray, int]):
    """Observation ``[t, -t]`` at step ``t``; an episode lasts 4 steps."""

    observation_space = gym.spaces.Box(-10.0, 10.0, (2,), dtype=np.float32)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed: int | None = None, options: Any = None) -> Any:
        super().reset(seed=seed)
        self.t = 0
        return np.array([0.0, 0.0], dtype=np.float32), {}

    def step(self, action: int) -> Any:
        self.t += 1
        obs = np.array([self.t, -self.t], dtype=np.float32)
        return obs, 1.0, self.t >= 4, False, {"outcome": "handed_over"}


class _Teacher:
    def __init__(self) -> None:
        self.seen: list[list[float]] = []

    def reset(self) -> None:
        pass

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> Any:
        self.seen.append(np.asarray(obs).tolist())
        return np.int64(0), None


def test_the_training_wrapper_feeds_the_policys_window() -> None:
    env = HistoryObservation(_CountingEnv(), 3)
    assert env.observation_space.shape == (6,)
    history = ObservationHistory(3, 2)
    obs, _ = env.reset(seed=0)
    assert obs.tolist() == history.push(np.zeros(2)).tolist()
    for t in range(1, 4):
        obs = env.step(0)[0]
        assert obs.tolist() == history.push(np.array([t, -t])).tolist()
    env.reset(seed=1)
    assert env.step(0)[0].tolist() == [0, 0, 0, 0, 1, -1]


def test_demonstrations_record_the_window_and_the_teacher_reads_the_frame() -> None:
    teacher = _Teacher()
    demos = collect_demonstrations(_CountingEnv(), teacher, 2, 0, gamma=0.9, history=2)
    assert demos.observations.shape == (8, 4)
    assert demos.observations[:4].tolist() == [
        [0, 0, 0, 0],
        [0, 0, 1, -1],
        [1, -1, 2, -2],
        [2, -2, 3, -3],
    ]
    assert demos.observations[4].tolist() == [0, 0, 0, 0]  # a new episode, a new window
    assert teacher.seen[:2] == [[0, 0], [1, -1]]
