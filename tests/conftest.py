"""Test-wide set-up: headless MuJoCo rendering must be chosen before mujoco is imported; the
test-only fake envs are registered, as a user registers their own env before calling (suites
and results files accept only registered ids and never import a module they name)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

_TESTS = Path(__file__).resolve().parent
for _folder in (_TESTS / "policies", _TESTS / "evaluation"):
    if str(_folder) not in sys.path:
        sys.path.insert(0, str(_folder))

import fake_handover  # noqa: E402, F401  (registers FakeHandOver-v0)
import fake_handover_v1  # noqa: E402, F401  (registers FakeHandOverV1-v0)
