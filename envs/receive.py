"""``handover_gym/Receive-v0``: the robot takes the object from a person (human-to-robot)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, SupportsFloat, cast

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from handover_gym.envs.calibration import CONTACT_THRESHOLD_N
from handover_gym.envs.env_base import (
    SceneEnv,
    checked_frame_skip,
    episode_scenario,
    own_detector,
)
from handover_gym.envs.giver import FINGER_CLOSED, SLIP_DISTANCE, GiverController
from handover_gym.envs.gripper import ROBOTIQ_2F85, GripDriver
from handover_gym.envs.handover import (
    GRIPPER_SPAN,
    WORKSPACE_HIGH,
    WORKSPACE_LOW,
    _scene_options,
)
from handover_gym.envs.handover_scene import (
    CONTACT_NAMES,
    GRIPPER_CLOSED,
    GRIPPER_OPEN,
    HOME_Q,
    STANDOFF,
    TABLE_DIP,
)
from handover_gym.envs.handover_v2 import V2
from handover_gym.envs.judge import ContactIndex
from handover_gym.envs.receive_judge import ReceiveArmStatus, ReceiveJudge, ReceivePeriod
from handover_gym.envs.receive_scenario import (
    ReceiveDistribution,
    ReceiveScenario,
    draw_receive_scenario,
)
from handover_gym.envs.receive_spaces import (
    RECEIVE_OBS,
    RECEIVE_PHASES,
    ReceiveArm,
    check_receive_action,
    is_receive_success,
    receive_action_space,
    receive_observation_space,
    receive_saturation_bounds,
)
from handover_gym.envs.spaces import GRAVITY, GRIP_LADDER_N
from handover_gym.envs.wrench import inertial_wrench
from handover_gym.envs.wrist import STATIC_WINDOW, EstimatedWrist

FloatArray = NDArray[np.float64]

#: Physics time given to the giver's grip to settle before an episode starts (s).
SETTLE_TIME = 0.05
#: A retract first backs the pinch point off this far along the approach axis (m, world -x),
#: so the fingers slide off a held or a given-back object before the arm turns home.
RETRACT_BACKOFF = 0.15
#: IK calls (two iterations each) that solve the back-off's joint target.
BACKOFF_IK_CALLS = 25


class ReceiveEnv(SceneEnv[NDArray[np.float32], NDArray[np.int64]]):
    """Human-to-robot hand-over: the robot takes the object from a giver (MuJoCo, Ruckig).

    ## Description
    The mirror of HandOver (:class:`~handover_gym.envs.handover.HandOverEnv`) in HandOver-v2's
    world (:data:`~handover_gym.envs.handover_v2.V2`: the Panda-like arm with Panda braking,
    the Mini45 wrist sensor, the force-controlled Robotiq 2F-85, free-standing obstacles, the
    compliant hand). The partner is now the giver (:class:`~handover_gym.envs.giver.
    GiverController`): it holds the LAAS object ("Bidule", 0-2 rings, four orientations)
    between its pads, waits, and brings it to an exchange point at a slow, normal or fast
    pace; its grip and its release are calibrated to the KTH giver (grip over weight, release
    start at the robot's first touch, release duration, letting go once the robot carries the
    measured share of the weight: ``envs/giver.py``), and a holding giver tightens when the
    object slips in its hand (Johansson & Westling 1984). Givers release normally, let go early,
    never let go, or withdraw the object (:data:`~handover_gym.envs.receive_spaces.GIVERS`);
    an obstacle may stand in the arm's path as in v1/v2 (a table scenario presents the object
    just above the table). The robot starts at ``HOME_Q`` with its gripper open; it knows the
    object's grasp point with a constant error drawn per episode (4 mm per axis, clipped at
    12 mm: :data:`~handover_gym.envs.receive_spaces.POSE_NOISE_STD`; no vision is simulated),
    approaches it with Ruckig (IK at the control rate), closes its force-controlled gripper
    on the policy's grip command, takes the load and retracts (backing off 0.15 m along its
    approach, then to its start pose).

    ## Action Space
    ``MultiDiscrete([3, 12])``: ``[arm, grip level]``.

    | part | value | meaning |
    | --- | --- | --- |
    | arm | 0 | approach: track the object's believed grasp point (hold there once gripping) |
    | arm | 1 | stop: brake to rest and hold the pose (approach again with 0) |
    | arm | 2 | retract: back off 0.15 m along the approach, then to the start pose (latched) |
    | grip | 0 | open the gripper (at the gripper's speed) |
    | grip | 1-11 | close with this force per pad (N): ``GRIP_LADDER_N[1:]`` (1.9 to 235 N) |

    ## Observation Space
    ``Box(27,)`` float32. The wrist wrench is compensated for the payload the robot believes
    it carries: its gripper alone, estimated from a static window before the episode (the
    object's weight shows in the wrench and the held load once the robot takes it).

    | index | name | meaning | unit | min | max |
    | --- | --- | --- | --- | --- | --- |
    | 0-5 | wrench | compensated wrench, last sample | N, N·m | -1000 | 1000 |
    | 6-11 | wrench_mean | compensated wrench, period mean | N, N·m | -1000 | 1000 |
    | 12 | held_load | raw force along world up, mean | N | -1000 | 1000 |
    | 13 | payload_weight | weight the robot believes it carries | N | 0 | 100 |
    | 14-16 | object_rel | believed object grasp point minus pinch point | m | -3 | 3 |
    | 17-19 | phase | one-hot arm phase | - | 0 | 1 |
    | 20 | gripper_opening | distance between the finger pads | m | 0 | 0.2 |
    | 21 | grip_command | grip force the robot commands, per pad | N | 0 | 250 |
    | 22 | grip_measured | grip force the motor applies (its current) | N | 0 | 250 |
    | 23 | time | time since reset | s | 0 | 100 |
    | 24-26 | detector | detector probabilities | - | 0 | 1 |

    ## Rewards
    ``reward_outcome``: +1 on the step that ends the episode with its success
    (:func:`~handover_gym.envs.receive_spaces.is_receive_success`: ``collision_handled`` once
    the arm or the object hit an obstacle, else ``received`` from a releasing giver and
    ``returned`` from one that keeps the object), -1 otherwise; 0 on other steps and on a
    time-limit truncation.

    ## Starting State
    Arm at ``HOME_Q``, gripper open; the giver's hand at rest about 0.42 m beyond the exchange
    point holding the object (grip settled for 0.05 s); everything else from the
    :class:`~handover_gym.envs.receive_scenario.ReceiveScenario` drawn from
    ``self.np_random`` (or given as ``options={"scenario": ...}``).

    ## Episode End
    Termination with ``info["outcome"]`` (:class:`~handover_gym.envs.receive_judge.
    ReceiveJudge`): ``hand_contact`` (the robot's gripper touched the giver's hand),
    ``dropped``, ``collision_handled`` / ``collision_unhandled`` (after an obstacle hit: a
    stop or retract within 1 s, as in HandOver), ``received`` (held by the robot alone,
    0.10 m from the giver's palm, the arm retracted and at rest, for 0.1 s), ``returned``
    (the giver back at rest holding the object, the robot's pads off it). Truncation:
    ``max_episode_steps`` = 500 (10 s; the slowest giver arrives by about 2.3 s) through
    Gymnasium's ``TimeLimit``; a truncated episode's outcome is
    ``env.unwrapped.outcome_at_time_limit()``, ``timeout``.

    ## Arguments

    | argument | type | default | unit | meaning |
    | --- | --- | --- | --- | --- |
    | detector | str, path, object or None | None | - | streaming detector (``"wpt-rvm"``) |
    | givers | tuple[str] or None | all | - | allowed givers |
    | speeds, rings, orientations, obstacles | tuple or None | all | - | as HandOver's |
    | obstacle_probability | float | 0.25 | - | chance of an obstacle in the path |
    | noise_scale | float | 1.0 | - | scales the sampled sensor noise |
    | frame_skip | int | 20 | steps | physics steps (1 ms) per env step |
    | max_velocity, max_acceleration, max_jerk | float | 1, 5, 50 | rad/s, s⁻², s⁻³ | limits |
    | render_mode | str or None | None | - | ``"rgb_array"`` |
    | width, height, camera | int, int, str | 320, 240, "side" | px | render size and camera |

    ## Info
    ``ft`` (the period's compensated wrench), ``ft_raw``, ``ft_time``, ``time``, ``phase``,
    ``grip_command``, ``grip_force``, ``giver_phase``, ``outcome`` (``""`` while running),
    ``truth`` (:class:`~handover_gym.envs.receive_judge.ReceiveTruth` as a dict, times
    ``inf`` until they happen), ``detector`` (the period's decisions), ``reward_outcome``;
    the reset's ``info`` also holds ``scenario``.

    ## Version History
    - v0: the first version (``docs/changelog.md``).
    """

    _COPY_REFUSED = (
        "a ReceiveEnv cannot be pickled or copied after reset(): copy it before "
        "reset(), or replay the scenario (reset(options={'scenario': info['scenario']}))"
    )
    judge: ReceiveJudge
    scenario: ReceiveScenario | None

    def __init__(
        self,
        *,
        detector: object = None,
        givers: Sequence[str] | None = None,
        speeds: Sequence[str] | None = None,
        rings: Sequence[int] | None = None,
        orientations: Sequence[str] | None = None,
        obstacles: Sequence[str] | None = None,
        obstacle_probability: float = 0.25,
        noise_scale: float = 1.0,
        frame_skip: int = 20,
        max_velocity: float = 1.0,
        max_acceleration: float = 5.0,
        max_jerk: float = 50.0,
        render_mode: str | None = None,
        width: int = 320,
        height: int = 240,
        camera: str = "side",
    ) -> None:
        self._init_kwargs = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        super().__init__()
        self.distribution = ReceiveDistribution.create(
            givers=givers,
            speeds=speeds,
            rings=rings,
            orientations=orientations,
            obstacles=obstacles,
            obstacle_probability=obstacle_probability,
            noise_scale=noise_scale,
        )
        self.frame_skip = checked_frame_skip(frame_skip)
        self.version = V2
        self._build_scene(_scene_options(V2), render_mode, width, height, camera)
        self._build_arm(max_velocity, max_acceleration, max_jerk, V2.brake_limits)
        assert V2.sensor is not None
        self.wrist = EstimatedWrist(V2.sensor)
        self.detector = own_detector(detector)
        self._contacts = ContactIndex.from_names(CONTACT_NAMES)
        self.action_space = cast("gym.spaces.Space[NDArray[np.int64]]", receive_action_space())
        self.observation_space = receive_observation_space()
        self._obs_low, self._obs_high = receive_saturation_bounds()
        self.scenario = None

    # ------------------------------------------------------------------ reset
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        self._start_reset(seed, options)
        self.scenario = s = self._episode_scenario(options)
        self.giver = self._place(s)
        self.generator.reset(np.array(HOME_Q))
        self._q_target = np.array(HOME_Q)
        self._noise_rng = np.random.default_rng(s.base.noise.seed)
        noise = s.base.noise
        self._noise_std = np.array([noise.force_std] * 3 + [noise.torque_std] * 3)
        self.wrist.reset(np.random.default_rng([noise.seed, 1]))
        self._steps = 0
        self._estimate_payload()
        self._payload_weight = self.wrist.payload.mass * GRAVITY
        self._driver = GripDriver(ROBOTIQ_2F85, self.dt_physics, 0.0)
        self._grip_command = 0.0
        self._tendon = GRIPPER_OPEN
        self._t, self._steps = 0.0, 0
        self._felt = s.base.weight  # the giver feels the whole weight at rest
        self._slip_ref: FloatArray | None = None  # the object's offset from the hand (m)
        self._phase = "approach"
        self._retract_time: float | None = None
        self._stop_time: float | None = None
        self._backoff: FloatArray | None = None
        self._retract_step = -1
        self._watch_stability()
        scene = self.scene
        self.judge = ReceiveJudge(s, self._contacts, float(scene.data.xpos[scene.object_body][2]))
        if self.detector is not None:
            self.detector.reset()
        empty = np.zeros((1, 6))
        obs = self._observation(empty, np.zeros(1))
        info = self._info(self._static_ft, self._static_raw, self._static_times, [])
        info["scenario"] = s.to_dict()
        info["reward_outcome"] = 0.0
        return obs, info

    def _episode_scenario(self, options: Mapping[str, Any] | None) -> ReceiveScenario:
        """The episode's scenario: ``options["scenario"]`` (a ReceiveScenario or its dict)
        replayed, or one drawn from ``self.np_random``; any other option is a ValueError."""
        return episode_scenario(
            options,
            ReceiveScenario,
            lambda: draw_receive_scenario(self.np_random, self.distribution),
        )

    def _place(self, s: ReceiveScenario) -> GiverController:
        """Place the episode (HandOver's geometry, the object in the giver's hand) and build
        the giver: it presents the handle where HandOver's partner would have taken it."""
        scene = self.scene
        geometry = scene.prepare_episode(s.base)
        self._geometry = geometry
        # HandOver's partner grips the handle at ``meeting``; the giver presents it there,
        # moved so the robot's grasp point lies in the arm's reachable box
        meeting = geometry.pregrasp - geometry.grasp_offset - np.array([STANDOFF, 0.0, 0.0])
        if s.base.obstacle == "table":  # just above the table, not into it
            meeting[2] += 2.0 * TABLE_DIP
        grasp = meeting - geometry.handle_from_pinch
        moved = np.clip(grasp, WORKSPACE_LOW, WORKSPACE_HIGH) - grasp
        exchange = meeting + moved + geometry.grasp_offset
        rest = geometry.hand_rest + moved
        if s.base.obstacle == "table":  # the object's way stays above the table
            rest[2] = max(rest[2], exchange[2])
        hand_kp = float(scene.model.actuator_gainprm[scene.hand_act[2], 0])  # N/m
        giver = GiverController(s, rest, exchange, lift_per_newton=1.0 / hand_kp)
        rest_lifted = rest + np.array([0.0, 0.0, s.base.weight / hand_kp])
        scene.place_in_partner_hand(rest_lifted, geometry.grasp_offset, FINGER_CLOSED, giver.hold)
        scene.update_payload()
        scene.compensate_payload_gravity()
        scene.settle(SETTLE_TIME)
        return giver

    def _estimate_payload(self) -> None:
        """Measure a static window before the episode (gripper open and empty, the giver at
        rest holding the object) and fit the payload to it: the gripper alone."""
        scene = self.scene
        k = round(STATIC_WINDOW / self.dt_physics)
        times = self.dt_physics * np.arange(1 - k, 1, dtype=np.float64)
        hand, fingers = self.giver.setpoints(times)
        data = scene.run(
            np.tile(np.array(HOME_Q), (k, 1)),
            GRIPPER_OPEN,
            hand,
            fingers,
            self.giver.grip_limits(times),
        )
        raw, _ = self.wrist.measure(data[:, scene.s_wrench], self._noise(k))
        axes = data[:, scene.s_axes].reshape(-1, 3, 3)
        payload = self.wrist.estimate_payload(raw, axes, scene.payload.inertia)
        self.wrist.set_payload(payload)
        # the window's last control period, compensated at rest: the reset info's wrench
        n = self.frame_skip
        up = axes[-n:, :, 2] * GRAVITY  # R^T (0, 0, g) per sample
        still = np.zeros((n, 3))
        self._static_raw = raw[-n:]
        self._static_ft = raw[-n:] - inertial_wrench(payload, up, still, still)
        self._static_times = times[-n:]

    def _noise(self, n: int) -> FloatArray:
        """The next ``n`` samples of sensor noise: white + bias + drift * t."""
        assert self.scenario is not None
        noise = self.scenario.base.noise
        first = self._steps * self.frame_skip + 1
        times = self.dt_physics * np.arange(first, first + n)
        white = self._noise_rng.standard_normal((n, 6)) * self._noise_std
        return white + np.asarray(noise.bias) + np.outer(times, np.asarray(noise.drift))

    # ------------------------------------------------------------------ step
    def step(
        self, action: Any
    ) -> tuple[NDArray[np.float32], SupportsFloat, bool, bool, dict[str, Any]]:
        self._check_running()
        assert self.scenario is not None
        arm_command, level = check_receive_action(action)
        self._apply(arm_command, GRIP_LADDER_N[level])
        scene, n, dt = self.scene, self.frame_skip, self.dt_physics
        arm = self.generator.step(n)
        times: FloatArray = self._t + dt * np.arange(1, n + 1, dtype=np.float64)
        self.giver.update(self._t, self.judge.robot_touch, self._felt)
        hand, fingers = self.giver.setpoints(times)
        scene.compensate_payload_gravity()
        tendon, grip_limits = self._gripper_setpoints(times)
        sensordata = scene.run(
            arm, tendon, hand, fingers, self.giver.grip_limits(times), grip_limits
        )
        self._check_stable()
        exact, positions, axes = scene.wrist_stream(sensordata)
        reading = self.wrist.process(exact, self._noise(n), positions, axes)
        rec = scene.process(sensordata, np.zeros((n, 6)), measured=(reading.raw, reading.wrench))
        self._felt = float(rec.partner_lift[-1])
        self._watch_giver_slip(rec, float(times[-1]))
        self._steps += 1
        self._t = self._steps * n * dt
        outcome = self._judge(sensordata, rec, times)
        decisions = self._detect(rec.wrench, float(times[0]))
        reward = 0.0
        if outcome is not None:
            good = is_receive_success(
                outcome, self.scenario.giver, bool(self.judge.collision_times)
            )
            reward = 1.0 if good else -1.0
        obs = self._observation(rec.wrench, rec.held_load)
        info = self._info(rec.wrench, rec.wrench_raw, times, decisions)
        info["reward_outcome"] = reward
        return obs, reward, outcome is not None, False, info

    def _apply(self, arm_command: ReceiveArm, grip: float) -> None:
        """The action's arm part (approach, stop, retract) and grip part (a new command; a
        change between open and closed restarts the fingers from where they are)."""
        if (grip > 0.0) != (self._grip_command > 0.0):
            fingers = self.scene.data.qpos[self.scene.finger_qadr]
            self._tendon = float(fingers.mean())
        self._grip_command = grip
        gen = self.generator
        if arm_command == ReceiveArm.RETRACT and self._phase != "retract":
            self._retract_time = self._t
            self._phase = "retract"
            self._backoff = self._backoff_target()
            self._retract_step = self._steps
        if self._phase == "retract":
            self._retract()
        elif arm_command == ReceiveArm.STOP:
            if self._phase != "stop":
                gen.brake()
                self._stop_time = self._t if self._stop_time is None else self._stop_time
            self._phase = "stop"
        else:
            self._phase = "approach"
            self._track()

    def _retract(self) -> None:
        """Back off along the approach axis to the joint target solved when the retract was
        commanded, then go to the start pose (Ruckig; the arm counts as at rest only there)."""
        if self._backoff is not None:
            if not self.generator.is_at_rest or self._steps == self._retract_step:
                self.generator.track(self._backoff, np.zeros(7))
                return
            self._backoff = None
        self.generator.track(np.array(HOME_Q), np.zeros(7))

    def _watch_giver_slip(self, rec: Any, t: float) -> None:
        """The giver's slip response: the object's offset from the giver's hand against the
        offset when its grip was last set, while both its pads grip in a holding phase."""
        scene = self.scene
        offset = scene.data.xpos[scene.object_body] - scene.data.xpos[scene.hand_body]
        gripping = bool(rec.partner_pads[-1].min() > CONTACT_THRESHOLD_N)
        if not (gripping and self.giver.gripping):
            self._slip_ref = None
            return
        if self._slip_ref is None:
            self._slip_ref = offset.copy()
        elif float(np.linalg.norm(offset - self._slip_ref)) > SLIP_DISTANCE:
            self.giver.slipped(t)
            self._slip_ref = offset.copy()

    def _backoff_target(self) -> FloatArray:
        """The joints that put the pinch point :data:`RETRACT_BACKOFF` behind where it is
        (IK iterated to convergence once, at the retract command)."""
        pinch = self.scene.data.site_xpos[self.scene.pinch_site]
        target = pinch - np.array([RETRACT_BACKOFF, 0.0, 0.0])
        q = self._q_target
        for _ in range(BACKOFF_IK_CALLS):
            q = self.ik.solve(q, target, self._geometry.pinch_mat).q
        return np.asarray(q)

    def _track(self) -> None:
        """Track the object's believed grasp point (IK at the control rate, Ruckig between)
        while the gripper is open; with a grip commanded, hold the last target (the robot
        holds the object where it closed on it, it does not follow it)."""
        assert self.scenario is not None
        if self._grip_command > 0.0:
            self.generator.track(self._q_target, np.zeros(7))
            return
        target = np.clip(self._believed_grasp(), WORKSPACE_LOW, WORKSPACE_HIGH)
        q = self.ik.solve(self._q_target, target, self._geometry.pinch_mat).q
        qd = (q - self._q_target) / self.control_dt
        self._q_target = q
        self.generator.track(q, qd)

    def _believed_grasp(self) -> FloatArray:
        """Where the robot believes the object's grasp point is (m, world)."""
        assert self.scenario is not None
        true = self.scene.data.site_xpos[self.scene.robot_grasp_site]
        return np.asarray(true + np.asarray(self.scenario.pose_error))

    def _gripper_setpoints(self, times: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The tendon set-points (moving at the gripper's speed towards closed, or open) and
        the force limits (both pads: the driver's force while closed; the datasheet's
        smallest force while opening)."""
        spec = ROBOTIQ_2F85
        closing = self._grip_command > 0.0
        goal = GRIPPER_CLOSED if closing else GRIPPER_OPEN
        travel = spec.speed * self.dt_physics * np.arange(1, times.shape[0] + 1)
        if closing:
            tendon = np.minimum(self._tendon + travel, goal)
        else:
            tendon = np.maximum(self._tendon - travel, goal)
        self._tendon = float(tendon[-1])
        force = 2.0 * self._driver.limits(times, self._grip_command)
        if not closing:
            force = np.full(times.shape, 2.0 * spec.force_range[0])
        return tendon, force

    def _judge(self, sensordata: FloatArray, rec: Any, times: FloatArray) -> str | None:
        scene = self.scene
        palm = scene.data.site_xpos[scene.palm_site]
        obj = scene.data.xpos[scene.object_body]
        period = ReceivePeriod(
            times=times,
            contacts=rec.contacts,
            pads=rec.pads,
            giver_pads=rec.partner_pads,
            giver_lift=rec.partner_lift,
            giver_force=rec.partner_force,
            object_height=float(obj[2]),
            object_from_palm=float(np.linalg.norm(obj - palm)),
        )
        status = ReceiveArmStatus(
            time=self._t,
            phase=self._phase,
            at_rest=self.generator.is_at_rest and self._backoff is None,
            retract_time=self._retract_time,
            stop_time=self._stop_time,
        )
        self.judge.record(period, status)
        return self.judge.decide(period, status, self.giver.phase)

    # ------------------------------------------------------------------ obs / info
    def _observation(self, wrench: FloatArray, held_load: FloatArray) -> NDArray[np.float32]:
        scene = self.scene
        obs = np.zeros(self._obs_low.shape[0])
        obs[RECEIVE_OBS.wrench] = wrench[-1]
        obs[RECEIVE_OBS.wrench_mean] = wrench.mean(axis=0)
        obs[RECEIVE_OBS.held_load] = float(held_load.mean())
        obs[RECEIVE_OBS.payload_weight] = self._payload_weight
        pinch = scene.data.site_xpos[scene.pinch_site]
        obs[RECEIVE_OBS.object_rel] = self._believed_grasp() - pinch
        obs[RECEIVE_OBS.phase.start + RECEIVE_PHASES.index(self._phase)] = 1.0
        fingers = float(scene.data.qpos[scene.finger_qadr].sum())
        obs[RECEIVE_OBS.gripper_opening] = min(max(GRIPPER_SPAN - fingers, 0.0), 0.2)
        obs[RECEIVE_OBS.grip_command] = self._grip_command
        obs[RECEIVE_OBS.grip_measured] = self._grip_measured()
        obs[RECEIVE_OBS.time] = self._t
        if self.detector is not None:
            obs[RECEIVE_OBS.detector] = self.detector.probabilities
        np.minimum(np.maximum(obs, self._obs_low, out=obs), self._obs_high, out=obs)
        return obs.astype(np.float32)

    def _info(
        self,
        wrench: FloatArray,
        wrench_raw: FloatArray,
        times: FloatArray,
        decisions: list[tuple[float, FloatArray]],
    ) -> dict[str, Any]:
        truth = self._truth_dict()
        assert self.scenario is not None
        truth.update(giver=self.scenario.giver, giver_phase=self.giver.phase)
        own = {
            "grip_command": float(self._grip_command),
            "grip_force": self._grip_measured(),
            "giver_phase": self.giver.phase,
        }
        return self._info_layout(wrench, wrench_raw, times, truth, decisions, own)


__all__ = ["ReceiveEnv"]
