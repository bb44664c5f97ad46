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

from collections.abc import Callable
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
#: Periods a graded release stays in a stage before it lets go or opens: a transfer takes
#: tenths of a second (KTH: 10 to 90 % in 0.42 s), a swing of the reading a period or two.
MIN_DWELL = 3
#: The fingers closed this much (m) past where they held the object: it left the pads.
CLOSED_ON_NOTHING = 0.004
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
    (1, 4, 11)
    """
    return min(max(int(np.searchsorted(LADDER, force)), 1), len(LADDER) - 1)


#: Graded-release's law, by default (:class:`GradedReleasePolicy`): grip per newton of held
#: load (friction 1.0 on two pads needs 0.5), its safety margin (N per pad), the pads'
#: friction it assumes, and the share of what the let-go grip holds it takes that grip at.
GRADED_GAIN, GRADED_MARGIN, GRADED_FRICTION, GRADED_LIGHT_RATIO = 0.75, 1.0, 1.0, 0.8
#: Its stall rule, by default: periods at the let-go grip, the rise of the share that is no
#: stall over them, the share it lets go again past, and the share that opens.
GRADED_STALL_PERIODS, GRADED_STALL_RISE, GRADED_RELIGHT, GRADED_OPEN = 5, 0.05, 0.75, 0.85


def follow_load(held: float, gain: float = GRADED_GAIN, margin: float = GRADED_MARGIN) -> int:
    """The level of a grip that follows the held load (N) with a margin: ``gain * held +
    margin`` N per pad, the next ladder level up, never above the hold level (a human
    giver's grip tracks the load force with a safety margin: Chan et al. 2012, 2013).

    >>> follow_load(0.0), follow_load(4.0), follow_load(100.0)
    (1, 3, 9)
    """
    return min(level_for(gain * held + margin), HOLD_LEVEL)


def graded_floor(held: float) -> int:
    """The weakest level graded-release's law takes for a held load (N), by default: the
    let-go grip (level 1) while the load is at most :data:`GRADED_LIGHT_RATIO` of what it
    holds (``2 friction 1.9 N``), else :func:`follow_load`.

    >>> graded_floor(3.0), graded_floor(3.3), graded_floor(6.5)
    (1, 3, 4)
    """
    if held <= GRADED_LIGHT_RATIO * 2.0 * GRADED_FRICTION * LADDER[1]:
        return 1
    return follow_load(held)


#: The laws a grip floor follows (:func:`~handover_gym.policies.learned.gate_grip_floor`):
#: ``"holds"``, the weakest level that holds the load; ``"graded"``, graded-release's law
#: with its margin (:func:`graded_floor`).
FLOOR_LAWS = ("holds", "graded")


def floor_law(grip_floor: Any) -> str:
    """A grip-floor setting as its law: ``False`` none (""), ``True`` ``"holds"``, or a law
    of :data:`FLOOR_LAWS` by name; anything else is a ``ValueError``.

    >>> floor_law(False), floor_law(True), floor_law("graded")
    ('', 'holds', 'graded')
    """
    if isinstance(grip_floor, bool | np.bool_):
        return "holds" if grip_floor else ""
    if grip_floor in FLOOR_LAWS:
        return str(grip_floor)
    raise ValueError(f"grip_floor must be true, false or one of {FLOOR_LAWS}, got {grip_floor!r}")


def wrist_load(obs: np.ndarray) -> tuple[Any, Any, Any]:
    """What the wrist says of the load: the object's weight ``W`` (the believed payload less
    the gripper, at least 1e-6 N), the load the robot still holds (the held-load reading less
    the gripper, at least 0 N) and the partner's share ``1 - held / W``. One observation
    gives numbers, a batch arrays (computed in the observation's dtype).

    >>> obs = np.zeros(OBS_GRIP_MEASURED + 1)
    >>> obs[OBS.payload_weight] = GRIPPER_MASS * GRAVITY + 8.0
    >>> obs[OBS.held_load] = GRIPPER_MASS * GRAVITY + 2.0  # the partner carries 6 N of 8 N
    >>> [round(float(x), 3) for x in wrist_load(obs)]
    [8.0, 2.0, 0.75]
    """
    o = np.asarray(obs)
    gripper = GRIPPER_MASS * GRAVITY
    weight = np.maximum(o[..., OBS.payload_weight][..., 0] - gripper, 1e-6)
    held = np.maximum(o[..., OBS.held_load][..., 0] - gripper, 0.0)
    return weight, held, 1.0 - held / weight


def count_streak(memory: dict[str, Any], key: str, condition: bool) -> int:
    """Periods in a row ``condition`` held (kept in ``memory[key]``).

    >>> m = {}
    >>> [count_streak(m, "k", c) for c in (True, True, False, True)]
    [1, 2, 0, 1]
    """
    memory[key] = memory.get(key, 0) + 1 if condition else 0
    return int(memory[key])


def predict_batch(
    name: str,
    observation: np.ndarray,
    episode_start: np.ndarray | None,
    memory: dict[int, dict[str, Any]],
    step: Callable[[np.ndarray, dict[str, Any]], tuple[int, int]],
) -> np.ndarray:
    """A stateful grip policy's ``predict`` over one observation ``(31,)`` or a batch
    ``(n, 31)``: ``step(row, memory of the entry)`` per entry, an entry's memory forgotten
    where ``episode_start`` says its episode starts; ``[arm, grip level]`` (2,) or (n, 2)."""
    obs = np.asarray(observation, dtype=np.float64)
    single = obs.ndim == 1
    batch = obs[None] if single else obs
    if batch.ndim != 2 or batch.shape[1] <= OBS_GRIP_MEASURED:
        raise ValueError(
            f"{name}: expected observations of a grip-commanding version, shape "
            f"({OBS_GRIP_MEASURED + 1},) or (n, {OBS_GRIP_MEASURED + 1}), got {obs.shape}"
        )
    starts = np.zeros(len(batch), bool) if episode_start is None else np.asarray(episode_start)
    out = np.empty((len(batch), 2), dtype=np.int64)
    for i, row in enumerate(batch):
        if bool(np.broadcast_to(starts, (len(batch),))[i]):
            memory.pop(i, None)
        out[i] = step(row, memory.setdefault(i, {}))
    return out[0] if single else out


class GradedReleasePolicy:
    """Lower the grip as the partner takes the load, let go of it the way the KTH giver did,
    open once the partner carries it; tighten on a slip.

    Each period, from the wrist: the load the robot still holds ``held`` (the held-load
    reading less the gripper's weight), the object's weight ``W`` (the believed payload less
    the gripper) and the partner's share ``1 - held / W``; from the gripper, the grip it
    applies ``F`` (the motor current's reading). Four stages:

    1. **Hold** at the hold level (35 N) until the arm presents the object at rest and the
       share has stayed at ``start_share`` or more for ``streak`` periods. A detector's
       *collision* probability of ``collision_threshold`` or more before then stops the arm
       (latched by the env), as the detector-trigger policy does; a partner may still take
       the object from the stopped arm.
    2. **Graded**: the grip follows the load, ``gain * held + margin`` (N per pad, the next
       ladder level up, never above the hold level), as a human giver's grip tracks the load
       force with a safety margin (Chan et al. 2012, 2013).
    3. **Let go** (level 1, 1.9 N: below the KTH criterion of a released grip, 2 N, still
       touching and holding what the robot carries then) once, for ``light_streak`` periods, the
       share has been at ``light_share`` or more (the KTH giver let go at 61.6 %; the wrist
       reads the share a few points low) and the load at most ``light_ratio`` of what that
       grip holds.
    4. **Open** (level 0) once, for ``streak`` periods, the share has been at ``open_share``
       or the fingers have closed :data:`CLOSED_ON_NOTHING` past where they held the object:
       the partner carries it or took it away.

    A slip tightens to the hold level for the rest of the episode (a regrip, Parastegari et
    al. 2018): in stage 2 the wrist carries at least ``slip_ratio`` of what the grip can hold
    (``2 friction F``: the pads are sliding). In stage 3 the same reading, or a share
    ``fall_share`` below its highest since the let-go, returns to stage 2 (the partner's
    grasp gave way); so does a share that stalls at the let-go grip (``stall_periods``), and
    the let-go is then taken again only past ``relight_share``.

    Parameters
    ----------
    gain : float
        Grip per newton of held load (N/N); friction 1.0 on two pads needs 0.5.
    margin : float
        Safety margin (N per pad).
    start_share, light_share, open_share : float
        Partner shares that start the graded grip, let go and open.
    streak, light_streak : int
        Periods in a row a share must hold to start grading and to open, and to let go (one
        reading: the let-go grip still holds what the robot carries).
    slip_ratio : float
        The share of the grip's holding capacity the wrist's load must reach to count as a
        slip in stage 2.
    fall_share : float
        The fall of the share that counts as a slip in stage 3.
    friction : float
        The pads' friction coefficient the policy assumes (the scene's pads: 1.0).
    light_ratio : float
        The let-go grip is taken only while the wrist's load is at most this share of what
        it can hold (``2 friction 1.9 N``): a heavy object waits for a larger share.
    stall_periods, stall_rise : int, float
        Stage 3 returns to stage 2 once the share has risen less than ``stall_rise`` over
        the last ``stall_periods`` periods, short of ``open_share``: the partner stopped
        taking the load, as a weak grip does at its hold (25-70 % of the weight,
        ``envs/scenario.py`` ``WEAK_GRIP_SHARE``); the let-go grip near its limit lets the
        object creep out of the pads (``docs/reports/policy-selection/grip``). A firm
        grasp's transfer rises about 0.04 a period (KTH: 10 to 90 % in 0.42 s). 0 periods:
        never.
    relight_share : float
        After such a stall, the let-go grip is taken again only once the share is at least
        this (default the release gate's 75 %, past any weak grip's hold).
    anticipation : float
        The load is judged this many periods ahead, from its fall over the last period: the
        grip takes about 2.5 periods to fall below 2 N (its 20 ms lag from 3-4 N), during
        which the partner takes more of the load.
    max_excess : float
        A share below ``-max_excess`` or above ``1 + max_excess``, or a *collision*
        probability of ``collision_threshold`` or more, is not a transfer (a bump's palm, a
        hit): the policy goes back to stage 1 and holds; so does a share that rose more
        than ``max_rise`` in one period (a moving arm's inertia, not a hand: the KTH
        transfer rises about 0.04 a period).
    detector : str or None
        The env's detector for the collision stop (default the bundled ``"wpt-rvm"``); None
        never stops.
    collision_threshold : float
        That probability.
    """

    name: ClassVar[str] = "graded-release"
    needs_detector: ClassVar[bool] = False
    #: Its actions are ``[arm, grip level]``: it plays versions whose action commands the grip.
    commands_grip: ClassVar[bool] = True

    def __init__(
        self,
        gain: float = GRADED_GAIN,
        margin: float = GRADED_MARGIN,
        start_share: float = 0.1,
        light_share: float = 0.5,
        open_share: float = GRADED_OPEN,
        streak: int = 2,
        slip_ratio: float = 0.9,
        fall_share: float = 0.1,
        friction: float = GRADED_FRICTION,
        max_excess: float = 0.15,
        max_rise: float = 0.15,
        light_ratio: float = GRADED_LIGHT_RATIO,
        light_streak: int = 1,
        stall_periods: int = GRADED_STALL_PERIODS,
        stall_rise: float = GRADED_STALL_RISE,
        relight_share: float = GRADED_RELIGHT,
        anticipation: float = 2.5,
        detector: str | None = "wpt-rvm",
        collision_threshold: float = 0.8,
    ) -> None:
        for key, value, low, high in (
            ("gain", gain, 0.0, 10.0),
            ("margin", margin, 0.0, 100.0),
            ("start_share", start_share, 0.0, 1.0),
            ("light_share", light_share, 0.0, 1.5),
            ("open_share", open_share, 0.0, 1.5),
            ("slip_ratio", slip_ratio, 0.0, 10.0),
            ("fall_share", fall_share, 0.0, 1.0),
            ("friction", friction, 0.01, 10.0),
            ("max_excess", max_excess, 0.0, 10.0),
            ("max_rise", max_rise, 0.0, 10.0),
            ("light_ratio", light_ratio, 0.0, 1.0),
            ("stall_rise", stall_rise, 0.0, 1.0),
            ("relight_share", relight_share, 0.0, 1.5),
            ("anticipation", anticipation, 0.0, 50.0),
            ("collision_threshold", collision_threshold, 0.0, 1.0),
        ):
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{key} must be a number, got {value!r}")
            if not low <= float(value) <= high:
                raise ValueError(f"{key} must be in [{low}, {high}], got {value!r}")
        for key, count in (("streak", streak), ("light_streak", light_streak)):
            if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 50:
                raise ValueError(f"{key} must be an int in [1, 50], got {count!r}")
        periods_ok = isinstance(stall_periods, int) and not isinstance(stall_periods, bool)
        if not periods_ok or not 0 <= stall_periods <= 500:
            raise ValueError(f"stall_periods must be an int in [0, 500], got {stall_periods!r}")
        if detector is not None and not isinstance(detector, str):
            raise ValueError(f"detector must be a model name or None, got {detector!r}")
        self.gain, self.margin = float(gain), float(margin)
        self.start_share, self.light_share = float(start_share), float(light_share)
        self.open_share, self.streak = float(open_share), streak
        self.slip_ratio, self.fall_share = float(slip_ratio), float(fall_share)
        self.friction, self.max_excess = float(friction), float(max_excess)
        self.max_rise = float(max_rise)
        self.light_ratio, self.light_streak = float(light_ratio), light_streak
        self.stall_periods, self.stall_rise = stall_periods, float(stall_rise)
        self.relight_share = float(relight_share)
        self.anticipation = float(anticipation)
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
            "light_share": self.light_share,
            "open_share": self.open_share,
            "streak": self.streak,
            "slip_ratio": self.slip_ratio,
            "fall_share": self.fall_share,
            "friction": self.friction,
            "max_excess": self.max_excess,
            "max_rise": self.max_rise,
            "light_ratio": self.light_ratio,
            "light_streak": self.light_streak,
            "stall_periods": self.stall_periods,
            "stall_rise": self.stall_rise,
            "relight_share": self.relight_share,
            "anticipation": self.anticipation,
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
        actions = predict_batch(self.name, observation, episode_start, self._memory, self._step)
        return actions, state

    _count = staticmethod(count_streak)

    def _step(self, obs: np.ndarray, memory: dict[str, Any]) -> tuple[int, int]:
        stage = memory.setdefault("stage", "hold")
        if stage == "open":
            return ArmCommand.CONTINUE, 0
        if stage == "slipped":
            return ArmCommand.CONTINUE, HOLD_LEVEL
        _, held, share = map(float, wrist_load(obs))
        last, memory["last_share"] = memory.get("last_share", share), share
        if stage != "hold" and (
            not -self.max_excess <= share <= 1.0 + self.max_excess
            or share - last > self.max_rise
            or (self.detector is not None and obs[OBS.detector.start] >= self.collision_threshold)
        ):
            # not a transfer: a push or a hit (a bump's palm reads as a share far beyond 1)
            memory.clear()
            memory["stage"] = stage = "hold"
            memory["last_share"] = share
        if stage == "hold":
            return self._hold(obs, memory, share)
        memory["dwell"] = memory.get("dwell", 0) + 1  # periods in this stage
        previous, memory["last_held"] = memory.get("last_held", held), held
        if stage == "graded":
            capacity = 2.0 * self.friction * float(obs[OBS_GRIP_MEASURED])
            if held >= self.slip_ratio * capacity:  # the pads slide: the partner let go
                memory["stage"] = "slipped"
                return ArmCommand.CONTINUE, HOLD_LEVEL
            light = 2.0 * self.friction * LADDER[1]  # what the let-go grip holds
            # the grip takes a few periods to fall below 2 N: judge the load it will hold
            # then, from its fall over the last period
            falling = max(previous - held, 0.0)
            ahead = held - self.anticipation * falling
            # after a stall at the let-go grip, let go again only past ``relight_share``
            floor = self.relight_share if memory.get("stalled") else self.light_share
            ready = share >= floor and ahead <= self.light_ratio * light
            ready = ready and memory["dwell"] > MIN_DWELL
            if self._count(memory, "light", ready) >= self.light_streak:
                memory["stage"], memory["highest"], memory["dwell"] = "light", share, 0
                memory["opening"] = float(obs[OBS.gripper_opening][0])
                memory["light_shares"] = [share]
                return ArmCommand.CONTINUE, 1
            return ArmCommand.CONTINUE, follow_load(held, self.gain, self.margin)
        # stage "light": let go, still touching
        highest = max(float(memory["highest"]), share)
        memory["highest"] = highest
        capacity = 2.0 * self.friction * float(obs[OBS_GRIP_MEASURED])
        shares = memory.setdefault("light_shares", [])
        shares.append(share)
        stalled = self._stalled(shares, share)
        if share < highest - self.fall_share or held >= self.slip_ratio * capacity or stalled:
            # the partner's grasp gave way, or stopped taking the load (a weak grip at its
            # hold): follow the load again (a second slip holds)
            memory["stalled"] = memory.get("stalled", False) or stalled
            memory["stage"], memory["light"], memory["dwell"] = "graded", 0, 0
            return ArmCommand.CONTINUE, follow_load(held, self.gain, self.margin)
        # the partner carries it, or took it away: the fingers close on nothing
        gone = float(obs[OBS.gripper_opening][0]) < memory["opening"] - CLOSED_ON_NOTHING
        carried = (share >= self.open_share or gone) and memory["dwell"] > MIN_DWELL
        if self._count(memory, "open", carried) >= self.streak:
            memory["stage"] = "open"
            return ArmCommand.CONTINUE, 0
        return ArmCommand.CONTINUE, 1

    def _stalled(self, shares: list[float], share: float) -> bool:
        """Whether the share has risen less than ``stall_rise`` over the last
        ``stall_periods`` periods at the let-go grip, short of ``open_share``: the partner
        stopped taking the load (0 periods: never)."""
        if self.stall_periods == 0 or len(shares) <= self.stall_periods:
            return False
        return share < self.open_share and share - shares[-1 - self.stall_periods] < self.stall_rise

    def _hold(self, obs: np.ndarray, memory: dict[str, Any], share: float) -> tuple[int, int]:
        """Stage 1: hold; stop on a collision (once: the stop is latched by the env, and a
        partner may still take the object from the stopped arm); start grading once the
        partner takes load."""
        p_collision = float(obs[OBS.detector.start])
        if self.detector is not None and p_collision >= self.collision_threshold:
            memory["taking"] = 0
            return ArmCommand.STOP, HOLD_LEVEL
        # the reading counts only once the arm presents the object at rest (phase "hold" or
        # "stop" for HOLD_SETTLE periods): a moving arm's accelerations swing it by newtons
        phase = obs[OBS.phase]
        presenting = max(phase[PHASES.index("hold")], phase[PHASES.index("stop")]) > 0.5
        settled = self._count(memory, "presenting", bool(presenting)) >= HOLD_SETTLE
        last = memory.get("hold_share", share)
        memory["hold_share"] = share
        steady = share - last <= self.max_rise  # a swing, not a hand
        taking = settled and steady and share >= self.start_share
        if self._count(memory, "taking", taking) >= self.streak:
            memory["stage"], memory["dwell"] = "graded", 0
        return ArmCommand.CONTINUE, HOLD_LEVEL


__all__ = [
    "FLOOR_LAWS",
    "GRADED_FRICTION",
    "GRADED_GAIN",
    "GRADED_LIGHT_RATIO",
    "GRADED_MARGIN",
    "GRADED_OPEN",
    "GRADED_RELIGHT",
    "GRADED_STALL_PERIODS",
    "GRADED_STALL_RISE",
    "LADDER",
    "GradedReleasePolicy",
    "binary_as_grip",
    "count_streak",
    "floor_law",
    "follow_load",
    "graded_floor",
    "level_for",
    "predict_batch",
    "wrist_load",
]
