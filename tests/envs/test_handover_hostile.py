"""The hand-over env refuses what it cannot honour, with the reason: control periods beyond
the static window, reward weights that overflow, a copy mid-episode, a detector whose output
is no probability vector, a diverging simulation; NumPy integer seeds are seeds."""

from __future__ import annotations

import copy
import pickle
from typing import Any

import numpy as np
import pytest

from handover_gym.envs.handover import HandOverEnv, SimulationUnstable
from handover_gym.envs.spaces import DETECTOR_CLASSES


@pytest.mark.parametrize(
    ("kwargs", "word"),
    [
        ({"frame_skip": 101}, r"frame_skip must be an int in \[1, 100\]"),
        ({"frame_skip": 0}, r"frame_skip must be an int in \[1, 100\]"),
        ({"outcome_weight": 1e308}, r"outcome_weight must be a number in \[0, 1e\+06\]"),
        ({"delay_weight": float("nan")}, "delay_weight"),
        ({"force_weight": True}, "force_weight"),
        ({"collision_deadline": float("inf")}, "collision_deadline"),
    ],
)
def test_arguments_out_of_range_are_refused_by_name(kwargs: dict[str, Any], word: str) -> None:
    with pytest.raises(ValueError, match=word):
        HandOverEnv(**kwargs)


def test_frame_skip_100_and_numpy_integers_work() -> None:
    env = HandOverEnv(version="v1", frame_skip=np.int64(100))
    _, info = env.reset(seed=np.int64(3))
    assert env.frame_skip == 100 and info["ft"].shape == (100, 6)
    env.step(0)
    _, again = HandOverEnv(version="v1", frame_skip=100).reset(seed=3)
    assert again["scenario"] == info["scenario"]
    with pytest.raises(TypeError, match="seed"):
        env.reset(seed=np.bool_(True))


def test_a_copy_mid_episode_is_refused_and_before_reset_keeps_the_arguments() -> None:
    env = HandOverEnv(version="v0", frame_skip=10)
    clone = copy.deepcopy(env)
    assert clone._init_kwargs == env._init_kwargs
    env.reset(seed=0)
    for copier in (copy.deepcopy, pickle.dumps):
        with pytest.raises(TypeError, match="cannot be pickled or copied after reset"):
            copier(env)


class BrokenDetector:
    """A streaming detector whose output is not a probability vector."""

    classes_ = DETECTOR_CLASSES
    rate_hz = 50.0

    def __init__(self, output: list[float]) -> None:
        self.output = np.asarray(output)

    def reset(self) -> None:
        pass

    def push(self, samples: np.ndarray, t0: float, dt: float) -> list[tuple[float, np.ndarray]]:
        return [(t0, self.output)]

    @property
    def probabilities(self) -> np.ndarray:
        return self.output


@pytest.mark.parametrize("output", [[float("nan"), 0.5, 0.5], [0.5, 0.5, 0.5], [1.2, -0.2, 0.0]])
def test_a_detector_whose_output_is_no_probability_vector_is_refused(output: list[float]) -> None:
    env = HandOverEnv(version="v1", detector=BrokenDetector(output))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="the detector's output"):
        env.step(0)


def test_a_diverging_simulation_is_an_error_not_an_outcome() -> None:
    env = HandOverEnv(version="v1")
    env.reset(seed=0)
    env.step(0)
    env.scene.data.qvel[:] = 1e12  # the physics cannot follow this
    with pytest.raises(SimulationUnstable, match="the simulation became unstable"):
        env.step(0)
