"""The giver of Receive-v0: the partner's hand brings the object and lets go of it.

The same physical hand as HandOver's partner (``envs/assets/handover.xml``: three
force-limited prismatic servos, two force-limited finger pads); this module decides its
set-points. The hand starts at rest with the object between its pads, reaches the exchange
point with a minimum-jerk path at the scenario's pace, and presents it there. Its grip and
its release are calibrated to the KTH giver, every figure measured by
:func:`~handover_gym.envs.calibration.measure_kth` (``docs/calibration.md``):

- **grip over weight**: the holding grip per pad is the profile's steady grip
  (:meth:`~handover_gym.envs.calibration.PartnerForceProfile.hold_force_n`, centred on the
  KTH ratio), at most :data:`~handover_gym.envs.scenario.MAX_PEAK_GRIP`;
- **release start**: the KTH giver's grip starts falling ``giver_decline_s -
  taker_contact_s`` after the taker's first touch (0 s on the sample: the release starts at
  the touch, Controzzi et al. 2018); here, after the robot's pads first press more than
  :data:`~handover_gym.envs.calibration.CONTACT_THRESHOLD_N`;
- **release duration**: the grip falls to zero over ``giver_release_ramp_s`` (a smooth
  step), but never below what the load it still feels needs (:data:`GRIP_MARGIN` times the
  friction grip of that load: givers regulate grip to load plus a margin, Chan et al. 2012);
- **load transfer**: the hand lowers its lift along the KTH load-share curve
  (:func:`~handover_gym.envs.calibration.load_share` of the scenario's profile), so the load
  moves to the robot if the robot holds;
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
    KthMeasurements,
    load_share,
    measure_kth,
)
from handover_gym.envs.receive_scenario import ReceiveScenario
from handover_gym.envs.scenario import MAX_PEAK_GRIP, grip_capacity
from handover_gym.trajectories.minimum_jerk import MinimumJerkPath

FloatArray = NDArray[np.float64]

#: The giver's grip never falls below this multiple of the friction grip the load it feels
#: needs until it lets go (our stated margin; Chan et al. 2012 report grip = load + margin).
GRIP_MARGIN = 1.5
#: The giver's fingers open in this long once it lets go (s; as the partner's in HandOver).
OPEN_DURATION = 0.2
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
        self.hold = float(min(self.forces.hold_force_n(self.weight), MAX_PEAK_GRIP))
        kth = kth_giver()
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

    # ------------------------------------------------------------------ decisions
    def update(self, t: float, robot_touch: float | None, felt_lift: float) -> None:
        """Advance the phase machine at ``t`` (s): ``robot_touch`` the time the robot's pads
        first pressed more than 1 N (None: not yet), ``felt_lift`` the upward force the hand
        puts on the object (N, the period's last sample)."""
        base = self.scenario.base
        self._felt = float(felt_lift)
        if robot_touch is not None and self.touch_time is None:
            self.touch_time = float(robot_touch)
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
            self.phase = "release"
            self.release_start = touch + self.release_delay
        elif s.giver == "early_release" and touch is not None and t >= touch + s.early_let_go:
            self._let_go(t, EARLY_OPEN_S)
        elif s.giver in ("withdraws", "never_releases"):
            wait = s.withdraw_after if s.giver == "withdraws" else self.forces.give_up_s
            start = touch if touch is not None else self.arrival_time
            if start is not None and t >= start + wait:
                self._withdraw(t)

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
            return np.full(times.shape, self.hold)
        u = np.clip((times - self.release_start) / self.release_ramp, 0.0, 1.0)
        ramp = self.hold * (1.0 - u * u * u * (10.0 - 15.0 * u + 6.0 * u * u))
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


__all__ = ["GRIP_MARGIN", "GiverController", "kth_giver"]
