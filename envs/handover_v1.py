"""``handover_gym/HandOver-v1``: the hand-over calibrated to people, real robots and a real
wrist sensor.

The documentation page of HandOver-v1, the default of every suite and command; the spaces,
rewards, episode end, ``info`` and arguments every version shares are on
:class:`~handover_gym.envs.handover.HandOverEnv`'s. The figures and their sources are in
``docs/calibration.md`` and checked by ``handover-gym validate-physics``.

## Description
The task of HandOver-v0 (same spaces, actions, rewards and outcomes) in a world calibrated to
data (:data:`V1`):

- **Partner**: grip force and load transfer follow a force profile drawn per scenario from
  distributions centred on the KTH human-to-human hand-over (grip 10-90 % in about 0.43 s,
  peak about 4.9 x the weight, load 10/50/90 % about 0.075/0.27/0.49 s after the grip onset;
  ``docs/calibration.md``); the palm and finger pads are compliant
  (:data:`HAND_TIMECONST`). The partner still waits, pulls and gives up.
- **Release**: the gripper opens at a Robotiq 2F-85's speed (150 mm/s stroke rate); the
  release ends when the pads lose the object (``info["release_end_time"]``).
- **Obstacles**: the bottle (0.52 kg) and the box stand free on stands and tip or slide when
  hit; the table is fixed. Stops use a Franka Panda's joint acceleration and jerk limits;
  ``collision_reflex`` (N) adds the arm's own reflex stop.
- **Sensing**: an ATI Mini45 SI-580-20 model (anti-aliasing low-pass, quantisation,
  saturation at its rated range, ``info["sensor_overload"]``); the inertial compensation uses
  a payload estimated on a static window before the hand-over and the motion estimated from
  the measured pose stream. The reset's ``info["ft"]`` is the static window's last period.

## Version History
- v1: calibrated partner (KTH force profile), compliant hand, Robotiq 2F-85 release speed,
  free-standing obstacles, Panda braking limits and optional reflex, Mini45 sensor model with
  estimated compensation, load-share ground truth. Later releases of the package keep the
  world and the ``info`` keys; the scenario is in the reset's ``info`` only.
- v0: the first, uncalibrated world (:mod:`handover_gym.envs.handover_v0`).

>>> V1.name, V1.calibrated_partner, V1.sensor.model
('v1', True, 'ATI Mini45 SI-580-20')
"""

from __future__ import annotations

from handover_gym.envs.calibration import (
    BOTTLE_FRICTION,
    BOTTLE_MASS_KG,
    BOX_FRICTION,
    BOX_MASS_KG,
    ROBOTIQ_2F85_SPEED_M_S,
)
from handover_gym.envs.handover import HandOverEnv, HandOverVersion
from handover_gym.envs.handover_scene import SceneOptions
from handover_gym.envs.sensor import MINI45, SensorSpec
from handover_gym.trajectories import PANDA

#: The wrist sensor: an ATI Mini45 SI-580-20 (rated ±580 N / ±1160 N (z) and ±20 N·m, 1/4 N
#: resolution, 150 Hz anti-aliasing: envs/sensor.py). Its noise and bias are the episode's
#: (``Scenario.noise``), added before the sensor's filter.
V1_SENSOR = SensorSpec(
    model=MINI45.model,
    rated_range=MINI45.rated_range,
    noise_std=(0.0,) * 6,
    bias=(0.0,) * 6,
    resolution=MINI45.resolution,
    cutoff_hz=MINI45.cutoff_hz,
    filter_order=MINI45.filter_order,
)
#: Contact time constant of the partner's palm and finger pads (s): a human hand's soft
#: tissue, five times the robot pads' 4 ms (a design value, checked against the bump target
#: of ``docs/calibration.md``, median bump peak <= 60 N, by ``validate-physics``).
HAND_TIMECONST = 0.02

#: HandOver-v1's world.
V1 = HandOverVersion(
    name="v1",
    scene=SceneOptions(
        free_obstacles=True,
        bottle_mass=BOTTLE_MASS_KG,
        box_mass=0.5 * (BOX_MASS_KG[0] + BOX_MASS_KG[1]),
        obstacle_friction=0.5 * (BOTTLE_FRICTION[0] + BOX_FRICTION[1]),
        hand_timeconst=HAND_TIMECONST,
    ),
    calibrated_partner=True,
    # Robotiq 2F-85: 150 mm/s stroke rate at full speed (datasheet), so 75 mm/s per finger.
    gripper_speed=0.5 * ROBOTIQ_2F85_SPEED_M_S[1],
    brake_limits=PANDA,
    sensor=V1_SENSOR,
)

__all__ = ["HAND_TIMECONST", "V1", "V1_SENSOR", "HandOverEnv"]
