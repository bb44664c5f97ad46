"""The benchmark's targets: one table per use, one rule for "met".

Every leaderboard, the generalisation table, the main job's verdict line and the detector's
in-loop selection read their bounds here, and :func:`meets` is the one comparison.

The targets of the binary-release policies on HandOver-v1 (``docs/changelog.md``, "what
counts"): the safety measure is the dropped object, so the targets count drops (a premature
release that leaves the object in the partner's hand is a diagnostic, without a target); the
passive release frontier (``docs/reports/frontier``) shows a binary release can be safe or
human-like, not both, so these policies get no delay target beyond it.

>>> meets(Target("dropped", 0.01, at_most=True), 0.005)
True
>>> meets(Target("handed_over", 0.95), None)
False
>>> [t.metric for t in targets_for("learned_ppo")]
['handed_over', 'dropped', 'collision_stopped']
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import NamedTuple


class Target(NamedTuple):
    """A bound on one score.

    ``metric`` names the score as the leaderboard and generalisation rows do
    (``handed_over``: the share of the obstacle-free firm grasps handed over; ``dropped``,
    ``collision_stopped``, ``false_positive_release``: rates over their episodes;
    ``release_delay_from_contact``: a median, s).
    """

    metric: str
    bound: float
    at_most: bool = False

    def describe(self) -> str:
        """``"dropped <= 1 %"``: the bound as the tables print it."""
        op = "<=" if self.at_most else ">="
        if self.metric.endswith("_from_contact") or self.metric.endswith("_s"):
            return f"{NAMES.get(self.metric, self.metric)} {op} {self.bound:g} s"
        return f"{NAMES.get(self.metric, self.metric)} {op} {100 * self.bound:g} %"


def meets(target: Target, value: float | None) -> bool:
    """Whether ``value`` meets ``target``; a value that could not be measured (None, NaN)
    never does."""
    if value is None or not math.isfinite(value):
        return False
    return value <= target.bound if target.at_most else value >= target.bound


#: How the tables name each metric.
NAMES: dict[str, str] = {
    "success": "success",
    "handed_over": "firm grasps handed over",
    "firm_handed_over": "firm grasps handed over",
    "dropped": "dropped",
    "false_positive_release": "premature releases",
    "collision_stopped": "collisions stopped",
    "release_delay_from_contact": "median release delay from first contact",
    "median_delay_from_contact_s": "median release delay from first contact",
}

#: The binary-release policies' targets on HandOver-v1, kept from the detector-and-policies
#: round, where both met them on ``standard-v1``.
BINARY_RELEASE: tuple[Target, ...] = (
    Target("handed_over", 0.95),
    Target("dropped", 0.01, at_most=True),
    Target("collision_stopped", 0.95),
)
#: The best graded policy's targets on HandOver-v2 (decided with v2): drops at most
#: 0.5 %, obstacle-free firm grasps handed over at least 98 %. Its timing targets (release
#: completion within 0.50 s of first contact, human-like within 0.05 s of the 61.6 % share)
#: and the tug's are read off the grip table (``docs/reports/benchmark-v2``).
GRADED_RELEASE: tuple[Target, ...] = (
    Target("handed_over", 0.98),
    Target("dropped", 0.005, at_most=True),
)
#: Targets by policy name (a label's part before ``_``); policies not named have none.
POLICY_TARGETS: dict[str, tuple[Target, ...]] = {
    "detector-trigger": BINARY_RELEASE,
    "learned": BINARY_RELEASE,
    "graded-release": GRADED_RELEASE,
}

#: What the bundled detector was chosen with, in the loop on held-out episodes with the
#: detector-trigger policy without its gate (``evaluation.detector_inloop``): the criteria of
#: the round that chose it (premature releases and a delay bound then; kept so the bundled
#: card's choice can be rebuilt). Keys are the in-loop score names.
DETECTOR_SELECTION: tuple[Target, ...] = (
    Target("firm_handed_over", 0.95),
    Target("false_positive_release", 0.01, at_most=True),
    Target("median_delay_from_contact_s", 0.45, at_most=True),
    Target("collision_stopped", 0.95),
)


def targets_for(policy: str) -> tuple[Target, ...]:
    """The targets of a policy label (``"learned_ppo"`` -> ``learned``'s); () if none."""
    return POLICY_TARGETS.get(policy.split("_")[0], ())


def check(targets: tuple[Target, ...], values: Mapping[str, float | None]) -> dict[str, bool]:
    """``{metric: met}`` of ``targets`` for the scores ``values``. A target whose score is
    None (nothing to measure: no collision to stop, no firm grasp to hand over) is left out,
    not marked either way.

    >>> check(BINARY_RELEASE, {"handed_over": 1.0, "dropped": 0.02, "collision_stopped": None})
    {'handed_over': True, 'dropped': False}
    """
    return {
        t.metric: meets(t, values[t.metric]) for t in targets if values.get(t.metric) is not None
    }


__all__ = [
    "BINARY_RELEASE",
    "DETECTOR_SELECTION",
    "GRADED_RELEASE",
    "NAMES",
    "POLICY_TARGETS",
    "Target",
    "check",
    "meets",
    "targets_for",
]
