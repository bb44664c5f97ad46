"""Where two machines part: the detector pipeline stage by stage under emulated machines.

The committed detector report (``handover-gym detector-report``) came out differently on an
Intel Xeon and on an AMD EPYC (``docs/reports/detector/report.md``, section
"Reproducibility"). This study emulates other machines on this one and walks the pipeline
stage by stage, each stage fed the *reference* run's inputs, so that a difference is charged
to the stage that makes it and not to one upstream:

1. **physics**: every call of the scene's physics (``HandOverScene.run``) during the
   recordings, its inputs (the arm's, gripper's and partner's set-points and limits, the
   applied forces), the MuJoCo state before it and the sensor rows after it, hashed: the first
   call whose inputs differ says which Python computation parted, and a call with equal inputs
   and state but different output would be MuJoCo's own;
2. **windows**: the recorded F/T streams (float32) and their labels;
3. **features**: the 252 WPT relative energies and the 64 min-max scaled level-5 subband
   values of the reference windows;
4. **Fisher**: the Fisher scores of the reference energies and the 13 kept;
5. **RVM**: the paper's RVM fitted on the reference 77 features (relevance vectors, test
   probabilities), with one BLAS thread (as every fit of the package) and with two;
6. **chain**: the whole paper pipeline on the setting's own windows (what a user sees);
7. **in the loop**: the bundled model replayed on the setting's own held-out recordings (its
   per-decision calls) and the detector-trigger policy with it on a few held-out seeds.

The settings are child processes with ``OPENBLAS_CORETYPE`` (the OpenBLAS kernels of another
CPU: numpy and scipy each bundle an OpenBLAS, ``threadpoolctl`` names the kernels they load)
and the BLAS thread count. Kernels this CPU lacks (AVX-512 ones such as ``SkylakeX``) end in
an illegal instruction and are not among them. Then the Fisher selection's stability under
floating-point noise on the features (1 ulp, 1e-12 relative) and the RVM's under the same.

The dataset is reduced (``--train-episodes 16 --test-episodes 8``, 8 / 4 windows per class:
about 2 CPU-minutes per setting); ``--loop-dataset PATH`` adds the stability measurements on
saved recordings (the report's own: ``train-detector --save-loop-dataset``).

Example::

    python studies/reproducibility.py --out docs/reports/reproducibility
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shlex
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from handover_gym.detectors.fileio import atomic_write
from handover_gym.detectors.tables import markdown_table

__all__ = ["SETTINGS", "main", "selection_stability", "ulp_noise"]

#: Emulated machines: environment variables of a child process (the reference first).
SETTINGS: dict[str, dict[str, str]] = {
    "reference": {},
    "1 BLAS thread": {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
    "Sandybridge kernels": {"OPENBLAS_CORETYPE": "Sandybridge"},
    "Prescott kernels": {"OPENBLAS_CORETYPE": "Prescott"},
}
#: The paper's number of kept energies.
N_ENERGY = 13
#: Draws of each floating-point perturbation.
N_DRAWS = 20
#: Held-out trigger episodes of the in-loop stage.
N_TRIGGER = 8

_Float = NDArray[np.float64]


def _digest(*arrays: Any) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(b"-" if a is None else np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def ulp_noise(x: _Float, rng: np.random.Generator) -> _Float:
    """Each value moved by one unit in the last place, up or down at random.

    >>> x = np.array([1.0, 2.0])
    >>> d = ulp_noise(x, np.random.default_rng(0)) - x
    >>> bool(np.all((d != 0) & (np.abs(d) <= np.spacing(x))))
    True
    """
    up = rng.random(x.shape) < 0.5
    return np.where(up, np.nextafter(x, np.inf), np.nextafter(x, -np.inf))


# -- the child process: one setting ---------------------------------------------------------------


@contextmanager
def _physics_trace(calls: list[list[str]]) -> Iterator[None]:
    """Hash every ``HandOverScene.run``: its inputs, the state before, the sensor rows after."""
    import mujoco

    from handover_gym.envs.handover_scene import HandOverScene

    original = HandOverScene.run

    def traced(
        self: Any, arm: Any, gripper: Any, hand: Any, fingers: Any, *a: Any, **k: Any
    ) -> Any:
        m, d = self.model, self.data
        spec = mujoco.mjtState.mjSTATE_PHYSICS
        state = np.empty(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, state, spec)
        limits = [*a, *k.values()]
        inputs = [_digest(arm), _digest(gripper), _digest(hand), _digest(fingers)]
        inputs += [_digest(d.qfrc_applied), _digest(*limits), _digest(state)]
        out = original(self, arm, gripper, hand, fingers, *a, **k)
        calls.append([*inputs, _digest(out)])
        return out

    setattr(HandOverScene, "run", traced)  # noqa: B010  (patched for the trace, then restored)
    try:
        yield
    finally:
        setattr(HandOverScene, "run", original)  # noqa: B010


#: The traced quantities of one physics call, in the order ``_physics_trace`` stores them.
TRACE_FIELDS = (
    "arm set-points",
    "gripper set-point",
    "partner hand",
    "partner fingers",
    "applied forces",
    "force limits",
    "MuJoCo state before",
    "sensor rows after",
)


def _blas() -> list[str]:
    from threadpoolctl import threadpool_info

    return [
        f"{Path(i['filepath']).name}: {i.get('architecture')}, {i['num_threads']} threads"
        for i in threadpool_info()
        if i["internal_api"] == "openblas"
    ]


def _features(windows: _Float) -> tuple[_Float, _Float]:
    from handover_gym.detectors.features import windows_to_channels
    from handover_gym.detectors.transformers import WPTFeatures

    X = windows_to_channels(windows)
    energies = WPTFeatures(use_subband=False).fit(X).transform(X)
    subband = WPTFeatures(use_energy=False).fit(X).transform(X)
    return energies, subband


def _fisher(energies: _Float, y: NDArray[Any]) -> tuple[_Float, NDArray[np.intp]]:
    from handover_gym.detectors.transformers import FisherSelector

    sel = FisherSelector(k=N_ENERGY).fit(energies, y)
    return sel.scores_, sel.get_support(indices=True)


def _rvm(X: _Float, y: NDArray[Any], X_test: _Float, threads: int) -> dict[str, Any]:
    from threadpoolctl import threadpool_limits

    from handover_gym.detectors.rvm import RVMClassifier, kernel_matrix, resolve_gamma

    clf = RVMClassifier(random_state=0)
    with threadpool_limits(limits=threads):
        clf.fit(X, y)  # the fit pins one thread itself: the kernel matrix below does not
        K = kernel_matrix(X_test, X, "rbf", resolve_gamma("scale", X))
    return {
        "vectors": len(clf.relevance_vectors_),
        "rv": _digest(clf.relevance_vectors_),
        "proba": clf.predict_proba(X_test),
        "pred": clf.predict(X_test).astype(str),
        "kernel": K,
    }


def _record(args: argparse.Namespace, calls: list[list[str]]) -> Any:
    from handover_gym.evaluation.detector_loop import record_loop_dataset

    with _physics_trace(calls):
        return record_loop_dataset(
            args.train_episodes, args.test_episodes, seed=args.seed, progress=False
        )


def _inloop(loop: Any) -> dict[str, Any]:
    import handover_gym.evaluation.detector_inloop as il
    from handover_gym.detectors import load_detector
    from handover_gym.detectors.replay import replay

    bundled = load_detector("wpt-rvm")
    res = replay(loop, bundled, part="test")
    seeds = il.TRIGGER_SEEDS[:N_TRIGGER]
    trig = il.trigger_scores(bundled, seeds, policy_kwargs=il.SELECTION_POLICY)
    delays = [r.release_delay_from_contact for r in trig.pop("rows")]
    return {
        "inloop_calls": np.asarray(res.y_pred).astype(str),
        "inloop_proba": np.asarray(res.proba),
        "inloop_delays": np.asarray([np.nan if d is None else d for d in delays]),
    }


def _chain(own: Any) -> dict[str, Any]:
    """The paper pipeline fitted on the setting's own windows."""
    from handover_gym.detectors.features import windows_to_channels
    from handover_gym.detectors.pipeline import make_paper_detector

    train = own.split == "train"
    pipe = make_paper_detector().fit(windows_to_channels(own.windows[train]), own.labels[train])
    energy = pipe.named_steps["features"].transformer_list[0][1][-1]
    pred = pipe.predict(windows_to_channels(own.windows[~train])).astype(str)
    return {
        "chain_selected": energy.get_support(indices=True),
        "chain_vectors": len(pipe.named_steps["clf"].relevance_vectors_),
        "chain_error": float(np.mean(pred != own.labels[~train])),
        "chain_pred": pred,
    }


def _worker(args: argparse.Namespace) -> None:
    """One setting: every stage, the reference's inputs read from (or written to) ``--work``."""
    work = Path(args.work)
    calls: list[list[str]] = []
    loop = _record(args, calls)
    own = loop.paired(args.per_class_train, args.per_class_test, rng=args.seed)
    if args.setting == "reference":
        np.savez(work / "inputs.npz", windows=own.windows, labels=own.labels, split=own.split)
    ref = np.load(work / "inputs.npz")
    train, y = ref["split"] == "train", ref["labels"]
    energies, subband = _features(ref["windows"])
    if args.setting == "reference":
        ref_energies = energies
        np.save(work / "energies.npy", energies)
        np.save(work / "subband.npy", subband)
    else:
        ref_energies = np.load(work / "energies.npy")
    scores, selected = _fisher(ref_energies[train], y[train])
    ref_sel = _fisher(np.load(work / "energies.npy")[train], y[train])[1]
    X = np.hstack([ref_energies[:, ref_sel], np.load(work / "subband.npy")])
    out: dict[str, Any] = {"blas": np.asarray(_blas()), "trace": np.asarray(calls)}
    out.update(energies=energies, subband=subband, scores=scores, selected=selected)
    for threads in (1, 2):
        fit = _rvm(X[train], y[train], X[~train], threads)
        out.update({f"rvm{threads}_{k}": v for k, v in fit.items()})
    out.update(_chain(own))
    out.update(_inloop(loop))
    for i, ep in enumerate(loop.episodes):
        out[f"stream{i}"] = ep.stream
        out[f"labels{i}"] = np.asarray(ep.labels).astype(str)
    np.savez(work / f"{args.setting}.npz", **out)


# -- the parent: compare the settings with the reference ------------------------------------------


def _rel(a: _Float, b: _Float) -> float:
    """Largest relative difference (0 when bit-identical)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        return float("inf")
    scale = np.maximum(np.abs(a), np.abs(b))
    d = np.abs(a - b)
    return float(np.max(np.divide(d, scale, out=np.zeros_like(d), where=scale > 0), initial=0.0))


def _same(a: Any, b: Any) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def _physics_row(ref: NDArray[Any], run: NDArray[Any]) -> str:
    """The first physics call that parts, which of its traced quantities differ, and the
    calls whose inputs and state agree but whose output does not (MuJoCo's own)."""
    n = min(len(ref), len(run))
    diff = ref[:n] != run[:n]
    rows = np.nonzero(diff.any(axis=1))[0]
    if rows.size == 0 and len(ref) == len(run):
        return f"bit-identical ({len(ref)} calls)"
    first = int(rows[0]) if rows.size else n
    names = [TRACE_FIELDS[j] for j in np.nonzero(diff[first])[0]] if rows.size else ["length"]
    own = int(np.sum(~diff[:, :-1].any(axis=1) & diff[:, -1]))
    return (
        f"call {first} of {len(ref)} first differs in: {', '.join(names)}; "
        f"{own} calls with equal inputs and state but different output"
    )


def _windows_row(ref: Any, run: Any) -> str:
    n = sum(k.startswith("stream") for k in ref.files)
    same = diverged = relabelled = 0
    small = 0.0
    for i in range(n):
        a, b = ref[f"stream{i}"], run[f"stream{i}"]
        relabelled += not _same(ref[f"labels{i}"], run[f"labels{i}"])
        if _same(a, b):
            same += 1
            continue
        d = float(np.max(np.abs(a.astype(np.float64) - b))) if a.shape == b.shape else np.inf
        if d > 1e-3:
            diverged += 1
        else:
            small = max(small, d)
    if same == n and relabelled == 0:
        return f"bit-identical ({n} episodes, their labels too)"
    return (
        f"{same} of {n} episodes bit-identical; {n - same - diverged} within {small:.2g} N "
        f"(float32 last bits), {diverged} diverged (> 1 mN); labels differ in {relabelled}"
    )


def _stage_rows(ref: Any, run: Any) -> list[tuple[str, str]]:
    """One (stage, finding) pair per stage of one setting against the reference."""

    def fit(t: int) -> str:
        same = ref[f"rvm{t}_rv"] == run[f"rvm{t}_rv"]
        keys = (f"rvm{t}_proba", f"rvm{t}_kernel")
        if same and all(_same(ref[k], run[k]) for k in keys):
            return f"bit-identical ({int(run[f'rvm{t}_vectors'])} vectors)"
        return (
            f"{int(run[f'rvm{t}_vectors'])} vectors (reference {int(ref[f'rvm{t}_vectors'])}), "
            f"relevance set {'same' if same else 'differs'}; test probabilities max |d| "
            f"{np.max(np.abs(ref[f'rvm{t}_proba'] - run[f'rvm{t}_proba'])):.2g}, "
            f"{int(np.sum(ref[f'rvm{t}_pred'] != run[f'rvm{t}_pred']))} calls differ; "
            f"RBF kernel max rel. {_rel(ref[f'rvm{t}_kernel'], run[f'rvm{t}_kernel']):.2g}"
        )

    sel_changed = len(set(ref["chain_selected"]) ^ set(run["chain_selected"])) // 2
    d = np.abs(ref["inloop_delays"] - run["inloop_delays"])
    return [
        ("BLAS loaded", "; ".join(run["blas"])),
        ("1. physics (scene calls)", _physics_row(ref["trace"], run["trace"])),
        ("2. recorded windows", _windows_row(ref, run)),
        ("3. WPT energies", f"max rel. {_rel(ref['energies'], run['energies']):.2g}"),
        ("3. scaled subband", f"max rel. {_rel(ref['subband'], run['subband']):.2g}"),
        ("4. Fisher scores", f"max rel. {_rel(ref['scores'], run['scores']):.2g}"),
        ("4. Fisher selection", "same" if _same(ref["selected"], run["selected"]) else "differs"),
        ("5. RVM fit, 1 BLAS thread", fit(1)),
        ("5. RVM fit, 2 BLAS threads", fit(2)),
        (
            "6. chain on own windows",
            f"{sel_changed} of {N_ENERGY} energies differ; {int(run['chain_vectors'])} vectors "
            f"(reference {int(ref['chain_vectors'])}); test error "
            f"{100 * float(run['chain_error']):.2f} % (reference "
            f"{100 * float(ref['chain_error']):.2f} %)",
        ),
        (
            "7. bundled model, own recordings",
            f"{int(np.sum(ref['inloop_calls'] != run['inloop_calls']))} of "
            f"{len(ref['inloop_calls'])} decisions differ"
            if ref["inloop_calls"].shape == run["inloop_calls"].shape
            else "decision counts differ",
        ),
        (
            f"7. trigger policy, {N_TRIGGER} held-out seeds",
            f"release delays max |d| {np.nanmax(d, initial=0.0):.3f} s",
        ),
    ]


# -- floating-point noise -------------------------------------------------------------------------


def _relative_noise(scale: float) -> Callable[[_Float, np.random.Generator], _Float]:
    def noise(x: _Float, rng: np.random.Generator) -> _Float:
        return x * (1.0 + scale * rng.standard_normal(x.shape))

    return noise


#: The perturbations of the stability measurements: name -> noise function.
NOISES: dict[str, Callable[[_Float, np.random.Generator], _Float]] = {
    "1 ulp": ulp_noise,
    "1e-12 relative": _relative_noise(1e-12),
    "1e-7 relative (float32 windows)": _relative_noise(1e-7),
}


def selection_stability(
    energies: _Float, y: NDArray[Any], draws: int = N_DRAWS, seed: int = 0
) -> dict[str, Any]:
    """How many of the kept energies change under each of :data:`NOISES`, and the margin.

    Returns
    -------
    dict
        ``changed`` {noise: [energies changed per draw]}, ``margin_rel`` (the 13th score minus
        the 14th, over the 13th), ``scores`` (the 13th and 14th).

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> y = np.repeat([0, 1, 2], 20)
    >>> X = rng.random((60, 30)) + y[:, None] * np.linspace(0, 1, 30)
    >>> res = selection_stability(X, y, draws=2)
    >>> res["changed"]["1 ulp"], res["margin_rel"] > 0
    ([0, 0], True)
    """
    scores, base = _fisher(energies, y)
    rng = np.random.default_rng(seed)
    changed = {}
    for name, noise in NOISES.items():
        changed[name] = [
            len(set(base) ^ set(_fisher(noise(energies, rng), y)[1])) // 2 for _ in range(draws)
        ]
    top = np.sort(scores)[::-1]
    k = min(N_ENERGY, top.size - 1)
    return {
        "changed": changed,
        "margin_rel": float((top[k - 1] - top[k]) / top[k - 1]),
        "scores": [float(top[k - 1]), float(top[k])],
    }


def rvm_stability(work: Path, draws: int = 5, seed: int = 0) -> list[tuple[str, int, int]]:
    """The reference RVM refitted on its features with 1e-12 relative noise: (draw, vectors,
    test calls that differ from the unperturbed fit)."""
    ref = np.load(work / "reference.npz")
    inputs = np.load(work / "inputs.npz")
    train, y = inputs["split"] == "train", inputs["labels"]
    X = np.hstack([ref["energies"][:, ref["selected"]], ref["subband"]])
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(draws):
        fit = _rvm(NOISES["1e-12 relative"](X[train], rng), y[train], X[~train], 1)
        rows.append((f"draw {i}", fit["vectors"], int(np.sum(fit["pred"] != ref["rvm1_pred"]))))
    return rows


# -- running it -----------------------------------------------------------------------------------


def _run_settings(args: argparse.Namespace, work: Path) -> dict[str, float]:
    """The reference first (it writes the shared inputs), then the others two at a time."""
    script = str(Path(__file__).resolve())
    counts = [
        f"--{k}={getattr(args, k.replace('-', '_'))}"
        for k in ("train-episodes", "test-episodes", "per-class-train", "per-class-test", "seed")
    ]

    def start(name: str) -> tuple[subprocess.Popen[bytes], float]:
        env = {**os.environ, **SETTINGS[name]}
        cmd = [sys.executable, script, "--worker", "--setting", name, "--work", str(work)]
        return subprocess.Popen([*cmd, *counts], env=env), time.perf_counter()

    seconds: dict[str, float] = {}
    names = list(SETTINGS)
    for batch in ([names[0]], *(names[i : i + 2] for i in range(1, len(names), 2))):
        procs = {name: start(name) for name in batch}
        for name, (proc, t0) in procs.items():
            if proc.wait() != 0:
                raise RuntimeError(f"setting {name!r} failed with exit code {proc.returncode}")
            seconds[name] = time.perf_counter() - t0
    return seconds


def _stability_lines(title: str, res: dict[str, Any]) -> list[str]:
    rows = [
        (name, ", ".join(str(c) for c in changed), max(changed))
        for name, changed in res["changed"].items()
    ]
    return [
        f"### {title}",
        "",
        f"13th and 14th Fisher scores {res['scores'][0]:.10g} and {res['scores'][1]:.10g}: "
        f"margin {res['margin_rel']:.3g} of the 13th.",
        "",
        markdown_table(("noise on the energies", "energies changed per draw", "most"), rows),
        "",
    ]


def _report(
    args: argparse.Namespace, work: Path, seconds: dict[str, float], extra: list[str]
) -> str:
    ref = np.load(work / "reference.npz")
    runs = {name: np.load(work / f"{name}.npz") for name in SETTINGS if name != "reference"}
    stages = {name: _stage_rows(ref, run) for name, run in runs.items()}
    header = ("stage", *runs)
    rows = [
        (stage, *(stages[name][i][1] for name in runs))
        for i, (stage, _) in enumerate(next(iter(stages.values())))
    ]
    inputs = np.load(work / "inputs.npz")
    train, y = inputs["split"] == "train", inputs["labels"]
    stab = selection_stability(ref["energies"][train], y[train])
    lines = [
        "# Reproducibility: where machines part",
        "",
        f"Made by `{args.command}` (`studies/reproducibility.py`) on this machine "
        f"({_cpu()}); {args.train_episodes} training and {args.test_episodes} held-out "
        f"episodes recorded (seed {args.seed}), {args.per_class_train} / {args.per_class_test} "
        "windows per class: a reduced dataset (the detector report records 240 and 120 and "
        "samples 213 / 80 per class), the same pipeline. Seconds per setting: "
        + ", ".join(f"{k} {v:.0f}" for k, v in seconds.items())
        + ".",
        "",
        "## Stage by stage, each setting against the reference (default settings)",
        "",
        "Each stage is fed the reference's inputs (stage 3 the reference windows, 4 the "
        "reference energies, 5 the reference 77 features); stages 1, 2, 6 and 7 are the "
        "setting's own recordings.",
        "",
        markdown_table(header, rows),
        "",
        "Where each setting first parts from the reference:",
        "",
        *(f"- {name}: {_first_parting(stages[name])}" for name in runs),
        "",
        "## Fisher selection under floating-point noise",
        "",
        *_stability_lines("The reduced dataset (reference energies)", stab),
        *extra,
        "## The RVM under floating-point noise (1e-12 relative on its 77 features)",
        "",
        markdown_table(("draw", "relevance vectors", "test calls differing"), rvm_stability(work)),
        f"\nUnperturbed: {int(ref['rvm1_vectors'])} relevance vectors.",
        "",
    ]
    return "\n".join(lines)


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown CPU"


def _full_stability(path: str, seed: int) -> list[str]:
    """The stability on saved recordings, the detector report's windows drawn from them."""
    from handover_gym.detectors.recording import load_loop_dataset

    loop = load_loop_dataset(path)
    data = loop.paired(213, 80, rng=seed)
    train = data.split == "train"
    energies, _ = _features(data.windows[train])
    n = loop.meta.get("n_episodes", {})
    title = (
        f"The detector report's windows: 213 per class from {n.get('train')} training "
        f"episodes (`--loop-dataset`, recorded with seed {loop.meta.get('seed')} by env code "
        f"{str(loop.meta.get('env_code_digest'))[:16]}...)"
    )
    return _stability_lines(title, selection_stability(energies, data.labels[train]))


def _first_parting(rows: list[tuple[str, str]]) -> str:
    """The first of the isolated stages (1-5) whose finding is not "identical"."""
    for stage, finding in rows:
        if stage[0] in "12345" and not finding.startswith(("bit-identical", "max rel. 0", "same")):
            return f"{stage}: {finding}"
    return "nowhere (stages 1-5 bit-identical)"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="docs/reports/reproducibility")
    parser.add_argument("--train-episodes", type=int, default=16)
    parser.add_argument("--test-episodes", type=int, default=8)
    parser.add_argument("--per-class-train", type=int, default=8)
    parser.add_argument("--per-class-test", type=int, default=4)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--loop-dataset", help="saved recordings: the stability on them too")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--setting", choices=list(SETTINGS), help=argparse.SUPPRESS)
    parser.add_argument("--work", help=argparse.SUPPRESS)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run every setting, compare them, write ``OUT/report.md``."""
    raw = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(raw)
    if args.worker:
        _worker(args)
        return 0
    for name in ("train_episodes", "test_episodes", "per_class_train", "per_class_test"):
        if getattr(args, name) < 1:
            raise SystemExit(f"--{name.replace('_', '-')} must be >= 1")
    args.command = shlex.join(["python", "studies/reproducibility.py", *raw])
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        seconds = _run_settings(args, work)
        extra = _full_stability(args.loop_dataset, args.seed) if args.loop_dataset else []
        text = _report(args, work, seconds, extra)
    atomic_write(out / "report.md", text.encode())
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
