"""A Receive-v0 policy driven by the Receive detector (``receive-wpt-rvm``): the scripted
policy, with its pull triggered by the detector's *released* probability.

:class:`DetectorReceivePolicy` is :class:`~handover_gym.policies.receive.ScriptedReceivePolicy`
(approach, soft close, give-back, the wrist collision rule ``open_gripper_hit``) in an env
built with the detector (:meth:`~DetectorReceivePolicy.env_kwargs`); it pulls (retracts) as
soon as either

* the detector's *released* probability (the env's middle detector slot,
  :data:`~handover_gym.detectors.slots.SLOTS`) is at least ``threshold`` while the wrist
  carries at least ``gate_share`` of the bare object's weight, or
* the scripted rule fires (``carry_share`` carried and a flat load): the detector only ever
  makes the pull earlier.

By default the open gripper's collision rule is the scripted wrist rule alone
(``collision_call=False``: the detector's p(collision) stopped the arm falsely on the
selection episodes, :data:`COLLISION_CALL`).

>>> p = DetectorReceivePolicy()
>>> p.env_kwargs()
{'detector': 'receive-wpt-rvm'}
"""

from __future__ import annotations

from typing import Any

import numpy as np

from handover_gym.envs.receive_spaces import RECEIVE_OBS
from handover_gym.envs.spaces import BIDULE_MASS, DETECTOR_CLASSES, GRAVITY
from handover_gym.policies.receive import ScriptedReceivePolicy

__all__ = [
    "COLLISION_CALL",
    "DETECTOR_MODEL",
    "GATE_SHARE",
    "RELEASED_THRESHOLD",
    "DetectorReceivePolicy",
]

#: The bundled Receive detector the policy asks its env for.
DETECTOR_MODEL = "receive-wpt-rvm"
#: Pull once p(released) is at least this ...
RELEASED_THRESHOLD = 0.95
#: ... while the wrist carries at least this share of the bare object's weight (a released
#: object's whole weight is then on the wrist; the scripted rule waits for 0.85 and a flat load).
GATE_SHARE = 0.8
#: Whether the open gripper's collision rule also reads the detector's p(collision).
#:
#: The three were chosen on 48 episodes of the ``receive-training`` block (seeds
#: 30280000-30280047, four givers x three paces x four; not a suite's): most successes, then
#: fewest pulls before the giver's release, then the shorter median release-to-retract.
#: Reading p(collision) cost two successes (43 -> 41 of 48: false stops of the open gripper,
#: then ``timeout``; the model's held-out collision precision is 0.24 per decision), whatever
#: the pull's arguments; at threshold 0.8 the pull came before the release in 3-5 of 20-22
#: releasing givers (tug up to 4.54 N), at 0.95 in 1 of 21 (3.79 N, the scripted policy's
#: largest too), the gate 0.5 or 0.8 alike; the scripted policy: 43, 0 early, median 0.136 s;
#: this one: 43, 1 early, median 0.055 s.
COLLISION_CALL = False
#: The env slots that carry p(released) (HandOver's ``grasp`` slot) and p(collision).
_RELEASED = RECEIVE_OBS.detector.start + DETECTOR_CLASSES.index("grasp")
_COLLISION = RECEIVE_OBS.detector.start + DETECTOR_CLASSES.index("collision")


class DetectorReceivePolicy(ScriptedReceivePolicy):
    """The scripted Receive policy whose pull the detector's p(released) can trigger early.

    Parameters
    ----------
    threshold : float, default :data:`RELEASED_THRESHOLD`
        p(released) that triggers the pull, in (0, 1].
    gate_share : float, default :data:`GATE_SHARE`
        Share of the bare object's weight the wrist must carry for the detector's call to
        count, in [0, 2].
    carry_share : float, default 0.85
        The scripted rule's (:class:`ScriptedReceivePolicy`).
    collision_call : bool, default :data:`COLLISION_CALL`
        Whether the open gripper's collision rule reads the detector's p(collision) too
        (``open_gripper_hit``); False: the wrist rule alone, as without a detector.
    detector : str, default :data:`DETECTOR_MODEL`
        The detector the env is built with (a bundled name or a model path).
    """

    def __init__(
        self,
        threshold: float = RELEASED_THRESHOLD,
        gate_share: float = GATE_SHARE,
        carry_share: float = 0.85,
        collision_call: bool = COLLISION_CALL,
        detector: str = DETECTOR_MODEL,
    ) -> None:
        if not 0.0 < threshold <= 1.0:
            raise ValueError(f"threshold must be in (0, 1], got {threshold!r}")
        if not 0.0 <= gate_share <= 2.0:
            raise ValueError(f"gate_share must be in [0, 2], got {gate_share!r}")
        self.threshold = float(threshold)
        self.gate_share = float(gate_share)
        self.collision_call = bool(collision_call)
        self.detector = str(detector)
        self._called = False
        super().__init__(carry_share)

    def params(self) -> dict[str, Any]:
        own = ("threshold", "gate_share", "collision_call", "detector")
        return {**super().params(), **{k: getattr(self, k) for k in own}}

    def env_kwargs(self) -> dict[str, Any]:
        """The env arguments the policy relies on: its detector."""
        return {"detector": self.detector}

    def _remember(self, obs: np.ndarray) -> None:
        """Every period, before the pull is decided: the detector's call on this observation."""
        super()._remember(obs)
        self._called = self.released_call(obs)

    def released_call(self, obs: np.ndarray) -> bool:
        """Whether the detector calls the release in this observation: p(released) at least
        ``threshold`` while the wrist carries ``gate_share`` of the bare object's weight."""
        carried = float(obs[RECEIVE_OBS.held_load][0] - obs[RECEIVE_OBS.payload_weight][0])
        gate = carried >= self.gate_share * BIDULE_MASS * GRAVITY
        return bool(float(obs[_RELEASED]) >= self.threshold and gate)

    def _hit(self, obs: np.ndarray) -> bool:
        if not self.collision_call:  # the wrist rule alone: the detector's call left out
            obs = obs.copy()
            obs[_COLLISION] = 0.0
        return super()._hit(obs)

    def _pull(self, carried: float) -> bool:
        scripted = super()._pull(carried)  # keeps the plateau's history every period
        return scripted or self._called
