"""The LAAS detector study on a window dataset: numbers, figures and the report's text.

Pure functions of a :class:`~handover_gym.detectors.dataset.WindowDataset` (no env here): the
``handover-gym detector-report --out DIR`` command
(:mod:`handover_gym.evaluation.detector_study`) records or loads the windows, calls
:func:`run_study`, :func:`write_figures` and :func:`markdown`, and writes ``DIR/report.md`` with

* Table 1: test error with the energies only (E), the subband only (S) and both (E + S)
  (paper: 15.42 %, 21.67 %, 2.5 %);
* Table 2: RVM vs SVM accuracy and number of relevance / support vectors (paper: RVM 9 vectors
  97.5 %, SVM 151 vectors 97.92 %), plus our other baselines (kNN, force threshold,
  time-domain SVM);
* ``fig13_fisher.png``: the Fisher separability criterion of the 252 energy features, sorted
  (paper Fig. 13), with the 13 kept;
* ``fig14_subband_level.png``: test error and feature count against the subband level
  (paper Fig. 14; the paper chose level 5);
* ``confusion.png``: the confusion matrix of the E + S RVM on the test windows;

and ``results.json`` with every number. Our figures are printed beside the paper's; they come
from simulated recordings, so they are not expected to match.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.metrics import confusion_matrix

from .baselines import (
    ForceThresholdDetector,
    make_knn_detector,
    make_svm_detector,
    make_time_domain_svm,
)
from .dataset import CLASSES, WindowDataset
from .features import node_paths, windows_to_channels
from .pipeline import make_paper_detector
from .tables import markdown_table, sec
from .train import dataset_env_code_digest
from .transformers import FisherSelector, WPTFeatures

__all__ = ["PAPER", "markdown", "run_study", "write_figures"]

_Data = tuple[Any, Any, Any, Any]

#: The paper's figures (docs/design.md): Table 1 errors (%), Table 2 vectors and accuracies (%).
PAPER: dict[str, Any] = {
    "table1_error_pct": {"E": 15.42, "S": 21.67, "E+S": 2.5},
    "table2": {
        "RVM": {"vectors": 9, "accuracy_pct": 97.5},
        "SVM": {"vectors": 151, "accuracy_pct": 97.92},
    },
    "subband_level": 5,
    "n_energy": 13,
}


def _fit_score(pipe: Any, X_tr: Any, y_tr: Any, X_te: Any, y_te: Any) -> tuple[Any, float, float]:
    t = time.perf_counter()
    pipe.fit(X_tr, y_tr)
    fit_s = time.perf_counter() - t
    return pipe, float(pipe.score(X_te, y_te)), fit_s


def _table1(data: _Data) -> tuple[dict[str, Any], Any]:
    """Table 1 (E, S, E + S ablations) and the fitted E + S pipeline."""
    table1: dict[str, Any] = {}
    full = None
    ablations: tuple[tuple[str, dict[str, Any]], ...] = (
        ("E", {"use_subband": False}),
        ("S", {"use_energy": False}),
        ("E+S", {}),
    )
    for name, kw in ablations:
        pipe, acc, fit_s = _fit_score(make_paper_detector(**kw), *data)
        clf = pipe.named_steps["clf"]
        table1[name] = {
            "error_pct": 100 * (1 - acc),
            "n_features": int(clf.n_features_in_),
            "n_relevance_vectors": len(clf.relevance_vectors_),
            "fit_s": fit_s,
        }
        if name == "E+S":
            full = pipe
    return table1, full


def _table2(data: _Data, table1: dict[str, Any], rvm: Any) -> dict[str, Any]:
    """Table 2: the RVM (from Table 1's E + S fit) beside the SVM and our baselines."""
    table2: dict[str, Any] = {
        "RVM": {
            "vectors": len(rvm.relevance_vectors_),
            "accuracy_pct": 100 * (1 - table1["E+S"]["error_pct"] / 100),
            "fit_s": table1["E+S"]["fit_s"],
        }
    }
    svm, acc, fit_s = _fit_score(make_svm_detector(), *data)
    table2["SVM"] = {
        "vectors": svm.named_steps["clf"].n_support_vectors_,
        "accuracy_pct": 100 * acc,
        "fit_s": fit_s,
    }
    for name, est in (
        ("kNN (77 features)", make_knn_detector()),
        ("force threshold", ForceThresholdDetector()),
        ("time-domain SVM", make_time_domain_svm()),
    ):
        _, acc, fit_s = _fit_score(est, *data)
        table2[name] = {"vectors": None, "accuracy_pct": 100 * acc, "fit_s": fit_s}
    return table2


def _fisher(X_tr: Any, y_tr: Any) -> dict[str, Any]:
    """Fig. 13: the Fisher criterion of the 252 energies, sorted, and the 13 kept."""
    energies = WPTFeatures(use_subband=False).fit(X_tr).transform(X_tr)
    sel = FisherSelector(k=PAPER["n_energy"]).fit(energies, y_tr)
    paths = node_paths(6)
    order = np.argsort(-sel.scores_, kind="stable")
    return {
        "sorted_scores": [float(v) for v in sel.scores_[order]],
        "selected": [f"{'FT'[g // 126]}:{paths[g % 126]}" for g in sel.get_support(indices=True)],
    }


def _sweep(data: _Data, table1: dict[str, Any], quick: bool) -> list[dict[str, Any]]:
    """Fig. 14: error and feature count against the subband level (level 5 from Table 1)."""
    sweep = []
    for level in range(3 if quick else 1, 7):
        if level == PAPER["subband_level"]:
            err, nf = table1["E+S"]["error_pct"], table1["E+S"]["n_features"]
        else:
            pipe, acc, _ = _fit_score(make_paper_detector(subband_level=level), *data)
            err, nf = 100 * (1 - acc), int(pipe.named_steps["clf"].n_features_in_)
        sweep.append({"level": level, "error_pct": err, "n_features": nf})
    return sweep


def run_study(data: WindowDataset, quick: bool = False) -> dict[str, Any]:
    """Fit the paper pipeline, its ablations and the baselines; return all numbers.

    Parameters
    ----------
    data : WindowDataset
    quick : bool, default False
        Subband levels 3..6 only in the Fig. 14 sweep.

    Returns
    -------
    dict
        JSON-serialisable results (see the module docstring).
    """
    w_tr, y_tr = data.part("train")
    w_te, y_te = data.part("test")
    X_tr, X_te = windows_to_channels(w_tr), windows_to_channels(w_te)
    split = (X_tr, y_tr, X_te, y_te)
    res: dict[str, Any] = {
        "dataset": {
            "source": data.meta.get("source"),
            "seed": data.meta.get("seed"),
            "env_code_digest": dataset_env_code_digest(data.meta),
            "versions": data.meta.get("versions"),
            "n_train": len(y_tr),
            "n_test": len(y_te),
            "train_counts": {c: int(np.sum(y_tr == c)) for c in CLASSES},
            "test_counts": {c: int(np.sum(y_te == c)) for c in CLASSES},
        }
    }
    res["table1"], full = _table1(split)
    res["table2"] = _table2(split, res["table1"], full.named_steps["clf"])
    res["confusion"] = {
        "labels": list(CLASSES),
        "matrix": confusion_matrix(y_te, full.predict(X_te), labels=list(CLASSES)).tolist(),
    }
    res["fisher"] = _fisher(X_tr, y_tr)
    res["subband_sweep"] = _sweep(split, res["table1"], quick)
    return res


def write_figures(res: dict[str, Any], out: Path) -> None:
    """Write ``fig13_fisher.png``, ``fig14_subband_level.png`` and ``confusion.png`` to ``out``.

    Parameters
    ----------
    res : dict
        :func:`run_study`'s results.
    out : Path
        Existing directory.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from sklearn.metrics import ConfusionMatrixDisplay

    scores = np.asarray(res["fisher"]["sorted_scores"])
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.semilogy(np.arange(1, scores.size + 1), np.maximum(scores, 1e-6), ".-", ms=3)
    ax.axvline(13.5, color="C3", ls="--", label="13 kept (paper)")
    ax.set_xlabel("energy feature rank")
    ax.set_ylabel("Fisher criterion J = S_B / S_W")
    ax.set_title("Fisher separability of the 252 WPT energies (cf. paper Fig. 13)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "fig13_fisher.png", dpi=120)
    plt.close(fig)

    sweep = res["subband_sweep"]
    levels = [s["level"] for s in sweep]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(levels, [s["error_pct"] for s in sweep], "o-", label="test error (ours)")
    ax.set_xlabel("subband level")
    ax.set_ylabel("error (%)")
    ax2 = ax.twinx()
    ax2.semilogy(levels, [s["n_features"] for s in sweep], "s--", color="C1", label="features")
    ax2.set_ylabel("number of features")
    ax.axvline(PAPER["subband_level"], color="C3", ls=":", label="paper's choice (5)")
    ax.set_title("Error and feature count vs subband level (cf. paper Fig. 14)")
    lines = ax.get_legend_handles_labels()
    lines2 = ax2.get_legend_handles_labels()
    ax.legend(lines[0] + lines2[0], lines[1] + lines2[1], loc="upper center")
    fig.tight_layout()
    fig.savefig(out / "fig14_subband_level.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(4.6, 3.8))
    ConfusionMatrixDisplay(
        np.asarray(res["confusion"]["matrix"]), display_labels=res["confusion"]["labels"]
    ).plot(ax=ax, cmap="Blues", colorbar=False)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title("WPT-RVM (E + S), test windows")
    fig.tight_layout()
    fig.savefig(out / "confusion.png", dpi=120)
    plt.close(fig)


def markdown(res: dict[str, Any], command: str | None = None) -> str:
    """The report's Markdown text (tables beside the paper's figures) for :func:`run_study`'s
    results; ``command`` is the one that made it (default: the generic form)."""
    lines = [
        *_intro_lines(res, command),
        *_table1_lines(res),
        *_table2_lines(res),
        *_confusion_lines(res),
        *_figure_lines(res),
    ]
    return "\n".join(lines)


def _intro_lines(res: dict[str, Any], command: str | None) -> list[str]:
    """The title, the data and the command and env digest that made the report."""
    d = res["dataset"]
    made_by = (
        f"Made by `{command}`"
        if command
        else "Made by `handover-gym detector-report --out DIR` (add `--source synthetic` or "
        "`--dataset PATH` for other data)"
    )
    return [
        "# WPT-RVM detector study (LAAS hand-over paper) on simulated data",
        "",
        f"Data: {d['source']} windows, seed {d['seed']}; {d['n_train']} training "
        f"({d['train_counts']}), {d['n_test']} test ({d['test_counts']}). 1024 samples of "
        "F = |Fx+Fy+Fz| and T = |Tx+Ty+Tz| at 1 kHz; db4 packets to level 6; 13 Fisher energies "
        "+ level-5 subband (2 x 32) = 77 features; RVM with RBF kernel (gamma='scale'), "
        "no further feature scaling.",
        "",
        f"{made_by}; the env code that recorded the windows has digest "
        f"`{dataset_env_code_digest(d) or '-'}` (see `results.json` for the package versions).",
        "",
    ]


def _table1_lines(res: dict[str, Any]) -> list[str]:
    """Table 1: the error of each feature set beside the paper's."""
    t1, p1 = res["table1"], PAPER["table1_error_pct"]
    return [
        "## Table 1: error by feature set",
        "",
        markdown_table(
            ["features", "n features", "error (ours)", "error (paper)", "relevance vectors"],
            [
                [
                    k,
                    t1[k]["n_features"],
                    f"{t1[k]['error_pct']:.2f} %",
                    f"{p1[k]:.2f} %",
                    t1[k]["n_relevance_vectors"],
                ]
                for k in ("E", "S", "E+S")
            ],
        ),
        "",
    ]


def _table2_lines(res: dict[str, Any]) -> list[str]:
    """Table 2: each classifier's vectors and accuracy beside the paper's, and its fit time."""
    t2, p2 = res["table2"], PAPER["table2"]
    rows = []
    for k, v in t2.items():
        pv = p2.get(k, {})
        rows.append(
            [
                k,
                "-" if v["vectors"] is None else v["vectors"],
                f"{v['accuracy_pct']:.2f} %",
                pv["vectors"] if pv else "-",
                f"{pv['accuracy_pct']:.2f} %" if pv else "-",
                sec(v["fit_s"], 2),
            ]
        )
    header = ["classifier", "vectors (ours)", "accuracy (ours)", "vectors (paper)"]
    return [
        "## Table 2: classifiers on the 77 features",
        "",
        markdown_table([*header, "accuracy (paper)", "fit (s)"], rows),
    ]


def _confusion_lines(res: dict[str, Any]) -> list[str]:
    """The E + S RVM's confusion matrix on the test windows."""
    cm = res["confusion"]
    return [
        "",
        "## Confusion matrix (E + S RVM, test)",
        "",
        markdown_table(
            ["true \\ predicted", *cm["labels"]],
            [[lab, *row] for lab, row in zip(cm["labels"], cm["matrix"], strict=True)],
        ),
        "",
        "The paper reports that all its errors were grasps called collisions (the robot keeps "
        "hold); compare the grasp row above.",
        "",
        "![confusion](confusion.png)",
        "",
    ]


def _figure_lines(res: dict[str, Any]) -> list[str]:
    """The Fisher and subband-level sections (cf. the paper's Figs. 13 and 14), the reading."""
    return [
        "## Fisher separability (cf. Fig. 13)",
        "",
        "Kept energies: " + ", ".join(res["fisher"]["selected"]) + ".",
        "",
        "![fisher](fig13_fisher.png)",
        "",
        "## Subband level (cf. Fig. 14)",
        "",
        markdown_table(
            ["level", "features", "error"],
            [
                [s["level"], s["n_features"], f"{s['error_pct']:.2f} %"]
                for s in res["subband_sweep"]
            ],
        ),
        "",
        "The paper chose level 5 as a compromise between error and feature count.",
        "",
        "![subband](fig14_subband_level.png)",
        "",
        "## Reading",
        "",
        "These numbers come from the simulated scene (or synthetic signals), not from the "
        "paper's recordings: contact dynamics, partner behaviour and sensor noise differ, so "
        "they are not expected to match. What should carry over is the ordering (E + S better "
        "than either alone) and the RVM's sparsity relative to the SVM.",
        "",
    ]
