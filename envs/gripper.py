"""A force-controlled parallel gripper: what its driver does with a grip-force command.

HandOver-v2 lets the policy command the grip force (N per pad, the squeeze each finger
applies). A real gripper does not follow such a command instantly: its driver takes a new
command at its own rate over the link (the Robotiq 2F-85 over Modbus RTU: a few Hz to about
15 Hz in the drivers in use, ``docs/calibration.md``), and its motor's force follows with a
lag. :class:`GripDriver` turns the policy's commands (one per control period) into the
per-physics-step force limit the simulated gripper's tendon actuator gets (MuJoCo's
``actuator_forcerange``, written every step: a graded grip).

The force range is the 2F-85's (20-235 N, datasheet). Below its 20 N floor the force comes
from a position set-point inside the pads' compliance (the fingers back off a fraction of a
millimetre), which the driver here models as the same force limit: the grip can be lowered
continuously to zero, and zero opens the gripper at its speed.

>>> d = GripDriver(ROBOTIQ_2F85, dt=0.001, start_force=35.0)
>>> f = d.limits(np.arange(1, 21) * 0.001, command=10.0)
>>> bool(f[0] > f[-1] > 10.0), round(float(f[-1]), 1)
(True, 19.2)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from handover_gym.envs.calibration import ROBOTIQ_2F85_FORCE_N, ROBOTIQ_2F85_SPEED_M_S

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class GripperSpec:
    """A force-controlled gripper's figures.

    Attributes
    ----------
    model : str
        The gripper copied (datasheet).
    force_range : tuple of 2 floats
        Grip force range per pad of the datasheet (N); commands are clipped to
        ``[0, force_range[1]]`` (below ``force_range[0]`` see the module docstring).
    speed : float
        Finger speed when opening or closing (m/s, each finger).
    command_rate_hz : float or None
        How often the driver takes a new command (Hz); None: every control period.
    lag_s : float
        Time constant of the force's first-order response to a taken command (s).
    servo_kp : float
        Stiffness of the finger position servo (N/m on the tendon): high enough for the
        force limit, not the servo, to set the squeeze up to ``force_range[1]``.
    """

    model: str
    force_range: tuple[float, float]
    speed: float
    command_rate_hz: float | None
    lag_s: float
    servo_kp: float

    def __post_init__(self) -> None:
        low, high = self.force_range
        if not 0.0 <= low < high <= 1000.0:
            raise ValueError(
                f"force_range must be 0 <= low < high <= 1000 N, got {self.force_range}"
            )
        if not 0.0 < self.speed <= 1.0:
            raise ValueError(f"speed must be in (0, 1] m/s, got {self.speed!r}")
        rate = self.command_rate_hz
        if rate is not None and not 0.1 <= rate <= 1000.0:
            raise ValueError(f"command_rate_hz must be None or in [0.1, 1000] Hz, got {rate!r}")
        if not 0.0 <= self.lag_s <= 1.0:
            raise ValueError(f"lag_s must be in [0, 1] s, got {self.lag_s!r}")
        if not 1e3 <= self.servo_kp <= 1e6:
            raise ValueError(f"servo_kp must be in [1e3, 1e6] N/m, got {self.servo_kp!r}")


#: The Robotiq 2F-85 commanded at the control rate: grip force 20-235 N and finger speed
#: 20-150 mm/s stroke rate (datasheet; half of it per finger), the force's time constant a
#: design value of 20 ms (no datasheet gives the motor's force response).
ROBOTIQ_2F85 = GripperSpec(
    model="Robotiq 2F-85",
    force_range=ROBOTIQ_2F85_FORCE_N,
    speed=0.5 * ROBOTIQ_2F85_SPEED_M_S[1],
    command_rate_hz=None,
    lag_s=0.02,
    servo_kp=30_000.0,
)
#: The same gripper behind what its serial drivers reach: a new command at 15 Hz.
ROBOTIQ_2F85_DRIVER = GripperSpec(
    model="Robotiq 2F-85 (15 Hz driver)",
    force_range=ROBOTIQ_2F85_FORCE_N,
    speed=0.5 * ROBOTIQ_2F85_SPEED_M_S[1],
    command_rate_hz=15.0,
    lag_s=0.02,
    servo_kp=30_000.0,
)


class GripDriver:
    """The commanded grip force as the gripper applies it, one physics step at a time.

    Parameters
    ----------
    spec : GripperSpec
        The gripper.
    dt : float
        Physics time step (s).
    start_force : float
        The force the gripper holds with at reset (N per pad).
    """

    def __init__(self, spec: GripperSpec, dt: float, start_force: float) -> None:
        self.spec = spec
        self.dt = float(dt)
        self.force = float(start_force)  # the applied force limit, N per pad
        self.taken = float(start_force)  # the command the driver last took
        self._next_take = 0.0
        self._alpha = 1.0 if spec.lag_s == 0 else 1.0 - math.exp(-self.dt / spec.lag_s)

    def clip(self, command: float) -> float:
        """A command clipped to the gripper's range (N per pad)."""
        return min(max(float(command), 0.0), self.spec.force_range[1])

    def limits(self, times: FloatArray, command: float) -> FloatArray:
        """The force limit (N per pad) at each sample time of a period, for the policy's
        latest ``command``: taken at the driver's rate, followed with the lag."""
        command = self.clip(command)
        rate = self.spec.command_rate_hz
        out = np.empty(times.shape[0])
        force, taken, alpha = self.force, self.taken, self._alpha
        for k, t in enumerate(times.tolist()):
            if rate is None or t >= self._next_take - 1e-12:
                taken = command
                if rate is not None:
                    self._next_take += (
                        1.0 / rate * max(1, math.floor((t - self._next_take) * rate) + 1)
                    )
            force += alpha * (taken - force)
            out[k] = force
        self.force, self.taken = force, taken
        return out


__all__ = ["ROBOTIQ_2F85", "ROBOTIQ_2F85_DRIVER", "GripDriver", "GripperSpec"]
