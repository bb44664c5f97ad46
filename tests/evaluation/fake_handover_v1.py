"""TEST-ONLY stand-in for HandOver-v1's info contract (``/work/notes/v1_info_keys.md``).

The v0 fake (``tests/policies/fake_handover.py``) with the keys HandOver-v1 adds: times are
``inf`` until their event (never None), ``release_end_time``, ``sensor_overload`` and the
load-transfer truth. The scripted partner's share of the load:

- ``firm_grasp``: rises linearly from 0 at 0.42 s to 1 at 0.82 s (:data:`RAMP_START`,
  :data:`RAMP_TIME`), so it passes 5 / 10 / 50 / 90 % at 0.44 / 0.46 / 0.62 / 0.78 s;
- ``weak_grasp``: the same ramp capped at :data:`WEAK_SHARE` (30 %);
- every other behaviour: 0.

The release ends (pads off the object) :data:`RELEASE_OPENING` after the command; after a stop
that follows the obstacle hit (0.8 s) the arm is at rest :data:`BRAKING_TIME` later, having
travelled :data:`TRAVEL_AT_HIT` plus :data:`HIT_SPEED` times the stop's delay; the sensor is
overloaded in every period the arm pushes on the obstacle (hit and not yet stopped). The fake
ends an episode in the period of the release or of the stop, so it reports the release's end
and the arm at rest (times in the future) in that period already.

``gym.make("fake_handover_v1:FakeHandOverV1-v0")`` imports and registers it (the folder must be
on ``sys.path``).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.envs.registration import register, registry

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "policies"))

from fake_handover import COLLISION, CONTACT, FakeHandOverEnv

RAMP_START, RAMP_TIME = 0.42, 0.4
WEAK_SHARE = 0.3
RELEASE_OPENING = 0.04
BRAKING_TIME = 0.1
TRAVEL_AT_HIT, HIT_SPEED = 0.02, 0.1
INF = math.inf


class FakeHandOverV1Env(FakeHandOverEnv):
    """The v0 fake with HandOver-v1's extra info keys (see the module docstring)."""

    def _cap(self) -> float:
        return {"firm_grasp": 1.0, "weak_grasp": WEAK_SHARE}.get(self.scenario["behaviour"], 0.0)

    def share_at(self, t: float) -> float:
        """The partner's share of the load at time ``t`` (s)."""
        return float(np.clip((t - RAMP_START) / RAMP_TIME, 0.0, self._cap()))

    def _crossing(self, share: float) -> float:
        """First time the share passed ``share`` (inf if not yet or never)."""
        if share > self._cap():
            return INF
        t = RAMP_START + share * RAMP_TIME
        return round(t, 6) if self.t >= t - 1e-9 else INF

    def _info(self, ft: np.ndarray, decisions: list[tuple[float, list[float]]]) -> dict[str, Any]:
        info = super()._info(ft, decisions)
        truth = info["truth"]
        release = self.release_time
        info["release_end_time"] = INF if release is None else release + RELEASE_OPENING
        hit = bool(self.collisions)
        info["sensor_overload"] = hit and self.stop_time is None and self.t >= COLLISION
        share_now = self.share_at(self.t) if self.t >= CONTACT else 0.0
        if release is not None:
            share_now = self.share_at(release)  # the partner keeps what it took
        rest = INF
        travel = INF
        if hit and self.stop_time is not None:
            rest = round(self.stop_time + BRAKING_TIME, 6)
            travel = TRAVEL_AT_HIT + HIT_SPEED * (self.stop_time - COLLISION)
        truth.update(
            load_share=share_now,
            load_transfer_times=[self._crossing(x) for x in (0.1, 0.5, 0.9)],
            load_onset_time=self._crossing(0.05),
            human_release_time=self._crossing(0.616),
            tug_peak=0.0,
            tug_time=0.0,
            share_at_release=INF if release is None else self.share_at(release),
            partner_grip_force=0.0,
            arm_at_rest_time=rest,
            travel_after_collision=travel,
            release_end_time=info["release_end_time"],
            release_complete_time=info["release_end_time"],
        )
        return info


if "FakeHandOverV1-v0" not in registry:
    register(id="FakeHandOverV1-v0", entry_point=FakeHandOverV1Env, max_episode_steps=200)
