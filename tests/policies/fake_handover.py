"""TEST-ONLY stand-in for HandOver-v0: the interface contract with trivial dynamics.

Used by the policy and evaluation unit tests so they run without MuJoCo (and before the
real env existed). It writes observations through the contract's layout
(``handover_gym.envs.spaces.OBS``), takes its ``Action`` values and HandOver-v0's ``info``
keys, with a scripted partner:

- first contact at 0.4 s (every behaviour but ``miss``/``none``);
- ``firm_grasp``: secure grasp at 0.6 s, the held load halves, the detector says *grasp*
  from 0.64 s on;
- ``weak_grasp``: contact without a secure grasp; the detector says *noise*;
- ``bump``: a short force peak at 0.4 s; the detector says *collision* briefly;
- ``obstacles=("obstacle",)``: the arm hits an obstacle at 0.8 s; stopping within 0.3 s ends
  the episode ``collision_handled``, else ``collision_unhandled`` at 1.1 s.

The episode ends at 2 s at the latest (``timeout`` after a secure grasp, else ``kept``).
Importing the module registers ``FakeHandOver-v0``; ``gym.make("fake_handover:FakeHandOver-v0")``
imports and registers it in any process.
"""

from __future__ import annotations

import math
import time
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import register, registry

from handover_gym.envs.spaces import OBS, OBS_SIZE, PHASES, Action

DT = 0.02
CONTACT, SECURE, COLLISION, END = 0.4, 0.6, 0.8, 2.0
BEHAVIOURS = ("firm_grasp", "weak_grasp", "bump", "miss", "none")
INF = math.inf


def _inf(value: float | None) -> float:
    return INF if value is None else float(value)


class FakeHandOverEnv(gym.Env):
    """Contract-shaped fake of HandOver-v0 (see the module docstring)."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        detector: Any = None,
        behaviours: tuple[str, ...] = BEHAVIOURS,
        speeds: tuple[str, ...] = ("slow", "normal", "fast"),
        rings: tuple[int, ...] = (0, 1, 2),
        orientations: tuple[str, ...] = ("up",),
        obstacles: tuple[str, ...] = ("none",),
        step_sleep: float = 0.0,
        render_mode: str | None = None,
    ) -> None:
        self.render_mode = render_mode
        self.detector = detector
        self.behaviours, self.speeds, self.rings = tuple(behaviours), tuple(speeds), tuple(rings)
        self.obstacles = tuple(obstacles)
        self.step_sleep = step_sleep
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (OBS_SIZE,), np.float32)
        self.action_space = gym.spaces.Discrete(4)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        self.scenario = {
            "behaviour": str(rng.choice(self.behaviours)),
            "speed": str(rng.choice(self.speeds)),
            "rings": int(rng.choice(self.rings)),
            "obstacle": str(rng.choice(self.obstacles)),
        }
        self.t = 0.0
        self.release_time: float | None = None
        self.stop_time: float | None = None
        self.collisions: list[float] = []
        self.outcome: str | None = None
        self.peak = 0.0
        self.peak_after = INF
        obs, info = self._obs(np.zeros((20, 6))), self._info(np.zeros((20, 6)), [])
        info["scenario"] = dict(self.scenario)
        return obs, info

    # -- partner model --------------------------------------------------------------------
    def _secure(self) -> float | None:
        return SECURE if self.scenario["behaviour"] == "firm_grasp" else None

    def _contact(self) -> float | None:
        return None if self.scenario["behaviour"] in ("miss", "none") else CONTACT

    def _probs(self) -> list[float]:
        b, t = self.scenario["behaviour"], self.t
        if self.collisions and t >= self.collisions[0] + 0.04:
            return [0.9, 0.05, 0.05]
        if b == "firm_grasp" and t >= SECURE + 0.04:
            return [0.05, 0.9, 0.05]
        if b == "bump" and CONTACT + 0.02 <= t < CONTACT + 0.1:
            return [0.8, 0.1, 0.1]
        return [0.05, 0.05, 0.9]

    def _obs(self, ft: np.ndarray) -> np.ndarray:
        obs = np.zeros(OBS_SIZE, dtype=np.float32)
        obs[OBS.wrench], obs[OBS.wrench_mean] = ft[-1], ft.mean(axis=0)
        obs[OBS.force_peak] = np.linalg.norm(ft[:, :3], axis=1).max()
        payload = 0.0 if self.release_time is not None else 10.0
        holding = self._secure() is not None and self.t >= SECURE
        obs[OBS.held_load] = payload * (0.4 if holding else 1.0)
        obs[OBS.payload_weight] = payload
        obs[OBS.phase.start + PHASES.index("track")] = 1.0
        obs[OBS.released] = float(self.release_time is not None)
        obs[OBS.time] = self.t
        if self.detector is not None:
            obs[OBS.detector] = self._probs()
        return obs

    def _info(self, ft: np.ndarray, decisions: list[tuple[float, list[float]]]) -> dict[str, Any]:
        holding = self._secure() is not None and self.t >= SECURE
        contact = self._contact()
        return {
            "ft": ft,
            "ft_raw": ft,
            "ft_time": self.t - DT + (np.arange(20) + 1) * 0.001,
            "time": self.t,
            "phase": "track",
            "release_time": _inf(self.release_time),
            "stop_time": _inf(self.stop_time),
            "retract_time": INF,
            "release_end_time": INF,
            "sensor_overload": False,
            "reflex": False,
            "truth": {
                "first_contact_time": _inf(
                    contact if contact is not None and self.t >= CONTACT else None
                ),
                "secure_grasp_time": _inf(self._secure() if holding else None),
                "collision_times": list(self.collisions),
                "collision_objects": ["obstacle"] * len(self.collisions),
                "peak_force": self.peak,
                "peak_force_after_collision": self.peak_after,
                "load_share": 0.0,
                "load_onset_time": INF,
                "load_transfer_times": [INF, INF, INF],
                "share_at_release": INF,
                "release_end_time": INF,
                "release_complete_time": INF,
                "regrips": 0,
                "over_holding": 0.0,
                "human_release_time": INF,
                "tug_peak": 0.0,
                "tug_time": 0.0,
                "arm_at_rest_time": INF,
                "travel_after_collision": INF,
                "object_weight": 10.0,
                "outcome": self.outcome or "",
                "partner_state": "holding" if holding else "reaching",
                "partner_holding": holding,
                "partner_grip_force": 0.0,
                "object_height": 1.0,
                "behaviour": self.scenario["behaviour"],
            },
            "outcome": self.outcome or "",
            "detector": {
                "times": [d[0] for d in decisions],
                "probabilities": [d[1] for d in decisions],
            },
            "reward_outcome": 0.0,
        }

    def step(self, action: int):
        if self.step_sleep:
            time.sleep(self.step_sleep)
        self.t = round(self.t + DT, 6)
        force = 0.0
        contact = self._contact()
        if contact is not None and self.t >= contact:
            force = 5.0
        if self.scenario["obstacle"] != "none" and self.t >= COLLISION:
            if not self.collisions:
                self.collisions.append(COLLISION)
            force = 0.0 if self.stop_time is not None else 15.0
        ft = np.zeros((20, 6))
        ft[:, 2] = force
        if action == Action.RELEASE and self.release_time is None:
            self.release_time = self.t
            holding = self._secure() is not None and self.t >= SECURE
            self.outcome = "handed_over" if holding else "dropped"
        elif action == Action.STOP and self.stop_time is None:
            self.stop_time = self.t
        if self.outcome is None and self.collisions:
            if self.stop_time is not None and self.stop_time - self.collisions[0] <= 0.3:
                self.outcome = "collision_handled"
            elif self.t >= COLLISION + 0.3:
                self.outcome = "collision_unhandled"
        if self.outcome is None and self.t >= END - 1e-9:
            self.outcome = "timeout" if self._secure() is not None else "kept"
        norms = np.linalg.norm(ft[:, :3], axis=1)
        self.peak = max(self.peak, float(norms.max()))
        if self.collisions:
            self.peak_after = (
                float(norms.max())
                if math.isinf(self.peak_after)
                else max(self.peak_after, float(norms.max()))
            )
        decisions = [(self.t, self._probs())] if self.detector is not None else []
        reward = 1.0 if self.outcome in ("handed_over", "kept", "collision_handled") else 0.0
        info = self._info(ft, decisions)
        return self._obs(ft), reward, self.outcome is not None, False, info


if "FakeHandOver-v0" not in registry:
    register(id="FakeHandOver-v0", entry_point=FakeHandOverEnv, max_episode_steps=200)
