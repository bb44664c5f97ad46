"""The digest of the squeeze env's code, apart from the hand-over env's.

The squeeze scene's Python files, its MJCF templates and its data tables
(:func:`squeeze_code_digest`); the squeeze datasets record it. Editing a foam table changes this
digest and leaves the hand-over one (:func:`handover_gym.envs.provenance.env_code_digest`) as it
is.
"""

from __future__ import annotations

from pathlib import Path

from handover_gym.detectors.fileio import code_digest

#: The squeeze sub-package's folder.
SQUEEZE_ROOT = Path(__file__).resolve().parent
#: The files whose contents define the squeeze env's behaviour (globs under ``SQUEEZE_ROOT``).
SQUEEZE_CODE_GLOBS: tuple[str, ...] = ("*.py", "assets/*.xml", "data/*/*.tsv")


def squeeze_code_files() -> list[Path]:
    """The files :func:`squeeze_code_digest` covers, sorted.

    >>> sorted({f.suffix for f in squeeze_code_files()})
    ['.py', '.tsv', '.xml']
    """
    return sorted({f for pattern in SQUEEZE_CODE_GLOBS for f in SQUEEZE_ROOT.glob(pattern)})


def squeeze_code_digest() -> str:
    """SHA-256 (hex) of the squeeze env's code, MJCF templates and data tables.

    >>> len(squeeze_code_digest())
    64
    """
    return code_digest(squeeze_code_files(), root=SQUEEZE_ROOT)


__all__ = ["SQUEEZE_CODE_GLOBS", "squeeze_code_digest", "squeeze_code_files"]
