"""A Receive-v0 policy driven by the Receive detector (``receive-wpt-rvm``): the scripted
policy, with its pull triggered by the detector's *released* probability.

:class:`DetectorReceivePolicy` is :class:`~handover_gym.policies.receive.ScriptedReceivePolicy`
(approach, soft close, give-back, the wrist collision rule, which also stops on the detector's
*collision* probability far from the object: ``open_gripper_hit``) in an env built with the
detector (:meth:`~DetectorReceivePolicy.env_kwargs`), and it pulls (retracts) as soon as
either

* the detector's *released* probability (the env's middle detector slot,
  :data:`~handover_gym.detectors.slots.SLOTS`) is at least ``threshold`` while the wrist
  carries at least ``gate_share`` of the bare object's weight, or
* the scripted rule fires (``carry_share`` carried and a flat load): the detector only ever
  makes the pull earlier.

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

__all__ = ["DETECTOR_MODEL", "GATE_SHARE", "RELEASED_THRESHOLD", "DetectorReceivePolicy"]

#: The bundled Receive detector the policy asks its env for.
DETECTOR_MODEL = "receive-wpt-rvm"
#: Pull once p(released) is at least this (the grip policies' default threshold).
RELEASED_THRESHOLD = 0.8
#: ... and the wrist carries at least this share of the bare object's weight: below the KTH
#: giver's 61.6 % let-go share (``KTH_GIVER_RELEASE_SHARE``), so a released object (whose whole
#: weight is then on the wrist) always passes, and a call while the giver still carries most
#: of it does not.
GATE_SHARE = 0.5
#: The env slot that carries p(released) (HandOver's ``grasp`` slot).
_RELEASED = RECEIVE_OBS.detector.start + DETECTOR_CLASSES.index("grasp")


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
    detector : str, default :data:`DETECTOR_MODEL`
        The detector the env is built with (a bundled name or a model path).
    """

    def __init__(
        self,
        threshold: float = RELEASED_THRESHOLD,
        gate_share: float = GATE_SHARE,
        carry_share: float = 0.85,
        detector: str = DETECTOR_MODEL,
    ) -> None:
        if not 0.0 < threshold <= 1.0:
            raise ValueError(f"threshold must be in (0, 1], got {threshold!r}")
        if not 0.0 <= gate_share <= 2.0:
            raise ValueError(f"gate_share must be in [0, 2], got {gate_share!r}")
        self.threshold = float(threshold)
        self.gate_share = float(gate_share)
        self.detector = str(detector)
        self._called = False
        super().__init__(carry_share)

    def params(self) -> dict[str, Any]:
        return {
            **super().params(),
            "threshold": self.threshold,
            "gate_share": self.gate_share,
            "detector": self.detector,
        }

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

    def _pull(self, carried: float) -> bool:
        scripted = super()._pull(carried)  # keeps the plateau's history every period
        return scripted or self._called
