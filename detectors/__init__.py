"""Force-event detectors: WPT features, Fisher selection, RVM and baselines, streaming, models.

Public entry points (imported lazily, so ``import handover_gym.detectors`` stays cheap):

* :func:`load_detector` -- a :class:`StreamingDetector` from a bundled model name
  (``"wpt-rvm"``; Receive-v0's ``"receive-wpt-rvm"``, a :class:`SlotDetector`), a model file
  path, or a fitted pipeline;
* :func:`make_paper_detector` -- the LAAS paper's WPT + Fisher + RVM pipeline;
* :class:`RVMClassifier`, :class:`WPTFeatures`, :class:`FisherSelector`,
  :class:`StreamingDetector`, :class:`DetectorSpec`, :func:`save_detector`.

This package is the bottom layer with ``trajectories``: it imports nothing from the envs,
policies or evaluation (recording windows from the env lives in
:mod:`handover_gym.evaluation.detector_data`).
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = [
    "DETECTOR_CLASSES",
    "DetectorSpec",
    "FisherSelector",
    "RVMClassifier",
    "SlotDetector",
    "StreamingDetector",
    "WPTFeatures",
    "WindowStreamingDetector",
    "check_probability_vector",
    "load_detector",
    "make_paper_detector",
    "save_detector",
]

#: The classes every hand-over detector reports, in this order (the env's observation and
#: every model file use it; ``handover_gym.envs.spaces`` re-exports it).
DETECTOR_CLASSES: tuple[str, str, str] = ("collision", "grasp", "noise")

_WHERE = {
    "FisherSelector": "transformers",
    "WPTFeatures": "transformers",
    "RVMClassifier": "rvm",
    "StreamingDetector": "streaming",
    "SlotDetector": "slots",
    "DetectorSpec": "spec",
    "check_probability_vector": "spec",
    "load_detector": "model_io",
    "save_detector": "model_io",
    "make_paper_detector": "pipeline",
    "WindowStreamingDetector": "window_stream",
}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
