"""The digest of the env code that produced a result, dataset or model.

Two file sets, one per direction:

- HandOver (:func:`env_code_digest`): the envs package's top-level modules (scene, judge,
  partner, scenario, sensor, spaces, wrist, truth, wrench, calibration, the ``handover*`` env
  files and their helpers) and the MJCF asset, less the modules only Receive-v0 runs
  (:data:`RECEIVE_ONLY_GLOBS`: the giver, the Receive env, its judge, scenario and spaces);
- Receive-v0 (:func:`receive_code_digest`): every top-level module and the asset (it runs on
  HandOver's scene, sensor, gripper and calibration).

So recalibrating the giver leaves HandOver's results, datasets and models resumable, and a
change to the shared scene moves both. Results files, window datasets and model cards record
the digest of the env they ran under one name, ``env_code_digest`` (all 64 hex digits), so
results of different env code are never mixed (the runner refuses to resume a file whose
digest differs).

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
#: The top-level modules only Receive-v0 runs (globs under ``ENVS_ROOT``): in
#: :func:`receive_code_digest`'s set, not in :func:`env_code_digest`'s.
RECEIVE_ONLY_GLOBS: tuple[str, ...] = ("giver.py", "receive*.py")


def _glob(patterns: tuple[str, ...]) -> set[Path]:
    return {f for pattern in patterns for f in ENVS_ROOT.glob(pattern)}


def receive_code_files() -> list[Path]:
    """The files :func:`receive_code_digest` covers (every top-level module and the asset),
    sorted.

    >>> names = [f.name for f in receive_code_files()]
    >>> "giver.py" in names and "judge.py" in names and "squeeze_v0.py" not in names
    True
    """
    return sorted(_glob(ENV_CODE_GLOBS))


def env_code_files() -> list[Path]:
    """The files :func:`env_code_digest` covers (HandOver's: Receive's less
    :data:`RECEIVE_ONLY_GLOBS`), sorted.

    >>> names = [f.name for f in env_code_files()]
    >>> "judge.py" in names and "handover.xml" in names and "squeeze_v0.py" not in names
    True
    >>> "giver.py" in names or "receive.py" in names
    False
    """
    return sorted(_glob(ENV_CODE_GLOBS) - _glob(RECEIVE_ONLY_GLOBS))


def env_code_digest() -> str:
    """SHA-256 (hex) of the hand-over env's code and MJCF asset.

    >>> len(env_code_digest())
    64
    """
    return code_digest(env_code_files(), root=ENVS_ROOT)


def receive_code_digest() -> str:
    """SHA-256 (hex) of Receive-v0's code and MJCF asset.

    >>> len(receive_code_digest()) == 64 and receive_code_digest() != env_code_digest()
    True
    """
    return code_digest(receive_code_files(), root=ENVS_ROOT)


def code_digest_for(env_id: str) -> str:
    """The digest of the env code ``env_id`` runs: :func:`receive_code_digest` for the
    ``Receive`` ids, :func:`env_code_digest` for the others (HandOver's).

    >>> code_digest_for("handover_gym/Receive-v0") == receive_code_digest()
    True
    >>> code_digest_for("handover_gym/HandOver-v2") == env_code_digest()
    True
    """
    return receive_code_digest() if "/Receive-" in env_id else env_code_digest()


__all__ = [
    "ENV_CODE_GLOBS",
    "RECEIVE_ONLY_GLOBS",
    "code_digest_for",
    "env_code_digest",
    "env_code_files",
    "receive_code_digest",
    "receive_code_files",
]
