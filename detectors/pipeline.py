"""The LAAS paper's detector as a scikit-learn pipeline (:func:`make_paper_detector`).

Our reading of the paper's feature set (DESIGN.md, "The source studies' facts"):

* two signals, F = |Fx + Fy + Fz| and T = |Tx + Ty + Tz|, 1024 samples each at 1 kHz; a row
  of the input is ``[F(1024), T(1024)]`` (``features.windows_to_channels``);
* the relative energies of all ``db4`` packet nodes of levels 1..6 of both signals
  (2 x 126 = 252 values; level 0 is always 1 and left out), of which the Fisher criterion keeps
  the 13 best (over both signals together);
* the first (lowest-frequency) node of level 5 of each signal, 1024 / 2**5 = 32 values each,
  so "64 values for F and T" in all, each signal's node min-max scaled to [0, 1] per window;
* 13 + 64 = 77 features, then an RVM with an RBF kernel.

The paper does not normalise the 77 features beyond this (the energies are fractions, the
subband values lie in [0, 1]), so neither does the default pipeline (``scale=None``); the RBF
width defaults to ``gamma="scale"`` = 1 / (77 * X.var()). ``scale="standard"`` or ``"minmax"``
adds a scaler before the classifier (on our simulated recordings standardising did slightly
worse than the raw features).

``use_level=True`` (ours, not the paper's; off by default) adds a third branch, ``level``: three
amplitude features per signal (:func:`~handover_gym.detectors.features.level_features`: range
and change of the level-``subband_level`` local mean, and the window's standard deviation, in
log1p / asinh of N or N·m), 2 x 3 = 6 more features, because the paper's energies and scaled
subband cannot tell a 0.3 N wiggle from a 5 N load transfer. These are not in [0, 1]: consider
``scale="standard"`` with them.
"""

from __future__ import annotations

from typing import Any, Literal

from sklearn.base import BaseEstimator
from sklearn.pipeline import FeatureUnion, Pipeline
from sklearn.preprocessing import MinMaxScaler, StandardScaler

from .rvm import RVMClassifier
from .transformers import FisherSelector, WPTFeatures

__all__ = ["PAPER_SETTINGS", "make_paper_detector"]

#: The paper's settings (DESIGN.md): window, wavelet, levels, feature counts.
PAPER_SETTINGS: dict[str, Any] = {
    "n_samples": 1024,
    "sample_rate_hz": 1000.0,
    "signals": "FT",
    "wavelet": "db4",
    "maxlevel": 6,
    "n_energy": 13,
    "subband_level": 5,
    "n_features": 77,
    "decision_rate_hz": 50.0,
}


def _feature_union(
    n_channels: int,
    wavelet: str,
    maxlevel: int,
    n_energy: int | str,
    subband_level: int,
    use_energy: bool,
    use_subband: bool,
    use_level: bool,
) -> FeatureUnion:
    """The three feature branches ``energy`` (WPT energies + Fisher selection), ``subband``
    and ``level``, in that order; a disabled one is ``"drop"``."""

    def wpt(**groups: bool) -> WPTFeatures:
        return WPTFeatures(
            n_channels=n_channels,
            wavelet=wavelet,
            maxlevel=maxlevel,
            subband_level=subband_level,
            **groups,
        )

    energy: Any = (
        Pipeline(
            [
                ("wpt", wpt(use_energy=True, use_subband=False)),
                ("fisher", FisherSelector(k=n_energy)),
            ]
        )
        if use_energy
        else "drop"
    )
    subband: Any = wpt(use_energy=False, use_subband=True) if use_subband else "drop"
    level: Any = wpt(use_energy=False, use_subband=False, use_level=True) if use_level else "drop"
    return FeatureUnion([("energy", energy), ("subband", subband), ("level", level)])


def _scaler(scale: str | None) -> Any:
    """The ``scale`` step: a scaler, or ``"passthrough"`` for None (the paper's)."""
    if scale == "standard":
        return StandardScaler()
    if scale == "minmax":
        return MinMaxScaler()
    if scale is None:
        return "passthrough"
    raise ValueError(f"scale must be 'standard', 'minmax' or None, got {scale!r}")


def make_paper_detector(
    *,
    n_channels: int = 2,
    wavelet: str = "db4",
    maxlevel: int = 6,
    n_energy: int | str = 13,
    subband_level: int = 5,
    use_energy: bool = True,
    use_subband: bool = True,
    use_level: bool = False,
    scale: Literal["standard", "minmax"] | None = None,
    classifier: BaseEstimator | None = None,
    gamma: float | str = "scale",
    **params: Any,
) -> Pipeline:
    """WPT energies (Fisher-selected) + low subband -> scaling -> RVM (RBF), as in the paper.

    Parameters
    ----------
    n_channels : int, default 2
        Signals per row (F, T).
    wavelet : str, default "db4"
    maxlevel : int, default 6
        Deepest level of the energy map.
    n_energy : int or "all", default 13
        Energies kept by the Fisher criterion.
    subband_level : int, default 5
        Level of the low subband (32 values per 1024-sample signal).
    use_energy, use_subband : bool, default True
        Feature groups (the paper's Table 1 ablation: E only, S only, E + S).
    use_level : bool, default False
        Add the level features (3 per signal, read off the level-``subband_level`` low subband
        and the window; see the module docstring). At least one group must be on.
    scale : {"standard", "minmax"} or None, default None
        Scaling of the concatenated features before the classifier (``None``: as in the
        paper, the ``scale`` step is ``"passthrough"``).
    classifier : estimator, optional
        Replaces the RVM (e.g. an SVM or kNN baseline).
    gamma : float or {"scale", "auto"}, default "scale"
        RBF width of the default RVM.
    **params
        Further ``set_params`` overrides in pipeline syntax, e.g. ``clf__max_iter=500``.

    Returns
    -------
    sklearn.pipeline.Pipeline
        Steps ``features`` (a FeatureUnion of ``energy`` = WPTFeatures + FisherSelector,
        ``subband`` = WPTFeatures and ``level`` = WPTFeatures(use_level=True), in that order;
        a disabled group is ``"drop"``), ``scale`` and ``clf``. Features are
        ``[selected energies, subbands, level features]``.

    Examples
    --------
    >>> pipe = make_paper_detector()
    >>> [name for name, _ in pipe.steps]
    ['features', 'scale', 'clf']
    >>> pipe.named_steps["features"].transformer_list[0][1][-1].k
    13
    >>> [name for name, _ in pipe.named_steps["features"].transformer_list]
    ['energy', 'subband', 'level']
    >>> make_paper_detector().named_steps["features"].transformer_list[2][1]  # off by default
    'drop'
    """
    if not (use_energy or use_subband or use_level):
        raise ValueError("at least one of use_energy, use_subband and use_level must be True")
    features = _feature_union(
        n_channels, wavelet, maxlevel, n_energy, subband_level, use_energy, use_subband, use_level
    )
    scaler = _scaler(scale)
    clf = RVMClassifier(kernel="rbf", gamma=gamma) if classifier is None else classifier
    pipe = Pipeline([("features", features), ("scale", scaler), ("clf", clf)])
    if params:
        pipe.set_params(**params)
    return pipe
