"""HandOver-v1's wrist sensing: what a real F/T sensor and a real robot controller measure.

HandOver-v0 compensates the inertial wrench with the exact payload and the simulator's exact
accelerations. :class:`EstimatedWrist` does what a robot can do instead:

1. the sensor (:class:`~handover_gym.envs.sensor.ForceTorqueSensor`, an ATI Mini45 class
   model) low-passes the true wrench with its anti-aliasing filter, adds the episode's noise,
   quantises and saturates at its rated range (overload flagged per period);
2. the payload (gripper + object) is estimated by least squares on a static window measured
   before the hand-over (:func:`~handover_gym.envs.sensor.estimate_payload`); after the
   release the robot switches to its calibrated gripper alone;
3. the sensor frame's motion comes from the measured pose stream (encoder-level noise,
   filtered differences: :class:`~handover_gym.envs.sensor.MotionEstimator`), not from the
   simulator's accelerometer;
4. contact wrench = measured wrench − inertial wrench of the estimated payload under the
   estimated motion (LAAS paper, eq. 3-4).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from handover_gym.envs.sensor import (
    ForceTorqueSensor,
    MotionEstimator,
    SensorSpec,
    estimate_payload,
)
from handover_gym.envs.spaces import GRAVITY
from handover_gym.envs.wrench import Payload, inertial_matrix

FloatArray = NDArray[np.float64]

#: Length of the static window the payload is estimated on (s of 1 kHz samples).
STATIC_WINDOW = 0.1


class WristReading(NamedTuple):
    """One period of measured samples."""

    raw: FloatArray  # (n, 6) measured, uncompensated (sensor frame)
    wrench: FloatArray  # (n, 6) contact wrench after the estimated compensation
    overload: bool  # a channel hit the rated range in this period


class EstimatedWrist:
    """Measured wrist wrench with estimated compensation (one instance per env).

    Parameters
    ----------
    spec : SensorSpec
        The sensor's datasheet figures (its own noise is the episode's, added by the env).
    """

    def __init__(self, spec: SensorSpec) -> None:
        self.spec = spec
        self.sensor = ForceTorqueSensor(spec)
        self.motion = MotionEstimator()
        self.payload = Payload(0.0, np.zeros(3), np.zeros((3, 3)))
        self._matrix = inertial_matrix(self.payload)

    def reset(self, rng: np.random.Generator) -> None:
        """Fresh filter states; ``rng`` feeds the encoder noise of the pose stream, and a
        generator spawned from its seed (not drawn from its stream) the sensor's own noise,
        so an episode never depends on the ones before it."""
        (child,) = rng.bit_generator.seed_seq.spawn(1)  # type: ignore[attr-defined]
        self.sensor.reset(np.random.default_rng(child))
        self.motion.reset(rng)

    def measure(self, wrench: FloatArray, noise: FloatArray) -> tuple[FloatArray, bool]:
        """The sensor's reading of the true sensor wrench plus the episode's noise."""
        return self.sensor.read(wrench + noise)

    def estimate_payload(
        self, static_raw: FloatArray, axes: FloatArray, nominal_inertia: FloatArray
    ) -> Payload:
        """Fit the payload to a static window of measured samples and use it from now on.

        ``axes`` (n, 3, 3) are the sensor frame's axes (columns of R) over the window; the
        gravity reading in the sensor frame is ``R^T (0, 0, g)``. Static samples carry no
        information on the inertia tensor: ``nominal_inertia`` (kg·m², the configured load's)
        is used for it.
        """
        up = np.mean(axes[:, :, 2], axis=0) * GRAVITY  # R^T e_z: R's third row, axes[:, :, 2]
        fit = estimate_payload([static_raw], [up])
        self.set_payload(fit.as_payload(nominal_inertia))
        return self.payload

    def set_payload(self, payload: Payload) -> None:
        """Compensate with ``payload`` from now on (the gripper alone after a release)."""
        self.payload = payload
        self._matrix = inertial_matrix(payload)

    def process(
        self, wrench: FloatArray, noise: FloatArray, positions: FloatArray, axes: FloatArray
    ) -> WristReading:
        """One control period: true sensor wrench (n, 6), the episode's noise (n, 6), the
        sensor origin's positions (n, 3, world) and axes (n, 3, 3)."""
        raw, overload = self.sensor.read(wrench + noise)
        rotations = np.transpose(axes, (0, 2, 1))  # axes[i, k] is column k of R
        # motion_features of the motion estimate, in one pass
        inertia = self.motion.features(positions, rotations) @ self._matrix
        return WristReading(raw, raw - inertia, overload)


__all__ = ["STATIC_WINDOW", "EstimatedWrist", "WristReading"]
