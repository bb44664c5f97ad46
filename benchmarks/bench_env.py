"""HandOver-v1 and HandOver-v0 throughput against the bare physics, on one core.

Run: ``python benchmarks/bench_env.py [--episodes N] [--repeats R] [--envs v1 v0]``

Prints

1. bare ``mj_step`` throughput of the hand-over scene, measured on the states the env
   actually visits (snapshots taken every 0.2 s of the benchmark's episodes, 200 steps each
   with the controls of that moment: reaching, grasping and pulling cost more than resting);
2. env steps per second with a no-op policy (trajectory generation, IK, partner, inertial
   compensation, ground truth, bookkeeping and resets included);
3. the ratio of the env's simulated seconds per CPU second to the bare physics';
4. for reference (not the target): bare ``mj_step`` replaying the env's own per-step controls
   and force limits from the same states (the physics the env actually runs: set-points move
   every step), the ratio against it, and the Python time per period the env spends outside
   ``HandOverScene.run``-equivalent physics.

Times are process CPU time (``time.process_time``) pinned to one core, so other processes
on the machine do not inflate them (they still share its caches: compare only figures of one
run). Each repeat plays the same seeded episodes and measures its own bare reference beside
them; the summary is the median ratio and the spread (min-max) over the repeats.
Target: ratio >= 0.60.
"""

from __future__ import annotations

import argparse
import functools
import os
import statistics
import time
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from handover_gym.envs.handover import HandOverEnv
from handover_gym.envs.handover_scene import PARTNER_ORIGIN

ENVS: dict[str, Callable[[], HandOverEnv]] = {
    "v1": functools.partial(HandOverEnv, version="v1"),
    "v0": functools.partial(HandOverEnv, version="v0"),
}


class _RunRecorder:
    """Captures the state and inputs of the next ``HandOverScene.run`` call when armed."""

    def __init__(self, env: HandOverEnv) -> None:
        self.scene = env.scene
        self.plain_run = env.scene.run
        self.snapshot = mujoco.MjData(env.scene.model)
        self.armed = False
        self.captured: tuple[Any, ...] | None = None
        self.overhead = 0.0  # CPU s spent capturing (subtracted from the env's time)
        env.scene.run = self  # type: ignore[method-assign,assignment]  # a recording stand-in

    def __call__(self, *args: Any) -> Any:
        if self.armed:
            start = time.process_time()
            m = self.scene.model
            mujoco.mj_copyData(self.snapshot, m, self.scene.data)
            self.captured = (m.actuator_forcerange.copy(), args)
            self.armed = False
            self.overhead += time.process_time() - start
        return self.plain_run(*args)


def _replay(recorder: _RunRecorder, scratch: mujoco.MjData) -> tuple[float, int]:
    """CPU time and steps of bare ``mj_step`` replaying the captured period's controls."""
    assert recorder.captured is not None
    scene = recorder.scene
    m = scene.model
    limits, (arm, gripper, hand, fingers, *rest) = recorder.captured
    finger_limits = rest[0] if rest else None
    gripper_limits = rest[1] if len(rest) > 1 else None
    n = arm.shape[0]
    rows = np.empty((n, m.nu))
    rows[:, scene.arm_act] = arm
    rows[:, scene.gripper_act] = gripper
    rows[:, scene.hand_act] = hand - PARTNER_ORIGIN
    rows[:, scene.partner_finger_act] = fingers[:, None]
    fr = np.repeat(limits[None], n, axis=0)
    if finger_limits is not None:
        pads = np.broadcast_to(finger_limits, (n,))
        for a in scene.partner_finger_act:
            fr[:, a, 0], fr[:, a, 1] = -pads, pads
    if gripper_limits is not None:
        grip = np.broadcast_to(gripper_limits, (n,))
        fr[:, scene.gripper_act, 0], fr[:, scene.gripper_act, 1] = -grip, grip
    saved = m.actuator_forcerange.copy()
    mujoco.mj_copyData(scratch, m, recorder.snapshot)
    ctrl, forcerange, step = scratch.ctrl, m.actuator_forcerange, mujoco.mj_step
    start = time.process_time()
    for i in range(n):
        ctrl[:] = rows[i]
        forcerange[:] = fr[i]
        step(m, scratch)
    cpu = time.process_time() - start
    m.actuator_forcerange[:] = saved
    return cpu, n


def run(env_class: Callable[[], HandOverEnv], episodes: int) -> dict[str, float]:
    env = env_class()
    recorder = _RunRecorder(env)
    scratch = mujoco.MjData(env.scene.model)
    steps = 0
    env_cpu = 0.0
    bare_steps = 0
    bare_cpu = 0.0
    replay_steps = 0
    replay_cpu = 0.0
    snapshot_every = 10  # env steps (0.2 s)
    for seed in range(episodes):
        start = time.process_time()
        env.reset(seed=seed)
        env_cpu += time.process_time() - start
        for k in range(500):
            recorder.armed = k % snapshot_every == 0
            start = time.process_time()
            _, _, term, trunc, _ = env.step(0)
            env_cpu += time.process_time() - start
            steps += 1
            if recorder.captured is not None:
                cpu, n = _replay(recorder, scratch)
                replay_cpu += cpu
                replay_steps += n
                recorder.captured = None
            if k % snapshot_every == 0:
                m, d = env.scene.model, env.scene.data
                mujoco.mj_copyData(scratch, m, d)
                start = time.process_time()
                for _ in range(200):
                    mujoco.mj_step(m, scratch)
                bare_cpu += time.process_time() - start
                bare_steps += 200
            if term or trunc:
                break
    env_cpu -= recorder.overhead
    return {
        "env_rate": steps / env_cpu,
        "bare_rate": bare_steps / bare_cpu,
        "replay_rate": replay_steps / replay_cpu,
        "steps": steps,
        "frame_skip": env.frame_skip,
    }


def _report(name: str, episodes: int, r: dict[str, float]) -> tuple[float, float]:
    """Print one repeat; return its ratios against the bare and the replayed physics."""
    dt_physics, control_dt = 0.001, 0.02
    bare = r["bare_rate"] * dt_physics
    replay = r["replay_rate"] * dt_physics
    sim = r["env_rate"] * control_dt
    period_us = 1e6 / r["env_rate"]
    physics_us = 1e6 * r["frame_skip"] / r["replay_rate"]
    print(f"HandOver-{name}: {episodes} episodes ({r['steps']:.0f} env steps, seeds 0..)")
    print(f"  bare mj_step:      {r['bare_rate']:10.0f} steps/s  ({bare:.1f} sim s per CPU s)")
    print(f"  env (no-op):       {r['env_rate']:10.1f} steps/s  ({sim:.1f} sim s per CPU s)")
    print(f"  ratio env / bare:  {sim / bare:10.2f}   (target >= 0.60)")
    print(
        f"  reference: bare mj_step replaying the env's controls {r['replay_rate']:.0f} "
        f"steps/s, ratio env / that {sim / replay:.2f}; per period {period_us:.0f} us, "
        f"of which {period_us - physics_us:.0f} us outside that physics"
    )
    return sim / bare, sim / replay


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=40, help="episodes (default 40)")
    parser.add_argument("--repeats", type=int, default=3, help="repeats per env (default 3)")
    parser.add_argument("--envs", nargs="+", default=list(ENVS), choices=list(ENVS))
    args = parser.parse_args()
    if args.repeats < 1 or args.episodes < 1:
        parser.error("--episodes and --repeats must be >= 1")
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    summary = []
    for name in args.envs:
        ratios = [_report(name, args.episodes, run(ENVS[name], args.episodes))]
        for _ in range(args.repeats - 1):
            ratios.append(_report(name, args.episodes, run(ENVS[name], args.episodes)))
        summary.append((name, ratios))
    print(f"summary over {args.repeats} repeat(s): median (min-max)")
    for name, ratios in summary:
        bare = sorted(r[0] for r in ratios)
        replay = sorted(r[1] for r in ratios)
        print(
            f"  HandOver-{name}: env / bare {statistics.median(bare):.2f} "
            f"({bare[0]:.2f}-{bare[-1]:.2f}), env / replayed controls "
            f"{statistics.median(replay):.2f} ({replay[0]:.2f}-{replay[-1]:.2f}); target >= 0.60"
        )


if __name__ == "__main__":
    main()
