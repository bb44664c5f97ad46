"""``handover-gym demo``: a few seeded hand-overs with a scripted policy, one line each.

The policy is :class:`~handover_gym.policies.scripted.OraclePolicy` (it releases at the
partner's secure grasp, read from the ground truth, and stops on obstacle collisions), so the
demo shows the scene and its outcomes without a detector; ``handover-gym benchmark`` scores
the real policies.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym

from handover_gym.envs import DEFAULT_ENV_ID  # (importing the package registers the ids)
from handover_gym.envs.spaces import happened
from handover_gym.policies.scripted import OraclePolicy


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="handover-gym demo", description=__doc__)
    parser.add_argument("--episodes", type=int, default=12, help="number of episodes (default 12)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    env = gym.make(DEFAULT_ENV_ID)
    policy = OraclePolicy()
    print(
        f"{'seed':>4}  {'behaviour':<10} {'speed':<6} {'rings':>5}  {'orientation':<11} "
        f"{'obstacle':<8} {'outcome':<19} {'secure (s)':>10} {'release (s)':>11}"
    )
    start = time.perf_counter()
    steps = 0
    for seed in range(args.seed, args.seed + args.episodes):
        obs, info = env.reset(seed=seed)
        s = info["scenario"]
        policy.reset()
        done = False
        while not done:
            policy.observe_info(info)  # the oracle's privilege: it reads the ground truth
            action, _ = policy.predict(obs)
            obs, _, terminated, truncated, info = env.step(action)
            steps += 1
            done = terminated or truncated
        truth = info["truth"]
        fmt = lambda v: f"{v:.2f}" if happened(v) else "-"  # noqa: E731
        outcome = info["outcome"] or env.unwrapped.outcome_at_time_limit()  # type: ignore[attr-defined]
        print(
            f"{seed:>4}  {s['behaviour']:<10} {s['speed']:<6} {s['rings']:>5}  "
            f"{s['orientation']:<11} {s['obstacle']:<8} {outcome!s:<19} "
            f"{fmt(truth['secure_grasp_time']):>10} {fmt(info['release_time']):>11}"
        )
    wall = time.perf_counter() - start
    sim = steps * env.unwrapped.control_dt  # type: ignore[attr-defined]
    print(f"\n{steps} steps ({sim:.1f} s simulated) in {wall:.1f} s wall")
    return 0
