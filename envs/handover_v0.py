"""``handover_gym/HandOver-v0``: the first, uncalibrated hand-over world.

The documentation page of HandOver-v0; the spaces, rewards, episode end, ``info`` and
arguments every version shares are on :class:`~handover_gym.envs.handover.HandOverEnv`'s.

## Description
A 7-DoF arm (Panda kinematics) holds the LAAS instrumented object ("Bidule", 0.529 kg, 0-2
bronze rings of 0.227 kg, four orientations) in a parallel-jaw gripper behind a 6-axis wrist
force/torque sensor, and a simulated partner reaches for it. In this first world:

- **Partner**: closes its fingers with the stiff force limits of the scenario's behaviour
  (firm, weak) and pulls; no force profile drawn from human data.
- **Release**: the gripper opens in one physics step.
- **Obstacles**: the table, the bottle and the box are fixed (a hit meets a wall).
- **Stops** brake with the tracking limits of the trajectory generator.
- **Sensing**: the simulator's exact wrist wrench plus the scenario's noise, compensated with
  the exact payload and motion (no sensor model); the reset's ``info["ft"]`` is empty, as
  nothing is measured before the episode.

Its published scores are frozen by the golden per-episode results under
``tests/evaluation/data/v0_results`` (``docs/changelog.md``).

## Version History
- v0: initial release. Later releases of the package report v0's ``info`` in the one layout
  of every version (times ``inf`` until they happen, the outcome ``""`` while running, the
  load-share truth): only ``info`` changed, not the world (``docs/changelog.md``).

>>> V0.name, V0.calibrated_partner, V0.sensor is None
('v0', False, True)
"""

from __future__ import annotations

from handover_gym.envs.handover import V0, HandOverEnv, HandOverVersion

__all__ = ["V0", "HandOverEnv", "HandOverVersion"]
