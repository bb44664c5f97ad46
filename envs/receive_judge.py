"""The judge of a Receive episode: its ground truth and its outcome.

Like :mod:`handover_gym.envs.judge` for HandOver, the one owner of what happened: the env
feeds :class:`ReceiveJudge` every control period's physics and the arm's state; the runner
and the metrics read ``info["truth"]`` (:class:`ReceiveTruth`) and ``info["outcome"]``.

Outcomes (:data:`~handover_gym.envs.receive_spaces.RECEIVE_OUTCOMES`), checked in this order
every period:

- ``hand_contact``: a link of the robot's gripper touched the giver's hand (more than
  :data:`~handover_gym.envs.judge.CONTACT_THRESHOLD`; handover-sim's "contact" failure);
- ``dropped``: the object is on the floor, or held by neither hand and
  :data:`~handover_gym.envs.judge.DROP_HEIGHT` below where a hand last held it;
- ``collision_handled``: after the first obstacle hit (the arm or the object) the robot
  commanded a stop or a retract within ``COLLISION_DEADLINE`` s and the arm is retracting or
  has rested for ``REST_CONFIRM`` s; ``collision_unhandled``: no such command by the deadline
  (HandOver's rule and constants, :mod:`handover_gym.envs.judge`);
- ``received``: the robot holds the object alone (both its pads press on it, nothing of the
  giver's hand does), at least :data:`AWAY_DISTANCE` from the giver's palm, its arm retracted
  and at rest, for :data:`HOLD_CONFIRM` s (handover-sim: held for 0.1 s);
- ``returned``: the giver is back at rest holding the object and the robot's pads do not
  touch it;
- ``timeout``: none of these by the time limit (:meth:`ReceiveJudge.outcome_at_time_limit`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from handover_gym.envs.calibration import CONTACT_THRESHOLD_N, GRIP_THRESHOLD_N
from handover_gym.envs.judge import (
    COLLISION_DEADLINE,
    CONTACT_THRESHOLD,
    DROP_HEIGHT,
    OBSTACLE_NAMES,
    REST_CONFIRM,
    TUG_THRESHOLD,
    ContactIndex,
    pull_beyond_share,
)
from handover_gym.envs.receive_scenario import ReceiveScenario
from handover_gym.envs.spaces import event_time

FloatArray = NDArray[np.float64]

#: The received object must be at least this far from the giver's palm (m; handover-sim's
#: success tolerance around its goal is 0.15 m: we ask for a clear separation of 0.10 m).
AWAY_DISTANCE = 0.10
#: The received state must hold this long (s; handover-sim's 0.1 s).
HOLD_CONFIRM = 0.1
#: The giver still grips while its weaker pad presses more than this (N: the KTH grip
#: threshold, ``envs/calibration.py``).
GIVER_GRIPS = GRIP_THRESHOLD_N


class ReceivePeriod(NamedTuple):
    """What the judge reads of one control period (``k`` physics samples)."""

    times: FloatArray  # (k,) sample times, s
    contacts: FloatArray  # (n_contacts, k) contact-pair forces, N
    pads: FloatArray  # (k, 2) the robot's pad forces, N
    giver_pads: FloatArray  # (k, 2) the giver's pad squeeze, N
    giver_lift: FloatArray  # (k,) upward force of the giver's hand on the object, N
    giver_force: FloatArray  # (k, 3) net force of the giver's pads and palm on the object, N
    object_height: float  # m, at the period's end
    object_from_palm: float  # m, object centre to the giver's palm, at the period's end


class ReceiveArmStatus(NamedTuple):
    """The robot's state at the end of a period."""

    time: float
    phase: str  # one of RECEIVE_PHASES
    at_rest: bool
    retract_time: float | None
    stop_time: float | None = None


class ReceiveTruth(NamedTuple):
    """The record of a Receive episode's ground truth; times in s since reset, ``inf`` until
    they happen; the outcome ``""`` while the episode runs."""

    robot_touch_time: float  # the robot's pads first press more than 1 N
    grip_onset_time: float  # both the robot's pads above 2 N (the KTH taker's onset)
    grip_t10_time: float  # the robot's grip first above 10 % of its peak so far
    grip_t90_time: float  # ... above 90 %
    grip_peak: float  # N per pad, the robot's peak grip (mean of its pads)
    giver_release_time: float  # the giver's weaker pad below 2 N after the robot's touch
    hand_contact_time: float  # the robot's gripper first touched the giver's hand
    collision_times: tuple[float, ...]  # first hit of each obstacle hit
    collision_objects: tuple[str, ...]
    tug_peak: float  # N, the largest tug while both hands hold (HandOver-v2's measure; 0: none)
    tug_duration: float  # s, time with that pull above TUG_THRESHOLD
    retract_time: float  # the robot's retract command
    robot_share: float  # the robot's share of the weight, last sample
    object_weight: float  # N
    outcome: str


class ReceiveJudge:
    """Ground truth and outcome of one Receive episode."""

    def __init__(self, scenario: ReceiveScenario, contacts: ContactIndex, start_height: float):
        self.scenario = scenario
        self.rows = contacts
        self.weight = scenario.base.weight
        self.robot_touch: float | None = None
        self.grip_onset: float | None = None
        self.giver_release: float | None = None
        self.hand_contact: float | None = None
        self.collision_times: list[float] = []
        self.collision_objects: list[str] = []
        self.tug_peak = 0.0
        self.tug_duration = 0.0
        self.retract_time: float | None = None
        self.robot_share = 0.0
        self.outcome: str | None = None
        self._grip_times: list[FloatArray] = []
        self._grip_values: list[FloatArray] = []
        self._supported_height = float(start_height)
        self._received_since: float | None = None
        self._rest_since: float | None = None
        self._dt = 0.0

    # ---------------------------------------------------------------- events
    def record(self, period: ReceivePeriod, arm: ReceiveArmStatus) -> None:
        """Update the truth from one period's samples."""
        times, pads = period.times, period.pads
        self._dt = float(times[1] - times[0]) if times.shape[0] > 1 else self._dt
        weaker = pads.min(axis=1)
        if self.robot_touch is None:
            self.robot_touch = _first(times, pads.max(axis=1) > CONTACT_THRESHOLD_N)
        if self.grip_onset is None:
            self.grip_onset = _first(times, weaker > GRIP_THRESHOLD_N)
        if self.grip_onset is not None:
            self._grip_times.append(times)
            self._grip_values.append(pads.mean(axis=1))
        giver_grips = period.giver_pads.min(axis=1) > GIVER_GRIPS
        if self.giver_release is None and self.robot_touch is not None:
            after = (times >= self.robot_touch) & ~giver_grips
            self.giver_release = _first(times, after)
        if self.hand_contact is None:
            self.hand_contact = _first(
                times, period.contacts[self.rows.gripper_partner] > CONTACT_THRESHOLD
            )
        self._record_collisions(times, period.contacts)
        self._track_tug(period, giver_grips)
        self.robot_share = float(1.0 - period.giver_lift[-1] / self.weight)
        if arm.retract_time is not None:
            self.retract_time = arm.retract_time

    def _track_tug(self, period: ReceivePeriod, giver_grips: NDArray[np.bool_]) -> None:
        """The tug of war as HandOver-v2 measures it (``EpisodeJudge._track_tug``, the KTH
        figure :func:`~handover_gym.envs.calibration.measure_kth_tug`): the giver's force on
        the object less the upward part that carries the weight, ``|F - clip(F_z, 0, W) z|``,
        while both hands hold it (the giver grips, the robot's pads touch)."""
        both = giver_grips & (period.pads.max(axis=1) > CONTACT_THRESHOLD)
        if not both.any():
            return
        beyond = pull_beyond_share(period.giver_force[both], self.weight)
        self.tug_peak = max(self.tug_peak, float(beyond.max()))
        self.tug_duration += float(np.count_nonzero(beyond > TUG_THRESHOLD)) * self._dt

    def _record_collisions(self, times: FloatArray, contacts: FloatArray) -> None:
        for name, (obj, grip) in zip(OBSTACLE_NAMES, self.rows.obstacles, strict=True):
            if name not in self.collision_objects:
                hit = _first(
                    times,
                    (contacts[obj] > CONTACT_THRESHOLD) | (contacts[grip] > CONTACT_THRESHOLD),
                )
                if hit is not None:
                    self.collision_times.append(hit)
                    self.collision_objects.append(name)

    def grip_rise(self) -> tuple[float, float, float]:
        """The robot's grip so far: (10 % time, 90 % time, peak), each ``inf`` / 0 before
        its onset; the percentages of the peak so far, after the onset (as
        :func:`~handover_gym.envs.calibration.rise_times` measures the KTH taker)."""
        if not self._grip_values:
            return math.inf, math.inf, 0.0
        times = np.concatenate(self._grip_times)
        values = np.concatenate(self._grip_values)
        peak = float(values.max())
        t10 = _first(times, values >= 0.1 * peak)
        t90 = _first(times, values >= 0.9 * peak)
        return event_time(t10), event_time(t90), peak

    # ---------------------------------------------------------------- outcome
    def decide(self, period: ReceivePeriod, arm: ReceiveArmStatus, giver_phase: str) -> str | None:
        """The outcome after this period, or None while the episode goes on (latched)."""
        if self.outcome is not None:
            return self.outcome
        if self.hand_contact is not None:
            self.outcome = "hand_contact"
        elif self._fallen(period):
            self.outcome = "dropped"
        elif self.collision_times:
            self.outcome = self._collision(arm)
        elif self._received(period, arm):
            self.outcome = "received"
        elif giver_phase == "done" and self._returned(period):
            self.outcome = "returned"
        return self.outcome

    def _collision(self, arm: ReceiveArmStatus) -> str | None:
        """HandOver's rule after an obstacle hit: a stop or a retract by the deadline, then
        the arm retracting or at rest for :data:`REST_CONFIRM` s."""
        if arm.phase == "stop" and arm.at_rest:
            self._rest_since = arm.time if self._rest_since is None else self._rest_since
        else:
            self._rest_since = None
        hit = self.collision_times[0]
        reacted = [x for x in (arm.stop_time, arm.retract_time) if x is not None]
        if reacted and min(reacted) <= hit + COLLISION_DEADLINE:
            resting = self._rest_since is not None and arm.time - self._rest_since >= REST_CONFIRM
            return "collision_handled" if arm.phase == "retract" or resting else None
        if arm.time > hit + COLLISION_DEADLINE:
            return "collision_unhandled"
        return None

    def _fallen(self, period: ReceivePeriod) -> bool:
        robot = bool(period.pads[-1].max() > CONTACT_THRESHOLD)
        giver = bool(period.giver_pads[-1].max() > CONTACT_THRESHOLD)
        palm = bool(period.contacts[self.rows.palm, -1] > CONTACT_THRESHOLD)
        if robot or giver or palm:
            self._supported_height = period.object_height
        on_floor = bool((period.contacts[self.rows.floor] > CONTACT_THRESHOLD).any())
        below = period.object_height < self._supported_height - DROP_HEIGHT
        return on_floor or (not (robot or giver or palm) and below)

    def _received(self, period: ReceivePeriod, arm: ReceiveArmStatus) -> bool:
        robot = bool(period.pads[-1].min() > CONTACT_THRESHOLD)
        giver = bool(period.giver_pads[-1].max() > CONTACT_THRESHOLD)
        palm = bool(period.contacts[self.rows.palm, -1] > CONTACT_THRESHOLD)
        alone = robot and not giver and not palm and period.object_from_palm >= AWAY_DISTANCE
        if not (alone and arm.phase == "retract" and arm.at_rest):
            self._received_since = None
            return False
        if self._received_since is None:
            self._received_since = arm.time
        return arm.time - self._received_since >= HOLD_CONFIRM - 1e-9

    def _returned(self, period: ReceivePeriod) -> bool:
        holding = bool(period.giver_pads[-1].min() > GIVER_GRIPS)
        robot = bool(period.pads[-1].max() > CONTACT_THRESHOLD)
        return holding and not robot

    def outcome_at_time_limit(self) -> str:
        """The outcome of an episode a time limit cuts now: ``timeout`` unless decided."""
        return self.outcome or "timeout"

    def truth(self) -> ReceiveTruth:
        """The episode's ground truth so far."""
        t10, t90, peak = self.grip_rise()
        return ReceiveTruth(
            robot_touch_time=event_time(self.robot_touch),
            grip_onset_time=event_time(self.grip_onset),
            grip_t10_time=t10,
            grip_t90_time=t90,
            grip_peak=peak,
            giver_release_time=event_time(self.giver_release),
            hand_contact_time=event_time(self.hand_contact),
            collision_times=tuple(self.collision_times),
            collision_objects=tuple(self.collision_objects),
            tug_peak=self.tug_peak,
            tug_duration=self.tug_duration,
            retract_time=event_time(self.retract_time),
            robot_share=self.robot_share,
            object_weight=self.weight,
            outcome=self.outcome or "",
        )


def _first(times: FloatArray, mask: NDArray[np.bool_]) -> float | None:
    """The first time where ``mask`` holds, or None."""
    if not mask.any():
        return None
    return float(times[int(np.argmax(mask))])


__all__ = [
    "AWAY_DISTANCE",
    "HOLD_CONFIRM",
    "ReceiveArmStatus",
    "ReceiveJudge",
    "ReceivePeriod",
    "ReceiveTruth",
]
