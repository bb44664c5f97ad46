"""How sparse can the WPT-RVM be on the loop recordings? A study run from a checkout.

The target (``docs/reports/detector/sparsity.md``) is "the bundled model <= 15 relevance
vectors at >= 97 % held-out accuracy". This script measures whether that is reachable with
the LAAS family on the HandOver-v1 loop recordings the bundled ``wpt-rvm`` is trained on, by
sweeping what controls an RVM's sparsity:

* the feature set (E: 13 Fisher-selected relative energies, S: the level-5 low subband, L: the
  6 level features; :func:`~handover_gym.detectors.pipeline.make_paper_detector`);
* the scaling before the classifier (raw, as in the paper, or standardised);
* the kernel: RBF with ``gamma`` a multiple of the ``"scale"`` value (1 / (n_features *
  X.var()) of the classifier's input), or linear.

Every setting is fitted on the training windows ``handover-gym train-detector`` fits on
(:data:`~handover_gym.evaluation.detector_inloop.TRAIN_COUNTS` with
:data:`~handover_gym.evaluation.detector_inloop.CONTACT_NOISE`, sample seed = the loop seed) and
scored on the held-out windows the model card's ``test_accuracy`` is measured on
(:func:`~handover_gym.evaluation.detector_inloop.compare`: ``test_per_class`` windows per class
of the test episodes, sample seed + 1), through
:meth:`~handover_gym.detectors.recording.LoopDataset.windows`. The features of a set do not
depend on the scaling or the kernel, so they are computed once per set (the pipeline's
``features`` step fitted on the training windows) and the pipeline's ``scale`` and ``clf`` steps
are fitted per setting: the same operations as fitting the whole pipeline, which the script
checks on the bundled setting (raw E+S+L, ``gamma="scale"``: the card's relevance vectors and
accuracy) and on the other two card candidates.

Context: other classifiers on the same windows (the report's SVM and kNN baselines refitted
through :func:`~handover_gym.detectors.train.fit_detector`, plus kNN, RBF SVMs and a
random forest on cached features, the best of them chosen *on the held-out windows*: an
optimistic estimate of how separable these windows are under these labels at all), and where
the most accurate models err (true class, time from the grasp point or the impact, the
partner's load share).

Run from the repository root, on one core::

    OMP_NUM_THREADS=1 nice -n 19 python studies/rvm_sparsity.py \\
        --loop-dataset /tmp/td0/loopds --out docs/reports/detector/sparsity.md

Without ``--loop-dataset`` the recordings are made as ``train-detector`` makes them by default
(:data:`~handover_gym.evaluation.detector_train.LOOP_DEFAULTS`: 240 + 120 episodes, seed 0;
deterministic). A saved dataset is refused unless it was recorded by the current env code
(its ``env_code_digest`` equals :func:`~handover_gym.envs.provenance.env_code_digest`).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import inspect  # noqa: E402
import json  # noqa: E402
import shlex  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from collections.abc import Callable, Mapping, Sequence  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from datetime import UTC, datetime  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, Literal  # noqa: E402

import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402
from sklearn.ensemble import RandomForestClassifier  # noqa: E402
from sklearn.exceptions import ConvergenceWarning  # noqa: E402
from sklearn.neighbors import KNeighborsClassifier  # noqa: E402
from sklearn.pipeline import Pipeline  # noqa: E402
from sklearn.preprocessing import StandardScaler  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402
from tqdm import tqdm  # noqa: E402

from handover_gym.detectors import DETECTOR_CLASSES  # noqa: E402
from handover_gym.detectors.baselines import SVMDetector  # noqa: E402
from handover_gym.detectors.dataset import WindowDataset, data_hash  # noqa: E402
from handover_gym.detectors.decision_labels import HOP, SAMPLE_RATE_HZ, WINDOW  # noqa: E402
from handover_gym.detectors.features import windows_to_channels  # noqa: E402
from handover_gym.detectors.fileio import atomic_write, machine  # noqa: E402
from handover_gym.detectors.pipeline import make_paper_detector  # noqa: E402
from handover_gym.detectors.recording import LoopDataset  # noqa: E402
from handover_gym.detectors.rvm import RVMClassifier, resolve_gamma  # noqa: E402
from handover_gym.detectors.tables import DASH, markdown_table, pct, sec  # noqa: E402
from handover_gym.detectors.train import BUNDLED_STEM, fit_detector  # noqa: E402
from handover_gym.evaluation.detector_inloop import (  # noqa: E402
    BASELINES,
    CANDIDATES,
    CONTACT_NOISE,
    TRAIN_COUNTS,
    compare,
    held_out_window_count,
)
from handover_gym.evaluation.detector_train import LOOP_DEFAULTS, recordings  # noqa: E402

#: Feature sets swept: name -> :func:`make_paper_detector` arguments (the two card candidates'
#: own arguments for E+S and E+S+L).
FEATURE_SETS: dict[str, dict[str, Any]] = {
    "E": {"use_subband": False},
    "S": {"use_energy": False},
    "L": {"use_energy": False, "use_subband": False, "use_level": True},
    "E+L": {"use_subband": False, "use_level": True},
    "E+S": CANDIDATES["E+S (paper)"],
    "E+S+L": CANDIDATES["E+S+L"],
}
#: RBF widths swept, as multiples of the ``"scale"`` value of the classifier's input.
GAMMA_FACTORS: tuple[float, ...] = (0.03, 0.1, 0.3, 1.0, 3.0)
#: Scalings swept (the pipeline's ``scale`` argument; None = raw, as in the paper).
#: A scaling before the classifier (``make_paper_detector``'s ``scale``; None: raw).
Scaling = Literal["standard", "minmax"] | None
SCALINGS: tuple[Scaling, ...] = (None, "standard")
#: The card's rows this script must reproduce: candidate -> (feature set, scaling).
CARD_ROWS: dict[str, tuple[str, Scaling]] = {
    "E+S (paper)": ("E+S", None),
    "E+S+L": ("E+S+L", None),
    "E+S+L, standardised": ("E+S+L", "standard"),
}
#: Time between two decisions (ms).
HOP_MS = 1000.0 * HOP / SAMPLE_RATE_HZ
#: The target: at most this many relevance vectors at this held-out accuracy.
TARGET_VECTORS = 15
TARGET_ACCURACY = 0.97


@dataclass(frozen=True)
class Row:
    """One fitted setting and its held-out scores."""

    model: str
    features: str
    scaling: str
    kernel: str
    gamma: float | None
    gamma_factor: float | None
    n_vectors: int | None
    accuracy: float
    recall: dict[str, float]
    fit_cpu_s: float
    converged: bool
    predictions: NDArray[np.str_]


def load_or_record(path: str | None, seed: int, progress: bool) -> tuple[LoopDataset, str]:
    """The loop recordings (a digest-checked file, or recorded as ``train-detector`` does)."""
    t = time.perf_counter()
    data = recordings(path, seed=seed, progress=progress)  # train-detector's first stage
    if path:
        return data, f"loaded `{path}` in {time.perf_counter() - t:.1f} s"
    return data, (
        f"recorded ({LOOP_DEFAULTS['train_episodes']} + {LOOP_DEFAULTS['test_episodes']} "
        f"episodes, seed {seed}) in {time.perf_counter() - t:.1f} s"
    )


def draw_windows(data: LoopDataset, seed: int) -> tuple[WindowDataset, WindowDataset]:
    """The training windows of ``train-detector`` and the card's held-out windows.

    Both as :func:`~handover_gym.evaluation.detector_inloop.compare` draws them (called by
    ``train-detector`` with ``sample_seed`` = the loop seed and its default ``test_per_class``).
    """
    test_per_class = inspect.signature(compare).parameters["test_per_class"].default
    train = data.windows("train", per_class=TRAIN_COUNTS, rng=seed, contact_noise=CONTACT_NOISE)
    test = data.windows("test", per_class=held_out_window_count(data, test_per_class), rng=seed + 1)
    return train, test


def _recall(y: NDArray[np.str_], pred: NDArray[Any]) -> dict[str, float]:
    return {c: float(np.mean(pred[y == c] == c)) if np.any(y == c) else np.nan for c in y_classes()}


def y_classes() -> tuple[str, ...]:
    """Class order of the tables (the detectors' ``classes_``)."""
    return tuple(DETECTOR_CLASSES)


def _fit_timed(est: Any, X: NDArray[np.float64], y: NDArray[np.str_]) -> tuple[float, bool]:
    """Fit on one BLAS thread; (CPU s, converged)."""
    with warnings.catch_warnings(record=True) as caught, threadpool_limits(limits=1):
        warnings.simplefilter("always", ConvergenceWarning)
        t = time.process_time()
        est.fit(X, y)
        cpu = time.process_time() - t
    return cpu, not any(issubclass(w.category, ConvergenceWarning) for w in caught)


def _n_vectors(est: Any) -> int | None:
    clf = est[-1] if isinstance(est, Pipeline) else est
    if isinstance(clf, RVMClassifier):
        return len(clf.relevance_vectors_)
    if isinstance(clf, SVMDetector):
        return clf.n_support_vectors_
    return None


def _score(est: Any, X: NDArray[np.float64], y: NDArray[np.str_]) -> NDArray[np.str_]:
    with threadpool_limits(limits=1):
        return np.asarray(est.predict(X)).astype(str)


def sweep(
    train: WindowDataset,
    test: WindowDataset,
    *,
    feature_sets: Mapping[str, Mapping[str, Any]] = FEATURE_SETS,
    gamma_factors: Sequence[float] = GAMMA_FACTORS,
    scalings: Sequence[Scaling] = SCALINGS,
    linear: bool = True,
    progress: bool = True,
) -> tuple[list[Row], dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]]:
    """Fit every RVM setting; (rows, {feature set: (train features, test features)})."""
    X_tr, X_te = windows_to_channels(train.windows), windows_to_channels(test.windows)
    y_tr, y_te = train.labels, test.labels
    kernels: list[tuple[str, float | None]] = [("rbf", g) for g in gamma_factors]
    if linear:
        kernels.append(("linear", None))
    total = len(feature_sets) * len(scalings) * len(kernels)
    bar = tqdm(total=total, desc="RVM fits", unit="fit", disable=not progress or None)
    rows: list[Row] = []
    cached: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
    for fname, kw in feature_sets.items():
        features = make_paper_detector(**kw)[:1]
        with threadpool_limits(limits=1):
            F_tr = np.asarray(features.fit_transform(X_tr, y_tr), dtype=np.float64)
            F_te = np.asarray(features.transform(X_te), dtype=np.float64)
        cached[fname] = (F_tr, F_te)
        for scaling in scalings:
            head = make_paper_detector(**kw, scale=scaling)[1:2]
            g_scale = resolve_gamma("scale", np.asarray(head.fit_transform(F_tr), np.float64))
            for kernel, factor in kernels:
                bar.set_postfix_str(f"{fname} {scaling or 'raw'} {kernel} {factor or ''}")
                gamma = None if factor is None else factor * g_scale
                tail = make_paper_detector(
                    **kw,
                    scale=scaling,
                    classifier=RVMClassifier(kernel=kernel, gamma=gamma or "scale"),
                )[1:]
                cpu, ok = _fit_timed(tail, F_tr, y_tr)
                pred = _score(tail, F_te, y_te)
                rows.append(
                    _row(
                        "RVM",
                        tail,
                        pred,
                        y_te,
                        cpu,
                        converged=ok,
                        features=fname,
                        scaling=scaling or "raw",
                        kernel=kernel,
                        gamma=gamma,
                        gamma_factor=factor,
                    )
                )
                bar.update()
    bar.close()
    return rows, cached


def _context_models() -> dict[str, tuple[str, Callable[[], Any]]]:
    """Classifiers on cached features: name -> (feature set, factory)."""

    def std(clf: Any) -> Callable[[], Any]:
        return lambda: Pipeline([("scale", StandardScaler()), ("clf", clf)])

    out: dict[str, tuple[str, Callable[[], Any]]] = {}
    for fset in ("E+S", "E+S+L"):
        for k in (1, 5, 15):
            out[f"kNN k={k}, standardised ({fset})"] = (
                fset,
                std(KNeighborsClassifier(n_neighbors=k)),
            )
        for c in (1.0, 10.0, 100.0):
            out[f"SVM RBF C={c:g}, standardised ({fset})"] = (fset, std(SVMDetector(C=c)))
        out[f"random forest, 300 trees ({fset})"] = (
            fset,
            lambda: RandomForestClassifier(n_estimators=300, random_state=0, n_jobs=1),
        )
    return out


def context(
    train: WindowDataset,
    test: WindowDataset,
    cached: Mapping[str, tuple[NDArray[np.float64], NDArray[np.float64]]],
    progress: bool = True,
) -> list[Row]:
    """The report's baselines refitted on the windows, and a few more classifiers."""
    X_te = windows_to_channels(test.windows)
    rows: list[Row] = []
    extra = _context_models()
    bar = tqdm(total=len(BASELINES) + len(extra), desc="context", disable=not progress or None)
    for name, factory in BASELINES.items():
        t = time.process_time()
        est, _ = fit_detector(factory(), train)
        cpu = time.process_time() - t
        pred = _score(est, X_te, test.labels)
        rows.append(_row(f"{name} (report baseline)", est, pred, test.labels, cpu))
        bar.update()
    for name, (fset, factory) in extra.items():
        F_tr, F_te = cached[fset]
        est = factory()
        cpu, _ = _fit_timed(est, F_tr, train.labels)
        pred = _score(est, F_te, test.labels)
        rows.append(_row(name, est, pred, test.labels, cpu))
        bar.update()
    bar.close()
    return rows


def _row(
    name: str,
    est: Any,
    pred: NDArray[np.str_],
    y: NDArray[np.str_],
    cpu: float,
    *,
    converged: bool = True,
    features: str = "",
    scaling: str = "",
    kernel: str = "",
    gamma: float | None = None,
    gamma_factor: float | None = None,
) -> Row:
    """One table row: ``est``'s predictions ``pred`` of the held-out labels ``y``."""
    return Row(
        model=name,
        features=features,
        scaling=scaling,
        kernel=kernel,
        gamma=gamma,
        gamma_factor=gamma_factor,
        n_vectors=_n_vectors(est),
        accuracy=float(np.mean(pred == y)),
        recall=_recall(y, pred),
        fit_cpu_s=cpu,
        converged=converged,
        predictions=pred,
    )


# -- where the errors are ------------------------------------------------------------------------


def previous_labels(data: LoopDataset, windows: WindowDataset) -> NDArray[np.str_]:
    """The label of the decision before each window's (same episode, :data:`HOP` samples
    earlier: the two windows share ``WINDOW - HOP`` samples); ``""`` for an episode's first
    decision (or an ignored one)."""
    out = np.full(len(windows.labels), "", dtype="<U9")
    pairs = zip(windows.arrays["episode"], windows.arrays["decision"], strict=True)
    for k, (e, d) in enumerate(pairs):
        if int(d) > 0:
            out[k] = data.episodes[int(e)].labels[int(d) - 1]
    return out


def window_facts(data: LoopDataset, test: WindowDataset) -> dict[str, NDArray[Any]]:
    """Per held-out window: time from the grasp point ``t_grasp`` and from the latest impact
    (s; ``nan`` if none before / ever), whether it ends after the first contact, the partner's
    load share at its last sample, and the episode (seed, behaviour / obstacle, what the
    recording robot had done by then)."""
    n = len(test.labels)
    out: dict[str, NDArray[Any]] = {
        k: np.full(n, np.nan) for k in ("from_grasp_s", "from_impact_s", "share", "touched")
    }
    out["previous"] = previous_labels(data, test)
    out["seed"] = np.zeros(n, dtype=np.int64)
    out["kind"] = np.full(n, "", dtype=object)
    out["robot"] = np.full(n, "", dtype=object)
    for k, (e, d) in enumerate(zip(test.arrays["episode"], test.arrays["decision"], strict=True)):
        ep = data.episodes[int(e)]
        t = float(ep.decision_time[int(d)])
        tg = float(ep.events["t_grasp"])
        out["from_grasp_s"][k] = t - tg if np.isfinite(tg) else np.nan
        past = [t - float(c) for c in ep.events["collision_times"] if float(c) <= t]
        out["from_impact_s"][k] = min(past) if past else np.nan
        out["touched"][k] = float(t >= float(ep.truth["first_contact_time"]))
        period = len(ep.stream) // max(1, len(ep.actions))
        step = int(ep.decision_index[int(d)]) // max(1, period)
        out["share"][k] = float(ep.load_share[min(step, len(ep.load_share) - 1)])
        out["seed"][k] = ep.seed
        out["kind"][k] = f"{ep.scenario.get('behaviour')} / {ep.scenario.get('obstacle')}"
        done = [
            name
            for name, key in (("stopped", "stop_time"), ("retracting", "retract_time"))
            if ep.robot.get(key) is not None and float(ep.robot[key]) <= t
        ]
        out["robot"][k] = ", ".join(done) or "tracking"
    return out


def _confusion(y: NDArray[np.str_], pred: NDArray[np.str_]) -> list[str]:
    cls = y_classes()
    rows = [[a, *(int(np.sum((y == a) & (pred == b))) for b in cls)] for a in cls]
    return [markdown_table(["true \\ predicted", *cls], rows, compact_rule=True)]


def _q(x: NDArray[np.float64]) -> str:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return "–"
    lo, med, hi = np.percentile(x, [0, 50, 100])
    return f"median {med:.2f} (min {lo:.2f}, max {hi:.2f})"


def _f(x: float) -> str:
    return "–" if not np.isfinite(x) else f"{x:+.2f}"


def error_analysis(
    row: Row, y: NDArray[np.str_], facts: Mapping[str, NDArray[Any]], max_listed: int = 40
) -> list[str]:
    """Markdown lines: the confusion matrix of ``row``, a summary of its right and wrong
    windows per class, and its wrong windows one by one (at most ``max_listed``)."""
    pred = row.predictions
    wrong = pred != y
    lines = [f"**{_label(row)}**: {int(wrong.sum())} of {len(y)} windows wrong.", ""]
    lines += _confusion(y, pred)
    lines.append("")
    for cls in y_classes():
        for what, mask in (("wrong", (y == cls) & wrong), ("right", (y == cls) & ~wrong)):
            if not mask.any():
                continue
            eps = len(set(facts["seed"][mask].tolist()))
            lines.append(
                f"- {cls}, {what} ({int(mask.sum())} windows of {eps} episodes): after the grasp "
                f"point {_q(facts['from_grasp_s'][mask])} s; after the latest impact "
                f"{_q(facts['from_impact_s'][mask])} s; load share {_q(facts['share'][mask])}"
            )
    onset = facts["previous"] != y
    lines.append(
        f"- windows at their label's onset (the decision {HOP_MS:.0f} ms earlier is labelled "
        f"otherwise): {int(np.sum(wrong & onset))} of the {int(wrong.sum())} wrong ones, "
        f"{int(np.sum(~wrong & onset))} of the {int(np.sum(~wrong))} right ones"
    )
    idx = np.flatnonzero(wrong)
    if idx.size:
        order = sorted(idx.tolist(), key=lambda i: (y[i], pred[i], int(facts["seed"][i])))
        header = ["true", "predicted", "previous decision's label", "episode seed"]
        header += ["behaviour / obstacle", "robot", "after grasp point (s)", "after impact (s)"]
        rows = [
            [
                y[i],
                pred[i],
                facts["previous"][i] or DASH,
                int(facts["seed"][i]),
                facts["kind"][i],
                facts["robot"][i],
                _f(facts["from_grasp_s"][i]),
                _f(facts["from_impact_s"][i]),
                f"{facts['share'][i]:.2f}",
            ]
            for i in order[:max_listed]
        ]
        lines += ["", markdown_table([*header, "load share"], rows)]
        if idx.size > max_listed:
            lines.append(f"\n({idx.size - max_listed} more not listed)")
    lines.append("")
    return lines


def onset_summary(
    prev_train: NDArray[np.str_],
    y_train: NDArray[np.str_],
    prev_test: NDArray[np.str_],
    y_test: NDArray[np.str_],
) -> list[str]:
    """Markdown lines: how many windows sit at their label's onset, per class and part."""

    def part(prev: NDArray[np.str_], y: NDArray[np.str_]) -> str:
        return ", ".join(
            f"{int(np.sum((y == c) & (prev != c)))} of {int(np.sum(y == c))} {c}"
            for c in y_classes()
        )

    return [
        f"Windows at their label's onset (the decision {HOP_MS:.0f} ms before is labelled "
        f"otherwise, yet the two windows share {WINDOW - HOP} of their {WINDOW} samples): held-out "
        f"{part(prev_test, y_test)}; training {part(prev_train, y_train)}.",
    ]


# -- the report ----------------------------------------------------------------------------------


def _label(row: Row) -> str:
    if row.model != "RVM":
        return row.model
    k = "linear" if row.kernel == "linear" else f"RBF x{row.gamma_factor:g}"
    return f"RVM {row.features}, {row.scaling}, {k}"


_pct = pct


def _table(rows: Sequence[Row]) -> list[str]:
    header = ["features", "scaling", "kernel", "gamma", "vectors", "held-out acc. %"]
    header += ["recall collision / grasp / noise %", "fit (CPU s)", "converged"]
    cells = [
        [
            r.features,
            r.scaling,
            "linear" if r.kernel == "linear" else f"RBF x{r.gamma_factor:g}",
            DASH if r.gamma is None else f"{r.gamma:.3g}",
            r.n_vectors,
            _pct(r.accuracy),
            " / ".join(_pct(r.recall[c]) for c in y_classes()),
            sec(r.fit_cpu_s, 2),
            "yes" if r.converged else "**no**",
        ]
        for r in rows
    ]
    return [markdown_table(header, cells)]


def _context_table(rows: Sequence[Row]) -> list[str]:
    header = ["classifier", "vectors", "held-out acc. %", "recall collision / grasp / noise %"]
    cells = [
        [
            r.model,
            DASH if r.n_vectors is None else r.n_vectors,
            _pct(r.accuracy),
            " / ".join(_pct(r.recall[c]) for c in y_classes()),
            sec(r.fit_cpu_s, 2),
        ]
        for r in rows
    ]
    return [markdown_table([*header, "fit (CPU s)"], cells)]


def reproduction(rows: Sequence[Row], card: Mapping[str, Any], train: WindowDataset) -> list[str]:
    """Lines comparing the swept card settings with the bundled model's card."""
    meta = card.get("metadata", {})
    sel = meta.get("selection", {})
    lines = []
    sha = data_hash(train.windows, train.labels)
    card_sha = meta.get("dataset", {}).get("training_data_sha256")
    lines.append(
        f"- training windows: {len(train.labels)}, sha256 `{sha[:16]}...` "
        f"({'the same as' if sha == card_sha else '**not** the same as'} the bundled card's "
        f"`{str(card_sha)[:16]}...`)"
    )
    for cand, (fset, scaling) in CARD_ROWS.items():
        mine = next(
            r
            for r in rows
            if r.features == fset
            and r.scaling == (scaling or "raw")
            and r.kernel == "rbf"
            and r.gamma_factor == 1.0
        )
        ref = sel.get(cand, {})
        same = mine.n_vectors == ref.get("n_relevance_vectors") and np.isclose(
            mine.accuracy, ref.get("window_accuracy", np.nan)
        )
        lines.append(
            f"- {cand}: here {mine.n_vectors} vectors, {_pct(mine.accuracy)} %; card "
            f"{ref.get('n_relevance_vectors')} vectors, {_pct(ref.get('window_accuracy', np.nan))} "
            f"% ({'reproduced' if same else '**not reproduced**'})"
        )
    bundled = meta.get("variant")
    lines.append(
        f"- bundled variant `{bundled}`: card {card.get('n_relevance_vectors')} vectors, "
        f"test_accuracy {_pct(meta.get('test_accuracy', np.nan))} % on "
        f"{meta.get('n_test_windows')} windows"
    )
    return lines


def _pareto(rows: Sequence[Row]) -> list[Row]:
    """Settings no other setting beats on both vectors (fewer or equal) and accuracy."""
    out: list[Row] = []
    for r in sorted(rows, key=lambda r: (r.n_vectors or 0, -r.accuracy)):
        if not out or r.accuracy > out[-1].accuracy:
            out.append(r)
    return out


def conclusion(rvm: Sequence[Row], ctx: Sequence[Row], n_test: int) -> list[str]:
    """The computed conclusion (markdown bullet lines)."""
    lines = []
    best = max(rvm, key=lambda r: (r.accuracy, -(r.n_vectors or 0)))
    lines.append(
        f"- most accurate RVM: {_label(best)}, {_pct(best.accuracy)} % with {best.n_vectors} "
        "vectors"
    )
    for thr in (TARGET_ACCURACY, 0.90, 0.85, 0.80):
        ok = [r for r in rvm if r.accuracy >= thr - 1e-12]
        if ok:
            s = min(ok, key=lambda r: (r.n_vectors or 0, -r.accuracy))
            lines.append(
                f"- sparsest RVM at >= {100 * thr:.0f} %: {s.n_vectors} vectors "
                f"({_label(s)}, {_pct(s.accuracy)} %)"
            )
        else:
            lines.append(f"- sparsest RVM at >= {100 * thr:.0f} %: none reaches it")
    small = [r for r in rvm if (r.n_vectors or 0) <= TARGET_VECTORS]
    if small:
        s = max(small, key=lambda r: r.accuracy)
        lines.append(
            f"- most accurate RVM with <= {TARGET_VECTORS} vectors: {_label(s)}, "
            f"{_pct(s.accuracy)} % with {s.n_vectors}"
        )
    else:
        lines.append(f"- no RVM setting keeps <= {TARGET_VECTORS} vectors")
    hit = [r for r in rvm if (r.n_vectors or 0) <= TARGET_VECTORS and r.accuracy >= TARGET_ACCURACY]
    max_wrong = int(np.floor((1 - TARGET_ACCURACY) * n_test + 1e-9))
    lines.append(
        f"- **target (<= {TARGET_VECTORS} vectors at >= {100 * TARGET_ACCURACY:.0f} %, i.e. at "
        f"most {max_wrong} of {n_test} windows wrong): "
        + (
            f"reached by {len(hit)} setting(s): " + "; ".join(_label(r) for r in hit)
            if hit
            else "not reached by any setting"
        )
        + "**"
    )
    top = max(ctx, key=lambda r: r.accuracy)
    lines.append(
        f"- most accurate classifier of any kind here: {top.model}, {_pct(top.accuracy)} % "
        f"({round((1 - top.accuracy) * n_test)} windows wrong; chosen on these held-out "
        "windows, so optimistic)"
    )
    lines.append(
        "- Pareto front (vectors, accuracy %): "
        + ", ".join(f"{r.n_vectors} / {_pct(r.accuracy)}" for r in _pareto(rvm))
    )
    return lines


def report(
    *,
    command: str,
    dataset_note: str,
    data: LoopDataset,
    train: WindowDataset,
    test: WindowDataset,
    rvm: Sequence[Row],
    ctx: Sequence[Row],
    card: Mapping[str, Any],
    wall_s: float,
    started: str,
) -> str:
    """The whole markdown report."""
    m = machine()
    y = test.labels
    facts = window_facts(data, test)
    counts = ", ".join(
        f"{int(np.sum(y == c))} {c} from {len(set(facts['seed'][y == c].tolist()))} episodes"
        for c in y_classes()
    )
    train_counts = ", ".join(f"{n} {c}" for c, n in TRAIN_COUNTS.items())
    n_test_eps = sum(ep.part == "test" for ep in data.episodes)
    best_rvm = max(rvm, key=lambda r: (r.accuracy, -(r.n_vectors or 0)))
    best_ctx = max(ctx, key=lambda r: r.accuracy)
    lines = [
        "# WPT-RVM sparsity on the loop recordings",
        "",
        f"Command: `{command}`  ",
        f"Started {started}; wall time {wall_s:.0f} s; machine: {m['cpu']}, nproc "
        f"{m['nproc']}, load average (1 min) {m['load_avg_1min']} at the end.  ",
        f"Recordings: {dataset_note}; env code `{str(data.meta.get('env_code_digest'))[:16]}...` "
        "(the current one).",
        "",
        f"Training windows: `train-detector`'s ({train_counts}, {CONTACT_NOISE} of the noise "
        "ones after the first contact); held-out windows: the card's `test_accuracy` windows "
        f"({len(y)}: {counts}, of the {n_test_eps} held-out episodes). "
        "Fit times are CPU seconds on one BLAS thread. gamma: RBF width, `xF` = F times the "
        "`scale` value 1 / (n_features * X.var()) of the classifier's input.",
        "",
        "## Reproduction of the card",
        "",
        *reproduction(rvm, card, train),
        "",
        "## Conclusion",
        "",
        *conclusion(rvm, ctx, len(y)),
        "",
        "## RVM settings",
        "",
        *_table(rvm),
        "",
        "## Other classifiers on the same windows (context: how separable are they?)",
        "",
        *_context_table(ctx),
        "",
        "## Where the most accurate models err",
        "",
        "Times: from the window's last sample to the grasp point `t_grasp` (later of the secure "
        "grasp and the partner carrying 50 % of the weight; negative: before it) or back to the "
        "latest impact; load share at the window's last sample.",
        "",
        *onset_summary(previous_labels(data, train), train.labels, facts["previous"], y),
        "",
        *error_analysis(best_rvm, y, facts),
        *error_analysis(best_ctx, y, facts),
    ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--loop-dataset", help="saved loop recordings (train-detector's defaults)")
    parser.add_argument(
        "--loop-seed",
        type=int,
        default=LOOP_DEFAULTS["seed"],
        help="seed of the recordings and of the window sample (train-detector's --loop-seed)",
    )
    parser.add_argument(
        "--gammas",
        type=float,
        nargs="+",
        default=list(GAMMA_FACTORS),
        metavar="F",
        help="RBF widths as multiples of the 'scale' value",
    )
    parser.add_argument("--no-linear", action="store_true", help="skip the linear kernel")
    parser.add_argument(
        "--features",
        nargs="+",
        choices=list(FEATURE_SETS),
        default=list(FEATURE_SETS),
        help="feature sets to sweep (E+S and E+S+L are always kept: the card rows)",
    )
    parser.add_argument("--out", help="also write the report here (atomically)")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(list(argv) if argv is not None else None)
    if any(not g > 0 for g in args.gammas):
        parser.error(f"--gammas must be positive, got {args.gammas}")
    gammas = sorted(set(args.gammas) | {1.0})
    fsets = {n: FEATURE_SETS[n] for n in FEATURE_SETS if n in {*args.features, "E+S", "E+S+L"}}
    started = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    t0 = time.perf_counter()
    progress = not args.no_progress
    try:
        data, note = load_or_record(args.loop_dataset, args.loop_seed, progress)
    except (ValueError, OSError) as exc:
        print(f"rvm_sparsity: {exc}", file=sys.stderr)
        return 2
    train, test = draw_windows(data, args.loop_seed)
    rvm, cached = sweep(
        train,
        test,
        feature_sets=fsets,
        gamma_factors=gammas,
        linear=not args.no_linear,
        progress=progress,
    )
    ctx = context(train, test, cached, progress=progress)
    card = json.loads(BUNDLED_STEM.with_suffix(".json").read_text())
    niceness = os.nice(0)
    command = shlex.join(
        [
            f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}",
            *(["nice", "-n", str(niceness)] if niceness else []),
            "python",
            "studies/rvm_sparsity.py",
            *(sys.argv[1:] if argv is None else argv),
        ]
    )
    text = report(
        command=command,
        dataset_note=note,
        data=data,
        train=train,
        test=test,
        rvm=rvm,
        ctx=ctx,
        card=card,
        wall_s=time.perf_counter() - t0,
        started=started,
    )
    print(text)
    if args.out:
        atomic_write(Path(args.out), (text + "\n").encode())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
