"""The giver of Receive-v0: the partner's hand brings the object and lets go of it.

The same physical hand as HandOver's partner (``envs/assets/handover.xml``: three
force-limited prismatic servos, two force-limited finger pads); this module decides its
set-points. The hand starts at rest with the object between its pads, reaches the exchange
point with a minimum-jerk path at the scenario's pace, and presents it there. Its grip and
its release are calibrated to the KTH giver, every figure measured by
:func:`~handover_gym.envs.calibration.measure_kth` (``docs/calibration.md``):

- **grip over weight**: the holding grip per pad is the KTH giver's, 2.35 times the weight
  (``KthMeasurements.giver_hold_ratio``), spread as the scenario's profile spreads the
  taker's (:meth:`~handover_gym.envs.calibration.PartnerForceProfile.hold_force_n` scaled by
  the giver's ratio over the profile's centre), at most
  :data:`~handover_gym.envs.scenario.MAX_PEAK_GRIP`;
- **release start**: the KTH giver's grip is :data:`~handover_gym.envs.calibration.
  GIVER_DECLINE_DROP_N` below its hold ``giver_decline_s - taker_contact_s`` after the
  taker's first touch (0 s on the sample: the giver anticipates the touch it sees coming and
  lets its grip fall as it happens, Controzzi et al. 2018); here the release starts at the
  robot's first touch (its pads first pressing more than
  :data:`~handover_gym.envs.calibration.CONTACT_THRESHOLD_N`, read at the end of the control
  period it falls in) and the grip drops by that 2 N within :data:`DECLINE_S`;
- **release duration**: the grip then falls linearly from 2 N below its hold to the KTH
  criterion (2 N) in ``giver_release_ramp_s`` (0.392 s) and on to zero at the same rate,
  but never below what the load it still feels needs (:data:`GRIP_MARGIN` times the friction
  grip of that load: givers regulate grip to load plus a margin, Chan et al. 2012);
- **load transfer**: the hand lowers its lift along the KTH load-share curve
  (:func:`~handover_gym.envs.calibration.load_share` of the scenario's profile), so the load
  moves to the robot if the robot holds;
- **slip response**: while it holds (before its release, or a giver that never lets go), a
  giver whose object moved more than :data:`SLIP_DISTANCE` relative to its hand since its
  grip was last set tightens, after :data:`SLIP_LATENCY_S`, by :data:`SLIP_GRIP_GAIN` over
  :data:`~handover_gym.envs.partner.SLIP_RISE_S` (Johansson & Westling 1984: a slip raises
  the grip to a new, higher level; Cole & Abbs 1988: 60-90 ms latency); the KTH ratio is a
  vertical baton's, and an object held off its centre of mass turns in that grip until the
  giver tightens;
- **letting go**: once the robot carries ``giver_release_share`` of the weight (what the hand
  no longer feels), the hand opens, then withdraws.

Behaviours (:data:`~handover_gym.envs.receive_spaces.GIVERS`): ``releases`` as above;
``early_release`` opens ``early_let_go`` s after the robot's first touch whatever the robot
carries; ``never_releases`` keeps its grip and lift, and takes the object back after its
patience (the profile's ``give_up_s``); ``withdraws`` takes it back ``withdraw_after`` s after
the robot's first touch (or after arriving, untouched). Phases (:attr:`GiverController.phase`):
``waiting`` -> ``reach`` -> ``present`` -> (``release`` -> ``let_go``) -> ``withdraw`` ->
``done``.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import NDArray

from handover_gym.envs.calibration import (
    GIVER_DECLINE_DROP_N,
    GRIP_THRESHOLD_N,
    KTH_PROFILE,
    KthMeasurements,
    load_share,
    measure_kth,
)
from handover_gym.envs.partner import SLIP_RISE_S
from handover_gym.envs.receive_scenario import ReceiveScenario
from handover_gym.envs.scenario import MAX_PEAK_GRIP, grip_capacity
from handover_gym.trajectories.minimum_jerk import MinimumJerkPath

FloatArray = NDArray[np.float64]

#: The giver's grip never falls below this multiple of the friction grip the load it feels
#: needs until it lets go (our stated margin; Chan et al. 2012 report grip = load + margin).
GRIP_MARGIN = 1.5
#: The giver's fingers open in this long once it lets go (s; as the partner's in HandOver).
OPEN_DURATION = 0.2
#: The giver's grip falls by the KTH decline's 2 N in this long once its release starts (s;
#: a design value: the KTH giver's grip is 2 N below its hold at the taker's first touch, so
#: the fall is quick and the threshold crossing lands within a period of the touch).
DECLINE_S = 0.01
#: A holding giver counts a slip when the object moved this far relative to its hand since
#: its grip was last set (m; a design value: a few millimetres, far above a held grip's creep
#: over a hand-over, ~0.05 mm/s, and within what skin afferents signal, Johansson & Westling
#: 1984) ...
SLIP_DISTANCE = 0.002
#: ... and its grip starts rising this long after (s; the middle of Cole & Abbs 1988's
#: 60-90 ms grip response to a load change) ...
SLIP_LATENCY_S = 0.075
#: ... by this factor (a design value), at most :data:`~handover_gym.envs.scenario.MAX_PEAK_GRIP`,
#: over :data:`~handover_gym.envs.partner.SLIP_RISE_S`.
SLIP_GRIP_GAIN = 1.5
#: An early giver's grip falls to zero in this long (s; a hand simply opening).
EARLY_OPEN_S = 0.05
#: After letting go the giver waits this long before withdrawing its hand (s; our choice).
WITHDRAW_PAUSE = 0.2
#: Finger servo set-point while holding (m of travel; the force limit sets the grip).
FINGER_CLOSED = 0.045


@functools.lru_cache(maxsize=1)
def kth_giver() -> KthMeasurements:
    """The KTH sample's measured figures (read once)."""
    return measure_kth()


class GiverController:
    """Set-points of the giver's hand for one Receive episode.

    Parameters
    ----------
    scenario : ReceiveScenario
        The episode's scenario.
    rest : array (3,)
        World position of the hand's origin at rest, holding the object (m).
    exchange : array (3,)
        World position of the hand's origin when it presents the object (m).
    lift_per_newton : float
        The hand's vertical set-point offset per newton of lift (m/N: the inverse of its
        servo's stiffness).
    """

    def __init__(
        self,
        scenario: ReceiveScenario,
        rest: FloatArray,
        exchange: FloatArray,
        lift_per_newton: float,
    ) -> None:
        self.scenario = scenario
        base = scenario.base
        assert base.forces is not None  # ReceiveScenario checks it
        self.forces = base.forces
        self.weight = base.weight
        kth = kth_giver()
        giver_scale = kth.giver_hold_ratio / KTH_PROFILE.hold_force_n(1.0)
        self.hold = float(min(giver_scale * self.forces.hold_force_n(self.weight), MAX_PEAK_GRIP))
        self.release_delay = float(kth.giver_decline_s - kth.taker_contact_s)
        self.release_ramp = float(kth.giver_release_ramp_s)
        self.release_share = float(kth.giver_release_share)
        self.rest = np.asarray(rest, dtype=float)
        self.exchange = np.asarray(exchange, dtype=float)
        self.lift_per_newton = float(lift_per_newton)
        self.path = MinimumJerkPath(self.rest, self.rest, 0.0, 1e-3)
        self.phase = "waiting"
        self.arrival_time: float | None = None
        self.touch_time: float | None = None
        self.release_start: float | None = None
        self.let_go_time: float | None = None
        self._let_go_grip = self.hold  # the grip limit when it let go
        self._open_time = OPEN_DURATION
        self._felt = self.weight  # the load the hand feels (N, upward), last period
        self._phase_end = math.inf
        self.slips: list[float] = []  # when each slip response started raising the grip (s)
        self._tighten: tuple[float, float, float] | None = None  # (start, from, to) of a rise

    # ------------------------------------------------------------------ decisions
    def update(self, t: float, robot_touch: float | None, felt_lift: float) -> None:
        """Advance the phase machine at ``t`` (s): ``robot_touch`` the time the robot's pads
        first pressed more than 1 N (None: not yet), ``felt_lift`` the upward force the hand
        puts on the object (N, the period's last sample)."""
        base = self.scenario.base
        self._felt = float(felt_lift)
        if robot_touch is not None and self.touch_time is None:
            self.touch_time = float(robot_touch)
        if self._tighten is not None and t >= self._tighten[0] + SLIP_RISE_S:
            self.hold, self._tighten = self._tighten[2], None
        if self.phase == "waiting" and t >= base.reach_start:
            self.phase = "reach"
            self.path.retarget(base.reach_start, self.exchange, base.reach_duration)
            self._phase_end = self.path.t_end
        elif self.phase == "reach" and t >= self._phase_end:
            self.phase = "present"
            self.arrival_time = t
        if self.phase == "present":
            self._present(t)
        elif self.phase == "release":
            carried = 1.0 - self._felt / self.weight
            if carried >= self.release_share:
                self._let_go(t, OPEN_DURATION)
        elif self.phase == "let_go" and t >= self._phase_end:
            self._withdraw(t)
        elif self.phase == "withdraw" and t >= self._phase_end:
            self.phase = "done"

    def _present(self, t: float) -> None:
        """Presenting: start the behaviour's move once its moment has come."""
        s = self.scenario
        touch = self.touch_time
        if s.giver == "releases" and touch is not None and t >= touch + self.release_delay:
            self.hold = float(self._holds(np.array([t]))[0])
            self._tighten = None
            self.phase = "release"
            self.release_start = touch + self.release_delay
        elif s.giver == "early_release" and touch is not None and t >= touch + s.early_let_go:
            self._let_go(t, EARLY_OPEN_S)
        elif s.giver in ("withdraws", "never_releases"):
            wait = s.withdraw_after if s.giver == "withdraws" else self.forces.give_up_s
            start = touch if touch is not None else self.arrival_time
            if start is not None and t >= start + wait:
                self._withdraw(t)

    @property
    def gripping(self) -> bool:
        """Whether the giver holds with its steady grip (before its release and letting go):
        the phases its slip response watches."""
        return self.phase in ("waiting", "reach", "present") and self.let_go_time is None

    def slipped(self, t: float) -> None:
        """The object moved :data:`SLIP_DISTANCE` in the holding hand at ``t`` (s): the grip
        rises by :data:`SLIP_GRIP_GAIN` after :data:`SLIP_LATENCY_S` (ignored while a rise is
        under way or once the release has started)."""
        if not self.gripping or self._tighten is not None or self.hold >= MAX_PEAK_GRIP:
            return
        start = float(t) + SLIP_LATENCY_S
        self._tighten = (start, self.hold, min(SLIP_GRIP_GAIN * self.hold, MAX_PEAK_GRIP))
        self.slips.append(start)

    def _holds(self, times: FloatArray) -> FloatArray:
        """The steady grip (N per pad) at ``times``, a slip response's rise included."""
        if self._tighten is None:
            return np.full(times.shape, self.hold)
        start, low, high = self._tighten
        return low + (high - low) * np.clip((times - start) / SLIP_RISE_S, 0.0, 1.0)

    def _let_go(self, t: float, duration: float) -> None:
        self._let_go_grip = float(self.grip_limits(np.array([t]))[0])
        self.phase = "let_go"
        self.let_go_time = t
        self._open_time = duration
        self._phase_end = t + duration + WITHDRAW_PAUSE

    def _withdraw(self, t: float) -> None:
        self.path.retarget(t, self.rest, 0.8 * self.scenario.base.pace)
        self.phase = "withdraw"
        self._phase_end = self.path.t_end

    # ------------------------------------------------------------------ set-points
    def _carried_share(self, times: FloatArray) -> FloatArray:
        """The share of the weight the giver means to have handed over at ``times``."""
        if self.phase not in ("release", "let_go") or self.release_start is None:
            return np.zeros(times.shape)
        onset = self.release_start + self.forces.contact_to_grip_s
        return load_share(times - onset, self.forces)

    def grip_limits(self, times: FloatArray) -> FloatArray:
        """Force limit of each finger pad (N) at ``times``."""
        if self.phase == "let_go" and self.let_go_time is not None:
            fall = np.clip((times - self.let_go_time) / self._open_time, 0.0, 1.0)
            return np.asarray(self._let_go_grip * (1.0 - fall))
        if self.phase in ("withdraw", "done") and self.let_go_time is not None:
            return np.zeros(times.shape)
        if self.phase != "release" or self.release_start is None:
            return self._holds(times)
        since = times - self.release_start
        drop = GIVER_DECLINE_DROP_N * np.clip(since / DECLINE_S, 0.0, 1.0)
        rate = max(self.hold - GIVER_DECLINE_DROP_N - GRIP_THRESHOLD_N, 0.0) / self.release_ramp
        ramp = np.clip(self.hold - drop - rate * np.clip(since - DECLINE_S, 0.0, None), 0.0, None)
        floor = GRIP_MARGIN * self._felt / grip_capacity(1.0)
        return np.maximum(ramp, min(floor, self.hold))

    def setpoints(self, times: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Hand origin positions (n, 3, world) and finger set-points (n,) at ``times``: the
        hand lifts with the weight it still means to carry (fed forward through its servo's
        stiffness)."""
        hand = self.path.position(times)
        if self.let_go_time is None:
            lift = self.weight * (1.0 - self._carried_share(times))
            hand[:, 2] += self.lift_per_newton * lift
            return hand, np.full(times.shape, FINGER_CLOSED)
        opening = np.clip((times - self.let_go_time) / OPEN_DURATION, 0.0, 1.0)
        return hand, FINGER_CLOSED * (1.0 - opening)

    @property
    def holding(self) -> bool:
        """Whether the giver still means to hold the object (it has not let go)."""
        return self.let_go_time is None


__all__ = [
    "DECLINE_S",
    "GRIP_MARGIN",
    "SLIP_DISTANCE",
    "SLIP_GRIP_GAIN",
    "SLIP_LATENCY_S",
    "GiverController",
    "kth_giver",
]
