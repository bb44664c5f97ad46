"""Policies for a version whose action commands the grip (HandOver-v2): a scripted graded
release, and the binary policies' actions on such a version.

The graded release follows what human givers do (``docs/calibration.md``): the grip force
tracks the load the robot still carries plus a safety margin (Chan et al. 2012, 2013), it
starts falling at the taker's contact, the hand lets go once the taker carries the object,
and it tightens again when the object slips (Parastegari et al. 2018). Everything it reads is
in the observation: the wrist's held load, the payload it believes it carries, its own grip.

>>> binary_as_grip(np.array([0, 1, 2, 3]), np.array([False, False, False, True]))
array([[0, 9],
       [0, 0],
       [2, 9],
       [3, 0]])
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from handover_gym.envs.spaces import (
    GRAVITY,
    GRIP_LADDER_N,
    GRIPPER_MASS,
    HOLD_LEVEL,
    OBS,
    OBS_GRIP_MEASURED,
    PHASES,
    Action,
    ArmCommand,
)

#: Periods the arm presents the object (phase ``hold``) before the wrist's reading counts.
HOLD_SETTLE = 5
#: The grip ladder as an array (N per pad by level).
LADDER = np.asarray(GRIP_LADDER_N)
#: The arm command of each binary action (a release keeps the arm tracking; the env brakes).
_ARM_OF = np.array([ArmCommand.CONTINUE, ArmCommand.CONTINUE, ArmCommand.STOP, ArmCommand.RETRACT])


def binary_as_grip(actions: np.ndarray, released: np.ndarray) -> np.ndarray:
    """Binary actions (:class:`~handover_gym.envs.spaces.Action`, one per batch entry) as a
    grip-commanding version's ``[arm, grip level]``: hold at :data:`HOLD_LEVEL` until the
    release, level 0 from it on (``released``: the entry's release came earlier)."""
    actions = np.asarray(actions, dtype=np.int64)
    let_go = np.asarray(released, dtype=bool) | (actions == Action.RELEASE)
    level = np.where(let_go, 0, HOLD_LEVEL)
    return np.stack([_ARM_OF[actions], level], axis=-1).astype(np.int64)


def level_for(force: float) -> int:
    """The smallest grip level whose force is at least ``force`` (N), at least level 1.

    >>> level_for(0.0), level_for(5.0), level_for(500.0)
    (1, 3, 11)
    """
    return min(max(int(np.searchsorted(LADDER, force)), 1), len(LADDER) - 1)


class GradedReleasePolicy:
    """Lower the grip as the partner takes the load; let go once it carries it; tighten on a
    slip.

    Each period, from the wrist: the load the robot still holds ``held`` (the held-load
    reading less the gripper's weight) and the object's weight (the believed payload less
    the gripper). The grip commanded is ``gain * held + margin`` (N per pad, the next ladder
    level up, never above the hold level), once the arm presents the object at rest and the
    partner has carried ``start_share`` of the weight for ``streak`` periods; the robot lets
    go (level 0) once the partner has carried ``release_share`` for ``streak`` periods in a
    row. A slip (the load the robot holds rising by more than
    ``slip_load`` N above its lowest since the grip was lowered: the partner's grasp gave
    way) tightens to the hold level for the rest of the episode.

    Parameters
    ----------
    gain : float
        Grip per newton of held load (N/N); friction 1.0 on two pads needs 0.5.
    margin : float
        Safety margin (N per pad).
    start_share, release_share : float
        Partner shares that start the graded grip and that let go.
    streak : int
        Periods in a row the release share must hold.
    slip_load : float
        Rise of the held load that counts as a slip (N). 3 N: on 10 firm and 10 weak
        obstacle-free grasps of ``standard-v2``, 1.5 N took the partner's own pull for slips
        (6 of 10 firm grasps handed over), 3 N handed over 10 and kept 9 weak grasps.
    detector : str or None
        The env's detector (default the bundled ``"wpt-rvm"``): a *collision* probability
        of at least ``collision_threshold`` before the partner takes any load stops the arm
        (latched), as the detector-trigger policy does; None never stops.
    collision_threshold : float
        That probability.
    """

    name: ClassVar[str] = "graded-release"
    needs_detector: ClassVar[bool] = False
    #: Its actions are ``[arm, grip level]``: it plays versions whose action commands the grip.
    commands_grip: ClassVar[bool] = True

    def __init__(
        self,
        gain: float = 0.75,
        margin: float = 2.0,
        start_share: float = 0.1,
        release_share: float = 0.8,
        streak: int = 2,
        slip_load: float = 3.0,
        detector: str | None = "wpt-rvm",
        collision_threshold: float = 0.8,
    ) -> None:
        for key, value, low, high in (
            ("gain", gain, 0.0, 10.0),
            ("margin", margin, 0.0, 100.0),
            ("start_share", start_share, 0.0, 1.0),
            ("release_share", release_share, 0.0, 1.5),
            ("slip_load", slip_load, 0.0, 100.0),
            ("collision_threshold", collision_threshold, 0.0, 1.0),
        ):
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{key} must be a number, got {value!r}")
            if not low <= float(value) <= high:
                raise ValueError(f"{key} must be in [{low}, {high}], got {value!r}")
        if isinstance(streak, bool) or not isinstance(streak, int) or not 1 <= streak <= 50:
            raise ValueError(f"streak must be an int in [1, 50], got {streak!r}")
        self.gain, self.margin = float(gain), float(margin)
        self.start_share, self.release_share = float(start_share), float(release_share)
        self.streak, self.slip_load = streak, float(slip_load)
        if detector is not None and not isinstance(detector, str):
            raise ValueError(f"detector must be a model name or None, got {detector!r}")
        self.detector, self.collision_threshold = detector, float(collision_threshold)
        self._memory: dict[int, dict[str, Any]] = {}

    def reset(self) -> None:
        """Forget the current episode(s)."""
        self._memory.clear()

    def env_kwargs(self) -> dict[str, Any]:
        """The detector it reads collisions from."""
        return {"detector": self.detector}

    def params(self) -> dict[str, Any]:
        """The constructor arguments, for result-file headers."""
        return {
            "gain": self.gain,
            "margin": self.margin,
            "start_share": self.start_share,
            "release_share": self.release_share,
            "streak": self.streak,
            "slip_load": self.slip_load,
            "detector": self.detector,
            "collision_threshold": self.collision_threshold,
        }

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        """``[arm, grip level]`` for one observation ``(31,)`` or a batch ``(n, 31)``."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        if batch.ndim != 2 or batch.shape[1] <= OBS_GRIP_MEASURED:
            raise ValueError(
                f"graded-release: expected observations of a grip-commanding version, shape "
                f"({OBS_GRIP_MEASURED + 1},) or (n, {OBS_GRIP_MEASURED + 1}), got {obs.shape}"
            )
        starts = np.zeros(len(batch), bool) if episode_start is None else np.asarray(episode_start)
        out = np.empty((len(batch), 2), dtype=np.int64)
        for i, row in enumerate(batch):
            if bool(np.broadcast_to(starts, (len(batch),))[i]):
                self._memory.pop(i, None)
            out[i] = self._step(row, self._memory.setdefault(i, {}))
        return (out[0] if single else out), state

    def _step(self, obs: np.ndarray, memory: dict[str, Any]) -> tuple[int, int]:
        if memory.get("released"):
            return ArmCommand.CONTINUE, 0
        gripper = GRIPPER_MASS * GRAVITY
        weight = max(float(obs[OBS.payload_weight][0]) - gripper, 1e-6)
        held = max(float(obs[OBS.held_load][0]) - gripper, 0.0)
        share = 1.0 - held / weight
        p_collision = float(obs[OBS.detector.start])
        if self.detector is not None and share < self.start_share:
            if memory.get("stopped") or p_collision >= self.collision_threshold:
                memory["stopped"] = True
                return ArmCommand.STOP, HOLD_LEVEL
        if memory.get("slipped"):
            return ArmCommand.CONTINUE, HOLD_LEVEL
        # the partner is taking the load once the share stays above start_share for `streak`
        # periods (a moving arm's inertia swings the reading for a period or two)
        # the reading counts only once the arm presents the object at rest (phase "hold" for
        # HOLD_SETTLE periods): a tracking arm's accelerations swing it by several newtons
        presenting = obs[OBS.phase.start + PHASES.index("hold")] > 0.5
        memory["presenting"] = memory.get("presenting", 0) + 1 if presenting else 0
        rising = share >= self.start_share and memory["presenting"] >= HOLD_SETTLE
        memory["taking"] = memory.get("taking", 0) + 1 if rising else 0
        if not memory.get("grading") and memory["taking"] < self.streak:
            return ArmCommand.CONTINUE, HOLD_LEVEL
        memory["grading"] = True
        lowest = memory.get("lowest_held", held)
        if held > lowest + self.slip_load:  # the partner's grasp gave way
            memory["slipped"] = True
            return ArmCommand.CONTINUE, HOLD_LEVEL
        memory["lowest_held"] = min(lowest, held)
        memory["streak"] = memory.get("streak", 0) + 1 if share >= self.release_share else 0
        if memory["streak"] >= self.streak:
            memory["released"] = True
            return ArmCommand.CONTINUE, 0
        return ArmCommand.CONTINUE, min(level_for(self.gain * held + self.margin), HOLD_LEVEL)


__all__ = ["LADDER", "GradedReleasePolicy", "binary_as_grip", "level_for"]
