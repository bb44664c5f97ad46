"""Squeezes per second of Squeeze-v0's deformation models, per hand, on one core.

Run (from the repository root, on an otherwise idle machine; ``taskset`` pins one core)::

    taskset -c 0 python benchmarks/bench_squeeze.py            # lumped: 40 squeezes a dataset,
                                                               # flex: 1 squeeze a hand
    taskset -c 0 python benchmarks/bench_squeeze.py --quick    # fewer repetitions
    python benchmarks/bench_squeeze.py --json out.json         # also write the figures

For each dataset of the CTU study's protocol (:func:`handover_gym.evaluation.squeeze.protocol.
study_protocol`: the 2F-85 at its four speeds, the RG6's rising thresholds, the SoftHand's
waypoints, the Barrett Hand's two actions at two velocities) it times
:func:`handover_gym.envs.squeeze.model.simulate_squeeze` with the lumped model (objects cycling
through the dataset's set, full squeeze and release, recording and sensor model included;
the Barrett Hand's 107 channels too); then the MuJoCo flex validation model and the
cross-check ``model="lumped-mujoco"`` at each hand's fastest study speed, and the Squeeze-v0
env's episodes per second. Target (README's speed section): the lumped model at least 20
squeezes per second per hand, at every dataset of the protocol; the last lines say whether each
hand meets it.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from handover_gym.envs.squeeze.grippers import GRIPPERS
from handover_gym.envs.squeeze.model import SqueezeCommand, simulate_squeeze
from handover_gym.envs.squeeze.objects import OBJECT_SETS
from handover_gym.evaluation.squeeze.protocol import DatasetSpec, study_protocol

#: Target of the lumped model, squeezes per second per hand (README's speed section).
TARGET = 20.0


def bench_lumped(spec: DatasetSpec, n: int) -> float:
    """Lumped squeezes per second for one dataset of the protocol."""
    rng = np.random.default_rng(0)
    names = OBJECT_SETS[spec.object_set]
    simulate_squeeze(spec.gripper, names[0], spec.command, rng)  # warm-up
    t0 = time.perf_counter()
    for i in range(n):
        simulate_squeeze(spec.gripper, names[i % len(names)], spec.command, rng)
    return n / (time.perf_counter() - t0)


def bench_stepped(gripper: str, speed: float, n: int, model: str) -> tuple[float, float]:
    """Squeezes per second of a MuJoCo-stepped model and simulated seconds per squeeze."""
    rng = np.random.default_rng(0)
    cmd = SqueezeCommand(speed, 2.0 * GRIPPERS[gripper].force_range[0])
    t0 = time.perf_counter()
    sim = 0.0
    for _ in range(n):
        r = simulate_squeeze(gripper, "T3240", cmd, rng, model=model)
        sim += float(r.time[-1])
    wall = time.perf_counter() - t0
    return n / wall, sim / n


def bench_env(n: int) -> float:
    """Squeeze-v0 episodes per second (default args; squeeze, watch to the end, decide)."""
    import gymnasium as gym

    import handover_gym.envs  # noqa: F401  (registers the ids)

    env = gym.make("handover_gym/Squeeze-v0")
    t0 = time.perf_counter()
    for ep in range(n):
        env.reset(seed=ep)
        while True:
            _, _, _, _, info = env.step(np.array([ep % 4, 0, 0]))
            if info["phase"] == "done":
                break
        env.step(np.array([0, 0, 1]))
    return n / (time.perf_counter() - t0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    parser.add_argument("--flex-squeezes", type=int, default=1, help="flex squeezes a gripper")
    parser.add_argument("--json", type=Path, help="write the figures to this file")
    args = parser.parse_args()
    n = 10 if args.quick else 40
    figures: dict[str, object] = {"lumped": {}}
    worst: dict[str, float] = {}
    print(f"{'dataset':<30} {'model':<13} {'squeezes/s':>11} {'sim s':>6}")
    for spec in study_protocol():
        rate = bench_lumped(spec, n)
        figures["lumped"][spec.name] = rate  # type: ignore[index]
        worst[spec.gripper] = min(worst.get(spec.gripper, float("inf")), rate)
        print(f"{spec.name:<30} {'lumped':<13} {rate:>11.1f}")
    for name, g in GRIPPERS.items():
        speed = g.study_speeds[-1]
        for model in ("flex", "lumped-mujoco"):
            rate, sim = bench_stepped(name, speed, args.flex_squeezes, model)
            figures.setdefault(model, {})[name] = {  # type: ignore[index]
                f"{speed * 1e3:g}": rate,
                "simulated_s": sim,
            }
            label = f"{name} {speed * 1e3:g} mm/s"
            print(f"{label:<30} {model:<13} {rate:>11.2f} {sim:>6.2f}")
    for name, rate in worst.items():
        verdict = "meets" if rate >= TARGET else "MISSES"
        print(f"{name}: slowest protocol dataset {rate:.1f} squeezes/s ({verdict} {TARGET:g}/s)")
    figures["slowest_lumped"] = worst
    env_rate = bench_env(5 if args.quick else 20)
    figures["env_episodes_per_s"] = env_rate
    print(f"Squeeze-v0 (2f85, lumped): {env_rate:.1f} episodes/s")
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2))


if __name__ == "__main__":
    main()
