"""Haptic object classifiers of the CTU thesis, with scikit-learn's estimator interface.

All take 2-D inputs ``(n_series, n_channels * n_samples)``: channel-major rows (all samples of
channel 0, then channel 1, ...), right-padded with NaN when the series have different lengths
(a squeeze at 1.6 mm/s lasts ≈ 40× longer than one at 131 mm/s). NaN inside a series (a
dropped sample) is moved to its end (:func:`compact_nan`).

* :class:`RawKNNClassifier`: k nearest neighbours on the raw series, each channel resampled to
  a fixed length over its valid samples and standardised.
* :class:`FeatureKNNClassifier`: k nearest neighbours on the nine time-domain features per
  channel (:mod:`handover_gym.detectors.timeseries`), standardised.
* :class:`FeatureSVMClassifier`: support vector machine on the same scaled features, kernel,
  C and gamma chosen by a stratified grid search.
* :class:`LSTMClassifier`: a small torch LSTM on the raw series (padded variable-length
  batches, seeded, CPU).

The maths lives in flat functions (:func:`resample_series`, :func:`channel_standardise`) and
the estimators are thin wrappers over them.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.model_selection import GridSearchCV, StratifiedKFold
from sklearn.neighbors import KNeighborsClassifier
from sklearn.pipeline import Pipeline, make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data
from torch.nn.utils.rnn import pack_padded_sequence

from handover_gym.detectors.timeseries import split_channels, time_domain_features, valid_lengths

__all__ = [
    "FeatureKNNClassifier",
    "FeatureSVMClassifier",
    "LSTMClassifier",
    "RawKNNClassifier",
    "channel_standardise",
    "compact_nan",
    "resample_series",
]

FloatArray = NDArray[np.float64]

#: The SVM grid of the thesis's feature classifier (kernel, C, gamma).
SVM_GRID: list[dict[str, list[Any]]] = [
    {"kernel": ["linear"], "C": [0.1, 1.0, 10.0, 100.0]},
    {"kernel": ["rbf"], "C": [0.1, 1.0, 10.0, 100.0], "gamma": ["scale", 0.01, 0.1, 1.0]},
]


#: Gradient-norm clipping of the LSTM's training (keeps Adam stable on long sequences).
GRAD_CLIP = 1.0


def resample_series(x: ArrayLike, n_channels: int, n_points: int) -> FloatArray:
    """Resample every channel of every series to ``n_points`` over its valid samples.

    Parameters
    ----------
    x : array_like, shape (n_series, n_channels * n_samples)
        Channel-major series, right-padded with NaN.
    n_channels : int
        Channels per row.
    n_points : int
        Samples per channel after resampling (linear interpolation over the valid part;
        a series with one valid sample is repeated, one with none gives zeros).

    Returns
    -------
    ndarray, shape (n_series, n_channels, n_points)

    Examples
    --------
    >>> resample_series([[0.0, 1.0, 2.0, np.nan, 10.0, 20.0, 30.0, np.nan]], 2, 5)
    array([[[ 0. ,  0.5,  1. ,  1.5,  2. ],
            [10. , 15. , 20. , 25. , 30. ]]])
    """
    chans = split_channels(x, n_channels)
    lengths = valid_lengths(chans)
    out = np.zeros((*chans.shape[:2], n_points))
    grid = np.linspace(0.0, 1.0, n_points)
    for n in np.unique(lengths):
        if n == 0:
            continue
        i, c = np.nonzero(lengths == n)
        seg = chans[i, c, :n]
        if n == 1:
            out[i, c] = seg[:, :1]
            continue
        pos = grid * (n - 1)
        lo = np.minimum(np.floor(pos).astype(int), n - 2)
        frac = pos - lo
        out[i, c] = seg[:, lo] * (1.0 - frac) + seg[:, lo + 1] * frac
    return out


def channel_standardise(
    chans: FloatArray, mean: FloatArray | None = None, scale: FloatArray | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Standardise ``(n_series, n_channels, n_samples)`` per channel, ignoring NaN.

    Returns the standardised array and the per-channel mean and scale used (computed from
    ``chans`` unless given; a constant channel gets scale 1).

    Examples
    --------
    >>> z, m, s = channel_standardise(np.array([[[1.0, 3.0], [10.0, 10.0]]]))
    >>> z
    array([[[-1.,  1.],
            [ 0.,  0.]]])
    """
    if mean is None or scale is None:
        finite = np.isfinite(chans).any(axis=(0, 2))
        safe = np.where(np.isfinite(chans), chans, 0.0)
        count = np.maximum(np.isfinite(chans).sum(axis=(0, 2)), 1)
        mean = np.where(finite, safe.sum(axis=(0, 2)) / count, 0.0)
        var = np.where(np.isfinite(chans), (chans - mean[None, :, None]) ** 2, 0.0)
        scale = np.sqrt(var.sum(axis=(0, 2)) / count)
        scale = np.where(scale > 1e-12, scale, 1.0)
    return (chans - mean[None, :, None]) / scale[None, :, None], mean, scale


def compact_nan(x: ArrayLike, n_channels: int) -> FloatArray:
    """Move NaN samples of every channel to its end, keeping the order of the others.

    Examples
    --------
    >>> compact_nan([[1.0, np.nan, 2.0, 5.0, 6.0, np.nan]], 2)
    array([[ 1.,  2., nan,  5.,  6., nan]])
    """
    chans = split_channels(x, n_channels)
    order = np.argsort(np.isnan(chans), axis=-1, kind="stable")
    return np.take_along_axis(chans, order, axis=-1).reshape(len(chans), -1)


def _check_n_channels(n_channels: Any, n_features: int) -> int:
    if not isinstance(n_channels, int | np.integer) or n_channels < 1:
        raise ValueError(f"n_channels: expected a positive integer, got {n_channels!r}")
    if n_features % n_channels:
        raise ValueError(
            f"n_channels: {n_features} columns do not split into {n_channels} equal channels"
        )
    return int(n_channels)


class _HapticBase(ClassifierMixin, BaseEstimator):
    """Shared input handling: 2-D, NaN padding allowed, ``n_channels`` checked."""

    n_channels: int

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.input_tags.allow_nan = True
        return tags

    def _validate(self, X: ArrayLike, reset: bool) -> FloatArray:
        arr = validate_data(self, X, reset=reset, ensure_all_finite="allow-nan", dtype=np.float64)
        if np.isinf(arr).any():
            raise ValueError("X: infinite values; only NaN (right padding) is allowed")
        _check_n_channels(self.n_channels, arr.shape[1])
        return compact_nan(arr, self.n_channels)

    def _validate_xy(self, X: ArrayLike, y: ArrayLike) -> tuple[FloatArray, NDArray[Any]]:
        arr, yy = validate_data(
            self, X, y, ensure_all_finite="allow-nan", dtype=np.float64, y_numeric=False
        )
        if np.isinf(arr).any():
            raise ValueError("X: infinite values; only NaN (right padding) is allowed")
        _check_n_channels(self.n_channels, arr.shape[1])
        check_classification_targets(yy)
        return compact_nan(arr, self.n_channels), np.asarray(yy)


class RawKNNClassifier(_HapticBase):
    """k nearest neighbours on the raw series (thesis's kNN baseline).

    Parameters
    ----------
    n_neighbors : int, default 3
    n_channels : int, default 1
        Channels per row of ``X``.
    n_points : int, default 64
        Samples per channel after resampling over the valid part of each series.
    """

    def __init__(self, n_neighbors: int = 3, n_channels: int = 1, n_points: int = 64) -> None:
        self.n_neighbors = n_neighbors
        self.n_channels = n_channels
        self.n_points = n_points

    def _transform(self, arr: FloatArray) -> FloatArray:
        chans = resample_series(arr, self.n_channels, self.n_points)
        z, _, _ = channel_standardise(chans, self.mean_, self.scale_)
        return z.reshape(len(z), -1)

    def fit(self, X: ArrayLike, y: ArrayLike) -> RawKNNClassifier:
        """Fit on series ``X`` (n_series, n_channels * n_samples) and labels ``y``."""
        arr, yy = self._validate_xy(X, y)
        if not (isinstance(self.n_points, int | np.integer) and self.n_points >= 1):
            raise ValueError(f"n_points: expected a positive integer, got {self.n_points!r}")
        chans = resample_series(arr, self.n_channels, int(self.n_points))
        _, self.mean_, self.scale_ = channel_standardise(chans)
        k = min(int(self.n_neighbors), len(arr))
        self.knn_ = KNeighborsClassifier(n_neighbors=k).fit(self._transform(arr), yy)
        self.classes_ = self.knn_.classes_
        return self

    def predict(self, X: ArrayLike) -> NDArray[Any]:
        """Predicted labels."""
        check_is_fitted(self)
        return np.asarray(self.knn_.predict(self._transform(self._validate(X, reset=False))))

    def predict_proba(self, X: ArrayLike) -> FloatArray:
        """Neighbour vote fractions, columns in ``classes_`` order."""
        check_is_fitted(self)
        arr = self._validate(X, reset=False)
        return np.asarray(self.knn_.predict_proba(self._transform(arr)))


class _FeatureBase(_HapticBase):
    dt: float

    def _features(self, arr: FloatArray) -> FloatArray:
        f = time_domain_features(arr, n_channels=self.n_channels, dt=self.dt)
        return np.nan_to_num(f, nan=0.0)


class FeatureKNNClassifier(_FeatureBase):
    """k nearest neighbours on the scaled time-domain features.

    Parameters
    ----------
    n_neighbors : int, default 3
    n_channels : int, default 1
    dt : float, default 0.02
        Sample spacing for the integral feature, s (the grippers record at 50 Hz).
    """

    def __init__(self, n_neighbors: int = 3, n_channels: int = 1, dt: float = 0.02) -> None:
        self.n_neighbors = n_neighbors
        self.n_channels = n_channels
        self.dt = dt

    def fit(self, X: ArrayLike, y: ArrayLike) -> FeatureKNNClassifier:
        """Fit on series ``X`` and labels ``y``."""
        arr, yy = self._validate_xy(X, y)
        k = min(int(self.n_neighbors), len(arr))
        self.pipeline_: Pipeline = make_pipeline(
            StandardScaler(), KNeighborsClassifier(n_neighbors=k)
        )
        self.pipeline_.fit(self._features(arr), yy)
        self.classes_ = self.pipeline_.classes_
        return self

    def predict(self, X: ArrayLike) -> NDArray[Any]:
        """Predicted labels."""
        check_is_fitted(self)
        return np.asarray(self.pipeline_.predict(self._features(self._validate(X, False))))

    def predict_proba(self, X: ArrayLike) -> FloatArray:
        """Neighbour vote fractions, columns in ``classes_`` order."""
        check_is_fitted(self)
        return np.asarray(self.pipeline_.predict_proba(self._features(self._validate(X, False))))


class FeatureSVMClassifier(_FeatureBase):
    """Support vector machine on the scaled time-domain features, tuned by grid search.

    Parameters
    ----------
    n_channels : int, default 1
    dt : float, default 0.02
        Sample spacing for the integral feature, s.
    cv : int, default 3
        Stratified folds of the grid search (fewer if a class has fewer members; no search
        with fewer than 2 per class: an RBF SVC with C=10, gamma="scale" is fitted).
    param_grid : list of dict or None
        Grid over ``kernel``, ``C`` and ``gamma``; None: :data:`SVM_GRID`.
    random_state : int or None
        Seed of the fold shuffling.
    """

    def __init__(
        self,
        n_channels: int = 1,
        dt: float = 0.02,
        cv: int = 3,
        param_grid: list[dict[str, list[Any]]] | None = None,
        random_state: int | None = None,
    ) -> None:
        self.n_channels = n_channels
        self.dt = dt
        self.cv = cv
        self.param_grid = param_grid
        self.random_state = random_state

    def fit(self, X: ArrayLike, y: ArrayLike) -> FeatureSVMClassifier:
        """Fit on series ``X`` and labels ``y``; the best grid point is in ``best_params_``."""
        arr, yy = self._validate_xy(X, y)
        feats = self._features(arr)
        _, counts = np.unique(yy, return_counts=True)
        folds = min(int(self.cv), int(counts.min()))
        base = make_pipeline(StandardScaler(), SVC(C=10.0, gamma="scale"))
        if folds >= 2 and len(counts) >= 2:
            grid = SVM_GRID if self.param_grid is None else self.param_grid
            grid = [{f"svc__{k}": v for k, v in g.items()} for g in grid]
            split = StratifiedKFold(folds, shuffle=True, random_state=self.random_state)
            search = GridSearchCV(base, grid, cv=split, error_score="raise")
            search.fit(feats, yy)
            self.pipeline_: Pipeline = search.best_estimator_
            self.best_params_ = {k.removeprefix("svc__"): v for k, v in search.best_params_.items()}
        else:
            self.pipeline_ = base.fit(feats, yy)
            self.best_params_ = {"kernel": "rbf", "C": 10.0, "gamma": "scale"}
        self.classes_ = self.pipeline_.classes_
        self.n_support_vectors_ = int(self.pipeline_[-1].n_support_.sum())
        return self

    def predict(self, X: ArrayLike) -> NDArray[Any]:
        """Predicted labels."""
        check_is_fitted(self)
        return np.asarray(self.pipeline_.predict(self._features(self._validate(X, False))))

    def decision_function(self, X: ArrayLike) -> FloatArray:
        """SVC decision values."""
        check_is_fitted(self)
        feats = self._features(self._validate(X, False))
        return np.asarray(self.pipeline_.decision_function(feats))


class LSTMClassifier(_HapticBase):
    """A small LSTM on the raw series (torch, CPU), in scikit-learn's interface.

    Each series is shortened to at most ``max_len`` steps (resampled over its valid part;
    shorter ones keep their length), standardised per channel and fed as a padded,
    variable-length batch (``pack_padded_sequence``); the last hidden state goes through a
    linear layer to the class scores. Trained with Adam and cross-entropy. Given a validation
    set (``fit(X, y, X_val=..., y_val=...)``), the number of epochs is chosen on it: the
    weights of the epoch with the best validation accuracy (checked every ``val_every``
    epochs, the earliest on ties) are kept, and that epoch is ``best_epoch_``.

    Parameters
    ----------
    n_channels : int, default 1
    hidden_size : int, default 32
    num_layers : int, default 1
    max_len : int, default 50
        Longest sequence fed to the LSTM, steps.
    epochs : int, default 60
    batch_size : int, default 32
    learning_rate : float, default 0.01
    random_state : int or None
        Seeds weight initialisation and batch shuffling (torch's global generator is left
        untouched).
    n_threads : int, default 1
        torch intra-op threads during ``fit`` / ``predict`` (restored afterwards).
    val_every : int, default 5
        Epochs between validation checks when a validation set is given.
    """

    def __init__(
        self,
        n_channels: int = 1,
        hidden_size: int = 32,
        num_layers: int = 1,
        max_len: int = 50,
        epochs: int = 60,
        batch_size: int = 32,
        learning_rate: float = 0.01,
        random_state: int | None = None,
        n_threads: int = 1,
        val_every: int = 5,
    ) -> None:
        self.n_channels = n_channels
        self.hidden_size = hidden_size
        self.num_layers = num_layers
        self.max_len = max_len
        self.epochs = epochs
        self.batch_size = batch_size
        self.learning_rate = learning_rate
        self.random_state = random_state
        self.n_threads = n_threads
        self.val_every = val_every

    def _sequences(self, arr: FloatArray) -> tuple[FloatArray, NDArray[np.int64]]:
        """(n, max_len_used, n_channels) padded with zeros, and the lengths."""
        chans = split_channels(arr, self.n_channels)
        lengths = np.maximum(valid_lengths(chans).min(axis=1), 1)
        target = np.minimum(lengths, int(self.max_len))
        width = int(target.max())
        seqs = np.zeros((len(arr), width, self.n_channels))
        for m in np.unique(lengths):
            # rows with m valid samples: resample their valid part to min(m, max_len) steps
            rows = np.flatnonzero(lengths == m)
            n = int(target[rows[0]])
            part = chans[rows][:, :, :m].reshape(len(rows), -1)
            res = resample_series(part, self.n_channels, n)
            seqs[rows, :n, :] = np.transpose(res, (0, 2, 1))
        z = (seqs - self.mean_[None, None, :]) / self.scale_[None, None, :]
        mask = np.arange(width)[None, :] < target[:, None]
        z = np.where(mask[:, :, None], z, 0.0)
        z = np.nan_to_num(z, nan=0.0)
        return z, target.astype(np.int64)

    def _check_params(self) -> None:
        names = (
            "hidden_size",
            "num_layers",
            "max_len",
            "epochs",
            "batch_size",
            "n_threads",
            "val_every",
        )
        for name in names:
            value = getattr(self, name)
            if not (isinstance(value, int | np.integer) and value >= 1):
                raise ValueError(f"{name}: expected a positive integer, got {value!r}")
        if not (self.learning_rate > 0 and math.isfinite(self.learning_rate)):
            raise ValueError(f"learning_rate: expected a positive number, got {self.learning_rate}")

    def fit(
        self,
        X: ArrayLike,
        y: ArrayLike,
        X_val: ArrayLike | None = None,
        y_val: ArrayLike | None = None,
    ) -> LSTMClassifier:
        """Train on series ``X`` and labels ``y``; the loss per epoch is in ``loss_curve_``.

        With ``X_val`` and ``y_val``, keep the weights of the epoch that classifies them best
        (``best_epoch_``, validation accuracies in ``val_curve_``).
        """
        if (X_val is None) != (y_val is None):
            raise ValueError("X_val, y_val: give both or neither")
        arr, yy = self._validate_xy(X, y)
        self._check_params()
        self.classes_, y_idx = np.unique(yy, return_inverse=True)
        chans = split_channels(arr, self.n_channels)
        _, self.mean_, self.scale_ = channel_standardise(chans)
        seqs, lengths = self._sequences(arr)
        seed = np.random.default_rng(self.random_state).integers(2**31 - 1)
        threads = torch.get_num_threads()
        torch.set_num_threads(int(self.n_threads))
        try:
            gen = torch.Generator().manual_seed(int(seed))
            with torch.random.fork_rng(devices=[]):
                torch.manual_seed(int(seed))
                self.module_ = _LSTMNet(
                    self.n_channels, int(self.hidden_size), int(self.num_layers), len(self.classes_)
                )
            xt = torch.as_tensor(seqs, dtype=torch.float32)
            lt = torch.as_tensor(lengths)
            yt = torch.as_tensor(y_idx, dtype=torch.long)
            opt = torch.optim.Adam(self.module_.parameters(), lr=float(self.learning_rate))
            loss_fn = torch.nn.CrossEntropyLoss()
            self.loss_curve_: list[float] = []
            self.val_curve_: list[tuple[int, float]] = []
            self.best_epoch_ = int(self.epochs)
            best: tuple[float, dict[str, torch.Tensor]] | None = None
            n = len(xt)
            for epoch in range(1, int(self.epochs) + 1):
                perm = torch.randperm(n, generator=gen)
                total = 0.0
                self.module_.train()
                for start in range(0, n, int(self.batch_size)):
                    idx = perm[start : start + int(self.batch_size)]
                    opt.zero_grad()
                    loss = loss_fn(self.module_(xt[idx], lt[idx]), yt[idx])
                    loss.backward()
                    torch.nn.utils.clip_grad_norm_(self.module_.parameters(), GRAD_CLIP)
                    opt.step()
                    total += float(loss.detach()) * len(idx)
                self.loss_curve_.append(total / n)
                last = epoch == int(self.epochs)
                if X_val is not None and (epoch % int(self.val_every) == 0 or last):
                    acc = float(np.mean(self._predict_now(X_val) == np.asarray(y_val)))
                    self.val_curve_.append((epoch, acc))
                    if best is None or acc > best[0]:
                        state = {k: v.clone() for k, v in self.module_.state_dict().items()}
                        best = (acc, state)
                        self.best_epoch_ = epoch
            if best is not None:
                self.module_.load_state_dict(best[1])
        finally:
            torch.set_num_threads(threads)
        return self

    def _predict_now(self, X: ArrayLike) -> NDArray[Any]:
        """Labels from the current weights (during ``fit``; threads already set)."""
        arr = self._validate(X, reset=False)
        seqs, lengths = self._sequences(arr)
        self.module_.eval()
        with torch.no_grad():
            logits = self.module_(
                torch.as_tensor(seqs, dtype=torch.float32), torch.as_tensor(lengths)
            )
        return np.asarray(self.classes_[np.argmax(logits.numpy(), axis=1)])

    def predict_proba(self, X: ArrayLike) -> FloatArray:
        """Softmax class probabilities, columns in ``classes_`` order."""
        check_is_fitted(self)
        arr = self._validate(X, reset=False)
        seqs, lengths = self._sequences(arr)
        threads = torch.get_num_threads()
        torch.set_num_threads(int(self.n_threads))
        try:
            # float64 at inference: a row's probabilities do not depend on its batch-mates
            net = copy.deepcopy(self.module_).double().eval()
            with torch.no_grad():
                logits = net(torch.as_tensor(seqs, dtype=torch.float64), torch.as_tensor(lengths))
                proba = torch.softmax(logits, dim=1).numpy().astype(np.float64)
        finally:
            torch.set_num_threads(threads)
        return proba

    def predict(self, X: ArrayLike) -> NDArray[Any]:
        """Most probable labels."""
        check_is_fitted(self)
        return np.asarray(self.classes_[np.argmax(self.predict_proba(X), axis=1)])


class _LSTMNet(torch.nn.Module):
    """LSTM over packed sequences, last hidden state -> linear class scores."""

    def __init__(self, n_inputs: int, hidden: int, layers: int, n_classes: int) -> None:
        super().__init__()
        self.lstm = torch.nn.LSTM(n_inputs, hidden, num_layers=layers, batch_first=True)
        self.head = torch.nn.Linear(hidden, n_classes)

    def forward(self, x: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        packed = pack_padded_sequence(x, lengths.cpu(), batch_first=True, enforce_sorted=False)
        _, (h, _) = self.lstm(packed)
        out: torch.Tensor = self.head(h[-1])
        return out
