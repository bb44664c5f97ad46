"""The hand-over contract: spaces, actions, detector classes, outcomes, narrowing values.

This module is the one place where the env, the policies, the suites and the metrics agree on
what an observation holds, what an action means, how an episode can end and which scenario
values exist. It imports no MuJoCo (a learned policy builds its spaces from here without
compiling a scene), and every other package imports these names instead of copying them
(``docs/design.md``, "Where each concept lives").

>>> OBS.detector, OBS_SIZE
(slice(26, 29, None), 29)
>>> Action.RELEASE == 1, ACTION_NAMES[Action.STOP]
(True, 'stop')
>>> observation_space().shape
(29,)
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from enum import IntEnum
from typing import Any, NamedTuple

import numpy as np
from gymnasium import spaces

from handover_gym.detectors import DETECTOR_CLASSES as _DETECTOR_CLASSES

# -- physical constants ---------------------------------------------------------------------
#: Standard gravity (m/s²), as in the MJCF scene's ``<option gravity>``.
GRAVITY = 9.81
#: Object masses (kg): the LAAS instrumented "Bidule" and one of its two bronze rings
#: (LAAS paper, experimental set-up).
BIDULE_MASS = 0.529
RING_MASS = 0.227
#: Mass (kg) of what hangs below the wrist sensor besides the object: the gripper's bodies in
#: ``envs/assets/handover.xml`` (base 0.73 + two fingers 0.05; a test checks the model). A
#: real robot knows its own gripper's mass (datasheet or a weighing with nothing in it), so a
#: policy may use it to tell the object's weight from the payload it estimated.
GRIPPER_MASS = 0.83

# -- timing ---------------------------------------------------------------------------------
#: Physics time step (s) of the hand-over scene (``envs/assets/handover.xml``).
PHYSICS_DT = 0.001
#: Default control period (s): 20 physics steps; the LAAS classifier ran at 50 Hz.
CONTROL_DT = 0.02
#: Episode length in env steps (10 s at 20 ms), set by the registration's
#: ``max_episode_steps``; an env built without ``gym.make`` uses the same limit.
MAX_EPISODE_STEPS = 500

# -- actions --------------------------------------------------------------------------------


class Action(IntEnum):
    """The policy's discrete action (``Discrete(4)``)."""

    #: Track the exchange point, or keep doing what was commanded.
    CONTINUE = 0
    #: Open the gripper (the env then brakes a moving arm and retracts).
    RELEASE = 1
    #: Brake the arm to rest and keep holding (latched).
    STOP = 2
    #: Return to the start pose along the recorded path, holding the object.
    RETRACT = 3


ACTION_NAMES: tuple[str, ...] = tuple(a.name.lower() for a in Action)


class ArmCommand(IntEnum):
    """The arm part of a grip-commanding version's action (HandOver-v2 on); the release is
    the grip part's level 0."""

    #: Track the exchange point, or keep doing what was commanded.
    CONTINUE = 0
    #: A small tug: pull the object :data:`PROBE_DEPTH` towards the robot and back over
    #: :data:`PROBE_TIME` (only while presenting it, phase ``hold``).
    PROBE = 1
    #: Brake the arm to rest and keep holding (latched).
    STOP = 2
    #: Return to the start pose along the recorded path.
    RETRACT = 3


#: The grip part of a grip-commanding version's action: force per pad (N) by level. Level 0
#: lets go (the fingers open at the gripper's speed); the ladder is fine where a graded
#: release needs it (an object of 5-10 N held by two pads) and ends at the Robotiq 2F-85's
#: 235 N; level :data:`HOLD_LEVEL` is the 35 N every version holds with at reset. Level 1
#: (1.9 N) is the firmest grip below the KTH criterion of a let-go hand (2 N,
#: ``docs/calibration.md``): with the pads' friction 1.0 it still holds 3.8 N, the 38.4 %
#: of the heaviest object (two rings, 9.6 N) a giver still carries when the KTH giver let go
#: (at 61.6 %), so a hand that has let go by that criterion can still catch the object.
GRIP_LADDER_N: tuple[float, ...] = (
    0.0,
    1.9,
    3.0,
    4.0,
    6.0,
    8.0,
    10.0,
    15.0,
    20.0,
    35.0,
    70.0,
    235.0,
)
#: The level of the grip every version holds the object with at reset (35 N per pad).
HOLD_LEVEL = 9
#: The probe's tug: how far (m) and how long (s, out and back).
PROBE_DEPTH = 0.01
PROBE_TIME = 0.5

#: Arm phases (one-hot in the observation, in this order).
PHASES: tuple[str, ...] = ("track", "hold", "stop", "retract")
#: Order of the detector's class probabilities, in the observation and in every model file
#: (defined by the detectors package, which the env layer sits on).
DETECTOR_CLASSES: tuple[str, ...] = _DETECTOR_CLASSES

# -- outcomes -------------------------------------------------------------------------------
#: How a hand-over episode can end (``info["outcome"]``; the env's docstring defines each).
OUTCOMES: tuple[str, ...] = (
    "handed_over",
    "dropped",
    "timeout",
    "collision_unhandled",
    "collision_handled",
    "kept",
)
#: The outcomes that can be a success (which one is depends on the episode:
#: :func:`expected_outcome`).
GOOD_OUTCOMES: frozenset[str] = frozenset({"handed_over", "kept", "collision_handled"})
#: Partner behaviours whose episode should end with the object handed over.
HANDOVER_BEHAVIOURS: frozenset[str] = frozenset({"firm_grasp"})
#: The collision "object" the judge records when the partner bumps the object (it is not an
#: obstacle: :func:`obstacle_hits` leaves it out).
PARTNER = "partner"


def is_obstacle(hit: str) -> bool:
    """Whether a collision "object" the judge recorded is an obstacle (the partner's bump is
    not one): the one rule every package uses.

    >>> is_obstacle("bottle"), is_obstacle(PARTNER)
    (True, False)
    """
    return hit != PARTNER


def obstacle_hits(times: Sequence[float], objects: Sequence[str]) -> list[float]:
    """The times of the obstacle hits among an episode's collisions (:func:`is_obstacle`).

    >>> obstacle_hits([0.4, 1.2], ["partner", "bottle"])
    [1.2]
    """
    return [float(t) for t, o in zip(times, objects, strict=True) if is_obstacle(o)]


def expected_outcome(behaviour: str, collided: bool) -> str:
    """The outcome a perfect robot reaches: ``collision_handled`` once the arm hit an
    obstacle (``collided``), else ``handed_over`` for a firm grasp and ``kept`` for every
    other behaviour (weak grasp, bump, miss, none).

    >>> expected_outcome("firm_grasp", False), expected_outcome("bump", False)
    ('handed_over', 'kept')
    >>> expected_outcome("firm_grasp", True)
    'collision_handled'
    """
    if collided:
        return "collision_handled"
    return "handed_over" if behaviour in HANDOVER_BEHAVIOURS else "kept"


def is_success(outcome: str, behaviour: str, collided: bool) -> bool:
    """Whether an episode succeeded: its outcome is :func:`expected_outcome`. The env's
    outcome reward and every score use this one rule.

    >>> is_success("kept", "weak_grasp", False), is_success("kept", "firm_grasp", False)
    (True, False)
    """
    return outcome == expected_outcome(behaviour, collided)


def event_time(value: float | None) -> float:
    """An event time (or a quantity defined once an event happened) as the env reports it:
    ``inf`` until then (``inf == inf``, so two identical records compare equal, which NaN
    would not; ``t < inf`` reads "before it").

    >>> event_time(None), event_time(float("nan")), event_time(1.5)
    (inf, inf, 1.5)
    """
    return math.inf if value is None or math.isnan(value) else float(value)


def happened(time: float | None) -> bool:
    """Whether an event time has happened: the env reports ``inf`` until then (``info``
    keeps one structure at every step), results records and files ``None`` (JSON has no
    infinity); NaN counts as not happened.

    >>> happened(None), happened(float("inf")), happened(float("nan")), happened(1.25)
    (False, False, False, True)
    """
    return time is not None and math.isfinite(time)


# -- scenario values (the narrowing arguments of the env) -----------------------------------
#: Partner behaviours. ``firm_grasp``: grasps with a grip that can hold the object's weight
#: and pulls it away; ``weak_grasp``: closes but cannot hold the weight; ``bump``: touches the
#: object with the palm and withdraws; ``miss``: closes its fingers beside the object;
#: ``none``: never comes.
BEHAVIOURS: tuple[str, ...] = ("firm_grasp", "weak_grasp", "bump", "miss", "none")
#: Partner paces (the LAAS study's three exchange speeds).
SPEEDS: tuple[str, ...] = ("slow", "normal", "fast")
#: Orientation name -> rotation of the object's long axis about the gripper's closing axis
#: (rad); the LAAS study's four orientations.
ORIENTATIONS: dict[str, float] = {
    "antenna_up": 0.0,
    "upside_down": math.pi,
    "horizontal": -math.pi / 2,
    "tilted": -math.pi / 4,
}
#: Obstacles that can lie in the arm's path (``"none"``: the path is clear).
OBSTACLES: tuple[str, ...] = ("none", "table", "bottle", "box")
#: Number of bronze rings on the object.
RINGS: tuple[int, ...] = (0, 1, 2)
#: The env's narrowing keyword arguments: name -> (allowed values, type of one value).
NARROWING: dict[str, tuple[tuple[object, ...], type]] = {
    "behaviours": (BEHAVIOURS, str),
    "speeds": (SPEEDS, str),
    "rings": (RINGS, int),
    "orientations": (tuple(ORIENTATIONS), str),
    "obstacles": (OBSTACLES, str),
}

# -- observation ----------------------------------------------------------------------------
#: Saturation of the wrench channels in the observation (N, N·m): a 6-axis sensor of the
#: ATI Mini45 class is rated ±580 N and ±20 N·m on its main axes; rounded up to 1000 N, 50 N·m.
FORCE_RANGE = 1000.0
TORQUE_RANGE = 50.0


class ObsEntry(NamedTuple):
    """One named block of the observation vector."""

    name: str
    length: int
    low: float
    high: float
    unit: str
    meaning: str


#: The observation, block by block, in order (the env's docstring table is checked against
#: this by a test). Torque components of ``wrench`` and ``wrench_mean`` saturate at
#: ±:data:`TORQUE_RANGE` inside the documented ±:data:`FORCE_RANGE` block bounds.
OBS_ENTRIES: tuple[ObsEntry, ...] = (
    ObsEntry("wrench", 6, -FORCE_RANGE, FORCE_RANGE, "N, N·m", "compensated wrench, last sample"),
    ObsEntry(
        "wrench_mean", 6, -FORCE_RANGE, FORCE_RANGE, "N, N·m", "compensated wrench, period mean"
    ),
    ObsEntry("force_peak", 1, 0.0, FORCE_RANGE * math.sqrt(3), "N", "max force norm, period"),
    ObsEntry("torque_peak", 1, 0.0, TORQUE_RANGE * math.sqrt(3), "N·m", "max torque norm"),
    ObsEntry("held_load", 1, -FORCE_RANGE, FORCE_RANGE, "N", "raw force along world up, mean"),
    ObsEntry("payload_weight", 1, 0.0, 100.0, "N", "weight the robot believes it carries"),
    ObsEntry("gripper_opening", 1, 0.0, 0.2, "m", "distance between the finger pads"),
    ObsEntry("phase", len(PHASES), 0.0, 1.0, "-", "one-hot arm phase"),
    ObsEntry("released", 1, 0.0, 1.0, "-", "1 once the gripper was told to open"),
    ObsEntry("hand_rel", 3, -3.0, 3.0, "m", "partner palm minus pinch point, world"),
    ObsEntry("time", 1, 0.0, 100.0, "s", "time since reset"),
    ObsEntry("detector", len(DETECTOR_CLASSES), 0.0, 1.0, "-", "detector probabilities"),
)


#: What a grip-commanding version appends to the observation.
GRIP_OBS_ENTRIES: tuple[ObsEntry, ...] = (
    ObsEntry("grip_command", 1, 0.0, 250.0, "N", "grip force the robot commands, per pad"),
    ObsEntry("grip_measured", 1, 0.0, 250.0, "N", "grip force the motor applies (its current)"),
)
#: Where those two sit in such a version's observation.
OBS_GRIP_COMMAND = sum(e.length for e in OBS_ENTRIES)
OBS_GRIP_MEASURED = OBS_GRIP_COMMAND + 1


class ObsIndex(NamedTuple):
    """Slices of the observation's named blocks: ``obs[OBS.wrench]``."""

    wrench: slice
    wrench_mean: slice
    force_peak: slice
    torque_peak: slice
    held_load: slice
    payload_weight: slice
    gripper_opening: slice
    phase: slice
    released: slice
    hand_rel: slice
    time: slice
    detector: slice


def block_slices(entries: Sequence[ObsEntry]) -> dict[str, slice]:
    """Where each block of an observation laid out as ``entries`` lives, by name.

    >>> block_slices(OBS_ENTRIES[:2])
    {'wrench': slice(0, 6, None), 'wrench_mean': slice(6, 12, None)}
    """
    start, out = 0, {}
    for entry in entries:
        out[entry.name] = slice(start, start + entry.length)
        start += entry.length
    return out


def block_bounds(
    entries: Sequence[ObsEntry], dtype: type[np.floating[Any]]
) -> tuple[np.ndarray, np.ndarray]:
    """Element-wise ``(low, high)`` of an observation laid out as ``entries``: each block's
    bounds, as ``dtype``."""
    size = sum(e.length for e in entries)
    low = np.empty(size, dtype=dtype)
    high = np.empty(size, dtype=dtype)
    start = 0
    for entry in entries:
        low[start : start + entry.length] = entry.low
        high[start : start + entry.length] = entry.high
        start += entry.length
    return low, high


def saturate_torques(low: np.ndarray, high: np.ndarray, wrenches: Sequence[slice]) -> None:
    """Set the torque components (the last three) of the ``wrenches`` blocks of the bounds
    ``low`` and ``high`` to ±:data:`TORQUE_RANGE`, in place."""
    for where in wrenches:
        torques = slice(where.start + 3, where.stop)
        low[torques], high[torques] = -TORQUE_RANGE, TORQUE_RANGE


def check_arm_and_level(action: object, arms: int) -> tuple[int, int]:
    """A two-part action as ``(arm, grip level)``; anything but two integers (arm in
    [0, ``arms`` - 1], level in [0, 11]: :data:`GRIP_LADDER_N`) is a ValueError.

    >>> check_arm_and_level([1, 11], 4)
    (1, 11)
    """
    arr = np.asarray(action)
    levels = len(GRIP_LADDER_N)
    if arr.shape == (2,) and arr.dtype.kind in "iu":
        arm, level = int(arr[0]), int(arr[1])
        if 0 <= arm < arms and 0 <= level < levels:
            return arm, level
    raise ValueError(
        f"action must be two ints [arm in 0..{arms - 1}, grip level in 0..{levels - 1}], "
        f"got {action!r}"
    )


#: Where each block lives in the observation vector.
OBS: ObsIndex = ObsIndex(**block_slices(OBS_ENTRIES))
OBS_SIZE: int = OBS[-1].stop


def obs_entries(grip: bool = False) -> tuple[ObsEntry, ...]:
    """The observation's blocks: :data:`OBS_ENTRIES`, then :data:`GRIP_OBS_ENTRIES` for a
    version whose action commands the grip."""
    return OBS_ENTRIES + GRIP_OBS_ENTRIES if grip else OBS_ENTRIES


def observation_space(grip: bool = False) -> spaces.Box[np.float32]:
    """The hand-over observation space (``Box(29,)`` float32, the documented block bounds;
    ``Box(31,)`` with the grip blocks)."""
    low, high = block_bounds(obs_entries(grip), np.float32)
    return spaces.Box(low, high, dtype=np.float32)


def saturation_bounds(grip: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Element-wise ``(low, high)`` the env clips observations to (float64).

    The block bounds of :func:`observation_space`, with the torque components of ``wrench``
    and ``wrench_mean`` at ±:data:`TORQUE_RANGE`.
    """
    low32, high32 = block_bounds(obs_entries(grip), np.float32)
    low, high = low32.astype(np.float64), high32.astype(np.float64)
    saturate_torques(low, high, (OBS.wrench, OBS.wrench_mean))
    return low, high


def action_space() -> spaces.Discrete:
    """The hand-over action space (``Discrete(4)``, see :class:`Action`)."""
    return spaces.Discrete(len(Action))


def grip_action_space() -> spaces.MultiDiscrete:
    """The action space of a version that commands the grip: ``MultiDiscrete([4, 12])``, the
    arm (:class:`ArmCommand`) and the grip level (:data:`GRIP_LADDER_N`)."""
    return spaces.MultiDiscrete([len(ArmCommand), len(GRIP_LADDER_N)])


__all__ = [
    "ACTION_NAMES",
    "BEHAVIOURS",
    "BIDULE_MASS",
    "CONTROL_DT",
    "DETECTOR_CLASSES",
    "FORCE_RANGE",
    "GOOD_OUTCOMES",
    "GRAVITY",
    "GRIPPER_MASS",
    "GRIP_LADDER_N",
    "GRIP_OBS_ENTRIES",
    "HANDOVER_BEHAVIOURS",
    "HOLD_LEVEL",
    "MAX_EPISODE_STEPS",
    "NARROWING",
    "OBS",
    "OBSTACLES",
    "OBS_ENTRIES",
    "OBS_GRIP_COMMAND",
    "OBS_GRIP_MEASURED",
    "OBS_SIZE",
    "ORIENTATIONS",
    "OUTCOMES",
    "PARTNER",
    "PHASES",
    "PHYSICS_DT",
    "PROBE_DEPTH",
    "PROBE_TIME",
    "RINGS",
    "RING_MASS",
    "SPEEDS",
    "TORQUE_RANGE",
    "Action",
    "ArmCommand",
    "ObsEntry",
    "ObsIndex",
    "action_space",
    "block_bounds",
    "block_slices",
    "check_arm_and_level",
    "event_time",
    "expected_outcome",
    "grip_action_space",
    "happened",
    "is_obstacle",
    "is_success",
    "obs_entries",
    "observation_space",
    "obstacle_hits",
    "saturate_torques",
    "saturation_bounds",
]
