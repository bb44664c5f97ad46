"""``validate-physics`` rows for a grip-commanding version (HandOver-v2): the gripper, slip,
the probe, the partner's slip response and the tug of war.

Each group is measured in simulation by one ``measure_*`` function (the only code here that
touches an env; a few seconds each) and turned into :class:`~handover_gym.evaluation.
physics_report.Row` values by the matching ``*_rows`` function, which takes the measured
figures only (tested on made-up figures). :func:`grip_rows` runs them all.

============================ ===============================================================
group                        what is measured (reference)
============================ ===============================================================
gripper                      the pads' force per ladder level (the command), the force's 63 %
                             response to a step (the 20 ms design lag), the 15 Hz driver's
                             first response (at most one driver period), the fingers'
                             opening speed after a release (the 2F-85 datasheet's 150 mm/s)
slip                         the smallest ladder level that holds 0, 1, 2 rings still
                             (friction: ``2 mu F >= m g``) and the slide at the level below
probe                        the wrist's force change along the probe for a firm grasp, a weak
                             grasp and a miss (resists / little / nothing), the apparent
                             stiffness beside the partner's hand servo (a design value)
partner's slip response      slip to grip rise (the scenario's latency, Cole & Abbs 1988)
tug of war                   the partner's peak pull, robot holding vs graded release (KTH)
============================ ===============================================================

The env is read through ``info`` and ``env.unwrapped.scene`` (the pads' touch sensors, the
object's and the partner's hand's positions, the pinch site); nothing here changes the env.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from handover_gym.envs import calibration as cal
from handover_gym.envs.gripper import ROBOTIQ_2F85, ROBOTIQ_2F85_DRIVER
from handover_gym.envs.handover import HandOverEnv
from handover_gym.envs.judge import CONTACT_THRESHOLD
from handover_gym.envs.partner import SLIP_SPEED
from handover_gym.envs.scenario import SLIP_RESPONSE_LATENCY_S, Scenario
from handover_gym.envs.spaces import (
    GRIP_LADDER_N,
    HOLD_LEVEL,
    OBS,
    PROBE_TIME,
    RINGS,
    ArmCommand,
)
from handover_gym.evaluation.physics_report import Row, _fmt

FloatArray = NDArray[np.float64]

#: Friction of the robot's pads (``envs/assets/handover.xml``; MuJoCo combines a pair's
#: friction as the larger, and the object's is not larger): a grip F per pad holds 2 mu F.
PAD_FRICTION = 1.0
#: Ladder levels the gripper rows step through, in this order from the hold level (4, 20,
#: 235 and back to 35 N per pad: steps down and up, small and large).
GRIPPER_LEVELS = (3, 8, 11, HOLD_LEVEL)
#: How long each commanded level is held in the gripper and slip measurements (s).
GRIPPER_HOLD_S = 0.15
SLIP_HOLD_S = 0.3
#: A level "holds" when the object slides less than this relative to the pinch point over
#: :data:`SLIP_HOLD_S` (m; a held grip creeps about 0.05 mm/s, 0.015 mm over the hold).
SLIDE_LIMIT_M = 0.001
#: A force response has started when it moved this share of the step.
RESPONSE_START_SHARE = 0.02
#: Times the 15 Hz driver gets a new command (s since reset; spread over its 66.7 ms period).
DRIVER_COMMAND_TIMES = (0.030, 0.250, 0.470, 0.700, 0.905)
#: The commanded force reached within this share of the command passes.
FORCE_TOLERANCE = 0.02
#: The force's 63 % response time passes within this share of the stated lag.
LAG_TOLERANCE = 0.25
#: The opening speed passes within this share of the datasheet's.
SPEED_TOLERANCE = 0.2
#: Probe verdicts: a firm grasp resists with at least this force change along the probe (N;
#: "several newtons"), a miss with at most the second (the object's own inertia and the
#: sensor's noise), a weak grasp with at most this share of the firm grasp's.
PROBE_FIRM_MIN_N = 3.0
PROBE_MISS_MAX_N = 1.0
PROBE_WEAK_MAX_SHARE = 0.5
#: The probe starts this long after the partner closed its fingers (s: its grip and lift set).
PROBE_AFTER_CLOSE_S = 0.6
#: The slip response has started when the partner's grip exceeds the same episode's grip
#: without the response by this much (N per pad).
GRIP_RISE_N = 0.2
#: Seeds of the probe, slip-response and tug episodes (each a drawn scenario of the group).
SEEDS = (0, 1, 2)


class _Steps(NamedTuple):
    """Per-step samples of one measurement episode (one row per env step)."""

    t: FloatArray
    values: FloatArray  # (steps, k)


def _env(version: str, **kwargs: Any) -> HandOverEnv:
    return HandOverEnv(version=version, detector=None, **kwargs)


def _drawn_scenario(env: HandOverEnv, seed: int, **fields: Any) -> Scenario:
    """The scenario ``env.reset(seed)`` draws, with ``fields`` replaced."""
    _, info = env.reset(seed=seed)
    return dataclasses.replace(Scenario.from_dict(info["scenario"]), **fields)


def _pad_force(env: HandOverEnv) -> float:
    """The robot's grip as its pads feel it (N per pad, mean of the two touch sensors)."""
    scene = env.scene
    return float(np.mean(scene.data.sensordata[scene.s_pads]))


def _object_above_pinch(env: HandOverEnv) -> float:
    scene = env.scene
    return float(scene.data.xpos[scene.object_body][2] - scene.site_pos(scene.pinch_site)[2])


def _object_above_hand(env: HandOverEnv) -> float:
    scene = env.scene
    return float(scene.data.xpos[scene.object_body][2] - scene.data.xpos[scene.hand_body][2])


# --------------------------------------------------------------------------------------------
# Pure measurements (arrays in, figures out)
# --------------------------------------------------------------------------------------------


def step_response(
    t: FloatArray, force: FloatArray, t_command: float, start: float, goal: float
) -> tuple[float, float]:
    """The first response delay and the 63 % time (s after ``t_command``) of a force step
    from ``start`` to ``goal``: the first samples after ``t_command`` that moved
    :data:`RESPONSE_START_SHARE` and 63.2 % of the step. NaN if never.

    >>> t = np.arange(1, 101) * 0.001
    >>> f = np.where(t > 0.010, 10.0 - 10.0 * np.exp(-(t - 0.010) / 0.02), 0.0)
    >>> [round(x, 3) for x in step_response(t, f, 0.0, 0.0, 10.0)]
    [0.011, 0.031]
    """
    t, force = np.asarray(t, dtype=np.float64), np.asarray(force, dtype=np.float64)
    after = t > t_command
    moved = (force - start) / (goal - start)
    out = []
    for share in (RESPONSE_START_SHARE, 1.0 - math.exp(-1.0)):
        hit = np.flatnonzero(after & (moved >= share))
        out.append(float(t[hit[0]] - t_command) if hit.size else math.nan)
    return out[0], out[1]


def slope(t: FloatArray, x: FloatArray) -> float:
    """Least-squares slope of ``x`` against ``t`` (units of x per s); NaN with < 2 samples.

    >>> slope(np.array([0.0, 0.1, 0.2]), np.array([1.0, 1.5, 2.0]))
    5.0
    """
    t, x = np.asarray(t, dtype=np.float64), np.asarray(x, dtype=np.float64)
    if t.size < 2:
        return math.nan
    return round(float(np.polyfit(t, x, 1)[0]), 12)


def predicted_holding_level(weight_n: float, friction: float = PAD_FRICTION) -> int:
    """The smallest ladder level whose force F per pad holds ``weight_n`` by friction,
    ``2 friction F >= weight``.

    >>> predicted_holding_level(7.42), GRIP_LADDER_N[predicted_holding_level(7.42)]
    (3, 4.0)
    """
    need = weight_n / (2.0 * friction)
    return min(k for k, f in enumerate(GRIP_LADDER_N) if f >= need)


def smallest_holding_level(levels: Sequence[int], slides_m: Sequence[float]) -> int | None:
    """The last level of a descending sequence before the first one whose slide exceeds
    :data:`SLIDE_LIMIT_M` (None if the first already slides; the last if none slides).

    >>> smallest_holding_level([9, 4, 3, 2], [1e-5, 1e-5, 2e-5, 0.03])
    3
    """
    held = None
    for level, slide in zip(levels, slides_m, strict=True):
        if abs(slide) > SLIDE_LIMIT_M:
            return held
        held = level
    return held


def probe_response(
    t: FloatArray, force: FloatArray, position: FloatArray, t_start: float
) -> tuple[float, float]:
    """The largest change of the wrist force and of the pinch position along the probe
    (N, m; absolute) over :data:`PROBE_TIME` from ``t_start``, from their last values before.

    >>> t = np.arange(10) * 0.1
    >>> probe_response(t, np.array([1, 1, 1, 3, 5, 2, 1, 1, 1, 1.0]), 0.01 * t, 0.25)
    (4.0, 0.005)
    """
    t = np.asarray(t, dtype=np.float64)
    before = np.flatnonzero(t <= t_start)
    during = (t > t_start) & (t <= t_start + PROBE_TIME + 1e-9)
    if before.size == 0 or not during.any():
        return math.nan, math.nan
    k = before[-1]
    df = np.abs(np.asarray(force, dtype=np.float64)[during] - force[k])
    dx = np.abs(np.asarray(position, dtype=np.float64)[during] - position[k])
    return round(float(df.max()), 12), round(float(dx.max()), 12)


def first_slip(t: FloatArray, relative: FloatArray, gripping: NDArray[np.bool_]) -> float:
    """The first step end at which the object moved faster than the partner's slip speed
    (:data:`~handover_gym.envs.partner.SLIP_SPEED`) along the hand gripping it at that
    sample (the partner's own criterion, seen once a control period); NaN if never.

    >>> t = np.arange(1, 6) * 0.02
    >>> first_slip(t, np.array([0.0, 0.0, -0.001, -0.002, -0.003]), np.ones(5, bool))
    0.06
    """
    t, rel = np.asarray(t, dtype=np.float64), np.asarray(relative, dtype=np.float64)
    if t.size < 2:
        return math.nan
    fast = np.abs(np.diff(rel)) > SLIP_SPEED * np.diff(t)
    hit = np.flatnonzero(fast & np.asarray(gripping)[1:])
    return float(t[hit[0] + 1]) if hit.size else math.nan


def grip_rise_time(t: FloatArray, grip: FloatArray, baseline: FloatArray, after: float) -> float:
    """When ``grip`` starts rising above ``baseline`` after ``after``: the first sample
    that exceeds it by :data:`GRIP_RISE_N`, extrapolated back along the line through it and
    the next sample to where the excess is 0 (the partner's slip response rises linearly;
    the samples come once a control period). NaN if never (the shorter series counts).

    >>> t = np.arange(6) * 0.02
    >>> round(grip_rise_time(t, np.array([1, 1, 1, 1.5, 2.5, 3.5]), np.ones(6), 0.01), 3)
    0.05
    """
    n = min(len(grip), len(baseline), len(t))
    t = np.asarray(t, dtype=np.float64)[:n]
    rise = np.asarray(grip, dtype=np.float64)[:n] - np.asarray(baseline, dtype=np.float64)[:n]
    hit = np.flatnonzero((t > after) & (rise > GRIP_RISE_N))
    if hit.size == 0:
        return math.nan
    k = int(hit[0])
    if k + 1 >= n or rise[k + 1] <= rise[k]:
        return float(t[k])
    rate = (rise[k + 1] - rise[k]) / (t[k + 1] - t[k])
    return float(t[k] - rise[k] / rate)


# --------------------------------------------------------------------------------------------
# Gripper
# --------------------------------------------------------------------------------------------


class GripperFigures(NamedTuple):
    """What the gripper measurement found (forces N per pad, times s, speed m/s stroke)."""

    commanded: tuple[float, ...]  # each checked level's force
    reached: tuple[float, ...]  # the pads' force at the end of each level's hold
    t63: tuple[float, ...]  # each step's 63 % time
    driver_delays: tuple[float, ...]  # the 15 Hz driver's first response to each command
    opening_speed: float  # finger opening after a release, both fingers


def _held_steps(
    env: HandOverEnv, level: int, seconds: float, read: Any, arm: int = ArmCommand.CONTINUE
) -> _Steps:
    """Step ``env`` for ``seconds`` at grip ``level`` (the first step with arm command
    ``arm``), reading ``read(env, obs)`` after each step; stops at the episode's end."""
    t, values = [], []
    for k in range(round(seconds / env.control_dt)):
        action = np.array([arm if k == 0 else ArmCommand.CONTINUE, level])
        obs, _, terminated, _, info = env.step(action)
        t.append(float(info["time"]))
        values.append(read(env, obs))
        if terminated:
            break
    return _Steps(np.array(t), np.array(values, dtype=np.float64))


def _pads(env: HandOverEnv, obs: Any) -> float:
    return _pad_force(env)


def _opening(env: HandOverEnv, obs: Any) -> float:
    return float(obs[OBS.gripper_opening][0])


def _nothing(env: HandOverEnv, obs: Any) -> float:
    return 0.0


def _holding_env(version: str, seed: int) -> tuple[HandOverEnv, Scenario]:
    """A 1 ms-step env and a scenario with no partner: the robot holds the bare object."""
    env = _env(version, frame_skip=1)
    return env, _drawn_scenario(env, seed, behaviour="none", rings=0, reach_start=10.0)


def measure_gripper(version: str = "v2", seed: int = 0) -> GripperFigures:
    """The pads' force through :data:`GRIPPER_LEVELS`, the 15 Hz driver's response to
    :data:`DRIVER_COMMAND_TIMES` and the fingers' opening after a release, on a robot
    holding the bare object with no partner (1 ms steps)."""
    env, s = _holding_env(version, seed)
    env.reset(seed=seed, options={"scenario": s})
    now = float(_held_steps(env, HOLD_LEVEL, 0.02, _nothing).t[-1])
    reached, t63 = [], []
    start = _pad_force(env)
    for level in GRIPPER_LEVELS:
        steps = _held_steps(env, level, GRIPPER_HOLD_S, _pads)
        t63.append(step_response(steps.t, steps.values, now, start, GRIP_LADDER_N[level])[1])
        now, start = float(steps.t[-1]), float(steps.values[-1])
        reached.append(start)
    env.reset(seed=seed, options={"scenario": s})
    released = float(_held_steps(env, HOLD_LEVEL, 0.02, _nothing).t[-1])
    opening = _held_steps(env, 0, 0.2, _opening)
    window = (opening.t > released + 0.02) & (opening.t <= released + 0.12)
    env.close()
    return GripperFigures(
        commanded=tuple(GRIP_LADDER_N[k] for k in GRIPPER_LEVELS),
        reached=tuple(reached),
        t63=tuple(t63),
        driver_delays=measure_driver(seed),
        opening_speed=slope(opening.t[window], opening.values[window]),
    )


def measure_driver(seed: int = 0) -> tuple[float, ...]:
    """The 15 Hz driver's first response delay (s) to commands alternating 10 and 35 N per
    pad at :data:`DRIVER_COMMAND_TIMES` (1 ms steps, no partner)."""
    env, s = _holding_env("v2-driver-15hz", seed)
    env.reset(seed=seed, options={"scenario": s})
    level, now, delays = HOLD_LEVEL, 0.0, []
    for t_cmd in DRIVER_COMMAND_TIMES:
        if t_cmd > now + 1e-9:
            now = float(_held_steps(env, level, t_cmd - now, _nothing).t[-1])
        start = _pad_force(env)
        level = 6 if level == HOLD_LEVEL else HOLD_LEVEL
        steps = _held_steps(env, level, 0.15, _pads)
        delays.append(step_response(steps.t, steps.values, now, start, GRIP_LADDER_N[level])[0])
        now = float(steps.t[-1])
    env.close()
    return tuple(delays)


def gripper_rows(g: GripperFigures) -> list[Row]:
    """The gripper's rows: force per level, the 63 % time, the driver's delay, the opening."""
    src = f"{ROBOTIQ_2F85.model} datasheet (envs/gripper.py)"
    rows = [
        Row(
            f"gripper: pad force at level {GRIP_LADDER_N.index(cmd)} ({cmd:g} N), N",
            _fmt(got, 4),
            f"{cmd:g} ± {FORCE_TOLERANCE:.0%}",
            "the command (grip ladder, envs/spaces.py); " + src,
            abs(got - cmd) <= FORCE_TOLERANCE * cmd,
        )
        for cmd, got in zip(g.commanded, g.reached, strict=True)
    ]
    t63 = np.asarray(g.t63, dtype=np.float64)
    lag = ROBOTIQ_2F85.lag_s
    rows.append(
        Row(
            "gripper: force step to 63 %, ms (min-max over the steps)",
            f"{_fmt(1e3 * np.nanmin(t63))}-{_fmt(1e3 * np.nanmax(t63))} (n={t63.size})",
            f"{1e3 * lag:g} ± {LAG_TOLERANCE:.0%}",
            "stated lag: a design value (no datasheet gives the motor's force response)",
            bool(np.all(np.abs(t63 - lag) <= LAG_TOLERANCE * lag)),
        )
    )
    delays = np.asarray(g.driver_delays, dtype=np.float64)
    period = 1.0 / float(ROBOTIQ_2F85_DRIVER.command_rate_hz or math.inf)
    rows.append(
        Row(
            "gripper, 15 Hz driver: command to first response, ms (mean, max)",
            f"{_fmt(1e3 * float(np.mean(delays)))}, {_fmt(1e3 * float(np.max(delays)))} "
            f"(n={delays.size})",
            f"0-{1e3 * period:.1f} (one driver period; + 1 ms step)",
            "2F-85 drivers over Modbus RTU reach a few Hz to about 15 Hz (docs/calibration.md)",
            bool(np.all((delays > 0) & (delays <= period + 0.0015))),
        )
    )
    speed = cal.ROBOTIQ_2F85_SPEED_M_S[1]
    rows.append(
        Row(
            "gripper: opening speed after a release (stroke, both fingers), mm/s",
            _fmt(1e3 * g.opening_speed),
            f"{1e3 * speed:g} ± {SPEED_TOLERANCE:.0%}",
            f"{ROBOTIQ_2F85.model} datasheet (20-150 mm/s stroke rate)",
            abs(g.opening_speed - speed) <= SPEED_TOLERANCE * speed,
        )
    )
    return rows


# --------------------------------------------------------------------------------------------
# Slip
# --------------------------------------------------------------------------------------------


class SlipFigures(NamedTuple):
    """Per ring count: the object's weight (N), the smallest ladder level that held it
    (None: none did), and its slide speed at the level below (m/s, over the first 0.1 s)."""

    rings: tuple[int, ...]
    weights_n: tuple[float, ...]
    held_levels: tuple[int | None, ...]
    slide_speeds: tuple[float, ...]


def _slide_down(env: HandOverEnv, levels: Sequence[int]) -> tuple[list[float], float]:
    """Step the grip down ``levels``, each for :data:`SLIP_HOLD_S`: the object's slide along
    the pinch over each level's hold (after the first 40 ms, two lags), and its slide speed
    over the first 0.1 s of the first level that slid (NaN if none)."""
    slides: list[float] = []
    for level in levels:
        steps = _held_steps(env, level, SLIP_HOLD_S, lambda e, o: _object_above_pinch(e))
        late = steps.t >= steps.t[0] + 0.04
        slides.append(float(steps.values[late][-1] - steps.values[late][0]) if late.any() else 0)
        if abs(slides[-1]) > SLIDE_LIMIT_M or len(steps.t) < round(SLIP_HOLD_S / env.control_dt):
            first = steps.t <= steps.t[0] + 0.1
            return slides, abs(slope(steps.t[first], steps.values[first]))
    return slides, math.nan


def measure_slip(version: str = "v2", seed: int = 0) -> SlipFigures:
    """For each ring count, the robot (no partner) lowers its grip from the hold level down
    the ladder: the smallest level before the first slide, and the slide's speed."""
    env = _env(version)
    levels = list(range(HOLD_LEVEL, 0, -1))
    weights, held, speeds = [], [], []
    for rings in RINGS:
        s = _drawn_scenario(env, seed, behaviour="none", rings=rings, reach_start=10.0)
        env.reset(seed=seed, options={"scenario": s})
        slides, speed = _slide_down(env, levels)
        weights.append(s.weight)
        held.append(smallest_holding_level(levels[: len(slides)], slides))
        speeds.append(speed)
    env.close()
    return SlipFigures(tuple(RINGS), tuple(weights), tuple(held), tuple(speeds))


def slip_rows(f: SlipFigures) -> list[Row]:
    """Per ring count: the smallest holding level against friction's prediction, and the
    slide at the level below (informative)."""
    rows = []
    for rings, weight, held, speed in zip(
        f.rings, f.weights_n, f.held_levels, f.slide_speeds, strict=True
    ):
        predicted = predicted_holding_level(weight)
        need = weight / (2.0 * PAD_FRICTION)
        got = "none" if held is None else f"level {held} ({GRIP_LADDER_N[held]:g} N)"
        rows.append(
            Row(
                f"slip, {rings} ring(s) ({weight:.2f} N): smallest grip that holds",
                got,
                f"level {predicted} ({GRIP_LADDER_N[predicted]:g} N): 2 x {PAD_FRICTION:g} "
                f"x F >= m g, F >= {need:.2f} N",
                "Coulomb friction of the pads (envs/assets/handover.xml)",
                held == predicted,
            )
        )
        below = None if held is None or held == 0 else GRIP_LADDER_N[held - 1]
        rows.append(
            Row(
                f"slip, {rings} ring(s): slide speed at the level below ({_fmt(below or 0)} N), "
                "mm/s over 0.1 s",
                _fmt(1e3 * speed),
                "> 0: the object slides (held grip creep ~0.05 mm/s)",
                "docs/design.md pitfalls (elliptic cone, impratio 10)",
                None if not np.isfinite(speed) else bool(speed > 1e-3),
            )
        )
    return rows


# --------------------------------------------------------------------------------------------
# Probe
# --------------------------------------------------------------------------------------------

#: The behaviours a probe is measured on, in the rows' order.
PROBE_BEHAVIOURS = ("firm_grasp", "weak_grasp", "miss")


class ProbeFigures(NamedTuple):
    """Per behaviour, over :data:`SEEDS`: the wrist's largest force change along the probe
    (N) and the pinch's largest displacement along it (m), one value per seed; and the
    partner hand's servo stiffness per axis (N/m, the MJCF's)."""

    behaviours: tuple[str, ...]
    force_change_n: tuple[tuple[float, ...], ...]
    displacement_m: tuple[tuple[float, ...], ...]
    hand_stiffness: float


def _probe_reading(env: HandOverEnv, obs: Any) -> tuple[float, float]:
    """The wrist force along the probe (world -x, towards the robot; the period's mean,
    turned from the sensor frame to the world) and the pinch point's position along it."""
    scene = env.scene
    rotation = scene.data.site_xmat[scene.wrist_site].reshape(3, 3)
    force = rotation @ np.asarray(obs[OBS.wrench_mean][:3], dtype=np.float64)
    return -float(force[0]), -float(scene.site_pos(scene.pinch_site)[0])


def probe_once(env: HandOverEnv, scenario: Scenario, seed: int) -> tuple[float, float]:
    """One probe :data:`PROBE_AFTER_CLOSE_S` after the partner closed its fingers (the robot
    holding at the hold level): its force change and displacement (:func:`probe_response`);
    NaN if the partner never closed or the episode ended first."""
    env.reset(seed=seed, options={"scenario": scenario})
    t: list[float] = []
    rows: list[tuple[float, float]] = []
    closed = probe_t = math.nan
    for _ in range(round(8.0 / env.control_dt)):
        if math.isnan(closed) and env.partner.closed_time is not None:
            closed = float(env.partner.closed_time)
        now = t[-1] if t else 0.0
        arm = ArmCommand.CONTINUE
        if math.isnan(probe_t) and now >= closed + PROBE_AFTER_CLOSE_S:
            probe_t, arm = now, ArmCommand.PROBE
        obs, _, terminated, _, info = env.step(np.array([arm, HOLD_LEVEL]))
        t.append(float(info["time"]))
        rows.append(_probe_reading(env, obs))
        if terminated or now > probe_t + PROBE_TIME + 0.1:
            break
    if math.isnan(probe_t):
        return math.nan, math.nan
    values = np.array(rows)
    return probe_response(np.array(t), values[:, 0], values[:, 1], probe_t)


def measure_probe(version: str = "v2", seeds: Sequence[int] = SEEDS) -> ProbeFigures:
    """A probe of the presented object per behaviour and seed (obstacle-free scenarios as
    drawn, the partner's pull and patience pushed past the probe)."""
    forces, moves = [], []
    hand_kp = math.nan
    for behaviour in PROBE_BEHAVIOURS:
        env = _env(version, behaviours=(behaviour,), obstacles=("none",))
        hand_kp = float(env.scene.model.actuator_gainprm[env.scene.hand_act[0], 0])
        got = [
            probe_once(env, _drawn_scenario(env, seed, pull_delay=5.0, patience=6.0), seed)
            for seed in seeds
        ]
        env.close()
        forces.append(tuple(f for f, _ in got))
        moves.append(tuple(x for _, x in got))
    return ProbeFigures(PROBE_BEHAVIOURS, tuple(forces), tuple(moves), hand_kp)


#: Human arm endpoint stiffness, for the order of magnitude of the partner's hand servo.
HUMAN_ARM_STIFFNESS = (
    "human arm endpoint stiffness at rest postures: hundreds of N/m, higher with "
    "co-contraction (Mussa-Ivaldi, Hogan & Bizzi 1985, J Neurosci 5:2732; order of "
    "magnitude, docs/calibration.md)"
)


def probe_rows(p: ProbeFigures) -> list[Row]:
    """The probe's rows: the force change per behaviour (firm resists, weak little, a miss
    nothing), the apparent stiffness of a firm grasp beside the partner's hand servo."""
    med = {
        b: (float(np.nanmedian(f)) if np.isfinite(f).any() else math.nan)
        for b, f in zip(p.behaviours, p.force_change_n, strict=True)
    }
    firm = med.get("firm_grasp", math.nan)
    verdicts = {
        "firm_grasp": (f">= {PROBE_FIRM_MIN_N:g} (resists)", firm >= PROBE_FIRM_MIN_N),
        "weak_grasp": (
            f"<= {PROBE_WEAK_MAX_SHARE:g} x the firm grasp's (little)",
            med.get("weak_grasp", math.nan) <= PROBE_WEAK_MAX_SHARE * firm,
        ),
        "miss": (
            f"<= {PROBE_MISS_MAX_N:g} (nothing)",
            med.get("miss", math.nan) <= PROBE_MISS_MAX_N,
        ),
    }
    rows = []
    for b, f, x in zip(p.behaviours, p.force_change_n, p.displacement_m, strict=True):
        ref, ok = verdicts[b]
        rows.append(
            Row(
                f"probe, {b.replace('_', ' ')}: wrist force change along the probe, N "
                "(median [min, max])",
                f"{_fmt(med[b])} [{_fmt(float(np.nanmin(f)))}, {_fmt(float(np.nanmax(f)))}] "
                f"(n={len(f)}; probe {_fmt(1e3 * float(np.nanmedian(x)))} mm)",
                ref,
                "a firm grasp resists a tug, a touch does not (Li, Shao & Hsu 2026)",
                bool(ok),
            )
        )
    firm_k = [
        df / dx for df, dx in zip(p.force_change_n[0], p.displacement_m[0], strict=True) if dx > 0
    ]
    k = float(np.median(firm_k)) if firm_k else math.nan
    rows.append(
        Row(
            "probe, firm grasp: apparent stiffness (force change / displacement), N/m",
            f"{_fmt(k)} (partner hand servo {p.hand_stiffness:g} N/m per axis)",
            f"0.5-1.5 x the servo; {HUMAN_ARM_STIFFNESS}",
            "hand servo kp: a design value (envs/assets/handover.xml)",
            bool(0.5 * p.hand_stiffness <= k <= 1.5 * p.hand_stiffness),
        )
    )
    return rows


# --------------------------------------------------------------------------------------------
# The partner's slip response
# --------------------------------------------------------------------------------------------


class SlipResponseFigures(NamedTuple):
    """Per seed (a weak grasp that slips in the partner's fingers): the scenario's latency,
    the slip (s since reset, as the partner sees it) and the grip rise measured against the
    same scenario without the response (s since reset; NaN if none)."""

    latencies: tuple[float, ...]
    slip_times: tuple[float, ...]
    rise_times: tuple[float, ...]


def _partner_trace(env: HandOverEnv, scenario: Scenario, seed: int) -> FloatArray:
    """(time, partner grip, object above the partner's hand, both pads touching and the
    partner in hold or pull) per step of an episode in which the robot holds at the hold
    level."""
    env.reset(seed=seed, options={"scenario": scenario})
    rows = []
    for _ in range(round(8.0 / env.control_dt)):
        _, _, terminated, _, info = env.step(np.array([ArmCommand.CONTINUE, HOLD_LEVEL]))
        squeeze = env.scene.partner_squeeze()
        gripping = float(squeeze.min()) > CONTACT_THRESHOLD and env.partner.phase in (
            "hold",
            "pull",
        )
        grip = float(info["truth"]["partner_grip_force"])
        rows.append((float(info["time"]), grip, _object_above_hand(env), float(gripping)))
        if terminated:
            break
    return np.array(rows)


def measure_slip_response(version: str = "v2", seeds: Sequence[int] = SEEDS) -> SlipResponseFigures:
    """Weak grasps with a slip response drawn from Cole & Abbs' range, each played with and
    without it: the slip from the object's motion in the partner's hand, the rise from the
    two grips."""
    env = _env(version, behaviours=("weak_grasp",), obstacles=("none",), partner_slip_response=True)
    latencies, slips, rises = [], [], []
    for seed in seeds:
        with_response = _drawn_scenario(env, seed)
        latency = with_response.slip_response
        assert latency is not None
        a = _partner_trace(env, with_response, seed)
        b = _partner_trace(env, dataclasses.replace(with_response, slip_response=None), seed)
        slip = first_slip(a[:, 0], a[:, 2], a[:, 3] > 0.5)
        latencies.append(float(latency))
        slips.append(slip)
        rises.append(grip_rise_time(a[:, 0], a[:, 1], b[:, 1], slip))
    env.close()
    return SlipResponseFigures(tuple(latencies), tuple(slips), tuple(rises))


def slip_response_rows(f: SlipResponseFigures, control_dt: float = 0.02) -> list[Row]:
    """Slip to grip rise (measured) against the scenario's latency, within half a control
    period (the partner sees the slip at a period's end, the grip is sampled once a period);
    and the scenarios' latencies against Cole & Abbs' 60-90 ms."""
    measured = np.asarray(f.rise_times) - np.asarray(f.slip_times)
    stated = np.asarray(f.latencies, dtype=np.float64)
    tol = 0.5 * control_dt
    low, high = SLIP_RESPONSE_LATENCY_S
    ok = bool(np.all(np.isfinite(measured)) and np.all(np.abs(measured - stated) <= tol))
    return [
        Row(
            "partner's slip response: slip to grip rise, ms (per seed)",
            ", ".join(_fmt(1e3 * x) for x in measured) + f" (n={measured.size})",
            "the scenario's latency: "
            + ", ".join(_fmt(1e3 * x) for x in stated)
            + f" (± {1e3 * tol:g})",
            "Scenario.slip_response (envs/partner.py: SLIP_SPEED, SLIP_RISE_S)",
            ok,
        ),
        Row(
            "partner's slip response: the scenarios' latency, ms",
            f"{_fmt(1e3 * float(stated.min()))}-{_fmt(1e3 * float(stated.max()))}",
            f"{1e3 * low:g}-{1e3 * high:g} (grip rise after a load increase)",
            "Cole & Abbs 1988, J Neurophysiol 60:1513",
            bool(np.all((stated >= low) & (stated <= high))),
        ),
    ]


# --------------------------------------------------------------------------------------------
# Tug of war
# --------------------------------------------------------------------------------------------


class TugFigures(NamedTuple):
    """The KTH figure and, per seed of a firm grasp, the partner's peak pull beyond its share
    of the weight (N) with a robot that never lets go and with the graded release; the
    objects' weights (N)."""

    kth_peak_n: float
    kth_weight_n: float
    held_n: tuple[float, ...]
    graded_n: tuple[float, ...]
    weights_n: tuple[float, ...]


def _tug(env: HandOverEnv, scenario: Scenario, seed: int, policy: Any) -> float:
    """``EpisodeTruth.tug_peak`` of one episode (``policy`` None: hold at the hold level)."""
    obs, info = env.reset(seed=seed, options={"scenario": scenario})
    for _ in range(round(10.0 / env.control_dt)):
        action = np.array([0, HOLD_LEVEL]) if policy is None else policy.predict(obs)[0]
        obs, _, terminated, _, info = env.step(action)
        if terminated:
            break
    return float(info["truth"]["tug_peak"])


def measure_tug(version: str = "v2", seeds: Sequence[int] = SEEDS) -> TugFigures:
    """Firm obstacle-free grasps as drawn, each played holding and with ``graded-release``."""
    from handover_gym.policies import make_policy

    kth = cal.measure_kth_tug()
    env = _env(version, behaviours=("firm_grasp",), obstacles=("none",))
    held, graded, weights = [], [], []
    for seed in seeds:
        s = _drawn_scenario(env, seed)
        held.append(_tug(env, s, seed, None))
        graded.append(_tug(env, s, seed, make_policy("graded-release", detector=None)))
        weights.append(s.weight)
    env.close()
    return TugFigures(kth.peak_n, kth.weight_n, tuple(held), tuple(graded), tuple(weights))


def tug_rows(f: TugFigures) -> list[Row]:
    """The KTH figure beside the simulated tug of a firm grasp, holding and graded; the
    graded release must pull less than holding on."""
    held, graded = np.asarray(f.held_n), np.asarray(f.graded_n)
    per_weight = np.asarray(f.graded_n) / np.asarray(f.weights_n)
    kth = f"KTH {_fmt(f.kth_peak_n)} N ({_fmt(f.kth_peak_n / f.kth_weight_n)} x the weight)"
    src = "KTH sample, envs.calibration.measure_kth_tug; EpisodeTruth.tug_peak"
    return [
        Row(
            "tug of war, firm grasp, robot never lets go: partner's peak pull, N (median)",
            f"{_fmt(float(np.median(held)))} (n={held.size})",
            kth,
            src,
            None,
        ),
        Row(
            "tug of war, firm grasp, graded-release: partner's peak pull, N (median; / weight)",
            f"{_fmt(float(np.median(graded)))} ({_fmt(float(np.median(per_weight)))} x)",
            f"below holding on ({_fmt(float(np.median(held)))} N); {kth}",
            src,
            bool(np.all(graded < held)),
        ),
    ]


# --------------------------------------------------------------------------------------------
# All groups
# --------------------------------------------------------------------------------------------


def grip_rows(version: str = "v2", seed: int = 0) -> list[Row]:
    """Every group's rows for a grip-commanding ``version`` (about half a minute to a minute)."""
    seeds = tuple(seed + k for k in range(len(SEEDS)))
    return (
        gripper_rows(measure_gripper(version, seed))
        + slip_rows(measure_slip(version, seed))
        + probe_rows(measure_probe(version, seeds))
        + slip_response_rows(measure_slip_response(version, seeds))
        + tug_rows(measure_tug(version, seeds))
    )


__all__ = [
    "GripperFigures",
    "ProbeFigures",
    "SlipFigures",
    "SlipResponseFigures",
    "TugFigures",
    "first_slip",
    "grip_rise_time",
    "grip_rows",
    "gripper_rows",
    "measure_driver",
    "measure_gripper",
    "measure_probe",
    "measure_slip",
    "measure_slip_response",
    "measure_tug",
    "predicted_holding_level",
    "probe_once",
    "probe_response",
    "probe_rows",
    "slip_response_rows",
    "slip_rows",
    "slope",
    "smallest_holding_level",
    "step_response",
    "tug_rows",
]
