"""Haptic object classifiers of the CTU squeeze study, apart from the hand-over detectors.

- :mod:`~handover_gym.detectors.haptic.classifiers`: kNN on raw series, kNN and SVM on the
  time-domain features of :mod:`handover_gym.detectors.timeseries`, a small LSTM (scikit-learn
  estimators);
- :mod:`~handover_gym.detectors.haptic.icub`: the parser of the real iCub grasp recordings the
  study's classifiers are also scored on.

Signal processing only, like the rest of :mod:`handover_gym.detectors`: nothing here imports
the envs, policies or evaluation.
"""
