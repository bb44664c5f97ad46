"""The digest of the hand-over env code that produced a result, dataset or model.

One file set, one function: the hand-over env's Python files (the envs package's top-level
modules: scene, judge, partner, scenario, sensor, spaces, wrist, truth, wrench, calibration,
the ``handover*`` env files and their helpers) and its MJCF asset (:func:`env_code_digest`).
Results files, window datasets and model cards record it under one name, ``env_code_digest``
(all 64 hex digits), so results of different env code are never mixed (the runner refuses to
resume a file whose digest differs).

Sub-packages are not in the set: the squeeze scene (``envs/squeeze/``) has its own digest
(:func:`handover_gym.envs.squeeze.provenance.squeeze_code_digest`), so editing a foam table
leaves hand-over results resumable. The bundled real recordings (``data/real/``) are not read
by the env at run time (the calibrated figures are constants in ``calibration.py``), so they
are not in the set either.
"""

from __future__ import annotations

from pathlib import Path

from handover_gym.detectors.fileio import code_digest

#: The envs package folder.
ENVS_ROOT = Path(__file__).resolve().parent
#: The files whose contents define the hand-over env's behaviour (non-recursive globs under
#: ``ENVS_ROOT``: the sub-packages' files are left out).
ENV_CODE_GLOBS: tuple[str, ...] = ("*.py", "assets/*.xml")


def env_code_files() -> list[Path]:
    """The files :func:`env_code_digest` covers, sorted.

    >>> names = [f.name for f in env_code_files()]
    >>> "judge.py" in names and "handover.xml" in names and "squeeze_v0.py" not in names
    True
    """
    return sorted({f for pattern in ENV_CODE_GLOBS for f in ENVS_ROOT.glob(pattern)})


def env_code_digest() -> str:
    """SHA-256 (hex) of the hand-over env's code and MJCF asset.

    >>> len(env_code_digest())
    64
    """
    return code_digest(env_code_files(), root=ENVS_ROOT)


__all__ = ["ENV_CODE_GLOBS", "env_code_digest", "env_code_files"]
