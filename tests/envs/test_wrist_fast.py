"""The wrist's one-pass paths give the numbers of the calls they stand for, bit for bit:
``MotionEstimator.features`` is ``motion_features`` of ``MotionEstimator.process``, and
``ForceTorqueSensor.read`` is ``measure`` with its overload flag, streamed period by period
(the estimators' carried state included)."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from handover_gym.envs.sensor import MINI45, ForceTorqueSensor, MotionEstimator
from handover_gym.envs.wrench import motion_features

#: Period lengths streamed (20 samples, plus odd ones: the carried state and the buffers
#: of each length are exercised).
PERIODS = (20, 20, 1, 7, 20, 64, 100, 20, 3, 20, 2)


def same(a: Any, b: Any) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def chunks(total: int) -> list[slice]:
    out, i, k = [], 0, 0
    while i < total:
        n = PERIODS[k % len(PERIODS)]
        out.append(slice(i, min(i + n, total)))
        i, k = i + n, k + 1
    return out


def poses(total: int, seed: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A wandering sensor pose: positions (total, 3) and rotations (total, 3, 3)."""
    rng = np.random.default_rng(seed)
    pos = np.cumsum(rng.normal(scale=1e-3, size=(total, 3)), axis=0)
    vec = np.cumsum(rng.normal(scale=2e-3, size=(total, 3)), axis=0)
    rot = np.empty((total, 3, 3))
    for k in range(total):
        quat, flat = np.empty(4), np.empty(9)
        angle = float(np.linalg.norm(vec[k]))
        mujoco.mju_axisAngle2Quat(quat, vec[k] / max(angle, 1e-12), angle)
        mujoco.mju_quat2Mat(flat, quat)
        rot[k] = flat.reshape(3, 3)
    return pos, rot


def test_motion_features_are_the_features_of_the_estimate() -> None:
    pos, rot = poses(600, 3)
    one = MotionEstimator(rng=np.random.default_rng(5))
    other = MotionEstimator(rng=np.random.default_rng(5))
    for sl in chunks(pos.shape[0]):
        m = other.process(pos[sl], rot[sl])
        assert same(one.features(pos[sl], rot[sl]), motion_features(m.acc, m.gyro, m.angacc))


def test_sensor_read_is_measure_with_its_overload() -> None:
    rng = np.random.default_rng(2)
    x = rng.normal(size=(500, 6)) * np.array([300.0, 300.0, 600.0, 12.0, 12.0, 12.0])
    reader = ForceTorqueSensor(MINI45, np.random.default_rng(0))
    measurer = ForceTorqueSensor(MINI45, np.random.default_rng(0))
    overloads = []
    for sl in chunks(x.shape[0]):
        y, overload = reader.read(x[sl])
        want, over = measurer.measure(x[sl])
        assert same(y, want)
        assert overload == bool(over.any())
        overloads.append(overload)
    assert any(overloads) and not all(overloads)  # both branches of the saturation ran
