"""PPO training throughput of ``train-policy``: one env in-process against two subprocess envs.

Run: ``python benchmarks/bench_training.py [--timesteps 4096] [--n-steps 256] [--repeats 1]``

Trains PPO with :func:`handover_gym.evaluation.training.train` (the code ``handover-gym
train-policy`` runs: train-policy's default env and detector, its default hyper-parameters
except ``n_steps``, its action gates, no checkpoints, no evaluation) three ways, side by side in
one run:

1. ``--envs 1 --n-envs 1``: one env stepping in this process (``DummyVecEnv``), the baseline;
2. ``--envs 1 --n-envs 2``: two envs in this process (the same rollout shape as 3, no
   parallelism: separates PPO's batching from the workers' gain);
3. ``--envs 2``: two envs, one per worker subprocess (``SubprocVecEnv``).

It prints env steps per second of ``model.learn`` (PPO's updates included) and of the whole
call (worker start-up, saving and loading the file included), and the ratios against 1.
Target: 3 / 1 >= 1.6. Then, for the same three layouts, env steps per
second of the vectorised env alone (the same env, wrappers and seeds; action *continue*; no
PPO), which separates the workers' per-step synchronisation cost from PPO's own.

Times are wall-clock (``time.perf_counter``), not process CPU time: the point of subprocess
envs is to use more than one core, and the workers' CPU time is not this process's, so a CPU
clock would show a meaningless figure. Wall time is inflated by other processes on the machine,
so each row also prints the 1-minute load average before it and the share of the machine's CPU
that was busy (all processes, from ``/proc/stat``) while it ran.
"""

from __future__ import annotations

import argparse
import functools
import inspect
import json
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

from handover_gym.evaluation.training import (
    DEFAULTS,
    SUBPROC_START_METHOD,
    ActionGates,
    make_env,
    train,
)
from handover_gym.policies.policy_file import card_path

#: train-policy's default env, detector and gates (what the training rows train on).
ENV_ID: str = inspect.signature(train).parameters["env_id"].default
DETECTOR: str = inspect.signature(train).parameters["detector"].default
STOP_GATE: float | None = inspect.signature(train).parameters["stop_gate"].default
RELEASE_GATE: float | None = inspect.signature(train).parameters["release_gate"].default

#: (label, --envs, --n-envs) per configuration.
CONFIGS: tuple[tuple[str, int, int], ...] = (
    ("1 env, in-process (--envs 1 --n-envs 1)", 1, 1),
    ("2 envs, in-process (--envs 1 --n-envs 2)", 1, 2),
    ("2 envs, 2 subprocesses (--envs 2)", 2, 2),
)


def _cpu_ticks() -> tuple[int, int]:
    """Machine-wide (busy, total) CPU clock ticks since boot, from ``/proc/stat`` (Linux)."""
    try:
        fields = [int(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    except OSError:
        return 0, 0
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)  # idle + iowait
    return sum(fields) - idle, sum(fields)


def run_once(envs: int, n_envs: int, timesteps: int, n_steps: int, folder: Path) -> dict[str, Any]:
    """Train once; return learn and total wall seconds, load average and machine busy share."""
    params = {**DEFAULTS["ppo"], "n_steps": n_steps}
    load = os.getloadavg()[0]
    busy0, total0 = _cpu_ticks()
    start = time.perf_counter()
    out = train(
        algo="ppo",
        timesteps=timesteps,
        n_envs=n_envs,
        envs=envs,
        seed=0,
        hyperparameters=params,
        out=folder / f"bench_{envs}_{n_envs}.zip",
        checkpoint_freq=0,
        eval_suite=None,
        progress=False,
    )
    total_s = time.perf_counter() - start
    busy1, total1 = _cpu_ticks()
    card = json.loads(card_path(out).read_text())
    return {
        "learn_s": float(card["training_time_s"]),
        "total_s": total_s,
        "steps": int(card["total_timesteps"]),
        "load": load,
        "busy": (busy1 - busy0) / (total1 - total0) if total1 > total0 else float("nan"),
    }


def env_steps_per_second(envs: int, n_envs: int, seconds: float = 3.0) -> float:
    """Wall-clock env steps per second of the vectorised env alone (as train-policy builds it)."""
    subproc = envs > 1
    vec = make_vec_env(
        functools.partial(make_env, ENV_ID),
        n_envs=n_envs,
        seed=0,
        env_kwargs={"detector": DETECTOR},
        vec_env_cls=SubprocVecEnv if subproc else DummyVecEnv,
        vec_env_kwargs={"start_method": SUBPROC_START_METHOD} if subproc else None,
        wrapper_class=ActionGates,
        wrapper_kwargs={"gate": STOP_GATE, "release_gate": RELEASE_GATE},
    )
    try:
        vec.reset()
        actions = np.zeros(n_envs, dtype=np.int64)  # continue
        for _ in range(20):  # warm-up
            vec.step(actions)
        steps, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            vec.step(actions)
            steps += n_envs
        return steps / (time.perf_counter() - start)
    finally:
        vec.close()


def main(argv: list[str] | None = None) -> int:
    """Entry point: run every configuration ``--repeats`` times, round-robin, and print."""
    p = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    p.add_argument("--timesteps", type=int, default=4096, help="env steps per run")
    p.add_argument("--n-steps", type=int, default=256, help="PPO rollout length per env")
    p.add_argument("--repeats", type=int, default=1, help="runs per configuration (median)")
    args = p.parse_args(argv)
    print(
        f"PPO, {args.timesteps} env steps per run, n_steps={args.n_steps} per env, "
        f"{args.repeats} run(s) each, round-robin; wall-clock times; "
        f"{os.cpu_count()} logical CPUs; env {ENV_ID}, detector {DETECTOR}"
    )
    runs: dict[int, list[dict[str, Any]]] = {i: [] for i in range(len(CONFIGS))}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeats):
            for i, (_, envs, n_envs) in enumerate(CONFIGS):
                runs[i].append(run_once(envs, n_envs, args.timesteps, args.n_steps, Path(tmp)))
    rates = []
    print(
        f"{'configuration':44s} {'learn steps/s':>13s} {'ratio':>6s} {'total steps/s':>13s} "
        f"{'ratio':>6s} {'load1':>6s} {'busy':>5s}"
    )
    for i, (label, _, _) in enumerate(CONFIGS):
        learn = statistics.median(r["steps"] / r["learn_s"] for r in runs[i])
        total = statistics.median(r["steps"] / r["total_s"] for r in runs[i])
        rates.append((learn, total))
        load = statistics.median(r["load"] for r in runs[i])
        busy = statistics.median(r["busy"] for r in runs[i])
        print(
            f"{label:44s} {learn:13.1f} {learn / rates[0][0]:6.2f} {total:13.1f} "
            f"{total / rates[0][1]:6.2f} {load:6.2f} {busy:5.0%}"
        )
    ratio = rates[2][0] / rates[0][0]
    print(
        f"2 subprocess envs / 1 in-process env (learn): {ratio:.2f}x "
        f"(target >= 1.6x: {'met' if ratio >= 1.6 else 'NOT met'}); "
        f"against 2 in-process envs: {rates[2][0] / rates[1][0]:.2f}x"
    )
    env_rates = [env_steps_per_second(envs, n_envs) for _, envs, n_envs in CONFIGS]
    print("vectorised env alone (no PPO), env steps/s:")
    for (label, _, _), rate in zip(CONFIGS, env_rates, strict=True):
        print(f"{label:44s} {rate:13.1f} {rate / env_rates[0]:6.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
