"""Online joint trajectory generation for the arm, over Ruckig.

:class:`JointTrajectoryGenerator` wraps a jerk-limited Ruckig instance (Berscheid & Kröger,
"Jerk-limited Real-time Trajectory Generation with Arbitrary Target States", RSS 2021) behind
a small typed class with the four behaviours the hand-over needs:

- **track** a moving joint target (position interface, re-planned whenever a new target
  arrives, fed the target's velocity and acceleration and aimed at where the target will be
  at the end of the period);
- **brake** to rest as fast as the braking limits allow (velocity interface, target velocity
  0), then **hold**; :meth:`~JointTrajectoryGenerator.predict_stop` says beforehand how long
  that takes and where the arm ends;
- **retract** to the start pose along the recorded joint path, in reverse (the path and its
  look-ahead target are a :class:`~handover_gym.trajectories.retract.RetractPath`);
- **idle** at rest (after :meth:`~JointTrajectoryGenerator.reset` and after a retract).

The hot path is :meth:`~JointTrajectoryGenerator.step`: one call per control period returns the
period's fine position setpoints (one per physics step, from ``Ruckig.update``), so the
position servos are updated at 1 kHz rather than every 20 ms (setpoints held for 20 ms cause a
±1 N ripple on the wrist force signal; see ``docs/design.md``, "Known pitfalls").

Ruckig's intermediate waypoints need its cloud service and are not used here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from itertools import chain
from typing import Any, Literal

import numpy as np
import ruckig
from numpy.typing import ArrayLike, NDArray

from handover_gym.trajectories._validation import (
    bound_vector,
    limit_vector,
    positive_float,
    state_vector,
)
from handover_gym.trajectories.limits import ArmLimits
from handover_gym.trajectories.retract import RetractPath
from handover_gym.trajectories.stopping import StopPrediction, predict_stop

__all__ = ["JointTrajectoryGenerator", "Mode"]

Mode = Literal["track", "brake", "hold", "retract", "idle"]
Limits = Sequence[float] | NDArray[np.float64]

_chain = chain.from_iterable
_WORKING = ruckig.Result.Working
_FINISHED = ruckig.Result.Finished
_POSITION = ruckig.ControlInterface.Position
_VELOCITY = ruckig.ControlInterface.Velocity

#: Velocity (rad/s) and acceleration (rad/s²) magnitudes below which the arm counts as at rest.
REST_VELOCITY_TOLERANCE = 1e-6
REST_ACCELERATION_TOLERANCE = 1e-5


def _check_options(
    dofs: int, dt: float, record_stride: int, **positive: float
) -> tuple[int, float]:
    """Check ``dofs``, ``dt``, ``record_stride`` and the positive scalar options."""
    if isinstance(dofs, bool) or not isinstance(dofs, int | np.integer) or dofs < 1:
        raise ValueError(f"dofs must be a positive integer, got {dofs!r}")
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be a finite time step > 0 in s, got {dt!r}")
    if isinstance(record_stride, bool) or not isinstance(record_stride, int) or record_stride < 1:
        raise ValueError(f"record_stride must be a positive integer, got {record_stride!r}")
    for name, value in positive.items():
        positive_float(name, value, "rad")
    return int(dofs), float(dt)


class JointTrajectoryGenerator:
    """Jerk-limited online trajectory generator for an arm's joints (Ruckig).

    Parameters
    ----------
    dofs : int
        Number of joints.
    max_velocity : sequence of float
        Per-joint velocity limit in rad/s (finite, > 0), length ``dofs``.
    max_acceleration : sequence of float
        Per-joint acceleration limit in rad/s² (finite, > 0), length ``dofs``: the tracking
        and retracting limit.
    max_jerk : sequence of float
        Per-joint jerk limit in rad/s³ (finite, > 0), length ``dofs``: the tracking and
        retracting limit.
    dt : float, default 0.001
        Fine step in s: the spacing of the setpoints :meth:`step` returns (the physics step).
    q_min, q_max : sequence of float, optional
        Joint position bounds in rad. Tracking targets are clipped to them, and the target's
        velocity is reduced near a bound so that the arm can stop before it
        (``|qd| <= sqrt(2 * max_acceleration * distance)``). ``reset`` rejects a pose outside.
    brake_acceleration, brake_jerk : sequence of float, optional
        Per-joint acceleration (rad/s²) and jerk (rad/s³) limits of a stop (:meth:`brake`, and
        the stop :meth:`retract` makes first when the arm moves). A real arm stops with its
        full deceleration and jerk, higher than the comfortable tracking limits (e.g.
        :data:`~handover_gym.trajectories.limits.PANDA`). Default: the tracking limits.
    record_spacing : float, default 1e-3
        Minimum joint-space distance (rad, Euclidean over all joints) between two recorded path
        points.
    record_stride : int, default 20
        Candidate path points are taken every ``record_stride`` fine steps (the last setpoint
        of each ``step(20)`` call with the defaults), and always at the end of a ``step`` call.
    retract_lookahead : float, default 0.2
        Look-ahead distance (rad, Euclidean, along the reversed path) of the moving target the
        retract follows. Smaller follows the path more closely but retracts more slowly (the
        arm cruises at roughly ``sqrt(2 a L)`` with ``a`` the acceleration limit).
    retract_tolerance : float, default 1e-3
        Where the path bends, the look-ahead is shortened so that the chord to the moving
        target misses the path by at most this (rad): ``L <= sqrt(8 tolerance r)`` for a bend
        of radius ``r``. The arm's actual deviation is a few times this.
    predict_target : bool, default True
        When tracking a moving target (non-zero ``target_qd`` or ``target_qdd``), aim at its
        state extrapolated to the end of the coming ``step(n)`` and arrive no earlier than
        then, so the arm meets a smoothly moving target instead of lagging it by about the
        re-planning time (see :meth:`track`).

    Raises
    ------
    ValueError
        If a limit is not finite and > 0 or has the wrong length, if ``dt`` is not finite and
        > 0, or if a bound or option is invalid. The message names the argument and value.

    Notes
    -----
    Use: ``reset(q0)`` once per episode, then each control period give at most one command
    (``track`` with the target's current state, ``brake`` or ``retract``) and call
    ``step(n)``: it returns the ``n`` position setpoints of the period, row ``i`` for physics
    step ``i`` (time ``t + (i + 1) dt``). Commands take effect at the next ``step``; repeating
    ``brake``/``retract`` or the same ``track`` target keeps the current plan. Each fine step
    is one ``Ruckig.update`` + ``OutputParameter.pass_to_input`` (Ruckig re-plans only when
    its input changed).

    While tracking or braking, the arm's joint path is recorded: one candidate point every
    ``record_stride`` fine steps and at the end of each ``step`` call, kept if it is at least
    ``record_spacing`` from the last kept point (``recorded_path``). :meth:`retract` brakes to
    rest first if needed, then follows the reversed recorded path back to the start pose,
    ending there exactly at rest (mode ``"idle"``).

    All motion respects the velocity limits and the active acceleration and jerk limits
    (tracking ones, or braking ones during a stop); Ruckig plans every segment.

    Examples
    --------
    >>> gen = JointTrajectoryGenerator(2, [1.0, 1.0], [5.0, 5.0], [50.0, 50.0])
    >>> gen.reset(np.zeros(2))
    >>> gen.track(np.array([0.1, -0.1]))
    >>> gen.step(20).shape
    (20, 2)
    >>> gen.mode
    'track'
    """

    def __init__(
        self,
        dofs: int,
        max_velocity: Limits,
        max_acceleration: Limits,
        max_jerk: Limits,
        *,
        dt: float = 0.001,
        q_min: Limits | None = None,
        q_max: Limits | None = None,
        brake_acceleration: Limits | None = None,
        brake_jerk: Limits | None = None,
        record_spacing: float = 1e-3,
        record_stride: int = 20,
        retract_lookahead: float = 0.2,
        retract_tolerance: float = 1e-3,
        predict_target: bool = True,
    ) -> None:
        dofs, dt = _check_options(
            dofs,
            dt,
            record_stride,
            record_spacing=record_spacing,
            retract_lookahead=retract_lookahead,
            retract_tolerance=retract_tolerance,
        )
        vmax = limit_vector("max_velocity", max_velocity, dofs)
        amax = limit_vector("max_acceleration", max_acceleration, dofs)
        jmax = limit_vector("max_jerk", max_jerk, dofs)
        self._brake_amax = (
            amax
            if brake_acceleration is None
            else limit_vector("brake_acceleration", brake_acceleration, dofs)
        )
        self._brake_jmax = (
            jmax if brake_jerk is None else limit_vector("brake_jerk", brake_jerk, dofs)
        )
        lo = bound_vector("q_min", q_min, dofs, -math.inf)
        hi = bound_vector("q_max", q_max, dofs, math.inf)
        if not (lo < hi).all():
            i = int(np.flatnonzero(~(lo < hi))[0])
            raise ValueError(
                f"q_min[{i}] = {float(lo[i])!r} must be < q_max[{i}] = {float(hi[i])!r}"
            )
        self._dofs, self._dt = dofs, dt
        self._vmax, self._amax, self._jmax = vmax, amax, jmax
        # Switching limits re-plans, so it happens only when the braking limits differ.
        self._distinct_brake = not (
            np.array_equal(self._brake_amax, amax) and np.array_equal(self._brake_jmax, jmax)
        )
        self._braking_limits = False
        self._q_min, self._q_max = lo, hi
        self._bounded = bool(np.isfinite(lo).any() or np.isfinite(hi).any())
        self._lo: list[float] = lo.tolist()
        self._hi: list[float] = hi.tolist()
        self._vmax_list: list[float] = vmax.tolist()
        self._amax_list: list[float] = amax.tolist()
        self._predict = bool(predict_target)
        start = np.clip(np.zeros(dofs), lo, hi).tolist()
        self._route = RetractPath(
            start,
            spacing=record_spacing,
            stride=record_stride,
            lookahead=retract_lookahead,
            tolerance=retract_tolerance,
        )
        self._build_ruckig()
        self.reset(start)

    @classmethod
    def from_limits(
        cls,
        limits: ArmLimits,
        *,
        braking: ArmLimits | None = None,
        dt: float = 0.001,
        **kwargs: Any,
    ) -> JointTrajectoryGenerator:
        """Build a generator from an arm's :class:`~handover_gym.trajectories.limits.ArmLimits`.

        Parameters
        ----------
        limits : ArmLimits
            Tracking limits and joint position range (``q_min``, ``q_max``).
        braking : ArmLimits, optional
            Limits whose acceleration and jerk a stop uses (e.g. the datasheet's, when
            ``limits`` is a scaled-down copy); default: ``limits``.
        dt : float, default 0.001
            Fine step in s.
        **kwargs
            Further keyword arguments of the constructor (``record_spacing``, ...).

        Examples
        --------
        >>> from handover_gym.trajectories.limits import PANDA
        >>> comfortable = PANDA.scaled(acceleration=0.2)
        >>> gen = JointTrajectoryGenerator.from_limits(comfortable, braking=PANDA)
        >>> gen.brake_acceleration.tolist()[:2], gen.max_acceleration.tolist()[:2]
        ([15.0, 7.5], [3.0, 1.5])
        """
        brake = braking if braking is not None else limits
        if brake.dofs != limits.dofs:
            raise ValueError(
                f"braking has {brake.dofs} joints but limits has {limits.dofs} ({brake.name!r} "
                f"vs {limits.name!r})"
            )
        return cls(
            limits.dofs,
            limits.max_velocity,
            limits.max_acceleration,
            limits.max_jerk,
            dt=dt,
            q_min=limits.q_min,
            q_max=limits.q_max,
            brake_acceleration=brake.max_acceleration,
            brake_jerk=brake.max_jerk,
            **kwargs,
        )

    # ------------------------------------------------------------------ set-up and state

    def _build_ruckig(self) -> None:
        dofs = self._dofs
        self._otg = ruckig.Ruckig(dofs, self._dt)
        self._inp = ruckig.InputParameter(dofs)
        self._out = ruckig.OutputParameter(dofs)
        self._inp.max_velocity = self._vmax.tolist()
        self._inp.max_acceleration = self._active_amax().tolist()
        self._inp.max_jerk = self._active_jmax().tolist()
        self._zeros = [0.0] * dofs

    def _active_amax(self) -> NDArray[np.float64]:
        return self._brake_amax if self._braking_limits else self._amax

    def _active_jmax(self) -> NDArray[np.float64]:
        return self._brake_jmax if self._braking_limits else self._jmax

    def _use_braking_limits(self, braking: bool) -> None:
        """Switch Ruckig between the tracking and the braking limits (a re-plan if changed)."""
        if not self._distinct_brake or braking == self._braking_limits:
            return
        self._braking_limits = braking
        self._inp.max_acceleration = self._active_amax().tolist()
        self._inp.max_jerk = self._active_jmax().tolist()
        self._dirty = True

    def reset(self, q: ArrayLike) -> None:
        """Put the arm at rest at ``q`` (rad); clear the recorded path; ``q`` is the start pose.

        Parameters
        ----------
        q : array_like, shape (dofs,)
            Joint positions in rad, finite and inside ``[q_min, q_max]``.

        Raises
        ------
        ValueError
            If ``q`` has the wrong shape, is not finite, or lies outside the joint bounds.
        """
        qa = state_vector("q", q, self._dofs)
        if self._bounded and ((qa < self._q_min).any() or (qa > self._q_max).any()):
            i = int(np.flatnonzero((qa < self._q_min) | (qa > self._q_max))[0])
            raise ValueError(
                f"q[{i}] = {float(qa[i])!r} is outside [q_min, q_max] = "
                f"[{float(self._q_min[i])!r}, {float(self._q_max[i])!r}]"
            )
        zeros = self._zeros
        self._p: list[float] = qa.tolist()
        self._v: list[float] = list(zeros)
        self._a: list[float] = list(zeros)
        self._route.reset(self._p)
        self._fine_steps = 0
        self._mode: Mode = "idle"
        self._use_braking_limits(False)
        # Ruckig input: current state = rest at q, target = q.
        inp = self._inp
        inp.control_interface = _POSITION
        inp.current_position = self._p
        inp.current_velocity = zeros
        inp.current_acceleration = zeros
        inp.target_position = self._p
        inp.target_velocity = zeros
        inp.target_acceleration = zeros
        inp.minimum_duration = None
        self._otg.reset()
        self._dirty = True  # a re-plan is needed before the next update
        self._raw_target: tuple[list[float], ...] | None = None
        self._clip_key: tuple[bytes | None, ...] | None = None  # the last track's inputs
        self._clip_memo: tuple[list[float], list[float], list[float]] = ([], [], [])
        self._predict_target = False
        self._k = 0  # fine steps since the last plan
        self._plan_state: tuple[list[float], list[float], list[float]] | None = None
        self._retract_braking = False

    def _check_list(self, name: str, value: ArrayLike) -> list[float]:
        """Check a joint vector and return it as a list (the cheap path for ``track``)."""
        if type(value) is np.ndarray and value.shape == (self._dofs,):
            lst: list[float] = value.tolist()
        else:
            lst = state_vector(name, value, self._dofs).tolist()
        # A NaN or inf entry makes the sum non-finite; an overflowing sum is re-checked.
        if not math.isfinite(sum(lst)):
            lst = state_vector(name, value, self._dofs).tolist()
        return lst

    # ------------------------------------------------------------------ properties

    @property
    def dofs(self) -> int:
        """Number of joints."""
        return self._dofs

    @property
    def dt(self) -> float:
        """Fine step in s (spacing of the setpoints returned by :meth:`step`)."""
        return self._dt

    @property
    def max_velocity(self) -> NDArray[np.float64]:
        """Velocity limits in rad/s (copy)."""
        return self._vmax.copy()

    @property
    def max_acceleration(self) -> NDArray[np.float64]:
        """Tracking acceleration limits in rad/s² (copy)."""
        return self._amax.copy()

    @property
    def max_jerk(self) -> NDArray[np.float64]:
        """Tracking jerk limits in rad/s³ (copy)."""
        return self._jmax.copy()

    @property
    def brake_acceleration(self) -> NDArray[np.float64]:
        """Acceleration limits of a stop in rad/s² (copy)."""
        return self._brake_amax.copy()

    @property
    def brake_jerk(self) -> NDArray[np.float64]:
        """Jerk limits of a stop in rad/s³ (copy)."""
        return self._brake_jmax.copy()

    @property
    def mode(self) -> Mode:
        """Current behaviour: ``"track"``, ``"brake"``, ``"hold"``, ``"retract"`` or ``"idle"``.

        ``"hold"`` is at rest after a brake; ``"idle"`` is at rest at the start pose after
        :meth:`reset` or after a finished retract.
        """
        return self._mode

    @property
    def position(self) -> NDArray[np.float64]:
        """Joint positions in rad after the last :meth:`step` (the last setpoint)."""
        return np.array(self._p)

    @property
    def velocity(self) -> NDArray[np.float64]:
        """Joint velocities in rad/s after the last :meth:`step`."""
        return np.array(self._v)

    @property
    def acceleration(self) -> NDArray[np.float64]:
        """Joint accelerations in rad/s² after the last :meth:`step`."""
        return np.array(self._a)

    @property
    def is_at_rest(self) -> bool:
        """Whether the velocity and acceleration are (numerically) zero."""
        return (
            max(map(abs, self._v)) <= REST_VELOCITY_TOLERANCE
            and max(map(abs, self._a)) <= REST_ACCELERATION_TOLERANCE
        )

    @property
    def start_position(self) -> NDArray[np.float64]:
        """The start pose in rad (the ``q`` of the last :meth:`reset`)."""
        return np.array(self._route.start)

    @property
    def recorded_path(self) -> NDArray[np.float64]:
        """The recorded joint path in rad, shape (m, dofs), from the start pose onwards (copy).

        During a retract, the points already travelled back over are removed.
        """
        return np.array(self._route.points)

    @property
    def time_to_target(self) -> float:
        """Time in s left on the current Ruckig plan (0 when idle, holding or not yet planned).

        While braking this is the time until rest, as Ruckig predicts from the limits.
        """
        if self._mode in ("idle", "hold") or self._dirty:
            return 0.0
        return max(0.0, self._out.trajectory.duration - self._out.time)

    def predict_stop(self) -> StopPrediction:
        """Predict the stop :meth:`brake` would make now, with the braking limits (Ruckig).

        Returns
        -------
        StopPrediction
            Time to rest in s, signed joint travel in rad and the rest pose in rad, from the
            state after the last :meth:`step`. Braking now reaches rest after
            ``ceil(time / dt)`` fine steps, at ``position``.

        Raises
        ------
        ValueError
            If Ruckig rejects the state or the braking limits (the message names them).
        """
        return predict_stop(
            self._p, self._v, self._a, self._vmax, self._brake_amax, self._brake_jmax
        )

    # ------------------------------------------------------------------ commands

    def track(
        self,
        target_q: ArrayLike,
        target_qd: ArrayLike | None = None,
        target_qdd: ArrayLike | None = None,
    ) -> None:
        """Follow a (moving) joint target; call once per control period with the latest target.

        Ruckig re-plans (at the next :meth:`step`) from the current state to reach
        ``(target_q, target_qd, target_qdd)`` time-optimally; after reaching it the plan
        continues at ``target_qd`` (and ``target_qdd``): a prediction of where the target goes
        until the next call. A call with the same target as the last one keeps the plan.

        Parameters
        ----------
        target_q : array_like, shape (dofs,)
            Target joint positions in rad; clipped to ``[q_min, q_max]``.
        target_qd : array_like, shape (dofs,), optional
            Target joint velocities in rad/s (default 0); clipped to ``±max_velocity`` and, near
            a joint bound, to what can stop before it (``sqrt(2 max_acceleration distance)``).
        target_qdd : array_like, shape (dofs,), optional
            Target joint accelerations in rad/s² (default 0); clipped to
            ``±max_acceleration``. Feeding it reduces the lag on curved target motions a lot
            (with stiff jerk limits) but the prediction then keeps accelerating: only use it
            when ``track`` is called every period.

        Raises
        ------
        ValueError
            If an argument has the wrong shape or is not finite.
        """
        key = self._target_key(target_q, target_qd, target_qdd)
        if key is not None and key == self._clip_key:  # the inputs of the last call
            target = self._clip_memo
        else:
            target = self._clip_target(target_q, target_qd, target_qdd)
            self._clip_key, self._clip_memo = key, target
        if self._mode == "track" and self._raw_target == target:
            return  # same target: keep the current plan
        q_list, qd_list, qdd_list = target
        self._mode = "track"
        self._retract_braking = False
        self._use_braking_limits(False)
        self._raw_target = target
        self._predict_target = self._predict and (any(qd_list) or any(qdd_list))
        inp = self._inp
        inp.control_interface = _POSITION
        inp.target_position = q_list
        inp.target_velocity = qd_list
        inp.target_acceleration = qdd_list
        inp.minimum_duration = None
        self._dirty = True

    def _target_key(
        self, target_q: ArrayLike, target_qd: ArrayLike | None, target_qdd: ArrayLike | None
    ) -> tuple[bytes | None, ...] | None:
        """The bytes of a target given as float arrays of shape (dofs,) (None otherwise):
        :meth:`_clip_target` depends on nothing else (the bounds and tracking limits are
        fixed), so equal bytes give the result of the last call again."""
        shape = (self._dofs,)
        key: list[bytes | None] = []
        for value in (target_q, target_qd, target_qdd):
            if value is None:
                key.append(None)
            elif type(value) is np.ndarray and value.dtype == np.float64 and value.shape == shape:
                key.append(value.tobytes())
            else:
                return None
        return tuple(key)

    def _clip_target(
        self, target_q: ArrayLike, target_qd: ArrayLike | None, target_qdd: ArrayLike | None
    ) -> tuple[list[float], list[float], list[float]]:
        """Check a tracking target and clip it to the bounds and the tracking limits."""
        q_list = self._check_list("target_q", target_q)
        if self._bounded:
            q_list = [
                min(max(x, lo), hi) for x, lo, hi in zip(q_list, self._lo, self._hi, strict=True)
            ]
        if target_qd is None:
            qd_list = self._zeros
        else:
            qd_list = [
                min(max(v, -vm), vm)
                for v, vm in zip(
                    self._check_list("target_qd", target_qd), self._vmax_list, strict=True
                )
            ]
            if self._bounded:
                qd_list = self._cap_near_bounds(q_list, qd_list)
        if target_qdd is None:
            qdd_list = self._zeros
        else:
            qdd_list = [
                min(max(a, -am), am)
                for a, am in zip(
                    self._check_list("target_qdd", target_qdd), self._amax_list, strict=True
                )
            ]
        return q_list, qd_list, qdd_list

    def brake(self) -> None:
        """Stop as fast as the braking limits allow (target velocity 0), then hold.

        The stop uses ``brake_acceleration`` and ``brake_jerk``; :meth:`predict_stop` gives its
        duration and travel beforehand. Calling it again while braking or holding changes
        nothing.
        """
        if self._mode in ("brake", "hold"):
            return
        self._retract_braking = False
        if self.is_at_rest:
            self._hold_here()
            return
        self._mode = "brake"
        self._stop_target()

    def retract(self) -> None:
        """Go back to the start pose along the recorded joint path, in reverse.

        If the arm is moving, it brakes to rest first, with the braking limits (the braking
        motion is recorded, so it is retraced too). The reversed path is then followed, with
        the tracking limits, by letting Ruckig track a target that moves along it ahead of the
        arm (``retract_lookahead``, shortened in bends, see ``retract_tolerance``) with zero
        target velocity; each control period the arm is projected on the path and the target
        moves on. The last target is the start pose itself, so the retract ends there exactly,
        at rest, after which the mode is ``"idle"`` and the recorded path is just the start
        pose. Calling it again while retracting changes nothing; ``track`` or ``brake``
        interrupt it (the path points already travelled back over are dropped, so a later
        retract still ends at the start pose).
        """
        if self._mode == "retract":
            return
        self._mode = "retract"
        self._route.cancel()
        if self.is_at_rest:
            self._retract_braking = False
            self._begin_retract()
        else:
            self._retract_braking = True
            self._stop_target()

    # ------------------------------------------------------------------ internals

    def _cap_near_bounds(self, q: list[float], qd: list[float]) -> list[float]:
        """Limit velocities towards a bound to what can stop before it: sqrt(2 a d)."""
        out = []
        for x, v, lo, hi, a in zip(q, qd, self._lo, self._hi, self._amax_list, strict=True):
            if v > 0.0:
                v = min(v, math.sqrt(2.0 * a * max(hi - x, 0.0)))
            elif v < 0.0:
                v = max(v, -math.sqrt(2.0 * a * max(x - lo, 0.0)))
            out.append(v)
        return out

    def _set_target(
        self, interface: ruckig.ControlInterface, q: list[float] | None, qd: list[float]
    ) -> None:
        """Set Ruckig's target; mark a re-plan if anything changed."""
        inp = self._inp
        changed = inp.control_interface != interface
        if changed:
            inp.control_interface = interface
        if q is not None and (changed or inp.target_position != q):
            inp.target_position = q
            changed = True
        if changed or inp.target_velocity != qd:
            inp.target_velocity = qd
            changed = True
        if inp.target_acceleration != self._zeros:
            inp.target_acceleration = self._zeros
            changed = True
        if inp.minimum_duration is not None:
            inp.minimum_duration = None
            changed = True
        if changed:
            self._dirty = True

    def _stop_target(self) -> None:
        """Aim at rest (velocity interface, target velocity 0) with the braking limits."""
        self._use_braking_limits(True)
        self._set_target(_VELOCITY, None, self._zeros)

    def _hold_here(self) -> None:
        self._mode = "hold"
        self._v = list(self._zeros)
        self._a = list(self._zeros)

    def _begin_retract(self) -> None:
        """At rest: build the reversed path and aim at its first look-ahead target."""
        self._use_braking_limits(False)
        self._route.begin(self._p)
        self._retract_target()

    def _retract_target(self) -> None:
        """Project the arm on the reversed path and move the look-ahead target."""
        if self._route.final:
            return
        target, _ = self._route.target(self._p)
        self._set_target(_POSITION, target, self._zeros)

    def _ruckig_failed(self, err: Exception | None, result: Any = None) -> ValueError:
        inp = self._inp
        what = f"ruckig raised {err}" if err is not None else f"ruckig returned {result}"
        return ValueError(
            f"trajectory generation failed ({' '.join(what.split())}) in mode {self._mode!r} "
            f"with current_position={list(inp.current_position)}, "
            f"current_velocity={list(inp.current_velocity)}, "
            f"target_position={list(inp.target_position)}, "
            f"target_velocity={list(inp.target_velocity)}, "
            f"max_velocity={self._vmax.tolist()}, "
            f"max_acceleration={self._active_amax().tolist()}, "
            f"max_jerk={self._active_jmax().tolist()}"
            + (" (braking limits)" if self._braking_limits else "")
        )

    def _load_state(self, n: int) -> None:
        """Copy the current state into Ruckig's input; aim at a moving target's future state.

        When tracking a moving target with ``predict_target``, the target state handed to
        :meth:`track` (the target *now*) is extrapolated to the end of this ``step(n)`` call,
        ``L = n dt`` later (``q + qd L + qdd L² / 2``, ``qd + qdd L``), and Ruckig is asked to
        get there no earlier than ``L`` (its ``minimum_duration``). Where feasible the arm then
        meets the target exactly at the end of the period instead of lagging it.
        """
        inp = self._inp
        inp.current_position = self._p
        inp.current_velocity = self._v
        inp.current_acceleration = self._a
        if self._mode != "track" or not self._predict_target or self._raw_target is None:
            return
        lead = n * self._dt
        half = 0.5 * lead
        q, qd, qdd = self._raw_target
        qp = [x + lead * (v + half * a) for x, v, a in zip(q, qd, qdd, strict=True)]
        vp = [
            min(max(v + lead * a, -vm), vm)
            for v, a, vm in zip(qd, qdd, self._vmax_list, strict=True)
        ]
        if self._bounded:
            qp = [min(max(x, lo), hi) for x, lo, hi in zip(qp, self._lo, self._hi, strict=True)]
            vp = self._cap_near_bounds(qp, vp)
        inp.target_position = qp
        inp.target_velocity = vp
        inp.minimum_duration = lead

    def _update(self, n: int) -> tuple[list[list[float]], bool]:
        """``n`` fine steps with ``Ruckig.update``; returns positions and finished."""
        inp, out = self._inp, self._out
        if self._dirty:
            self._load_state(n)
            self._otg.reset()  # re-plan from this state
            self._plan_state = (self._p, self._v, self._a)
            self._k = 0
        update = self._otg.update
        pass_to_input = out.pass_to_input
        rows = []
        result = _WORKING
        try:
            for _ in range(n):
                result = update(inp, out)
                if result != _WORKING and result != _FINISHED:
                    raise self._ruckig_failed(None, result)
                pass_to_input(inp)
                rows.append(out.new_position)
        except ruckig.RuckigError as err:
            raise self._ruckig_failed(err) from err
        self._dirty = False
        self._k += n
        self._p = out.new_position
        self._v = out.new_velocity
        self._a = out.new_acceleration
        return rows, result == _FINISHED

    # ------------------------------------------------------------------ hot path

    def step(self, n: int = 20) -> NDArray[np.float64]:
        """Advance ``n`` fine steps of ``dt`` and return their position setpoints.

        Parameters
        ----------
        n : int, default 20
            Number of fine steps (e.g. the physics steps of one control period).

        Returns
        -------
        ndarray, shape (n, dofs)
            Joint position setpoints in rad at times ``t + dt, ..., t + n * dt``; row ``i`` is
            meant for physics step ``i`` of the period. ``position``, ``velocity`` and
            ``acceleration`` then give the state at the last row.

        Raises
        ------
        ValueError
            If ``n`` < 1, or if Ruckig rejects the input (its ``RuckigError`` is converted; the
            message names the offending value and the full input).
        """
        if n < 1:
            raise ValueError(f"n must be a positive number of fine steps, got {n!r}")
        mode = self._mode
        if mode == "idle" or mode == "hold":
            self._fine_steps += n
            return np.tile(np.array(self._p), (n, 1))
        if mode == "retract" and not self._retract_braking:
            self._retract_target()
        rows, finished = self._update(n)
        if mode == "retract":
            self._after_retract_step(rows, finished)
        else:
            self._route.record(rows, self._fine_steps)
            if mode == "brake" and finished:
                self._hold_here()
        self._fine_steps += n
        return np.fromiter(_chain(rows), np.float64, n * self._dofs).reshape(n, self._dofs)

    def _after_retract_step(self, rows: list[list[float]], finished: bool) -> None:
        """Record the stop before a retract; start retracing at rest; end idle at the start."""
        if self._retract_braking:
            self._route.record(rows, self._fine_steps)
            if finished:
                self._retract_braking = False
                self._v = list(self._zeros)
                self._a = list(self._zeros)
                self._begin_retract()
        elif finished and self._route.final:
            self._p = list(self._route.start)
            self._v = list(self._zeros)
            self._a = list(self._zeros)
            self._route.finish()
            self._mode = "idle"

    # ------------------------------------------------------------------ pickling

    def __getstate__(self) -> dict[str, Any]:
        state = {k: v for k, v in self.__dict__.items() if k not in ("_otg", "_inp", "_out")}
        inp = self._inp
        state["_inp_state"] = {
            "control_interface": int(inp.control_interface == _VELOCITY),
            "target_position": list(inp.target_position),
            "target_velocity": list(inp.target_velocity),
            "target_acceleration": list(inp.target_acceleration),
            "minimum_duration": inp.minimum_duration,
        }
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        inp_state = state.pop("_inp_state")
        self.__dict__.update(state)
        self._build_ruckig()  # with the limits that were active
        inp = self._inp
        inp.control_interface = _VELOCITY if inp_state["control_interface"] else _POSITION
        inp.target_position = inp_state["target_position"]
        inp.target_velocity = inp_state["target_velocity"]
        inp.target_acceleration = inp_state["target_acceleration"]
        inp.minimum_duration = inp_state["minimum_duration"]
        inp.current_position = self._p
        inp.current_velocity = self._v
        inp.current_acceleration = self._a
        if self._plan_state is None or self._dirty:
            self._dirty = True
            return
        # Rebuild the exact plan from the state it was computed from (Ruckig is deterministic)
        # by replaying the fine steps taken on it so far.
        inp.current_position, inp.current_velocity, inp.current_acceleration = self._plan_state
        out, update = self._out, self._otg.update
        for _ in range(self._k):
            update(inp, out)
            out.pass_to_input(inp)
