"""The hand-over env's per-period fast paths equal the plain code they replaced, bit for bit.

Each ``_plain_*`` function below is the straightforward implementation as it stood before the
hot path was optimised (commit a137bb2): concatenations, ``np.diff``, per-call allocations,
a block loop in the filter, per-step force-limit writes. The fast code must give the very
same floating-point numbers (``tobytes`` equality, not ``allclose``): the optimisations only
remove Python and allocation overhead, they never reorder arithmetic. Inputs are streamed
period by period (20 samples, plus odd lengths) so carried state is exercised too.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import mujoco
import numpy as np
import pytest
from numpy.typing import NDArray
from scipy import signal

from handover_gym.envs.handover_scene import (
    CONTACT_NAMES,
    PARTNER_ORIGIN,
    HandOverScene,
    PeriodRecord,
    SceneOptions,
)
from handover_gym.envs.judge import (
    SECURE_HOLD,
    ArmStatus,
    ContactIndex,
    EpisodeJudge,
    PeriodPhysics,
)
from handover_gym.envs.partner import PartnerController
from handover_gym.envs.scenario import ScenarioDistribution, draw_scenario
from handover_gym.envs.sensor import (
    GRAVITY,
    MINI45,
    BlockLowpass,
    ForceTorqueSensor,
    MotionEstimator,
    _so3_log_small,
)
from handover_gym.envs.truth import LoadTracker

FloatArray = NDArray[np.float64]

PERIODS = (20, 20, 1, 7, 20, 64, 100, 20, 3, 20)


def same(a: Any, b: Any) -> bool:
    """Bitwise equality of two arrays (dtype, shape and every byte)."""
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def all_same(got: tuple[Any, ...], want: tuple[Any, ...]) -> bool:
    return len(got) == len(want) and all(same(g, w) for g, w in zip(got, want, strict=True))


def chunks(total: int) -> list[slice]:
    out, i = [], 0
    for n in PERIODS * (total // sum(PERIODS) + 1):
        if i >= total:
            break
        out.append(slice(i, min(i + n, total)))
        i += n
    return out


# ------------------------------------------------------------------ plain references
def _plain_lowpass(f: BlockLowpass, x: FloatArray, start: FloatArray | None = None) -> FloatArray:
    x = np.asarray(x, dtype=np.float64)
    if f.state is None:
        x0 = x[0] if start is None else np.asarray(start, dtype=np.float64)
        f.state = f.steady[:, None] * x0[None, :]
    out = np.empty_like(x)
    for i in range(0, x.shape[0], f.max_block):
        u = x[i : i + f.max_block]
        obs, toeplitz, phi, ctrl = f._matrices(u.shape[0])
        out[i : i + u.shape[0]] = obs @ f.state + toeplitz @ u
        f.state = phi @ f.state + ctrl @ u
    return out


class _PlainSensor:
    def __init__(self, rng: np.random.Generator) -> None:
        spec = MINI45
        self.lowpass = BlockLowpass(spec.sos())
        self.range = np.asarray(spec.rated_range)
        self.noise = np.asarray(spec.noise_std)
        self.bias = np.asarray(spec.bias)
        self.res = np.asarray(spec.resolution)
        self.rng = rng

    def process(self, wrench: FloatArray) -> tuple[FloatArray, bool, FloatArray]:
        y = _plain_lowpass(self.lowpass, np.asarray(wrench, dtype=np.float64))
        y = y + self.bias + self.rng.standard_normal(y.shape) * self.noise
        quant = self.res > 0
        if quant.any():
            y[:, quant] = np.round(y[:, quant] / self.res[quant]) * self.res[quant]
        over = np.abs(y) > self.range
        clipped = over.sum(axis=0)
        np.clip(y, -self.range, self.range, out=y)
        return y, bool(clipped.any()), clipped


class _PlainMotion:
    def __init__(self, rng: np.random.Generator) -> None:
        ref = MotionEstimator()
        self.sos = ref._sos
        self.pn, self.an = ref.position_noise_m, ref.angle_noise_rad
        self.dt = 1.0 / ref.sample_rate_hz
        self.rng = rng
        self.stage1, self.stage2 = BlockLowpass(self.sos), BlockLowpass(self.sos)
        self.prev_pos: FloatArray | None = None
        self.prev_rot: FloatArray | None = None
        self.prev_gyro: FloatArray | None = None
        self.prev_v: FloatArray | None = None

    def process(self, pos: FloatArray, rot: FloatArray) -> tuple[FloatArray, ...]:
        n, dt = pos.shape[0], self.dt
        prev_rot = self.prev_rot if self.prev_rot is not None else rot[0]
        rots_ext = np.concatenate([prev_rot[None], rot])
        rel = np.matmul(rots_ext[:-1].transpose(0, 2, 1), rots_ext[1:])
        self.prev_rot = rot[-1].copy()
        raw1 = np.empty((n, 6))
        raw1[:, :3] = pos
        raw1[:, 3:] = _so3_log_small(rel) / dt
        noise = self.rng.standard_normal((n, 6))
        raw1[:, :3] += noise[:, :3] * self.pn
        v = noise[:, 3:] * self.an
        v_prev = self.prev_v if self.prev_v is not None else v[0]
        raw1[:, 3:] += np.diff(np.concatenate([v_prev[None], v]), axis=0) / dt
        self.prev_v = v[-1].copy()
        first = np.concatenate([raw1[0, :3], np.zeros(3)]) if self.prev_pos is None else None
        f1 = _plain_lowpass(self.stage1, raw1, first)
        p, gyro = f1[:, :3], f1[:, 3:]
        prev = self.prev_pos if self.prev_pos is not None else np.repeat(p[:1], 2, axis=0)
        ext = np.concatenate([prev, p])
        self.prev_pos = ext[-2:].copy()
        prev_g = self.prev_gyro if self.prev_gyro is not None else np.zeros(3)
        g_ext = np.concatenate([prev_g[None], gyro])
        self.prev_gyro = gyro[-1].copy()
        raw2 = np.empty((n, 6))
        raw2[:, :3] = (ext[2:] - 2.0 * ext[1:-1] + ext[:-2]) / dt**2
        raw2[:, 3:] = (g_ext[1:] - g_ext[:-1]) / dt
        f2 = _plain_lowpass(self.stage2, raw2, np.zeros(6))
        acc_world, angacc = f2[:, :3].copy(), f2[:, 3:]
        acc_world[:, 2] += GRAVITY
        acc = np.matmul(acc_world[:, None, :], rot)[:, 0, :]
        return acc, gyro, angacc


def _plain_load_update(t: LoadTracker, times: FloatArray, lift: FloatArray) -> None:
    share = lift / t.weight
    t.share = float(share[-1])
    todo = np.isnan(t._crossed)
    if not todo.any():
        return
    above = share[None, :] >= t._levels[todo, None]
    hit = above.any(axis=1)
    first = times[np.argmax(above, axis=1)]
    t._crossed[np.flatnonzero(todo)[hit]] = first[hit]


# ------------------------------------------------------------------ inputs
def poses(total: int, seed: int) -> tuple[FloatArray, FloatArray]:
    """A wandering sensor pose: positions (total, 3) and rotations (total, 3, 3)."""
    rng = np.random.default_rng(seed)
    pos = np.cumsum(rng.normal(scale=1e-3, size=(total, 3)), axis=0)
    vec = np.cumsum(rng.normal(scale=2e-3, size=(total, 3)), axis=0)
    rot = np.empty((total, 3, 3))
    for k in range(total):
        quat = np.empty(4)
        angle = float(np.linalg.norm(vec[k]))
        mujoco.mju_axisAngle2Quat(quat, vec[k] / max(angle, 1e-12), angle)
        flat = np.empty(9)
        mujoco.mju_quat2Mat(flat, quat)
        rot[k] = flat.reshape(3, 3)
    return pos, rot


# ------------------------------------------------------------------ tests
@pytest.mark.parametrize("max_block", [64, 16])
def test_block_lowpass_fast_path_equals_the_block_loop(max_block: int) -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(400, 6)) * 30.0
    fast, plain = BlockLowpass(MINI45.sos(), max_block), BlockLowpass(MINI45.sos(), max_block)
    for sl in chunks(x.shape[0]):
        assert same(fast(x[sl]), _plain_lowpass(plain, x[sl]))
        assert same(fast.state, plain.state)


def test_force_torque_sensor_equals_the_plain_chain() -> None:
    rng = np.random.default_rng(1)
    # large enough to saturate some samples (Mini45: 580 N, 20 N·m)
    w = rng.normal(size=(600, 6)) * np.array([300.0, 300.0, 600.0, 12.0, 12.0, 12.0])
    fast = ForceTorqueSensor(MINI45, np.random.default_rng(5))
    plain = _PlainSensor(np.random.default_rng(5))
    saturated = False
    for sl in chunks(w.shape[0]):
        got = fast.process(w[sl])
        y, overload, clipped = plain.process(w[sl])
        assert same(got.samples, y) and same(got.clipped, clipped)
        assert got.overload is overload
        saturated |= overload
    assert saturated


@pytest.mark.parametrize("bias", [0.0, 0.3])
def test_force_torque_sensor_without_noise_draws_nothing_and_equals_the_plain_chain(
    bias: float,
) -> None:
    """No white noise (HandOver-v1's sensor): nothing is drawn, and y + b equals
    y + b + 0 * z bit for bit (zeros included, signed or not)."""
    spec = dataclasses.replace(MINI45, noise_std=(0.0,) * 6, bias=(bias,) * 6)
    rng = np.random.default_rng(4)
    w = rng.normal(size=(300, 6)) * np.array([300.0, 300.0, 600.0, 12.0, 12.0, 12.0])
    w[:40] = 0.0  # the filter of a zero input gives zeros
    w[40:60] = -0.0
    fast = ForceTorqueSensor(spec, np.random.default_rng(5))
    untouched = np.random.default_rng(5).bit_generator.state
    plain = _PlainSensor(np.random.default_rng(5))
    plain.noise, plain.bias = np.asarray(spec.noise_std), np.asarray(spec.bias)
    for sl in chunks(w.shape[0]):
        got = fast.process(w[sl])
        y, overload, clipped = plain.process(w[sl])
        assert same(got.samples, y) and same(got.clipped, clipped)
        assert got.overload is overload
    assert fast.rng.bit_generator.state == untouched


def test_force_torque_sensor_with_some_axes_unquantised() -> None:
    spec = dataclasses.replace(MINI45, resolution=(0.25, 0.0, 0.25, 0.0, 0.01, 0.0))
    fast = ForceTorqueSensor(spec, np.random.default_rng(2))
    w = np.random.default_rng(3).normal(size=(60, 6)) * 5.0
    plain = _PlainSensor(np.random.default_rng(2))
    plain.res = np.asarray(spec.resolution)
    for sl in chunks(60):
        assert same(fast.process(w[sl]).samples, plain.process(w[sl])[0])


@pytest.mark.parametrize("seed", [0, 1])
def test_motion_estimator_equals_the_plain_estimate(seed: int) -> None:
    pos, rot = poses(500, seed)
    fast = MotionEstimator(rng=np.random.default_rng(seed + 10))
    plain = _PlainMotion(np.random.default_rng(seed + 10))
    for sl in chunks(pos.shape[0]):
        assert all_same(fast.process(pos[sl], rot[sl]), plain.process(pos[sl], rot[sl]))
    # after a reset it starts from rest again, like a fresh plain estimator
    fast.reset(np.random.default_rng(99))
    plain = _PlainMotion(np.random.default_rng(99))
    for sl in chunks(120):
        assert all_same(fast.process(pos[sl], rot[sl]), plain.process(pos[sl], rot[sl]))


def test_motion_estimator_noise_blocks_follow_a_new_generator_or_scale() -> None:
    """Encoder noise is drawn in blocks; a generator or noise scale swapped mid-stream (no
    reset) draws afresh from there, continuing from the last sample used."""
    pos, rot = poses(300, 7)
    fast = MotionEstimator(rng=np.random.default_rng(1))
    plain = _PlainMotion(np.random.default_rng(1))
    for i, sl in enumerate(chunks(300)):
        if i == 3:
            fast.rng, plain.rng = np.random.default_rng(2), np.random.default_rng(2)
        if i == 6:
            fast.angle_noise_rad = plain.an = 3e-5
        assert all_same(fast.process(pos[sl], rot[sl]), plain.process(pos[sl], rot[sl]))


def test_motion_estimator_takes_transposed_views_like_the_env() -> None:
    """The env passes ``np.transpose(axes)`` of a strided sensordata view."""
    pos, rot = poses(80, 4)
    table = np.zeros((80, 20))
    table[:, 5:14] = rot.transpose(0, 2, 1).reshape(80, 9)  # axes[i, k] = column k of R
    axes = table[:, 5:14].reshape(-1, 3, 3)
    fast = MotionEstimator(rng=np.random.default_rng(0))
    plain = _PlainMotion(np.random.default_rng(0))
    for sl in chunks(80):
        view = np.transpose(axes[sl], (0, 2, 1))
        assert all_same(fast.process(pos[sl], view), plain.process(pos[sl], view))


def test_load_tracker_skip_equals_the_full_comparison() -> None:
    rng = np.random.default_rng(3)
    weight = 5.19
    # rises through every level, with periods that cross nothing, several levels at once,
    # a NaN sample and an exact hit of a level
    lift: FloatArray = np.concatenate(
        [
            np.zeros(60),
            np.linspace(0.0, 0.3, 40) * weight,
            np.full(20, 0.1 * weight),
            np.linspace(0.3, 0.95, 40) * weight + rng.normal(scale=0.05, size=40),
            [math.nan],
            np.linspace(0.95, 0.2, 39) * weight,
        ]
    ).astype(np.float64)
    times: FloatArray = 0.001 * np.arange(1, lift.size + 1, dtype=np.float64)
    fast, plain = LoadTracker(weight), LoadTracker(weight)
    for sl in chunks(lift.size):
        fast.update(times[sl], lift[sl])
        _plain_load_update(plain, times[sl], lift[sl])
        assert fast.share == plain.share or (math.isnan(fast.share) and math.isnan(plain.share))
        assert same(fast._crossed, plain._crossed)
    assert not np.isnan(fast._crossed).any()


def test_judge_secure_grasp_skip_keeps_the_state() -> None:
    """A period where the grip never holds resets the confirmation like the loop did."""
    scenario = draw_scenario(0, ScenarioDistribution.create(behaviours=("firm_grasp",)))
    judge = EpisodeJudge(scenario, ContactIndex.from_names(CONTACT_NAMES), 1.0)
    hold = 3.0 * scenario.weight  # N per pad: holds
    contacts = np.zeros((len(CONTACT_NAMES), 20))
    t0 = 0.0
    for pads in (hold, 0.0, hold, hold, hold):
        times = t0 + 0.001 * np.arange(1, 21)
        pp = np.full((20, 2), pads)
        period = PeriodPhysics(
            times,
            contacts,
            np.zeros((20, 2)),
            pp,
            1.0,
            force_norm=np.zeros(20),
            partner_lift=np.zeros(20),
            setpoints=np.zeros((20, 7)),
            pinch=np.zeros((20, 3)),
        )
        judge.record(period, ArmStatus(float(times[-1]), "hold", False, False, None, None))
        t0 = float(times[-1])
    # confirmation restarted after the empty period: secure from the 3rd period's start
    assert judge.secure_time == pytest.approx(0.041)
    assert judge.secure_time + SECURE_HOLD <= t0 + 1e-9


@pytest.mark.parametrize("free", [False, True])
def test_scene_run_with_limits_equals_writing_them_every_step(free: bool) -> None:
    scene = HandOverScene(SceneOptions(free_obstacles=free))
    m, d = scene.model, scene.data
    mujoco.mj_forward(m, d)
    start = mujoco.MjData(m)
    mujoco.mj_copyData(start, m, d)
    limits_start = m.actuator_forcerange.copy()
    n = 20
    rng = np.random.default_rng(0)
    arm = d.qpos[scene.arm_qadr] + rng.normal(scale=1e-3, size=(n, 7))
    gripper = np.linspace(0.05, 0.0, n)
    hand = np.tile(d.xpos[scene.hand_body], (n, 1))
    fingers = np.linspace(0.0, 0.02, n)
    pads = np.concatenate([np.full(10, 1.5), np.linspace(2.0, 6.0, 10)])  # constant, then not
    grip = np.linspace(70.0, 0.0, n)
    for finger_limits, gripper_limits in ((pads, grip), (pads, None), (None, grip)):
        mujoco.mj_copyData(d, m, start)
        m.actuator_forcerange[:] = limits_start
        got = scene.run(arm, gripper, hand, fingers, finger_limits, gripper_limits)
        got_limits = m.actuator_forcerange.copy()

        mujoco.mj_copyData(d, m, start)
        fr = m.actuator_forcerange
        fr[:] = limits_start
        want = np.empty_like(got)
        left, right = (int(a) for a in scene.partner_finger_act)
        g_act = int(scene.gripper_act)
        p_all = np.full(n, fr[left, 1]) if finger_limits is None else finger_limits
        g_all = np.full(n, fr[g_act, 1]) if gripper_limits is None else gripper_limits
        for i in range(n):
            d.ctrl[scene.arm_act] = arm[i]
            d.ctrl[scene.gripper_act] = gripper[i]
            d.ctrl[scene.hand_act] = hand[i] - PARTNER_ORIGIN
            d.ctrl[scene.partner_finger_act] = fingers[i]
            fr[left] = fr[right] = (-p_all[i], p_all[i])
            fr[g_act] = (-g_all[i], g_all[i])
            mujoco.mj_step(m, d)
            want[i] = d.sensordata
        assert same(got, want)
        assert same(got_limits, fr)


@pytest.mark.parametrize("free", [False, True])
def test_scene_run_through_the_rollout_equals_the_step_loop(free: bool) -> None:
    """Stretches of constant limits go through MuJoCo's rollout: the same sensordata, and
    the data left as the plain loop leaves it (state, warm start, controls, applied forces),
    over consecutive periods with the payload's feed-forward force applied."""
    scene = HandOverScene(SceneOptions(free_obstacles=free))
    m, d = scene.model, scene.data
    mujoco.mj_forward(m, d)
    scene.update_payload()
    plain = mujoco.MjData(m)
    mujoco.mj_copyData(plain, m, d)
    n = 20
    rng = np.random.default_rng(3)
    spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
    for _ in range(3):
        scene.compensate_payload_gravity()
        plain.qfrc_applied[:] = d.qfrc_applied
        arm = d.qpos[scene.arm_qadr] + rng.normal(scale=1e-3, size=(n, 7))
        hand = np.tile(d.xpos[scene.hand_body], (n, 1)) + rng.normal(scale=1e-3, size=(n, 3))
        fingers = np.linspace(0.0, 0.02, n)
        got = scene.run(arm, 0.05, hand, fingers)
        want = np.empty_like(got)
        for i in range(n):
            plain.ctrl[scene.arm_act] = arm[i]
            plain.ctrl[scene.gripper_act] = 0.05
            plain.ctrl[scene.hand_act] = hand[i] - PARTNER_ORIGIN
            plain.ctrl[scene.partner_finger_act] = fingers[i]
            mujoco.mj_step(m, plain)
            want[i] = plain.sensordata
        assert same(got, want)
        states = [np.empty(mujoco.mj_stateSize(m, spec)) for _ in range(2)]
        mujoco.mj_getState(m, d, states[0], spec)
        mujoco.mj_getState(m, plain, states[1], spec)
        assert same(states[0], states[1])
        for name in ("qacc_warmstart", "ctrl", "qfrc_applied", "qacc", "sensordata"):
            assert same(getattr(d, name), getattr(plain, name)), name


@pytest.mark.parametrize("huge", [False, True])
def test_scene_run_counts_warnings_and_steps_on_like_the_loop(huge: bool) -> None:
    """MuJoCo's rollout starts its warning counts from zero and stops at a warning; the
    scene keeps the counts the data had and steps a stretch with a warning as the loop does
    (here a diverging step that resets the data, then steps on from there)."""
    scene = HandOverScene()
    m, d = scene.model, scene.data
    mujoco.mj_forward(m, d)
    d.qfrc_applied[2] = 1e300 if huge else 0.0
    d.warning.number[1] = 3  # counted before (a full contact buffer, say)
    plain = mujoco.MjData(m)
    mujoco.mj_copyData(plain, m, d)
    n = 20
    arm = np.tile(d.qpos[scene.arm_qadr], (n, 1))
    hand = np.tile(d.xpos[scene.hand_body], (n, 1))
    fingers = np.zeros(n)
    got = scene.run(arm, 0.05, hand, fingers)
    want = np.empty_like(got)
    for i in range(n):
        plain.ctrl[scene.arm_act] = arm[i]
        plain.ctrl[scene.gripper_act] = 0.05
        plain.ctrl[scene.hand_act] = hand[i] - PARTNER_ORIGIN
        plain.ctrl[scene.partner_finger_act] = fingers[i]
        mujoco.mj_step(m, plain)
        want[i] = plain.sensordata
    assert same(got, want)
    assert same(d.warning.number, plain.warning.number)
    assert d.time == plain.time
    assert bool(d.warning.number[mujoco.mjtWarning.mjWARN_BADQACC]) is huge
    if not huge:
        assert d.warning.number[1] == 3  # kept (a diverging step's reset clears it)


def test_scene_process_with_a_measured_wrench_keeps_every_other_field() -> None:
    scene = HandOverScene()
    mujoco.mj_forward(scene.model, scene.data)
    scene.update_payload()
    rows = scene.run(
        np.tile(scene.data.qpos[scene.arm_qadr], (20, 1)),
        0.05,
        np.tile(scene.data.xpos[scene.hand_body], (20, 1)),
        np.zeros(20),
    )
    noise = np.random.default_rng(0).normal(size=(20, 6))
    exact = scene.process(rows, noise)
    raw, wrench = exact.wrench_raw * 1.5, exact.wrench - 1.0
    measured = scene.process(rows, noise, measured=(raw, wrench))
    assert same(measured.wrench_raw, raw) and same(measured.wrench, wrench)
    axes = rows[:, scene.s_axes].reshape(-1, 3, 3)
    assert same(measured.held_load, np.einsum("ni,ni->n", axes[:, :, 2], raw[:, :3]))
    for field in PeriodRecord._fields:
        if field not in ("wrench_raw", "wrench", "held_load"):
            assert same(getattr(measured, field), getattr(exact, field)), field
    # contact forces and pads read through views equal the plain fancy indexing
    forces = rows[:, scene._contact_cols]
    assert same(exact.contacts, np.sqrt(np.einsum("nkj,nkj->kn", forces, forces)))
    assert same(exact.pads, rows[:, scene.s_pads])
    sensor_wrench, positions, stream_axes = scene.wrist_stream(rows)
    assert same(sensor_wrench, rows[:, scene.s_wrench])
    assert same(positions, rows[:, scene.s_wrist_pos])
    assert same(stream_axes, axes)


def test_butterworth_matrices_are_the_filter() -> None:
    """Guard for the reference itself: the plain block loop is scipy's sosfilt."""
    sos = MINI45.sos()
    x = np.random.default_rng(0).normal(size=(130, 2))
    f = BlockLowpass(sos)
    zi = signal.sosfilt_zi(sos)[:, :, None] * x[0][None, None, :]
    want, _ = signal.sosfilt(sos, x, axis=0, zi=zi)
    assert np.allclose(_plain_lowpass(f, x), want, atol=1e-9)


@pytest.mark.parametrize(
    ("start", "target", "t0", "duration"),
    [(0.0, 0.045, 1.0, 0.3), (0.0312, 0.0, 2.0, 0.2), (0.01, 0.045, 0.5, 1e-3)],
)
def test_partner_fingers_held_before_and_after_equal_the_formula(
    start: float, target: float, t0: float, duration: float
) -> None:
    scenario = draw_scenario(0, ScenarioDistribution.create(behaviours=("firm_grasp",)))
    hand = np.zeros(3)
    partner = PartnerController(scenario, hand, hand, hand, hand)
    partner.finger_from, partner.finger_to = start, target
    partner.finger_t0, partner.finger_duration = t0, duration
    for first in np.arange(0.0, 3.0, 0.02):
        t = first + 0.001 * np.arange(1, 21, dtype=np.float64)
        s = np.minimum(np.maximum((t - t0) / duration, 0.0), 1.0)
        assert same(partner.finger_at(t), start + (target - start) * s)
    assert same(partner.finger_at(np.zeros(0)), np.zeros(0))


def test_partner_feels_the_load_against_the_lift_setpoints_computed() -> None:
    """feel_load reuses the target lift setpoints() computed at the period's last sample:
    the same correction as computing it again (calibrated partner, touch mid-stream)."""
    dist = ScenarioDistribution.create(behaviours=("firm_grasp",), calibrated_partner=True)
    scenario = draw_scenario(3, dist)
    assert scenario.forces is not None
    hand = np.zeros(3)
    fast = PartnerController(scenario, hand, hand, hand, hand, lift_per_newton=1e-3)
    plain = PartnerController(scenario, hand, hand, hand, hand, lift_per_newton=1e-3)
    rng = np.random.default_rng(0)
    for k in range(150):
        t = 0.02 * k + 0.001 * np.arange(1, 21, dtype=np.float64)
        if k == 20:
            fast.touched(float(t[3]))
            plain.touched(float(t[3]))
        a, _ = fast.setpoints(t)
        b, _ = plain.setpoints(t)
        assert same(a, b)
        lift = float(rng.normal(scale=3.0))
        fast.feel_load(float(t[-1]), lift, 0.02)
        plain._last_lift = None  # computed afresh
        plain.feel_load(float(t[-1]), lift, 0.02)
        assert same(fast._lift_correction, plain._lift_correction)
    assert fast._lift_correction != 0.0
