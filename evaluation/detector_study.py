"""``handover-gym detector-report --out DIR``: the LAAS detector study, on HandOver-v1 data.

By default it records the in-loop HandOver-v1 recordings the bundled model is trained on
(:mod:`handover_gym.evaluation.detector_loop`, the defaults and seed of ``train-detector``,
:data:`~handover_gym.evaluation.detector_train.LOOP_DEFAULTS`), then writes ``DIR/report.md``,
``DIR/results.json`` and the figures with

1. **the paper's tables on v1 data**: :func:`~handover_gym.detectors.report.run_study` (the
   paper's exact pipeline, ``make_paper_detector``: Table 1 ablations, Table 2 RVM vs SVM and
   our baselines, Figs. 13-14, the confusion matrix) on the paper's split sizes, 213 training
   and 80 test windows per class sampled from the recordings' training and held-out episodes;
2. **the detector in the loop** (:mod:`handover_gym.evaluation.detector_inloop`): per-decision
   precision and recall on the held-out episodes and the detector-trigger policy's outcomes on
   held-out seeded episodes, for each candidate of the family, the baselines (SVM, kNN, force
   threshold) and the bundled model file.

``--dataset`` / ``--source synthetic`` / ``--protocol paper`` run part 1 only on a window
dataset (the paper's window protocol on HandOver-v0, or synthetic signals), as before. One
BLAS thread, so the fit times are comparable between runs.

``--check DIR`` runs afresh (into ``--out``, or a temporary directory) and compares every figure
with ``DIR/results.json`` within its stated tolerance
(:mod:`handover_gym.evaluation.detector_check`, the report's "Reproducibility" section): a
table of figure, committed, fresh, tolerance and ok, exit code 1 on a breach.

Example::

    handover-gym detector-report --out docs/reports/detector
    handover-gym detector-report --check docs/reports/detector --no-progress
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from handover_gym.detectors.dataset import load_dataset
from handover_gym.detectors.fileio import atomic_write
from handover_gym.detectors.report import PAPER, markdown, run_study, write_figures

from .detector_check import reproducibility_markdown
from .detector_data import add_dataset_arguments, make_dataset
from .detector_train import LOOP_COUNTS, LOOP_DEFAULTS

__all__ = ["main"]

#: Windows per class of the paper's split (639 training, 240 test windows).
PAPER_SPLIT = (213, 80)


def _json_ready(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    if isinstance(value, float | np.floating):
        return None if not math.isfinite(float(value)) else float(value)
    if isinstance(value, np.integer):
        return int(value)
    return value


def _inloop(args: argparse.Namespace, data: Any) -> tuple[str, dict[str, Any]]:
    from handover_gym.detectors import load_detector
    from handover_gym.detectors.decision_labels import COLLISION_HOLD, GRASP_SHARE
    from handover_gym.detectors.model_io import load_spec
    from handover_gym.detectors.pipeline import make_paper_detector
    from handover_gym.policies.scripted import GRASP_THRESHOLD, LOAD_SHARE_GATE

    from . import detector_inloop as il

    seeds = list(il.TRIGGER_SEEDS[: args.trigger_episodes])
    estimators = {n: make_paper_detector(**kw) for n, kw in il.CANDIDATES.items()}
    estimators.update({n: make() for n, make in il.BASELINES.items()})
    table = il.compare(
        data,
        estimators,
        per_class={"collision": args.per_class, "grasp": args.per_class, "noise": args.noise},
        contact_noise=args.contact_noise,
        trigger_seeds=seeds,
        sample_seed=args.loop_seed,
        progress=not args.no_progress,
    )
    bundled = load_detector("wpt-rvm")
    card = load_spec("wpt-rvm").metadata
    trig = il.trigger_scores(
        bundled,
        seeds,
        policy_kwargs=il.SELECTION_POLICY,
        progress=not args.no_progress,
        desc="wpt-rvm file",
    )
    trig.pop("rows")
    gated = il.trigger_scores(bundled, seeds, progress=not args.no_progress, desc="wpt-rvm gated")
    gated.pop("rows")
    table["bundled wpt-rvm (model file)"] = {
        "fit_seconds": float(card.get("fit_seconds") or float("nan")),
        "n_train": None,
        "window_accuracy": float(card.get("test_accuracy") or float("nan")),
        "n_test_windows": card.get("n_test_windows"),
        "decisions": il.decision_scores(data, bundled, "test"),
        "trigger": trig,
        "n_vectors": len(bundled.spec.relevance_vectors),
    }
    meta = {
        "command": args.command,
        "n_train_episodes": sum(ep.part == "train" for ep in data.episodes),
        "n_test_episodes": sum(ep.part == "test" for ep in data.episodes),
        "n_trigger": len(seeds),
        "per_class": {"collision": args.per_class, "grasp": args.per_class, "noise": args.noise},
        "contact_noise": args.contact_noise,
        "trigger_seeds": (seeds[0], seeds[-1]),
        "grasp_share": GRASP_SHARE,
        "collision_hold": COLLISION_HOLD,
        "bundled_variant": card.get("variant"),
        "policy": (
            "without its load-share gate (`load_share=None`: the detector's own calls decide) "
            f"and with a grasp threshold of {il.SELECTION_POLICY['threshold']:g} (the other "
            "arguments are the defaults); the last row is the bundled file with every "
            f"default: grasp threshold {GRASP_THRESHOLD:g}, load-share gate at "
            f"{100 * LOAD_SHARE_GATE:.0f} % of the weight"
        ),
        "extra_trigger_rows": {
            f"bundled wpt-rvm (model file), grasp threshold {GRASP_THRESHOLD:g}, load-share "
            f"gate {100 * LOAD_SHARE_GATE:.0f} %": gated
        },
    }
    text = il.markdown(table, chosen=card.get("variant"), meta=meta)
    results = {
        name: {k: v for k, v in row.items() if k not in ("estimator", "trigger_rows")}
        for name, row in table.items()
    }
    return text, {"meta": meta, "detectors": results}


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="handover-gym detector-report",
        description="The LAAS detector study (Tables 1-2, Figs. 13-14) on HandOver-v1 data, "
        "and the detector in the loop.",
    )
    parser.add_argument("--out", help="output directory (required unless --check)")
    parser.add_argument(
        "--check",
        metavar="DIR",
        help="run fresh (into --out, or a temporary directory) and compare with DIR/results.json "
        "within each figure's tolerance (evaluation/detector_check.py); exit code 1 on a breach",
    )
    parser.add_argument(
        "--protocol",
        choices=("loop", "paper"),
        default="loop",
        help="loop (default): HandOver-v1 recordings and the in-loop study; paper: the paper's "
        "window protocol (HandOver-v0 or synthetic), tables only",
    )
    parser.add_argument("--loop-dataset", help="saved loop recordings instead of recording")
    for name in LOOP_COUNTS:
        parser.add_argument(
            "--" + name.replace("_", "-"), type=int, default=LOOP_DEFAULTS[name], metavar="N"
        )
    parser.add_argument("--loop-seed", type=int, default=LOOP_DEFAULTS["seed"])
    parser.add_argument("--dataset", help="window dataset (.npz/.json): paper tables only")
    add_dataset_arguments(parser)
    parser.add_argument("--quick", action="store_true", help="shorter subband sweep")
    parser.add_argument("--no-progress", action="store_true")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``handover-gym detector-report``."""
    raw = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(raw)
    args.command = shlex.join(["handover-gym", "detector-report", *raw])
    if args.check:
        return _check(args, raw)
    if not args.out:
        print("handover-gym detector-report: error: --out is required", file=sys.stderr)
        return 2
    out = Path(args.out)
    t_start = time.perf_counter()
    paper_only = args.protocol == "paper" or bool(args.dataset) or args.source != "env"
    try:
        for name in LOOP_COUNTS:
            if getattr(args, name) < 1:
                raise ValueError(f"--{name.replace('_', '-')} must be >= 1")
        out.mkdir(parents=True, exist_ok=True)
        loop_text, loop_res = "", None
        if paper_only:
            if args.dataset:
                data = load_dataset(args.dataset)
            else:
                data = make_dataset(
                    args.source, args.train_per_class, args.test_per_class, args.seed
                )
        else:
            from handover_gym.detectors.recording import load_loop_dataset

            from .detector_loop import record_loop_dataset

            loop = (
                load_loop_dataset(args.loop_dataset)
                if args.loop_dataset
                else record_loop_dataset(
                    args.train_episodes,
                    args.test_episodes,
                    seed=args.loop_seed,
                    progress=not args.no_progress,
                )
            )
            data = loop.paired(*PAPER_SPLIT, rng=args.loop_seed)
            loop_text, loop_res = _inloop(args, loop)
        with threadpool_limits(limits=1):
            res = run_study(data, quick=args.quick)
        write_figures(res, out)
        text = markdown(res, command=args.command)
        if loop_text:
            text = text.rstrip("\n") + "\n\n" + loop_text
        text = text.rstrip("\n") + "\n\n" + reproducibility_markdown()
        atomic_write(out / "report.md", text.encode())
        doc = {"ours": res, "paper": PAPER}
        if loop_res is not None:
            doc["inloop"] = loop_res
        atomic_write(out / "results.json", json.dumps(_json_ready(doc), indent=1).encode())
    except (ValueError, OSError) as exc:
        print(f"handover-gym detector-report: {exc}", file=sys.stderr)
        return 2
    t1 = res["table1"]
    print(
        f"wrote {out / 'report.md'} in {time.perf_counter() - t_start:.0f} s: "
        f"error E {t1['E']['error_pct']:.2f} %, S {t1['S']['error_pct']:.2f} %, "
        f"E+S {t1['E+S']['error_pct']:.2f} %; RVM {res['table2']['RVM']['vectors']} vectors, "
        f"SVM {res['table2']['SVM']['vectors']} vectors"
    )
    return 0


def _check(args: argparse.Namespace, raw: list[str]) -> int:
    """``--check DIR``: a fresh run, then its figures against ``DIR/results.json``."""
    import tempfile

    from .detector_check import check_table, compare

    committed_path = Path(args.check) / "results.json"
    try:
        committed = json.loads(committed_path.read_text())
    except (OSError, ValueError) as exc:
        print(
            f"handover-gym detector-report: --check: cannot read {committed_path}: {exc}",
            file=sys.stderr,
        )
        return 2
    rest = [a for i, a in enumerate(raw) if a != "--check" and (i == 0 or raw[i - 1] != "--check")]
    rest = [a for a in rest if not a.startswith("--check=")]
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or tmp
        if not args.out:
            rest += ["--out", out]
        code = main(rest)
        if code != 0:
            return code
        fresh = json.loads((Path(out) / "results.json").read_text())
    rows = compare(committed, fresh)
    print(check_table(rows))
    breaches = [r.figure for r in rows if not r.ok]
    print(
        f"{len(rows) - len(breaches)} of {len(rows)} figures within tolerance of {committed_path}"
    )
    return 1 if breaches else 0
