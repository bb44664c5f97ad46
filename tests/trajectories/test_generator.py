"""Tests for handover_gym.trajectories.generator (JointTrajectoryGenerator over Ruckig)."""

from __future__ import annotations

import doctest
import importlib
import pickle
from typing import Any

import numpy as np
import pytest
import ruckig

from handover_gym.trajectories import PANDA, ArmLimits, JointTrajectoryGenerator

DOFS = 7
DT = 0.001
VMAX = np.array([2.0, 2.0, 2.0, 2.0, 2.5, 2.5, 2.5])
AMAX = np.array([10.0, 10.0, 10.0, 10.0, 15.0, 15.0, 15.0])
JMAX = np.array([1000.0, 1000.0, 1000.0, 1000.0, 2000.0, 2000.0, 2000.0])
PHASES = np.arange(DOFS) * 0.3


def make(**kwargs: Any) -> JointTrajectoryGenerator:
    gen = JointTrajectoryGenerator(DOFS, VMAX, AMAX, JMAX, dt=DT, **kwargs)
    gen.reset(np.zeros(DOFS))
    return gen


def sine_target(t: float, amplitude: float = 0.4, omega: float = 2.0) -> tuple[np.ndarray, ...]:
    return (
        amplitude * np.sin(omega * t + PHASES),
        amplitude * omega * np.cos(omega * t + PHASES),
        -amplitude * omega**2 * np.sin(omega * t + PHASES),
    )


def finite_differences(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    v = np.diff(rows, axis=0) / DT
    a = np.diff(v, axis=0) / DT
    j = np.diff(a, axis=0) / DT
    return v, a, j


def assert_within_limits(rows: np.ndarray) -> None:
    v, a, j = finite_differences(rows)
    # Finite differences of an exact jerk-limited profile stay inside the limits up to
    # round-off (the jerk difference is 1e-9 relative at most).
    assert np.all(np.abs(v) <= VMAX * (1 + 1e-6)), np.abs(v).max(axis=0)
    assert np.all(np.abs(a) <= AMAX * (1 + 1e-6)), np.abs(a).max(axis=0)
    assert np.all(np.abs(j) <= JMAX * (1 + 1e-5)), np.abs(j).max(axis=0)


def run_track(
    gen: JointTrajectoryGenerator, periods: int, *, accel: bool = False, **kw: float
) -> np.ndarray:
    rows = [gen.position[None, :]]
    for k in range(periods):
        q, qd, qdd = sine_target(k * 0.02, **kw)
        gen.track(q, qd, qdd if accel else None)
        rows.append(gen.step(20))
    return np.concatenate(rows)


def distance_to_polyline(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    a = path[:-1]
    d = path[1:] - a
    dd = np.einsum("ij,ij->i", d, d)
    dd = np.where(dd > 0, dd, 1.0)
    out = np.empty(len(points))
    for i, p in enumerate(points):
        u = np.clip(np.einsum("ij,j->i", d, p) / dd - np.einsum("ij,ij->i", d, a) / dd, 0, 1)
        e = p - (a + u[:, None] * d)
        out[i] = np.sqrt(np.einsum("ij,ij->i", e, e).min())
    return out


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("name", "bad"),
    [
        ("max_velocity", [1.0] * 6),
        ("max_velocity", [1.0] * 6 + [0.0]),
        ("max_acceleration", [1.0] * 6 + [-2.0]),
        ("max_jerk", [1.0] * 6 + [np.inf]),
        ("max_jerk", [1.0] * 6 + [np.nan]),
    ],
)
def test_invalid_limits_name_argument_and_value(name: str, bad: list[float]) -> None:
    limits = {"max_velocity": VMAX, "max_acceleration": AMAX, "max_jerk": JMAX}
    limits[name] = np.array(bad)
    with pytest.raises(ValueError, match=name):
        JointTrajectoryGenerator(DOFS, **limits)
    if len(bad) == DOFS:
        with pytest.raises(ValueError, match=rf"{name}\[6\] = {bad[-1]!r}".replace("(", r"\(")):
            JointTrajectoryGenerator(DOFS, **limits)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"dt": 0.0}, "dt"),
        ({"dt": float("nan")}, "dt"),
        ({"q_min": [1.0] * DOFS, "q_max": [0.0] * DOFS}, r"q_min\[0\] = 1.0"),
        ({"q_min": [0.0] * 3}, "q_min"),
        ({"record_spacing": -1.0}, "record_spacing"),
        ({"retract_lookahead": 0.0}, "retract_lookahead"),
        ({"record_stride": 0}, "record_stride"),
        ({"brake_acceleration": [1.0] * 6 + [0.0]}, r"brake_acceleration\[6\] = 0.0"),
        ({"brake_jerk": [1.0] * 3}, "brake_jerk"),
    ],
)
def test_invalid_options(kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        JointTrajectoryGenerator(DOFS, VMAX, AMAX, JMAX, **kwargs)


def test_invalid_dofs() -> None:
    with pytest.raises(ValueError, match="dofs"):
        JointTrajectoryGenerator(0, [], [], [])


def test_invalid_targets_and_reset() -> None:
    gen = make(q_min=-np.ones(DOFS), q_max=np.ones(DOFS))
    with pytest.raises(ValueError, match="target_q"):
        gen.track(np.zeros(3))
    with pytest.raises(ValueError, match="target_q"):
        gen.track(np.full(DOFS, np.nan))
    with pytest.raises(ValueError, match="target_qd"):
        gen.track(np.zeros(DOFS), np.zeros(DOFS + 1))
    with pytest.raises(ValueError, match=r"q\[2\] = 2.0"):
        gen.reset(np.array([0, 0, 2.0, 0, 0, 0, 0]))
    with pytest.raises(ValueError, match="n must be"):
        gen.step(0)


def test_ruckig_error_becomes_value_error_naming_the_value() -> None:
    # Finite and > 0, so accepted by our checks, but Ruckig cannot plan with it.
    vmax = VMAX.copy()
    vmax[3] = 1e-300
    gen = JointTrajectoryGenerator(DOFS, vmax, AMAX, JMAX)
    gen.reset(np.zeros(DOFS))
    gen.track(np.full(DOFS, 0.5))
    with pytest.raises(ValueError, match="1e-300") as info:
        gen.step(20)
    assert isinstance(info.value.__cause__, ruckig.RuckigError)
    assert "max_velocity=" in str(info.value) and "\n" not in str(info.value)


def test_ruckig_error_with_bad_braking_limit_names_it() -> None:
    jerk = JMAX.copy()
    jerk[2] = 1e-300
    gen = make(brake_jerk=jerk)
    run_track(gen, 10)
    gen.brake()
    with pytest.raises(ValueError, match=r"max_jerk=.*1e-300.*\(braking limits\)"):
        gen.step(20)


# --------------------------------------------------------------------------- tracking


def test_step_shape_mode_and_first_row_is_one_dt_ahead() -> None:
    gen = make()
    assert gen.mode == "idle" and gen.is_at_rest
    np.testing.assert_array_equal(gen.step(5), np.zeros((5, DOFS)))
    gen.track(np.full(DOFS, 0.3))
    rows = gen.step(20)
    assert rows.shape == (20, DOFS) and gen.mode == "track"
    np.testing.assert_array_equal(rows[-1], gen.position)
    # Starting from rest at max jerk: after one step the position is j dt^3 / 6 at most.
    assert np.all(np.abs(rows[0]) <= JMAX * DT**3 / 6 * (1 + 1e-9))
    assert np.all(rows[0] > 0.0)


@pytest.mark.parametrize(
    ("accel", "predict", "max_error"),
    [(False, True, 0.1), (True, False, 0.01), (True, True, 1e-5)],
)
def test_tracking_respects_limits_and_follows(accel: bool, predict: bool, max_error: float) -> None:
    # With the target's acceleration and the prediction to the period's end, the arm meets a
    # smooth target (4e-6 rad here); without the prediction it lags by the re-planning time.
    gen = make(predict_target=predict)
    rows = run_track(gen, 300, accel=accel)
    assert_within_limits(rows)
    # rows[20 * (k + 1)] is the state at the end of period k; the target given in period k
    # (with its velocity) predicts the target at that time.
    errors = [
        np.abs(rows[20 * (k + 1)] - sine_target((k + 1) * 0.02)[0]).max() for k in range(150, 300)
    ]
    assert max(errors) < max_error, max(errors)


def test_tracking_a_still_target_reaches_it_exactly() -> None:
    gen = make()
    goal = np.linspace(-0.5, 0.5, DOFS)
    gen.track(goal)
    rows = np.concatenate([gen.step(20) for _ in range(100)])
    assert_within_limits(rows)
    np.testing.assert_allclose(gen.position, goal, atol=1e-12)
    assert gen.is_at_rest and gen.mode == "track"


def test_target_beyond_velocity_limit_is_clipped() -> None:
    gen = make()
    gen.track(np.full(DOFS, 0.5), np.full(DOFS, 100.0))
    rows = np.concatenate([gen.step(20) for _ in range(100)])
    assert_within_limits(rows)


def test_joint_bounds_clip_target() -> None:
    bound = 0.2
    gen = make(q_min=-bound * np.ones(DOFS), q_max=bound * np.ones(DOFS))
    gen.track(np.full(DOFS, 1.0))  # a still target outside: the arm stops at the bound
    rows = np.concatenate([gen.step(20) for _ in range(100)])
    assert np.abs(rows).max() <= bound + 1e-12
    np.testing.assert_allclose(gen.position, np.full(DOFS, bound), atol=1e-12)
    gen.reset(np.zeros(DOFS))
    parts = [gen.position[None]]
    for k in range(200):
        q, qd, _ = sine_target(k * 0.02, amplitude=0.6)
        gen.track(q, qd)
        parts.append(gen.step(20))
    allrows = np.concatenate(parts)
    assert_within_limits(allrows)
    # A moving target running into the bound is clipped there (velocity capped to what can
    # stop at the bound); the lagging arm may still pass it by at most its stopping distance.
    v = np.abs(np.diff(allrows, axis=0) / DT).max(axis=0)
    stopping = v**2 / (2 * AMAX) + v * AMAX / JMAX
    assert np.all(np.abs(allrows).max(axis=0) <= bound + stopping)


# --------------------------------------------------------------------------- braking


def test_brake_stops_within_ruckig_predicted_time() -> None:
    gen = make()
    run_track(gen, 40, amplitude=0.8)
    assert not gen.is_at_rest
    # Independent prediction: a fresh Ruckig in velocity interface from the same state.
    otg = ruckig.Ruckig(DOFS)
    inp = ruckig.InputParameter(DOFS)
    inp.control_interface = ruckig.ControlInterface.Velocity
    inp.current_position = gen.position.tolist()
    inp.current_velocity = gen.velocity.tolist()
    inp.current_acceleration = gen.acceleration.tolist()
    inp.target_velocity = [0.0] * DOFS
    inp.target_acceleration = [0.0] * DOFS
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = VMAX, AMAX, JMAX
    traj = ruckig.Trajectory(DOFS)
    otg.calculate(inp, traj)
    predicted = traj.duration
    # A loose physical upper bound too: remove the acceleration, then brake at max.
    v0, a0 = np.abs(gen.velocity), np.abs(gen.acceleration)
    bound = np.max(a0 / JMAX + (v0 + a0**2 / (2 * JMAX)) / AMAX + 2 * AMAX / JMAX)
    assert predicted <= bound
    gen.brake()
    assert gen.mode == "brake"
    assert gen.time_to_target == 0.0  # not planned before the first step
    rows = [gen.position[None]]
    n_steps = 0
    while not gen.is_at_rest:
        rows.append(gen.step(1))
        n_steps += 1
        assert n_steps <= 10_000
    assert n_steps == int(np.ceil(predicted / DT - 1e-9))
    assert gen.mode == "hold"
    held = gen.step(20)
    np.testing.assert_array_equal(held, np.tile(rows[-1][-1], (20, 1)))
    assert gen.mode == "hold" and gen.is_at_rest
    assert_within_limits(np.concatenate(rows))


def test_brake_at_rest_holds_and_track_resumes() -> None:
    gen = make()
    gen.brake()
    assert gen.mode == "hold"
    gen.track(np.full(DOFS, 0.1))
    gen.step(20)
    assert gen.mode == "track" and not gen.is_at_rest


# --------------------------------------------------------------------------- retract


@pytest.mark.parametrize("brake_first", [True, False])
def test_retract_follows_reversed_path_to_start_at_rest(brake_first: bool) -> None:
    gen = make()
    rows = run_track(gen, 120, amplitude=0.3, omega=1.0)
    if brake_first:
        gen.brake()
        rows = np.concatenate([rows, *[gen.step(20) for _ in range(30)]])
        assert gen.mode == "hold"
    gen.retract()
    assert gen.mode == "retract"
    back = [rows[-1:]]
    for _ in range(2000):
        back.append(gen.step(20))
        if gen.mode == "idle":
            break
    assert gen.mode == "idle" and gen.is_at_rest
    retract_rows = np.concatenate(back)
    assert_within_limits(retract_rows)
    np.testing.assert_allclose(gen.position, np.zeros(DOFS), atol=1e-3)
    np.testing.assert_allclose(retract_rows[-1], np.zeros(DOFS), atol=1e-9)
    # It retraced the forward motion (including the braking), not a shortcut. Without a
    # prior brake, retract() brakes first: that part belongs to the path too.
    steps = np.diff(retract_rows, axis=0)
    reverses = np.einsum("ij,ij->i", steps[1:], steps[:-1]) <= 0.0
    turn = int(np.argmax(reverses)) + 1 if not brake_first else 0
    assert brake_first or 0 < turn < len(retract_rows) // 2
    forward = np.concatenate([rows, retract_rows[: turn + 1]])
    deviation = distance_to_polyline(retract_rows[::10], forward[::5])
    assert deviation.max() < 0.01, deviation.max()
    # ...and reached the far end of the forward path on the way.
    far = int(np.argmax(np.linalg.norm(rows, axis=1)))
    assert np.min(np.linalg.norm(retract_rows - rows[far], axis=1)) < 0.01
    assert len(gen.recorded_path) == 1


def test_retract_from_idle_stays_at_start() -> None:
    gen = make()
    gen.retract()
    rows = np.concatenate([gen.step(20) for _ in range(3)])
    np.testing.assert_array_equal(rows, np.zeros((60, DOFS)))
    assert gen.mode == "idle"


def test_record_is_deduplicated_and_interrupted_retract_keeps_path() -> None:
    gen = make(record_spacing=0.01)
    gen.track(np.full(DOFS, 0.4))
    for _ in range(100):
        gen.step(20)
    path = gen.recorded_path
    assert len(path) >= 3
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert np.all(steps >= 0.01)
    np.testing.assert_array_equal(path[0], np.zeros(DOFS))
    n_before = len(path)
    gen.retract()
    for _ in range(15):
        gen.step(20)
    assert 1 < len(gen.recorded_path) < n_before  # travelled-back points were dropped
    gen.track(np.full(DOFS, 0.4))  # interrupt; the path grows again from here
    for _ in range(50):
        gen.step(20)
    gen.retract()
    for _ in range(2000):
        gen.step(20)
        if gen.mode == "idle":
            break
    assert gen.mode == "idle"
    np.testing.assert_allclose(gen.position, np.zeros(DOFS), atol=1e-9)


def test_reset_clears_path_and_sets_start() -> None:
    gen = make()
    run_track(gen, 30)
    q0 = np.full(DOFS, 0.05)
    gen.reset(q0)
    assert gen.mode == "idle" and gen.is_at_rest
    np.testing.assert_array_equal(gen.recorded_path, q0[None])
    np.testing.assert_array_equal(gen.start_position, q0)
    np.testing.assert_array_equal(gen.step(3), np.tile(q0, (3, 1)))


@pytest.mark.parametrize("brake_factor", [1.0, 3.0])
def test_pickle_round_trip_mid_motion_is_exact(brake_factor: float) -> None:
    gen = make(
        retract_lookahead=0.15,
        brake_acceleration=brake_factor * AMAX,
        brake_jerk=brake_factor * JMAX,
    )
    run_track(gen, 25, accel=True)
    gen.step(7)
    clone = pickle.loads(pickle.dumps(gen))
    np.testing.assert_array_equal(clone.position, gen.position)
    np.testing.assert_array_equal(clone.step(20), gen.step(20))
    gen.brake()
    clone.brake()
    gen.step(5)
    clone.step(5)
    clone = pickle.loads(pickle.dumps(gen))  # mid-brake
    np.testing.assert_array_equal(clone.step(20), gen.step(20))
    gen.retract()
    clone.retract()
    for _ in range(20):
        np.testing.assert_array_equal(clone.step(20), gen.step(20))
    assert clone.mode == gen.mode


# --------------------------------------------------------------------------- braking limits


def brake_to_rest(gen: JointTrajectoryGenerator) -> np.ndarray:
    rows = [gen.position[None]]
    gen.brake()
    while not gen.is_at_rest:
        rows.append(gen.step(1))
        assert len(rows) <= 10_000
    return np.concatenate(rows)


def test_brake_uses_the_braking_limits_and_tracking_resumes_with_the_tracking_ones() -> None:
    factor = 3.0
    gen = make(brake_acceleration=factor * AMAX, brake_jerk=factor * JMAX)
    slow = make()
    run_track(gen, 40, amplitude=0.8)
    run_track(slow, 40, amplitude=0.8)
    np.testing.assert_array_equal(gen.velocity, slow.velocity)  # same tracking, same state
    prediction = gen.predict_stop()
    rows = brake_to_rest(gen)
    slow_rows = brake_to_rest(slow)
    assert gen.mode == "hold"
    assert len(rows) - 1 == int(np.ceil(prediction.time / DT - 1e-9))
    np.testing.assert_allclose(gen.position, prediction.position, atol=1e-9)
    _, a, j = finite_differences(rows)
    assert np.all(np.abs(a) <= factor * AMAX * (1 + 1e-6))
    assert np.all(np.abs(j) <= factor * JMAX * (1 + 1e-5))
    assert np.any(np.abs(a) > 1.5 * AMAX)  # it did brake harder than it tracks
    assert len(rows) < len(slow_rows)
    gen.track(np.full(DOFS, 0.3))
    assert_within_limits(np.concatenate([rows[-1:], *[gen.step(20) for _ in range(50)]]))


def test_retract_while_moving_first_stops_like_brake() -> None:
    gen = make(brake_acceleration=2 * AMAX, brake_jerk=4 * JMAX)
    run_track(gen, 40, amplitude=0.8)
    clone = pickle.loads(pickle.dumps(gen))
    n = int(np.ceil(gen.predict_stop().time / DT - 1e-9))
    gen.retract()
    clone.brake()
    np.testing.assert_array_equal(gen.step(n), clone.step(n))
    assert clone.mode == "hold"
    back = [gen.step(20) for _ in range(3000) if gen.mode == "retract"]
    assert gen.mode == "idle"
    assert_within_limits(np.concatenate(back))  # the retrace itself: tracking limits
    np.testing.assert_allclose(gen.position, np.zeros(DOFS), atol=1e-9)


def test_from_limits_uses_range_and_braking_preset() -> None:
    comfortable = PANDA.scaled(velocity=0.5, acceleration=0.2, jerk=0.01)
    gen = JointTrajectoryGenerator.from_limits(comfortable, braking=PANDA, dt=DT)
    np.testing.assert_array_equal(gen.max_acceleration, comfortable.max_acceleration)
    np.testing.assert_array_equal(gen.brake_acceleration, PANDA.max_acceleration)
    np.testing.assert_array_equal(gen.brake_jerk, PANDA.max_jerk)
    with pytest.raises(ValueError, match=r"q\[3\] = 0.0 is outside"):
        gen.reset(np.zeros(7))  # the Panda's joint 4 range is [-3.0718, -0.0698] rad
    default = JointTrajectoryGenerator.from_limits(comfortable)
    np.testing.assert_array_equal(default.brake_jerk, default.max_jerk)
    short = ArmLimits("two", (1.0, 1.0), (1.0, 1.0), (1.0, 1.0), (-1.0, -1.0), (1.0, 1.0))
    with pytest.raises(ValueError, match="braking has 2 joints"):
        JointTrajectoryGenerator.from_limits(comfortable, braking=short)


def test_doctests() -> None:
    module = importlib.import_module("handover_gym.trajectories.generator")
    assert doctest.testmod(module).failed == 0
