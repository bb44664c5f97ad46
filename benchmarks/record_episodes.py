"""Bitwise fingerprints of seeded HandOver-v0/v1 episodes, to check a refactor changes nothing.

Run: ``python benchmarks/record_episodes.py save before.json`` on the old code, then
``python benchmarks/record_episodes.py compare before.json`` on the new code (exit 1 and the
first differing step of each differing episode if anything changed).

Episodes: both envs, three scenario mixes (the default draw; firm and weak grasps; obstacles
with grasps and bumps), five action patterns (continue; release once the partner carries
half the load (v1) or once the grasp is secure (v0); release at step 60; stop at step 25;
retract at step 40), a few seeds each, at most 500 steps. Every step's observation, reward,
terminated, truncated and full ``info`` (``ft``, ``ft_raw``, truth, scenario, ...) is
serialised exactly (array dtype, shape and bytes; floats as their 8 bytes; dict order) and
hashed (SHA-256), one digest per step.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import struct
import sys
from typing import Any

import numpy as np

from handover_gym.envs.handover import HandOverEnv

#: The versions fingerprinted (the one env class, built with each).
ENVS: tuple[str, ...] = ("v0", "v1")
MIXES: dict[str, tuple[dict[str, Any], int]] = {
    "default": ({}, 5),
    "grasp": ({"behaviours": ("firm_grasp", "weak_grasp")}, 6),
    "obstacle": ({"obstacle_probability": 1.0, "behaviours": ("firm_grasp", "bump")}, 4),
}
PATTERNS = ("continue", "release", "release_at", "stop", "retract")
MAX_STEPS = 500


def action(pattern: str, k: int, info: dict[str, Any], version: str) -> int:
    """The pattern's action at step ``k`` given the previous step's ``info``."""
    if pattern == "release":
        truth = info["truth"]
        if version == "v1":
            return 1 if truth["load_share"] > 0.5 else 0
        return 1 if truth["secure_grasp_time"] is not None else 0
    if pattern == "release_at":
        return 1 if k >= 60 else 0
    if pattern == "stop":
        return 2 if k >= 25 else 0
    if pattern == "retract":
        return 3 if k >= 40 else 0
    return 0


def _feed(h: Any, x: Any) -> None:
    """Hash ``x`` exactly (types, order, bytes)."""
    if isinstance(x, np.ndarray):
        h.update(f"nd{x.dtype.str}{x.shape}".encode())
        h.update(np.ascontiguousarray(x).tobytes())
    elif isinstance(x, float | np.floating):
        h.update(type(x).__name__.encode() + struct.pack("<d", float(x)))
    elif isinstance(x, dict):
        h.update(b"{")
        for k, v in x.items():
            _feed(h, k)
            _feed(h, v)
        h.update(b"}")
    elif isinstance(x, list | tuple):
        h.update(type(x).__name__.encode() + b"[")
        for v in x:
            _feed(h, v)
        h.update(b"]")
    elif x is None or isinstance(x, bool | int | str | np.bool_ | np.integer):
        h.update(f"{type(x).__name__}:{x!r}".encode())
    else:
        raise TypeError(f"cannot fingerprint {type(x).__name__}")


def digest(x: Any) -> str:
    h = hashlib.sha256()
    _feed(h, x)
    return h.hexdigest()


def _without(info: dict[str, Any], drop: tuple[str, ...]) -> dict[str, Any]:
    """``info`` without the keys ``drop`` names (``"grip_command"``, ``"truth.regrips"``):
    to compare with digests saved before those keys were added."""
    if not drop:
        return info
    out = dict(info)
    truth = dict(out.get("truth", {}))
    for key in drop:
        if key.startswith("truth."):
            truth.pop(key[len("truth.") :], None)
        else:
            out.pop(key, None)
    if "truth" in out:
        out["truth"] = truth
    return out


def record(drop: tuple[str, ...] = ()) -> dict[str, list[str]]:
    """Per-step digests of every episode, keyed ``version/mix/pattern/seed`` (``drop``: info
    keys left out of the digests, see :func:`_without`)."""
    out: dict[str, list[str]] = {}
    for version in ENVS:
        for mix, (kwargs, seeds) in MIXES.items():
            env = HandOverEnv(version=version, **kwargs)
            for pattern in PATTERNS:
                for seed in range(seeds):
                    obs, info = env.reset(seed=seed)
                    steps = [digest((obs, _without(info, drop)))]
                    for k in range(MAX_STEPS):
                        result = env.step(action(pattern, k, info, version))
                        info = result[4]
                        steps.append(digest((*result[:4], _without(info, drop))))
                        if result[2] or result[3]:
                            break
                    out[f"{version}/{mix}/{pattern}/{seed}"] = steps
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("mode", choices=("save", "compare"))
    parser.add_argument("path", help="JSON file of digests")
    parser.add_argument(
        "--drop",
        nargs="*",
        default=[],
        metavar="KEY",
        help="info keys to leave out (truth.KEY for the truth's), to compare with digests "
        "saved before those keys existed",
    )
    args = parser.parse_args()
    got = record(tuple(args.drop))
    steps = sum(len(v) for v in got.values())
    if args.mode == "save":
        with open(args.path, "w", encoding="utf-8") as f:
            json.dump(got, f)
        print(f"saved {len(got)} episodes, {steps} steps")
        return 0
    with open(args.path, encoding="utf-8") as f:
        want = json.load(f)
    bad = []
    for key in sorted(set(want) | set(got)):
        a, b = want.get(key, []), got.get(key, [])
        if a != b:
            first = next((i for i, (x, y) in enumerate(zip(a, b, strict=False)) if x != y), None)
            bad.append(f"{key}: step {first if first is not None else min(len(a), len(b))}")
    if bad:
        print(f"DIFFER in {len(bad)} of {len(want)} episodes:", *bad[:20], sep="\n  ")
        return 1
    print(f"IDENTICAL: {len(got)} episodes, {steps} steps")
    return 0


if __name__ == "__main__":
    sys.exit(main())
