"""The simulated human partner: reach, final approach, grasp, pull, give up, withdraw.

The partner's hand is a physical body on three force-limited prismatic servos and two
force-limited finger pads (``envs/assets/handover.xml``); this module only decides the servo
set-points. Decisions are taken at the control rate; set-points are interpolated at the
physics rate (minimum-jerk segments, Flash & Hogan 1985) so the hand moves smoothly.

Phases (``PartnerController.phase``): ``idle`` → ``reach`` → ``approach`` → (``close`` →
``hold`` → ``pull``) → ``withdraw`` → ``done``. On ``hold`` the partner takes the load: its
hand lifts with ``take_fraction`` of the object's weight, as a human taker does before the
giver lets go (the giver's release follows the taker's grip by about 0.3 s in the KTH
recording); ``bump`` skips the grasp, ``none`` stays
``idle``. A partner whose grasp is not answered (the robot does not let go, or the grip is too
weak to take the object) gives up after its patience: it opens its hand and withdraws.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from handover_gym.envs.calibration import grip_force, load_share
from handover_gym.envs.scenario import (
    FIRM_GRIP_SHARE,
    MAX_PEAK_GRIP,
    PARTNER_FRICTION,
    Scenario,
)
from handover_gym.trajectories.minimum_jerk import MinimumJerkPath

FloatArray = NDArray[np.float64]

#: Finger servo set-point when closed (m of travel; contact happens before, the force limit
#: then sets the grip force).
FINGER_CLOSED = 0.045
#: Distance the partner pulls the object towards itself (m).
PULL_DISTANCE = 0.25
#: Final approach duration at normal pace (s).
APPROACH_DURATION = 0.35
#: Calibrated partner (HandOver-v1): the fingers close with this force limit until they touch
#: (N per pad; a light closing motion, below the grip onset of 2 N of the KTH taker).
CLOSING_FORCE = 1.5
#: Calibrated partner: time constant of the partner's correction of its lifting force from
#: what it feels (s; people adjust load force within about 0.1 s: our stated choice, it makes
#: the simulated load transfer follow the commanded profile despite the arm's compliance).
LOAD_FEEDBACK_TIME = 0.1
#: A partner with a slip response (``Scenario.slip_response``): it counts a slip when the
#: object slides along its fingers faster than this (m/s, the object's height relative to
#: the hand; a design value, 1 cm/s, far above the creep of a held grip) ...
SLIP_SPEED = 0.01
#: ... and, after the scenario's latency, raises its grip over this time (s; Cole & Abbs
#: 1988: the responses to a load increase last 100-200 ms) ...
SLIP_RISE_S = 0.15
#: ... to what holds this multiple of the object's weight by friction (the lowest firm grasp,
#: :data:`~handover_gym.envs.scenario.FIRM_GRIP_SHARE`; capped at the peak a hand reaches,
#: :data:`~handover_gym.envs.scenario.MAX_PEAK_GRIP`).
SLIP_HOLD_SHARE = FIRM_GRIP_SHARE[0]
#: During the approach the hand re-targets when the handle moved more than this (m) ...
RETARGET_DISTANCE = 0.002
#: ... taking at least this long for the rest of the approach (s).
MIN_APPROACH_REMAINING = 0.1


class PartnerController:
    """Set-points of the partner's hand for one episode.

    Parameters
    ----------
    scenario
        The episode's scenario (behaviour, pace, forces, timing).
    rest
        World position of the hand's origin at rest (m).
    pregrasp
        World position of the hand's origin at the end of the reach (m).
    grasp_offset
        Hand origin minus the object's handle when the handle sits between the fingers (m).
    bump_offset
        Hand origin minus the handle for a bump: the palm pushes ``bump_depth`` into the object.
    take_lift
        How far above its current position the hand aims when taking the load (m): the hand's
        servo stiffness times this is the lifting force.
    lift_per_newton
        Calibrated partner only (``scenario.forces`` set): the hand's vertical set-point
        offset per newton of lifting force (m/N, the inverse of its servo stiffness).

    With ``scenario.forces`` (HandOver-v1) the grip and the load follow the partner's
    calibrated force profile from its first touch: the finger pads' force limit is
    :func:`~handover_gym.envs.calibration.grip_force` (scaled to the scenario's peak grip
    ``grasp_force``) and the hand lifts with :func:`~handover_gym.envs.calibration.load_share`
    of the object's weight, so the load moves to the partner as it does between people.
    """

    def __init__(
        self,
        scenario: Scenario,
        rest: FloatArray,
        pregrasp: FloatArray,
        grasp_offset: FloatArray,
        bump_offset: FloatArray,
        take_lift: float = 0.0,
        lift_per_newton: float = 0.0,
    ) -> None:
        self.scenario = scenario
        self.take_lift = float(take_lift)
        self.lift_per_newton = float(lift_per_newton)
        self.touch_time: float | None = None
        self._lift_correction = 0.0  # N, integrated from the felt load (calibrated partner)
        # (touch time, time, target lift) of the last sample setpoints() computed the lift at
        self._last_lift: tuple[float, float, float] | None = None
        self.rest = np.asarray(rest, dtype=float)
        self.pregrasp = np.asarray(pregrasp, dtype=float)
        self.grasp_offset = np.asarray(grasp_offset, dtype=float)
        self.bump_offset = np.asarray(bump_offset, dtype=float)
        self.pace = scenario.pace
        self.phase = "idle" if scenario.behaviour == "none" else "waiting"
        self.path = MinimumJerkPath(self.rest, self.rest, 0.0, 1e-3)
        self.finger_from = 0.0
        self.finger_to = 0.0
        self.finger_t0 = 0.0
        self.finger_duration = 1e-3
        self.closed_time: float | None = None
        self.gave_up = False
        self.phase_end = np.inf
        self._approach_offset = self.grasp_offset
        self.tighten_time: float | None = None  # a slip response starts raising the grip

    # ------------------------------------------------------------------ decisions
    def _move(self, t: float, goal: FloatArray, duration: float) -> None:
        """New minimum-jerk segment from the hand's current position and velocity."""
        self.path.retarget(t, goal, duration)

    def _fingers(self, t: float, target: float, duration: float) -> None:
        self.finger_from = self.finger_at(np.array([t]))[0]
        self.finger_to = target
        self.finger_t0 = t
        self.finger_duration = duration

    def finger_at(self, t: FloatArray) -> FloatArray:
        """Finger set-points (m) at times ``t`` (s): a linear move, held before and after."""
        t0, duration = self.finger_t0, self.finger_duration
        start, span = self.finger_from, self.finger_to - self.finger_from
        if t.size:
            # (t - t0) / duration is monotonic in t: when the earliest time is past the end
            # (or the latest before the start) every sample is clamped, and the value is the
            # one the formula below gives for a clamped sample
            if (float(t.min()) - t0) / duration >= 1.0:
                return np.full(t.shape, start + span * 1.0)
            if (float(t.max()) - t0) / duration <= 0.0:
                return np.full(t.shape, start + span * 0.0)
        s = np.minimum(np.maximum((t - t0) / duration, 0.0), 1.0)
        return start + span * s

    def _give_up(self, t: float) -> None:
        self.gave_up = True
        self._fingers(t, 0.0, 0.2)
        self._move(t, self.rest, 0.8 * self.pace)
        self.phase = "withdraw"
        self.phase_end = self.path.t_end

    def update(
        self, t: float, handle: FloatArray, secure_time: float | None, released: bool
    ) -> None:
        """Advance the phase machine at time ``t`` (s) given what the partner sees and feels.

        ``handle`` is the object's handle position (m, world); ``secure_time`` the time the
        partner's grip first could hold the object (None if not yet); ``released`` whether the
        robot has opened its gripper.
        """
        s = self.scenario
        behaviour = s.behaviour
        if self.phase == "idle":
            return
        if self.phase == "waiting" and t >= s.reach_start:
            self.phase = "reach"
            self._move(s.reach_start, self.pregrasp, s.reach_duration)
            self.phase_end = self.path.t_end
        elif self.phase == "reach" and t >= self.phase_end:
            self.phase = "approach"
            if behaviour == "bump":
                self._approach_offset = self.bump_offset
            else:
                self._approach_offset = self.grasp_offset + np.asarray(s.miss_offset)
            self._move(t, handle + self._approach_offset, APPROACH_DURATION * self.pace)
            self.phase_end = self.path.t_end + (0.12 if behaviour == "bump" else 0.0)
        elif self.phase == "approach" and t < self.path.t_end:
            # Visually guided final approach: follow the handle if it still moves.
            goal = handle + self._approach_offset
            gap = goal - self.path.goal
            if math.sqrt(float(gap.dot(gap))) > RETARGET_DISTANCE:  # np.linalg.norm's sum
                remaining = max(self.path.t_end - t, MIN_APPROACH_REMAINING)
                self._move(t, goal, remaining)
                self.phase_end = self.path.t_end + (0.12 if behaviour == "bump" else 0.0)
        elif self.phase == "approach" and t >= self.phase_end:
            if behaviour == "bump":
                self._move(t, self.rest, 0.8 * self.pace)
                self.phase = "withdraw"
                self.phase_end = self.path.t_end
            else:
                self.phase = "close"
                self._fingers(t + s.reaction_time, FINGER_CLOSED, s.close_duration)
                self.phase_end = t + s.reaction_time + s.close_duration
        elif self.phase == "close" and t >= self.phase_end:
            # Take the load: lift against the object (the robot still holds it).
            self.phase = "hold"
            self.closed_time = t
            here = self.path.position(t)
            self._move(t, here + np.array([0.0, 0.0, self.take_lift]), s.take_duration)
            self.phase_end = t + s.pull_delay
        elif self.phase == "hold" and t >= self.phase_end:
            self.phase = "pull"
            here = self.path.position(t)
            self._move(t, here + PULL_DISTANCE * np.asarray(s.pull_direction), self.pace)
            self.phase_end = self.path.t_end
        elif self.phase == "pull" and t >= self.phase_end and released:
            self.phase = "done"
        elif self.phase == "withdraw" and t >= self.phase_end:
            self.phase = "done"

        # Patience: an unanswered grasp ends with the partner giving up.
        if self.phase in ("hold", "pull") and not released and self.closed_time is not None:
            started = secure_time if secure_time is not None else self.closed_time
            if t >= started + s.patience:
                self._give_up(t)

    # ------------------------------------------------------------------ set-points
    def touched(self, t: float) -> None:
        """The partner's hand first touched the object at ``t`` (s): its force profile starts."""
        if self.touch_time is None:
            self.touch_time = float(t)

    def slipped(self, t: float) -> None:
        """The object slid in the partner's fingers at ``t`` (s): a partner with a slip
        response tightens its grip after the scenario's latency (once per episode)."""
        latency = self.scenario.slip_response
        if latency is not None and self.tighten_time is None and not self.gave_up:
            self.tighten_time = float(t) + latency

    def target_lift(self, times: FloatArray) -> FloatArray:
        """The upward force the calibrated partner means to apply to the object (N)."""
        forces = self.scenario.forces
        if forces is None or self.touch_time is None or self.gave_up:
            return np.zeros(times.shape)
        since_onset = times - self.touch_time - forces.contact_to_grip_s
        return load_share(since_onset, forces) * self.scenario.weight

    def feel_load(self, t: float, lift: float, dt: float) -> None:
        """Correct the lifting force from the load the partner feels at ``t`` (``lift`` N,
        upward), integrated over the control period ``dt`` (s)."""
        if self.scenario.forces is None or self.touch_time is None or self.gave_up:
            self._lift_correction = 0.0
            return
        last = self._last_lift
        if last is not None and last[0] == self.touch_time and last[1] == t:
            target = last[2]  # setpoints() computed it at this time (elementwise: the same)
        else:
            target = float(self.target_lift(np.array([t]))[0])
        error = target - lift
        self._lift_correction += error * dt / LOAD_FEEDBACK_TIME

    def setpoints(self, times: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Hand origin positions (n, 3, world) and finger set-points (n,) at ``times``."""
        hand = self.path.position(times)
        if self.scenario.forces is not None and self.touch_time is not None and not self.gave_up:
            target = self.target_lift(times)
            self._last_lift = (self.touch_time, float(times[-1]), float(target[-1]))
            lift = target + self._lift_correction
            hand[:, 2] += self.lift_per_newton * lift
        return hand, self.finger_at(times)

    def grip_limits(self, times: FloatArray) -> FloatArray | None:
        """Force limit of each finger pad (N) at ``times``; None for the scripted partner
        (HandOver-v0), whose limit is the constant ``grasp_force``."""
        s = self.scenario
        forces = s.forces
        if forces is None:
            return None
        if self.touch_time is None or self.gave_up:
            return np.full(times.shape, CLOSING_FORCE)
        since_onset = times - self.touch_time - forces.contact_to_grip_s
        shape = grip_force(since_onset, forces, 1.0) / forces.peak_grip_ratio
        limits = np.maximum(s.grasp_force * shape, CLOSING_FORCE)
        if self.tighten_time is None:
            return limits
        # the slip response: a linear rise to the grip that holds the weight with a margin
        tight = min(SLIP_HOLD_SHARE * s.weight / (2.0 * PARTNER_FRICTION), MAX_PEAK_GRIP)
        rise = np.clip((times - self.tighten_time) / SLIP_RISE_S, 0.0, 1.0)
        return limits + rise * np.maximum(tight - limits, 0.0)
