"""The Receive contract: the robot takes the object from a giver (``handover_gym/Receive-v0``).

The mirror of :mod:`handover_gym.envs.spaces` for the human-to-robot direction: what an
observation holds, what an action means, which givers exist and how an episode can end. Like
that module it imports no MuJoCo; the policies and the scores read these names.

>>> RECEIVE_OBS.grip_measured, RECEIVE_OBS_SIZE
(slice(22, 23, None), 27)
>>> receive_action_space()
MultiDiscrete([ 3 12])
>>> expected_receive_outcome("never_releases", False)
'returned'
>>> is_receive_success("received", "releases", False)
True
>>> expected_receive_outcome("releases", True)
'collision_handled'
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from gymnasium import spaces

from handover_gym.envs.spaces import (
    DETECTOR_CLASSES,
    FORCE_RANGE,
    GRIP_LADDER_N,
    ObsEntry,
    block_bounds,
    block_slices,
    check_arm_and_level,
    saturate_torques,
)

# -- actions --------------------------------------------------------------------------------


class ReceiveArm(IntEnum):
    """The arm part of a Receive action; the grip part is a level of :data:`GRIP_LADDER_N`
    (level 0: the gripper open)."""

    #: Approach the object where the robot believes it is, or keep doing what was commanded.
    APPROACH = 0
    #: Brake the arm to rest and hold the pose (latched until a retract).
    STOP = 1
    #: Return to the start pose (a jerk-limited move there; latched).
    RETRACT = 2


RECEIVE_ARM_NAMES: tuple[str, ...] = tuple(a.name.lower() for a in ReceiveArm)
#: Arm phases of Receive (one-hot in the observation, in this order).
RECEIVE_PHASES: tuple[str, ...] = ("approach", "stop", "retract")

# -- the giver ------------------------------------------------------------------------------
#: Givers. ``releases``: lets go as the KTH giver does (its release starts at the robot's
#: first touch and it lets go once the robot carries the measured share of the weight);
#: ``early_release``: lets go a short time after the robot's first touch whatever the robot
#: carries; ``never_releases``: keeps its grip, then takes the object back; ``withdraws``:
#: changes its mind and takes the object back soon after the robot's first touch.
GIVERS: tuple[str, ...] = ("releases", "early_release", "never_releases", "withdraws")
#: Givers whose episode should end with the object in the robot's gripper.
RELEASING_GIVERS: frozenset[str] = frozenset({"releases", "early_release"})

# -- outcomes -------------------------------------------------------------------------------
#: How a Receive episode can end (``info["outcome"]``; the env's docstring defines each).
RECEIVE_OUTCOMES: tuple[str, ...] = (
    "received",
    "returned",
    "hand_contact",
    "dropped",
    "timeout",
    "collision_handled",
    "collision_unhandled",
)
#: The robot knows the object's pose with this noise (m, standard deviation per axis): the
#: error of a vision or motion-capture estimate of a held object at arm's length (our stated
#: choice; no vision is simulated). The draw is clipped at :data:`POSE_ERROR_CLIP`.
POSE_NOISE_STD = 0.004
#: The largest pose error drawn (m per axis): inside the open gripper's clearance of 22 mm on
#: each side of the 50 mm object.
POSE_ERROR_CLIP = 0.012
#: Episode length in env steps (10 s at 20 ms), the registration's ``max_episode_steps``:
#: the slowest giver arrives about 2.3 s after reset, leaving more than 7 s for the grasp,
#: the transfer and the retraction (handover-sim gives 13 s from a person at rest; our giver
#: starts reaching at once).
RECEIVE_MAX_EPISODE_STEPS = 500


def expected_receive_outcome(giver: str, collided: bool) -> str:
    """The outcome a perfect robot reaches: ``collision_handled`` once its arm or the object
    hit an obstacle (``collided``: the rule of HandOver, :func:`~handover_gym.envs.spaces.
    expected_outcome`), else ``received`` from a giver that lets go and ``returned`` (the
    giver took the object back, nothing pulled out of its hand) from one that does not."""
    if giver not in GIVERS:
        raise ValueError(f"giver must be one of {list(GIVERS)}, got {giver!r}")
    if collided:
        return "collision_handled"
    return "received" if giver in RELEASING_GIVERS else "returned"


def is_receive_success(outcome: str, giver: str, collided: bool) -> bool:
    """Whether a Receive episode succeeded: its outcome is :func:`expected_receive_outcome`."""
    return outcome == expected_receive_outcome(giver, collided)


# -- observation ----------------------------------------------------------------------------
#: The Receive observation, block by block, in order (the env's docstring table is checked
#: against it by a test).
RECEIVE_OBS_ENTRIES: tuple[ObsEntry, ...] = (
    ObsEntry("wrench", 6, -FORCE_RANGE, FORCE_RANGE, "N, N·m", "compensated wrench, last sample"),
    ObsEntry(
        "wrench_mean", 6, -FORCE_RANGE, FORCE_RANGE, "N, N·m", "compensated wrench, period mean"
    ),
    ObsEntry("held_load", 1, -FORCE_RANGE, FORCE_RANGE, "N", "raw force along world up, mean"),
    ObsEntry("payload_weight", 1, 0.0, 100.0, "N", "weight the robot believes it carries"),
    ObsEntry("object_rel", 3, -3.0, 3.0, "m", "believed object grasp point minus pinch point"),
    ObsEntry("phase", len(RECEIVE_PHASES), 0.0, 1.0, "-", "one-hot arm phase"),
    ObsEntry("gripper_opening", 1, 0.0, 0.2, "m", "distance between the finger pads"),
    ObsEntry("grip_command", 1, 0.0, 250.0, "N", "grip force the robot commands, per pad"),
    ObsEntry("grip_measured", 1, 0.0, 250.0, "N", "grip force the motor applies (its current)"),
    ObsEntry("time", 1, 0.0, 100.0, "s", "time since reset"),
    ObsEntry("detector", len(DETECTOR_CLASSES), 0.0, 1.0, "-", "detector probabilities"),
)


class ReceiveObsIndex(NamedTuple):
    """Slices of the Receive observation's named blocks: ``obs[RECEIVE_OBS.held_load]``."""

    wrench: slice
    wrench_mean: slice
    held_load: slice
    payload_weight: slice
    object_rel: slice
    phase: slice
    gripper_opening: slice
    grip_command: slice
    grip_measured: slice
    time: slice
    detector: slice


#: Where each block lives in the Receive observation.
RECEIVE_OBS: ReceiveObsIndex = ReceiveObsIndex(**block_slices(RECEIVE_OBS_ENTRIES))
RECEIVE_OBS_SIZE: int = RECEIVE_OBS[-1].stop


def receive_saturation_bounds() -> tuple[np.ndarray, np.ndarray]:
    """Element-wise ``(low, high)`` the env clips observations to (float64): the block
    bounds, with the torque components of the wrench blocks at ±:data:`TORQUE_RANGE`."""
    low, high = block_bounds(RECEIVE_OBS_ENTRIES, np.float64)
    saturate_torques(low, high, (RECEIVE_OBS.wrench, RECEIVE_OBS.wrench_mean))
    return low, high


def receive_observation_space() -> spaces.Box[np.float32]:
    """The Receive observation space (``Box(27,)`` float32, the documented block bounds)."""
    low, high = block_bounds(RECEIVE_OBS_ENTRIES, np.float32)
    return spaces.Box(low, high, dtype=np.float32)


def receive_action_space() -> spaces.MultiDiscrete:
    """The Receive action space: ``MultiDiscrete([3, 12])``, the arm (:class:`ReceiveArm`)
    and the grip level (:data:`GRIP_LADDER_N`)."""
    return spaces.MultiDiscrete([len(ReceiveArm), len(GRIP_LADDER_N)])


def check_receive_action(action: object) -> tuple[ReceiveArm, int]:
    """A Receive action as (arm command, grip level); anything but two integers (arm in
    [0, 2], level in [0, 11]) is a ValueError."""
    arm, level = check_arm_and_level(action, len(ReceiveArm))
    return ReceiveArm(arm), level


def finite_or_none(value: float) -> float | None:
    """An env time (``inf`` until it happened) as a record's value (None until then)."""
    return float(value) if math.isfinite(value) else None


__all__ = [
    "GIVERS",
    "POSE_ERROR_CLIP",
    "POSE_NOISE_STD",
    "RECEIVE_ARM_NAMES",
    "RECEIVE_MAX_EPISODE_STEPS",
    "RECEIVE_OBS",
    "RECEIVE_OBS_ENTRIES",
    "RECEIVE_OBS_SIZE",
    "RECEIVE_OUTCOMES",
    "RECEIVE_PHASES",
    "RELEASING_GIVERS",
    "ReceiveArm",
    "ReceiveObsIndex",
    "check_receive_action",
    "expected_receive_outcome",
    "finite_or_none",
    "is_receive_success",
    "receive_action_space",
    "receive_observation_space",
    "receive_saturation_bounds",
]
