"""Receive-v0 detector datasets recorded where the detector acts: every decision of seeded
Receive-v0 episodes, labelled from the ground truth.

HandOver's loop recordings (:mod:`handover_gym.evaluation.detector_loop`) for the other
direction, on the same machinery: the env's streaming detector decides every
:data:`~handover_gym.detectors.decision_labels.HOP` samples on the last
:data:`~handover_gym.detectors.decision_labels.WINDOW` (50 Hz at 1 kHz, warm-up ``"wait"``);
each recorded episode keeps its whole compensated wrench stream (``info["ft"]``, float32) in a
:class:`~handover_gym.detectors.recording.LoopEpisode`, its decisions labelled *released*,
*collision* or *noise* from ``ReceiveTruth``
(:func:`~handover_gym.detectors.receive_labels.label_receive_decisions`), and the
recordings are a :class:`~handover_gym.detectors.recording.LoopDataset` of protocol
``"receive-loop"`` (the same files, windows and replay).

**The recording robot** (:class:`ReceiveRecordingRobot`) plays the scripted Receive policy
(:class:`~handover_gym.policies.receive.ScriptedReceivePolicy`: approach, soft close, the
pull once the wrist carries a share of the weight and the load is flat, the give-back, its
wrist collision stop), with draws from ``default_rng([seed, ROBOT_STREAM])`` (stored in
``robot``) that vary what the windows hold:

* its ``carry_share`` uniform in :data:`CARRY_SHARE`: low ones pull while the giver still
  holds (the tug of war before the release), high ones wait for the whole load;
* the pull held back by a delay uniform in :data:`PULL_DELAY_S` once the policy asks for it
  (the static hold after the release, before the retraction);
* after the first ground-truth obstacle hit, a stop a reaction uniform in HandOver's
  :data:`~handover_gym.evaluation.loop_draws.STOP_REACTION_S` after it, unless the policy
  retracts (the policy's own wrist rule misses light hits; the windows then show the arm
  braking as a detector-driven robot's would).

**Domain randomisation**: HandOver's
(:func:`~handover_gym.evaluation.loop_draws.randomise_scenario`, from
``default_rng([seed, RANDOMISATION_STREAM])``) on the scenario's ``base``: the wrist sensor's
noise and bias, the giver's grip timing, load-transfer times and peak grip.

**Split by scenario seed**: training episodes from :data:`TRAIN_SEEDS`, held-out ones from
:data:`TEST_SEEDS`, the ``receive-loop-train`` and ``receive-loop-test`` blocks of
:data:`~handover_gym.evaluation.seeds.SEED_RANGES`.

Examples::

    handover-gym make-dataset --protocol receive-loop --train-episodes 160 \\
        --test-episodes 80 --out data/receive-loop
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, NamedTuple

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from handover_gym.detectors.receive_labels import (
    RECEIVE_CLASSES,
    RELEASED_HORIZON,
)
from handover_gym.detectors.recording import LoopEpisode, json_safe
from handover_gym.envs import RECEIVE_ENV_ID
from handover_gym.envs.receive_scenario import draw_receive_scenario
from handover_gym.envs.receive_spaces import RECEIVE_OBS, RECEIVE_PHASES, ReceiveArm
from handover_gym.envs.spaces import GRIP_LADDER_N
from handover_gym.policies.receive import ScriptedReceivePolicy

from .detector_loop import LoopRecorder, labelled_episode, play_steps, stream_constants
from .loop_draws import (
    RANDOMISATION_STREAM,
    ROBOT_STREAM,
    STOP_REACTION_S,
    draw_constants,
    randomise_scenario,
)
from .seeds import seed_range

__all__ = [
    "ACTION_LEVELS",
    "CARRY_SHARE",
    "PROTOCOL",
    "PULL_DELAY_S",
    "RECEIVE_LOOP",
    "TEST_SEEDS",
    "TRAIN_SEEDS",
    "ReceiveRecordingRobot",
    "record_receive_dataset",
    "record_receive_episode",
]

#: The recordings' protocol name (``meta["protocol"]``, the label rule of
#: :data:`~handover_gym.detectors.recording.LABEL_RULES`).
PROTOCOL = "receive-loop"
#: Scenario seeds of the two parts (:data:`~handover_gym.evaluation.seeds.SEED_RANGES`).
TRAIN_SEEDS = seed_range("receive-loop-train").seeds
TEST_SEEDS = seed_range("receive-loop-test").seeds
#: Recording robot: the scripted policy's ``carry_share`` (share of the bare object's weight
#: the wrist must carry before it pulls; uniform). The policy's own is 0.85; at 0.4 it pulls
#: while the giver still carries most of the load (the giver's release starts at the robot's
#: touch and lets go at about 61 % transferred), at 1.0 only a ringless object's whole weight.
CARRY_SHARE = (0.4, 1.0)
#: Recording robot: delay from the policy's pull to the retract command (s, uniform); beyond
#: :data:`~handover_gym.detectors.receive_labels.RELEASED_HORIZON` the hold after the release
#: is seen (and ignored by the labels) before the retraction.
PULL_DELAY_S = (0.0, 0.3)
#: Grip levels of the action's second part: a recorded action is ``arm * ACTION_LEVELS +
#: level`` (one int8 per step, what ``LoopEpisode.actions`` holds).
ACTION_LEVELS = len(GRIP_LADDER_N)
_RETRACT_PHASE = RECEIVE_OBS.phase.start + RECEIVE_PHASES.index("retract")


class ReceiveRecordingRobot:
    """The scripted Receive policy with drawn arguments, delays and a stop (module docstring).

    Parameters
    ----------
    rng : numpy.random.Generator
        The episode's robot generator; every draw is made at construction.

    Attributes
    ----------
    draws : dict
        JSON-ready: ``carry_share``, ``pull_delay_s``, ``stop_reaction_s``.
    """

    def __init__(self, rng: np.random.Generator) -> None:
        self.draws: dict[str, Any] = {
            "carry_share": float(rng.uniform(*CARRY_SHARE)),
            "pull_delay_s": float(rng.uniform(*PULL_DELAY_S)),
            "stop_reaction_s": float(rng.uniform(*STOP_REACTION_S)),
        }
        self.policy = ScriptedReceivePolicy(carry_share=self.draws["carry_share"])
        self._pull_at = math.inf
        self._stop_at = math.inf

    def act(self, obs: NDArray[np.float32], info: Mapping[str, Any]) -> NDArray[np.int64]:
        """The action ``[arm, grip level]`` for the next period, given the last observation
        and ``info`` (its ``time`` is now)."""
        action, _ = self.policy.predict(obs)
        arm, level = int(action[0]), int(action[1])
        now, truth = float(info["time"]), info["truth"]
        retracting = obs[_RETRACT_PHASE] > 0.5
        if arm == ReceiveArm.RETRACT and level > 0 and not retracting:  # a pull, not a give-back
            if math.isinf(self._pull_at):
                self._pull_at = now + self.draws["pull_delay_s"]
            if now < self._pull_at - 1e-9:
                arm = int(ReceiveArm.APPROACH)
        if truth["collision_times"] and math.isinf(self._stop_at):
            self._stop_at = min(truth["collision_times"]) + self.draws["stop_reaction_s"]
        if arm != ReceiveArm.RETRACT and now >= self._stop_at - 1e-9:
            arm = int(ReceiveArm.STOP)
        return np.array([arm, level], dtype=np.int64)


class _Played(NamedTuple):
    """One episode's samples and per-period records, as the env gave them."""

    stream: NDArray[np.float32]  # (n, 6)
    t0: float  # s, time of stream[0]
    actions: NDArray[np.int8]  # arm * ACTION_LEVELS + level
    shares: NDArray[np.float32]  # the robot's share of the weight, each period's end
    info: dict[str, Any]  # the last step's


def _play(env: gym.Env[Any, Any], robot: ReceiveRecordingRobot, obs: Any, info: Any) -> _Played:
    """Step ``env`` with ``robot`` from the reset's observation and ``info`` to the end."""
    steps = play_steps(env, robot.act, obs, info)
    return _Played(
        steps.stream,
        steps.t0,
        np.asarray([int(a[0]) * ACTION_LEVELS + int(a[1]) for a in steps.actions], np.int8),
        np.asarray([float(i["truth"]["robot_share"]) for i in steps.infos], np.float32),
        steps.infos[-1],
    )


def record_receive_episode(
    env: gym.Env[Any, Any], seed: int, part: str, randomise: bool = True
) -> LoopEpisode:
    """One episode of ``env`` (a Receive-v0 without detector, ``gym.make(RECEIVE_ENV_ID,
    detector=None)``) played by the recording robot from scenario seed ``seed`` (whence the
    robot's and, with ``randomise``, the randomisation's generators), stored as ``part``.

    Returns
    -------
    LoopEpisode
        ``events``: ``giver_release_time``, ``retract_time``, ``collision_times`` (the label
        rule's inputs, s), ``first_contact_time`` (the robot's first touch) and ``outcome``;
        ``load_share``: the robot's share of the weight.
    """
    seed = int(seed)
    scenario = draw_receive_scenario(seed, env.unwrapped.distribution)  # type: ignore[attr-defined]
    randomisation: dict[str, Any] = {}
    if randomise:
        base, randomisation = randomise_scenario(
            scenario.base, np.random.default_rng([seed, RANDOMISATION_STREAM])
        )
        scenario = dataclasses.replace(scenario, base=base)
    robot = ReceiveRecordingRobot(np.random.default_rng([seed, ROBOT_STREAM]))
    obs, info = env.reset(seed=seed, options={"scenario": scenario})
    played = _play(env, robot, obs, info)
    info = played.info
    truth = json_safe(info["truth"])
    events = {
        "giver_release_time": float(truth["giver_release_time"]),
        "retract_time": float(truth["retract_time"]),
        "collision_times": [float(c) for c in truth["collision_times"]],
        "first_contact_time": float(truth["robot_touch_time"]),
        "outcome": info["outcome"] or env.unwrapped.outcome_at_time_limit(),  # type: ignore[attr-defined]
    }
    doc = json_safe(scenario.to_dict())
    return labelled_episode(PROTOCOL, seed, part, doc, played, robot.draws, randomisation, events)


def _constants() -> dict[str, Any]:
    return {
        "released_horizon_s": RELEASED_HORIZON,
        **stream_constants(),
        "carry_share": list(CARRY_SHARE),
        "pull_delay_s": list(PULL_DELAY_S),
        "action_levels": ACTION_LEVELS,
        **{k: v for k, v in draw_constants().items() if not k.startswith(("release", "retract"))},
        "train_seeds": [TRAIN_SEEDS.start, TRAIN_SEEDS.stop],
        "test_seeds": [TEST_SEEDS.start, TEST_SEEDS.stop],
    }


#: Receive-v0's loop recordings (protocol ``receive-loop``).
RECEIVE_LOOP = LoopRecorder(
    PROTOCOL,
    RECEIVE_ENV_ID,
    RECEIVE_CLASSES,
    (TRAIN_SEEDS, TEST_SEEDS),
    record_receive_episode,
    _constants,
)
#: Record a Receive-v0 loop dataset (:meth:`~handover_gym.evaluation.detector_loop.
#: LoopRecorder.record`; ``env_kwargs`` may narrow the givers).
record_receive_dataset = RECEIVE_LOOP.record
