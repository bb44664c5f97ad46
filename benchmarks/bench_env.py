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
   ``HandOverScene.run``-equivalent physics;
5. with ``--parts``: where a period's CPU time goes, the same episodes played once more with
   each part of a step timed around its calls (:data:`PARTS`; exclusive time: a part's
   callees that are parts themselves are not counted in it; the timers add about a
   microsecond a call, counted in the part that calls).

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
from handover_gym.envs.handover_scene import PARTNER_ORIGIN, HandOverScene
from handover_gym.envs.judge import EpisodeJudge
from handover_gym.envs.partner import PartnerController
from handover_gym.envs.sensor import ForceTorqueSensor, MotionEstimator
from handover_gym.envs.wrist import EstimatedWrist
from handover_gym.trajectories.generator import JointTrajectoryGenerator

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


#: The parts of a step ``--parts`` times: (class, method, label).
PARTS: tuple[tuple[type, str, str], ...] = (
    (HandOverScene, "run", "physics (HandOverScene.run: the rollout and its set-up)"),
    (MotionEstimator, "features", "wrist: motion estimate (MotionEstimator.features)"),
    (ForceTorqueSensor, "read", "wrist: sensor filter, quantisation (ForceTorqueSensor.read)"),
    (EstimatedWrist, "process", "wrist: the rest (compensation)"),
    (HandOverScene, "wrist_stream", "wrist: its stream out of sensordata"),
    (HandOverScene, "process", "HandOverScene.process (the period's record)"),
    (HandOverScene, "compensate_payload_gravity", "payload feed-forward"),
    (JointTrajectoryGenerator, "step", "Ruckig (JointTrajectoryGenerator.step)"),
    (HandOverEnv, "_plan_arm", "arm planning (IK at 50 Hz, track)"),
    (PartnerController, "update", "partner: update"),
    (PartnerController, "setpoints", "partner: set-points"),
    (PartnerController, "grip_limits", "partner: grip limits"),
    (HandOverEnv, "_partner_senses", "partner: senses"),
    (EpisodeJudge, "record", "judge: record"),
    (EpisodeJudge, "decide", "judge: decide"),
    (EpisodeJudge, "partner_holding", "judge: partner holding"),
    (EpisodeJudge, "truth", "judge: truth"),
    (HandOverEnv, "_observation", "observation"),
    (HandOverEnv, "_info", "info"),
    (HandOverEnv, "_noise", "sensor noise"),
    (HandOverEnv, "_check_stable", "stability check"),
    (HandOverEnv, "_gripper_setpoints", "gripper set-points"),
    (HandOverEnv, "_take_action", "action"),
    (HandOverEnv, "_apply_action", "action"),
    (HandOverEnv, "_rewards", "rewards"),
    (HandOverEnv, "reset", "resets (per period of the episodes)"),
    (HandOverEnv, "step", "the rest of step"),
)


def _timed(cls: type, name: str, label: str, table: dict[str, float], stack: list[float]) -> Any:
    """Replace ``cls.name`` by a wrapper adding its exclusive CPU time to ``table[label]``;
    return the original."""
    original = getattr(cls, name)

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        start = time.process_time()
        stack.append(0.0)
        try:
            return original(*args, **kwargs)
        finally:
            spent = time.process_time() - start
            table[label] = table.get(label, 0.0) + spent - stack.pop()
            if stack:
                stack[-1] += spent

    setattr(cls, name, wrapper)
    return original


def parts(env_class: Callable[[], HandOverEnv], episodes: int) -> tuple[dict[str, float], int]:
    """CPU s per part (:data:`PARTS`) over ``episodes`` seeded no-op episodes, and the number
    of periods."""
    env = env_class()
    table: dict[str, float] = {}
    stack: list[float] = []
    originals = [(cls, name, _timed(cls, name, label, table, stack)) for cls, name, label in PARTS]
    periods = 0
    try:
        for seed in range(episodes):
            env.reset(seed=seed)
            for _ in range(500):
                _, _, term, trunc, _ = env.step(0)
                periods += 1
                if term or trunc:
                    break
    finally:
        for cls, name, original in originals:
            setattr(cls, name, original)
    return table, periods


def _report_parts(name: str, table: dict[str, float], periods: int) -> None:
    total = sum(table.values())
    print(f"HandOver-{name}: where a period's CPU time goes (us per period, {periods} periods)")
    for label, spent in sorted(table.items(), key=lambda kv: -kv[1]):
        print(f"  {1e6 * spent / periods:7.0f}  {label}")
    physics = table.get(PARTS[0][2], 0.0)
    print(
        f"  {1e6 * total / periods:7.0f}  the period, of which "
        f"{1e6 * (total - physics) / periods:.0f} outside HandOverScene.run"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=40, help="episodes (default 40)")
    parser.add_argument("--repeats", type=int, default=3, help="repeats per env (default 3)")
    parser.add_argument("--envs", nargs="+", default=list(ENVS), choices=list(ENVS))
    parser.add_argument(
        "--parts", action="store_true", help="then time each part of a step (see PARTS)"
    )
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
    if args.parts:
        for name in args.envs:
            _report_parts(name, *parts(ENVS[name], args.episodes))


if __name__ == "__main__":
    main()
