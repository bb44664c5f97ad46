"""HandOver-v0 ``rgb_array`` rendering (MuJoCo's renderer; skips where no GL context exists)."""

from __future__ import annotations

import numpy as np
import pytest

from handover_gym.envs.handover import HandOverEnv


def _renderer_or_skip(env: HandOverEnv) -> np.ndarray:
    try:
        frame = env.render()
    except Exception as err:  # no OpenGL platform here: say so
        if "OpenGL" in str(err) or "gl" in type(err).__name__.lower() or "EGL" in str(err):
            pytest.skip(f"no OpenGL context for MuJoCo's renderer (MUJOCO_GL=egl?): {err}")
        raise
    assert frame is not None
    return frame


def test_rgb_array_frame() -> None:
    env = HandOverEnv(render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    for _ in range(10):
        env.step(0)
    frame = _renderer_or_skip(env)
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # a scene, not a blank image
    env.close()


def test_render_without_mode_warns_and_returns_none() -> None:
    env = HandOverEnv()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
