"""Release policies for the hand-over envs: scripted ones and SB3-learned ones.

Every policy has stable-baselines3's ``predict(observation, state=None, episode_start=None,
deterministic=False) -> (action, state)`` and a ``reset()``. Build one by name::

    from handover_gym.policies import make_policy

    policy = make_policy("detector-trigger", threshold=0.6, consecutive=3)
    policy = make_policy("learned")                       # the bundled SB3 policy
    policy = make_policy("learned", path="my_policy.zip")  # a zip you trained (+ its card)
    policy = make_policy("learned-grip")  # the bundled PPO that commands the grip (v2)
    policy = make_policy("receive-learned")  # the bundled Receive-v0 PPO

or from a spec string, as the benchmark's ``--policies`` takes them:
``"detector-trigger:threshold=0.6,consecutive=3"``.
"""

from __future__ import annotations

import json
from typing import Any

from handover_gym.detectors.fileio import json_depth
from handover_gym.policies.grip import GradedReleasePolicy
from handover_gym.policies.learned import BUNDLED_GRIP_POLICY, LearnedPolicy
from handover_gym.policies.probe import ProbeReleasePolicy
from handover_gym.policies.receive import RECEIVE_POLICIES
from handover_gym.policies.reference import SensorLimitedOraclePolicy
from handover_gym.policies.scripted import (
    SCRIPTED_POLICIES,
    DetectorTriggerPolicy,
    FixedDelayPolicy,
    ForceThresholdPolicy,
    NeverReleasePolicy,
    OraclePolicy,
    ScriptedPolicy,
)

__all__ = [
    "POLICY_NAMES",
    "DetectorTriggerPolicy",
    "FixedDelayPolicy",
    "ForceThresholdPolicy",
    "GradedReleasePolicy",
    "LearnedPolicy",
    "NeverReleasePolicy",
    "OraclePolicy",
    "ProbeReleasePolicy",
    "ScriptedPolicy",
    "SensorLimitedOraclePolicy",
    "make_policy",
    "parse_policy_spec",
]

#: Scripted policies and the reference ones (the wrist-sensor bound) by registry name.
_SCRIPTED_AND_REFERENCE = {
    **SCRIPTED_POLICIES,
    SensorLimitedOraclePolicy.name: SensorLimitedOraclePolicy,
    GradedReleasePolicy.name: GradedReleasePolicy,
    ProbeReleasePolicy.name: ProbeReleasePolicy,
    **RECEIVE_POLICIES,  # Receive-v0's (``receive-*``), the warm start's teachers among them
}
#: Every name :func:`make_policy` knows.
POLICY_NAMES: tuple[str, ...] = (*_SCRIPTED_AND_REFERENCE, "learned", "learned-grip")


def make_policy(name: str, **kwargs: Any) -> Any:
    """Build a policy by registry name.

    Parameters
    ----------
    name : str
        One of :data:`POLICY_NAMES`.
    **kwargs
        Constructor arguments of the policy (``learned`` takes ``path=`` and
        ``deterministic=``; loading it never unpickles anything from the file).
        ``learned-grip`` is ``learned`` with the bundled grip-commanding policy
        (:data:`~handover_gym.policies.learned.BUNDLED_GRIP_POLICY`) as its default path.

    Raises
    ------
    ValueError
        Unknown name (the message lists the known ones) or bad arguments.
    """
    if name in ("learned", "learned-grip"):
        if name == "learned-grip":
            kwargs = {"path": BUNDLED_GRIP_POLICY, **kwargs}
        try:
            return LearnedPolicy.load(**kwargs)
        except TypeError as err:
            raise ValueError(f"policy {name!r}: {err}") from err
    if name not in _SCRIPTED_AND_REFERENCE:
        raise ValueError(f"unknown policy {name!r}; known policies: {', '.join(POLICY_NAMES)}")
    try:
        return _SCRIPTED_AND_REFERENCE[name](**kwargs)
    except TypeError as err:
        raise ValueError(f"policy {name!r}: {err}") from err


#: Deepest JSON nesting of a policy spec's value (the policies take scalars).
MAX_SPEC_DEPTH = 8


def parse_policy_spec(spec: str) -> tuple[str, dict[str, Any]]:
    """Split ``"name:key=value,key=value"`` into a name and keyword arguments.

    Values are read as JSON when they parse (numbers, ``true``, ``null``), else kept as
    strings.

    >>> parse_policy_spec("detector-trigger:threshold=0.6,consecutive=3")
    ('detector-trigger', {'threshold': 0.6, 'consecutive': 3})
    >>> parse_policy_spec("learned:path=runs/ppo.zip")
    ('learned', {'path': 'runs/ppo.zip'})
    """
    if not isinstance(spec, str):
        raise TypeError(f"a policy spec must be a string, got {type(spec).__name__}")
    name, _, rest = spec.strip().partition(":")
    if not name:
        raise ValueError(f"empty policy name in spec {spec!r}")
    kwargs: dict[str, Any] = {}
    for part in filter(None, (p.strip() for p in rest.split(","))):
        key, sep, value = part.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"policy spec {spec!r}: expected key=value, got {part!r}")
        if json_depth(value) > MAX_SPEC_DEPTH:  # before json.loads could raise RecursionError
            raise ValueError(
                f"policy spec {_short(spec)}: the value of {key.strip()!r} nests deeper than "
                f"{MAX_SPEC_DEPTH} levels"
            )
        try:
            kwargs[key.strip()] = json.loads(value)
        except json.JSONDecodeError:
            kwargs[key.strip()] = value
    return name, kwargs


def _short(text: str, limit: int = 80) -> str:
    """``repr(text)``, cut to ``limit`` characters (a hostile spec can be megabytes long)."""
    return repr(text) if len(text) <= limit else repr(text[:limit]) + f"... ({len(text)} chars)"
