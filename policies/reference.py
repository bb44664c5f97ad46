"""Reference policies that read ground truth: bounds for the benchmark, not competitors.

:class:`SensorLimitedOraclePolicy` is the *wrist-sensor bound*: it lets go when the partner
truly carries a set share of the object's weight. A policy that sees only the wrist wrench
cannot know the partner holds the object before the load on the wrist has moved, so no
wrist-only policy can release with the partner carrying that share much earlier than this
one does (on HandOver-v1, whose judge tracks the load share). The truth oracle
(:class:`~handover_gym.policies.scripted.OraclePolicy`) releases at the secure grasp, which a
wrist sensor may not see at all.

Like the truth oracle, it reads ``info["truth"]`` through an explicit :meth:`observe_info`
hook the evaluation runner calls after every ``reset`` and ``step``; it never reads truth from
the observation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from handover_gym.envs.spaces import Action, is_obstacle
from handover_gym.policies.scripted import ScriptedPolicy, _flag, _number

#: Truth key this policy needs: the partner's share of the object's weight (HandOver-v1).
LOAD_SHARE_KEY = "load_share"


class SensorLimitedOraclePolicy(ScriptedPolicy):
    """Releases when the partner's true share of the load first passes ``share``.

    **Reference, not a competitor** (the "wrist-sensor bound"). It reads ground truth,
    ``info["truth"]["load_share"]`` (the partner's vertical force on the object over its
    weight, at the last sample of the period) and ``info["truth"]["collision_objects"]``,
    through :meth:`observe_info`, which the evaluation runner calls with every ``info``. It
    acts in the period after the one whose share reached ``share``, and stops the arm at the
    first obstacle hit (a partner's bump is not one), like the truth oracle.

    Parameters
    ----------
    share : float
        Share of the object's weight the partner must carry before the release, in (0, 1].
        The default 0.5: the partner carries more than the robot. (The KTH human giver let
        go at about 61 % transfer.)
    stop_on_collision : bool
        Stop the arm at the first ground-truth obstacle collision.

    Raises
    ------
    ValueError
        ``share`` is not a number in (0, 1] or ``stop_on_collision`` not a bool (the
        message names the argument); at the first ``info`` of an env that does not report
        ``info["truth"]["load_share"]`` (every hand-over version reports it).

    Examples
    --------
    >>> policy = SensorLimitedOraclePolicy(share=0.5)
    >>> obs = np.zeros(29, dtype=np.float32)
    >>> policy.observe_info({"truth": {"load_share": 0.3, "collision_objects": []}})
    >>> int(policy.predict(obs)[0])
    0
    >>> policy.observe_info({"truth": {"load_share": 0.55, "collision_objects": []}})
    >>> int(policy.predict(obs)[0])
    1
    """

    name = "sensor-oracle"
    #: Tells the runner to pass every ``info`` to :meth:`observe_info`.
    reads_truth: ClassVar[bool] = True
    #: ``info["truth"]`` keys the policy needs from the env.
    required_truth: ClassVar[tuple[str, ...]] = (LOAD_SHARE_KEY,)

    def __init__(self, share: float = 0.5, stop_on_collision: bool = True) -> None:
        super().__init__()
        share = _number("share", share)
        if not 0.0 < share <= 1.0:
            raise ValueError(f"share must be in (0, 1], got {share}")
        self.share = share
        self.stop_on_collision = _flag("stop_on_collision", stop_on_collision)
        self._passed = False
        self._obstacle_hit = False

    def params(self) -> dict[str, Any]:
        return {"share": self.share, "stop_on_collision": self.stop_on_collision}

    def reset(self) -> None:
        super().reset()
        self._passed = False
        self._obstacle_hit = False

    def observe_info(self, info: Mapping[str, Any]) -> None:
        """Take the load share and collisions of the latest ``reset``/``step`` info.

        Single env only (one info per call).

        Raises
        ------
        ValueError
            The info has no ``truth["load_share"]``: the env does not report the load share.
        """
        truth = info.get("truth") or {}
        if LOAD_SHARE_KEY not in truth:
            raise ValueError(
                "sensor-oracle: the env does not report the load share "
                "(info['truth']['load_share'] is missing): run it on a hand-over env, which "
                "tracks the load-transfer ground truth"
            )
        value = truth[LOAD_SHARE_KEY]
        share = float(value) if value is not None else math.nan
        # latched: the first period whose share reached the threshold decides (NaN never does)
        self._passed = self._passed or share >= self.share
        self._obstacle_hit = any(map(is_obstacle, truth.get("collision_objects", ())))

    def _decide(self, obs: np.ndarray, memory: dict[str, Any], now: float) -> int:
        if self.stop_on_collision and self._obstacle_hit:
            return Action.STOP
        if self._passed:
            return Action.RELEASE
        return Action.CONTINUE
