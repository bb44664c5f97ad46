"""MuJoCo scenes and Gymnasium environments of handover-gym.

Importing this package registers the environments::

    import gymnasium as gym
    import handover_gym.envs  # noqa: F401  (registers the ids)

    env = gym.make("handover_gym/HandOver-v1")
"""

from __future__ import annotations

import warnings

from gymnasium.envs.registration import register, registry

from handover_gym.envs.receive_spaces import RECEIVE_MAX_EPISODE_STEPS
from handover_gym.envs.spaces import MAX_EPISODE_STEPS

#: The hand-over env ids: they share the contract of :mod:`handover_gym.envs.spaces`, and
#: ``reset(seed)`` plays ``scenario.draw_scenario(seed, distribution)``.
HANDOVER_ENVS: tuple[str, ...] = (
    "handover_gym/HandOver-v0",
    "handover_gym/HandOver-v1",
    "handover_gym/HandOver-v2",
)
#: The env every suite and command plays unless told otherwise (``docs/design.md``, Versions).
DEFAULT_ENV_ID = "handover_gym/HandOver-v1"
#: The human-to-robot env (the robot takes the object from a giver, ``envs/receive.py``).
RECEIVE_ENV_ID = "handover_gym/Receive-v0"
#: Every environment id this package registers, for tests that parametrise over them.
ALL_ENVS: tuple[str, ...] = (*HANDOVER_ENVS, RECEIVE_ENV_ID, "handover_gym/Squeeze-v0")

#: Each hand-over id is the one env class with a version's configuration, by name.
_HANDOVER_VERSIONS = {
    "handover_gym/HandOver-v0": "v0",
    "handover_gym/HandOver-v1": "v1",
    "handover_gym/HandOver-v2": "v2",
}
_ENTRY_POINTS = {
    "handover_gym/Squeeze-v0": ("handover_gym.envs.squeeze.squeeze_v0:SqueezeEnv", 200),
    RECEIVE_ENV_ID: ("handover_gym.envs.receive:ReceiveEnv", RECEIVE_MAX_EPISODE_STEPS),
}

# Gymnasium warns on every make of an id whose later version exists. HandOver-v0 and v1 stay
# registered on purpose (v1 is the default of every suite and command; v2 changes the action,
# it does not supersede v1), so the notice for these two ids is silenced, nothing else.
warnings.filterwarnings(
    "ignore", message=r".*handover_gym/HandOver-v[01] is out of date", category=DeprecationWarning
)

for _env_id, _version in _HANDOVER_VERSIONS.items():
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point="handover_gym.envs.handover:HandOverEnv",
            max_episode_steps=MAX_EPISODE_STEPS,
            kwargs={"version": _version},
        )
for _env_id, (_entry_point, _max_steps) in _ENTRY_POINTS.items():
    if _env_id not in registry:
        register(id=_env_id, entry_point=_entry_point, max_episode_steps=_max_steps)
