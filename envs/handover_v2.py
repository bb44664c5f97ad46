"""``handover_gym/HandOver-v2``: the giver's grip as the action.

The documentation page of HandOver-v2. The observation's first 29 entries, the rewards, the
episode end, ``info`` and the arguments are those of every version
(:class:`~handover_gym.envs.handover.HandOverEnv`); what v2 changes is below.

## Description
HandOver-v1's calibrated world (:data:`~handover_gym.envs.handover_v1.V1`: the KTH-calibrated
partner, free-standing obstacles, Panda braking, the Mini45 wrist) with a force-controlled
gripper whose grip force the policy commands every control period (:data:`V2`):

- **Gripper**: a Robotiq 2F-85 (:data:`~handover_gym.envs.gripper.ROBOTIQ_2F85`: 20-235 N per
  pad and 150 mm/s stroke rate from the datasheet; the force follows a taken command with a
  20 ms time constant, a design value). Below the datasheet's 20 N floor the force is reached
  through the pads' compliance, which the env models as the same force limit, so the grip can
  be lowered continuously to zero (``envs/gripper.py``). The driver takes a command every
  control period; ``version=V2_DRIVER`` takes one at 15 Hz, what the 2F-85's serial drivers
  reach (``docs/calibration.md``).
- **Slip is physics**: the grip is a friction grip (pad friction 1.0, elliptic cones); when the
  commanded force no longer holds what the robot still carries, the object slides in the pads
  and the wrist, the finger opening and the measured grip show it. A policy can tighten again
  (a regrip) in time, or the object falls.
- **Release, graded or not**: grip level 0 lets go (the force falls to zero, then the fingers
  are driven open at the gripper's speed, and the arm retracts once at rest, as in v1); any
  level above 0 after a release closes the fingers again (a regrip, counted in
  ``info["truth"]``).
  HandOver-v1's binary release is the special case "hold at 35 N, then level 0".
- **Probe**: arm command 1 pulls the presented object 1 cm towards the robot and back over
  0.5 s (``ArmCommand.PROBE``; the arm's jerk limits make a shorter tug much smaller); the
  partner's grasp resists it as its grip allows: a firm grip transmits the tug to the
  partner's arm (its hand servo, 1500 N/m, a design value: about 13 N on the wrist), a weak
  grip slides (about 2 N), a hand that does not hold the object nothing
  (``handover-gym validate-physics``, ``docs/calibration.md`` section 9).
- **The partner's slip response** (``partner_slip_response=True``; off in the bundled
  suites): the partner tightens its grip when the object slides in its fingers, after the
  scenario's latency (``Scenario.slip_response``, 60-90 ms, Cole & Abbs 1988).
- **What is scored beyond v1** (``info["truth"]``): the release completion (both pads below
  2 N, the KTH criterion, counted from a grip lowered below it before the release command),
  the moment the partner carries the KTH giver's let-go share (61.6 %,
  ``human_release_time``), the regrips, the over-holding, and the tug of war (``tug_peak``,
  ``tug_time``: the partner's pull beyond its share of the weight while the robot grips; the
  KTH partners' figure is 1.96 N).

## Action Space
``MultiDiscrete([4, 12])``: ``[arm, grip level]``.

| part | value | meaning |
| --- | --- | --- |
| arm | 0 | continue (track the exchange point, or keep doing what was commanded) |
| arm | 1 | probe: a 1 cm tug towards the robot and back over 0.5 s (while presenting) |
| arm | 2 | stop: brake the arm to rest (latched) |
| arm | 3 | retract: return to the start pose along the recorded path |
| grip | 0-11 | grip force per pad (N): 0, 1.9, 3, 4, 6, 8, 10, 15, 20, 35, 70, 235 (by level) |

Level 9 (35 N) holds as at reset; level 0 lets go; level 1 (1.9 N) is the firmest grip below
the KTH criterion of a released grip (2 N) and still holds what a robot carries at the KTH
giver's let-go share.

## Observation Space
``Box(31,)`` float32: the 29 entries of every version, then:

| index | name | meaning | unit | min | max |
| --- | --- | --- | --- | --- | --- |
| 29 | grip_command | grip force the robot commands, per pad | N | 0 | 250 |
| 30 | grip_measured | grip force the motor applies (its current) | N | 0 | 250 |

## Version History
- v2: the grip force as the action (a Robotiq 2F-85 with a stated command rate and lag),
  regrips, the probe; the episode record gains the release completion (both pads below
  2 N), the regrips and the over-holding (``docs/changelog.md``).
- v1: the calibrated world (:mod:`handover_gym.envs.handover_v1`).

>>> V2.gripper.model, V2.gripper.force_range, V2_DRIVER.gripper.command_rate_hz
('Robotiq 2F-85', (20.0, 235.0), 15.0)
"""

from __future__ import annotations

import dataclasses

from handover_gym.envs.gripper import ROBOTIQ_2F85, ROBOTIQ_2F85_DRIVER
from handover_gym.envs.handover import HandOverEnv, HandOverVersion
from handover_gym.envs.handover_v1 import V1

#: HandOver-v2's world: v1's, with the force-controlled Robotiq 2F-85 commanded at the
#: control rate.
V2: HandOverVersion = dataclasses.replace(V1, name="v2", gripper=ROBOTIQ_2F85)
#: The same world behind a 15 Hz gripper driver.
V2_DRIVER: HandOverVersion = dataclasses.replace(
    V1, name="v2-driver-15hz", gripper=ROBOTIQ_2F85_DRIVER
)

__all__ = ["V2", "V2_DRIVER", "HandOverEnv"]
