"""Ground-truth labels of the streaming detector's decisions in a recorded Receive-v0 episode.

Receive-v0 (the robot takes the object from a giver) runs the same streaming detector as
HandOver (:mod:`handover_gym.detectors.decision_labels`: a decision every
:data:`~handover_gym.detectors.decision_labels.HOP` samples on the last
:data:`~handover_gym.detectors.decision_labels.WINDOW`), and a Receive detector tells apart
its own events, :data:`RECEIVE_CLASSES`:

1. ``released`` from the giver's release (``ReceiveTruth.giver_release_time``: its weaker pad
   below 2 N after the robot's first touch, the rest of the load dropping onto the robot) for
   :data:`RELEASED_HORIZON` s, until the robot's retract command: the decisions whose window
   ends at most that long after the giver let go. Later decisions of a release the robot has
   not answered yet are ignored, as HandOver's unanswered grasps (a robot should have pulled
   by then, and a slow puller would make the class mostly the static hold that follows);
2. after the retract command the decision no longer matters: ignored to the episode's end (the
   retract is latched and the episode ends once the robot holds the object away from the
   giver, or the giver has it back);
3. ``collision`` for :data:`~handover_gym.detectors.decision_labels.COLLISION_HOLD` s after
   each obstacle hit, HandOver's rule;
4. ``noise`` otherwise: the approach, the closing gripper, the grip while the giver still
   holds (the load coming over, the giver's pull), a giver taking the object back.

One rule with HandOver's (:func:`~handover_gym.detectors.decision_labels.label_event_decisions`:
the event, its horizon, its answer); the episodes are recorded by
:mod:`handover_gym.evaluation.receive_loop`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from .decision_labels import WINDOW, label_event_decisions

__all__ = ["RECEIVE_CLASSES", "RELEASED_HORIZON", "label_receive_decisions"]

#: The classes a Receive detector reports, in this order: the order of the env's three
#: detector slots (HandOver's ``collision``, ``grasp``, ``noise``: the event the robot
#: answers in the middle; :mod:`handover_gym.detectors.slots`).
RECEIVE_CLASSES: tuple[str, str, str] = ("collision", "released", "noise")
#: Decisions this long after the giver's release (s) are *released* (ten 50 Hz decisions, as
#: HandOver's ``COLLISION_HOLD``): the truth oracle pulls the period after the release, and
#: the issue's target asks a policy's median release-to-retract within 0.1 s of the oracle's,
#: so a call later than this is too late to matter.
RELEASED_HORIZON = 0.2


def label_receive_decisions(
    decision_index: NDArray[np.int64],
    t0: float,
    giver_release_time: float,
    retract_time: float,
    collision_times: Sequence[float],
) -> NDArray[np.str_]:
    """Ground-truth label of each decision of a Receive episode (rules in the module
    docstring): :func:`~handover_gym.detectors.decision_labels.label_event_decisions` with the
    event ``released`` from ``giver_release_time`` (``ReceiveTruth``'s) for
    :data:`RELEASED_HORIZON`, answered by the retract command at ``retract_time``, never
    cleared; times in s, ``inf``: never; ``collision_times`` the obstacle hits. Labels
    ``"collision"``, ``"released"``, ``"noise"`` or ``""`` (ignored).

    Examples
    --------
    The giver lets go at 1.06 s, the robot retracts at 1.10 s:

    >>> idx = np.array([1039, 1059, 1079, 1099, 1119])
    >>> label_receive_decisions(idx, t0=0.001, giver_release_time=1.06, retract_time=1.10,
    ...                         collision_times=[]).tolist()
    ['noise', 'released', 'released', 'released', '']
    """
    event, times = ("released", RELEASED_HORIZON), (giver_release_time, retract_time, math.inf)
    return label_event_decisions(decision_index, t0, event, times, collision_times, WINDOW)
