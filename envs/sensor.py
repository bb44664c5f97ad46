"""A wrist force/torque sensor like a real one, and the estimates its compensation needs.

Issue 9 items 4-5: the simulator's exact contact wrench is what a perfect sensor would read.
A real one (the reference here is the ATI Mini45 with the SI-580-20 calibration, the class of
sensor the LAAS set-up used) has

- an **anti-aliasing bandwidth**: the gauges are read through a low-pass filter, so a 1 ms
  contact-chatter spike cannot appear at full height in the 1 kHz output;
- **noise and bias** of about one count of its resolution;
- a **rated range** per axis beyond which the output saturates (flagged, per control period).

Its inertial compensation (LAAS eq. 3-4, :mod:`handover_gym.envs.wrench`) needs the payload's
mass and centre of mass, and the sensor frame's accelerations. A real robot has neither
exactly: :func:`estimate_payload` fits them to static wrench samples (least squares over one or
more poses), and :class:`MotionEstimator` derives accelerations causally from measured poses
(finite differences plus low-pass filters, state carried across control periods).

Everything is vectorised over the samples of one control period (array ``(n, 6)`` or
``(n, 3)``): no Python loop per sample. Streaming period by period equals processing the whole
record at once (tested to 1e-9).

Datasheet (ATI Industrial Automation, Mini45 product page, ``ati-ia.com/products/ft/
ft_models.aspx?id=Mini45``, table "Metric Calibrations (SI)", SI-580-20; read through two
public copies of the page's figures, see ``docs/calibration.md``): rated range Fx, Fy 580 N,
Fz 1160 N, Tx, Ty, Tz 20 N·m; resolution (16-bit DAQ / Net F/T systems) 1/4 N for the forces,
1/188 N·m for Tx, Ty and 1/376 N·m for Tz.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from handover_gym.envs.spaces import GRAVITY
from handover_gym.envs.wrench import Payload, einsum

FloatArray = NDArray[np.float64]


#: Rated range per axis of the ATI Mini45 SI-580-20 (Fx, Fy, Fz in N; Tx, Ty, Tz in N·m).
#: Source: ATI Mini45 page, "Metric Calibrations (SI)", SI-580-20.
MINI45_RATED_RANGE = (580.0, 580.0, 1160.0, 20.0, 20.0, 20.0)

#: Resolution per axis of the Mini45 SI-580-20 with a 16-bit DAQ / Net F/T system
#: (N and N·m). Source: ATI Mini45 page, "Metric Calibrations (SI)" (ATI quotes it "after
#: dropping four counts of noise").
MINI45_RESOLUTION = (0.25, 0.25, 0.25, 1.0 / 188.0, 1.0 / 188.0, 1.0 / 376.0)

#: Single-axis overload of the Mini45 (N, N·m): Fxy 5100, Fz 10000, Txy 110, Tz 140.
#: Recalled from the same ATI page; NOT found in the sources searched this session (verify).
#: Only informative: loads beyond it would damage the transducer.
MINI45_OVERLOAD = (5100.0, 5100.0, 10000.0, 110.0, 110.0, 140.0)


@dataclass(frozen=True)
class SensorSpec:
    """A six-axis force/torque sensor's datasheet figures and its output filter.

    Attributes
    ----------
    model : str
        The real sensor copied.
    rated_range : tuple of 6 floats
        Saturation level per axis (Fx, Fy, Fz N; Tx, Ty, Tz N·m); the output is clipped to
        ``±rated_range``.
    noise_std : tuple of 6 floats
        Standard deviation of the white output noise per axis (N, N·m). Default: one count
        of the resolution (ATI gives no sigma; its resolution is "after dropping four counts
        of noise", so one count is on the quiet side).
    bias : tuple of 6 floats
        Constant offset per axis (N, N·m), e.g. a drift since the last tare.
    resolution : tuple of 6 floats
        Output quantisation step per axis (N, N·m); 0 disables quantisation.
    cutoff_hz : float
        -3 dB frequency of the anti-aliasing low-pass (Butterworth), Hz. A 1 kHz output needs
        it below the 500 Hz Nyquist limit; 150 Hz is our choice in the range ATI's Net F/T
        low-pass settings span (an assumption, not a datasheet figure).
    filter_order : int
        Order of the Butterworth low-pass.
    sample_rate_hz : float
        Output rate, Hz (one sample per 1 ms physics step).
    overload : tuple of 6 floats
        Single-axis overload per axis (informative; see :data:`MINI45_OVERLOAD`).
    """

    model: str = "ATI Mini45 SI-580-20"
    rated_range: tuple[float, ...] = MINI45_RATED_RANGE
    noise_std: tuple[float, ...] = MINI45_RESOLUTION
    bias: tuple[float, ...] = (0.0,) * 6
    resolution: tuple[float, ...] = MINI45_RESOLUTION
    cutoff_hz: float = 150.0
    filter_order: int = 2
    sample_rate_hz: float = 1000.0
    overload: tuple[float, ...] = MINI45_OVERLOAD

    def __post_init__(self) -> None:
        for name in ("rated_range", "noise_std", "bias", "resolution", "overload"):
            value = getattr(self, name)
            if len(value) != 6:
                raise ValueError(f"SensorSpec.{name} needs 6 values, got {len(value)}")
        if min(self.rated_range) <= 0:
            raise ValueError(f"SensorSpec.rated_range must be positive, got {self.rated_range}")
        if min(self.noise_std) < 0 or min(self.resolution) < 0:
            raise ValueError("SensorSpec.noise_std and resolution must be >= 0")
        if not 0 < self.cutoff_hz < self.sample_rate_hz / 2:
            raise ValueError(
                f"SensorSpec.cutoff_hz must be in (0, {self.sample_rate_hz / 2}) Hz, "
                f"got {self.cutoff_hz}"
            )
        if self.filter_order < 1:
            raise ValueError(f"SensorSpec.filter_order must be >= 1, got {self.filter_order}")

    def sos(self) -> FloatArray:
        """Second-order sections of the anti-aliasing filter (Butterworth low-pass)."""
        return np.asarray(
            signal.butter(
                self.filter_order, self.cutoff_hz, btype="low", fs=self.sample_rate_hz, output="sos"
            ),
            dtype=np.float64,
        )


#: The reference sensor: ATI Mini45 SI-580-20 read at 1 kHz.
MINI45 = SensorSpec()


def impulse_peak(sos: FloatArray, n: int = 64) -> float:
    """Largest output of the filter ``sos`` for a unit one-sample impulse (from rest).

    A one-sample spike of height ``h`` comes out of the filter at most ``h * impulse_peak``
    high: the factor by which the sensor's bandwidth attenuates 1 ms chatter.

    >>> round(impulse_peak(MINI45.sos()), 3)
    0.365
    """
    x = np.zeros(n)
    x[0] = 1.0
    return float(np.max(np.abs(signal.sosfilt(sos, x))))


class BlockLowpass:
    """A linear filter (given as second-order sections) applied block by block as matrix
    products, with its state carried across calls.

    ``scipy.signal.sosfilt`` costs tens of microseconds of call overhead per period; here the
    filter's state-space form is unrolled once per block length into matrices, so one control
    period of ``n`` samples and ``k`` channels costs two small matrix products. Long inputs are
    cut into blocks of at most :attr:`max_block` samples. The result equals ``sosfilt`` with
    the same initial state (tested to 1e-9).

    Parameters
    ----------
    sos : (sections, 6) array
        The filter.
    max_block : int
        Longest block unrolled into matrices (memory grows with its square).
    """

    def __init__(self, sos: FloatArray, max_block: int = 64) -> None:
        b, a = signal.sos2tf(sos)
        a_m, b_m, c_m, d_m = signal.tf2ss(b, a)
        self.a, self.b = np.asarray(a_m), np.asarray(b_m)[:, 0]
        self.c, self.d = np.asarray(c_m)[0], float(np.asarray(d_m)[0, 0])
        self.order = self.a.shape[0]
        self.max_block = int(max_block)
        # steady state for a unit constant input: x = A x + B  ->  x = (I - A)^-1 B
        self.steady = np.linalg.solve(np.eye(self.order) - self.a, self.b)
        self._mats: dict[int, tuple[FloatArray, FloatArray, FloatArray, FloatArray]] = {}
        self.state: FloatArray | None = None  # (order, channels)

    def reset(self) -> None:
        """Forget the state: the next call starts in steady state again."""
        self.state = None

    def _matrices(self, n: int) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        mats = self._mats.get(n)
        if mats is None:
            s = self.order
            powers = [np.eye(s)]
            for _ in range(n):
                powers.append(self.a @ powers[-1])
            obs = np.array([self.c @ powers[k] for k in range(n)])  # (n, s): C A^k
            resp = np.array([self.c @ powers[k] @ self.b for k in range(n)])  # C A^k B
            toeplitz = np.zeros((n, n))
            for k in range(n):
                toeplitz[k, k] = self.d
                toeplitz[k, :k] = resp[:k][::-1]
            ctrl = np.array([powers[n - 1 - j] @ self.b for j in range(n)]).T  # (s, n)
            mats = (obs, toeplitz, powers[n], ctrl)
            self._mats[n] = mats
        return mats

    def __call__(self, x: FloatArray, start: FloatArray | None = None) -> FloatArray:
        """Filter ``x`` (n, k). On the first call after a reset the filter starts in steady
        state at ``start`` (k,) (default: the first sample)."""
        x = np.asarray(x, dtype=np.float64)
        if self.state is None:
            x0 = x[0] if start is None else np.asarray(start, dtype=np.float64)
            self.state = self.steady[:, None] * x0[None, :]
        n = x.shape[0]
        if 0 < n <= self.max_block:  # one block (a control period): no loop, no copy
            mats = self._mats.get(n)
            obs, toeplitz, phi, ctrl = mats if mats is not None else self._matrices(n)
            state = self.state
            out = obs @ state
            out += toeplitz @ x  # the sums of the block loop, added in place
            new = phi @ state
            new += ctrl @ x
            self.state = new
            return out
        out = np.empty_like(x)
        for i in range(0, n, self.max_block):
            u = x[i : i + self.max_block]
            obs, toeplitz, phi, ctrl = self._matrices(u.shape[0])
            out[i : i + u.shape[0]] = obs @ self.state + toeplitz @ u
            self.state = phi @ self.state + ctrl @ u
        return out


class SensorReading(NamedTuple):
    """One control period of measured samples.

    samples : (n, 6) measured wrench (N, N·m); overload : True if any sample of the period hit
    the rated range on any axis; clipped : (6,) number of clipped samples per axis.
    """

    samples: FloatArray
    overload: bool
    clipped: NDArray[np.int64]


@dataclass
class ForceTorqueSensor:
    """Stateful sensor: true wrench samples in, measured samples out, one period per call.

    The chain, per axis: anti-aliasing low-pass (state carried across calls) -> + bias + white
    noise -> quantisation to the resolution -> saturation at the rated range. The filter
    starts in steady state at the first sample it sees (a sensor powered long before).

    Parameters
    ----------
    spec : SensorSpec
        Datasheet figures.
    rng : numpy.random.Generator
        Source of the noise (the env passes its own ``np_random``).

    Examples
    --------
    >>> sensor = ForceTorqueSensor(MINI45, np.random.default_rng(0))
    >>> reading = sensor.process(np.full((20, 6), 1.0))
    >>> reading.samples.shape, reading.overload
    ((20, 6), False)
    """

    spec: SensorSpec = MINI45
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))

    def __post_init__(self) -> None:
        self._lowpass = BlockLowpass(self.spec.sos())
        self._range = np.asarray(self.spec.rated_range)
        self._noise = np.asarray(self.spec.noise_std)
        self._bias = np.asarray(self.spec.bias)
        self._res = np.asarray(self.spec.resolution)
        self._low = -self._range
        self._quant = self._res > 0
        self._quant_all = bool(self._quant.all())
        # y + 0 * z == y + 0 for every y: without white noise nothing is drawn
        self._noisy = bool(np.any(self._noise != 0.0))

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Forget the filter state (the next sample starts it again); optionally a new rng."""
        self._lowpass.reset()
        if rng is not None:
            self.rng = rng

    def filter(self, wrench: FloatArray) -> FloatArray:
        """Only the anti-aliasing filter, with its state carried (no noise, no clipping)."""
        x = np.asarray(wrench, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != 6:
            raise ValueError(f"wrench must have shape (n, 6), got {x.shape}")
        if x.shape[0] == 0:
            return x.copy()
        return self._lowpass(x)

    def process(self, wrench: FloatArray) -> SensorReading:
        """Measure one control period of true wrench samples ``(n, 6)`` (N, N·m)."""
        y, over = self.measure(wrench)
        return SensorReading(y, bool(over.any()), over.sum(axis=0))

    def measure(self, wrench: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        """The measured samples ``(n, 6)`` and where they hit the rated range (``(n, 6)``
        booleans): :meth:`process` without the per-axis counts. A sensor without white noise
        (``noise_std`` all zero) draws no numbers from its generator."""
        y, over, _ = self._measure(wrench)
        return y, over

    def read(self, wrench: FloatArray) -> tuple[FloatArray, bool]:
        """The measured samples ``(n, 6)`` and whether any hit the rated range: :meth:`measure`
        with the overload flag of :meth:`process`."""
        y, _, overload = self._measure(wrench)
        return y, overload

    def _measure(self, wrench: FloatArray) -> tuple[FloatArray, NDArray[np.bool_], bool]:
        y = self.filter(wrench)
        y += self._bias  # y is the filter's fresh output
        if self._noisy:
            y += self.rng.standard_normal(y.shape) * self._noise
        if self._quant_all:
            res = self._res
            q = np.divide(y, res)
            np.multiply(np.rint(q, out=q), res, out=y)  # np.round(x) is np.rint(x)
        elif self._quant.any():
            quant = self._quant
            y[:, quant] = np.round(y[:, quant] / self._res[quant]) * self._res[quant]
        over = np.abs(y) > self._range
        overload = bool(np.logical_or.reduce(over, axis=None))  # over.any(), unwrapped
        if overload:  # saturation (within the range both bounds leave every sample as it is)
            np.minimum(np.maximum(y, self._low, out=y), self._range, out=y)
        return y, over, overload


# --------------------------------------------------------------------------------------------
# Motion of the sensor frame from measured poses
# --------------------------------------------------------------------------------------------

#: Encoder-level position noise of the sensor origin, m (order of a 20-bit absolute joint
#: encoder, 2π / 2^20 ≈ 6e-6 rad, times a 1 m lever, rounded up: an assumption).
POSITION_NOISE_M = 1e-5

#: Encoder-level orientation noise of the sensor frame, rad (same reasoning).
ANGLE_NOISE_RAD = 1e-5


class MotionEstimate(NamedTuple):
    """Sensor-frame motion for :func:`handover_gym.envs.wrench.inertial_wrench`.

    acc : (n, 3) accelerometer-equivalent reading (linear acceleration minus gravity, sensor
    frame, m/s²; at rest it reads +9.81 m/s² upwards); gyro : (n, 3) angular velocity, sensor
    frame, rad/s; angacc : (n, 3) angular acceleration, sensor frame, rad/s².
    """

    acc: FloatArray
    gyro: FloatArray
    angacc: FloatArray


# flat (row-major) indices of R[2,1], R[0,2], R[1,0]; of R[1,2], R[2,0], R[0,1]; of the diagonal
_UPPER = np.array([7, 2, 3])
_LOWER = np.array([5, 6, 1])
_DIAG = np.array([0, 4, 8])


def _so3_log_small(rel: FloatArray, out: FloatArray | None = None) -> FloatArray:
    """Rotation vectors (n, 3) of the rotation matrices ``rel`` (n, 3, 3) (angles < π), into
    ``out`` if given.

    >>> c, s = np.cos(0.3), np.sin(0.3)
    >>> _so3_log_small(np.array([[[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]])).round(12)
    array([[0. , 0. , 0.3]])
    """
    flat = rel.reshape(rel.shape[0], 9)
    w = flat.take(_UPPER, 1)
    w -= flat.take(_LOWER, 1)
    w *= 0.5  # sin(angle) * axis
    s = np.sqrt(einsum("ij,ij->i", w, w))
    c = np.add.reduce(flat.take(_DIAG, 1), axis=1)  # the trace, as .sum(axis=1) adds it
    c -= 1.0
    c *= 0.5
    scale = np.arctan2(s, c)
    scale /= np.maximum(s, 1e-300)
    return np.multiply(w, np.where(s > 1e-12, scale, 1.0)[:, None], out=out)


def _dc_group_delay(sos: FloatArray, fs: float) -> float:
    """Group delay (s) of ``sos`` at low frequency."""
    b, a = signal.sos2tf(sos)
    _, gd = signal.group_delay((b, a), w=[1e-3], fs=fs)
    return float(gd[0]) / fs


@dataclass
class MotionEstimator:
    """Causal estimate of the sensor frame's accelerations from measured poses.

    Per control period it takes the sensor origin's world positions ``(n, 3)`` and the sensor
    frame's world orientations ``(n, 3, 3)`` (sensor-to-world), sampled at ``sample_rate_hz``,
    as a robot controller would compute them from its joint encoders by forward kinematics.
    It adds encoder-level noise (``position_noise_m``, ``angle_noise_rad``; 0 if the caller
    passes already-noisy poses), then:

    - linear: low-pass the position (Butterworth, ``cutoff_hz``), two backward differences,
      low-pass the acceleration again, subtract gravity and rotate into the sensor frame;
    - angular: body angular velocity from the log map of consecutive orientations, low-pass,
      one backward difference for the angular acceleration, low-pass again.

    State (filters, previous samples) is carried across calls, so streaming equals one call on
    the whole record. :attr:`delay_s` is the estimate's low-frequency lag.

    Parameters
    ----------
    sample_rate_hz : float
        Pose sample rate, Hz.
    cutoff_hz : float
        -3 dB frequency of each low-pass, Hz (our choice: arm motions are below a few Hz,
        vibration above it is what the low-pass removes).
    order : int
        Butterworth order of each low-pass.
    position_noise_m, angle_noise_rad : float
        Standard deviation of the noise added to each pose sample.
    rng : numpy.random.Generator
        Source of that noise.
    """

    sample_rate_hz: float = 1000.0
    cutoff_hz: float = 30.0
    order: int = 2
    position_noise_m: float = POSITION_NOISE_M
    angle_noise_rad: float = ANGLE_NOISE_RAD
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))

    def __post_init__(self) -> None:
        if not 0 < self.cutoff_hz < self.sample_rate_hz / 2:
            raise ValueError(f"MotionEstimator.cutoff_hz out of range: {self.cutoff_hz}")
        self._sos = np.asarray(
            signal.butter(
                self.order, self.cutoff_hz, btype="low", fs=self.sample_rate_hz, output="sos"
            )
        )
        self.reset()

    def reset(self, rng: np.random.Generator | None = None) -> None:
        """Forget all state (the next pose is taken as a pose at rest)."""
        if rng is not None:
            self.rng = rng
        # stage 1 filters [position, raw angular velocity], stage 2 [acceleration, raw angular
        # acceleration]: the same low-pass on six channels at a time (built once: a reset
        # forgets their state, their block matrices depend on the filter only)
        if getattr(self, "_stage1", None) is None:
            self._stage1 = BlockLowpass(self._sos)
            self._stage2 = BlockLowpass(self._sos)
        else:
            self._stage1.reset()
            self._stage2.reset()
        self._prev_pos: FloatArray | None = None  # last two filtered positions (2, 3)
        self._prev_rot: FloatArray | None = None  # last orientation (3, 3)
        self._prev_gyro: FloatArray | None = None  # last filtered angular velocity (3,)
        self._noise_z = np.empty((0, 6))  # encoder noise drawn, not used yet (standard)
        self._noise_rows = np.empty((0, 6))  # the same, scaled as it enters the stage 1
        self._noise_v: FloatArray | None = None  # orientation noise: last used, then drawn
        self._noise_key: tuple[object, ...] | None = None  # what it was drawn with
        self._work: dict[int, _MotionBuffers] = {}

    @property
    def delay_s(self) -> float:
        """Low-frequency lag of the acceleration estimate, s (two filters + two differences)."""
        dt = 1.0 / self.sample_rate_hz
        return 2.0 * _dc_group_delay(self._sos, self.sample_rate_hz) + dt

    @property
    def gyro_delay_s(self) -> float:
        """Low-frequency lag of the angular velocity estimate, s (one filter + half a sample)."""
        return _dc_group_delay(self._sos, self.sample_rate_hz) + 0.5 / self.sample_rate_hz

    def process(self, positions: FloatArray, rotations: FloatArray) -> MotionEstimate:
        """Estimate the motion over one control period of poses (``(n, 3)``, ``(n, 3, 3)``)."""
        rows, gyro = self._estimate(positions, rotations)
        return MotionEstimate(rows[:, 0:3], gyro, rows[:, 3:6])

    def features(self, positions: FloatArray, rotations: FloatArray) -> FloatArray:
        """:meth:`process`'s estimate as the rows ``[acc, alpha, vec(omega omega^T)]`` (n, 15)
        of :func:`~handover_gym.envs.wrench.motion_features`, in one pass (the same numbers)."""
        rows, gyro = self._estimate(positions, rotations)
        n = rows.shape[0]
        np.multiply(gyro[:, :, None], gyro[:, None, :], out=rows[:, 6:].reshape(n, 3, 3))
        return rows

    def _estimate(
        self, positions: FloatArray, rotations: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """The period's estimate: fresh rows (n, 15) holding the accelerometer reading (0:3)
        and the angular acceleration (3:6), the rest left for the caller; the angular
        velocity (n, 3)."""
        pos = np.asarray(positions, dtype=np.float64)
        rot = np.asarray(rotations, dtype=np.float64)
        n = pos.shape[0]
        if pos.shape != (n, 3) or rot.shape != (n, 3, 3):
            raise ValueError(
                f"need positions (n, 3) and rotations (n, 3, 3), got {pos.shape}, {rot.shape}"
            )
        dt = 1.0 / self.sample_rate_hz
        buf = self._buffers(n)
        # raw body rate from consecutive orientations: rots[k] = R_{k-1} (rots[0] the last
        # orientation of the previous period)
        rots = buf.rots
        rots[0] = rot[0] if self._prev_rot is None else self._prev_rot
        rots[1:] = rot
        rel = np.matmul(rots[:-1].transpose(0, 2, 1), rots[1:])  # R_{k-1}^T R_k
        self._prev_rot = rots[n]  # a view: read into rots[0] before rots is written again
        raw1 = buf.raw1
        raw1[:, :3] = pos
        rates = _so3_log_small(rel, out=raw1[:, 3:])
        rates /= dt  # np.divide of the rotation vectors, in place
        if self.position_noise_m > 0 or self.angle_noise_rad > 0:
            raw1 += self._encoder_noise(n, dt)

        # stage 1: filtered position and angular velocity (position starts at rest where it is)
        first = np.concatenate([raw1[0, :3], np.zeros(3)]) if self._prev_pos is None else None
        f1 = self._stage1(raw1, first)
        p, gyro = f1[:, :3], f1[:, 3:]

        # second backward difference of the position, first of the angular velocity; the
        # last samples kept as views (read into the buffers' heads before the rest is written)
        ext = buf.positions  # ext[k] = p_{k-2}
        ext[:2] = p[0] if self._prev_pos is None else self._prev_pos
        ext[2:] = p
        self._prev_pos = ext[n:]
        g_ext = buf.gyros  # g_ext[k] = gyro_{k-1}
        g_ext[0] = 0.0 if self._prev_gyro is None else self._prev_gyro
        g_ext[1:] = gyro
        self._prev_gyro = g_ext[n]
        raw2 = buf.raw2
        np.divide(ext[2:] - 2.0 * ext[1:-1] + ext[:-2], dt**2, out=raw2[:, :3])
        np.divide(g_ext[1:] - g_ext[:-1], dt, out=raw2[:, 3:])

        # stage 2: filtered accelerations (from rest)
        f2 = self._stage2(raw2, _ZEROS6)
        f2[:, 2] += GRAVITY  # accelerometer reading: a - g, with g = (0, 0, -9.81)
        rows = np.empty((n, 15))
        np.matmul(f2[:, None, :3], rot, out=rows[:, None, 0:3])  # R^T (a - g), row form
        rows[:, 3:6] = f2[:, 3:]
        return rows, gyro

    def _encoder_noise(self, n: int, dt: float) -> FloatArray:
        """The next ``n`` rows of encoder-level noise as they enter the stage-1 input
        ``(n, 6)``: position noise (m), then the body-rate noise of the orientation noise.

        One standard normal row of 6 per sample, drawn in blocks: the same numbers as one
        draw per period, or one draw for the whole record. Orientation noise v_k (rad) enters
        the body rate as (v_k - v_{k-1}) / dt: first order in the noise, which is 1e-5 rad;
        the first sample after a reset has no previous one (difference 0).
        """
        key = (self.rng, self.position_noise_m, self.angle_noise_rad, dt)
        z, v = self._noise_z, self._noise_v  # raw rows not used yet; v[0]: the last used v
        rows = self._noise_rows
        old = self._noise_key
        if old is not None and not _same_key(old, key):
            if old[0] is not key[0]:
                z = z[:0]  # another generator: its numbers from here on
            rows, v = self._scaled_noise(z, None if v is None else v[0], dt)
        if z.shape[0] < n:
            fresh = self.rng.standard_normal((max(n - z.shape[0], _NOISE_BLOCK), 6))
            more, more_v = self._scaled_noise(fresh, None if v is None else v[-1], dt)
            if v is not None and z.shape[0]:
                rows, z = np.concatenate([rows, more]), np.concatenate([z, fresh])
                v = np.concatenate([v, more_v[1:]])
            else:
                rows, z, v = more, fresh, more_v
        self._noise_key = key
        assert v is not None
        self._noise_z, self._noise_rows, self._noise_v = z[n:], rows[n:], v[n:]
        return rows[:n]

    def _scaled_noise(
        self, z: FloatArray, v_prev: FloatArray | None, dt: float
    ) -> tuple[FloatArray, FloatArray]:
        """Stage-1 noise rows of raw normal rows ``z`` (k, 6) after the orientation noise
        ``v_prev`` (3,) of the sample before (None: none, the first after a reset), and the
        orientation noise ``[v_prev, v_1, ..., v_k]`` (k + 1, 3)."""
        v = np.empty((z.shape[0] + 1, 3))  # v[k] = v_{k-1}
        np.multiply(z[:, 3:], self.angle_noise_rad, out=v[1:])
        if v_prev is not None:
            v[0] = v_prev
        elif z.shape[0]:
            v[0] = v[1]
        rows = np.empty(z.shape)
        np.multiply(z[:, :3], self.position_noise_m, out=rows[:, :3])
        np.divide(v[1:] - v[:-1], dt, out=rows[:, 3:])
        return rows, v

    def _buffers(self, n: int) -> _MotionBuffers:
        """Work arrays for periods of ``n`` samples (their contents never outlive a call,
        except the views named ``_prev_*``, which are read before being overwritten)."""
        buf = self._work.get(n)
        if buf is None:
            buf = _MotionBuffers(
                rots=np.empty((n + 1, 3, 3)),
                raw1=np.empty((n, 6)),
                positions=np.empty((n + 2, 3)),
                gyros=np.empty((n + 1, 3)),
                raw2=np.empty((n, 6)),
            )
            self._work[n] = buf
        return buf


#: Samples of encoder noise drawn at a time (the numbers do not depend on it).
_NOISE_BLOCK = 500


def _same_key(a: tuple[object, ...], b: tuple[object, ...]) -> bool:
    """The same generator object and the same noise scales and sample time."""
    return a[0] is b[0] and a[1:] == b[1:]


class _MotionBuffers(NamedTuple):
    """Preallocated work arrays of :meth:`MotionEstimator.process` for one period length."""

    rots: FloatArray  # (n + 1, 3, 3) previous orientation, then the period's
    raw1: FloatArray  # (n, 6) stage-1 input
    positions: FloatArray  # (n + 2, 3) two previous filtered positions, then the period's
    gyros: FloatArray  # (n + 1, 3) previous filtered angular velocity, then the period's
    raw2: FloatArray  # (n, 6) stage-2 input


_ZEROS6 = np.zeros(6)


# --------------------------------------------------------------------------------------------
# Payload from static wrench samples
# --------------------------------------------------------------------------------------------


class PayloadEstimate(NamedTuple):
    """Mass properties fitted to static wrench samples, sensor frame.

    mass : kg; com : (3,) m from the sensor origin; bias : (6,) fitted sensor offset (zeros
    if not fitted); residual_rms : (6,) root-mean-square residual per axis of the fit (N, N·m);
    com_rank : rank of the centre-of-mass part of the fit (3 = fully observed; 2 with a single
    pose: the component along gravity is unobservable and set to 0 in the minimum-norm sense).
    """

    mass: float
    com: FloatArray
    bias: FloatArray
    residual_rms: FloatArray
    com_rank: int

    def as_payload(self, inertia: FloatArray | None = None) -> Payload:
        """A :class:`~handover_gym.envs.wrench.Payload` for the compensation.

        Static samples carry no information on the inertia tensor; pass a nominal one (kg·m²,
        about the centre of mass) or get zeros (the rotational terms are then left out).
        """
        tensor = np.zeros((3, 3)) if inertia is None else np.asarray(inertia, dtype=np.float64)
        return Payload(self.mass, self.com.copy(), tensor)


def _skew_col(a: FloatArray) -> FloatArray:
    """Standard cross-product matrices (k, 3, 3): ``_skew_col(a)[i] @ v == cross(a[i], v)``."""
    k = a.shape[0]
    s = np.zeros((k, 3, 3))
    s[:, 0, 1], s[:, 0, 2], s[:, 1, 2] = -a[:, 2], a[:, 1], -a[:, 0]
    s[:, 1, 0], s[:, 2, 0], s[:, 2, 1] = a[:, 2], -a[:, 1], a[:, 0]
    return s


def estimate_payload(
    wrenches: list[FloatArray] | FloatArray,
    accs: list[FloatArray] | FloatArray,
    *,
    fit_bias: bool = False,
) -> PayloadEstimate:
    """Least-squares mass and centre of mass from static wrench samples.

    At rest the sensor reads the payload's weight: ``f = m a`` and ``tau = c x (m a)``, with
    ``a`` the accelerometer-equivalent reading (sensor frame, +9.81 m/s² upwards at rest).
    Unknowns ``m`` and ``h = m c`` enter linearly; with ``fit_bias`` a constant sensor offset
    (6 values) is fitted too, which needs poses with at least three different gravity
    directions.

    Parameters
    ----------
    wrenches
        One ``(k_i, 6)`` array of measured samples per static pose (or a single ``(k, 6)``
        array), N and N·m.
    accs
        Per pose, the ``(3,)`` gravity reading in the sensor frame, or ``(k_i, 3)`` per sample.
    fit_bias
        Also fit a constant offset per axis.

    Returns
    -------
    PayloadEstimate

    Examples
    --------
    >>> a = np.array([0.0, 0.0, GRAVITY])
    >>> w = np.array([[0.0, 0.0, 1.2 * GRAVITY, 0.0, -0.1 * 1.2 * GRAVITY, 0.0]])
    >>> est = estimate_payload([w], [a])
    >>> round(est.mass, 6), est.com.round(6).tolist(), est.com_rank
    (1.2, [0.1, 0.0, 0.0], 2)
    """
    if isinstance(wrenches, np.ndarray) and wrenches.ndim == 2:
        wrenches = [wrenches]
        accs = [np.asarray(accs)]
    if len(wrenches) != len(accs) or not wrenches:
        raise ValueError(f"need one acc per pose: {len(wrenches)} poses, {len(accs)} accs")
    w_rows, a_rows = [], []
    for w, a in zip(wrenches, accs, strict=True):
        w = np.asarray(w, dtype=np.float64)
        if w.ndim != 2 or w.shape[1] != 6:
            raise ValueError(f"each pose's wrenches must be (k, 6), got {w.shape}")
        a = np.broadcast_to(np.asarray(a, dtype=np.float64), (w.shape[0], 3))
        w_rows.append(w)
        a_rows.append(a)
    w_all = np.concatenate(w_rows)
    a_all = np.concatenate(a_rows)
    k = w_all.shape[0]
    n_par = 4 + (6 if fit_bias else 0)
    design = np.zeros((k, 6, n_par))
    design[:, 0:3, 0] = a_all  # f = m a
    design[:, 3:6, 1:4] = -_skew_col(a_all)  # tau = h x a = -[a]x h
    if fit_bias:
        design[:, :, 4:] = np.eye(6)
    x, *_ = np.linalg.lstsq(design.reshape(6 * k, n_par), w_all.reshape(-1), rcond=None)
    mass = float(x[0])
    if mass <= 0:
        raise ValueError(f"fitted mass {mass:.4g} kg is not positive: is the payload static?")
    com_rank = int(np.linalg.matrix_rank(-_skew_col(a_all).reshape(3 * k, 3), tol=1e-6))
    residual = w_all - (design @ x)
    return PayloadEstimate(
        mass=mass,
        com=x[1:4] / mass,
        bias=x[4:] if fit_bias else np.zeros(6),
        residual_rms=np.sqrt(np.mean(residual**2, axis=0)),
        com_rank=com_rank,
    )


__all__ = [
    "ANGLE_NOISE_RAD",
    "GRAVITY",
    "MINI45",
    "MINI45_OVERLOAD",
    "MINI45_RATED_RANGE",
    "MINI45_RESOLUTION",
    "POSITION_NOISE_M",
    "BlockLowpass",
    "ForceTorqueSensor",
    "MotionEstimate",
    "MotionEstimator",
    "PayloadEstimate",
    "SensorReading",
    "SensorSpec",
    "estimate_payload",
    "impulse_peak",
]
