"""The squeeze study's findings table, figures and ``report.md``, from a :class:`StudyResults`.

:func:`findings` compares each finding of the CTU study's chapter 4 (as summarised in
``envs/squeeze/data/ctu-squeeze/README.md``) with the simulated numbers: "holds", or "differs,
because ..." with the reason the simulation gives for it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from handover_gym.detectors.tables import markdown_table
from handover_gym.evaluation.squeeze.experiments import CLASSIFIERS, StudyResults

__all__ = ["findings", "write_figures", "write_report"]


def _mean(values: list[float]) -> float:
    return float(np.mean(values)) if values else math.nan


def _hand(res: StudyResults, hand: str, exclude: str = "\0") -> list[str]:
    return [d for d in res.specs if d.startswith(hand + " ") and exclude not in d]


def _best(res: StudyResults, dataset: str) -> float:
    return max(res.accuracy(dataset, c) for c in CLASSIFIERS)


def _row(finding: str, ok: bool, evidence: str, because: str) -> dict[str, Any]:
    verdict = "holds" if ok else f"differs, because {because}"
    return {"finding": finding, "holds": bool(ok), "verdict": verdict, "evidence": evidence}


def _barrett(res: StudyResults) -> dict[str, Any]:
    ds = _hand(res, "barrett")
    acc = {c: _mean([res.accuracy(d, c) for d in ds]) for c in CLASSIFIERS}
    knn = max(acc["raw-kNN"], acc["feature-kNN"])
    near = min(acc.values()) >= 0.9
    ok = near and knn > acc["LSTM"]
    ev = ", ".join(f"{c} {a:.3f}" for c, a in acc.items()) + f" (mean over {len(ds)} datasets)"
    base = [d for d in ds if "merged" not in d]
    without = _mean([res.ablation.get((d, "joints+torques"), math.nan) for d in base])
    with_all = _mean([res.accuracy(d, "raw-kNN") for d in base])
    if not near:
        why = f"the weakest classifier reaches only {min(acc.values()):.3f}"
    else:
        why = (
            f"the LSTM is the best classifier here ({acc['LSTM']:.3f} against kNN {knn:.3f}); "
            "the cause is not isolated: it is not the 96 tactile cells diluting the kNN's "
            f"distance (raw-kNN without them {without:.3f}, with them {with_all:.3f}), and "
            "the simulated hand gives the LSTM clean, low-variance sequences; the study's "
            "LSTM may have had too few squeezes for 107 channels (not tested here)"
        )
    return _row("Barrett Hand: every classifier near perfect, kNN ahead of the LSTM", ok, ev, why)


def _rg6(res: StudyResults) -> dict[str, Any]:
    d = "rg6 everyday"
    acc = {c: res.accuracy(d, c) for c in CLASSIFIERS}
    others = {c: a for c, a in acc.items() if c != "feature-kNN"}
    slump = acc["feature-kNN"] < min(others.values()) and acc["feature-kNN"] >= 0.8
    low = [c for c, a in others.items() if a < 0.9]
    ok = slump and not low
    ev = ", ".join(f"{c} {a:.3f}" for c, a in acc.items())
    if low:
        lows = ", ".join(f"{c} {acc[c]:.3f}" for c in low)
        why = (
            f"not all do well: {lows}, on the smallest training set of the study "
            f"({res.specs[d]['sizes'][0]} squeezes); the LSTM's size is fixed (only its "
            "epochs are chosen on validation)"
            + (
                "; the feature-kNN's slump itself is reproduced"
                if acc["feature-kNN"] < max(others.values())
                else ""
            )
        )
    else:
        why = "the feature-kNN is not the weakest classifier in simulation"
    return _row("RG6: all classifiers do well, feature-kNN slumps (about 90 %)", ok, ev, why)


def _f85_speed(res: StudyResults) -> dict[str, Any]:
    labels = ("0.68%", "14.45%", "50.85%", "100%")
    rows = {c: [res.accuracy(f"2f85 foams6 {s}", c) for s in labels] for c in CLASSIFIERS}
    simple = [rows["raw-kNN"], rows["feature-kNN"]]
    drops = [r[0] - r[-1] for r in simple]
    svm, lstm = _mean(rows["feature-SVM"]), _mean(rows["LSTM"])
    ok = all(d > 0 for d in drops) and abs(svm - lstm) <= 0.05
    ev = "; ".join(f"{c}: " + " / ".join(f"{a:.2f}" for a in r) for c, r in rows.items())
    ev += f" (speeds {', '.join(labels)}); SVM mean {svm:.3f} vs LSTM {lstm:.3f}"
    if not all(d > 0 for d in drops):
        why = "the kNNs do not lose accuracy from the slowest to the fastest squeeze here"
    elif svm > lstm + 0.05:
        worst = labels[int(np.argmin(rows["LSTM"]))]
        why = (
            f"the kNNs' drop with speed holds, but the LSTM is {svm - lstm:.3f} below the SVM "
            f"on average (lowest at {worst}: {min(rows['LSTM']):.3f}); its size "
            "is fixed here (only its epochs are chosen on validation), where the study tuned "
            "it and trained it for two days"
        )
    else:
        why = "the LSTM beats the SVM in simulation"
    return _row("2F-85: simple classifiers drop with speed, SVM ≈ LSTM", ok, ev, why)


def _f85_best_speed(res: StudyResults) -> dict[str, Any]:
    labels = ("0.68%", "14.45%", "50.85%", "100%")
    best = [_best(res, f"2f85 foams6 {s}") for s in labels]
    ok = best[0] >= max(best) - 0.02 and best[1] >= 0.9
    ev = "best classifier per speed: " + ", ".join(
        f"{s} {a:.2f}" for s, a in zip(labels, best, strict=True)
    )
    why = (
        "at 0.68 % the 6 foams' rate-independent curves coincide more than at 14.45 %, "
        "where the memory foam's rate effect separates it"
        if best[0] < max(best) - 0.02
        else "14.45 % falls below 0.9"
    )
    return _row("2F-85: 0.68 % is the best speed, 14.45 % also works", ok, ev, why)


def _foams(res: StudyResults) -> dict[str, Any]:
    d = "2f85 foams 0.68%"
    acc = {c: res.accuracy(d, c) for c in CLASSIFIERS}
    ok = max(acc.values()) >= 0.9
    ev = ", ".join(f"{c} {a:.3f}" for c, a in acc.items()) + " (20 foams, 2F-85 at 0.68 %)"
    why = (
        "five foams of Table 2.2 share a CV40 of 4.0 kPa (GV5040, NF2140, T3240, RL4040, "
        "RP2440) and the simulated foam's curve is fixed by CV40, density and type alone"
    )
    return _row("foams are classified well", ok, ev, why)


def _softhand(res: StudyResults) -> dict[str, Any]:
    hands = ("2f85", "rg6", "softhand", "barrett")
    everyday = {h: _mean([_best(res, d) for d in _hand(res, h) if "everyday" in d]) for h in hands}
    worst = min(everyday, key=lambda h: everyday[h]) == "softhand"
    sq = [d for d in _hand(res, "softhand") if not d.endswith(" s")]
    s_acc = _mean([_mean([res.accuracy(d + " s", c) for c in CLASSIFIERS]) for d in sq])
    sq_acc = _mean([_mean([res.accuracy(d, c) for c in CLASSIFIERS]) for d in sq])
    ok = worst and s_acc > sq_acc
    ev = (
        "best classifier on the 9 objects, mean per hand: "
        + ", ".join(f"{h} {a:.3f}" for h, a in everyday.items())
        + f"; SoftHand mean over classifiers 's' {s_acc:.3f} vs 'sq' {sq_acc:.3f}"
    )
    reasons = []
    if not worst:
        reasons.append(
            "the simulated SoftHand is not the worst hand: it has no grasp-to-grasp variation "
            "of finger placement, which the real hand has"
        )
    if s_acc <= sq_acc:
        fk = [res.accuracy(d + " s", "feature-kNN") - res.accuracy(d, "feature-kNN") for d in sq]
        reasons.append(
            f"{'it is the worst hand, but ' if worst else ''}'s' classifies worse than 'sq': "
            "the simulated release is a clean, object-specific unloading curve (no slip, no "
            "finger re-placement), so cutting it removes information rather than noise "
            f"(feature-kNN loses most: {_mean(fk):+.3f})"
        )
    return _row(
        "qb SoftHand: the worst hand; 's' classifies better than 'sq'", ok, ev, "; ".join(reasons)
    )


def _transfer(res: StudyResults) -> dict[str, Any]:
    parts = [
        v
        for (a, b, _c), v in res.transfer.items()
        if a.startswith("softhand") and (a.endswith(" s") != b.endswith(" s"))
    ]
    action = [
        v
        for (a, b, _c), v in res.transfer.items()
        if (" a1 " in a) != (" a1 " in b) and not (a.endswith(" s") or b.endswith(" s"))
    ]
    ok = _mean(parts) < 0.5 and _mean(action) < 0.5
    ev = (
        f"mean test accuracy across parts (s <-> sq, SoftHand) {_mean(parts):.3f} over "
        f"{len(parts)} cases; across actions (SoftHand a1 <-> a2, Barrett a1 <-> a3) "
        f"{_mean(action):.3f} over {len(action)}; chance 0.111"
    )
    why = "some transfers keep high accuracy in simulation"
    return _row("poor transfer between parts and between actions", ok, ev, why)


def _pca(res: StudyResults) -> dict[str, Any]:
    share = {g: p["first_two"] for g, p in res.pca.items()}
    others = [v for g, v in share.items() if g != "barrett"]
    ok = min(others) >= 0.6 and share["barrett"] <= 0.4
    ev = "variance of the first two components (scaled features): " + ", ".join(
        f"{g} {v:.2f}" for g, v in share.items()
    )
    why = (
        "the simulated Barrett channels are driven by one squeeze force and one closure, so "
        "its 963 features are strongly correlated (the real hand's cells and joints vary "
        "independently with contact geometry)"
        if share["barrett"] > 0.4
        else "a two-channel hand's features spread over more components than in the study"
    )
    return _row(
        "PCA: first two components ≥ 60 % on every hand but the Barrett (≈ 30 %)", ok, ev, why
    )


def _training_time(res: StudyResults) -> dict[str, Any]:
    fit = {
        c: _mean([s.fit_seconds for (_d, k), s in res.scores.items() if k == c])
        for c in CLASSIFIERS
    }
    ratio = fit["feature-SVM"] / fit["LSTM"]
    ok = ratio < 0.5
    ev = (
        "mean training time per dataset (SVM: whole grid search): "
        + ", ".join(f"{c} {t:.2f} s" for c, t in fit.items())
        + f"; SVM/LSTM {ratio:.2f}"
    )
    why = "the LSTM here is small (see the config) and sees at most 50 steps of each squeeze"
    return _row("the SVM's grid search costs a fraction of the LSTM's training", ok, ev, why)


FINDINGS: tuple[Callable[[StudyResults], dict[str, Any]], ...] = (
    _barrett,
    _rg6,
    _f85_speed,
    _f85_best_speed,
    _foams,
    _softhand,
    _transfer,
    _pca,
    _training_time,
)


def findings(res: StudyResults) -> list[dict[str, Any]]:
    """Each chapter-4 finding against the simulation (``finding``, ``verdict``, ``evidence``)."""
    return [f(res) for f in FINDINGS]


# --------------------------------------------------------------------------------- figures


def _accuracy_figure(res: StudyResults, hand: str, plt: Any) -> Any:
    ds = _hand(res, hand)
    mat = np.array([[res.accuracy(d, c) for d in ds] for c in CLASSIFIERS])
    fig, ax = plt.subplots(figsize=(0.9 * len(ds) + 2.5, 3.2))
    im = ax.imshow(mat, vmin=0, vmax=1, cmap="viridis", aspect="auto")
    ax.set_yticks(range(len(CLASSIFIERS)), CLASSIFIERS)
    ax.set_xticks(
        range(len(ds)), [d.removeprefix(hand + " ").replace(" ", "\n") for d in ds], fontsize=6
    )
    for i in range(mat.shape[0]):
        for j in range(mat.shape[1]):
            ax.text(
                j,
                i,
                f"{mat[i, j]:.2f}",
                ha="center",
                va="center",
                fontsize=7,
                color="w" if mat[i, j] < 0.6 else "k",
            )
    ax.set_title(f"{hand}: test accuracy")
    fig.colorbar(im, ax=ax)
    return fig


def _pca_figure(res: StudyResults, plt: Any) -> Any:
    fig, axes = plt.subplots(1, len(res.pca), figsize=(4.2 * len(res.pca), 3.8))
    for ax, (g, p) in zip(np.atleast_1d(axes), res.pca.items(), strict=True):
        z, y = p["points"]
        for name in dict.fromkeys(y):
            sel = y == name
            ax.scatter(z[sel, 0], z[sel, 1], s=6, label=name)
        ax.set_title(f"{g}: PC1+PC2 = {p['first_two']:.0%}", fontsize=9)
        ax.set_xlabel("PC 1")
        ax.set_ylabel("PC 2")
    np.atleast_1d(axes)[0].legend(fontsize=5, markerscale=1.5)
    return fig


def _speed_transfer_figure(res: StudyResults, plt: Any) -> Any:
    names = [d for d in res.specs if d.startswith("2f85 foams6 ")]
    m = np.array([[res.transfer.get((a, b, "feature-SVM"), np.nan) for b in names] for a in names])
    ticks = [n.split()[-1] for n in names]
    fig, ax = plt.subplots(figsize=(4.5, 3.8))
    ax.imshow(m, vmin=0, vmax=1, cmap="viridis")
    for i in range(len(names)):
        for j in range(len(names)):
            ax.text(
                j,
                i,
                f"{m[i, j]:.2f}",
                ha="center",
                va="center",
                fontsize=8,
                color="w" if m[i, j] < 0.6 else "k",
            )
    ax.set_xticks(range(len(ticks)), ticks)
    ax.set_yticks(range(len(ticks)), ticks)
    ax.set_xlabel("test speed")
    ax.set_ylabel("train speed")
    ax.set_title("2F-85, 6 foams: feature-SVM across speeds", fontsize=9)
    return fig


def write_figures(res: StudyResults, out: Path) -> list[str]:
    """Write the PNG figures into ``out``; return their file names."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = {
        f"accuracy_{h}.png": _accuracy_figure(res, h, plt)
        for h in ("2f85", "rg6", "softhand", "barrett")
    }
    figs["pca.png"] = _pca_figure(res, plt)
    figs["transfer.png"] = _speed_transfer_figure(res, plt)
    for name, fig in figs.items():
        fig.tight_layout()
        fig.savefig(out / name, dpi=100)
        plt.close(fig)
    return list(figs)


# ---------------------------------------------------------------------------------- report


def _protocol_lines(res: StudyResults) -> list[str]:
    rows = []
    for d, s in res.specs.items():
        c = s["command"]
        cmd = f"{c['speed'] * 1e3:.1f} mm/s, limit {c['force_threshold']:g} N"
        if c["closure"] is not None:
            cmd += f", waypoint closure {c['closure']:g}"
        if s["merged"]:
            cmd = "union of " + ", ".join(s["merged"])
        rows.append([d, s["n_channels"], " / ".join(map(str, s["sizes"])), cmd])
    return [markdown_table(["dataset", "channels", "train / val / test", "command"], rows)]


def _accuracy_lines(res: StudyResults) -> list[str]:
    rows = []
    for d in res.specs:
        chosen = "; ".join(
            f"{c}: " + ", ".join(f"{k}={v}" for k, v in res.scores[(d, c)].params.items())
            for c in CLASSIFIERS
        )
        rows.append([d, *(f"{res.accuracy(d, c):.3f}" for c in CLASSIFIERS), chosen])
    return [markdown_table(["dataset", *CLASSIFIERS, "chosen (val)"], rows)]


def _ablation_lines(res: StudyResults) -> list[str]:
    two_finger = [
        [d, f"{res.accuracy(d, 'feature-SVM'):.3f}"]
        + [f"{res.ablation[(d, part)]:.3f}" for part in ("position", "effort")]
        for d in dict.fromkeys(k[0] for k in res.ablation if k[1] == "position")
    ]
    barrett = [
        [d, f"{res.accuracy(d, 'raw-kNN'):.3f}", f"{res.ablation[(d, 'joints+torques')]:.3f}"]
        for d in dict.fromkeys(k[0] for k in res.ablation if k[1] == "joints+torques")
    ]
    return [
        "## Fewer channels\n",
        "One channel alone (feature-SVM, its chosen parameters), 2-finger grippers:\n",
        markdown_table(["dataset", "both", "position only", "effort only"], two_finger),
        "",
        "Barrett Hand without its 96 tactile cells (raw-kNN, its chosen k):\n",
        markdown_table(["dataset", "all 107 channels", "8 joints + 3 torques"], barrett),
        "",
    ]


def _transfer_lines(res: StudyResults) -> list[str]:
    pairs = dict.fromkeys((a, b) for a, b, _ in res.transfer if a != b)
    rows = [
        [
            a,
            b,
            *(f"{res.transfer.get((a, b, c), math.nan):.3f}" for c in ("raw-kNN", "feature-SVM")),
        ]
        for a, b in pairs
    ]
    return [markdown_table(["trained on", "tested on", "raw-kNN", "feature-SVM"], rows)]


def _header_lines(res: StudyResults) -> list[str]:
    g, cfg = res.generation, res.config
    return [
        "# Squeeze study: the CTU haptic classification study in simulation\n",
        "Generated by `handover-gym squeeze-study` on the lumped model of Squeeze-v0, with the "
        "study's own objects (Tables 2.1-2.3, `envs/squeeze/data/ctu-squeeze/`), its four hands "
        "(Robotiq 2F-85, OnRobot RG6, qb SoftHand, Barrett Hand BH8-282) and its dataset "
        f"protocol (Tables 3.1-3.4, sizes × {cfg.scale:g}). {g['squeezes']:.0f} squeezes "
        f"generated in {g['seconds']:.1f} s; whole study {res.seconds:.0f} s. Numbers are "
        "about the simulation, not the study's hardware.\n",
        f"Config: seed {cfg.seed}; kNN k and SVM kernel / C / gamma chosen on validation; "
        f"LSTM {cfg.lstm_hidden} hidden units (fixed), epochs chosen on validation (up to "
        f"{cfg.lstm_epochs}). Choices the "
        "source leaves open (Barrett actions a1 / a3 as force limits of 6 / 14 N, SoftHand "
        "actions as waypoint closures 0.8 / 0.6 and speeds 0.8 in 2.5 s / 1.25 s, 2F-85 20 N "
        "and RG6 25-70 N limits, midpoints of size ranges) are documented in "
        "`evaluation/squeeze/protocol.py`.\n",
    ]


def write_report(res: StudyResults, out: Path, figures: list[str]) -> list[dict[str, Any]]:
    """Write ``out/report.md`` and ``out/results.json``; return the findings."""
    found = findings(res)
    lines = _header_lines(res)
    lines += [
        "## Chapter 4's findings, checked\n",
        markdown_table(
            ["finding", "simulated", "evidence"],
            [[f["finding"], f["verdict"], f["evidence"]] for f in found],
        ),
    ]
    lines += ["", "## Datasets (protocol)\n", *_protocol_lines(res), ""]
    lines += ["## Test accuracy\n", *_accuracy_lines(res), ""]
    lines += [f"![{f}]({f})\n" for f in figures if f.startswith("accuracy_")]
    lines += _ablation_lines(res)
    lines += ["", "## Transfer\n", *_transfer_lines(res), "", "![transfer](transfer.png)\n"]
    lines += [
        "## PCA of the scaled features\n",
        markdown_table(
            ["hand", "dataset", "features", "PC1 + PC2"],
            [
                [g, p["dataset"], p["n_features"], f"{p['first_two']:.3f}"]
                for g, p in res.pca.items()
            ],
        ),
    ]
    lines += ["", "![pca](pca.png)\n", *_icub_lines(res), *_caveats()]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    summary = {**res.summary(), "findings": found}
    (out / "results.json").write_text(json.dumps(summary, indent=1, default=float) + "\n")
    return found


def _icub_lines(res: StudyResults) -> list[str]:
    ic = res.icub
    lines = [
        "## Real data: iCub grasps (Soh et al., IROS 2012)\n",
        f"{ic['n_grasps']} grasps, {len(ic['classes'])} classes (bundled in "
        f"`{ic['root']}`; `full_coke` left out as its authors advise), "
        f"{ic['n_channels']} channels (9 encoders + 5 tactile maxima); stratified "
        f"{ic['folds']}-fold cross-validation, fixed hyperparameters:\n",
        markdown_table(
            ["classifier", "accuracy (mean ± std)"],
            [[c, f"{m:.3f} ± {s:.3f}"] for c, (m, s) in ic["accuracy"].items()],
        ),
    ]
    return [*lines, ""]


def _caveats() -> list[str]:
    return [
        "## Caveats\n",
        "- The 9 ordinary objects' stiffness is our calibration (`everyday_model.tsv`), not a "
        "figure of the study; foam curve shapes follow from type and density.\n"
        "- Squeezes vary by object size (σ 1 %), stiffness (σ 3 %), contact area (σ 3 %), "
        "starting clearance and sensor noise; real objects and grasps vary more, so absolute "
        "accuracies are optimistic, and what separates objects is only what the lumped model "
        "puts in (CV40, density, curve shape, size).\n"
        "- The Barrett Hand's tactile cells see one centred patch per finger; joints follow a "
        "simplified TorqueSwitch (see `envs/squeeze/model.py`).\n",
    ]
