"""Scenarios of Receive-v0: a hand-over scenario seen from the other side, plus the giver.

A :class:`ReceiveScenario` holds a HandOver :class:`~handover_gym.envs.scenario.Scenario`
(``base``: the object, its orientation, the pace, the exchange point, the obstacle, the wrist
sensor's noise and the KTH-calibrated force profile, drawn by the same
:func:`~handover_gym.envs.scenario.draw_scenario` with a firm grasp and the calibrated
partner), and what only the giver's side has: the giver's behaviour, the error of the
robot's estimate of the object's pose, and the times of an early release or a withdrawal.
Frozen, strict JSON round trip, drawn from an explicit generator like ``Scenario``.

>>> dist = ReceiveDistribution.create(givers=("releases",))
>>> s = draw_receive_scenario(3, dist)
>>> ReceiveScenario.from_dict(s.to_dict()) == s, s.giver
(True, 'releases')
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium.utils import seeding

from handover_gym.envs.receive_spaces import GIVERS, POSE_ERROR_CLIP, POSE_NOISE_STD
from handover_gym.envs.scenario import Scenario, ScenarioDistribution, sample_scenario

#: An early giver lets go this long after the robot's first touch (s, drawn uniformly; our
#: stated choice: shorter than the KTH giver's 0.39 s release, so a robot that has not closed
#: its grip by then drops the object).
EARLY_LET_GO_S = (0.10, 0.25)
#: A withdrawing giver takes the object back this long after the robot's first touch, or
#: after arriving if the robot never touches it (s, drawn uniformly; our stated choice).
WITHDRAW_AFTER_S = (0.15, 0.45)


@dataclass(frozen=True)
class ReceiveScenario:
    """One Receive episode's conditions.

    Parameters
    ----------
    base : Scenario
        The hand-over scenario the episode is built on (a firm grasp with a calibrated force
        profile: ``base.forces`` is the giver's grip profile, ``base.grasp_force`` its peak
        grip per pad, ``base.reach_*`` its reach to the exchange point).
    giver : str
        One of :data:`~handover_gym.envs.receive_spaces.GIVERS`.
    pose_error : tuple of 3 floats
        The robot's estimate of the object's grasp point minus the true one (m, world),
        constant over the episode.
    early_let_go : float
        ``early_release``: time after the robot's first touch at which the giver lets go (s).
    withdraw_after : float
        ``withdraws``: time after the robot's first touch (or the giver's arrival) at which it
        takes the object back (s).
    """

    base: Scenario
    giver: str = "releases"
    pose_error: tuple[float, float, float] = (0.0, 0.0, 0.0)
    early_let_go: float = 0.15
    withdraw_after: float = 0.3

    def __post_init__(self) -> None:
        if not isinstance(self.base, Scenario):
            raise TypeError(f"base must be a Scenario, got {type(self.base).__name__}")
        if self.base.forces is None or self.base.behaviour != "firm_grasp":
            raise ValueError(
                "base must be a firm_grasp scenario with a calibrated force profile (the giver's "
                "grip), as draw_receive_scenario draws"
            )
        if self.giver not in GIVERS:
            raise ValueError(f"giver={self.giver!r} is not one of {list(GIVERS)}")
        error = tuple(float(v) for v in self.pose_error)
        if len(error) != 3 or not all(abs(v) <= POSE_ERROR_CLIP for v in error):
            raise ValueError(
                f"pose_error must be 3 numbers within ±{POSE_ERROR_CLIP} m, got {self.pose_error!r}"
            )
        object.__setattr__(self, "pose_error", error)
        for name in ("early_let_go", "withdraw_after"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value <= 10:
                raise ValueError(f"{name} must be a time in (0, 10] s, got {value!r}")

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dictionary (tuples become lists)."""
        data: dict[str, Any] = json.loads(json.dumps(dataclasses.asdict(self)))
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ReceiveScenario:
        """Inverse of :meth:`to_dict`; missing or extra fields raise ``ValueError``."""
        if not isinstance(data, Mapping):
            raise TypeError(f"scenario must be a mapping, got {type(data).__name__}")
        names = {f.name for f in dataclasses.fields(cls)}
        missing, extra = sorted(names - set(data)), sorted(set(data) - names)
        if missing or extra:
            raise ValueError(f"receive scenario: missing fields {missing}, unknown fields {extra}")
        parts = dict(data)
        parts["base"] = Scenario.from_dict(parts["base"])
        parts["pose_error"] = tuple(parts["pose_error"])
        return cls(**parts)


@dataclass(frozen=True)
class ReceiveDistribution:
    """What ``reset`` draws from: the givers allowed and the hand-over distribution of the
    base scenario (firm grasp, calibrated partner; the env's other narrowing arguments)."""

    givers: tuple[str, ...]
    base: ScenarioDistribution

    @classmethod
    def create(cls, givers: Sequence[str] | None = None, **narrowing: Any) -> ReceiveDistribution:
        """The distribution for ``givers`` (None: all) and HandOver's narrowing arguments
        (``speeds=``, ``rings=``, ``orientations=``, ``obstacles=``,
        ``obstacle_probability=``, ``noise_scale=``)."""
        if "behaviours" in narrowing:
            raise ValueError("Receive narrows the giver with givers=, not behaviours=")
        if givers is None:
            allowed = GIVERS
        elif isinstance(givers, str) or not isinstance(givers, Sequence) or not givers:
            raise TypeError(f"givers must be a non-empty tuple of givers, got {givers!r}")
        else:
            allowed = tuple(givers)
            for giver in allowed:
                if giver not in GIVERS:
                    raise ValueError(f"givers: {giver!r} is not one of {list(GIVERS)}")
        base = ScenarioDistribution.create(
            behaviours=("firm_grasp",), calibrated_partner=True, **narrowing
        )
        return cls(givers=allowed, base=base)


def draw_receive_scenario(
    source: int | np.random.Generator, dist: ReceiveDistribution
) -> ReceiveScenario:
    """The scenario ``reset(seed=source)`` plays (a seed is turned into a generator exactly
    as :meth:`gymnasium.Env.reset` seeds ``np_random``): the base scenario first, then the
    giver, the pose error and the giver's times."""
    if isinstance(source, np.random.Generator):
        rng = source
    elif isinstance(source, bool) or not isinstance(source, int | np.integer):
        raise TypeError(f"source must be an int seed or a Generator, got {source!r}")
    else:
        rng, _ = seeding.np_random(int(source))
    base = sample_scenario(rng, dist.base)
    giver = str(rng.choice(dist.givers))
    error = np.clip(rng.normal(0.0, POSE_NOISE_STD, 3), -POSE_ERROR_CLIP, POSE_ERROR_CLIP)
    return ReceiveScenario(
        base=base,
        giver=giver,
        pose_error=(float(error[0]), float(error[1]), float(error[2])),
        early_let_go=float(rng.uniform(*EARLY_LET_GO_S)),
        withdraw_after=float(rng.uniform(*WITHDRAW_AFTER_S)),
    )


__all__ = [
    "EARLY_LET_GO_S",
    "WITHDRAW_AFTER_S",
    "ReceiveDistribution",
    "ReceiveScenario",
    "draw_receive_scenario",
]
