"""What the two env classes on the hand-over scene share: the base class and its checks.

:class:`~handover_gym.envs.handover.HandOverEnv` (the robot hands the object to a person) and
:class:`~handover_gym.envs.receive.ReceiveEnv` (it takes the object from one) both derive from
:class:`SceneEnv`: it builds the MuJoCo scene and its render settings, the arm's Ruckig
generator and IK, and does what both do alike on every reset and step (the seed and option
checks, the scenario to replay or draw, the detector's decisions checked, the instability
check, the shared keys of ``info``), pickling from the constructor's arguments, ``render``
and ``close``. Each class keeps its documentation page (its class docstring), its contract,
its judge and its episode logic. The argument checks are flat functions.
"""

from __future__ import annotations

import copy
import os
from collections.abc import Callable, Mapping, Sequence
from typing import Any, ClassVar, Protocol, Self, TypeVar, cast

import gymnasium as gym
import mujoco
import numpy as np
from numpy.typing import NDArray

from handover_gym.detectors import check_probability_vector
from handover_gym.envs.handover_scene import ARM_JOINTS, HandOverScene, SceneOptions
from handover_gym.envs.spaces import DETECTOR_CLASSES
from handover_gym.trajectories import ArmLimits, DampedLeastSquaresIK, JointTrajectoryGenerator

FloatArray = NDArray[np.float64]
ObsT = TypeVar("ObsT")
ActT = TypeVar("ActT")

#: The largest control period (physics steps): the static window measured before an episode
#: (100 ms at 1 kHz) must hold one period.
MAX_FRAME_SKIP = 100
#: MuJoCo's warnings of a diverging simulation.
_UNSTABLE = np.array(
    [
        int(mujoco.mjtWarning.mjWARN_BADQACC),
        int(mujoco.mjtWarning.mjWARN_BADQPOS),
        int(mujoco.mjtWarning.mjWARN_BADQVEL),
    ]
)


class SimulationUnstable(RuntimeError):
    """The physics diverged: the episode cannot be scored."""


class Detector(Protocol):
    """Streaming detector protocol (docs/interfaces.md)."""

    classes_: Sequence[str]
    rate_hz: float

    def reset(self) -> None: ...

    def push(self, samples: FloatArray, t0: float, dt: float) -> list[tuple[float, FloatArray]]: ...

    @property
    def probabilities(self) -> FloatArray: ...


class Judge(Protocol):
    """What :class:`SceneEnv` asks of an env's judge (``EpisodeJudge``, ``ReceiveJudge``)."""

    outcome: str | None

    def outcome_at_time_limit(self) -> str: ...

    def truth(self) -> Any: ...


class Replayable(Protocol):
    """A scenario class: :func:`episode_scenario` replays one from its dict."""

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Self: ...


ScenarioT = TypeVar("ScenarioT", bound=Replayable)


def own_detector(detector: object) -> Detector | None:
    """The env's own streaming detector for ``detector``: loaded afresh from a bundled name or
    a model path, or a copy of a given detector object (never shared between envs)."""
    if detector is None:
        return None
    if isinstance(detector, str | os.PathLike):
        from handover_gym.detectors import load_detector

        try:
            own: Any = load_detector(detector)
        except (ValueError, OSError) as err:
            raise ValueError(f"detector={str(detector)!r}: {err}") from err
    else:
        for attr in ("push", "reset", "probabilities", "classes_"):
            if not hasattr(detector, attr):
                raise TypeError(
                    f"detector must be None, a model name or path, or a streaming detector "
                    f"(missing {attr!r}); got {type(detector).__name__}"
                )
        own = copy.deepcopy(detector)
    classes = tuple(own.classes_)
    if classes != DETECTOR_CLASSES:
        raise ValueError(
            f"detector classes must be {DETECTOR_CLASSES} in this order, got {classes}"
        )
    return cast(Detector, own)


def checked_seed(seed: Any) -> int | None:
    """A reset seed: None or an int >= 0 (NumPy integers too, not bools)."""
    if seed is not None and (
        not isinstance(seed, int | np.integer) or isinstance(seed, bool | np.bool_)
    ):
        raise TypeError(f"seed must be None or an int >= 0, got {type(seed).__name__}")
    if seed is not None and seed < 0:
        raise ValueError(f"seed must be None or an int >= 0, got {seed!r}")
    return None if seed is None else int(seed)


def checked_frame_skip(frame_skip: Any) -> int:
    """The control period in physics steps, an int in [1, :data:`MAX_FRAME_SKIP`]."""
    if (
        isinstance(frame_skip, bool)
        or not isinstance(frame_skip, int | np.integer)
        or not 1 <= frame_skip <= MAX_FRAME_SKIP
    ):
        raise ValueError(
            f"frame_skip must be an int in [1, {MAX_FRAME_SKIP}] (physics steps of 1 ms per "
            f"env step: at most the static window measured before an episode), got "
            f"{frame_skip!r}"
        )
    return int(frame_skip)


def check_render(model: mujoco.MjModel, width: Any, height: Any, camera: Any) -> None:
    """The render size within the scene's offscreen buffer, a camera the scene has."""
    for name, size, limit in (
        ("width", width, model.vis.global_.offwidth),
        ("height", height, model.vis.global_.offheight),
    ):
        if isinstance(size, bool) or not isinstance(size, int | np.integer):
            raise TypeError(f"{name} must be an int (px), got {type(size).__name__}")
        if not 1 <= size <= limit:
            raise ValueError(
                f"{name} must be in [1, {limit}] px (the scene's offscreen buffer), got {size!r}"
            )
    cameras = [model.camera(i).name for i in range(model.ncam)]
    if not isinstance(camera, str) or camera not in cameras:
        raise ValueError(f"camera must be one of {cameras}, got {camera!r}")


def brake_kwargs(limits: ArmLimits | None) -> dict[str, Any]:
    """The generator's braking limits from a real arm's datasheet (none: tracking limits)."""
    if limits is None:
        return {}
    return {
        "brake_acceleration": list(limits.max_acceleration),
        "brake_jerk": list(limits.max_jerk),
    }


def episode_scenario(
    options: Mapping[str, Any] | None, kind: type[ScenarioT], draw: Callable[[], ScenarioT]
) -> ScenarioT:
    """The episode's scenario: ``options["scenario"]`` (a ``kind`` or its dict) replayed, or
    ``draw()``; any other option is a ValueError."""
    options = dict(options or {})
    scenario = options.pop("scenario", None)
    if options:
        raise ValueError(f"unknown reset options {sorted(options)}; known: ['scenario']")
    if scenario is None:
        return draw()
    if isinstance(scenario, dict):
        return kind.from_dict(scenario)
    if not isinstance(scenario, kind):
        raise TypeError(
            f"scenario must be a {kind.__name__} or dict, got {type(scenario).__name__}"
        )
    return scenario


def detector_info(decisions: list[tuple[float, FloatArray]]) -> dict[str, list[Any]]:
    """``info["detector"]``: the period's decisions as plain floats."""
    return {
        "times": [float(tt) for tt, _ in decisions],
        "probabilities": [[float(p) for p in probs] for _, probs in decisions],
    }


class SceneEnv(gym.Env[ObsT, ActT]):
    """The base of the env classes on the hand-over scene (see the module's docstring).

    A subclass's ``__init__`` stores its arguments as passed in ``_init_kwargs``, sets
    ``frame_skip``, calls :meth:`_build_scene` and :meth:`_build_arm`, and sets ``detector``
    and ``scenario = None``; its ``reset`` starts with :meth:`_start_reset`, sets ``judge``
    and calls :meth:`_watch_stability`; its ``step`` starts with :meth:`_check_running`.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}  # noqa: RUF012 (gym API)
    #: The TypeError's message of a pickle or a copy after ``reset()``.
    _COPY_REFUSED: ClassVar[str]

    _init_kwargs: dict[str, Any]
    frame_skip: int
    scene: HandOverScene
    generator: JointTrajectoryGenerator
    ik: DampedLeastSquaresIK
    detector: Detector | None
    scenario: object | None
    judge: Judge
    _t: float
    _phase: str
    _grip_command: float
    _unstable_seen: NDArray[np.int64]

    def _build_scene(
        self, options: SceneOptions, render_mode: str | None, width: int, height: int, camera: str
    ) -> None:
        """The scene, its render settings (checked here, not at the first render), the
        physics time step and the control period (``frame_skip`` physics steps)."""
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode={render_mode!r} is not one of {self.metadata['render_modes']}"
            )
        self.render_mode = render_mode
        self.width, self.height, self.camera = width, height, camera
        self.scene = HandOverScene(options)
        check_render(self.scene.model, width, height, camera)
        self.dt_physics = float(self.scene.model.opt.timestep)
        self.control_dt = self.dt_physics * self.frame_skip
        self._renderer: mujoco.Renderer | None = None

    def _build_arm(
        self, velocity: float, acceleration: float, jerk: float, brake: ArmLimits | None
    ) -> None:
        """Ruckig for the 7 joints at the physics rate: the tracking limits (rad/s, rad/s²,
        rad/s³) and, for a stop, the arm's braking limits (``brake``; None brakes with the
        tracking limits); the pinch point's IK (two iterations a control period)."""
        self.generator = JointTrajectoryGenerator(
            7,
            max_velocity=[velocity] * 7,
            max_acceleration=[acceleration] * 7,
            max_jerk=[jerk] * 7,
            dt=self.dt_physics,
            q_min=self.scene.arm_range[:, 0],
            q_max=self.scene.arm_range[:, 1],
            **brake_kwargs(brake),
        )
        self.ik = DampedLeastSquaresIK(
            self.scene.model, "pinch", ARM_JOINTS, damping=1e-2, max_iterations=2
        )

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle (and ``copy.deepcopy``) rebuild the env from its arguments; mid-episode
        that would silently give a fresh env, so it is refused."""
        if self.scenario is not None:
            raise TypeError(self._COPY_REFUSED)
        return (_rebuild, (type(self), self._init_kwargs))

    # ------------------------------------------------------------------ reset / step
    def _start_reset(self, seed: Any, options: Any) -> None:
        """The reset's checks (``seed``: None or an int >= 0; ``options``: None or a dict),
        then Gymnasium's seeding of ``np_random``."""
        seed = checked_seed(seed)
        if options is not None and not isinstance(options, Mapping):
            raise TypeError(f"options must be None or a dict, got {type(options).__name__}")
        super().reset(seed=seed)

    def _watch_stability(self) -> None:
        """Count MuJoCo's instability warnings from here on (:meth:`_check_stable`)."""
        self._unstable_seen = self.scene.warning_counts[_UNSTABLE].copy()

    def _check_running(self) -> None:
        """A step needs a reset, and an episode that has not ended."""
        if self.scenario is None:
            raise RuntimeError("call reset() before step()")
        if self.judge.outcome is not None:
            raise RuntimeError("the episode has ended; call reset()")

    def _check_stable(self) -> None:
        """An unstable simulation is an error, never an outcome: MuJoCo flags bad
        accelerations (and resets its state) when the physics diverges."""
        grown = self.scene.warning_counts[_UNSTABLE] > self._unstable_seen
        if np.logical_or.reduce(grown):  # .any(), unwrapped
            kind = _UNSTABLE[int(np.argmax(grown))]
            raise SimulationUnstable(
                f"the simulation became unstable at t = {self._t:.3f} s "
                f"({mujoco.mjtWarning(kind).name}); scenario: {self.scenario}"
            )

    def _detect(self, wrench: FloatArray, t0: float) -> list[tuple[float, FloatArray]]:
        """The detector's decisions on the period's compensated wrench (first sample at
        ``t0``, s), each checked to be a probability vector; none without a detector."""
        if self.detector is None:
            return []
        decisions = self.detector.push(wrench, t0, self.dt_physics)
        for _, probs in decisions:
            check_probability_vector(probs, len(DETECTOR_CLASSES), "the detector's output")
        return decisions

    def outcome_at_time_limit(self) -> str:
        """The outcome of the episode if a time limit cuts it now (see ``Episode End``)."""
        return self.judge.outcome_at_time_limit()

    # ------------------------------------------------------------------ obs / info
    def _grip_measured(self) -> float:
        """The grip force the gripper's motor applies (N per pad): its current, the tendon
        actuator's force over the two pads."""
        return 0.5 * abs(float(self.scene.data.actuator_force[self.scene.gripper_act]))

    def _truth_dict(self, *sequences: str) -> dict[str, Any]:
        """The judge's truth as a dict, its collisions and the ``sequences`` named as lists."""
        truth: dict[str, Any] = self.judge.truth()._asdict()
        for name in ("collision_times", "collision_objects", *sequences):
            truth[name] = list(truth[name])
        return truth

    def _info_layout(
        self,
        wrench: FloatArray,
        wrench_raw: FloatArray,
        times: FloatArray,
        truth: dict[str, Any],
        decisions: list[tuple[float, FloatArray]],
        own: dict[str, Any],
    ) -> dict[str, Any]:
        """``info`` in its order: the period's wrench, its times and the phase, the class's
        ``own`` keys (in their order), the outcome, the truth and the detector's decisions."""
        return {
            "ft": wrench,
            "ft_raw": wrench_raw,
            "ft_time": times,
            "time": self._t,
            "phase": self._phase,
            **own,
            "outcome": truth["outcome"],
            "truth": truth,
            "detector": detector_info(decisions),
        }

    # ------------------------------------------------------------------ render / close
    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode; pass render_mode='rgb_array'")
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.scene.model, self.height, self.width)
        self._renderer.update_scene(self.scene.data, camera=self.camera)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _rebuild(cls: type[SceneEnv[Any, Any]], kwargs: dict[str, Any]) -> SceneEnv[Any, Any]:
    return cls(**kwargs)


__all__ = [
    "MAX_FRAME_SKIP",
    "Detector",
    "Judge",
    "Replayable",
    "SceneEnv",
    "SimulationUnstable",
    "brake_kwargs",
    "check_render",
    "checked_frame_skip",
    "checked_seed",
    "detector_info",
    "episode_scenario",
    "own_detector",
]
