"""Policies for Receive-v0 (the robot takes the object): scripted, truth oracle, sensor-limited
oracle, all with SB3's ``predict`` signature and a ``reset()``.

Every policy approaches with the gripper open and closes it once the believed grasp point is
within :data:`CLOSE_DISTANCE` of the pinch point (the object between the pads); what differs
is when it pulls (retracts) and when it lets a giver take the object back:

- :class:`ScriptedReceivePolicy`: retracts once the wrist carries ``carry_share`` of the bare
  object's weight (:data:`~handover_gym.envs.spaces.BIDULE_MASS`: the robot does not know the
  rings) and that load has stopped rising (:data:`PLATEAU_RISE`); opens and backs off (lets
  the giver take the object back) if the wrist feels the giver pull the object away (more
  than :data:`GIVE_BACK_PULL`) before that; stops for good if the open gripper hits
  something (:data:`COLLISION_FORCE`);
- :class:`ReceiveOraclePolicy` (reads ``info["truth"]``): retracts the period after the
  giver's grip is below 2 N, opens once a non-releasing giver withdraws, stops on an
  obstacle hit;
- :class:`SensorReceiveOraclePolicy` (reads the object's true weight only): the scripted rule
  at the KTH giver's release share of the true weight, without the plateau.

>>> p = ScriptedReceivePolicy()
>>> obs = np.zeros(RECEIVE_OBS_SIZE, dtype=np.float32)
>>> obs[RECEIVE_OBS.object_rel] = (0.1, 0.0, 0.0)
>>> p.predict(obs)[0].tolist()
[0, 0]
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from handover_gym.envs.calibration import KTH_GIVER_RELEASE_SHARE
from handover_gym.envs.receive_spaces import (
    RECEIVE_OBS,
    RECEIVE_OBS_SIZE,
    RECEIVE_PHASES,
    ReceiveArm,
)
from handover_gym.envs.spaces import BIDULE_MASS, GRAVITY, GRIP_LADDER_N

#: Stop for good when the open gripper's wrist feels more than this (N, the compensated force
#: norm, period mean): nothing but an obstacle pushes on an empty, open gripper that hard (our
#: stated threshold; the object brushing an open finger gives a few newtons).
COLLISION_FORCE = 15.0
#: Close once the believed grasp point is this close to the pinch point (m).
CLOSE_DISTANCE = 0.008
#: The grip level every Receive policy closes with (35 N per pad: what every HandOver version
#: holds the object with).
CLOSE_LEVEL = GRIP_LADDER_N.index(35.0)
#: The scripted policy pulls only once the carried load has stopped rising: it rose less than
#: this over the last control period (N; during the giver's release it rises by 0.3-0.5 N a
#: period, and the period mean's noise is a few hundredths of a newton).
PLATEAU_RISE = 0.1
#: The scripted policy lets the giver take the object back when the wrist feels a pull
#: towards the giver above this (N; about the KTH taker's pull, ``PULL_FORCE_N``'s median).
GIVE_BACK_PULL = 5.0


class _ReceiveBase:
    """The shared approach-and-close rule; subclasses say when to pull and when to give back."""

    commands_grip: ClassVar[bool] = True

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._closed = False
        self._given_back = False
        self._retract = False
        self._collided = False

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation, dtype=np.float64)
        if obs.shape != (RECEIVE_OBS_SIZE,):
            raise ValueError(f"observation must have shape ({RECEIVE_OBS_SIZE},), got {obs.shape}")
        if float(obs[RECEIVE_OBS.time][0]) == 0.0:
            self.reset()
        if not (self._closed or self._retract) and self._hit(obs):
            self._collided = True
        if self._collided:  # stop and stay stopped, the gripper as it is
            level = CLOSE_LEVEL if self._closed else 0
            return np.array([int(ReceiveArm.STOP), level], dtype=np.int64), state
        rel = obs[RECEIVE_OBS.object_rel]
        if not (self._closed or self._given_back) and math.sqrt(float(rel @ rel)) < CLOSE_DISTANCE:
            self._closed = True
        carried = float(obs[RECEIVE_OBS.held_load][0] - obs[RECEIVE_OBS.payload_weight][0])
        if self._closed and not self._retract:
            if self._give_back(obs):
                self._closed, self._given_back = False, True
            elif self._pull(carried):
                self._retract = True
        retracting = obs[RECEIVE_OBS.phase.start + RECEIVE_PHASES.index("retract")] > 0.5
        arm = ReceiveArm.RETRACT if (self._retract or retracting) else ReceiveArm.APPROACH
        if self._given_back:  # open and back off: the giver takes the object back
            arm = ReceiveArm.RETRACT
        level = CLOSE_LEVEL if self._closed else 0
        return np.array([int(arm), level], dtype=np.int64), state

    def _pull(self, carried: float) -> bool:  # pragma: no cover - abstract
        raise NotImplementedError

    def _hit(self, obs: np.ndarray) -> bool:
        """Whether the arm hit an obstacle (the wrist's force on the open gripper)."""
        force = obs[RECEIVE_OBS.wrench_mean][:3]
        return math.sqrt(float(force @ force)) > COLLISION_FORCE

    def _give_back(self, obs: np.ndarray) -> bool:
        """The wrist feels the giver pull the object towards itself (+x, the sensor's
        compensated force along the gripper's approach axis)."""
        return False


class ScriptedReceivePolicy(_ReceiveBase):
    """Pull once the wrist carries ``carry_share`` of the bare object's weight; give the object
    back when the giver pulls it away first."""

    def __init__(self, carry_share: float = 0.8) -> None:
        if not 0.0 < carry_share <= 2.0:
            raise ValueError(f"carry_share must be in (0, 2], got {carry_share!r}")
        self.carry_share = float(carry_share)
        super().__init__()

    def reset(self) -> None:
        super().reset()
        self._last_carried = math.inf

    def params(self) -> dict[str, Any]:
        return {"carry_share": self.carry_share}

    def _pull(self, carried: float) -> bool:
        rising = carried - self._last_carried >= PLATEAU_RISE
        self._last_carried = carried
        return carried >= self.carry_share * BIDULE_MASS * GRAVITY and not rising

    def _give_back(self, obs: np.ndarray) -> bool:
        force = obs[RECEIVE_OBS.wrench_mean][:3]
        return math.sqrt(float(force @ force)) > GIVE_BACK_PULL + abs(
            float(obs[RECEIVE_OBS.held_load][0] - obs[RECEIVE_OBS.payload_weight][0])
        )


class ReceiveOraclePolicy(_ReceiveBase):
    """Pull the period after the giver lets go; give back once a keeping giver withdraws
    (reads ``info["truth"]`` through :meth:`observe_info`, which the runner calls)."""

    wants_info: ClassVar[bool] = True

    def reset(self) -> None:
        super().reset()
        self._released = False
        self._withdrawing = False
        self._truth_hit = False

    def params(self) -> dict[str, Any]:
        return {}

    def observe_info(self, info: Mapping[str, Any]) -> None:
        truth = info["truth"]
        self._released = math.isfinite(float(truth["giver_release_time"]))
        keeping = truth["giver"] in ("never_releases", "withdraws")
        self._withdrawing = keeping and truth["giver_phase"] in ("withdraw", "done")
        self._truth_hit = bool(truth["collision_objects"])

    def _pull(self, carried: float) -> bool:
        return self._released

    def _hit(self, obs: np.ndarray) -> bool:
        return self._truth_hit

    def _give_back(self, obs: np.ndarray) -> bool:
        return self._withdrawing


class SensorReceiveOraclePolicy(ScriptedReceivePolicy):
    """The scripted rule at the KTH giver's release share of the object's true weight (the one
    fact it reads from ``info["truth"]``)."""

    wants_info: ClassVar[bool] = True

    def __init__(self, carry_share: float = KTH_GIVER_RELEASE_SHARE) -> None:
        super().__init__(carry_share)
        self._weight = BIDULE_MASS * GRAVITY

    def observe_info(self, info: Mapping[str, Any]) -> None:
        self._weight = float(info["truth"]["object_weight"])

    def _pull(self, carried: float) -> bool:
        return carried >= self.carry_share * self._weight


def load_learned(path: str | None = None, deterministic: bool = True) -> Any:
    """``receive-learned``: the bundled Receive-v0 PPO, or the one at ``path``
    (:func:`~handover_gym.policies.learned.load_receive_policy`; nothing is unpickled)."""
    from handover_gym.policies.learned import load_receive_policy

    return load_receive_policy(path, deterministic=deterministic)


#: The Receive policies by name (``handover-gym benchmark --suite standard-receive-v0``), each
#: a class or a loader called with the policy's keyword arguments.
RECEIVE_POLICIES: dict[str, Any] = {
    "receive-scripted": ScriptedReceivePolicy,
    "receive-learned": load_learned,
    "receive-oracle": ReceiveOraclePolicy,
    "receive-sensor-oracle": SensorReceiveOraclePolicy,
}

__all__ = [
    "CLOSE_DISTANCE",
    "RECEIVE_POLICIES",
    "ReceiveOraclePolicy",
    "ScriptedReceivePolicy",
    "SensorReceiveOraclePolicy",
]
