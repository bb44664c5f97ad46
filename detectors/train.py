"""Fit detectors on a window dataset and describe the model it makes.

Pure functions of a :class:`~handover_gym.detectors.dataset.WindowDataset`: :func:`fit_detector`
is the one fit of every detector on windows (one BLAS thread), used by the training path of
``handover-gym train-detector`` (:mod:`handover_gym.evaluation.detector_train`) for both its
protocols and by the in-loop comparison; :func:`fit_paper_model` and :func:`model_metadata` are
the paper protocol's fit and card (default: the bundled ``detectors/models/wpt-rvm.npz`` +
``.json``). The same seed and library versions give the same files byte for byte (no time
stamps in them).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from threadpoolctl import threadpool_limits

from .dataset import WindowDataset, data_hash
from .features import windows_to_channels
from .pipeline import PAPER_SETTINGS, make_paper_detector

__all__ = [
    "BUNDLED_STEM",
    "dataset_env_code_digest",
    "fit_detector",
    "fit_paper_model",
    "model_metadata",
]

#: Stem of the bundled model files.
BUNDLED_STEM = Path(__file__).resolve().parent / "models" / "wpt-rvm"
#: The key under which window datasets and model cards made before the env-code digest had one
#: name recorded it (the same 64-hex digest).
LEGACY_DIGEST_KEY = "env_source_sha256"


def dataset_env_code_digest(meta: Mapping[str, Any]) -> str | None:
    """The env-code digest a dataset's or card's metadata records (``env_code_digest``, or
    the older ``env_source_sha256`` of the committed files).

    >>> dataset_env_code_digest({"env_source_sha256": "ab"}), dataset_env_code_digest({})
    ('ab', None)
    """
    return meta.get("env_code_digest", meta.get(LEGACY_DIGEST_KEY))


def fit_detector(estimator: Any, train: WindowDataset) -> tuple[Any, float]:
    """Fit ``estimator`` on the training part of ``train`` with one BLAS thread (the fits are
    then the same on every machine's thread count); return (the estimator, seconds).

    Raises
    ------
    ValueError
        No training windows.
    """
    w, y = train.part("train")
    if len(y) == 0:
        raise ValueError("the dataset has no training windows")
    X = windows_to_channels(w)
    t = time.perf_counter()
    with threadpool_limits(limits=1):
        estimator.fit(X, y)
    return estimator, time.perf_counter() - t


def fit_paper_model(data: WindowDataset, **overrides: Any) -> tuple[Any, dict[str, Any]]:
    """Fit the paper pipeline on the training part (one BLAS thread); return (pipeline, summary).

    Parameters
    ----------
    data : WindowDataset
    **overrides
        Passed to :func:`make_paper_detector`.

    Returns
    -------
    pipeline : sklearn.pipeline.Pipeline
    summary : dict
        Test accuracy, counts, fit time, training data hash.

    Raises
    ------
    ValueError
        No training windows.
    """
    pipe, fit_s = fit_detector(make_paper_detector(**overrides), data)
    w_tr, y_tr = data.part("train")
    w_te, y_te = data.part("test")
    X_tr, X_te = windows_to_channels(w_tr), windows_to_channels(w_te)
    clf = pipe.named_steps["clf"]
    summary = {
        "n_train": len(y_tr),
        "n_test": len(y_te),
        "test_accuracy": float(pipe.score(X_te, y_te)) if len(y_te) else None,
        "train_accuracy": float(pipe.score(X_tr, y_tr)),
        "n_relevance_vectors": len(clf.relevance_vectors_),
        "rvm_converged": bool(clf.converged_),
        "fit_seconds": round(fit_s, 2),
        "training_data_sha256": data_hash(w_tr, y_tr),
    }
    return pipe, summary


def model_metadata(data: WindowDataset, summary: dict[str, Any], rebuild: str) -> dict[str, Any]:
    """Provenance stored in a model file: settings, dataset, scores, rebuild command.

    Parameters
    ----------
    data : WindowDataset
    summary : dict
        From :func:`fit_paper_model` (its fit time is left out: the file stays reproducible).
    rebuild : str
        The command that remakes the model from scratch.

    Returns
    -------
    dict
    """
    keys = ("source", "seed", "n_samples", "counts")
    return {
        "paper_settings": PAPER_SETTINGS,
        "dataset": {
            **{k: data.meta.get(k) for k in keys},
            "env_code_digest": dataset_env_code_digest(data.meta),
            "data_sha256": data_hash(data.windows, data.labels),
        },
        **{k: v for k, v in summary.items() if k != "fit_seconds"},
        "rebuild": rebuild,
    }
