"""Deformation models and the squeeze simulation shared by Squeeze-v0 and the dataset tools.

Two fidelities behind one interface, :func:`simulate_squeeze` (plus a cross-check of the
first):

``model="lumped"`` (default, for bulk data)
    A one-degree-of-freedom viscoelastic model of the object between the fingertips. The
    elastic stress follows a nonlinear foam curve (linear-elastic rise, plateau, densification;
    Gibson & Ashby, *Cellular Solids*, ch. 5) scaled so that the stress at 40 % compression is
    the object's CV40. Rate effects: a Kelvin-Voigt damper and one quasi-linear-viscoelastic
    (Fung) relaxation branch, large and slow for memory foams. It is the mechanics of a slide
    joint with nonlinear stiffness and damping; since the gripper controller is open-loop
    between events (close at a speed until a threshold, hold, release), the joint's trajectory
    is integrated exactly, segment by segment, with linear filters in numpy instead of being
    stepped in MuJoCo with a Python force callback at every step: about a thousand squeezes
    per second instead of ≈ 10. Rigid fingertips are kinematic (they follow the command); the
    SoftHand's compliant transmission is solved quasi-statically for the elastic force.

``model="lumped-mujoco"`` (cross-check)
    The same lumped force law applied between two fingertip slide joints driven by MuJoCo
    position actuators (the SoftHand's transmission compliance as their gain), stepped at
    2 kHz in Python: checks the exact integration and the SoftHand's quasi-static compliance
    of ``"lumped"`` against time stepping (≈ 100× slower).

``model="flex"`` (validation)
    A MuJoCo flex solid (``flexcomp`` with ``<elasticity young poisson damping>``,
    ``dof="trilinear"``, ``integrator="discrete"`` since MuJoCo 4 no longer integrates flex
    elasticity implicitly) squeezed between two pads on slide joints, with the same controller
    stepped at 1 kHz. Linear elastic: it has no plateau or densification, so it is calibrated to
    agree with the lumped model at 40 % compression (see :func:`flex_young_modulus`); it is
    ≈ 1000× slower.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.signal import lfilter

from handover_gym.envs.squeeze.grippers import GripperSpec, get_gripper
from handover_gym.envs.squeeze.objects import SoftObject, get_object

__all__ = [
    "FLEX_LARGE_STRAIN_FACTOR",
    "MODELS",
    "SqueezeCommand",
    "SqueezeResult",
    "contact_area",
    "elastic_stress",
    "fits",
    "flex_young_modulus",
    "iso3386_cv40",
    "simulate_squeeze",
]

#: The MJCF templates of the flex and lumped-MuJoCo scenes (package data of this sub-package).
ASSETS = resources.files("handover_gym.envs.squeeze").joinpath("assets")

FloatArray = NDArray[np.float64]

MODELS: tuple[str, ...] = ("lumped", "flex", "lumped-mujoco")

#: Strain of the CV40 reading (ISO 3386-1).
CV40_STRAIN = 0.4
#: Kelvin-Voigt damping as a fraction of CV40 per unit strain rate, s (≈ 10 % extra stress at a
#: strain rate of 2/s, the 2F-85's full speed on a 60 mm sample; typical of open-cell PU).
KV_DAMPING_S = 0.05
#: Fingertip travel per internal integration step, m (0.05 mm resolves force thresholds).
TRAVEL_PER_STEP = 5e-5
#: Effective modulus of the crushed foam beyond 97 % of its densification strain, Pa (solid
#: polyurethane is ≈ 10-50 MPa; the cell walls touch, so the object stops yielding).
SOLID_MODULUS = 5e6
#: Largest overshoot of the force threshold before the motor stalls (the threshold is a
#: current limit on the 2F-85 and the RG6's force target; ≈ 10 %, plausible value).
STALL_OVERSHOOT = 0.10
#: Hold time at the threshold before the release, s (default of SqueezeCommand.hold_time).
HOLD_TIME = 1.0
#: Largest pre-compression of an object wider than the gripper's stroke (the study's 90 mm
#: blue die in the 85 mm 2F-85): the squeeze starts with the fingers at their widest.
MAX_PRECOMPRESSION = 0.10
#: RG6 threshold steps: first threshold (the gripper's minimum), increment and hold per step.
RG6_STEP_FORCE = 15.0
RG6_STEP_HOLD = 0.4
#: Recording continues this long after the fingertips lose contact during the release, s.
AFTER_RELEASE = 0.3
#: MuJoCo flex (trilinear, linear elasticity): ratio of the plate force at 40 % compression to
#: E·0.4·A for a block between frictionless plates. Measured here with mujoco 4.0.1: 0.97-1.01
#: (the flex's elasticity is close to linear in engineering strain up to 40 %);
#: tests/envs/squeeze/test_squeeze_model.py re-measures it through the ISO 3386 test.
FLEX_LARGE_STRAIN_FACTOR = 1.0


@dataclass(frozen=True)
class SqueezeCommand:
    """What the gripper is told to do (validated against the gripper's ranges).

    Attributes
    ----------
    speed : float
        Closing (and opening) speed of the fingertip gap (SoftHand: of the motor's gap), m/s.
    force_threshold : float
        Force at which the gripper stops closing (RG6: the last of the rising thresholds), N.
    closure : float or None
        Waypoint command (the study's SoftHand protocol): the hand starts fully open and its
        motor closes to this fraction of its range (0.8 = 80 %), then holds; the force
        threshold then only stalls the motor. None: close until the force threshold.
    start_delay : float
        Time the hand stays open before closing, s (the study's SoftHand: 1 s).
    hold_time : float
        Hold before the release, s.
    """

    speed: float
    force_threshold: float
    closure: float | None = None
    start_delay: float = 0.0
    hold_time: float = 1.0


class SqueezeResult(NamedTuple):
    """One recorded squeeze, on the gripper's sample grid.

    Attributes
    ----------
    time : ndarray (n,)
        Sample times from the start of closing, s.
    channels : ndarray (n, n_channels)
        Recorded channels with quantisation and noise, in the gripper's units
        (:attr:`GripperSpec.channels`, :attr:`GripperSpec.units`).
    force : ndarray (n,)
        True squeezing force, N.
    gap : ndarray (n,)
        True fingertip gap, m.
    strain : ndarray (n,)
        Compression of the object (engineering strain).
    peak_force : float
        Largest force over the whole squeeze (fine grid), N.
    contact_time : float
        First contact, s (NaN if never).
    threshold_time : float
        Time the (last) threshold was first reached, s (NaN if never).
    release_time : float
        Start of the release, s.
    """

    time: FloatArray
    channels: FloatArray
    force: FloatArray
    gap: FloatArray
    strain: FloatArray
    peak_force: float
    contact_time: float
    threshold_time: float
    release_time: float


# --------------------------------------------------------------------------- constitutive law


def _shape(obj: SoftObject, strain: FloatArray) -> FloatArray:
    """Unnormalised foam curve: tanh rise, linear plateau, densification pole at ε_D."""
    e_d = obj.densification_strain
    r = np.clip(strain / e_d, 0.0, 0.97)
    return (
        np.tanh(strain / obj.yield_strain)
        + obj.plateau_slope * strain
        + obj.densification * r**4 / (1.0 - r)
    )


def elastic_stress(obj: SoftObject, strain: FloatArray | float, scale: float = 1.0) -> FloatArray:
    """Equilibrium compressive stress of the object at an engineering strain, Pa.

    Parameters
    ----------
    obj : SoftObject
    strain : array_like
        Engineering compressive strain (0 = free, positive = compressed).
    scale : float, default 1.0
        Multiplier (sample-to-sample stiffness variation).

    Returns
    -------
    ndarray
        Stress, Pa; exactly ``cv40_kpa * 1e3 * scale`` at 40 % strain.

    Examples
    --------
    >>> from handover_gym.envs.squeeze.objects import get_object
    >>> float(elastic_stress(get_object("T3240"), 0.4))
    4000.0
    """
    e = np.maximum(np.asarray(strain, dtype=np.float64), 0.0)
    norm = float(_shape(obj, np.array(CV40_STRAIN)))
    crushed = SOLID_MODULUS * np.maximum(e - 0.97 * obj.densification_strain, 0.0)
    return scale * (obj.cv40_kpa * 1e3 * _shape(obj, e) / norm + crushed)


def contact_area(gripper: GripperSpec, obj: SoftObject, strain: FloatArray | float) -> FloatArray:
    """Effective contact area between one fingertip and the object, m².

    The pad area, capped by the object's face; fingers that wrap the object (SoftHand) or
    curve around it (Barrett Hand) touch more of it as it is compressed
    (:attr:`GripperSpec.contact_growth`).
    """
    w = min(gripper.pad_size[0], obj.size[1])
    h = min(gripper.pad_size[1], obj.size[2])
    e = np.clip(np.asarray(strain, dtype=np.float64), 0.0, 1.0)
    return w * h * (1.0 + gripper.contact_growth * e)


# ----------------------------------------------------------------------- lumped integration


class _State:
    """Carried state of the lumped model between segments."""

    def __init__(self) -> None:
        self.q = 0.0  # relaxation-branch stress, Pa
        self.sigma_prev = 0.0  # elastic stress at the end of the last segment, Pa
        self.strain_prev = 0.0


class _Params(NamedTuple):
    obj: SoftObject
    gripper: GripperSpec
    width: float  # m (sampled)
    stiffness_scale: float
    area_scale: float


def _segment_force(
    p: _Params, state: _State, gap: FloatArray, dt: float, commit: bool
) -> tuple[FloatArray, FloatArray]:
    """Force (N) and strain along a fingertip-gap trajectory, continuing from ``state``."""
    strain = np.maximum(p.width - gap, 0.0) / p.width
    sigma_e = elastic_stress(p.obj, strain, p.stiffness_scale)
    d_sigma = np.diff(sigma_e, prepend=state.sigma_prev)
    a = math.exp(-dt / p.obj.relax_time)
    q, _ = lfilter([1.0], [1.0, -a], d_sigma, zi=[a * state.q])
    strain_rate = np.diff(strain, prepend=state.strain_prev) / dt
    eta = KV_DAMPING_S * p.obj.cv40_kpa * 1e3 * p.stiffness_scale
    sigma = sigma_e + p.obj.relax_fraction * q + eta * strain_rate
    sigma = np.where(strain > 0.0, np.maximum(sigma, 0.0), 0.0)
    force = sigma * contact_area(p.gripper, p.obj, strain) * p.area_scale
    if commit and len(gap):
        state.q = float(q[-1])
        state.sigma_prev = float(sigma_e[-1])
        state.strain_prev = float(strain[-1])
    return force, strain


def _compliant_gap(p: _Params, motor_gap: FloatArray) -> FloatArray:
    """Fingertip gap of a hand whose fingers yield with the series stiffness (SoftHand).

    Solves ``motor_gap = gap - F_e(gap) / k`` (the force pushes the fingertips open) by inverting
    a monotone table of the elastic force ``F_e``. The rate-dependent part of the force (damping,
    relaxation) is left out of the deflection: a first-order approximation that keeps the
    integration explicit (it would move the fingertips by at most ≈ 0.4 F / k).
    """
    k = p.gripper.series_stiffness
    w = p.width
    delta = np.linspace(0.0, w, 600)
    f_el = (
        elastic_stress(p.obj, delta / w, p.stiffness_scale)
        * contact_area(p.gripper, p.obj, delta / w)
        * p.area_scale
    )
    h = delta + f_el / k  # motor-side compression for a fingertip compression delta
    delta_m = w - motor_gap
    comp = np.interp(delta_m, h, delta, left=0.0)
    comp = np.where(delta_m > 0, comp, delta_m)  # negative: not in contact, gap = motor gap
    return w - comp


def _quantise(x: FloatArray, step: float) -> FloatArray:
    return np.round(x / step) * step


class _Trajectory:
    """Fine-grid trajectory built segment by segment."""

    def __init__(self, p: _Params, dt: float) -> None:
        self.p = p
        self.dt = dt
        self.state = _State()
        self.t: list[FloatArray] = []
        self.motor: list[FloatArray] = []
        self.gap: list[FloatArray] = []
        self.force: list[FloatArray] = []
        self.strain: list[FloatArray] = []
        self.moving: list[FloatArray] = []
        self.now = 0.0

    @property
    def motor_gap(self) -> float:
        return float(self.motor[-1][-1])

    def _evaluate(self, motor: FloatArray, commit: bool) -> tuple[FloatArray, ...]:
        if math.isfinite(self.p.gripper.series_stiffness):
            gap = _compliant_gap(self.p, motor)
        else:
            gap = motor
        force, strain = _segment_force(self.p, self.state, gap, self.dt, commit)
        return gap, force, strain

    def append(self, motor: FloatArray, moving: bool) -> None:
        if not len(motor):
            return
        gap, force, strain = self._evaluate(motor, commit=True)
        n = len(motor)
        self.t.append(self.now + self.dt * np.arange(1, n + 1, dtype=np.float64))
        self.now += self.dt * n
        self.motor.append(motor)
        self.gap.append(gap)
        self.force.append(force)
        self.strain.append(strain)
        self.moving.append(np.full(n, 1.0 if moving else 0.0))

    def close_until(
        self, speed: float, threshold: float, latency: float, floor: float = 0.0
    ) -> float:
        """Close at ``speed`` until the force reaches ``threshold`` or the motor gap ``floor``.

        Returns the threshold's crossing time (NaN if the floor came first).
        """
        g0 = self.motor_gap
        n = math.ceil(max(g0 - floor, 0.0) / (speed * self.dt)) + 1
        motor = np.maximum(g0 - speed * self.dt * np.arange(1, n + 1), floor)
        probe = _State()
        probe.__dict__.update(self.state.__dict__)
        saved, self.state = self.state, probe
        _, force, _ = self._evaluate(motor, commit=False)
        self.state = saved
        hit = np.flatnonzero(force >= threshold)
        if len(hit):
            k = int(hit[0])
            crossing = self.now + self.dt * (k + 1)
            k_stop = min(n, k + 1 + round(latency / self.dt))
            # The threshold is the motor's force (current) limit: during the latency the
            # fingers stall once the force overshoots it by STALL_OVERSHOOT.
            cap = min((1.0 + STALL_OVERSHOOT) * threshold, self.p.gripper.force_range[1])
            over = np.flatnonzero(force[k:k_stop] >= cap)
            if len(over):
                k_stop = k + int(over[0]) + 1
        else:
            crossing, k_stop = math.nan, n
        self.append(motor[:k_stop], moving=True)
        return crossing

    def hold(self, duration: float) -> None:
        n = max(1, round(duration / self.dt))
        self.append(np.full(n, self.motor_gap), moving=False)

    def open_until_free(self, speed: float, limit: float) -> None:
        g0 = self.motor_gap
        n = math.ceil(max(limit - g0, 0.0) / (speed * self.dt)) + 1
        motor = np.minimum(g0 + speed * self.dt * np.arange(1, n + 1), limit)
        _gap, force, _ = self._evaluate(motor, commit=False)
        free = np.flatnonzero(force <= 0.0)
        k_end = n
        if len(free):
            k_end = min(n, int(free[0]) + 1 + round(AFTER_RELEASE / self.dt))
        self.append(motor[:k_end], moving=True)

    def arrays(self) -> tuple[FloatArray, ...]:
        cat = np.concatenate
        return (
            cat(self.t),
            cat(self.motor),
            cat(self.gap),
            cat(self.force),
            cat(self.strain),
            cat(self.moving),
        )


def _rg6_thresholds(gripper: GripperSpec, final: float) -> list[float]:
    """Rising RG6 thresholds: from the gripper's minimum in RG6_STEP_FORCE steps to ``final``."""
    lo = gripper.force_range[0]
    steps = list(np.arange(lo, final, RG6_STEP_FORCE))
    if not steps or final - steps[-1] > 1e-9:
        steps.append(final)
    return [float(s) for s in steps]


def _record(
    gripper: GripperSpec,
    t: FloatArray,
    motor: FloatArray,
    gap: FloatArray,
    force: FloatArray,
    strain: FloatArray,
    moving: FloatArray,
    rng: np.random.Generator,
    noise: bool,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Sample the fine trajectory on the gripper's grid and apply the sensor models."""
    ts = np.arange(0.0, t[-1] + 1e-12, 1.0 / gripper.sample_rate)
    tt = np.concatenate([[0.0], t])
    mo = np.concatenate([[motor[0]], motor])
    gp = np.interp(ts, tt, np.concatenate([[gap[0]], gap]))
    fs = np.interp(ts, tt, np.concatenate([[0.0], force]))
    ss = np.interp(ts, tt, np.concatenate([[0.0], strain]))
    mv = np.interp(ts, tt, np.concatenate([[1.0], moving]))
    if gripper.name == "barrett":
        channels = _barrett_channels(gripper, np.interp(ts, tt, mo), fs, ss, rng, noise)
        return ts, channels, fs, gp, ss
    if gripper.name == "softhand":
        pos = (gripper.max_opening - np.interp(ts, tt, mo)) / gripper.gap_per_rad
    else:
        pos = gp
    effort = gripper.effort_offset * (mv > 0.5) + gripper.effort_per_newton * fs
    if noise:
        effort = effort + rng.normal(0.0, gripper.effort_noise, size=effort.shape)
        pos = pos + rng.normal(0.0, 0.3 * gripper.position_resolution, size=pos.shape)
    pos = _quantise(pos, gripper.position_resolution)
    effort = np.maximum(_quantise(effort, gripper.effort_resolution), 0.0)
    return ts, np.stack([pos, effort], axis=1), fs, gp, ss


# ------------------------------------------------------------------- Barrett Hand channels

#: TorqueSwitch breakaway force of a Barrett finger, N: the inner link stops once the finger
#: meets this resistance and the outer link closes on alone (BH8-282 manual: the clutch
#: breaks away at a set torque; 1 N at the fingertip is a plausible value).
BARRETT_BREAKAWAY = 1.0
#: Outer-joint angle per inner-joint angle before breakaway (TorqueSwitch coupling; 1/3 is
#: the BH8 series' nominal ratio, approximate).
BARRETT_COUPLING = 1.0 / 3.0
#: Share of the squeeze force on finger 1 (the rest on finger 2; finger 3 opposes both).
BARRETT_F1_SHARE = 0.5
#: Fingertip torque sensors: lever from the strain gauge to the contact, m (plausible), and
#: range ±1 N·m (study).
BARRETT_TORQUE_LEVER = 0.03
BARRETT_TORQUE_RANGE = 1.0
#: Tactile pads: 8 rows along the finger × 3 columns, range 10 N/cm² (study), resolution
#: 0.02 N per cell (study: 0.01-0.02 N) over a cell of (40 / 8) × (25 / 3) mm = 0.42 cm².
BARRETT_ROWS, BARRETT_COLS = 8, 3
BARRETT_TACTILE_RANGE = 10.0
BARRETT_TACTILE_RESOLUTION = 0.02 / 0.42
#: Strain at which a curved fingertip touches the object over its whole pad (plausible).
BARRETT_FULL_CONTACT_STRAIN = 0.3
#: Cell-to-cell gain spread of the tactile pads (a fixed calibration of the simulated hand,
#: drawn once from the seed below; capacitive cells differ by ≈ 10 %, plausible).
BARRETT_GAIN_SPREAD = 0.10
BARRETT_GAIN_SEED = 282


def _pad_overlap(n: int, fraction: FloatArray) -> FloatArray:
    """Overlap (0-1) of ``n`` equal cells with a centred patch covering ``fraction`` of them.

    ``fraction`` (k,) -> (k, n).
    """
    edges = np.linspace(-0.5, 0.5, n + 1)
    half = 0.5 * np.clip(fraction, 0.0, 1.0)[:, None]
    lo = np.maximum(edges[None, :-1], -half)
    hi = np.minimum(edges[None, 1:], half)
    return np.maximum(hi - lo, 0.0) * n


def _barrett_channels(
    g: GripperSpec,
    motor: FloatArray,
    force: FloatArray,
    strain: FloatArray,
    rng: np.random.Generator,
    noise: bool,
) -> FloatArray:
    """The Barrett Hand's 107 channels from the sampled gap, squeeze force and strain.

    Finger 3 carries the whole squeeze force, fingers 1 and 2 share it. The inner joints
    follow the commanded closure (gap ``max_opening - motor`` over ``gap_per_rad``) until the
    finger meets :data:`BARRETT_BREAKAWAY`; then they stay and the outer joints take the rest
    (TorqueSwitch). The tactile pads see the finger's force spread over a contact patch that
    grows with compression; the palm does not touch the object.
    """
    k = len(motor)
    theta = (g.max_opening - motor) / g.gap_per_rad
    forces = np.stack([BARRETT_F1_SHARE * force, (1 - BARRETT_F1_SHARE) * force, force], axis=1)
    joints = np.zeros((k, 8))
    for i in range(3):
        hit = np.flatnonzero(forces[:, i] >= BARRETT_BREAKAWAY)
        theta_b = theta[hit[0]] if len(hit) else math.inf
        inner = np.minimum(theta, theta_b)
        joints[:, 2 * i] = inner
        joints[:, 2 * i + 1] = BARRETT_COUPLING * inner + np.maximum(theta - theta_b, 0.0)
    torque = BARRETT_TORQUE_LEVER * forces
    along = np.clip(np.sqrt(np.maximum(strain, 0.0) / BARRETT_FULL_CONTACT_STRAIN), 0.05, 1.0)
    across = np.clip(along * 1.5, 0.05, 1.0)
    pad_len, pad_w = g.pad_size[1], g.pad_size[0]
    patch_cm2 = along * pad_len * across * pad_w * 1e4
    rows = _pad_overlap(BARRETT_ROWS, along)
    cols = _pad_overlap(BARRETT_COLS, across)
    cover = (rows[:, :, None] * cols[:, None, :]).reshape(k, -1)  # (k, 24)
    gains = 1.0 + BARRETT_GAIN_SPREAD * np.random.default_rng(BARRETT_GAIN_SEED).standard_normal(
        (3, BARRETT_ROWS * BARRETT_COLS)
    )
    pressure = forces / patch_cm2[:, None]  # N/cm², (k, 3)
    tactile = pressure[:, :, None] * cover[:, None, :] * gains[None]
    tactile = np.concatenate([tactile.reshape(k, -1), np.zeros((k, 24))], axis=1)
    if noise:
        joints = joints + rng.normal(0.0, 0.3 * g.position_resolution, size=joints.shape)
        torque = torque + rng.normal(0.0, g.effort_noise, size=torque.shape)
        tactile = tactile + rng.normal(0.0, 0.5 * BARRETT_TACTILE_RESOLUTION, size=tactile.shape)
    joints = _quantise(joints, g.position_resolution)
    torque = np.clip(_quantise(torque, g.effort_resolution), -BARRETT_TORQUE_RANGE,
                     BARRETT_TORQUE_RANGE)  # fmt: skip
    tactile = np.clip(_quantise(tactile, BARRETT_TACTILE_RESOLUTION), 0.0, BARRETT_TACTILE_RANGE)
    return np.concatenate([joints, torque, tactile], axis=1)


# -------------------------------------------------------------------------------- public API


def fits(gripper: GripperSpec, obj: SoftObject) -> bool:
    """Whether ``obj`` can be squeezed by ``gripper`` (pre-compressed by at most 10 %)."""
    return obj.width * (1.0 - MAX_PRECOMPRESSION) < gripper.max_opening


def _resolve(gripper: GripperSpec | str, obj: SoftObject | str) -> tuple[GripperSpec, SoftObject]:
    g = get_gripper(gripper) if isinstance(gripper, str) else gripper
    o = get_object(obj) if isinstance(obj, str) else obj
    if not fits(g, o):
        raise ValueError(
            f"object: {o.name!r} ({o.width * 1e3:.0f} mm) does not fit between the fingers of "
            f"{g.name} ({g.max_opening * 1e3:.0f} mm)"
        )
    return g, o


def simulate_squeeze(
    gripper: GripperSpec | str,
    obj: SoftObject | str,
    command: SqueezeCommand,
    rng: np.random.Generator | None = None,
    model: str = "lumped",
    variability: bool = True,
    noise: bool = True,
) -> SqueezeResult:
    """Simulate one squeeze and release of ``obj`` by ``gripper``.

    Parameters
    ----------
    gripper : GripperSpec or str
        Gripper spec or name (``"2f85"``, ``"rg6"``, ``"softhand"``, ``"barrett"``).
    obj : SoftObject or str
        Object or its name.
    command : SqueezeCommand
        Closing speed (m/s) and force threshold (N), checked against the gripper's ranges;
        optionally a waypoint closure (``model="lumped"`` only).
    rng : numpy.random.Generator, optional
        Source of the squeeze-to-squeeze variability and sensor noise (default: seed 0).
    model : {"lumped", "flex", "lumped-mujoco"}
        Deformation model.
    variability : bool, default True
        Sample the object's size (σ 1 %), stiffness (σ 3 %), contact area (σ 3 %) and the
        starting clearance (2-8 mm) from ``rng``; otherwise nominal values and 4 mm.
    noise : bool, default True
        Add sensor noise (quantisation is always applied).

    Returns
    -------
    SqueezeResult
    """
    if model not in MODELS:
        raise ValueError(f"model: unknown deformation model {model!r}; known: {MODELS}")
    g, o = _resolve(gripper, obj)
    speed = g.check_speed(command.speed)
    threshold = g.check_force(command.force_threshold)
    _check_waypoints(command, model)
    rng = np.random.default_rng(0) if rng is None else rng
    if variability:
        width = o.width * (1.0 + 0.01 * rng.standard_normal())
        stiff = 1.0 + 0.03 * rng.standard_normal()
        area = 1.0 + 0.03 * rng.standard_normal()
        clearance = rng.uniform(0.002, 0.008)
    else:
        width, stiff, area, clearance = o.width, 1.0, 1.0, 0.004
    start_gap = g.max_opening if command.closure is not None else width + clearance
    start_gap = min(start_gap, g.max_opening)
    p = _Params(o, g, width, stiff, area)
    if model == "flex":
        arrays = _stepped_trajectory(p, _FlexScene(p, start_gap), speed, threshold, start_gap)
    elif model == "lumped-mujoco":
        scene = _LumpedScene(p, start_gap)
        arrays = _stepped_trajectory(p, scene, speed, threshold, start_gap)
    else:
        arrays = _lumped_trajectory(p, command, speed, threshold, start_gap)
    t, motor, gap, force, strain, moving, contact, crossing, release = arrays
    ts, channels, fs, gp, ss = _record(g, t, motor, gap, force, strain, moving, rng, noise)
    return SqueezeResult(
        time=ts,
        channels=channels,
        force=fs,
        gap=gp,
        strain=ss,
        peak_force=float(np.max(force)),
        contact_time=contact,
        threshold_time=crossing,
        release_time=release,
    )


def _check_waypoints(command: SqueezeCommand, model: str) -> None:
    """``ValueError`` naming the field if the command's waypoint part is not usable."""
    if not (math.isfinite(command.hold_time) and command.hold_time > 0):
        raise ValueError(f"hold_time: expected a positive time in s, got {command.hold_time!r}")
    if not (math.isfinite(command.start_delay) and command.start_delay >= 0):
        raise ValueError(f"start_delay: expected a time ≥ 0 s, got {command.start_delay!r}")
    if command.closure is None:
        return
    if not (0.0 < command.closure <= 1.0):
        raise ValueError(f"closure: expected a fraction in (0, 1], got {command.closure!r}")
    if model != "lumped":
        raise ValueError(f"closure: waypoint commands need model='lumped', got {model!r}")


def _lumped_trajectory(
    p: _Params, command: SqueezeCommand, speed: float, threshold: float, start_gap: float
) -> tuple[
    FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, float, float, float
]:
    g = p.gripper
    dt = min(TRAVEL_PER_STEP / speed, 0.5 / g.sample_rate)
    traj = _Trajectory(p, dt)
    traj.append(np.array([start_gap]), moving=False)
    if command.start_delay > 0:
        traj.hold(command.start_delay)
    if command.closure is not None:
        floor = g.max_opening * (1.0 - command.closure)
        crossing = traj.close_until(speed, threshold, g.stop_latency, floor=floor)
        traj.hold(command.hold_time)
    elif g.control == "force_steps":
        crossing = math.nan
        for level in _rg6_thresholds(g, threshold):
            crossing = traj.close_until(speed, level, g.stop_latency)
            traj.hold(RG6_STEP_HOLD if level < threshold else command.hold_time)
    else:
        crossing = traj.close_until(speed, threshold, g.stop_latency)
        traj.hold(command.hold_time)
    release = traj.now
    traj.open_until_free(speed, start_gap)
    t, motor, gap, force, strain, moving = traj.arrays()
    touching = np.flatnonzero(force > 0.0)
    contact = float(t[touching[0]]) if len(touching) else math.nan
    return t, motor, gap, force, strain, moving, contact, crossing, release


def iso3386_cv40(obj: SoftObject | str, model: str = "lumped") -> float:
    """Measure CV40 as ISO 3386-1 does, on the simulated object, kPa.

    The whole sample is compressed between plates larger than it at 100 mm/min (≈ 1.67 mm/s)
    and the stress at 40 % compression is read. This goes through the same integration as a
    squeeze (rate effects included), so it checks the calibration end to end.
    """
    o = get_object(obj) if isinstance(obj, str) else obj
    plates = GripperSpec(
        name="iso3386",
        control="speed_threshold",
        channels=("position", "force"),
        units=("m", "N"),
        max_opening=1.0,
        speed_range=(1e-4, 1.0),
        study_speeds=(1.0 / 600.0,),
        speed_labels=("100mm/min",),
        force_range=(0.0, 1e6),
        pad_size=(1.0, 1.0),
        sample_rate=100.0,
        position_resolution=1e-6,
        effort_resolution=1e-6,
        effort_noise=0.0,
        effort_per_newton=1.0,
        effort_offset=0.0,
        stop_latency=0.0,
    )
    speed = 0.1 / 60.0  # 100 mm/min (ISO 3386-1)
    p = _Params(o, plates, o.width, 1.0, 1.0)
    if model == "flex":
        force = _flex_force_at_strain(p, speed, CV40_STRAIN)
    else:
        traj = _Trajectory(p, TRAVEL_PER_STEP / speed)
        traj.append(np.array([o.width]), moving=False)
        n = round(CV40_STRAIN * o.width / (speed * traj.dt))
        gaps: FloatArray = o.width - speed * traj.dt * np.arange(1, n + 1, dtype=np.float64)
        traj.append(gaps, moving=True)
        _, _, _, f, _, _ = traj.arrays()
        force = float(f[-1])
    area = o.size[1] * o.size[2]
    return force / area / 1e3


def flex_young_modulus(gripper: GripperSpec, obj: SoftObject) -> float:
    """Young's modulus of the flex stand-in, Pa, so that it matches the lumped force at 40 %.

    ``E = (CV40 / 0.4) · (A_contact / A_face) / FLEX_LARGE_STRAIN_FACTOR``: the secant modulus
    at 40 % compression, scaled from the pad's contact area to the flex's face (a trilinear flex
    deforms as a whole, it cannot indent under a small pad) and corrected for MuJoCo's large-
    strain elasticity.
    """
    a_face = obj.size[1] * obj.size[2]
    a_contact = float(contact_area(gripper, obj, CV40_STRAIN))
    return obj.cv40_kpa * 1e3 / CV40_STRAIN * (a_contact / a_face) / FLEX_LARGE_STRAIN_FACTOR


# ------------------------------------------------------------------------- flex validation


#: Physics step of the flex scene, s.
FLEX_TIMESTEP = 1e-3
#: Contact of plates and flex, as direct stiffness and damping (solref "-k -b", N/m, N·s/m):
#: the flex's vertices are light (a few grams), so a time-constant solref would make the
#: contact softer than the foam and take up part of the compression.
FLEX_SOLREF = "-200000 -200"
#: Collision-vertex grid of the trilinear flex (per axis).
FLEX_COUNT = 3
#: Plate drive gain for rigid grippers, N/m, and its damping, N·s/m (critically damped with
#: the 50 g plate: kv = 2 sqrt(kp m)).
FLEX_RIGID_KP = 2e4
FLEX_PLATE_MASS = 0.05
#: MuJoCo's flex ``damping`` β = η / E damps ≈ 10× more than the Kelvin-Voigt stress η ε̇ it
#: stands for in this scene (measured here, mujoco 4.0.1, on the study's 40-50 mm thick
#: foams of Table 2.2: with 0.1 the force at 40 % agrees with the lumped model within 9 % for
#: non-memory foams at 30-80 mm/s, with 0.3 it reads 13-36 % high; without damping the flex
#: goes unstable).
FLEX_DAMPING_SCALE = 0.1


class _FlexScene:
    """The flex squeeze scene, compiled from ``assets/squeeze_flex.xml``."""

    def __init__(self, p: _Params, start_gap: float) -> None:
        import mujoco

        o, g = p.obj, p.gripper
        young = flex_young_modulus(g, o) * p.stiffness_scale * p.area_scale
        # each fingertip's servo carries half of the gap's compliance: kp = 2 k_series
        kp = 2.0 * g.series_stiffness if math.isfinite(g.series_stiffness) else FLEX_RIGID_KP
        kv = 2.0 * math.sqrt(kp * FLEX_PLATE_MASS)
        half_t = 0.005
        spacing = [sz / (FLEX_COUNT - 1) for sz in (p.width, o.size[1], o.size[2])]
        template = ASSETS.joinpath("squeeze_flex.xml")
        xml = template.read_text().format(
            timestep=FLEX_TIMESTEP,
            left_x=-(start_gap / 2 + half_t),
            right_x=start_gap / 2 + half_t,
            plate_half_t=half_t,
            plate_half_y=o.size[1] / 2 + 0.01,
            plate_half_z=o.size[2] / 2 + 0.01,
            count=FLEX_COUNT,
            spacing_x=spacing[0],
            spacing_y=spacing[1],
            spacing_z=spacing[2],
            mass=o.density * p.width * o.size[1] * o.size[2],
            young=young,
            poisson=0.0,  # PU foam under compression: ν ≈ 0 (Gibson & Ashby, ch. 5)
            # Stiffness-proportional damping: β E ε̇ equals the lumped Kelvin-Voigt stress.
            damping=FLEX_DAMPING_SCALE
            * KV_DAMPING_S
            * o.cv40_kpa
            * 1e3
            * p.stiffness_scale
            / young,
            solref=FLEX_SOLREF,
            kp=kp,
            kv=kv,
        )
        self.mujoco = mujoco
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self.start_gap = start_gap
        jl = self.model.joint("plate_left")
        jr = self.model.joint("plate_right")
        self.dof_left = int(jl.dofadr[0])
        self.dof_right = int(jr.dofadr[0])
        self.qpos_left = int(jl.qposadr[0])
        self.qpos_right = int(jr.qposadr[0])
        self.act_left = self.model.actuator("plate_left").id
        self.act_right = self.model.actuator("plate_right").id
        self.timestep = FLEX_TIMESTEP

    def step(self, motor_gap: float) -> tuple[float, float]:
        """Drive the plates to ``motor_gap`` for one step; return (force N, plate gap m)."""
        d = self.data
        x = 0.5 * (self.start_gap - motor_gap)
        d.ctrl[self.act_left] = x
        d.ctrl[self.act_right] = -x
        self.mujoco.mj_step(self.model, d)
        force = 0.5 * (d.qfrc_constraint[self.dof_right] - d.qfrc_constraint[self.dof_left])
        gap = self.start_gap - d.qpos[self.qpos_left] + d.qpos[self.qpos_right]
        return float(max(force, 0.0)), float(gap)


def _stepped_trajectory(
    p: _Params, scene: _FlexScene | _LumpedScene, speed: float, threshold: float, start_gap: float
) -> tuple[
    FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, float, float, float
]:
    """The squeeze controller of :func:`_lumped_trajectory`, stepped in a MuJoCo scene."""
    g = p.gripper
    dt = scene.timestep
    rows: list[tuple[float, float, float, float, float]] = []
    now = 0.0
    motor = start_gap
    force = 0.0

    def advance(cmd: float, moving: bool) -> float:
        nonlocal now, force
        force, gap = scene.step(cmd)
        now += dt
        rows.append((now, cmd, gap, force, 1.0 if moving else 0.0))
        return force

    def close_until(level: float) -> float:
        nonlocal motor
        crossing = math.nan
        stop_at = math.inf
        while motor > 0.0 and now < stop_at:
            motor = max(motor - speed * dt, 0.0)
            f = advance(motor, True)
            if math.isnan(crossing) and f >= level:
                crossing = now
                stop_at = now + g.stop_latency
            if f >= min((1.0 + STALL_OVERSHOOT) * level, g.force_range[1]):
                break
        return crossing

    def hold(duration: float) -> None:
        for _ in range(max(1, round(duration / dt))):
            advance(motor, False)

    crossing = math.nan
    levels = _rg6_thresholds(g, threshold) if g.control == "force_steps" else [threshold]
    for level in levels:
        crossing = close_until(level)
        hold(RG6_STEP_HOLD if level < threshold else HOLD_TIME)
    release = now
    free_at = math.inf
    while motor < start_gap and now < free_at:
        motor = min(motor + speed * dt, start_gap)
        f = advance(motor, True)
        if f <= 0.0 and math.isinf(free_at):
            free_at = now + AFTER_RELEASE
    arr = np.asarray(rows, dtype=np.float64)
    t, mot, gap, frc, mov = arr.T
    strain = np.maximum(p.width - gap, 0.0) / p.width
    touching = np.flatnonzero(frc > 0.0)
    contact = float(t[touching[0]]) if len(touching) else math.nan
    return t, mot, gap, frc, strain, mov, contact, crossing, release


def _flex_force_at_strain(p: _Params, speed: float, strain: float) -> float:
    """Close the flex scene's plates from contact at ``speed`` to ``strain``; force there, N."""
    scene = _FlexScene(p, p.width)
    motor = p.width
    force = 0.0
    while True:
        motor = max(motor - speed * FLEX_TIMESTEP, 0.0)
        force, gap = scene.step(motor)
        if (p.width - gap) / p.width >= strain or motor <= 0.0:
            return force


# ---------------------------------------------------------- the lumped model stepped in MuJoCo

#: Physics step of the MuJoCo-stepped lumped model, s (the crushed foam's stiffness,
#: SOLID_MODULUS · A / w ≈ 80 kN/m on a 50 g fingertip, needs ω·dt < 1).
LUMPED_MJ_TIMESTEP = 5e-4
#: Servo gain of a rigid gripper's fingertip, N/m, and the fingertip mass, kg: stiff enough
#: to push the crushed foam to the 2F-85's 235 N within ≈ 1 mm (the lumped model takes the
#: rigid fingers as kinematic), with ω = sqrt(kp / m) = 1000 rad/s, ω·dt = 0.5.
LUMPED_MJ_RIGID_KP = 2e5
LUMPED_MJ_PLATE_MASS = 0.2


class _LumpedScene:
    """The lumped object law between two actuated fingertip joints in MuJoCo.

    ``model="lumped-mujoco"``: a cross-check of the exact segment-wise integration of
    ``model="lumped"`` (it steps the same force law, with the fingertips' own dynamics and, for
    the SoftHand, the transmission compliance as the actuator gain), ≈ 100× slower.
    """

    def __init__(self, p: _Params, start_gap: float) -> None:
        import mujoco

        g = p.gripper
        # each fingertip's servo carries half of the gap's compliance: kp = 2 k_series
        kp = 2.0 * g.series_stiffness if math.isfinite(g.series_stiffness) else LUMPED_MJ_RIGID_KP
        template = ASSETS.joinpath("squeeze_lumped.xml")
        xml = template.read_text().format(
            timestep=LUMPED_MJ_TIMESTEP,
            left_x=-(start_gap / 2 + 0.005),
            right_x=start_gap / 2 + 0.005,
            plate_mass=LUMPED_MJ_PLATE_MASS,
            kp=kp,
            kv=2.0 * math.sqrt(kp * LUMPED_MJ_PLATE_MASS),
        )
        self.mujoco = mujoco
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        self.p = p
        self.start_gap = start_gap
        self.timestep = LUMPED_MJ_TIMESTEP
        m = self.model
        self.dof = (int(m.joint("plate_left").dofadr[0]), int(m.joint("plate_right").dofadr[0]))
        self.qpos = (int(m.joint("plate_left").qposadr[0]), int(m.joint("plate_right").qposadr[0]))
        self.act = (m.actuator("plate_left").id, m.actuator("plate_right").id)
        self.decay = math.exp(-LUMPED_MJ_TIMESTEP / p.obj.relax_time)
        self.eta = KV_DAMPING_S * p.obj.cv40_kpa * 1e3 * p.stiffness_scale
        self.q = 0.0
        self.sigma_prev = 0.0

    def _force(self) -> tuple[float, float]:
        """Object force (N) at the current state, and the fingertip gap (m)."""
        d, p = self.data, self.p
        gap = self.start_gap - d.qpos[self.qpos[0]] + d.qpos[self.qpos[1]]
        strain = max(p.width - gap, 0.0) / p.width
        sigma_e = float(elastic_stress(p.obj, strain, p.stiffness_scale))
        self.q = self.decay * self.q + (sigma_e - self.sigma_prev)
        self.sigma_prev = sigma_e
        if strain <= 0.0:
            return 0.0, float(gap)
        rate = (d.qvel[self.dof[0]] - d.qvel[self.dof[1]]) / p.width  # closing strain rate
        sigma = max(sigma_e + p.obj.relax_fraction * self.q + self.eta * rate, 0.0)
        area = float(contact_area(p.gripper, p.obj, strain)) * p.area_scale
        return sigma * area, float(gap)

    def step(self, motor_gap: float) -> tuple[float, float]:
        """Drive the fingertips to ``motor_gap`` for one step; return (force N, gap m)."""
        d = self.data
        force, _ = self._force()
        d.qfrc_applied[self.dof[0]] = -force  # the object pushes the fingertips apart
        d.qfrc_applied[self.dof[1]] = force
        x = 0.5 * (self.start_gap - motor_gap)
        d.ctrl[self.act[0]] = x
        d.ctrl[self.act[1]] = -x
        self.mujoco.mj_step(self.model, d)
        gap = self.start_gap - d.qpos[self.qpos[0]] + d.qpos[self.qpos[1]]
        return force, float(gap)
