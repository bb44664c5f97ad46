"""Scripted release policies for the hand-over envs, with stable-baselines3's ``predict``
signature.

Every policy here answers ``predict(observation, state=None, episode_start=None,
deterministic=False) -> (action, state)`` like an SB3 model, so the evaluation runner scores
scripted and learned policies with one function. They keep a little memory per episode
(a counter, a contact time); ``reset()`` clears it, and so does ``episode_start`` for the
matching entries of a batch.

Only :class:`OraclePolicy` reads ground truth, through an explicit :meth:`OraclePolicy.
observe_info` hook the runner calls with every ``info``; the others see the observation only.

After a release every policy here sends *continue*: the env itself brakes a moving arm on
release and retracts once the gripper has opened (the LAAS robot: "on grasp, open the
gripper; if still moving, stop, then retract along the same path"). After a stop for a
collision, the policy keeps the arm stopped, and may still release on a later grasp (the
partner who bumped the object may then take it).

What each policy reads, where and what it sends are those of the hand-over contract,
:mod:`handover_gym.envs.spaces`: ``obs[OBS.force_peak]``, ``obs[OBS.detector]`` (class
probabilities in :data:`~handover_gym.envs.spaces.DETECTOR_CLASSES` order), the
:class:`~handover_gym.envs.spaces.Action` values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from handover_gym.envs.spaces import (
    DETECTOR_CLASSES,
    GRAVITY,
    GRIPPER_MASS,
    OBS,
    OBS_SIZE,
    Action,
    happened,
    is_obstacle,
)
from handover_gym.policies.grip import binary_as_grip

#: Tolerance on time comparisons: the observation's clock is float32 (s).
_TIME_TOL = 1e-5
_REAL = (int, float, np.integer, np.floating)
#: Default load-share gate of :class:`DetectorTriggerPolicy`: hold the release until the
#: wrist has passed 75 % of the object's weight to the partner, above the most a weak grip
#: holds (:data:`handover_gym.envs.scenario.WEAK_GRIP_SHARE`); chosen on held-out seeds
#: (``docs/reports/policy-selection/README.md``).
LOAD_SHARE_GATE = 0.75
#: Default *grasp* and *collision* probability thresholds of :class:`DetectorTriggerPolicy`
#: (chosen on held-out seeds: ``docs/reports/policy-selection/README.md``).
GRASP_THRESHOLD = 0.6
COLLISION_THRESHOLD = 0.8
#: Default *grasp* streak of :class:`DetectorTriggerPolicy` (consecutive control periods).
GRASP_CONSECUTIVE = 4
#: Below this estimated object weight (N) the payload holds no object (the lightest object
#: weighs 5.2 N; an empty gripper's estimate is off by the bias, a few tenths of a newton).
_MIN_OBJECT_WEIGHT = 1.0


def _number(name: str, value: Any) -> float:
    """``value`` as a float; ``ValueError`` naming ``name`` unless it is a finite number."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, _REAL):
        raise ValueError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return float(value)


def _count(name: str, value: Any) -> int:
    """``value`` as an int >= 1; ``ValueError`` naming ``name`` otherwise."""
    if (
        isinstance(value, bool | np.bool_)
        or not isinstance(value, _REAL)
        or not math.isfinite(value)
        or int(value) != value
        or value < 1
    ):
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


def _flag(name: str, value: Any) -> bool:
    """``value`` as a bool (``True``/``False``, or 1/0); ``ValueError`` naming ``name``."""
    if isinstance(value, bool | np.bool_) or (isinstance(value, _REAL) and value in (0, 1)):
        return bool(value)
    raise ValueError(f"{name} must be true or false, got {value!r}")


def detector_call(probs: np.ndarray, grasp_threshold: float, collision_threshold: float) -> str:
    """The detector's call on one observation's probabilities: the likeliest class if its
    probability reaches its threshold (``collision_threshold`` for *collision*,
    ``grasp_threshold`` otherwise), else ``"noise"`` (also for an all-zero vector: no
    detector).

    >>> detector_call(np.array([0.1, 0.7, 0.2]), 0.6, 0.8)
    'grasp'
    >>> detector_call(np.array([0.7, 0.2, 0.1]), 0.6, 0.8)
    'noise'
    """
    winner = int(np.argmax(probs))
    label = DETECTOR_CLASSES[winner]
    bound = collision_threshold if label == "collision" else grasp_threshold
    if not (probs[winner] >= bound and probs.sum() > 0):
        return "noise"
    return label


def partner_share(obs: np.ndarray) -> Any:
    """Share of the object's weight the wrist no longer carries, from the observation alone.

    ``(payload_weight - held_load) / (payload_weight - GRIPPER_MASS g)``: the robot estimated
    the payload (gripper + object) at rest before the hand-over, knows its own gripper's mass,
    and reads the vertical load on the wrist. 0 while the robot carries the whole object, 1
    once the partner carries it; the arm's own accelerations and the sensor's noise and bias
    come through as they would on a real robot. NaN when the payload holds no object (after
    a release, the robot compensates for the gripper alone). One observation ``(29,)`` gives a
    float, a batch ``(n, 29)`` an array of ``n``.

    >>> obs = np.zeros(OBS_SIZE, dtype=np.float32)
    >>> obs[OBS.payload_weight], obs[OBS.held_load] = 13.0, 10.0
    >>> round(partner_share(obs), 3)  # 3 N of the 4.86 N object have gone to the partner
    0.618
    """
    o = np.asarray(obs, dtype=np.float64)
    payload = o[..., OBS.payload_weight][..., 0]
    object_weight = payload - GRIPPER_MASS * GRAVITY
    has_object = object_weight > _MIN_OBJECT_WEIGHT
    taken = payload - o[..., OBS.held_load][..., 0]
    share = np.divide(taken, object_weight, out=np.full_like(taken, np.nan), where=has_object)
    return float(share) if share.ndim == 0 else share


def _as_binary(action: Any) -> int:
    """One executed action as a binary :class:`~handover_gym.envs.spaces.Action`: itself,
    or a grip-commanding version's ``[arm, grip level]`` as the release (level 0), the stop or
    the retraction it commands, else *continue*."""
    values = np.asarray(action, dtype=np.int64).reshape(-1)
    if values.size == 1:
        return int(values[0])
    if values.size != 2:
        raise ValueError(f"an executed action is an Action or [arm, grip level], got {action!r}")
    if values[1] == 0:
        return int(Action.RELEASE)
    return int(values[0]) if values[0] in (Action.STOP, Action.RETRACT) else int(Action.CONTINUE)


class ScriptedPolicy:
    """Base class: per-episode memory, batching and the SB3 ``predict`` signature.

    Subclasses implement :meth:`_decide` for one observation and one memory dict.
    """

    #: Registry name (see :func:`handover_gym.policies.make_policy`).
    name: ClassVar[str] = "scripted"
    #: Whether the policy needs detector probabilities in its observation.
    needs_detector: ClassVar[bool] = False

    def __init__(self) -> None:
        self._memory: dict[int, dict[str, Any]] = {}

    # -- SB3 interface --------------------------------------------------------------------
    def reset(self) -> None:
        """Forget everything about the current episode(s)."""
        self._memory.clear()

    def env_kwargs(self) -> dict[str, Any]:
        """Env keyword arguments the policy relies on (the detector, for detector policies)."""
        return {"detector": None}

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """Choose the action(s) for one observation ``(29,)`` or a batch ``(n, 29)``; on a
        version that commands the grip (``(31,)``) the same decision as ``[arm, grip level]``
        (:func:`~handover_gym.policies.grip.binary_as_grip`).

        ``state`` is passed through unchanged (scripted policies keep their own memory);
        ``episode_start`` (bool per batch entry) clears the memory of the entries it flags.
        Returns an int64 array of shape ``()`` or ``(n,)`` and ``state``.
        """
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        batch = obs[None] if single else obs
        if batch.ndim != 2 or batch.shape[1] < OBS_SIZE:
            raise ValueError(
                f"{type(self).__name__}.predict: expected observations of shape "
                f"({OBS_SIZE},) or (n, {OBS_SIZE}), got {obs.shape}"
            )
        starts = (
            np.zeros(len(batch), dtype=bool)
            if episode_start is None
            else np.broadcast_to(np.asarray(episode_start, dtype=bool), (len(batch),))
        )
        actions = np.empty(len(batch), dtype=np.int64)
        for i, row in enumerate(batch):
            if starts[i]:
                self._memory.pop(i, None)
            memory = self._memory.setdefault(i, {})
            actions[i] = self._step(row, memory)
        if batch.shape[1] > OBS_SIZE:  # a grip-commanding version: hold, then let go
            grip = binary_as_grip(actions, batch[:, OBS.released.start] > 0.5)
            return (grip[0] if single else grip), state
        return (actions[0] if single else actions), state

    def executed(self, action: Any, index: int = 0) -> None:
        """Tell the policy which action the env executed after its last ``predict`` of batch
        entry ``index`` (a DAgger round executes the student's, not the teacher's).

        The latches (a release made, a stop held) then follow the executed action: without
        this, a teacher that labelled *release* latches it and labels *continue* ever after,
        while the student holds on (:func:`~handover_gym.evaluation.warm_start.
        collect_demonstrations`). The detector streaks count on, as they count
        observations. Acting alone, the policy never needs it (its action is executed).
        """
        memory = self._memory.get(index)
        if memory is None or "latches_before" not in memory:
            return
        release_time, stopped, now = memory.pop("latches_before")
        action = _as_binary(action)
        if release_time is None and action == Action.RELEASE:
            release_time = now
        memory["release_time"] = release_time
        memory["stopped"] = stopped or action == Action.STOP

    # -- helpers for subclasses -----------------------------------------------------------
    def _step(self, obs: np.ndarray, memory: dict[str, Any]) -> int:
        now = float(obs[OBS.time][0])
        memory["latches_before"] = (memory.get("release_time"), memory.get("stopped", False), now)
        if memory.get("release_time") is not None or obs[OBS.released][0] > 0.5:
            return Action.CONTINUE
        action = self._decide(obs, memory, now)
        if memory.get("stopped") and action in (Action.CONTINUE, Action.STOP):
            return Action.STOP  # a stop holds until a release
        if action == Action.RELEASE:
            memory["release_time"] = now
        elif action == Action.STOP:
            memory["stopped"] = True
        return action

    def _decide(self, obs: np.ndarray, memory: dict[str, Any], now: float) -> int:
        raise NotImplementedError

    def __repr__(self) -> str:
        params = ", ".join(f"{k}={v!r}" for k, v in self.params().items())
        return f"{type(self).__name__}({params})"

    def params(self) -> dict[str, Any]:
        """The constructor arguments, for result-file headers."""
        return {}


class DetectorTriggerPolicy(ScriptedPolicy):
    """The LAAS robot: release on a *grasp* decision, stop on a *collision* decision.

    Reads the detector's class probabilities (collision, grasp, noise) from the observation;
    the env must run a detector (``detector="wpt-rvm"`` by default). A class fires when it is
    the largest of the three and its probability is at least its threshold (``threshold`` for
    a grasp, ``collision_threshold`` for a collision), for ``consecutive`` (grasp) or
    ``collision_consecutive`` control periods in a row (one detector decision each at the
    paper's 50 Hz).

    The defaults (the streaks, :data:`GRASP_THRESHOLD`, :data:`COLLISION_THRESHOLD`, the 3 N
    contact gate and :data:`LOAD_SHARE_GATE`) were chosen for the bundled HandOver-v1 model on
    held-out seeds: how, and on which, is in ``docs/reports/policy-selection/README.md``.

    Parameters
    ----------
    threshold : float
        Minimum *grasp* probability, in (0, 1].
    collision_threshold : float
        Minimum *collision* probability, in (0, 1].
    consecutive : int
        Number of consecutive periods a *grasp* must hold before the release, >= 1.
    collision_consecutive : int
        Number of consecutive periods a *collision* must hold before the stop, >= 1. The
        detector is trained on windows that end at the impact and calls windows shifted by
        0.05 s or more noise, so a collision shows in one or two decisions: the default 1
        reacts at once (the paper's robot stopped on the first decision); a collision call
        only stops the arm, so a false one costs time, not the object.
    contact_force : float or None
        Ignore *grasp* decisions until the compensated force norm (``force_peak``) has once
        exceeded this (N): a grasp needs a contact, and the gate keeps free-motion
        transients from releasing the object. ``None`` trusts the detector alone (the
        paper's rule). *Collision* decisions are never gated.
    load_share : float or None
        Hold the release while the partner carries less than this share of the object's
        weight, as the wrist measures it (:func:`partner_share`), in (0, 1]: a *grasp*
        streak that has reached ``consecutive`` releases in the first period whose share
        passes. ``None`` trusts the detector alone. A weak grip slips once the partner's share
        reaches what it can hold, and before that its load transfer looks like a firm one's,
        so only a release past that share is safe from it.
    detector : str
        Detector the env should run (a bundled name or a model path).
    stop_on_collision : bool
        Stop the arm on a *collision* decision (the paper's behaviour).
    """

    name = "detector-trigger"
    needs_detector = True

    def __init__(
        self,
        threshold: float = GRASP_THRESHOLD,
        consecutive: int = GRASP_CONSECUTIVE,
        contact_force: float | None = 3.0,
        detector: str = "wpt-rvm",
        stop_on_collision: bool = True,
        collision_consecutive: int = 1,
        load_share: float | None = LOAD_SHARE_GATE,
        collision_threshold: float = COLLISION_THRESHOLD,
    ) -> None:
        super().__init__()
        load_share = None if load_share is None else _number("load_share", load_share)
        if load_share is not None and not 0.0 < load_share <= 1.0:
            raise ValueError(f"load_share must be in (0, 1] or None, got {load_share}")
        self.load_share = load_share
        contact_force = None if contact_force is None else _number("contact_force", contact_force)
        if contact_force is not None and contact_force <= 0:
            raise ValueError(f"contact_force must be > 0 N or None, got {contact_force}")
        self.contact_force = contact_force
        threshold = _number("threshold", threshold)
        if not 0.0 < threshold <= 1.0:
            raise ValueError(f"threshold must be in (0, 1], got {threshold}")
        collision_threshold = _number("collision_threshold", collision_threshold)
        if not 0.0 < collision_threshold <= 1.0:
            raise ValueError(f"collision_threshold must be in (0, 1], got {collision_threshold}")
        self.collision_threshold = collision_threshold
        if not isinstance(detector, str) or not detector:
            raise ValueError(f"detector must be a detector name or model path, got {detector!r}")
        self.threshold = threshold
        self.consecutive = _count("consecutive", consecutive)
        self.collision_consecutive = _count("collision_consecutive", collision_consecutive)
        self.detector = detector
        self.stop_on_collision = _flag("stop_on_collision", stop_on_collision)

    def env_kwargs(self) -> dict[str, Any]:
        return {"detector": self.detector}

    def params(self) -> dict[str, Any]:
        return {
            "threshold": self.threshold,
            "collision_threshold": self.collision_threshold,
            "consecutive": self.consecutive,
            "collision_consecutive": self.collision_consecutive,
            "contact_force": self.contact_force,
            "load_share": self.load_share,
            "detector": self.detector,
            "stop_on_collision": self.stop_on_collision,
        }

    def _decide(self, obs: np.ndarray, memory: dict[str, Any], now: float) -> int:
        if self.contact_force is None or obs[OBS.force_peak][0] > self.contact_force:
            memory["contact"] = True
        label = detector_call(obs[OBS.detector], self.threshold, self.collision_threshold)
        if label == "grasp" and not memory.get("contact"):
            label = "noise"
        if label != "noise" and label == memory.get("label"):
            memory["count"] += 1
        else:
            memory["label"], memory["count"] = label, 1
        needed = self.consecutive if label == "grasp" else self.collision_consecutive
        if label == "noise" or memory["count"] < needed:
            return Action.CONTINUE
        if label == "grasp":
            # the streak counts on; the release waits for the share (NaN never passes)
            gated = self.load_share is not None and not partner_share(obs) >= self.load_share
            return Action.CONTINUE if gated else Action.RELEASE
        return Action.STOP if self.stop_on_collision else Action.CONTINUE


class ForceThresholdPolicy(ScriptedPolicy):
    """Release when the load the gripper carries drops, or the force changes abruptly.

    The rule of thumb of real robot hand-overs: once the taker carries part of the weight,
    the vertical load on the wrist (``held_load``) falls below a fraction of the weight the
    robot believes it carries (``payload_weight``). Optionally, a jump of the compensated
    force norm (``force_peak``) beyond ``force_change`` also triggers (both for ``consecutive``
    periods).

    Parameters
    ----------
    load_fraction : float
        Release when ``held_load < load_fraction * payload_weight``, in (0, 1).
    force_change : float or None
        Release when the compensated force norm exceeds this (N); None disables the rule.
    consecutive : int
        Number of consecutive periods the condition must hold, >= 1.
    min_time : float
        Ignore the first ``min_time`` seconds (start-up transients), s.
    """

    name = "force-threshold"

    def __init__(
        self,
        load_fraction: float = 0.6,
        force_change: float | None = None,
        consecutive: int = 3,
        min_time: float = 0.1,
    ) -> None:
        super().__init__()
        load_fraction = _number("load_fraction", load_fraction)
        if not 0.0 < load_fraction < 1.0:
            raise ValueError(f"load_fraction must be in (0, 1), got {load_fraction}")
        force_change = None if force_change is None else _number("force_change", force_change)
        if force_change is not None and force_change <= 0:
            raise ValueError(f"force_change must be > 0 N or None, got {force_change}")
        self.load_fraction = load_fraction
        self.force_change = force_change
        self.consecutive = _count("consecutive", consecutive)
        self.min_time = _number("min_time", min_time)

    def params(self) -> dict[str, Any]:
        return {
            "load_fraction": self.load_fraction,
            "force_change": self.force_change,
            "consecutive": self.consecutive,
            "min_time": self.min_time,
        }

    def _decide(self, obs: np.ndarray, memory: dict[str, Any], now: float) -> int:
        if now < self.min_time:
            return Action.CONTINUE
        payload = float(obs[OBS.payload_weight][0])
        trigger = payload > 0 and obs[OBS.held_load][0] < self.load_fraction * payload
        if self.force_change is not None:
            trigger = trigger or obs[OBS.force_peak][0] > self.force_change
        memory["count"] = memory.get("count", 0) + 1 if trigger else 0
        return Action.RELEASE if memory["count"] >= self.consecutive else Action.CONTINUE


class FixedDelayPolicy(ScriptedPolicy):
    """Release a fixed time after the first contact, as seen in the force signal.

    First contact is the first period whose compensated force norm (``force_peak``) exceeds
    ``contact_force``; no ground truth is read. Whatever touched the object, the robot lets go
    ``delay`` seconds later: the naive baseline a detector must beat.

    Parameters
    ----------
    delay : float
        Time from the estimated first contact to the release (s), >= 0.
    contact_force : float
        Compensated force norm that counts as contact (N), > 0.
    """

    name = "fixed-delay"

    def __init__(self, delay: float = 0.5, contact_force: float = 3.0) -> None:
        super().__init__()
        self.delay = _number("delay", delay)
        if self.delay < 0:
            raise ValueError(f"delay must be >= 0 s, got {delay}")
        self.contact_force = _number("contact_force", contact_force)
        if self.contact_force <= 0:
            raise ValueError(f"contact_force must be > 0 N, got {contact_force}")

    def params(self) -> dict[str, Any]:
        return {"delay": self.delay, "contact_force": self.contact_force}

    def _decide(self, obs: np.ndarray, memory: dict[str, Any], now: float) -> int:
        if memory.get("contact_time") is None and obs[OBS.force_peak][0] > (self.contact_force):
            memory["contact_time"] = now
        contact = memory.get("contact_time")
        if contact is not None and now - contact >= self.delay - _TIME_TOL:
            return Action.RELEASE
        return Action.CONTINUE


class NeverReleasePolicy(ScriptedPolicy):
    """Never lets go and never stops: the floor (zero hand-overs by construction)."""

    name = "never-release"

    def _decide(self, obs: np.ndarray, memory: dict[str, Any], now: float) -> int:
        return Action.CONTINUE


class OraclePolicy(ScriptedPolicy):
    """Releases at the secure grasp and stops at a collision, from ground truth.

    **Upper bound, not a competitor.** This is the only policy that reads ``info["truth"]``
    (``secure_grasp_time``, ``collision_times``), through the explicit :meth:`observe_info`
    hook, which the evaluation runner calls after every ``reset`` and ``step``. It acts on the
    first period after the event, so its release delay is the env's control latency.

    Parameters
    ----------
    stop_on_collision : bool
        Stop the arm at the first ground-truth collision.
    """

    name = "oracle"
    #: Tells the runner to pass every ``info`` to :meth:`observe_info`.
    reads_truth: ClassVar[bool] = True

    def __init__(self, stop_on_collision: bool = True) -> None:
        super().__init__()
        self.stop_on_collision = _flag("stop_on_collision", stop_on_collision)
        self._truth: dict[str, Any] = {}

    def params(self) -> dict[str, Any]:
        return {"stop_on_collision": self.stop_on_collision}

    def reset(self) -> None:
        super().reset()
        self._truth = {}

    def observe_info(self, info: Mapping[str, Any]) -> None:
        """Take the ground truth of the latest ``reset``/``step`` info (single env only)."""
        self._truth = dict(info.get("truth", {}))

    def _decide(self, obs: np.ndarray, memory: dict[str, Any], now: float) -> int:
        hit = any(map(is_obstacle, self._truth.get("collision_objects", ())))
        if self.stop_on_collision and hit:
            return Action.STOP
        if happened(self._truth.get("secure_grasp_time")):
            return Action.RELEASE
        return Action.CONTINUE


#: Scripted policies by registry name.
SCRIPTED_POLICIES: dict[str, type[ScriptedPolicy]] = {
    cls.name: cls
    for cls in (
        DetectorTriggerPolicy,
        ForceThresholdPolicy,
        FixedDelayPolicy,
        NeverReleasePolicy,
        OraclePolicy,
    )
}
