"""Squeeze-v0: squeeze a soft object with a gripper and tell which object it is."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from handover_gym.envs.squeeze.grippers import GripperSpec, get_gripper
from handover_gym.envs.squeeze.model import (
    MODELS,
    SqueezeCommand,
    SqueezeResult,
    fits,
    simulate_squeeze,
)
from handover_gym.envs.squeeze.objects import SoftObject, get_object
from handover_gym.envs.squeeze.objects import object_set as _object_set

__all__ = ["DEFAULT_FORCE_LEVELS", "OBS_INDEX", "OBS_TABLE", "PHASES", "SqueezeEnv"]

#: Phases of one episode, in the order of the observation's one-hot block.
PHASES: tuple[str, ...] = ("idle", "closing", "holding", "releasing", "done")

#: The observation, one row per index: (name, meaning, unit, min, max). The class docstring
#: documents the same table and a test checks the two against ``observation_space``.
OBS_TABLE: tuple[tuple[str, str, str, float, float], ...] = (
    ("position", "position channel, latest sample (see below)", "m, rad or -", 0.0, 3.5),
    ("effort", "effort channel, latest sample (see below)", "A, N, N·m or -", 0.0, 250.0),
    ("position_start", "position channel at the start of the squeeze", "m, rad or -", 0.0, 3.5),
    ("effort_peak", "largest effort sample so far", "A, N, N·m or -", 0.0, 250.0),
    ("time", "time since the squeeze started", "s", 0.0, 1000.0),
    ("speed", "commanded closing speed", "m/s", 0.0, 0.2),
    ("force_threshold", "commanded force threshold", "N", 0.0, 250.0),
    ("phase_idle", "1 before the closing command", "-", 0.0, 1.0),
    ("phase_closing", "1 while closing towards the threshold", "-", 0.0, 1.0),
    ("phase_holding", "1 while holding at the threshold", "-", 0.0, 1.0),
    ("phase_releasing", "1 while opening", "-", 0.0, 1.0),
    ("phase_done", "1 once the recording has ended", "-", 0.0, 1.0),
)  # fmt: skip
OBS_INDEX: dict[str, int] = {row[0]: i for i, row in enumerate(OBS_TABLE)}

#: Default force thresholds per gripper, N (within each gripper's datasheet range).
DEFAULT_FORCE_LEVELS: dict[str, tuple[float, ...]] = {
    "2f85": (20.0, 40.0, 80.0, 160.0),
    "rg6": (25.0, 40.0, 70.0, 120.0),
    "softhand": (5.0, 10.0, 20.0, 40.0),
    "barrett": (2.0, 6.0, 10.0, 14.0),
}

#: Reset options Squeeze-v0 understands.
RESET_OPTIONS: tuple[str, ...] = ("object",)


#: Longest control period, s (the slowest squeeze lasts about 70 s; the info arrays hold a
#: period's samples, so the bound also bounds their size: 100 s × 50 Hz × 2 channels).
MAX_CONTROL_PERIOD = 100.0


def _real(name: str, value: object) -> float:
    """``value`` as a finite float, or ``ValueError`` / ``TypeError`` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise TypeError(f"{name}: expected a real number, got {value!r}")
    try:
        out = float(value)
    except OverflowError:
        raise ValueError(f"{name}: {value!r} is beyond the float range") from None
    if not math.isfinite(out):
        raise ValueError(f"{name}: expected a finite number, got {value!r}")
    return out


def _checked_values(
    name: str, values: object, check: Callable[[float], float]
) -> tuple[float, ...]:
    """A non-empty list or tuple of real numbers, each passed through ``check``."""
    if not isinstance(values, list | tuple):
        raise TypeError(f"{name}: expected a list or tuple of numbers, got {values!r}")
    if not values:
        raise ValueError(f"{name}: expected at least one value")
    out = []
    for v in values:
        try:
            out.append(check(_real(name, v)))
        except ValueError as err:
            raise ValueError(f"{name}: {err}") from None
    return tuple(out)


def _select_objects(
    gripper: GripperSpec, object_set: str, objects: tuple[str, ...] | list[str] | None
) -> tuple[SoftObject, ...]:
    """The env's objects: the set, or the named ones of it; all must fit the gripper."""
    candidates = in_set = _object_set(object_set)
    if objects is not None:
        if not isinstance(objects, list | tuple) or not all(isinstance(n, str) for n in objects):
            raise TypeError(f"objects: expected a list or tuple of object names, got {objects!r}")
        names = [o.name for o in in_set]
        for name in objects:
            if name not in names:
                raise ValueError(f"objects: {name!r} is not in the object set {object_set!r}")
        if not objects:
            raise ValueError("objects: expected at least one object name")
        candidates = tuple(get_object(n) for n in objects)
    for o in candidates:
        if not fits(gripper, o):
            raise ValueError(f"objects: {o.name!r} does not fit the {gripper.name} gripper")
    return candidates


def _check_weights(**weights: object) -> None:
    """``ValueError`` / ``TypeError`` naming the weight unless each is a finite number >= 0."""
    for name, value in weights.items():
        if _real(name, value) < 0:
            raise ValueError(f"{name}: expected a finite number >= 0, got {value!r}")


class SqueezeEnv(gym.Env[NDArray[np.float32], NDArray[np.int64]]):
    """Squeeze a soft object once with a gripper, then name the object (active haptic sensing).

    ## Description

    A simulated version of the CTU thesis's haptic classification set-up. One of the study's
    hands (Robotiq 2F-85, OnRobot RG6, qb SoftHand or Barrett Hand BH8-282, see
    :mod:`handover_gym.envs.squeeze.grippers`) squeezes one soft object from an object set
    (the study's 9 ordinary objects, 20 polyurethane foams or 6-foam subset, its Tables
    2.1-2.3) and releases it, recording the hand's channels at its rate (2 channels at 50 Hz
    for the 2F-85 and RG6, 2 at 10 Hz for the SoftHand, 107 at 40 Hz for the Barrett Hand).
    The agent chooses how to squeeze (closing speed and force threshold), watches the
    recording come in, and ends the episode by naming the object: a reward for the right
    label, a cost for time and for squeezing harder than the object tolerates.

    One episode is one squeeze. The squeeze is simulated by
    :func:`handover_gym.envs.squeeze.model.simulate_squeeze` (the lumped viscoelastic model
    by default, MuJoCo flex solids with ``model="flex"``), the same function the dataset
    generator uses; the env reveals its recording one control period at a time.

    ## Action Space

    ``MultiDiscrete([n_speeds, n_force_levels, n_labels + 1])``:

    | index | meaning | values |
    | --- | --- | --- |
    | 0 | closing speed, index into ``speeds`` | used on the first step only |
    | 1 | force threshold, index into ``force_levels`` | used on the first step only |
    | 2 | decision: 0 = keep watching, k > 0 = "the object is label k - 1" | ends the episode |

    On the first step, components 0 and 1 start the squeeze (a decision on the first step
    guesses without squeezing). Later steps ignore them.

    ## Observation Space

    ``Box(12,)`` of float32:

    | index | name | meaning | unit | min | max |
    | --- | --- | --- | --- | --- | --- |
    | 0 | position | position channel, latest sample (see below) | m, rad or - | 0 | 3.5 |
    | 1 | effort | effort channel, latest sample (see below) | A, N, N·m or - | 0 | 250 |
    | 2 | position_start | position channel at the start of the squeeze | m, rad or - | 0 | 3.5 |
    | 3 | effort_peak | largest effort sample so far | A, N, N·m or - | 0 | 250 |
    | 4 | time | time since the squeeze started | s | 0 | 1000 |
    | 5 | speed | commanded closing speed | m/s | 0 | 0.2 |
    | 6 | force_threshold | commanded force threshold | N | 0 | 250 |
    | 7 | phase_idle | 1 before the closing command | - | 0 | 1 |
    | 8 | phase_closing | 1 while closing towards the threshold | - | 0 | 1 |
    | 9 | phase_holding | 1 while holding at the threshold | - | 0 | 1 |
    | 10 | phase_releasing | 1 while opening | - | 0 | 1 |
    | 11 | phase_done | 1 once the recording has ended | - | 0 | 1 |

    "position" and "effort" are the hand's channels ``GripperSpec.obs_channels``: jaw gap (m)
    and motor current (A) on the 2F-85; width (m) and force (N) on the RG6; motor position and
    current scaled to [0, 1] on the SoftHand; finger 1's inner joint (rad) and finger 3's
    fingertip torque (N·m) on the Barrett Hand.

    ``info`` has the same keys, shapes and dtypes at reset and at every step (so vector envs
    and dataset tools can stack it). The step's recording is ``info["channels"]``, an array of
    ``max_samples × n_channels`` (``max_samples = floor(control_period × rate) + 1``) whose
    first ``info["n_samples"]`` rows are the new samples and the rest zeros (not NaN:
    Gymnasium's determinism checks compare infos with ``==``), in the units of
    ``info["units"]``; ``info["channel_time"]`` (s) and ``info["truth"]["force"]`` (N) are
    padded alike. ``info["outcome"]`` and ``info["decision"]`` are ``""`` until the agent
    decides, then ``"correct"`` / ``"wrong"`` and the named label.

    ## Rewards

    The reward is the sum of three terms, each in ``info`` as ``reward_<term>``:

    * ``reward_label`` = ``label_weight`` when the decided label is right, 0 otherwise;
    * ``reward_time`` = -``time_weight`` × ``control_period`` on every step (cost of time, /s);
    * ``reward_force`` = -``force_weight`` × (increase this step of the excess of the peak
      squeezing force over the object's limit ``max_force``) / ``max_force``.

    ## Starting State

    ``reset`` picks the object uniformly from the object set with ``self.np_random`` (or
    ``options={"object": name}``); the squeeze's variability (object size ±1 %, stiffness
    ±3 %, contact area ±3 %, starting clearance 2-8 mm) and the sensor noise also come from
    ``self.np_random``. The fingers start open around the object, nothing recorded yet.

    ## Episode End

    * Termination: the agent decides a label (action component 2 > 0).
    * Truncation: 200 steps (``max_episode_steps`` in the registration); with the default
      0.5 s control period that is 100 s, longer than the slowest squeeze (≈ 70 s).

    ## Arguments

    | argument | type | default | unit | meaning |
    | --- | --- | --- | --- | --- |
    | gripper | str | "2f85" | - | "2f85", "rg6", "softhand" or "barrett" |
    | object_set | str | "foams6" | - | "everyday", "foams" or "foams6" |
    | objects | tuple[str, ...] or None | None | - | narrow the set (labels in this order) |
    | speeds | tuple[float, ...] or None | study speeds | m/s | closing speeds to choose from |
    | force_levels | tuple[float, ...] or None | per gripper | N | force thresholds to choose from |
    | model | str | "lumped" | - | "lumped", "flex" (validation) or "lumped-mujoco" (check) |
    | control_period | float | 0.5 | s | recording time per step, in (0, 100] |
    | label_weight | float | 1.0 | - | weight of reward_label |
    | time_weight | float | 0.01 | 1/s | weight of reward_time |
    | force_weight | float | 1.0 | - | weight of reward_force |
    | render_mode | str or None | None | - | None or "rgb_array" (a top view, 240 × 320) |

    Unknown names, speeds outside the gripper's range, thresholds it cannot reach, weights
    that are negative or not finite and unknown reset options raise ``ValueError`` naming the
    argument; actions that are not integers raise ``ValueError``; ``step`` before ``reset`` or
    after the episode ended raises ``RuntimeError``.

    ## Version History

    * v0: the CTU study's own objects (its Tables 2.1-2.3) squeezed by its four hands,
      Barrett Hand included; ``info`` has one structure at every step and at reset
      (fixed-size, zero-padded recordings with a sample count; ``outcome`` and ``decision``
      as strings); bad weights, non-integer actions, unknown reset options, ``step`` before
      ``reset`` and after the end are refused; ``render_mode="rgb_array"``. (How it came to
      be is in ``docs/changelog.md``.)
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 2}  # noqa: RUF012

    def __init__(
        self,
        gripper: str = "2f85",
        object_set: str = "foams6",
        objects: tuple[str, ...] | list[str] | None = None,
        speeds: tuple[float, ...] | list[float] | None = None,
        force_levels: tuple[float, ...] | list[float] | None = None,
        model: str = "lumped",
        control_period: float = 0.5,
        label_weight: float = 1.0,
        time_weight: float = 0.01,
        force_weight: float = 1.0,
        render_mode: str | None = None,
    ) -> None:
        for name, value in (("gripper", gripper), ("object_set", object_set), ("model", model)):
            if not isinstance(value, str):
                raise TypeError(f"{name}: expected a str, got {value!r}")
        self.gripper: GripperSpec = get_gripper(gripper)
        self.objects: tuple[SoftObject, ...] = _select_objects(self.gripper, object_set, objects)
        self.object_set = object_set
        g = self.gripper
        self.speeds = _checked_values(
            "speeds", g.study_speeds if speeds is None else speeds, g.check_speed
        )
        levels = DEFAULT_FORCE_LEVELS[g.name] if force_levels is None else force_levels
        self.force_levels = _checked_values("force_levels", levels, g.check_force)
        if model not in MODELS:
            raise ValueError(f"model: unknown deformation model {model!r}; known: {MODELS}")
        period = _real("control_period", control_period)
        if not (0 < period <= MAX_CONTROL_PERIOD):
            raise ValueError(
                f"control_period: expected a time in (0, {MAX_CONTROL_PERIOD:g}] s, "
                f"got {control_period!r}"
            )
        if render_mode is not None and (
            not isinstance(render_mode, str) or render_mode not in self.metadata["render_modes"]
        ):
            raise ValueError(
                f"render_mode: expected None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        _check_weights(
            label_weight=label_weight, time_weight=time_weight, force_weight=force_weight
        )
        self.model = model
        self.control_period = period
        self.label_weight = float(label_weight)
        self.time_weight = float(time_weight)
        self.force_weight = float(force_weight)
        self.max_samples = math.floor(self.control_period * self.gripper.sample_rate) + 1
        self.render_mode = render_mode

        self.labels: tuple[str, ...] = tuple(o.name for o in self.objects)
        self.action_space = spaces.MultiDiscrete(
            [len(self.speeds), len(self.force_levels), len(self.labels) + 1]
        )
        low = np.array([row[3] for row in OBS_TABLE], dtype=np.float32)
        high = np.array([row[4] for row in OBS_TABLE], dtype=np.float32)
        self._obs_low, self._obs_high = low, high
        self.observation_space = spaces.Box(low, high, dtype=np.float32)

        self._object: SoftObject = self.objects[0]
        self._squeeze: SqueezeResult | None = None
        self._command: SqueezeCommand | None = None
        self._cursor = 0  # number of recorded samples revealed
        self._time = 0.0
        self._excess = 0.0
        self._started = False  # reset() has been called
        self._ended = False  # the agent has decided
        self._decision = ""

    # ------------------------------------------------------------------------------ helpers

    def _phase(self) -> str:
        sq = self._squeeze
        if sq is None:
            return "idle"
        if self._cursor >= len(sq.time):
            return "done"
        t = self._time
        stop = sq.threshold_time if math.isfinite(sq.threshold_time) else sq.release_time
        if t < stop:
            return "closing"
        if t < sq.release_time:
            return "holding"
        return "releasing"

    def _observation(self) -> NDArray[np.float32]:
        obs = np.zeros(len(OBS_TABLE), dtype=np.float32)
        sq = self._squeeze
        pos, eff = self.gripper.obs_channels
        if sq is not None and self._cursor > 0:
            seen = sq.channels[: self._cursor]
            obs[OBS_INDEX["position"]] = seen[-1, pos]
            obs[OBS_INDEX["effort"]] = seen[-1, eff]
            obs[OBS_INDEX["position_start"]] = seen[0, pos]
            obs[OBS_INDEX["effort_peak"]] = seen[:, eff].max()
        obs[OBS_INDEX["time"]] = self._time
        if self._command is not None:
            obs[OBS_INDEX["speed"]] = self._command.speed
            obs[OBS_INDEX["force_threshold"]] = self._command.force_threshold
        obs[OBS_INDEX["phase_" + self._phase()]] = 1.0
        return np.clip(obs, self._obs_low, self._obs_high)

    def _info(self, lo: int, hi: int, rewards: tuple[float, float, float]) -> dict[str, Any]:
        """The info dict: the same keys, shapes and dtypes at reset and at every step."""
        m, n_ch = self.max_samples, self.gripper.n_channels
        channels = np.zeros((m, n_ch))
        times = np.zeros(m)
        force = np.zeros(m)
        sq = self._squeeze
        k = hi - lo
        if sq is not None and k > 0:
            channels[:k], times[:k], force[:k] = sq.channels[lo:hi], sq.time[lo:hi], sq.force[lo:hi]
        outcome = ""
        if self._ended:
            outcome = "correct" if self._decision == self._object.name else "wrong"
        return {
            "channels": channels,
            "n_samples": k,
            "channel_time": times,
            "channel_names": self.gripper.channels,
            "units": self.gripper.units,
            "time": float(self._time),
            "phase": self._phase(),
            "labels": self.labels,
            "scenario": {"object": self._object.name, "gripper": self.gripper.name},
            "reward_label": float(rewards[0]),
            "reward_time": float(rewards[1]),
            "reward_force": float(rewards[2]),
            "outcome": outcome,
            "decision": self._decision,
            "truth": {
                "object": self._object.name,
                "label": self.labels.index(self._object.name),
                "force": force,
                "peak_force": 0.0 if sq is None else float(np.max(sq.force[:hi], initial=0.0)),
                "max_force": float(self._object.max_force),
            },
        }

    def render(self) -> NDArray[np.uint8] | None:
        """``render_mode="rgb_array"``: the fingertips, the object and the force now.

        A (240, 320, 3) uint8 top view (:func:`handover_gym.envs.squeeze.render.draw_squeeze`);
        None without a render mode.
        """
        if self.render_mode is None:
            return None
        from handover_gym.envs.squeeze.render import draw_squeeze

        o, sq, k = self._object, self._squeeze, self._cursor
        if sq is None or k == 0:
            gap, strain, force = min(o.width + 0.004, self.gripper.max_opening), 0.0, 0.0
        else:
            gap, strain, force = (
                float(sq.gap[k - 1]),
                float(sq.strain[k - 1]),
                float(sq.force[k - 1]),
            )
        return draw_squeeze(gap, o.width, strain, force, o.max_force, self.gripper.max_opening)

    # ---------------------------------------------------------------------------- Gym API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        if seed is not None and (
            isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0
        ):
            raise ValueError(f"seed: expected None or an integer >= 0, got {seed!r}")
        if options is not None and not isinstance(options, dict):
            raise TypeError(f"options: expected a dict or None, got {options!r}")
        super().reset(seed=None if seed is None else int(seed))
        unknown = sorted(set(options or {}) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(f"options: unknown reset options {unknown}; known: {RESET_OPTIONS}")
        name = (options or {}).get("object")
        if name is None:
            self._object = self.objects[int(self.np_random.integers(len(self.objects)))]
        else:
            if name not in self.labels:
                raise ValueError(f"options['object']: {name!r} is not one of {self.labels}")
            self._object = get_object(name)
        self._squeeze = None
        self._command = None
        self._cursor = 0
        self._time = 0.0
        self._excess = 0.0
        self._started = True
        self._ended = False
        self._decision = ""
        return self._observation(), self._info(0, 0, (0.0, 0.0, 0.0))

    def step(
        self, action: NDArray[np.int64]
    ) -> tuple[NDArray[np.float32], SupportsFloat, bool, bool, dict[str, Any]]:
        if not self._started:
            raise RuntimeError("call reset() before step()")
        if self._ended:
            raise RuntimeError("the episode has ended; call reset()")
        raw = np.asarray(action)
        if not (np.issubdtype(raw.dtype, np.integer) and raw.shape == (3,)):
            raise ValueError(f"action: expected 3 integers of {self.action_space}, got {action!r}")
        act = raw.astype(np.int64)
        if not self.action_space.contains(act):
            raise ValueError(f"action: expected one of {self.action_space}, got {action!r}")
        decision = int(act[2])
        lo = self._cursor
        reward_label = 0.0
        terminated = decision > 0
        if terminated:
            self._ended = True
            self._decision = self.labels[decision - 1]
            correct = self._decision == self._object.name
            reward_label = self.label_weight if correct else 0.0
        else:
            if self._squeeze is None:
                self._command = SqueezeCommand(self.speeds[act[0]], self.force_levels[act[1]])
                self._squeeze = simulate_squeeze(
                    self.gripper, self._object, self._command, self.np_random, model=self.model
                )
            self._time += self.control_period
            cursor = int(np.searchsorted(self._squeeze.time, self._time, side="right"))
            self._cursor = min(cursor, self._cursor + self.max_samples)
        hi = self._cursor
        reward_time = -self.time_weight * self.control_period
        peak = 0.0 if self._squeeze is None else float(np.max(self._squeeze.force[:hi], initial=0))
        excess = max(0.0, peak - self._object.max_force) / self._object.max_force
        reward_force = -self.force_weight * (excess - self._excess)
        self._excess = excess
        reward = reward_label + reward_time + reward_force
        info = self._info(lo, hi, (reward_label, reward_time, reward_force))
        return self._observation(), float(reward), terminated, False, info
