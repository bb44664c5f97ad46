"""The CTU haptic classification study on Squeeze-v0 (``handover-gym squeeze-study``).

- :mod:`~handover_gym.evaluation.squeeze.protocol`: the study's datasets and their file format;
- :mod:`~handover_gym.evaluation.squeeze.experiments`: classifiers fitted and scored on them;
- :mod:`~handover_gym.evaluation.squeeze.report`: findings, figures and ``report.md``;
- :mod:`~handover_gym.evaluation.squeeze.study`: the command that runs the three.
"""
