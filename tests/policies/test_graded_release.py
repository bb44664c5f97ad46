"""graded-release's stages on made-up wrist readings: the let-go on a rising share, and the
return to the graded grip when the share stalls at the let-go grip (a weak grip at its hold)."""

from __future__ import annotations

import numpy as np
import pytest

from handover_gym.envs.spaces import GRAVITY, GRIPPER_MASS, HOLD_LEVEL, OBS, OBS_GRIP_MEASURED
from handover_gym.policies.grip import LADDER, GradedReleasePolicy

WEIGHT = 7.4  # N: the object with one ring


def _obs(share: float, t: float, grip: float = 35.0, opening: float = 0.04) -> np.ndarray:
    """A grip-commanding version's observation: the arm presents the object at rest, the
    partner carries ``share`` of it, the pads press ``grip`` N."""
    obs = np.zeros(OBS_GRIP_MEASURED + 1, dtype=np.float32)
    gripper = GRIPPER_MASS * GRAVITY
    obs[OBS.payload_weight] = gripper + WEIGHT
    obs[OBS.held_load] = gripper + (1.0 - share) * WEIGHT
    obs[OBS.phase] = [0.0, 1.0, 0.0, 0.0]  # hold
    obs[OBS.gripper_opening] = opening
    obs[OBS.time] = t
    obs[OBS_GRIP_MEASURED] = grip
    return obs


def _play(policy: GradedReleasePolicy, shares: list[float]) -> list[int]:
    """The grip level for each share, the pads pressing what the last level asked for."""
    policy.reset()
    levels, grip = [], 35.0
    for i, share in enumerate(shares):
        level = int(policy.predict(_obs(share, 0.02 * i, grip))[0][1])
        levels.append(level)
        grip = float(LADDER[level])
    return levels


def _transfer(plateau: float | None) -> list[float]:
    """Ten periods at rest, then the share rising 0.04 a period, to 1.0 or to ``plateau``."""
    rising = list(np.arange(0.0, 1.0001, 0.04))
    if plateau is not None:
        rising = [min(s, plateau) for s in rising] + [plateau] * 30
    return [0.0] * 10 + rising + [1.0 if plateau is None else plateau] * 10


def test_a_rising_share_is_let_go_and_opened() -> None:
    levels = _play(GradedReleasePolicy(detector=None), _transfer(None))
    assert levels[0] == HOLD_LEVEL and 1 in levels and levels[-1] == 0
    assert levels.index(1) < levels.index(0)


def test_a_share_that_stalls_at_the_let_go_grip_is_gripped_again() -> None:
    # a weak grip holding 58 % of the weight: the let-go grip (1.9 N per pad holds 3.8 N)
    # would be left with 3.1 N of it
    levels = _play(GradedReleasePolicy(detector=None), _transfer(0.58))
    first = levels.index(1)
    assert max(levels[first:]) > 1  # the graded grip again
    assert levels[-1] > 1 and 0 not in levels  # never let go again below the 75 % share
    # the rule off: the let-go grip stays on the plateau
    plain = _play(GradedReleasePolicy(detector=None, stall_periods=0), _transfer(0.58))
    assert plain[-1] == 1


def test_after_a_stall_a_share_past_relight_lets_go_again() -> None:
    shares = _transfer(0.58)[:-10] + list(np.arange(0.62, 1.0001, 0.04)) + [1.0] * 10
    levels = _play(GradedReleasePolicy(detector=None), shares)
    assert levels[-1] == 0


@pytest.mark.parametrize(
    ("key", "value"),
    [("stall_periods", -1), ("stall_periods", 1.5), ("stall_periods", True), ("stall_rise", 2.0)],
)
def test_bad_stall_arguments_are_refused(key: str, value: object) -> None:
    with pytest.raises(ValueError, match=key):
        GradedReleasePolicy(**{key: value})  # type: ignore[arg-type]
