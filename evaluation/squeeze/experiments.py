"""The squeeze study's experiments: datasets -> classifiers -> a :class:`StudyResults` object.

Every classifier's hyperparameters are chosen on the validation part and it is scored once on
the test part, as in the CTU study: the kNNs' k from :data:`KNN_GRID`, the SVM's kernel, C and
gamma from :data:`handover_gym.detectors.haptic.SVM_GRID` (each grid point fitted on the
training part; the time of the whole search is its training time), the LSTM's number of
epochs (up to ``StudyConfig.lstm_epochs``, checked every 5 on validation, in one training run;
its hidden size ``StudyConfig.lstm_hidden`` is fixed: the study's LSTM took two days to
train). The feature classifiers run on the nine time-domain features of
:mod:`handover_gym.detectors.timeseries` computed once per dataset (what
``FeatureKNNClassifier`` / ``FeatureSVMClassifier`` compute inside).
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from handover_gym.detectors.haptic.classifiers import SVM_GRID, LSTMClassifier, RawKNNClassifier
from handover_gym.detectors.timeseries import time_domain_features
from handover_gym.envs.squeeze.grippers import get_gripper
from handover_gym.evaluation.squeeze.protocol import (
    DatasetSpec,
    SqueezeDataset,
    generate_dataset,
    merge_datasets,
    study_protocol,
)

__all__ = ["CLASSIFIERS", "KNN_GRID", "Score", "StudyConfig", "StudyResults", "run_experiments"]

CLASSIFIERS: tuple[str, ...] = ("raw-kNN", "feature-kNN", "feature-SVM", "LSTM")
#: k of both kNNs, chosen on validation.
KNN_GRID: tuple[int, ...] = (1, 3, 5, 7)

Array = NDArray[Any]


@dataclass(frozen=True)
class StudyConfig:
    """What the study runs (``--quick`` shrinks it).

    ``scale`` multiplies every dataset size of the protocol (1.0 = the study's sizes).
    """

    scale: float = 1.0
    lstm_hidden: int = 32
    lstm_epochs: int = 80
    icub_folds: int = 5
    seed: int = 0
    save_data: str | None = None


QUICK = StudyConfig(scale=0.12, lstm_hidden=8, lstm_epochs=8, icub_folds=3)


@dataclass(frozen=True)
class Score:
    """Test result of one classifier on one dataset."""

    accuracy: float
    val_accuracy: float
    fit_seconds: float
    params: dict[str, Any]
    y_true: Array
    y_pred: Array


@dataclass
class StudyResults:
    """Everything the figures and the report need (JSON-able through :meth:`summary`)."""

    config: StudyConfig
    specs: dict[str, dict[str, Any]] = field(default_factory=dict)
    scores: dict[tuple[str, str], Score] = field(default_factory=dict)
    ablation: dict[tuple[str, str], float] = field(default_factory=dict)
    transfer: dict[tuple[str, str, str], float] = field(default_factory=dict)
    pca: dict[str, dict[str, Any]] = field(default_factory=dict)
    icub: dict[str, Any] = field(default_factory=dict)
    generation: dict[str, float] = field(default_factory=dict)
    seconds: float = 0.0

    def accuracy(self, dataset: str, classifier: str) -> float:
        """Test accuracy (NaN if not run)."""
        sc = self.scores.get((dataset, classifier))
        return float("nan") if sc is None else sc.accuracy

    def summary(self) -> dict[str, Any]:
        """Plain-JSON numbers (no per-sample predictions)."""
        return {
            "config": self.config.__dict__,
            "datasets": self.specs,
            "accuracy": {f"{d} / {c}": s.accuracy for (d, c), s in self.scores.items()},
            "params": {f"{d} / {c}": s.params for (d, c), s in self.scores.items()},
            "fit_seconds": {f"{d} / {c}": s.fit_seconds for (d, c), s in self.scores.items()},
            "ablation": {f"{d} / {k}": v for (d, k), v in self.ablation.items()},
            "transfer": {f"{a} -> {b} / {c}": v for (a, b, c), v in self.transfer.items()},
            "pca": {g: {k: v for k, v in p.items() if k != "points"} for g, p in self.pca.items()},
            "icub": self.icub,
            "generation": self.generation,
            "seconds": self.seconds,
        }


# ------------------------------------------------------------------------- classifiers


def _features(x: Array, n_channels: int, dt: float) -> Array:
    return np.nan_to_num(time_domain_features(x, n_channels=n_channels, dt=dt), nan=0.0)


def _select(fits: list[tuple[dict[str, Any], Any, float]]) -> tuple[dict[str, Any], Any, float]:
    """The grid point with the best validation accuracy (first on ties)."""
    return max(fits, key=lambda f: f[2])


def _feature_model(kind: str, params: dict[str, Any]) -> Any:
    from sklearn.neighbors import KNeighborsClassifier
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    if kind == "feature-kNN":
        return make_pipeline(StandardScaler(), KNeighborsClassifier(n_neighbors=params["k"]))
    return make_pipeline(StandardScaler(), SVC(**params))


def _grid(kind: str) -> list[dict[str, Any]]:
    if kind in ("raw-kNN", "feature-kNN"):
        return [{"k": k} for k in KNN_GRID]
    points: list[dict[str, Any]] = []
    for block in SVM_GRID:
        keys = list(block)
        points += [dict(zip(keys, v, strict=True)) for v in itertools.product(*block.values())]
    return points


def _make(kind: str, params: dict[str, Any], n_channels: int, cfg: StudyConfig) -> Any:
    if kind == "raw-kNN":
        return RawKNNClassifier(n_neighbors=params["k"], n_channels=n_channels)
    if kind == "LSTM":
        return LSTMClassifier(
            n_channels=n_channels,
            hidden_size=params["hidden"],
            epochs=cfg.lstm_epochs,
            random_state=cfg.seed,
        )
    return _feature_model(kind, params)


def evaluate(
    kind: str,
    data: dict[str, tuple[Array, Array]],
    n_channels: int,
    cfg: StudyConfig,
) -> tuple[Score, Any]:
    """Choose ``kind``'s hyperparameters on ``data["val"]``, score on ``data["test"]``.

    ``data`` maps ``"train"``, ``"val"``, ``"test"`` to (inputs, labels); feature classifiers
    get feature rows, the others series rows. Returns the score and the chosen fitted model.
    """
    k = len(np.unique(data["train"][1]))
    grid = [{"hidden": cfg.lstm_hidden}] if kind == "LSTM" else _grid(kind)
    fits = []
    t0 = time.perf_counter()
    for params in grid:
        if "k" in params and params["k"] > len(data["train"][0]) - 1:
            continue
        model = _make(kind, params, n_channels, cfg)
        if kind == "LSTM":  # epochs chosen on validation during the one training run
            model.fit(*data["train"], X_val=data["val"][0], y_val=data["val"][1])
            params = {**params, "epochs": model.best_epoch_}
        else:
            model.fit(*data["train"])
        val = float(np.mean(model.predict(data["val"][0]) == data["val"][1])) if k else 0.0
        fits.append((params, model, val))
    fit_s = time.perf_counter() - t0
    params, model, val = _select(fits)
    pred = np.asarray(model.predict(data["test"][0]))
    acc = float(np.mean(pred == data["test"][1]))
    return Score(acc, val, fit_s, params, data["test"][1], pred), model


def _inputs(ds: SqueezeDataset, dt: float) -> dict[str, dict[str, tuple[Array, Array]]]:
    series = {p: ds.part(p) for p in ("train", "val", "test")}
    feats = {p: (_features(x, ds.n_channels, dt), y) for p, (x, y) in series.items()}
    return {"series": series, "features": feats}


def _data_for(kind: str, inputs: dict[str, dict[str, tuple[Array, Array]]]) -> Any:
    return inputs["features" if kind.startswith("feature") else "series"]


# ---------------------------------------------------------------------------- the study


def _generate(cfg: StudyConfig, progress: bool) -> tuple[dict[str, SqueezeDataset], float, int]:
    """The protocol's datasets, the merged Barrett datasets and the SoftHand "s" views."""
    specs: list[DatasetSpec] = [s.scaled(cfg.scale) for s in study_protocol()]
    t0 = time.perf_counter()
    out = {s.name: generate_dataset(s, cfg.seed, progress) for s in specs}
    seconds = time.perf_counter() - t0
    n = sum(len(d.y) for d in out.values())
    for act in ("a1", "a3"):
        parts = [d for k, d in out.items() if k.startswith(f"barrett everyday {act} ")]
        out[f"barrett everyday {act} merged"] = merge_datasets(
            f"barrett everyday {act} merged", parts
        )
    base = [d for k, d in out.items() if k.startswith("barrett") and "merged" not in k]
    out["barrett everyday all merged"] = merge_datasets("barrett everyday all merged", base)
    for k in [k for k in out if k.startswith("softhand")]:
        out[k + " s"] = out[k].squeeze_only()
    if cfg.save_data:
        from pathlib import Path

        from handover_gym.evaluation.squeeze.protocol import save_dataset

        for k, d in out.items():
            save_dataset(d, Path(cfg.save_data) / k.replace(" ", "_").replace("%", "pct"))
    return out, seconds, n


def _classify_all(
    res: StudyResults, datasets: dict[str, SqueezeDataset], progress: bool
) -> dict[str, dict[str, Any]]:
    """Every classifier on every dataset; returns the fitted models and inputs per dataset."""
    from tqdm import tqdm

    fitted: dict[str, dict[str, Any]] = {}
    for name in tqdm(list(datasets), desc="classifiers", disable=not progress, leave=False):
        ds = datasets[name]
        dt = 1.0 / float(ds.meta["sample_rate"])
        inputs = _inputs(ds, dt)
        fitted[name] = {"inputs": inputs, "models": {}}
        for kind in CLASSIFIERS:
            score, model = evaluate(kind, _data_for(kind, inputs), ds.n_channels, res.config)
            res.scores[(name, kind)] = score
            fitted[name]["models"][kind] = model
        res.specs[name] = {
            "gripper": ds.meta["gripper"],
            "object_set": ds.meta["object_set"],
            "sizes": [int(np.sum(ds.split == p)) for p in ("train", "val", "test")],
            "part": ds.meta.get("part", "sq"),
            "n_channels": ds.n_channels,
            "command": ds.meta["command"],
            "merged": ds.meta.get("merged", []),
        }
    return fitted


def _ablation(res: StudyResults, datasets: dict[str, SqueezeDataset]) -> None:
    """Fewer channels: one channel alone on the 2-finger grippers (feature-SVM, its chosen
    parameters); the Barrett Hand without its 96 tactile cells (raw-kNN, its chosen k)."""
    for name, ds in datasets.items():
        if ds.meta["gripper"] == "barrett" and "merged" not in name:
            _barrett_without_tactile(res, name, ds)
        if ds.meta["gripper"] not in ("2f85", "rg6"):
            continue
        dt = 1.0 / float(ds.meta["sample_rate"])
        params = res.scores[(name, "feature-SVM")].params
        n = ds.X.shape[1] // 2
        for ch, label in enumerate(("position", "effort")):
            one = ds._replace(X=ds.X[:, ch * n : (ch + 1) * n], meta={**ds.meta, "n_channels": 1})
            feats = _inputs(one, dt)["features"]
            model = _feature_model("feature-SVM", params).fit(*feats["train"])
            res.ablation[(name, label)] = float(
                np.mean(model.predict(feats["test"][0]) == feats["test"][1])
            )


#: The Barrett Hand's joint and torque channels (the 8 encoders and 3 fingertip torques).
BARRETT_NON_TACTILE = 11


def _barrett_without_tactile(res: StudyResults, name: str, ds: SqueezeDataset) -> None:
    n = ds.X.shape[1] // ds.n_channels
    keep = ds.X[:, : BARRETT_NON_TACTILE * n]
    sub = ds._replace(X=keep, meta={**ds.meta, "n_channels": BARRETT_NON_TACTILE})
    k = res.scores[(name, "raw-kNN")].params["k"]
    model = RawKNNClassifier(n_neighbors=k, n_channels=BARRETT_NON_TACTILE)
    model.fit(*sub.part("train"))
    x, y = sub.part("test")
    res.ablation[(name, "joints+torques")] = float(np.mean(model.predict(x) == y))


def _pad(x: Array, n_channels: int, width: int) -> Array:
    chans = x.reshape(len(x), n_channels, -1)[:, :, :width]
    out = np.full((len(x), n_channels, width), np.nan, dtype=x.dtype)
    out[:, :, : chans.shape[2]] = chans
    return out.reshape(len(x), -1)


#: (train dataset, test dataset) pairs of the transfer experiments.
def _transfer_pairs(names: list[str]) -> list[tuple[str, str]]:
    pairs = []
    for n in names:
        if n.startswith("softhand") and not n.endswith(" s"):
            pairs += [(n + " s", n), (n, n + " s")]  # between parts
            if " a1 " in n:
                pairs += [(n, n.replace(" a1 ", " a2 ")), (n.replace(" a1 ", " a2 "), n)]
        if n.startswith("barrett") and " a1 " in n and "merged" not in n:
            pairs += [(n, n.replace(" a1 ", " a3 ")), (n.replace(" a1 ", " a3 "), n)]
    speeds = [n for n in names if n.startswith("2f85 foams6 ")]
    pairs += [(a, b) for a in speeds for b in speeds]
    return pairs


def _transfer(
    res: StudyResults, datasets: dict[str, SqueezeDataset], fitted: dict[str, dict[str, Any]]
) -> None:
    """Classifiers trained on one dataset (chosen on its validation part), tested on another."""
    for a, b in _transfer_pairs(list(datasets)):
        src, dst = datasets[a], datasets[b]
        dt = 1.0 / float(dst.meta["sample_rate"])
        for kind in ("raw-kNN", "feature-SVM"):
            model = fitted[a]["models"][kind]
            x, y = dst.part("test")
            if kind == "raw-kNN":
                # NaN padding does not change the raw kNN (it resamples the valid samples), so
                # the source model is refitted on its training part padded to the wider of the
                # two widths: the test series are never cut to the source's length
                width = max(src.X.shape[1], dst.X.shape[1]) // dst.n_channels
                if width * dst.n_channels > src.X.shape[1]:
                    xs, ys = src.part("train")
                    params = res.scores[(a, kind)].params
                    model = _make(kind, params, src.n_channels, res.config)
                    model.fit(_pad(xs, src.n_channels, width), ys)
                pred = model.predict(_pad(x, dst.n_channels, width))
            else:
                pred = model.predict(_features(x, dst.n_channels, dt))
            res.transfer[(a, b, kind)] = float(np.mean(pred == y))


#: The dataset of each hand whose feature space the PCA shows.
PCA_DATASETS: dict[str, str] = {
    "2f85": "2f85 everyday 0.68%",
    "rg6": "rg6 everyday",
    "softhand": "softhand everyday a1 fast",
    "barrett": "barrett everyday a1 0.6",
}


def _pca(res: StudyResults, fitted: dict[str, dict[str, Any]]) -> None:
    """PCA of the scaled features (all splits) of one dataset per hand."""
    from sklearn.decomposition import PCA
    from sklearn.preprocessing import StandardScaler

    for g, name in PCA_DATASETS.items():
        feats = fitted[name]["inputs"]["features"]
        x = np.vstack([feats[p][0] for p in ("train", "val", "test")])
        y = np.concatenate([feats[p][1] for p in ("train", "val", "test")])
        z = StandardScaler().fit_transform(x)
        pca = PCA(n_components=min(10, *z.shape), random_state=res.config.seed).fit(z)
        ratio = pca.explained_variance_ratio_
        res.pca[g] = {
            "dataset": name,
            "n_features": int(x.shape[1]),
            "first_two": float(ratio[:2].sum()),
            "ratios": [float(r) for r in ratio[:5]],
            "points": (pca.transform(z)[:, :2], y),
        }


def _icub(res: StudyResults) -> None:
    """The classifiers on the bundled real iCub grasps, stratified k-fold cross-validation."""
    from sklearn.model_selection import StratifiedKFold

    from handover_gym.detectors.haptic.icub import grasps_to_series, load_icub_dataset
    from handover_gym.envs.realdata import data_dir

    root = data_dir("icub-grasp") / "iCubGraspDataset"
    data = load_icub_dataset(root)
    x, n_channels = grasps_to_series(data.grasps, ("encoders", "tactile_max"))
    y = np.array(data.labels)
    cfg = res.config
    folds = StratifiedKFold(cfg.icub_folds, shuffle=True, random_state=cfg.seed)
    out: dict[str, Any] = {
        "root": "envs/data/real/icub-grasp/iCubGraspDataset",
        "n_grasps": len(y),
        "classes": sorted(set(y)),
        "n_channels": n_channels,
        "folds": cfg.icub_folds,
        "accuracy": {},
    }
    for kind in CLASSIFIERS:
        accs = []
        for tr, te in folds.split(x, y):
            # fixed hyperparameters: too few grasps for a validation part
            p: dict[str, Any] = {"kernel": "rbf", "C": 10.0}
            if kind != "feature-SVM":
                p = {"k": 3} if "kNN" in kind else {"hidden": cfg.lstm_hidden}
            if kind.startswith("feature"):
                f = _features(x, n_channels, 1.0)
                model = _feature_model(kind, p).fit(f[tr], y[tr])
                pred = model.predict(f[te])
            else:
                model = _make(kind, p, n_channels, cfg).fit(x[tr], y[tr])
                pred = model.predict(x[te])
            accs.append(float(np.mean(pred == y[te])))
        out["accuracy"][kind] = (float(np.mean(accs)), float(np.std(accs)))
    res.icub = out


def run_experiments(cfg: StudyConfig, progress: bool = True) -> StudyResults:
    """Generate the protocol's datasets and run every experiment of the study."""
    t0 = time.perf_counter()
    res = StudyResults(cfg)
    datasets, gen_s, n = _generate(cfg, progress)
    res.generation = {"squeezes": float(n), "seconds": gen_s}
    fitted = _classify_all(res, datasets, progress)
    _ablation(res, datasets)
    _transfer(res, datasets, fitted)
    _pca(res, fitted)
    _icub(res)
    res.seconds = time.perf_counter() - t0
    return res


def gripper_of(dataset: str) -> str:
    """Hand name of a dataset name (its first word)."""
    return get_gripper(dataset.split()[0]).name
