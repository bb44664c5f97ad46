"""Policies for Receive-v0 (the robot takes the object): scripted, truth oracle, sensor-limited
oracle, all with SB3's ``predict`` signature and a ``reset()``.

Every policy approaches with the gripper open and closes it once the believed grasp point is
within :data:`CLOSE_DISTANCE` of the pinch point (the object between the pads): first at the
gentle :data:`SOFT_LEVEL`, so the pad that touches first does not shove the object sideways
against the giver's grip, then, once the finger opening has stopped closing (both pads on the
object), at :data:`CLOSE_LEVEL`. What differs is when it stops, when it pulls (retracts) and
when it lets a giver take the object back:

- :class:`ScriptedReceivePolicy`: stops for good if the open gripper hits something
  (:func:`open_gripper_hit`, on the wrist and the detector only); retracts once the wrist
  carries ``carry_share`` of the bare object's weight (:data:`~handover_gym.envs.spaces.
  BIDULE_MASS`: the robot does not know the rings) and that load has stayed within
  :data:`PLATEAU_BAND` for :data:`PLATEAU_PERIODS` periods (the giver has let go: its share
  came over and nothing moves any more); opens and backs off (lets the giver take the object
  back) if the wrist feels the giver pull the object away (more than :data:`GIVE_BACK_PULL`)
  before that;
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
from collections import deque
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
from handover_gym.envs.spaces import BIDULE_MASS, DETECTOR_CLASSES, GRAVITY, GRIP_LADDER_N

#: Near the object (the believed grasp point within :data:`FAR_DISTANCE`) a hit is a wrist
#: force above this (N, the compensated force norm, period mean): the object brushing an open
#: finger gives up to about 22 N there (80 obstacle-free training episodes, seeds
#: 30210000-30210079, ``receive-training``), so near the object only a hard hit is told apart.
COLLISION_FORCE = 15.0
#: Farther than this from the believed grasp point (m) nothing but an obstacle touches the open
#: gripper: in the 80 obstacle-free training episodes every wrist force above 1.5 N on the open,
#: approaching gripper came within 13 mm of it (the pose error's norm reaches 21 mm: 12 mm per
#: axis, ``POSE_ERROR_CLIP``); 40 mm is three times that.
FAR_DISTANCE = 0.04
#: Far from the object a hit is a wrist force above this (N, period mean's norm): the same
#: episodes' open, approaching gripper reads at most 1.29 N there (5,687 periods: the sensor's
#: noise, drift and the arm's uncompensated dynamics); a free-standing bottle the gripper tips
#: over pushes back 2-6 N for one or two periods, then falls away.
FAR_COLLISION_FORCE = 2.5
#: ... or a change of the period-mean force faster than this (N/s; the same periods: at most
#: 0.41 N from one 20 ms period to the next, 21 N/s; a light bottle hit 1.1-6 N, 55-300 N/s).
FAR_FORCE_RATE = 50.0
#: ... or a torque above this (N·m, period mean's norm; the same periods: at most 0.06 N·m; a
#: hit lands on a finger, 0.1-0.2 m from the sensor: 0.3-1.8 N·m in the light hits).
FAR_COLLISION_TORQUE = 0.2
#: ... or the detector's *collision* probability at least this, when the env has a detector
#: (``ReceiveEnv(detector=...)``; the grip policies' default threshold, ``policies/grip.py``).
DETECTOR_COLLISION = 0.8
#: Close once the believed grasp point is this close to the pinch point (m).
CLOSE_DISTANCE = 0.008
#: The grip level every Receive policy holds the object with (35 N per pad: what every
#: HandOver version holds the object with).
CLOSE_LEVEL = GRIP_LADDER_N.index(35.0)
#: The level it closes with until both pads are on the object (1.9 N per pad, the 2F-85's
#: smallest): at 35 N the pad that touches first shoves the held object sideways against the
#: giver's grip (a 2-5 N tug of war on the pose error, the largest in an exchange).
SOFT_LEVEL = 2
#: Both pads are on the object once the finger opening shrinks by less than this in a period
#: (m; the soft close moves the fingers about 1 mm per 20 ms period).
CLOSED_STILL = 0.0005
#: ... and at most this many periods (20 ms each, 0.5 s) at the soft level, should the fingers
#: not seem to stop (the soft close crosses the 94 mm opening in about 0.7 s; from the object's
#: first touch to both pads on it takes a few periods).
SOFT_PERIODS = 25
#: The scripted policy pulls only once the carried load has stayed within this band (N, its
#: largest minus its smallest value) over the last :data:`PLATEAU_PERIODS` periods: while the
#: giver releases, the load rises 0.2-0.5 N a period (an occasional period rises less than
#: 0.1 N, so a one-period test pulls mid-transfer: the largest tug of the first rule); once the
#: giver has let go and its fingers are off, it is flat to a few hundredths of a newton.
PLATEAU_BAND = 0.15
#: The periods (20 ms each) the load must stay within :data:`PLATEAU_BAND`.
PLATEAU_PERIODS = 2
#: The scripted policy lets the giver take the object back when the wrist feels a pull
#: towards the giver above this (N; about the KTH taker's pull, ``PULL_FORCE_N``'s median).
GIVE_BACK_PULL = 5.0

_COLLISION = DETECTOR_CLASSES.index("collision")
_APPROACH = RECEIVE_OBS.phase.start + RECEIVE_PHASES.index("approach")
_RETRACT = RECEIVE_OBS.phase.start + RECEIVE_PHASES.index("retract")


def open_gripper_hit(obs: np.ndarray, force_rate: float) -> bool:
    """Whether the open gripper's wrist says it hit something (an obstacle), from what the
    robot measures: the compensated wrist force and torque (period means), ``force_rate`` the
    change of that force since the previous period (N/s), the believed grasp point's distance
    and the detector's collision probability (zero without a detector).

    Near the object only a force above :data:`COLLISION_FORCE`; farther than
    :data:`FAR_DISTANCE`, a force above :data:`FAR_COLLISION_FORCE`, a rate above
    :data:`FAR_FORCE_RATE`, a torque above :data:`FAR_COLLISION_TORQUE` or a detector's
    collision probability of :data:`DETECTOR_COLLISION`.

    >>> obs = np.zeros(RECEIVE_OBS_SIZE)
    >>> obs[RECEIVE_OBS.object_rel] = (0.2, 0.0, 0.0)
    >>> obs[RECEIVE_OBS.wrench_mean] = (0.0, 3.0, 0.0, 0.0, 0.0, 0.0)
    >>> open_gripper_hit(obs, 0.0)
    True
    >>> obs[RECEIVE_OBS.object_rel] = (0.01, 0.0, 0.0)
    >>> open_gripper_hit(obs, 150.0)
    False
    """
    wrench = obs[RECEIVE_OBS.wrench_mean]
    force = math.sqrt(float(wrench[:3] @ wrench[:3]))
    if force > COLLISION_FORCE:
        return True
    rel = obs[RECEIVE_OBS.object_rel]
    if math.sqrt(float(rel @ rel)) <= FAR_DISTANCE:
        return False
    torque = math.sqrt(float(wrench[3:] @ wrench[3:]))
    return (
        force > FAR_COLLISION_FORCE
        or force_rate > FAR_FORCE_RATE
        or torque > FAR_COLLISION_TORQUE
        or float(obs[RECEIVE_OBS.detector.start + _COLLISION]) >= DETECTOR_COLLISION
    )


class _ReceiveBase:
    """The shared approach-and-close rule; subclasses say when to pull and when to give back."""

    commands_grip: ClassVar[bool] = True

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._closed = False
        self._firm = False
        self._given_back = False
        self._retract = False
        self._collided = False
        self._last_force: np.ndarray | None = None
        self._last_time = 0.0
        self._last_opening = math.inf
        self._moved = False
        self._soft_periods = 0
        self._ramp = SOFT_LEVEL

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
        approaching_open = obs[_APPROACH] > 0.5 and float(obs[RECEIVE_OBS.grip_command][0]) == 0.0
        if not (self._closed or self._retract) and approaching_open and self._hit(obs):
            self._collided = True
        self._remember(obs)
        if self._collided:  # stop and stay stopped, the gripper as it is
            return np.array([int(ReceiveArm.STOP), self._level(obs)], dtype=np.int64), state
        rel = obs[RECEIVE_OBS.object_rel]
        if not (self._closed or self._given_back) and math.sqrt(float(rel @ rel)) < CLOSE_DISTANCE:
            self._closed = True
        carried = float(obs[RECEIVE_OBS.held_load][0] - obs[RECEIVE_OBS.payload_weight][0])
        if self._closed and not self._retract:
            if self._give_back(obs):
                self._closed, self._given_back = False, True
            elif self._pull(carried):
                self._retract = True
        retracting = obs[_RETRACT] > 0.5
        arm = ReceiveArm.RETRACT if (self._retract or retracting) else ReceiveArm.APPROACH
        if self._given_back:  # open and back off: the giver takes the object back
            arm = ReceiveArm.RETRACT
        return np.array([int(arm), self._level(obs)], dtype=np.int64), state

    def _level(self, obs: np.ndarray) -> int:
        """The grip level: open; :data:`SOFT_LEVEL` until the fingers stop closing (both pads
        on the object, the soft command already applied); then :data:`CLOSE_LEVEL`."""
        if not self._closed:
            self._firm, self._moved, self._soft_periods = False, False, 0
            self._ramp = SOFT_LEVEL
            return 0
        if not self._firm:
            opening = float(obs[RECEIVE_OBS.gripper_opening][0])
            if float(obs[RECEIVE_OBS.grip_command][0]) > 0.0:  # the soft command is applied
                closing = self._last_opening - opening >= CLOSED_STILL
                self._moved = self._moved or closing
                self._soft_periods += 1
                self._firm = (self._moved and not closing) or self._soft_periods >= SOFT_PERIODS
            self._last_opening = opening
        if not self._firm:
            return SOFT_LEVEL
        self._ramp = min(self._ramp + 1, CLOSE_LEVEL)  # one level a period up to the hold
        return self._ramp

    def _remember(self, obs: np.ndarray) -> None:
        self._last_force = np.array(obs[RECEIVE_OBS.wrench_mean][:3])
        self._last_time = float(obs[RECEIVE_OBS.time][0])

    def _force_rate(self, obs: np.ndarray) -> float:
        """The period-mean force's change since the previous observation (N/s; 0 on the
        first period, whose predecessor is the reset's static window)."""
        now = float(obs[RECEIVE_OBS.time][0])
        if self._last_force is None or self._last_time <= 0.0 or now <= self._last_time:
            return 0.0
        change = obs[RECEIVE_OBS.wrench_mean][:3] - self._last_force
        return math.sqrt(float(change @ change)) / (now - self._last_time)

    def _pull(self, carried: float) -> bool:  # pragma: no cover - abstract
        raise NotImplementedError

    def _hit(self, obs: np.ndarray) -> bool:
        """Whether the open, approaching arm hit an obstacle (:func:`open_gripper_hit`)."""
        return open_gripper_hit(obs, self._force_rate(obs))

    def _give_back(self, obs: np.ndarray) -> bool:
        """The wrist feels the giver pull the object towards itself (-z, the sensor's
        compensated force along the gripper's approach axis)."""
        return False


class ScriptedReceivePolicy(_ReceiveBase):
    """Pull once the wrist carries ``carry_share`` of the bare object's weight and that load
    has stopped changing (the giver let go); give the object back when the giver pulls it
    away first."""

    def __init__(self, carry_share: float = 0.85) -> None:
        if not 0.0 < carry_share <= 2.0:
            raise ValueError(f"carry_share must be in (0, 2], got {carry_share!r}")
        self.carry_share = float(carry_share)
        super().__init__()

    def reset(self) -> None:
        super().reset()
        self._loads: deque[float] = deque(maxlen=PLATEAU_PERIODS + 1)

    def params(self) -> dict[str, Any]:
        return {"carry_share": self.carry_share}

    def _pull(self, carried: float) -> bool:
        self._loads.append(carried)
        flat = (
            len(self._loads) == self._loads.maxlen
            and max(self._loads) - min(self._loads) < PLATEAU_BAND
        )
        return carried >= self.carry_share * BIDULE_MASS * GRAVITY and flat

    def _give_back(self, obs: np.ndarray) -> bool:
        return -float(obs[RECEIVE_OBS.wrench_mean][2]) > GIVE_BACK_PULL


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


def load_detector_policy(**kwargs: Any) -> Any:
    """``receive-detector``: the scripted policy whose pull the Receive detector's p(released)
    triggers, in an env with ``receive-wpt-rvm``
    (:mod:`~handover_gym.policies.receive_detector`)."""
    from handover_gym.policies.receive_detector import DetectorReceivePolicy

    return DetectorReceivePolicy(**kwargs)


#: The Receive policies by name (``handover-gym benchmark --suite standard-receive-v0``), each
#: a class or a loader called with the policy's keyword arguments.
RECEIVE_POLICIES: dict[str, Any] = {
    "receive-scripted": ScriptedReceivePolicy,
    "receive-learned": load_learned,
    "receive-oracle": ReceiveOraclePolicy,
    "receive-sensor-oracle": SensorReceiveOraclePolicy,
    "receive-detector": load_detector_policy,
}

__all__ = [
    "CLOSE_DISTANCE",
    "RECEIVE_POLICIES",
    "ReceiveOraclePolicy",
    "ScriptedReceivePolicy",
    "SensorReceiveOraclePolicy",
    "open_gripper_hit",
]
