"""Benchmark of the WPT-RVM detector: streaming decision, RVM fit beside fastrvm, bundled model.

Run (from the repository root, on an otherwise idle machine)::

    python benchmarks/bench_detector.py            # full run, 1-2 minutes (fastrvm fits)
    python benchmarks/bench_detector.py --quick    # fewer repetitions (about 1 minute)
    python benchmarks/bench_detector.py --json out.json

It pins BLAS/OpenMP to one thread before numpy loads ("on one core"), makes a paper-size
synthetic data set (639 training windows of 1024 samples of F and T, three classes), fits the
paper pipeline (13 Fisher energies + 2 x 32 subband values = 77 features, RVM with RBF kernel)
and measures, side by side in one run:

1. the median cost of one streaming decision: ``StreamingDetector.push`` of one 20-sample env
   period (ring buffer + selected features + kernel on the relevance vectors only);
2. the straightforward way per decision: ``pywt.WaveletPacket`` of F and T to level 6, all 252
   energies and the subbands from the tree, then the fitted scikit-learn steps'
   ``predict_proba``; both give the same probabilities (checked), and their ratio (costs:
   median wall clock per call and mean CPU time; the ratio judged uses CPU time, since the
   long straightforward calls get preempted on a shared machine);
3. the RVM fit on the 639 x 77 feature matrix (three classes; median of 5 fits, 3 with
   ``--quick``; wall clock and CPU time) beside ``fastrvm.RVC`` (MIT, a C++ SparseBayes core;
   an optional extra, not a dependency: ``pip install fastrvm``) on the same features and RBF
   width, one fit per setting between ours: fit time, held-out accuracy (and the difference,
   with the exact McNemar p-value of the paired test predictions), relevance vectors. fastrvm
   runs with its defaults (no bias) and with ``fit_intercept=True`` (the model ours fits: a
   bias is always kept). When fastrvm's defaults are more accurate by more than one test
   window, ours is also fitted at RBF widths 0.5-2 x and the first one within one window of
   it is timed against it. Ratios use CPU time (single-threaded fits; on a shared machine the
   wall clock also counts the waits for a core); the least favourable same-accuracy ratio is
   the one judged;
4. the bundled model's card (``detectors/models/wpt-rvm.json``): relevance vectors and held-out
   accuracy.

Targets (README's speed section), each printed as met / not met with the machine (CPU model,
``nproc``, load average: absolute times on a shared machine are inflated, ratios less so):
streaming decision <= 60 µs and >= 40 x the pywt + scikit-learn path; RVM fit <= 1 s and
>= 5 x faster than fastrvm's RVC at the same accuracy; bundled model <= 15 relevance vectors at
>= 97 % held-out accuracy.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
import pywt  # noqa: E402
from sklearn.pipeline import Pipeline  # noqa: E402

from handover_gym.detectors.dataset import make_synthetic_dataset  # noqa: E402
from handover_gym.detectors.features import force_torque_signals, windows_to_channels  # noqa: E402
from handover_gym.detectors.fileio import machine  # noqa: E402
from handover_gym.detectors.model_io import load_detector  # noqa: E402
from handover_gym.detectors.pipeline import make_paper_detector  # noqa: E402
from handover_gym.detectors.rvm import RVMClassifier  # noqa: E402
from handover_gym.detectors.streaming import StreamingDetector  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
MODEL_CARD = REPO / "detectors" / "models" / "wpt-rvm.json"


def naive_decision(pipe: Pipeline, window: np.ndarray) -> np.ndarray:
    """Straightforward decision: full ``pywt.WaveletPacket`` trees + scikit-learn predict."""
    union = pipe.named_steps["features"]
    energy_branch = dict(union.transformer_list)["energy"]
    selected = energy_branch.named_steps["fisher"].get_support(indices=True)
    energies, subbands = [], []
    for sig in window:
        wp = pywt.WaveletPacket(sig, "db4", mode="periodization", maxlevel=6)
        e0 = float(np.sum(sig * sig))
        for j in range(1, 7):
            energies += [np.sum(node.data**2) / e0 if e0 > 0 else 0.0 for node in wp.get_level(j)]
        sub = wp["aaaaa"].data
        span = sub.max() - sub.min()
        subbands.append((sub - sub.min()) / span if span > 0 else np.zeros_like(sub))
    feats = np.concatenate([np.asarray(energies)[selected], *subbands])[None, :]
    return np.asarray(pipe[-2:].predict_proba(feats)[0])


def _median_us(fn: Any, n: int) -> tuple[float, float]:
    """(median wall-clock µs per call, mean CPU µs per call) over ``n`` calls of ``fn``.

    The median of short calls shrugs off preemption; the CPU mean is what the process used
    (on a shared machine long calls are preempted, which inflates their wall-clock median).
    """
    times = []
    cpu = time.process_time()
    for _ in range(n):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times) * 1e6, (time.process_time() - cpu) / n * 1e6


def mcnemar_p(a_right: np.ndarray, b_right: np.ndarray) -> float:
    """Exact two-sided McNemar p-value of two classifiers' paired right/wrong test outcomes."""
    n01 = int(np.sum(a_right & ~b_right))
    n10 = int(np.sum(~a_right & b_right))
    n = n01 + n10
    if n == 0:
        return 1.0
    k = min(n01, n10)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


def _timed_fit(make: Any, Z: np.ndarray, y: np.ndarray) -> tuple[Any, float, float]:
    """Fit ``make()``; return (model, wall-clock s, CPU s)."""
    w, c = time.perf_counter(), time.process_time()
    model = make().fit(Z, y)
    return model, time.perf_counter() - w, time.process_time() - c


def _verdict(ok: bool) -> str:
    return "met" if ok else "NOT met"


#: One timed fit: (model, wall-clock s, CPU s).
_Fit = tuple[Any, float, float]


def _interleaved_fits(
    Z: np.ndarray, y: np.ndarray, n_ours: int
) -> tuple[Any, list[_Fit], dict[str, list[_Fit]]]:
    """``n_ours`` fits of ours with each fastrvm setting fitted once in between; returns the
    fastrvm module (None if not installed), our fits and fastrvm's by row name."""
    ours_runs = []
    fast_runs: dict[str, list[_Fit]] = {}
    try:
        import fastrvm
    except ImportError:
        fastrvm = None
        print("fastrvm is not installed: 'pip install fastrvm' to compare (optional extra)")
    # fastrvm's default fits no bias; fit_intercept=True is the model ours fits (bias kept)
    configs: list[dict[str, Any]] = [{}, {"fit_intercept": True}]
    for rep in range(n_ours):  # ours, each fastrvm setting once in between
        ours_runs.append(_timed_fit(RVMClassifier, Z, y))
        if fastrvm is None or rep >= len(configs):
            continue
        kw, g = configs[rep], ours_runs[0][0].gamma_
        name = "fastrvm.RVC(" + ", ".join(f"{k}={v}" for k, v in kw.items()) + ")"
        fast_runs[name] = [
            _timed_fit(lambda kw=kw, g=g: fastrvm.RVC(kernel="rbf", gamma=g, **kw), Z, y)
        ]
    return fastrvm, ours_runs, fast_runs


def _fit_row(runs: list[_Fit], n_rv: int, Z_test: np.ndarray, y_test: np.ndarray) -> dict:
    """A row of the fit table: median times of ``runs``, the first fit's test accuracy and
    its right / wrong test windows (``right``, dropped before the row is returned)."""
    model = runs[0][0]
    return {
        "fit_s": statistics.median(r[1] for r in runs),
        "fit_cpu_s": statistics.median(r[2] for r in runs),
        "n_fits": len(runs),
        "test_accuracy": float(model.score(Z_test, y_test)),
        "relevance_vectors": n_rv,
        "right": model.predict(Z_test) == y_test,
    }


def _as_accurate(a: float, b: float, one_window: float) -> bool:
    """Accuracy ``a`` at most one test window below ``b``."""
    return a >= b - one_window - 1e-9


def _wider_gamma_row(
    ours: Any, Z: np.ndarray, y: np.ndarray, Z_test: np.ndarray, y_test: np.ndarray, target: float
) -> tuple[str, dict] | None:
    """Ours at the first RBF width (0.5-2 x) as accurate as ``target`` (within one test
    window; chosen on the test windows: this is a speed comparison), 3 fits timed."""
    one_window = 1.0 / len(y_test)
    for scale in (0.5, 0.7, 1.4, 2.0):
        runs = [_timed_fit(lambda s=scale: RVMClassifier(gamma=ours.gamma_ * s), Z, y)]
        if _as_accurate(runs[0][0].score(Z_test, y_test), target, one_window):
            runs += [
                _timed_fit(lambda s=scale: RVMClassifier(gamma=ours.gamma_ * s), Z, y)
                for _ in range(2)
            ]
            name = f"ours, gamma x {scale}"
            return name, _fit_row(runs, len(runs[0][0].relevance_vectors_), Z_test, y_test)
        print(f"(ours at gamma x {scale}: {100 * runs[0][0].score(Z_test, y_test):.2f} %)")
    return None


def _print_fit_table(
    rows: dict[str, dict[str, Any]], Z: np.ndarray, gamma: float, fastrvm: Any, n_test: int
) -> None:
    """Each row against ours (CPU-time ratio, accuracy difference, McNemar p: added to the
    rows), printed as a table."""
    base = rows["ours (RVMClassifier)"]
    print(f"\nRVM fits, {Z.shape[0]} x {Z.shape[1]} features, 3 classes, gamma {gamma:.4g}")
    if fastrvm is not None:
        import importlib.metadata as md

        print(
            f"(fastrvm {md.version('fastrvm')}; x ours = CPU time / ours; accuracy difference "
            f"and exact McNemar p vs ours on the {n_test} paired test windows)"
        )
    print(
        f"{'':34s} {'fits':>4s} {'wall (s)':>8s} {'CPU (s)':>8s} {'x ours':>7s} "
        f"{'test acc':>9s} {'vs ours':>8s} {'p':>6s} {'RVs':>5s}"
    )
    for name, r in rows.items():
        r["vs_ours_cpu"] = r["fit_cpu_s"] / base["fit_cpu_s"]
        r["accuracy_difference"] = r["test_accuracy"] - base["test_accuracy"]
        r["mcnemar_p"] = mcnemar_p(r["right"], base["right"])
        print(
            f"{name:34s} {r['n_fits']:4d} {r['fit_s']:8.3f} {r['fit_cpu_s']:8.3f} "
            f"{r['vs_ours_cpu']:7.2f} {100 * r['test_accuracy']:8.2f}% "
            f"{100 * r['accuracy_difference']:+7.2f}% {r['mcnemar_p']:6.3f} "
            f"{r['relevance_vectors']:5d}"
        )


def _same_accuracy_comparisons(
    rows: dict[str, dict[str, Any]], one_window: float
) -> list[dict[str, Any]]:
    """Each fastrvm setting against the fastest row of ours at least as accurate (within one
    test window)."""
    comparisons = []
    for name, r in rows.items():
        if not name.startswith("fastrvm"):
            continue
        mine = [
            (k, v)
            for k, v in rows.items()
            if not k.startswith("fastrvm")
            and _as_accurate(v["test_accuracy"], r["test_accuracy"], one_window)
        ]
        if mine:
            k, v = min(mine, key=lambda kv: kv[1]["fit_cpu_s"])
            comparisons.append(
                {
                    "fastrvm": name,
                    "ours": k,
                    "speedup_cpu": r["fit_cpu_s"] / v["fit_cpu_s"],
                    "speedup_wall": r["fit_s"] / v["fit_s"],
                    "accuracy_difference": v["test_accuracy"] - r["test_accuracy"],
                }
            )
    return comparisons


def compare_fits(
    Z: np.ndarray,
    y: np.ndarray,
    Z_test: np.ndarray,
    y_test: np.ndarray,
    quick: bool,
) -> dict[str, Any]:
    """Our RVM and (if installed) ``fastrvm.RVC`` on the same features and RBF width,
    interleaved; prints a table and returns the figures.

    Times are medians of the fits of a row, wall clock and CPU time of this process; the
    ratios use CPU time (on a shared machine the wall clock also counts the waits for a core;
    both are single-threaded here). "Same accuracy": ours at most one test window less
    accurate than the fastrvm row it is compared with.
    """
    fastrvm, ours_runs, fast_runs = _interleaved_fits(Z, y, 3 if quick else 5)
    ours = ours_runs[0][0]
    rows: dict[str, dict[str, Any]] = {}
    rows["ours (RVMClassifier)"] = _fit_row(ours_runs, len(ours.relevance_vectors_), Z_test, y_test)
    for name, runs in fast_runs.items():
        rows[name] = _fit_row(runs, len(runs[0][0].relevance_), Z_test, y_test)
    base = rows["ours (RVMClassifier)"]
    one_window = 1.0 / len(y_test)
    fast_default = rows.get("fastrvm.RVC()")
    if fast_default is not None and not _as_accurate(
        base["test_accuracy"], fast_default["test_accuracy"], one_window
    ):
        # fastrvm's defaults are more accurate: look for an RBF width of ours that is as accurate
        wider = _wider_gamma_row(ours, Z, y, Z_test, y_test, fast_default["test_accuracy"])
        if wider is not None:
            rows[wider[0]] = wider[1]
    _print_fit_table(rows, Z, ours.gamma_, fastrvm, len(y_test))
    for r in rows.values():
        del r["right"]
    return {
        "gamma": ours.gamma_,
        "iterations": [int(v) for v in ours.n_iter_],
        "rows": rows,
        "same_accuracy_comparisons": _same_accuracy_comparisons(rows, one_window),
    }


def bundled_card(path: Path = MODEL_CARD) -> dict[str, Any]:
    """Relevance vectors and held-out accuracy from the bundled model's card."""
    card = json.loads(path.read_text())
    meta = card.get("metadata", {})
    return {
        "card": str(path.relative_to(REPO)) if path.is_relative_to(REPO) else str(path),
        "n_relevance_vectors": int(
            meta.get("n_relevance_vectors", card.get("n_relevance_vectors"))
        ),
        "test_accuracy": float(meta.get("test_accuracy", card.get("test_accuracy"))),
    }


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    parser.add_argument("--json", help="also write the results to this JSON file")
    return parser


def _test_stream(reps: int) -> np.ndarray:
    """A seeded wrench stream long enough for 60 filling periods and ``reps`` timed ones."""
    rng = np.random.default_rng(0)
    stream = rng.normal(scale=0.2, size=(20 * (reps + 60), 6))
    stream[:, 2] += np.sin(np.arange(len(stream)) / 300.0)
    return stream


def _time_pushes(det: Any, stream: np.ndarray, reps: int, check: bool) -> tuple[float, float]:
    """One streaming decision = one push of a 20-sample period (hop 20 at 50 Hz): the window
    filled by 60 periods, then ``reps`` pushes timed (``check``: each makes one decision)."""
    for i in range(60):  # fill the window
        det.push(stream[20 * i : 20 * (i + 1)], 0.02 * i, 0.001)
    k = iter(range(60, 60 + reps))

    def one_push() -> None:
        i = next(k)
        out = det.push(stream[20 * i : 20 * (i + 1)], 0.02 * i, 0.001)
        if check:
            assert len(out) == 1

    return _median_us(one_push, reps)


def _print_decisions(results: dict[str, Any], raw: dict[str, float]) -> None:
    """The machine and the decision costs, streaming against the straightforward way."""
    mach = results["machine"]
    stream_us, stream_cpu_us = raw["stream_us"], raw["stream_cpu_us"]
    naive_us, naive_cpu_us = raw["naive_us"], raw["naive_cpu_us"]
    print(f"\nmachine: {mach['cpu']}, nproc {mach['nproc']}, load average {mach['load_avg_1min']}")
    print(f"features: {results['n_features']}, relevance vectors: {results['n_relevance_vectors']}")
    print(
        f"streaming decision (push of 20 samples): {stream_us:8.1f} µs median wall, "
        f"{stream_cpu_us:.1f} µs mean CPU"
    )
    print(
        f"pywt.WaveletPacket + sklearn predict   : {naive_us:8.1f} µs median wall, "
        f"{naive_cpu_us:.1f} µs mean CPU"
    )
    nb = results["bundled_relevance_vectors"]
    print(f"bundled 'wpt-rvm' ({nb} RVs) decision    : {raw['bundled_us']:8.1f} µs")
    print(f"speed-up (CPU time)                    : {raw['speedup']:8.1f} x")
    print(f"same probabilities                     : max |diff| = {raw['diff']:.2e}")


def _fastrvm_target(fits: dict[str, Any]) -> tuple[str, bool]:
    """The "RVM fit >= 5 x fastrvm, same accuracy" target's value and verdict."""
    comps = fits["same_accuracy_comparisons"]
    # the least favourable same-accuracy comparison counts (fastrvm's defaults are its most
    # accurate setting here; fit_intercept=True is the model class ours fits)
    best = min(comps, key=lambda c: c["speedup_cpu"]) if comps else None
    fast_default = fits["rows"].get("fastrvm.RVC()")
    default_note = (
        f"; fastrvm defaults: {fast_default['vs_ours_cpu']:.2f} x, accuracy "
        f"{-100 * fast_default['accuracy_difference']:+.2f} % (p {fast_default['mcnemar_p']:.2f})"
        if fast_default
        else ""
    )
    value = (
        f"{best['speedup_cpu']:.2f} x CPU ({best['speedup_wall']:.2f} x wall), "
        f"{best['ours']} vs {best['fastrvm']}, accuracy "
        f"{100 * best['accuracy_difference']:+.2f} %{default_note}"
        if best
        else "no comparison (fastrvm missing or no setting of ours as accurate)"
    )
    return value, bool(best and best["speedup_cpu"] >= 5.0)


def _targets(
    raw: dict[str, float], fits: dict[str, Any], card: dict[str, Any]
) -> list[tuple[str, str, bool]]:
    """Each target (README's speed section): its name, the measured value, whether met."""
    stream_us, speedup = raw["stream_us"], raw["speedup"]
    ours = fits["rows"]["ours (RVMClassifier)"]
    return [
        ("streaming decision <= 60 µs (median wall)", f"{stream_us:.1f} µs", stream_us <= 60.0),
        (
            "streaming >= 40 x pywt + sklearn (CPU)",
            f"{speedup:.1f} x ({raw['naive_us'] / stream_us:.1f} x median wall)",
            speedup >= 40.0,
        ),
        (
            "RVM fit <= 1 s (paper-size set, CPU time)",
            f"{ours['fit_cpu_s']:.3f} s CPU ({ours['fit_s']:.3f} s wall)",
            ours["fit_cpu_s"] <= 1.0,
        ),
        ("RVM fit >= 5 x fastrvm, same accuracy", *_fastrvm_target(fits)),
        (
            "bundled model <= 15 relevance vectors",
            f"{card['n_relevance_vectors']} ({card['card']})",
            card["n_relevance_vectors"] <= 15,
        ),
        (
            "bundled model >= 97 % held-out accuracy",
            f"{100 * card['test_accuracy']:.2f} %",
            card["test_accuracy"] >= 0.97,
        ),
    ]


def main(argv: list[str] | None = None) -> dict[str, Any]:
    args = _parser().parse_args(argv)
    reps = 300 if args.quick else 2000
    mach = machine()

    data = make_synthetic_dataset(213, 80, seed=0)
    w_tr, y_tr = data.part("train")
    w_te, y_te = data.part("test")
    X_tr = windows_to_channels(w_tr)
    pipe = make_paper_detector().fit(X_tr, y_tr)
    det = StreamingDetector.from_pipeline(pipe)
    n_rv = len(pipe.named_steps["clf"].relevance_vectors_)

    stream = _test_stream(reps)
    stream_us, stream_cpu_us = _time_pushes(det, stream, reps, check=True)
    # -- the same with the bundled model
    bundled = load_detector("wpt-rvm")
    bundled_us, _ = _time_pushes(bundled, stream, reps, check=False)

    # -- the straightforward way, on the window the detector just used
    sig = force_torque_signals(stream[20 * (60 + reps) - 1024 : 20 * (60 + reps)])
    ref = naive_decision(pipe, sig)
    diff = float(np.abs(ref - det.probabilities).max())
    naive_us, naive_cpu_us = _median_us(lambda: naive_decision(pipe, sig), max(50, reps // 10))

    # -- RVM fits on the 639 x 77 features, three classes, beside fastrvm
    Z = pipe[:-1].transform(X_tr)
    fits = compare_fits(Z, y_tr, pipe[:-1].transform(windows_to_channels(w_te)), y_te, args.quick)
    ours = fits["rows"]["ours (RVMClassifier)"]
    card = bundled_card()

    speedup = naive_cpu_us / stream_cpu_us  # CPU time: the long naive calls get preempted
    results: dict[str, Any] = {
        "machine": mach,
        "n_features": int(Z.shape[1]),
        "n_train": int(Z.shape[0]),
        "n_relevance_vectors": n_rv,
        "stream_decision_us": round(stream_us, 1),
        "naive_decision_us": round(naive_us, 1),
        "stream_decision_cpu_us": round(stream_cpu_us, 1),
        "naive_decision_cpu_us": round(naive_cpu_us, 1),
        "speedup": round(speedup, 1),
        "max_probability_difference": diff,
        "rvm_fit_s": round(ours["fit_s"], 3),
        "rvm_fit_cpu_s": round(ours["fit_cpu_s"], 3),
        "rvm_fit_iterations": fits["iterations"],
        "streaming_plan_split_level": int(det.plan.split),
        "bundled_decision_us": round(bundled_us, 1),
        "bundled_relevance_vectors": int(bundled.spec.relevance_vectors.shape[0]),
        "fits": fits,
        "bundled_card": card,
    }
    raw = {
        "stream_us": stream_us,
        "stream_cpu_us": stream_cpu_us,
        "naive_us": naive_us,
        "naive_cpu_us": naive_cpu_us,
        "bundled_us": bundled_us,
        "speedup": speedup,
        "diff": diff,
    }
    _print_decisions(results, raw)
    targets = _targets(raw, fits, card)
    print("\ntargets:")
    for name, value, ok in targets:
        print(f"  {name:42s} {_verdict(ok):8s} {value}")
    results["targets"] = {name: {"value": value, "met": ok} for name, value, ok in targets}
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=1, default=float)
    return results


if __name__ == "__main__":
    main()
