"""``handover_gym/HandOver-v0``: reactive robot-to-human hand-over with a wrist F/T sensor."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, SupportsFloat, cast

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from handover_gym.envs.env_base import (
    SceneEnv,
    SimulationUnstable,
    checked_frame_skip,
    episode_scenario,
    own_detector,
)
from handover_gym.envs.gripper import GripDriver, GripperSpec
from handover_gym.envs.handover_scene import (
    CONTACT_NAMES,
    GRIPPER_CLOSED,
    GRIPPER_OPEN,
    HOME_Q,
    STANDOFF,
    PeriodRecord,
    SceneOptions,
)
from handover_gym.envs.judge import (
    COLLISION_DEADLINE,
    CONTACT_THRESHOLD,
    ArmStatus,
    ContactIndex,
    EpisodeJudge,
    PeriodPhysics,
)
from handover_gym.envs.partner import SLIP_SPEED, PartnerController
from handover_gym.envs.scenario import Scenario, ScenarioDistribution, draw_scenario
from handover_gym.envs.sensor import SensorSpec
from handover_gym.envs.spaces import (
    GRAVITY,
    GRIP_LADDER_N,
    HOLD_LEVEL,
    OBS,
    OBS_GRIP_COMMAND,
    OBS_GRIP_MEASURED,
    PHASES,
    PROBE_DEPTH,
    PROBE_TIME,
    Action,
    ArmCommand,
    action_space,
    check_arm_and_level,
    event_time,
    grip_action_space,
    is_success,
    observation_space,
    saturation_bounds,
)
from handover_gym.envs.wrench import einsum, inertial_wrench
from handover_gym.envs.wrist import STATIC_WINDOW, EstimatedWrist
from handover_gym.trajectories import ArmLimits

FloatArray = NDArray[np.float64]

#: The arm stops following the hand once the hand is this close to the handle (m): the
#: partner does the last centimetres (humans complete the grasp; Strabala et al. 2013).
ENGAGE_DISTANCE = 0.22
#: Physics time given to the grip to settle before an episode starts (s).
SETTLE_TIME = 0.05
#: Reachable box for the pinch point (m, world).
WORKSPACE_LOW = np.array([0.50, -0.25, 0.85])
WORKSPACE_HIGH = np.array([0.80, 0.25, 1.40])
#: Release -> retract pause, so the gripper opens clear of the object first (s).
RETRACT_AFTER_RELEASE = 0.3
#: The force penalty counts the period's peak compensated force beyond this (N).
FORCE_FREE = 20.0
#: Distance between the finger pads when the finger joints are at zero (m).
GRIPPER_SPAN = 0.094
#: How far the gripper's fingers back off through the pads' compliance before the grip force
#: is gone (m; silicone fingertip pads compress about a millimetre or two under a grip of
#: tens of newtons: our assumption, no datasheet gives it).
PAD_COMPLIANCE = 0.0015
#: The largest control period (physics steps): the static window measured before an episode
#: (100 ms at 1 kHz) must hold one period.
MAX_FRAME_SKIP = 100
#: The largest reward weight (a weight of 1e308 makes the rewards infinite).
MAX_WEIGHT = 1e6
#: Noise is drawn in blocks of this many control periods (the stream does not depend on it).
NOISE_BLOCK_STEPS = 500


@dataclass(frozen=True)
class HandOverVersion:
    """A version of the hand-over world: the frozen configuration :class:`HandOverEnv` is
    built with. Each option is independent of the others; the defaults are HandOver-v0's.

    The registration passes the version by name (``version="v1"``); ``gym.make(...,
    version=...)`` takes a name, a :class:`HandOverVersion` or its :meth:`to_dict`, so a suite
    or a study can play a changed world from JSON (the runner records it in the results
    header).

    Attributes
    ----------
    name : str
        ``"v0"``, ``"v1"``, or the name of a changed configuration (reports show it).
    scene : SceneOptions
        Changes to the fixed MJCF (free obstacles, compliant partner hand).
    calibrated_partner : bool
        The partner's grip and load transfer follow a force profile drawn from the cited
        distributions of :mod:`handover_gym.envs.calibration`.
    gripper_speed : float or None
        Opening speed of each finger on a release (m/s); None opens in one physics step.
    brake_limits : ArmLimits or None
        Joint acceleration and jerk limits of a stop (a real arm's); None brakes with the
        tracking limits.
    sensor : SensorSpec or None
        The wrist sensor model (anti-aliasing, quantisation, saturation) with compensation
        from an estimated payload and estimated motion; None: the simulator's exact wrench
        and motion, compensated with the exact payload.
    gripper : GripperSpec or None
        A force-controlled gripper whose grip force the policy commands (the action becomes
        ``MultiDiscrete([4, 12])``: the arm and a grip level, and the observation gains the
        commanded and the measured grip); None: the binary release of ``Discrete(4)``. Its
        finger speed replaces ``gripper_speed``; its servo and force limit go into the scene
        (``SceneOptions.gripper_kp``, ``gripper_force``).

    Examples
    --------
    >>> v = HandOverVersion(name="slow-gripper", gripper_speed=0.02)
    >>> HandOverVersion.from_dict(v.to_dict()) == v
    True
    """

    name: str = "v0"
    scene: SceneOptions = field(default_factory=SceneOptions)
    calibrated_partner: bool = False
    gripper_speed: float | None = None
    brake_limits: ArmLimits | None = None
    sensor: SensorSpec | None = None
    gripper: GripperSpec | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"version name must be a non-empty str, got {self.name!r}")
        for name, value, kind in (
            ("scene", self.scene, SceneOptions),
            ("brake_limits", self.brake_limits, ArmLimits),
            ("sensor", self.sensor, SensorSpec),
            ("gripper", self.gripper, GripperSpec),
        ):
            if value is not None and not isinstance(value, kind):
                raise TypeError(f"{name} must be a {kind.__name__}, got {type(value).__name__}")
        if not isinstance(self.calibrated_partner, bool):
            raise TypeError(f"calibrated_partner must be a bool, got {self.calibrated_partner!r}")
        speed = self.gripper_speed
        if speed is not None and (
            isinstance(speed, bool)
            or not isinstance(speed, int | float)
            or not math.isfinite(speed)
            or not 0 < speed <= 1.0
        ):
            raise ValueError(f"gripper_speed must be None or in (0, 1] m/s, got {speed!r}")

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able dict (:meth:`from_dict` rebuilds the same version)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> HandOverVersion:
        """The version a :meth:`to_dict` dict describes (lists read as tuples); unknown or
        missing keys are a ValueError that names them."""
        if not isinstance(data, Mapping):
            raise TypeError(f"a version must be a dict, got {type(data).__name__}")
        _check_keys("version", data, cls)
        parts: dict[str, Any] = dict(data)
        for key, kind in (
            ("scene", SceneOptions),
            ("brake_limits", ArmLimits),
            ("sensor", SensorSpec),
            ("gripper", GripperSpec),
        ):
            value = parts.get(key)
            if value is not None:
                if not isinstance(value, Mapping):
                    raise TypeError(f"version {key} must be a dict or null, got {value!r}")
                _check_keys(f"version {key}", value, kind)
                parts[key] = kind(**{k: _tuples(v) for k, v in value.items()})
        return cls(**parts)


def _check_keys(where: str, data: Mapping[str, Any], kind: type) -> None:
    """Unknown keys, and missing keys without a default, are a ValueError (a key added to a
    configuration later takes its default in an older dict)."""
    fields = dataclasses.fields(kind)
    names = {f.name for f in fields}
    required = {
        f.name
        for f in fields
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    }
    unknown, missing = sorted(set(data) - names), sorted(required - set(data))
    if unknown or missing:
        raise ValueError(f"{where}: unknown keys {unknown}, missing keys {missing}")


def _tuples(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


V0 = HandOverVersion()


def resolve_version(version: HandOverVersion | Mapping[str, Any] | str) -> HandOverVersion:
    """The configuration ``version`` names: ``"v0"`` / ``"v1"``, a :class:`HandOverVersion`,
    or its :meth:`~HandOverVersion.to_dict`."""
    if isinstance(version, HandOverVersion):
        return version
    if isinstance(version, str):
        from handover_gym.envs.handover_v0 import V0 as v0
        from handover_gym.envs.handover_v1 import V1 as v1
        from handover_gym.envs.handover_v2 import V2 as v2
        from handover_gym.envs.handover_v2 import V2_DRIVER as v2_driver

        known = {"v0": v0, "v1": v1, "v2": v2, "v2-driver-15hz": v2_driver}
        if version not in known:
            raise ValueError(f"version must be one of {sorted(known)}, got {version!r}")
        return known[version]
    if isinstance(version, Mapping):
        return HandOverVersion.from_dict(version)
    raise TypeError(
        f"version must be a name, a HandOverVersion or a dict, got {type(version).__name__}"
    )


class HandOverEnv(SceneEnv[NDArray[np.float32], np.int64]):
    """Robot-to-human hand-over with a wrist force/torque sensor (MuJoCo, Ruckig).

    ## Description
    A 7-DoF arm (Panda kinematics) holds the LAAS instrumented object ("Bidule", 0.529 kg,
    0-2 bronze rings of 0.227 kg, four orientations) in a parallel-jaw gripper behind a
    6-axis wrist force/torque sensor. A simulated partner reaches for it at a slow, normal or
    fast pace and grasps it firmly, grasps it weakly (cannot hold the weight), misses it,
    bumps it, or does not come; the carried object may hit a table, bottle or box on the way.
    The arm tracks an exchange point attached to the partner's hand with online trajectory
    generation (Ruckig, stepped at 1 kHz) and inverse kinematics at the control rate, until
    the hand is within 0.22 m of the object; it then completes its move to the last target and
    presents the object there while the partner completes the grasp (phase ``hold``). The
    policy only decides when to release, stop or retract. After a release the arm brakes if
    still moving, then retracts along its recorded path.

    This class is the machinery every version shares; a version is the frozen
    :class:`HandOverVersion` passed as ``version`` (the registration passes it by name). Each
    version's world is described on its own page: :mod:`handover_gym.envs.handover_v0` (the
    first, uncalibrated world) and :mod:`handover_gym.envs.handover_v1` (calibrated to people,
    real robots and a real wrist sensor). The sections below hold for every version.

    ## Action Space
    ``Discrete(4)``:

    | action | meaning |
    | --- | --- |
    | 0 | continue (track the exchange point, or keep doing what was commanded) |
    | 1 | release: open the gripper (then brake and retract automatically) |
    | 2 | stop: brake the arm to rest and keep holding (latched) |
    | 3 | retract: return to the start pose along the recorded path, holding the object |

    ## Observation Space
    ``Box(29,)`` float32. Wrench components are in the sensor frame after inertial
    compensation (contact wrench, paper eq. 3-4) and include sensor noise. Values are clipped
    to the bounds below (the sensor saturates; torques at ±50 N·m inside the ±1000 range).

    | index | name | meaning | unit | min | max |
    | --- | --- | --- | --- | --- | --- |
    | 0-5 | wrench | compensated wrench (Fx Fy Fz Tx Ty Tz), last sample | N, N·m | -1000 | 1000 |
    | 6-11 | wrench_mean | compensated wrench, mean over the period | N, N·m | -1000 | 1000 |
    | 12 | force_peak | max compensated force norm over the period | N | 0 | 1732.0508 |
    | 13 | torque_peak | max compensated torque norm over the period | N·m | 0 | 86.60254 |
    | 14 | held_load | raw sensor force along world up, mean over the period | N | -1000 | 1000 |
    | 15 | payload_weight | weight the robot believes it carries (gripper + object) | N | 0 | 100 |
    | 16 | gripper_opening | distance between the finger pads | m | 0 | 0.2 |
    | 17-20 | phase | one-hot arm phase: track, hold, stop, retract | - | 0 | 1 |
    | 21 | released | 1 once the gripper was told to open | - | 0 | 1 |
    | 22-24 | hand_rel | partner palm minus gripper pinch point, world frame | m | -3 | 3 |
    | 25 | time | time since reset | s | 0 | 100 |
    | 26-28 | detector | p(collision), p(grasp), p(noise); 0 without a detector | - | 0 | 1 |

    ## Rewards
    ``reward = reward_outcome + reward_delay + reward_force`` (each also in ``info``):

    - ``reward_outcome``: ``outcome_weight`` × (+1 if the outcome is the episode's success,
      -1 otherwise) on the step that ends the episode (none on a time-limit truncation).
      Success is the benchmark's one rule (:func:`~handover_gym.envs.spaces.is_success`):
      ``collision_handled`` once an obstacle was hit, else ``handed_over`` for a firm grasp
      and ``kept`` for every other behaviour.
    - ``reward_delay``: ``-delay_weight`` × the control period (s) on every step that ends
      with the partner's grip secure (``info["truth"]["secure_grasp_time"]`` set), able to
      hold the weight at the period's last sample, and the gripper not told to open.
    - ``reward_force``: ``-force_weight`` × the period's peak compensated force beyond 20 N
      (N).

    ## Starting State
    Arm at ``HOME_Q`` holding the object (grip settled for 0.05 s before the episode starts;
    the payload's weight is fed forward to the arm joints like a real arm controller with a
    configured load); the partner's hand at rest about 0.35 m in front of the exchange point;
    everything else drawn from the :class:`~handover_gym.envs.scenario.Scenario` that
    :func:`~handover_gym.envs.scenario.draw_scenario` draws from ``self.np_random`` (or given
    as ``options={"scenario": ...}``).

    ## Episode End
    Termination with ``info["outcome"]``, decided by :class:`~handover_gym.envs.judge.
    EpisodeJudge` (one of :data:`~handover_gym.envs.spaces.OUTCOMES`):

    - ``handed_over``: the robot released, the partner finished its pull and its grip holds
      the weight;
    - ``dropped``: the object is on the floor, or out of both hands and 10 cm below where a
      hand last held it;
    - ``timeout``: the partner's grip was secure but the robot never let go (the partner gave
      up after its patience, or left);
    - ``kept``: there never was a secure grasp and the robot still holds the object when the
      partner has left (or, with no partner, 3 s after its planned reach start);
    - ``collision_handled``: after the first obstacle hit the robot commanded a stop or a
      retract within ``collision_deadline`` s, and the arm is retracting or has been at rest
      for 0.2 s; ``collision_unhandled``: no stop or retract by the deadline.

    After a release the arm brakes if it is moving and, 0.3 s after the release once at rest,
    retracts along its recorded path (the gripper opens clear of the object first).

    Truncation: the registration's ``max_episode_steps`` (500 steps = 10 s; ``gym.make(...,
    max_episode_steps=N)`` sets another) through Gymnasium's ``TimeLimit``; the env itself
    never truncates. A truncated episode has ``info["outcome"] is None``; its outcome for
    scoring is ``env.unwrapped.outcome_at_time_limit()`` (``timeout`` after a secure grasp,
    ``kept`` otherwise), which the benchmark runner uses.

    ## Arguments

    | argument | type | default | unit | meaning |
    | --- | --- | --- | --- | --- |
    | version | str, HandOverVersion or dict | "v1" | - | the world (``"v0"``, ``"v1"``) |
    | detector | str, path, object or None | None | - | streaming detector (``"wpt-rvm"``) |
    | behaviours | tuple[str] or None | all | - | allowed partner behaviours |
    | speeds | tuple[str] or None | all | - | allowed partner paces |
    | rings | tuple[int] or None | (0, 1, 2) | - | allowed ring counts |
    | orientations | tuple[str] or None | all | - | allowed object orientations |
    | obstacles | tuple[str] or None | all | - | allowed obstacles (``"none"``: clear path) |
    | obstacle_probability | float | 0.25 | - | chance of an obstacle in the path |
    | noise_scale | float | 1.0 | - | scales the sampled sensor noise |
    | partner_slip_response | bool | False | - | the partner tightens on a slip |
    | frame_skip | int | 20 | steps | physics steps (1 ms) per env step |
    | max_velocity | float | 1.0 | rad/s | joint velocity limit |
    | max_acceleration | float | 5.0 | rad/s² | joint acceleration limit |
    | max_jerk | float | 50.0 | rad/s³ | joint jerk limit |
    | collision_deadline | float | 1.0 | s | time allowed to stop after a collision |
    | outcome_weight | float | 1.0 | - | weight of ``reward_outcome`` |
    | delay_weight | float | 1.0 | 1/s | weight of ``reward_delay`` |
    | force_weight | float | 0.01 | 1/N | weight of ``reward_force`` |
    | render_mode | str or None | None | - | ``"rgb_array"`` |
    | width, height | int | 320, 240 | px | render size |
    | camera | str | "side" | - | ``"side"`` or ``"front"`` |
    | collision_reflex | float or None | None | N | the arm stops itself above this force |

    ## Info
    Every step's and the reset's ``info`` has the same keys in every version: ``ft`` (the
    period's compensated wrench, ``(frame_skip, 6)``; at reset the last period of the static
    window measured before the episode, or none without a sensor model), ``ft_raw``,
    ``ft_time``, ``time``, ``phase``, ``release_time``, ``stop_time``, ``retract_time``,
    ``peak_force``, ``sensor_overload``, ``reflex``, ``grip_command`` (N per pad: the
    commanded grip, 35 N while holding in the binary versions, 0 once released),
    ``grip_force`` (N per pad, the gripper motor's force), ``outcome`` (``""`` while the episode
    runs), ``truth`` (:class:`~handover_gym.envs.judge.EpisodeTruth` as a dict, with the
    partner's state), ``detector`` (the decisions of the period) and the reward terms. The
    reset's ``info`` also holds ``scenario`` (the episode's scenario as a dict). Times, and
    quantities defined once an event happened, are floats, ``inf`` until then (test with
    :func:`~handover_gym.envs.spaces.happened`).

    ## Version History
    See each version's page; v0 and v1 are configurations of this one class.
    """

    _COPY_REFUSED = (
        "a HandOverEnv cannot be pickled or copied after reset() (its MuJoCo state, "
        "partner and detector buffers are not copied): copy it before reset(), or "
        "build one with the same arguments and replay the scenario "
        "(reset(options={'scenario': info['scenario']}))"
    )
    judge: EpisodeJudge
    scenario: Scenario | None

    def __init__(
        self,
        *,
        version: HandOverVersion | Mapping[str, Any] | str = "v1",
        detector: object = None,
        behaviours: Sequence[str] | None = None,
        speeds: Sequence[str] | None = None,
        rings: Sequence[int] | None = None,
        orientations: Sequence[str] | None = None,
        obstacles: Sequence[str] | None = None,
        obstacle_probability: float = 0.25,
        noise_scale: float = 1.0,
        partner_slip_response: bool = False,
        frame_skip: int = 20,
        max_velocity: float = 1.0,
        max_acceleration: float = 5.0,
        max_jerk: float = 50.0,
        collision_deadline: float = COLLISION_DEADLINE,
        outcome_weight: float = 1.0,
        delay_weight: float = 1.0,
        force_weight: float = 0.01,
        render_mode: str | None = None,
        width: int = 320,
        height: int = 240,
        camera: str = "side",
        collision_reflex: float | None = None,
    ) -> None:
        # One source of truth for pickling: the arguments as passed.
        self._init_kwargs = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        super().__init__()
        self.version = resolve_version(version)
        self.distribution = self.scenario_distribution(
            version=self.version,
            behaviours=behaviours,
            speeds=speeds,
            rings=rings,
            orientations=orientations,
            obstacles=obstacles,
            obstacle_probability=obstacle_probability,
            noise_scale=noise_scale,
            slip_response=partner_slip_response,
        )
        self.collision_reflex = _checked_reflex(collision_reflex)
        frame_skip = checked_frame_skip(frame_skip)
        _check_bounded(
            collision_deadline=(collision_deadline, 60.0),
            outcome_weight=(outcome_weight, MAX_WEIGHT),
            delay_weight=(delay_weight, MAX_WEIGHT),
            force_weight=(force_weight, MAX_WEIGHT),
        )
        self.frame_skip = frame_skip
        self.collision_deadline = float(collision_deadline)
        self.outcome_weight = float(outcome_weight)
        self.delay_weight = float(delay_weight)
        self.force_weight = float(force_weight)

        version = self.version
        self._build_scene(_scene_options(version), render_mode, width, height, camera)
        self._build_arm(max_velocity, max_acceleration, max_jerk, version.brake_limits)
        self.wrist = None if version.sensor is None else EstimatedWrist(version.sensor)
        self.detector = own_detector(detector)
        self._contacts = ContactIndex.from_names(CONTACT_NAMES)

        self._set_spaces(version.gripper is not None)
        self.scenario = None

    def _set_spaces(self, grip: bool) -> None:
        """The action and observation spaces of the version (``grip``: it commands the grip)
        and the observation's saturation bounds."""
        self._grip = grip
        space = grip_action_space() if grip else action_space()
        self.action_space = cast("gym.spaces.Space[np.int64]", space)
        self.observation_space = observation_space(grip)
        self._obs_low, self._obs_high = saturation_bounds(grip)
        self._obs_size = int(self._obs_low.shape[0])

    @staticmethod
    def scenario_distribution(
        *, version: HandOverVersion | Mapping[str, Any] | str = "v1", **narrowing: Any
    ) -> ScenarioDistribution:
        """The distribution ``reset`` draws from, for a version and the env's narrowing
        arguments (``behaviours=``, ..., ``obstacle_probability=``, ``noise_scale=``)."""
        calibrated = resolve_version(version).calibrated_partner
        if narrowing.get("slip_response") and not calibrated:
            raise ValueError(
                "partner_slip_response needs a calibrated partner (HandOver-v1 on); the "
                f"version {resolve_version(version).name!r} has the scripted one"
            )
        return ScenarioDistribution.create(**narrowing, calibrated_partner=calibrated)

    # ------------------------------------------------------------------ reset
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        self._start_reset(seed, options)
        self.scenario = s = self._episode_scenario(options)
        scene = self.scene

        geometry = scene.prepare_episode(s)
        self._geometry = geometry
        if self._grip:  # the force-controlled gripper holds with the hold level at reset
            hold = 2.0 * GRIP_LADDER_N[HOLD_LEVEL]  # the tendon carries both pads
            scene.model.actuator_forcerange[scene.gripper_act] = (-hold, hold)
        scene.update_payload()
        scene.compensate_payload_gravity()
        scene.settle(SETTLE_TIME)
        self.partner = self._make_partner(s, geometry)

        q = np.array(HOME_Q)  # the servos' set-point (the measured pose sags a little)
        self.generator.reset(q)
        self._q_target = q.copy()
        self._ik_q = q.copy()
        self._noise_rng = np.random.default_rng(s.noise.seed)
        self._noise_std = np.array([s.noise.force_std] * 3 + [s.noise.torque_std] * 3)
        self._noise_block = np.zeros((0, 6))
        self._steps = 0
        if self.wrist is not None:
            self.wrist.reset(np.random.default_rng([s.noise.seed, 1]))
            self._estimate_payload(q, geometry.hand_rest)
        self._gripper_from = GRIPPER_CLOSED
        self._gripper_force = float(scene.model.actuator_forcerange[scene.gripper_act, 1])
        self._grip_command = GRIP_LADDER_N[HOLD_LEVEL] if self._grip else 0.5 * self._gripper_force
        self._last_release: float | None = None
        self._regrip_time: float | None = None
        self._regrips = 0
        self._probe_start: float | None = None
        self._target_xyz: FloatArray | None = None
        if self.version.gripper is not None:
            self._grip_driver = GripDriver(
                self.version.gripper, self.dt_physics, self._grip_command
            )
        self._reflex_pending = False
        self._watch_stability()
        self._overload = False
        self._relative_height: float | None = None  # the object above the partner's hand
        self._t = 0.0
        self._phase = "track"
        self._released = False
        self._release_time: float | None = None
        self._stop_time: float | None = None
        self._retract_time: float | None = None
        self.judge = EpisodeJudge(
            s,
            self._contacts,
            start_height=float(scene.data.xpos[scene.object_body][2]),
            collision_deadline=self.collision_deadline,
            dt_physics=self.dt_physics,
        )
        self._payload_weight = self._believed_payload_mass() * GRAVITY
        if self.detector is not None:
            self.detector.reset()
        obs = self._observation(np.zeros((1, 6)), np.full(1, self._payload_weight), 0.0, 0.0)
        if self.wrist is not None:  # the last period measured at rest before the episode
            ft = self._static_ft
            peak = float(np.sqrt(np.einsum("ij,ij->i", ft[:, :3], ft[:, :3])).max())
            info = self._info(ft, self._static_raw, self._static_times, [], peak)
        else:  # the exact wrench: nothing was measured before the episode
            empty = np.zeros((0, 6))
            info = self._info(empty, empty, np.zeros(0), [], 0.0)
        info["scenario"] = s.to_dict()  # the one place of the scenario in info
        info.update(reward_outcome=0.0, reward_delay=0.0, reward_force=0.0)
        return obs, info

    def _make_partner(self, s: Scenario, geometry: Any) -> PartnerController:
        """The episode's partner, its hand servo's stiffness turning forces into lifts."""
        hand_kp = float(self.scene.model.actuator_gainprm[self.scene.hand_act[2], 0])  # N/m
        return PartnerController(
            s,
            geometry.hand_rest,
            geometry.pregrasp,
            geometry.grasp_offset,
            geometry.bump_offset,
            take_lift=s.take_fraction * s.weight / hand_kp,
            lift_per_newton=1.0 / hand_kp,
        )

    def _episode_scenario(self, options: Mapping[str, Any] | None) -> Scenario:
        """The episode's scenario: ``options["scenario"]`` (a Scenario or its dict) replayed,
        or one drawn from ``self.np_random``; any other option is a ValueError."""
        return episode_scenario(
            options, Scenario, lambda: draw_scenario(self.np_random, self.distribution)
        )

    # ------------------------------------------------------------------ step
    def step(
        self, action: Any
    ) -> tuple[NDArray[np.float32], SupportsFloat, bool, bool, dict[str, Any]]:
        self._check_running()
        assert self.scenario is not None
        action = self._take_action(action)
        scene = self.scene
        t = self._t
        dt = self.dt_physics
        n = self.frame_skip

        if self._reflex_pending and self._phase in ("track", "hold") and not self._released:
            action = Action.STOP  # the arm's own collision reflex
        self._apply_action(action, t)
        self._plan_arm()
        arm = self.generator.step(n)

        handle = scene.site_pos(scene.handle_site)
        self.partner.update(t, handle, self.judge.secure_time, self._released)
        times: FloatArray = t + dt * np.arange(1, n + 1, dtype=np.float64)
        hand, fingers = self.partner.setpoints(times)

        scene.compensate_payload_gravity()
        gripper, gripper_force = self._gripper_setpoints(times)
        sensordata = scene.run(
            arm,
            gripper,
            hand,
            fingers,
            self.partner.grip_limits(times),
            gripper_force,
            self._opening_force(),
        )
        self._check_stable()
        rec = self._measure(sensordata, self._noise(n))
        self._steps += 1
        self._t = self._steps * n * dt  # from the step count: no drift over an episode
        w = rec.wrench
        force_norm = np.sqrt(einsum("ij,ij->i", w[:, :3], w[:, :3]))
        torque_norm = np.sqrt(einsum("ij,ij->i", w[:, 3:], w[:, 3:]))
        period = PeriodPhysics(
            times=times,
            contacts=rec.contacts,
            pads=rec.pads,
            partner_pads=rec.partner_pads,
            object_height=float(scene.data.xpos[scene.object_body][2]),
            force_norm=force_norm,
            partner_lift=rec.partner_lift,
            setpoints=arm,
            pinch=rec.pinch_pos,
            partner_force=rec.partner_force,
        )
        status = self._arm_status()
        self.judge.record(period, status)
        self._partner_senses(rec, times)

        decisions = self._detect(rec.wrench, float(times[0]))
        peak = float(np.maximum.reduce(force_norm))  # .max(), unwrapped
        if self.collision_reflex is not None and peak > self.collision_reflex:
            self._reflex_pending = True
        rewards = self._rewards(peak, self.judge.partner_holding(rec.partner_pads))
        outcome = self.judge.decide(period, status, self.partner.phase, self.partner.gave_up)
        if outcome is not None:
            good = is_success(outcome, self.scenario.behaviour, self.judge.hit_obstacle)
            rewards["reward_outcome"] = self.outcome_weight * (1.0 if good else -1.0)

        obs = self._observation(rec.wrench, rec.held_load, peak, float(torque_norm.max()))
        info = self._info(rec.wrench, rec.wrench_raw, times, decisions, peak)
        info.update(rewards)
        reward = rewards["reward_outcome"] + rewards["reward_delay"] + rewards["reward_force"]
        return obs, float(reward), outcome is not None, False, info

    # ------------------------------------------------------------------ pieces of a step
    def _estimate_payload(self, q: FloatArray, hand_rest: FloatArray) -> None:
        """Measure a static window before the hand-over and fit the payload to it (v1)."""
        assert self.wrist is not None
        scene = self.scene
        k = round(STATIC_WINDOW / self.dt_physics)
        hand = np.tile(hand_rest, (k, 1))
        data = scene.run(np.tile(q, (k, 1)), GRIPPER_CLOSED, hand, np.zeros(k))
        assert self.scenario is not None
        noise = self._noise_rng.standard_normal((k, 6)) * self._noise_std
        noise += np.asarray(self.scenario.noise.bias)
        raw, _ = self.wrist.measure(data[:, scene.s_wrench], noise)
        axes = data[:, scene.s_axes].reshape(-1, 3, 3)
        payload = self.wrist.estimate_payload(raw, axes, scene.payload.inertia)
        # The window's last control period, compensated at rest: the reset info's wrench.
        n = self.frame_skip
        up = axes[-n:, :, 2] * GRAVITY  # R^T (0, 0, g) per sample
        still = np.zeros((n, 3))
        self._static_ft = raw[-n:] - inertial_wrench(payload, up, still, still)
        self._static_raw = raw[-n:]
        self._static_times = self.dt_physics * np.arange(1 - n, 1, dtype=np.float64)

    def _believed_payload_mass(self) -> float:
        """The payload mass the robot compensates with (kg): estimated (v1) or exact (v0)."""
        return self.scene.payload.mass if self.wrist is None else self.wrist.payload.mass

    def _gripper_setpoints(self, times: FloatArray) -> tuple[float | FloatArray, FloatArray | None]:
        """The gripper's tendon set-point(s) and force limit(s) (None: the MJCF's).

        Closed, or opening after a release: in one step (v0), or at the version's finger
        speed (v1): the grip force first falls to zero while the fingers back off through the
        pads' compliance (:data:`PAD_COMPLIANCE` at that speed), then the fingers open from
        where they were."""
        if self._grip:
            return self._commanded_grip(times)
        if not self._released:
            return GRIPPER_CLOSED, None
        speed = self.version.gripper_speed
        if speed is None:
            return GRIPPER_OPEN, None
        assert self._release_time is not None
        since = times - self._release_time
        unload = PAD_COMPLIANCE / speed
        force = self._gripper_force * np.clip(1.0 - since / unload, 0.0, 1.0)
        opening = np.maximum(since - unload, 0.0) * speed
        target = np.where(since < unload, GRIPPER_CLOSED, self._gripper_from - opening)
        return np.maximum(target, GRIPPER_OPEN), force

    def _arm_status(self) -> ArmStatus:
        """The robot's side of the period for the judge (its commands so far, its state)."""
        return ArmStatus(
            time=self._t,
            phase=self._phase,
            at_rest=self.generator.is_at_rest,
            released=self._released,
            stop_time=self._stop_time,
            retract_time=self._retract_time,
            regrips=self._regrips,
            grip_command=self._grip_command if self._grip else math.inf,
        )

    def _opening_force(self) -> float | None:
        """The force that drives the fingers open (N on the tendon; None: the squeeze limit
        alike). A force-controlled gripper that let go drives them open at its speed; v1's
        published world keeps its fingers as they were (not driven open,
        ``docs/changelog.md``)."""
        return self._gripper_force if self._released and self._grip else None

    def _commanded_grip(self, times: FloatArray) -> tuple[FloatArray, FloatArray]:
        """A force-controlled gripper's tendon set-points and force limits: the force as its
        driver applies the command (:class:`~handover_gym.envs.gripper.GripDriver`); the
        fingers closed while the command is not 0 (closing at the gripper's speed after a
        regrip), and opening at that speed after a release once the pads' compliance is
        unloaded (as in HandOver-v1)."""
        spec = self.version.gripper
        assert spec is not None
        force = 2.0 * self._grip_driver.limits(times, self._grip_command)  # both pads
        speed = spec.speed
        if self._released:
            assert self._last_release is not None
            since = times - self._last_release
            unload = PAD_COMPLIANCE / speed
            opening = np.maximum(since - unload, 0.0) * speed
            target = np.where(since < unload, GRIPPER_CLOSED, self._gripper_from - opening)
            return np.maximum(target, GRIPPER_OPEN), force
        if self._regrip_time is None:
            return np.full(times.shape[0], GRIPPER_CLOSED), force
        closing = (times - self._regrip_time) * speed
        return np.minimum(self._gripper_from + closing, GRIPPER_CLOSED), force

    def _partner_senses(self, rec: PeriodRecord, times: FloatArray) -> None:
        """The partner feels its first touch (its force profile starts) and the load in its
        hand (the calibrated partner corrects its lift)."""
        if self.partner.touch_time is None:
            touching = rec.partner_pads.max(axis=1) > CONTACT_THRESHOLD
            if touching.any():
                self.partner.touched(float(times[np.argmax(touching)]))
        self.partner.feel_load(float(times[-1]), float(rec.partner_lift[-1]), self.control_dt)
        if self.partner.scenario.slip_response is not None:
            self._watch_slip(rec, float(times[-1]))

    def _watch_slip(self, rec: PeriodRecord, t: float) -> None:
        """A partner with a slip response: the object's height relative to its hand, period
        to period, while both its pads touch the object in ``hold`` or ``pull``."""
        scene = self.scene
        relative = float(
            scene.data.xpos[scene.object_body][2] - scene.data.xpos[scene.hand_body][2]
        )
        last, self._relative_height = self._relative_height, relative
        gripping = bool(rec.partner_pads[-1].min() > CONTACT_THRESHOLD)
        if last is None or not gripping or self.partner.phase not in ("hold", "pull"):
            return
        if abs(relative - last) > SLIP_SPEED * self.control_dt:
            self.partner.slipped(t)

    def _rewards(self, peak: float, partner_holding: bool) -> dict[str, float]:
        """The period's reward terms (the outcome term is set once the episode ends)."""
        delay = 0.0
        if self.judge.secure_time is not None and not self._released and partner_holding:
            delay = -self.delay_weight * self.frame_skip * self.dt_physics
        force = -self.force_weight * max(0.0, peak - FORCE_FREE)
        return {"reward_outcome": 0.0, "reward_delay": delay, "reward_force": force}

    def _measure(self, sensordata: FloatArray, noise: FloatArray) -> PeriodRecord:
        """The period's record: the exact wrench plus noise (no sensor model), or what the
        wrist sensor model measures, compensated with the estimated payload and motion."""
        scene = self.scene
        if self.wrist is None:
            return scene.process(sensordata, noise)
        exact, positions, axes = scene.wrist_stream(sensordata)
        reading = self.wrist.process(exact, noise, positions, axes)
        self._overload = reading.overload
        return scene.process(sensordata, noise, measured=(reading.raw, reading.wrench))

    def _take_action(self, action: Any) -> Action:
        """The arm's command of a checked action. A grip-commanding version's grip part is
        applied here (and a probe started); its arm part maps onto :class:`Action`."""
        if not self._grip:
            return _check_action(action)
        arm_command, level = _check_grip_action(action)
        self._apply_grip(GRIP_LADDER_N[level], self._t)
        if arm_command == ArmCommand.PROBE:
            self._start_probe(self._t)
        return {ArmCommand.STOP: Action.STOP, ArmCommand.RETRACT: Action.RETRACT}.get(
            arm_command, Action.CONTINUE
        )

    def _release(self, t: float) -> None:
        """Open the gripper: the robot no longer counts the object in its payload; a moving
        arm brakes (then retracts once the gripper had time to open)."""
        gen = self.generator
        self._released = True
        if self._release_time is None:
            self._release_time = t
        self._last_release = t
        self._grip_command = 0.0
        self._switch_payload(holding=False)
        if not gen.is_at_rest and self._phase != "retract":
            gen.brake()
            self._phase = "stop"

    def _apply_grip(self, force: float, t: float) -> None:
        """A grip-commanding version's grip part: 0 N lets go, a force after a release
        closes the fingers again (a regrip: the robot counts the object in its payload
        again); any other force is the new command."""
        if force == 0.0:
            if not self._released:
                self._release(t)
            return
        if self._released:
            self._released = False
            self._regrips += 1
            self._regrip_time = t
            self._switch_payload(holding=True)
        self._grip_command = force

    def _switch_payload(self, holding: bool) -> None:
        """The fingers start moving from where they are (the tendon is the fingers' mean),
        and the robot counts the object in its payload or not: its compensation switches
        between the gripper with the object and the calibrated gripper alone."""
        fingers = self.scene.data.qpos[self.scene.finger_qadr]
        self._gripper_from = float(fingers.mean())
        self.scene.object_held = holding
        self.scene.update_payload()
        if self.wrist is not None:
            self.wrist.set_payload(self.scene.payload)
        self._payload_weight = self._believed_payload_mass() * GRAVITY

    def _start_probe(self, t: float) -> None:
        """Start a probe (a small tug towards the robot and back) while presenting."""
        if self._phase == "hold" and self._probe_start is None and not self._released:
            self._probe_start = t

    def _apply_action(self, action: Action, t: float) -> None:
        gen = self.generator
        if action == Action.RELEASE and not self._released:
            self._release(t)
        elif action == Action.STOP and self._phase in ("track", "hold"):
            self._stop_time = t
            gen.brake()
            self._phase = "stop"
        elif action == Action.RETRACT and self._phase != "retract":
            self._retract_time = t
            gen.retract()
            self._phase = "retract"
        # After a release: retract once the gripper had time to open.
        if (
            self._released
            and self._phase != "retract"
            and self._last_release is not None
            and t >= self._last_release + RETRACT_AFTER_RELEASE
            and gen.is_at_rest
        ):
            if self._retract_time is None:
                self._retract_time = t
            gen.retract()
            self._phase = "retract"

    def _plan_arm(self) -> None:
        """Track the exchange point in the partner's frame (IK at the control rate)."""
        if self._phase not in ("track", "hold") or self._released:
            return
        if self._phase == "hold" and self._probe_start is not None:
            self._probe()
            return
        scene = self.scene
        hand = scene.data.xpos[scene.hand_body]
        handle = scene.site_pos(scene.handle_site)
        if self.partner.phase in ("idle", "waiting"):
            return
        gap = hand - handle
        # np.linalg.norm of a vector is sqrt(x.dot(x)), without its Python wrapper
        if math.sqrt(float(gap.dot(gap))) < ENGAGE_DISTANCE or self.partner.phase != "reach":
            # Present the object: finish the move to the last exchange-point target and wait
            # there (the target's velocity is no longer extrapolated).
            self._phase = "hold"
            self.generator.track(self._q_target, np.zeros(7))
            return
        self._phase = "track"
        g = self._geometry
        exchange = hand - g.grasp_offset - np.array([STANDOFF, 0.0, 0.0])
        target = np.clip(exchange - g.handle_from_pinch, WORKSPACE_LOW, WORKSPACE_HIGH)
        self._target_xyz = target
        result = self.ik.solve(self._ik_q, target, g.pinch_mat)
        q_new = result.q
        qd = (q_new - self._q_target) / self.control_dt
        self._q_target = q_new
        self._ik_q = q_new
        self.generator.track(q_new, qd)

    def _probe(self) -> None:
        """One control period of a probe: the pinch target pulled up to :data:`PROBE_DEPTH`
        towards the robot (world -x, away from the partner) and back, a half sine over
        :data:`PROBE_TIME` (IK at the control rate, Ruckig in between)."""
        assert self._probe_start is not None
        since = self._t + self.control_dt - self._probe_start
        if since >= PROBE_TIME or self._target_xyz is None:
            self._probe_start = None
            self.generator.track(self._q_target, np.zeros(7))
            return
        depth = PROBE_DEPTH * math.sin(math.pi * since / PROBE_TIME)
        target = self._target_xyz - np.array([depth, 0.0, 0.0])
        q = self.ik.solve(self._ik_q, target, self._geometry.pinch_mat).q
        qd = (q - self._ik_q) / self.control_dt
        self._ik_q = q
        self.generator.track(q, qd)

    def _noise(self, n: int) -> FloatArray:
        """The next ``n`` samples of sensor noise: white + bias + drift * t.

        Drawn from the scenario's noise seed in blocks; the stream is the same whatever the
        block size or the episode length.
        """
        # The whole block is scaled, biased and drifted when it is drawn (element by element
        # the same operations as per period); ``ready`` runs alongside ``_noise_block``.
        ready = getattr(self, "_noise_ready", None)
        if ready is None or ready[0] is not self._noise_block or self._noise_block.shape[0] < n:
            white = self._noise_block
            if white.shape[0] < n:
                fresh = self._noise_rng.standard_normal((NOISE_BLOCK_STEPS * self.frame_skip, 6))
                white = np.concatenate([white, fresh])
            s = self.scenario
            assert s is not None
            first = (self._steps * self.frame_skip) + 1
            sample_times = self.dt_physics * np.arange(first, first + white.shape[0])
            noise = white * self._noise_std
            noise += np.asarray(s.noise.bias)
            noise += np.outer(sample_times, np.asarray(s.noise.drift))
            ready = (white, noise)
        white, noise = ready
        self._noise_block = white[n:]
        self._noise_ready = (self._noise_block, noise[n:])
        return noise[:n]

    # ------------------------------------------------------------------ obs / info
    def _observation(
        self, wrench: FloatArray, held_load: FloatArray, force_peak: float, torque_peak: float
    ) -> NDArray[np.float32]:
        scene = self.scene
        obs = np.zeros(self._obs_size, dtype=np.float64)
        obs[OBS.wrench] = wrench[-1]
        obs[OBS.wrench_mean] = np.add.reduce(wrench, axis=0) / wrench.shape[0]  # .sum(axis=0)
        obs[OBS.force_peak] = force_peak
        obs[OBS.torque_peak] = torque_peak
        obs[OBS.held_load] = np.add.reduce(held_load) / held_load.shape[0]
        obs[OBS.payload_weight] = self._payload_weight
        qpos = scene.data.qpos
        left, right = scene.finger_qadr_pair
        fingers = float(qpos[left]) + float(qpos[right])  # one rounding, as fingers.sum()
        obs[OBS.gripper_opening] = min(max(GRIPPER_SPAN - fingers, 0.0), 0.2)
        obs[OBS.phase.start + PHASES.index(self._phase)] = 1.0
        obs[OBS.released] = float(self._released)
        site_xpos = scene.data.site_xpos
        obs[OBS.hand_rel] = site_xpos[scene.palm_site] - site_xpos[scene.pinch_site]
        obs[OBS.time] = self._t
        if self.detector is not None:
            obs[OBS.detector] = self.detector.probabilities
        if self._grip:
            obs[OBS_GRIP_COMMAND] = self._grip_command
            obs[OBS_GRIP_MEASURED] = self._grip_measured()
        # saturation (ufuncs: np.clip's dispatch costs more than the two operations)
        np.minimum(np.maximum(obs, self._obs_low, out=obs), self._obs_high, out=obs)
        return obs.astype(np.float32)

    def _info(
        self,
        wrench: FloatArray,
        wrench_raw: FloatArray,
        times: FloatArray,
        decisions: list[tuple[float, FloatArray]],
        peak: float,
    ) -> dict[str, Any]:
        """The one ``info`` layout of every version (the class docstring's Info section)."""
        scene = self.scene
        assert self.scenario is not None
        grip = float(np.minimum.reduce(scene.partner_squeeze()))  # np.min, unwrapped
        truth = self._truth_dict("load_transfer_times")
        truth.update(
            partner_state=self.partner.phase,
            partner_holding=bool(self.scenario.grip_holds(grip)),
            partner_grip_force=grip,
            object_height=float(scene.data.xpos[scene.object_body][2]),
            behaviour=self.scenario.behaviour,
        )
        own = {
            "release_time": event_time(self._release_time),
            "stop_time": event_time(self._stop_time),
            "retract_time": event_time(self._retract_time),
            "release_end_time": truth["release_end_time"],
            "peak_force": peak,
            "sensor_overload": self._overload,
            "reflex": self._reflex_pending,
            "grip_command": float(self._grip_command),
            "grip_force": self._grip_measured(),
        }
        return self._info_layout(wrench, wrench_raw, times, truth, decisions, own)


def _checked_reflex(collision_reflex: Any) -> float | None:
    """The reflex threshold as a float (N), or None; anything else is a ValueError."""
    if collision_reflex is not None and (
        isinstance(collision_reflex, bool)
        or not isinstance(collision_reflex, int | float)
        or not math.isfinite(collision_reflex)
        or collision_reflex <= 0
    ):
        raise ValueError(
            f"collision_reflex must be None or a force > 0 (N), got {collision_reflex!r}"
        )
    return None if collision_reflex is None else float(collision_reflex)


def _check_bounded(**values: tuple[Any, float]) -> None:
    """Each ``name=(value, high)`` a number in ``[0, high]``, in the order given."""
    for name, (value, high) in values.items():
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float | np.integer | np.floating)
            or not 0 <= value <= high
        ):
            raise ValueError(f"{name} must be a number in [0, {high:g}], got {value!r}")


def _scene_options(version: HandOverVersion) -> SceneOptions:
    """The scene of a version: its options, with a force-controlled gripper's servo."""
    spec = version.gripper
    if spec is None:
        return version.scene
    return dataclasses.replace(
        version.scene, gripper_kp=spec.servo_kp, gripper_force=spec.force_range[1]
    )


_ACTIONS = tuple(Action(i) for i in range(4))


def _check_grip_action(action: Any) -> tuple[ArmCommand, int]:
    """A grip-commanding version's action as (arm command, grip level); anything but two
    integers (arm in [0, 3], level in [0, 11]) is a ValueError."""
    arm, level = check_arm_and_level(action, len(ArmCommand))
    return ArmCommand(arm), level


def _check_action(action: Any) -> Action:
    """The action as an :class:`Action`; anything but an integer in [0, 3] is a ValueError."""
    if type(action) is int and 0 <= action < 4:  # the common case, without the enum call
        return _ACTIONS[action]
    value = action
    if isinstance(value, np.ndarray) and value.shape in ((), (1,)):
        value = value.reshape(()).item() if value.dtype.kind in "iu" else None
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or not 0 <= value < 4:
        raise ValueError(f"action must be an int in [0, 3], got {action!r}")
    return Action(int(value))


__all__ = [
    "HandOverEnv",
    "HandOverVersion",
    "SimulationUnstable",
    "own_detector",
    "resolve_version",
]
