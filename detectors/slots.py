"""A detector of other events in the env's three detector slots: :class:`SlotDetector`.

The envs take a streaming detector whose ``classes_`` are HandOver's
(:data:`~handover_gym.detectors.DETECTOR_CLASSES`, ``collision``, ``grasp``, ``noise``: the
env's ``own_detector`` checks the names) and show its probabilities in that order in the
observation. A model trained for another env's events names them for what they are in its file
(Receive-v0's ``collision``, ``released``, ``noise``:
:data:`~handover_gym.detectors.receive_labels.RECEIVE_CLASSES`); :data:`SLOTS` says which
env slot each of its classes fills, one table, and :class:`SlotDetector` is that model as the
env sees it: ``classes_`` the slot names, ``event_classes`` the model's own, the probabilities
in slot order. :func:`~handover_gym.detectors.model_io.load_detector` returns one for such a
model (``"receive-wpt-rvm"``).

>>> slot_order(("collision", "noise", "released"))
(0, 2, 1)
"""

from __future__ import annotations

import dataclasses
from typing import Any

from . import DETECTOR_CLASSES
from .receive_labels import RECEIVE_CLASSES
from .spec import DetectorSpec
from .streaming import StreamingDetector

__all__ = ["SLOTS", "SlotDetector", "slot_order", "slotted_spec"]

#: Per model class list (in the env's slot order): the env slot (a HandOver class name) each
#: class fills. Receive's *released* is the event the robot answers (by retracting), in the
#: slot of HandOver's *grasp* (answered by letting go).
SLOTS: dict[tuple[str, ...], dict[str, str]] = {
    RECEIVE_CLASSES: dict(zip(RECEIVE_CLASSES, DETECTOR_CLASSES, strict=True)),
}


def _slot_classes(classes: tuple[str, ...]) -> tuple[str, ...]:
    """The slot order of a model's classes (any order): a key of :data:`SLOTS`."""
    for ordered in SLOTS:
        if sorted(ordered) == sorted(classes):
            return ordered
    known = [list(c) for c in SLOTS]
    raise ValueError(
        f"classes {list(classes)} fill no env detector slots: a detector needs "
        f"{list(DETECTOR_CLASSES)} or one of {known}"
    )


def slot_order(classes: tuple[str, ...]) -> tuple[int, ...]:
    """Indices into ``classes`` of the env slots' classes, in slot order (a permutation).

    Raises
    ------
    ValueError
        ``classes`` are not a class list of :data:`SLOTS` (in any order).
    """
    ordered = _slot_classes(tuple(classes))
    return tuple(classes.index(c) for c in ordered)


def slotted_spec(spec: DetectorSpec) -> DetectorSpec:
    """``spec`` with its classes (and their one-vs-rest problems) in the env's slot order.

    The probabilities are the same per class: each class's sigmoid is normalised over all
    (:meth:`~handover_gym.detectors.wavelet_plan.DetectorPlan.probabilities`), which does not
    depend on their order.
    """
    order = list(slot_order(spec.classes))
    if order == sorted(order):
        return spec
    return dataclasses.replace(
        spec,
        coef=spec.coef[order],
        intercept=spec.intercept[order],
        classes=tuple(spec.classes[i] for i in order),
    )


class SlotDetector(StreamingDetector):
    """A :class:`StreamingDetector` of a model whose classes fill the env's slots (:data:`SLOTS`).

    Parameters
    ----------
    spec : DetectorSpec
        Its classes a key of :data:`SLOTS`, in that order (:func:`slotted_spec`).
    *args, **kwargs
        As for :class:`StreamingDetector`.

    Attributes
    ----------
    classes_ : tuple of str
        The env slots (:data:`~handover_gym.detectors.DETECTOR_CLASSES`), which the env checks.
    event_classes : tuple of str
        What the model detects, slot by slot (``spec.classes``).
    slots : dict
        Model class -> env slot.

    Examples
    --------
    >>> from handover_gym.detectors.model_io import load_detector
    >>> det = load_detector("receive-wpt-rvm")
    >>> det.classes_, det.event_classes
    (('collision', 'grasp', 'noise'), ('collision', 'released', 'noise'))
    """

    def __init__(self, spec: DetectorSpec, *args: Any, **kwargs: Any) -> None:
        if spec.classes not in SLOTS:
            raise ValueError(
                f"a SlotDetector needs classes in slot order, one of {[list(c) for c in SLOTS]}; "
                f"got {list(spec.classes)} (slotted_spec orders them)"
            )
        super().__init__(spec, *args, **kwargs)
        self.event_classes: tuple[str, ...] = spec.classes
        self.slots = dict(SLOTS[spec.classes])
        self.classes_ = tuple(self.slots[c] for c in spec.classes)
