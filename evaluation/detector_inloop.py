"""The detector where it acts: in-loop scores of the WPT family and its baselines on HandOver-v1.

The study that chooses the bundled detector, on recordings made by
:mod:`handover_gym.evaluation.detector_loop` (every decision window of seeded HandOver-v1
episodes, labelled from the ground truth, split by scenario seed):

* **candidates** of the LAAS family (:data:`CANDIDATES`): the paper's features (13
  Fisher-selected relative energies + the level-5 low subband, E + S) and the same with the
  window's *level* features added (E + S + L: the low subband's range and signed change in
  newtons and the window's standard deviation, per signal), each fitted with our RVM on a
  class-balanced sample of training windows;
* **per-decision scores** (:func:`decision_scores`): precision and recall of each class over
  every decision of the held-out episodes, the detector replayed in the stream exactly as the
  env runs it;
* **trigger outcomes** (:func:`trigger_scores`): the detector-trigger policy (the LAAS robot)
  driven by each detector on held-out seeded HandOver-v1 episodes (seeds
  :data:`TRIGGER_SEEDS`, outside every bundled suite), scored with the benchmark's metrics
  against the selection targets (:data:`TRIGGER_TARGETS`);
* **baselines** with the same features and training windows: an RBF SVM with Platt
  probabilities (the paper's Table 2 comparison), kNN, and the force threshold on the raw
  load change.

The bundled ``wpt-rvm`` is the candidate that meets most trigger targets on the held-out
episodes, ties broken by the per-decision macro recall (:func:`choose`); the rule and the table
it was chosen from go into its model card.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from sklearn.metrics import precision_recall_fscore_support
from sklearn.neighbors import KNeighborsClassifier
from sklearn.pipeline import Pipeline
from threadpoolctl import threadpool_limits

import handover_gym.envs  # noqa: F401  (registers the ids)
from handover_gym.detectors.baselines import ForceThresholdDetector, SVMDetector
from handover_gym.detectors.features import windows_to_channels
from handover_gym.detectors.pipeline import make_paper_detector
from handover_gym.detectors.recording import LoopDataset
from handover_gym.detectors.replay import replay
from handover_gym.detectors.rvm import RVMClassifier
from handover_gym.detectors.streaming import StreamingDetector
from handover_gym.detectors.tables import DASH, markdown_table, pct, sec
from handover_gym.detectors.train import fit_detector
from handover_gym.detectors.window_stream import WindowStreamingDetector
from handover_gym.evaluation import targets
from handover_gym.evaluation.detector_loop import LOOP_ENV_ID
from handover_gym.evaluation.metrics import EpisodeResult, summarise
from handover_gym.evaluation.runner import run_episode
from handover_gym.evaluation.seeds import seed_range
from handover_gym.evaluation.targets import DETECTOR_SELECTION, Target
from handover_gym.policies.scripted import DetectorTriggerPolicy

__all__ = [
    "BASELINES",
    "CANDIDATES",
    "CONTACT_NOISE",
    "SELECTION_POLICY",
    "TRAIN_COUNTS",
    "TRIGGER_SEEDS",
    "TRIGGER_TARGETS",
    "as_streaming",
    "choose",
    "decision_scores",
    "score_in_loop",
    "trigger_scores",
]

#: The WPT-RVM candidates: name -> :func:`make_paper_detector` arguments.
CANDIDATES: dict[str, dict[str, Any]] = {
    "E+S (paper)": {},
    "E+S+L": {"use_level": True},
    "E+S+L, standardised": {"use_level": True, "scale": "standard"},
}
#: Baselines on the same windows: name -> factory of an unfitted estimator.
BASELINES: dict[str, Callable[[], Any]] = {
    # hard decisions (one-hot): scikit-learn 1.9 deprecates SVC(probability=True)
    "SVM (E+S+L)": lambda: make_paper_detector(use_level=True, classifier=SVMDetector()),
    "kNN (E+S+L)": lambda: make_paper_detector(
        use_level=True,
        scale="standard",
        classifier=KNeighborsClassifier(n_neighbors=5),
    ),
    "force threshold": lambda: ForceThresholdDetector(),
}
#: Training windows per class drawn from the training episodes: the paper's 213 per event
#: class, and more noise, most of it from after the first contact (:data:`CONTACT_NOISE`): in
#: the loop nine decisions in ten are noise, and the ones that matter are the partner's touch,
#: weak grasps and the end of a bump, which a sample of all noise decisions (mostly free
#: motion) hardly contains.
TRAIN_COUNTS: dict[str, int] = {"collision": 213, "grasp": 213, "noise": 900}
#: Noise windows (of ``TRAIN_COUNTS["noise"]``) drawn from decisions after the first contact.
CONTACT_NOISE = 600
#: Seeds of the held-out trigger episodes (the env's whole sampler): the ``selection`` block
#: of :data:`~handover_gym.evaluation.seeds.SEED_RANGES`, apart from every suite, study and
#: training set.
TRIGGER_SEEDS = seed_range("selection").seeds
#: Detector-trigger arguments the detectors are compared and chosen with: the paper's rule,
#: without the policy's load-share gate, so the detector's own calls decide (the gate holds
#: every detector's early releases alike and would hide their differences), and with the
#: grasp threshold 0.8 the bundled detector was chosen with (the policy's default grasp
#: threshold, 0.6, was chosen later, with the gate, for the bundled detector).
SELECTION_POLICY: dict[str, Any] = {"load_share": None, "threshold": 0.8}
#: What a detector is chosen with in the loop (fractions, s): the one table of
#: :mod:`handover_gym.evaluation.targets`, by in-loop score name.
TRIGGER_TARGETS: dict[str, Target] = {t.metric: t for t in DETECTOR_SELECTION}


def _is_rvm_pipeline(estimator: Any) -> bool:
    return isinstance(estimator, Pipeline) and isinstance(
        estimator.named_steps.get("clf"), RVMClassifier
    )


def as_streaming(estimator: Any) -> Any:
    """The streaming detector of a fitted estimator: the compiled WPT-RVM plan for an RVM
    pipeline, the generic window wrapper for anything else."""
    if _is_rvm_pipeline(estimator):
        return StreamingDetector.from_pipeline(estimator)
    return WindowStreamingDetector(estimator)


def decision_scores(data: LoopDataset, detector: Any, part: str = "test") -> dict[str, Any]:
    """Per-decision precision, recall, F1 and support of each class on ``part``'s episodes.

    Parameters
    ----------
    data : LoopDataset
    detector : streaming detector
    part : {"train", "test"}

    Returns
    -------
    dict
        ``per_class`` {class: {precision, recall, f1, support}}, ``macro_recall``,
        ``n_decisions``, ``confusion`` (rows true, columns predicted, ``data.classes`` order).
    """
    res = replay(data, detector, part=part)
    y_true, y_pred = np.asarray(res.y_true), np.asarray(res.y_pred)
    labels = list(data.classes)
    p, r, f, s = precision_recall_fscore_support(y_true, y_pred, labels=labels, zero_division=0.0)
    confusion = [[int(np.sum((y_true == a) & (y_pred == b))) for b in labels] for a in labels]
    return {
        "per_class": {
            c: {
                "precision": float(p[i]),
                "recall": float(r[i]),
                "f1": float(f[i]),
                "support": int(s[i]),
            }
            for i, c in enumerate(labels)
        },
        "macro_recall": float(np.mean(r)),
        "n_decisions": len(y_true),
        "confusion": confusion,
    }


def _trigger_summary(rows: Sequence[EpisodeResult]) -> dict[str, Any]:
    s = summarise(rows)
    # Firm grasps with no obstacle placed, as the committed detector report counted them;
    # the benchmark's metrics.clear_firm_grasps counts those with no obstacle hit. Move to
    # it when the detector report is next regenerated (its figures would move).
    firm = [r for r in rows if r.behaviour == "firm_grasp" and r.scenario.get("obstacle") == "none"]
    handed = sum(r.outcome == "handed_over" for r in firm)
    delay = s.release_delay_from_contact
    out: dict[str, Any] = {
        "n": s.n,
        "success": s.success.rate,
        "firm_obstacle_free": len(firm),
        "firm_handed_over": handed / len(firm) if firm else float("nan"),
        "false_positive_release": s.false_positive_release.rate,
        "false_negative": s.false_negative.rate,
        "median_delay_from_contact_s": delay.median if delay.n else float("nan"),
        "collision_stopped": s.collision_stopped.rate,
        "n_collisions": s.collision_stopped.n,
        "outcomes": dict(s.outcomes),
    }
    out["targets_met"] = {k: meets(k, float(out[k])) for k in TRIGGER_TARGETS}
    return out


def meets(key: str, value: float) -> bool:
    """Whether ``value`` meets the selection target ``key`` (NaN never does)."""
    return targets.meets(TRIGGER_TARGETS[key], value)


def trigger_scores(
    detector: Any,
    seeds: Iterable[int],
    *,
    policy_kwargs: Mapping[str, Any] | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    progress: bool = False,
    desc: str = "trigger",
) -> dict[str, Any]:
    """Outcomes of the detector-trigger policy driven by ``detector`` on seeded v1 episodes.

    Parameters
    ----------
    detector : streaming detector
        Copied by the env (never shared).
    seeds : iterable of int
        ``reset`` seeds (the env's whole sampler unless ``env_kwargs`` narrows it).
    policy_kwargs : mapping, optional
        :class:`DetectorTriggerPolicy` arguments (its defaults otherwise).
    env_kwargs : mapping, optional
        Further HandOver-v1 arguments.
    progress : bool, default False
    desc : str
        Progress-bar label.

    Returns
    -------
    dict
        Success, obstacle-free firm grasps handed over, false-positive and false-negative
        rates, median release delay from first contact, collisions stopped, outcomes and
        ``targets_met``; ``rows`` holds the episode results.
    """
    from tqdm import tqdm

    seeds = [int(s) for s in seeds]
    env = gym.make(LOOP_ENV_ID, detector=detector, **dict(env_kwargs or {}))
    policy = DetectorTriggerPolicy(**dict(policy_kwargs or {}))
    rows = []
    try:
        for i, seed in enumerate(tqdm(seeds, desc=desc, disable=not progress or None)):
            rows.append(run_episode(env, policy, seed, episode_index=i))
    finally:
        env.close()
    out = _trigger_summary(rows)
    out["rows"] = rows
    return out


def choose(table: Mapping[str, Mapping[str, Any]]) -> str:
    """The candidate that meets most trigger targets; ties: fewer false-positive releases (a
    dropped object is the costly error), then the shorter median delay, then the higher
    per-decision macro recall."""

    def key(name: str) -> tuple[float, ...]:
        row = table[name]
        trig = row["trigger"]
        delay = trig["median_delay_from_contact_s"]
        return (
            -sum(trig["targets_met"].values()),
            trig["false_positive_release"],
            delay if np.isfinite(delay) else np.inf,
            -row["decisions"]["macro_recall"],
        )

    if not table:
        raise ValueError("no candidates to choose from")
    return min(table, key=key)


def compare(
    data: LoopDataset,
    estimators: Mapping[str, Any],
    *,
    per_class: int | Mapping[str, int] | None,
    trigger_seeds: Sequence[int],
    contact_noise: int | None = None,
    policy_kwargs: Mapping[str, Any] | None = None,
    sample_seed: int = 0,
    test_per_class: int = 80,
    env_kwargs: Mapping[str, Any] | None = None,
    progress: bool = True,
) -> dict[str, dict[str, Any]]:
    """Fit each estimator on the same balanced training windows, then score it in the loop.

    Parameters
    ----------
    data : LoopDataset
        In-loop recordings (train and test episodes).
    estimators : mapping of str to estimator
        Unfitted estimators on :func:`windows_to_channels` rows.
    per_class : int, mapping of str to int, or None
        Training windows per class (sampled without replacement; None: all).
    contact_noise : int, optional
        Of the noise windows, this many from after the first contact
        (:meth:`LoopDataset.windows`).
    trigger_seeds : sequence of int
        Held-out seeds of the trigger episodes.
    policy_kwargs : mapping, optional
        Detector-trigger policy arguments (default :data:`SELECTION_POLICY`).
    sample_seed : int, default 0
        Seed of the training-window sample.
    test_per_class : int, default 80
        Held-out windows per class for the window accuracy (the paper's 80, or fewer when a
        class has fewer labelled decisions in the held-out episodes).
    env_kwargs : mapping, optional
        Further HandOver-v1 arguments of the trigger episodes.
    progress : bool, default True

    Returns
    -------
    dict
        name -> {"estimator", "fit_seconds", "n_train", "window_accuracy" (held-out windows
        of the test episodes, balanced like the training sample), "decisions"
        (:func:`decision_scores`), "trigger" (:func:`trigger_scores` without rows),
        "n_vectors" (relevance / support vectors when the classifier has them)}.
    """
    train = data.windows("train", per_class=per_class, rng=sample_seed, contact_noise=contact_noise)
    fitted = {name: fit_detector(est, train) for name, est in estimators.items()}
    return score_in_loop(
        data,
        fitted,
        n_train=len(train.labels),
        trigger_seeds=trigger_seeds,
        policy_kwargs=policy_kwargs,
        sample_seed=sample_seed,
        test_per_class=test_per_class,
        env_kwargs=env_kwargs,
        progress=progress,
    )


def score_in_loop(
    data: LoopDataset,
    fitted: Mapping[str, tuple[Any, float]],
    *,
    n_train: int,
    trigger_seeds: Sequence[int],
    policy_kwargs: Mapping[str, Any] | None = None,
    sample_seed: int = 0,
    test_per_class: int = 80,
    env_kwargs: Mapping[str, Any] | None = None,
    progress: bool = True,
) -> dict[str, dict[str, Any]]:
    """Score fitted estimators: held-out window accuracy, per-decision scores and trigger
    outcomes (:func:`compare`'s table; ``fitted`` maps names to (estimator, fit seconds),
    ``n_train`` is the training windows' count, the other arguments are :func:`compare`'s)."""
    policy_kwargs = SELECTION_POLICY if policy_kwargs is None else policy_kwargs
    test = data.windows(
        "test", per_class=held_out_window_count(data, test_per_class), rng=sample_seed + 1
    )
    X_te = windows_to_channels(test.windows)
    out: dict[str, dict[str, Any]] = {}
    for name, (est, fit_s) in fitted.items():
        with threadpool_limits(limits=1):
            acc = float(np.mean(est.predict(X_te) == test.labels))
        det = as_streaming(est)
        trig = trigger_scores(
            det,
            trigger_seeds,
            policy_kwargs=policy_kwargs,
            env_kwargs=env_kwargs,
            progress=progress,
            desc=name,
        )
        rows = trig.pop("rows")
        out[name] = {
            "estimator": est,
            "fit_seconds": fit_s,
            "n_train": n_train,
            "window_accuracy": acc,
            "n_test_windows": len(test.labels),
            "decisions": decision_scores(data, det, "test"),
            "trigger": trig,
            "trigger_rows": rows,
            "n_vectors": _n_vectors(est),
        }
    return out


def held_out_window_count(data: LoopDataset, wanted: int) -> int:
    """``wanted``, or the smallest class count of the held-out decisions if below it."""
    labels = np.concatenate([ep.labels for ep in data.episodes if ep.part == "test"])
    return int(min([wanted, *(int(np.sum(labels == c)) for c in data.classes)]))


def _n_vectors(estimator: Any) -> int | None:
    clf = estimator.named_steps.get("clf") if isinstance(estimator, Pipeline) else estimator
    if isinstance(clf, RVMClassifier):
        return len(clf.relevance_vectors_)
    if isinstance(clf, SVMDetector):
        return clf.n_support_vectors_
    return None


def _mark(trig: Mapping[str, Any], key: str) -> str:
    return "met" if trig["targets_met"][key] else "**not met**"


def markdown(
    table: Mapping[str, Mapping[str, Any]],
    *,
    chosen: str | None,
    meta: Mapping[str, Any],
) -> str:
    """The in-loop section of the detector report (markdown).

    Parameters
    ----------
    table : mapping
        :func:`compare`'s result (candidates and baselines).
    chosen : str or None
        The bundled candidate's name (marked), if any.
    meta : mapping
        ``command``, ``n_train_episodes``, ``n_test_episodes``, ``n_trigger``, ``per_class``,
        ``trigger_seeds`` (first, last), label constants, ``policy`` arguments (text), and
        optionally ``extra_trigger_rows`` {label: :func:`trigger_scores` summary} for rows of
        the trigger table only (the bundled file with the policy's defaults).
    """
    lines = [
        *_inloop_intro(meta),
        _decision_table(table, chosen),
        *_trigger_lines(table, chosen, meta),
    ]
    if chosen is not None:
        lines += [
            "",
            f"Bundled `wpt-rvm`: **{chosen}** (`detector_inloop.choose`: most trigger targets "
            "met, then fewer false-positive releases, then the shorter median delay, then the "
            "higher per-decision macro recall; on the held-out recordings and trigger seeds, "
            "never on a suite).",
        ]
    lines += ["", f"Made by `{meta['command']}`.", ""]
    return "\n".join(lines)


def _inloop_intro(meta: Mapping[str, Any]) -> list[str]:
    """The recordings and their labels, up to the per-decision table's heading."""
    return [
        "## In the loop: HandOver-v1",
        "",
        f"Recordings: {meta['n_train_episodes']} training and {meta['n_test_episodes']} "
        "held-out episodes of HandOver-v1 recorded in the streaming loop "
        "(`evaluation/detector_loop.py`: every 50 Hz decision window labelled from the ground "
        f"truth: *grasp* from the later of the secure grasp and the partner carrying "
        f"{100 * meta['grasp_share']:.0f} % of the weight, *collision* for "
        f"{meta['collision_hold']:.2f} s after an impact, *noise* otherwise; the robot tracks, "
        "stops and retracts; sensor noise, bias and partner timing and force randomised; split "
        "by scenario seed). Every detector is fitted on the same training windows: "
        + ", ".join(f"{n} {c}" for c, n in meta["per_class"].items())
        + f" ({meta['contact_noise']} of the noise ones from after the first contact).",
        "",
        "### Per-decision scores on the held-out episodes",
        "",
    ]


def _decision_table(table: Mapping[str, Mapping[str, Any]], chosen: str | None) -> str:
    """Each detector's per-decision precision and recall on the held-out episodes."""
    header = ["detector", "windows acc. %", "decisions", "grasp P / R %", "collision P / R %"]
    rows = []
    for name, row in table.items():
        d = row["decisions"]["per_class"]
        rows.append(
            [
                f"**{name}** (bundled)" if name == chosen else name,
                pct(row["window_accuracy"]),
                row["decisions"]["n_decisions"],
                *(
                    f"{pct(d[c]['precision'])} / {pct(d[c]['recall'])}"
                    for c in ("grasp", "collision", "noise")
                ),
                DASH if row["n_vectors"] is None else row["n_vectors"],
                sec(row["fit_seconds"], 2),
            ]
        )
    return markdown_table([*header, "noise P / R %", "vectors", "fit (s)"], rows)


def _trigger_lines(
    table: Mapping[str, Mapping[str, Any]], chosen: str | None, meta: Mapping[str, Any]
) -> list[str]:
    """The detector-trigger policy with each detector (and the extra rows) against the
    targets."""
    first, last = meta["trigger_seeds"]
    lines = [
        "",
        "### The detector-trigger policy with each detector",
        "",
        f"{meta['n_trigger']} held-out HandOver-v1 episodes (seeds {first}-{last}, the env's "
        f"whole sampler, outside every suite); policy `detector-trigger` "
        f"{meta.get('policy') or '(defaults)'}. Targets (`evaluation/targets.py`): "
        "obstacle-free firm grasps handed over >= 95 %, false-positive releases <= 1 %, median "
        "release delay from first contact <= 0.45 s, collisions stopped >= 95 %.",
        "",
    ]
    header = ["detector", "success %", "firm grasps handed over %", "false-pos. release %"]
    header += ["false neg. %", "median delay from contact (s)", "collisions stopped %"]
    trigger_rows = [(name, row["trigger"]) for name, row in table.items()]
    trigger_rows += list(meta.get("extra_trigger_rows", {}).items())
    rows = [
        [
            f"**{name}** (bundled)" if name == chosen else name,
            pct(t["success"]),
            f"{pct(t['firm_handed_over'])} ({_mark(t, 'firm_handed_over')})",
            f"{pct(t['false_positive_release'])} ({_mark(t, 'false_positive_release')})",
            pct(t["false_negative"]),
            f"{sec(t['median_delay_from_contact_s'])} ({_mark(t, 'median_delay_from_contact_s')})",
            f"{pct(t['collision_stopped'])} "
            f"({_mark(t, 'collision_stopped')}, n={t['n_collisions']})",
        ]
        for name, t in trigger_rows
    ]
    lines.append(markdown_table(header, rows))
    return lines
