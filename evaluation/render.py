"""``handover-gym render``: a PNG frame, or an MP4 video, of a seeded hand-over episode.

The picture comes from MuJoCo's renderer (headless: ``MUJOCO_GL=egl``, software rendering is
about 90 fps at 320x240). The video (``--video out.mp4``, written with ``imageio-ffmpeg``)
shows the scene beside the compensated wrist force and, with ``--detector``, the detector's
class probabilities, as the episode unfolds; a policy (default: the truth oracle) plays it.

    handover-gym render --seed 3 --out frame.png
    handover-gym render --seed 3 --video episode.mp4 --detector wpt-rvm
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from handover_gym.envs import DEFAULT_ENV_ID
from handover_gym.envs.spaces import DETECTOR_CLASSES
from handover_gym.evaluation.runner import PolicySpec, make_env

#: Frames per second of a video: every other 20 ms control step.
VIDEO_FPS = 25
#: Width of the signal panel beside the picture (px).
PANEL_WIDTH = 360


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="handover-gym render",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--env-id", default=DEFAULT_ENV_ID, help="env id (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--time", type=float, default=2.0, help="simulated time of the PNG frame (s)")
    p.add_argument("--camera", default="side", choices=["side", "front"])
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--out", type=Path, default=Path("handover.png"), help="PNG frame path")
    p.add_argument("--video", type=Path, default=None, help="write an MP4 of the episode here")
    p.add_argument("--policy", default="oracle", help="policy spec for the video (default oracle)")
    p.add_argument("--detector", default=None, help="detector for the video's probability panel")
    return p


def _episode_frames(env: Any, policy: Any, seed: int) -> tuple[list[NDArray[np.uint8]], dict]:
    """Play one episode; return a frame every other step and the signals to draw."""
    obs, info = env.reset(seed=seed)
    policy.reset()
    observe = getattr(policy, "observe_info", None)
    if observe is not None:
        observe(info)
    frames: list[NDArray[np.uint8]] = []
    signals: dict[str, list[Any]] = {"t": [], "force": [], "probs": []}
    for step in range(env.spec.max_episode_steps or 500):
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(int(np.asarray(action).reshape(-1)[0]))
        if observe is not None:
            observe(info)
        signals["t"].append(info["time"])
        signals["force"].append(float(np.linalg.norm(info["ft"][-1, :3])))
        probs = info["detector"]["probabilities"]
        signals["probs"].append(probs[-1] if probs else [np.nan] * len(DETECTOR_CLASSES))
        if step % 2 == 1:
            frames.append(env.render())
        if terminated or truncated:
            signals["outcome"] = [info["outcome"] or env.unwrapped.outcome_at_time_limit()]
            break
    return frames, signals


def _panel(signals: dict, height: int, with_detector: bool) -> tuple[NDArray[np.uint8], tuple]:
    """The whole episode's signal panel as an RGB image (height x PANEL_WIDTH), and the
    pixel columns of its time axis (x of t = 0 and of the last step)."""
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    rows = 2 if with_detector else 1
    fig, axes = plt.subplots(rows, 1, figsize=(PANEL_WIDTH / 100, height / 100), dpi=100)
    axes = np.atleast_1d(axes)
    t = np.asarray(signals["t"])
    axes[0].plot(t, np.asarray(signals["force"]), color="k", lw=1)
    axes[0].set_ylim(0, max(5.0, 1.1 * max(signals["force"])))
    axes[0].set_ylabel("|F| wrist (N)")
    if with_detector:
        probs = np.asarray(signals["probs"], dtype=float)
        for k, name in enumerate(DETECTOR_CLASSES):
            axes[1].plot(t, probs[:, k], lw=1, label=name)
        axes[1].set_ylim(0, 1)
        axes[1].set_ylabel("p(class)")
        axes[1].legend(loc="upper left", fontsize=7)
    for ax in axes:
        ax.set_xlim(0, t[-1])
    axes[-1].set_xlabel("time (s)")
    fig.subplots_adjust(left=0.2, right=0.96, top=0.96, bottom=0.12, hspace=0.35)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    image = np.asarray(canvas.buffer_rgba())[:, :, :3].copy()
    x0, x1 = (axes[0].transData.transform((x, 0.0))[0] for x in (0.0, float(t[-1])))
    plt.close(fig)
    return image, (x0, x1)


def _reveal(panel: NDArray[np.uint8], axis: tuple, fraction: float) -> NDArray[np.uint8]:
    """The panel with the part of the time axis not yet played greyed out."""
    out = panel.copy()
    cut = round(axis[0] + fraction * (axis[1] - axis[0]))
    out[:, cut + 1 : int(axis[1]) + 1] = (out[:, cut + 1 : int(axis[1]) + 1] // 4) + 190
    return out


def write_video(args: argparse.Namespace) -> Path:
    """Record the seeded episode as an MP4 (picture + signal panel)."""
    try:
        import imageio_ffmpeg
    except ImportError as err:  # an optional extra
        raise ValueError(
            "--video needs imageio-ffmpeg: pip install -c constraints.txt -e '.[video]'"
        ) from err
    kwargs: dict[str, Any] = {
        "render_mode": "rgb_array",
        "width": args.width,
        "height": args.height,
        "camera": args.camera,
    }
    if args.detector is not None:
        kwargs["detector"] = args.detector
    env = make_env(args.env_id, kwargs)
    policy = PolicySpec.parse(args.policy).build()
    frames, signals = _episode_frames(env, policy, args.seed)
    env.close()
    out: Path = args.video
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp.mp4")
    size = (args.width + PANEL_WIDTH, args.height)
    writer = imageio_ffmpeg.write_frames(str(tmp), size, fps=VIDEO_FPS, macro_block_size=1)
    writer.send(None)
    panel, axis = _panel(signals, args.height, args.detector is not None)
    try:
        for k, frame in enumerate(frames):
            shown = _reveal(panel, axis, (k + 1) / len(frames))
            writer.send(np.ascontiguousarray(np.concatenate([frame, shown], axis=1)))
    finally:
        writer.close()
    os.replace(tmp, out)
    print(f"wrote {out} ({len(frames)} frames at {VIDEO_FPS} fps; outcome {signals['outcome'][0]})")
    return out


def write_frame(args: argparse.Namespace) -> Path:
    """A PNG of the scene at ``args.time`` of a seeded firm-grasp episode (no release)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    env = make_env(
        args.env_id,
        {
            "render_mode": "rgb_array",
            "width": args.width,
            "height": args.height,
            "camera": args.camera,
            "behaviours": ["firm_grasp"],
            "obstacles": ["none"],
        },
    )
    env.reset(seed=args.seed)
    t = 0.0
    while t < args.time:
        _, _, term, trunc, info = env.step(0)
        t = info["time"]
        if term or trunc:
            break
    frame = env.render()
    env.close()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(f".{args.out.name}.tmp.png")
    plt.imsave(tmp, frame)
    os.replace(tmp, args.out)
    print(f"wrote {args.out} ({frame.shape[1]}x{frame.shape[0]}, t = {t:.2f} s)")
    return Path(args.out)


#: Latest ``--time`` of a frame (s); an episode ends (and the frame is taken) before it.
MAX_FRAME_TIME = 600.0
#: Largest ``--width`` / ``--height`` (px) of the offscreen buffer.
MAX_SIZE = 4096


def check_args(args: argparse.Namespace) -> None:
    """``--time``, ``--width`` and ``--height`` in range, else ``ValueError`` naming them."""
    if not math.isfinite(args.time) or not 0.0 <= args.time <= MAX_FRAME_TIME:
        raise ValueError(f"--time must be a time in [0, {MAX_FRAME_TIME:g}] s, got {args.time!r}")
    for name in ("width", "height"):
        value = getattr(args, name)
        if not 1 <= value <= MAX_SIZE:
            raise ValueError(f"--{name} must be in 1..{MAX_SIZE} px, got {value!r}")


def main(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    check_args(args)
    os.environ.setdefault("MUJOCO_GL", "egl")
    if args.video is not None:
        write_video(args)
    else:
        write_frame(args)
    return 0


__all__ = ["main", "write_frame", "write_video"]
