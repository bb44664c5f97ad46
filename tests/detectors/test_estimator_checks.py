"""scikit-learn's common estimator checks for every detector estimator."""

from __future__ import annotations

from collections.abc import Callable

from sklearn.base import BaseEstimator
from sklearn.utils.estimator_checks import parametrize_with_checks

from handover_gym.detectors.baselines import ForceThresholdDetector, SVMDetector
from handover_gym.detectors.rvm import RVMClassifier
from handover_gym.detectors.transformers import FisherSelector, WPTFeatures

#: One instance of each estimator. The check data are generic 2-D arrays of a few columns, so
#: the window-based estimators get one channel (and the Haar wavelet for WPTFeatures, which
#: works down to 2-sample windows); the RVM runs with its defaults and with a linear kernel.
ALL_ESTIMATORS: list[BaseEstimator] = [
    RVMClassifier(),
    RVMClassifier(kernel="linear", random_state=0),
    WPTFeatures(n_channels=1, wavelet="haar", maxlevel=3, subband_level=2),
    WPTFeatures(n_channels=1, wavelet="haar", maxlevel=3, subband_level=2, use_level=True),
    WPTFeatures(
        n_channels=1,
        wavelet="haar",
        subband_level=1,
        use_energy=False,
        use_subband=False,
        use_level=True,
    ),
    FisherSelector(k=2),
    SVMDetector(),
    ForceThresholdDetector(n_channels=1),
]

_LIBSVM_WEIGHTS = (
    "inherited from sklearn.svm.SVC: libsvm's sample_weight rescales C per sample, which is "
    "not equivalent to repeating samples (scikit-learn marks the same xfail for SVC itself)"
)


def _expected_failures(estimator: BaseEstimator) -> dict[str, str]:
    if isinstance(estimator, SVMDetector):
        return {
            "check_sample_weight_equivalence_on_dense_data": _LIBSVM_WEIGHTS,
            "check_sample_weight_equivalence_on_sparse_data": _LIBSVM_WEIGHTS,
        }
    return {}


@parametrize_with_checks(ALL_ESTIMATORS, expected_failed_checks=_expected_failures)
def test_sklearn_compatible(
    estimator: BaseEstimator, check: Callable[[BaseEstimator], None]
) -> None:
    check(estimator)
