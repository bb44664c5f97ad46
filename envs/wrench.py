"""Inertial compensation of a wrist force/torque sensor (LAAS paper, eq. 3-4).

A wrist sensor measures the wrench that keeps its payload (gripper plus held object) moving:
gravity and inertia as well as contacts. The contact wrench is what is left after subtracting
the wrench the known payload needs for its measured motion:
``f_contact = f_sensor - f_inertia`` and ``tau_contact = tau_sensor - tau_inertia``.

All functions are vectorised over samples: one call per control period, not per physics step.
"""

from __future__ import annotations

import importlib
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def _c_einsum() -> Any:
    """``np.einsum`` without its Python wrapper: the C function the wrapper calls when
    ``optimize`` is off (the same numbers); ``np.einsum`` itself where NumPy has no such
    module (before 2.0)."""
    try:
        return importlib.import_module("numpy._core.multiarray").c_einsum
    except (ImportError, AttributeError):
        return np.einsum


einsum = _c_einsum()


class Payload(NamedTuple):
    """Rigid payload carried by the sensor, expressed in the sensor frame.

    mass : kg; com : (3,) m, centre of mass from the sensor origin; inertia : (3, 3) kg·m²
    about the centre of mass.
    """

    mass: float
    com: FloatArray
    inertia: FloatArray


_P1 = np.array([1, 2, 0])
_P2 = np.array([2, 0, 1])


def cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise cross product of two (n, 3) arrays; several times faster than
    :func:`numpy.cross` on the small arrays of one control period.

    >>> cross(np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    array([[0., 0., 1.]])
    """
    return a.take(_P1, 1) * b.take(_P2, 1) - a.take(_P2, 1) * b.take(_P1, 1)


def skew(v: FloatArray) -> FloatArray:
    """Matrix ``S`` such that ``a @ S`` equals ``cross(a, v)`` for row vectors ``a``.

    >>> a, v = np.array([[1.0, 2.0, 3.0]]), np.array([0.5, -1.0, 2.0])
    >>> bool(np.allclose(a @ skew(v), np.cross(a, v)))
    True
    """
    x, y, z = v
    # cross(a, v) = [a1 z - a2 y, a2 x - a0 z, a0 y - a1 x]
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def inertial_wrench(
    payload: Payload, acc: FloatArray, gyro: FloatArray, angacc: FloatArray
) -> FloatArray:
    """Wrench (n, 6) the payload needs for its motion, in the sensor frame.

    Parameters
    ----------
    payload
        Mass properties in the sensor frame.
    acc
        (n, 3) accelerometer readings at the sensor origin, sensor frame: linear acceleration
        minus gravity (a body at rest reads +9.81 m/s² upwards), m/s².
    gyro
        (n, 3) angular velocity, sensor frame, rad/s.
    angacc
        (n, 3) angular acceleration, sensor frame, rad/s².

    Returns
    -------
    ndarray
        ``[m a_c, c x (m a_c) + I alpha + omega x (I omega)]`` where
        ``a_c = acc + alpha x c + omega x (omega x c)`` is the acceleration of the centre of mass.

    Examples
    --------
    A 1 kg payload at rest 0.1 m in front of the sensor needs 9.81 N up and 0.981 N·m:

    >>> p = Payload(1.0, np.array([0.1, 0.0, 0.0]), np.eye(3) * 1e-3)
    >>> z = np.zeros((1, 3))
    >>> inertial_wrench(p, np.array([[0.0, 0.0, 9.81]]), z, z).round(3)
    array([[ 0.   ,  0.   ,  9.81 ,  0.   , -0.981,  0.   ]])
    """
    c = payload.com
    c = payload.com
    cx = skew(c)
    out = np.empty((acc.shape[0], 6))
    # a_c = acc + alpha x c + omega x (omega x c), with the cross products as matrix products
    omega_dot_c = gyro @ c
    a_c = acc + angacc @ cx + gyro * omega_dot_c[:, None]
    a_c -= np.einsum("ij,ij->i", gyro, gyro)[:, None] * c
    force = out[:, :3]
    np.multiply(a_c, payload.mass, out=force)
    # tau = c x f + I alpha + omega x (I omega)
    out[:, 3:] = force @ cx.T + angacc @ payload.inertia.T + cross(gyro, gyro @ payload.inertia.T)
    return out


def inertial_matrix(payload: Payload) -> FloatArray:
    """Matrix ``W`` (15, 6) with ``motion_features(acc, gyro, angacc) @ W`` equal to
    :func:`inertial_wrench` (to rounding).

    The inertial wrench is linear in the accelerometer reading and the angular acceleration
    and bilinear in the angular velocity, so it is linear in ``[acc, alpha, vec(omega omega^T)]``.
    ``W`` is built from :func:`inertial_wrench` itself, once per payload, so one matrix product
    per control period replaces a dozen small array operations.

    >>> p = Payload(1.2, np.array([0.0, 0.01, 0.1]), np.eye(3) * 2e-3)
    >>> rng = np.random.default_rng(0)
    >>> acc, gyro, alpha = (rng.normal(size=(5, 3)) for _ in range(3))
    >>> fast = motion_features(acc, gyro, alpha) @ inertial_matrix(p)
    >>> bool(np.allclose(fast, inertial_wrench(p, acc, gyro, alpha), atol=1e-12))
    True
    """
    eye = np.eye(3)
    zero = np.zeros((3, 3))
    w = np.empty((15, 6))
    w[0:3] = inertial_wrench(payload, eye, zero, zero)  # linear in acc
    w[3:6] = inertial_wrench(payload, zero, zero, eye)  # linear in alpha
    single = inertial_wrench(payload, zero, eye, zero)  # Q(e_j)
    for j in range(3):
        for k in range(3):
            if j == k:
                w[6 + 3 * j + k] = single[j]
            else:
                both = inertial_wrench(
                    payload, np.zeros((1, 3)), (eye[j] + eye[k])[None], np.zeros((1, 3))
                )
                w[6 + 3 * j + k] = 0.5 * (both[0] - single[j] - single[k])
    return w


def motion_features(acc: FloatArray, gyro: FloatArray, angacc: FloatArray) -> FloatArray:
    """Rows ``[acc, alpha, vec(omega omega^T)]`` (n, 15) for :func:`inertial_matrix`."""
    n = acc.shape[0]
    out = np.empty((n, 15))
    out[:, 0:3] = acc
    out[:, 3:6] = angacc
    np.multiply(gyro[:, :, None], gyro[:, None, :], out=out[:, 6:].reshape(n, 3, 3))
    return out


def combine_bodies(
    masses: FloatArray,
    coms: FloatArray,
    rotations: FloatArray,
    principal_inertias: FloatArray,
    frame_pos: FloatArray,
    frame_rot: FloatArray,
) -> Payload:
    """Mass properties of rigidly joined bodies, expressed in a frame (the sensor's).

    Parameters
    ----------
    masses
        (k,) body masses, kg.
    coms
        (k, 3) world positions of the bodies' centres of mass (MuJoCo ``xipos``).
    rotations
        (k, 3, 3) world orientations of the bodies' inertia frames (``ximat``).
    principal_inertias
        (k, 3) principal moments (``body_inertia``), kg·m².
    frame_pos, frame_rot
        World position (3,) and orientation (3, 3) of the frame to express the result in.
    """
    total = float(masses.sum())
    com_world = (masses[:, None] * coms).sum(axis=0) / total
    inertia = np.zeros((3, 3))
    for m, p, rot, diag in zip(masses, coms, rotations, principal_inertias, strict=True):
        r = p - com_world
        inertia += rot @ np.diag(diag) @ rot.T + m * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
    com = frame_rot.T @ (com_world - frame_pos)
    return Payload(total, com, frame_rot.T @ inertia @ frame_rot)
