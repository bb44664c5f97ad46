"""A scripted probe-then-release for a version whose action commands the grip (HandOver-v2).

Passive readings cannot tell a weak grasp from a firm one before the weak one gives way: both
lift the object as the load moves (``docs/reports/frontier``). A small tug can (Li, Shao & Hsu
2026: a firm grasp resists a probe, a touch does not): the robot pulls the presented object
:data:`~handover_gym.envs.spaces.PROBE_DEPTH` towards itself and back
(:attr:`~handover_gym.envs.spaces.ArmCommand.PROBE`), and the wrist feels the partner's hand
holding the object back. A firm grip transmits the pull to the partner's arm (its stiffness
times the tug); a weak one slides, and a hand that only touches the object holds nothing back.

The policy holds at the hold level until the partner carries ``probe_share`` of the weight,
probes once, and lets go (grip level 0) as soon as the wrist's force has moved by
``resist_force`` from where it was at the probe's start and grown (its norm above the
start's: a grip holding the object back adds force, a force that goes away holds nothing;
a collision call during the probe is a hit, not a grip: the arm stops and holds); a probe
that ends without such resistance leaves the robot holding (the partner can still take it: a
later rise of the share to ``release_share`` lets go, as long as the reading is one a hand
gives: at most 1.15 and no collision). An arm the detector's collision call stopped before
its probe (a fast partner's touch reads as a hit) cannot probe (the probe is a presenting
arm's); it falls back to the detector-trigger's release rule
(:class:`~handover_gym.policies.scripted.DetectorTriggerPolicy`'s defaults: *grasp* the
likeliest class at :data:`~handover_gym.policies.scripted.GRASP_THRESHOLD` or more for
:data:`FALLBACK_STREAK` periods, then the first period the partner carries
:data:`~handover_gym.policies.scripted.LOAD_SHARE_GATE` of the weight). Everything it reads
is in the observation.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from handover_gym.envs.spaces import (
    HOLD_LEVEL,
    OBS,
    PHASES,
    PROBE_TIME,
    ArmCommand,
)
from handover_gym.policies.grip import HOLD_SETTLE, count_streak, predict_batch, wrist_load
from handover_gym.policies.scripted import (
    COLLISION_THRESHOLD,
    GRASP_CONSECUTIVE,
    GRASP_THRESHOLD,
    LOAD_SHARE_GATE,
    detector_call,
)

#: A share that rose more than this in one period is a swing of the reading, not a hand (as
#: for :class:`~handover_gym.policies.grip.GradedReleasePolicy`'s ``max_rise``).
MAX_RISE = 0.15
#: Control periods a probe lasts (20 ms periods), plus two for the arm to start it.
PROBE_PERIODS = round(PROBE_TIME / 0.02) + 2
#: A stopped arm's fallback: the *grasp* streak of the detector-trigger's default (periods).
FALLBACK_STREAK = GRASP_CONSECUTIVE


class ProbeReleasePolicy:
    """Probe the partner's grasp with a small tug; let go once it resists.

    Parameters
    ----------
    probe_share : float
        Partner share (wrist reading) at which the robot probes, held for ``streak`` periods.
    resist_force : float
        Change of the wrist's compensated force (N, norm of the change from the probe's
        start) that counts as the partner's grip holding the object back, if the force grew
        (its norm is above the start's).
    release_share : float
        Without a resisting probe, the share that lets go all the same (the partner carries
        the object), held for ``streak`` periods; above 1 never.
    streak : int
        Periods in a row a share must hold.
    detector : str or None
        The env's detector for the collision stop (default the bundled ``"wpt-rvm"``).
    collision_threshold : float
        A *collision* probability of at least this before the probe stops the arm.
    """

    name: ClassVar[str] = "probe-release"
    needs_detector: ClassVar[bool] = False
    commands_grip: ClassVar[bool] = True

    def __init__(
        self,
        probe_share: float = 0.3,
        resist_force: float = 6.0,
        release_share: float = 0.95,
        streak: int = 2,
        detector: str | None = "wpt-rvm",
        collision_threshold: float = 0.8,
    ) -> None:
        for key, value, low, high in (
            ("probe_share", probe_share, 0.0, 1.0),
            ("resist_force", resist_force, 0.0, 1000.0),
            ("release_share", release_share, 0.0, 2.0),
            ("collision_threshold", collision_threshold, 0.0, 1.0),
        ):
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{key} must be a number, got {value!r}")
            if not low <= float(value) <= high:
                raise ValueError(f"{key} must be in [{low}, {high}], got {value!r}")
        if isinstance(streak, bool) or not isinstance(streak, int) or not 1 <= streak <= 50:
            raise ValueError(f"streak must be an int in [1, 50], got {streak!r}")
        if detector is not None and not isinstance(detector, str):
            raise ValueError(f"detector must be a model name or None, got {detector!r}")
        self.probe_share, self.resist_force = float(probe_share), float(resist_force)
        self.release_share, self.streak = float(release_share), streak
        self.detector, self.collision_threshold = detector, float(collision_threshold)
        self._memory: dict[int, dict[str, Any]] = {}

    def reset(self) -> None:
        """Forget the current episode(s)."""
        self._memory.clear()

    def env_kwargs(self) -> dict[str, Any]:
        """The detector it reads collisions from."""
        return {"detector": self.detector}

    def params(self) -> dict[str, Any]:
        """The constructor arguments, for result-file headers."""
        return {
            "probe_share": self.probe_share,
            "resist_force": self.resist_force,
            "release_share": self.release_share,
            "streak": self.streak,
            "detector": self.detector,
            "collision_threshold": self.collision_threshold,
        }

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:
        """``[arm, grip level]`` for one observation ``(31,)`` or a batch ``(n, 31)``."""
        actions = predict_batch(self.name, observation, episode_start, self._memory, self._step)
        return actions, state

    _count = staticmethod(count_streak)

    def _step(self, obs: np.ndarray, memory: dict[str, Any]) -> tuple[int, int]:
        if memory.get("released"):
            return ArmCommand.CONTINUE, 0
        share = float(wrist_load(obs)[2])
        force = np.asarray(obs[OBS.wrench][:3], dtype=np.float64)
        # after a probe that felt no resistance, a partner that carries the object all the
        # same (a reading no bump or swing gives: at most 1.15, no collision) takes it
        carried = memory.get("probed", False) and self.release_share <= share <= 1.15
        carried = carried and float(obs[OBS.detector.start]) < self.collision_threshold
        if self._count(memory, "carried", carried) >= self.streak:
            memory["released"] = True
            return ArmCommand.CONTINUE, 0
        p_collision = float(obs[OBS.detector.start])
        if self._stopped_fallback(obs, memory, share):
            memory["released"] = True
            return ArmCommand.CONTINUE, 0
        probe = memory.get("probe")  # periods since the probe started, and its start force
        if (
            probe is not None
            and self.detector is not None
            and p_collision >= self.collision_threshold
        ):
            memory["probe"], memory["probed"] = None, True  # a hit, not a grip: hold and stop
            return ArmCommand.STOP, HOLD_LEVEL
        if probe is not None:
            periods, start = probe
            memory["probe"] = (periods + 1, start)
            if self._resists(force, start):
                memory["released"] = True  # the partner's grip holds the object back
                return ArmCommand.CONTINUE, 0
            if periods + 1 >= PROBE_PERIODS:
                memory["probe"], memory["probed"] = None, True
            return ArmCommand.CONTINUE, HOLD_LEVEL
        if self.detector is not None and not memory.get("probed"):
            if p_collision >= self.collision_threshold:
                return ArmCommand.STOP, HOLD_LEVEL
        phase = obs[OBS.phase]
        presenting = phase[PHASES.index("hold")] > 0.5
        settled = self._count(memory, "presenting", bool(presenting)) >= HOLD_SETTLE
        last, memory["last_share"] = memory.get("last_share", share), share
        steady = share - last <= MAX_RISE  # a moving arm's swing, not a hand taking the load
        taking = settled and steady and share >= self.probe_share and not memory.get("probed")
        if self._count(memory, "taking", taking) >= self.streak:
            memory["probe"] = (0, force)
            return ArmCommand.PROBE, HOLD_LEVEL
        return ArmCommand.CONTINUE, HOLD_LEVEL

    def _resists(self, force: np.ndarray, start: np.ndarray) -> bool:
        """Whether the wrist's force during the probe is the partner's grip holding the object
        back: moved by ``resist_force`` from the probe's start and grown (its norm above the
        start's).

        A grip that holds the object back against the tug adds force at the wrist; a force
        already there at the probe's start that goes away moves the reading as much with
        nothing holding the object: a fast partner's push at contact still settling when
        the probe starts, with a weak grip slipping off (heldout-v2 seed 800035: the norm
        fell 7.7 N while the change read 8.5 N, one period into the probe; a rule on the
        change alone lets that object go, and it falls). On the 50 firm grips of heldout-v2
        and standard-v2 whose probe moved the force by ``resist_force`` (6 N) the norm had
        grown 4.2 to 6.9 N when it did; on the one weak grip whose change reached 6 N with a
        shrinking norm it fell 6.9 N or more.
        """
        if float(np.linalg.norm(force - start)) < self.resist_force:
            return False
        return float(np.linalg.norm(force)) > float(np.linalg.norm(start))

    def _stopped_fallback(self, obs: np.ndarray, memory: dict[str, Any], share: float) -> bool:
        """An arm stopped before its probe: the detector-trigger's release (a *grasp* streak,
        then the load-share gate); False for a presenting, probing or probed arm."""
        stopped = float(obs[OBS.phase][PHASES.index("stop")]) > 0.5
        if not stopped or memory.get("probed") or memory.get("probe") is not None:
            return False
        probs = np.asarray(obs[OBS.detector], dtype=np.float64)
        grasp = detector_call(probs, GRASP_THRESHOLD, COLLISION_THRESHOLD) == "grasp"
        streak = self._count(memory, "fallback_grasp", grasp)
        memory["fallback_armed"] = memory.get("fallback_armed", False) or (
            streak >= FALLBACK_STREAK
        )
        return bool(memory["fallback_armed"]) and share >= LOAD_SHARE_GATE


__all__ = ["FALLBACK_STREAK", "PROBE_PERIODS", "ProbeReleasePolicy"]
