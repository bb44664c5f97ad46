"""Release policies learned with stable-baselines3, loaded without running code from the file.

A trained policy is SB3's ``<name>.zip`` and our JSON card ``<name>.json`` beside it (written
by ``handover-gym train-policy``). :meth:`LearnedPolicy.load` reads the weights from the zip
with ``torch.load(weights_only=True)`` and everything else (algorithm, network, spaces, stop
gate, detector) from the card, and builds the SB3 policy object itself: nothing in either file
is ever unpickled, so a crafted file cannot run code (:mod:`handover_gym.policies.policy_file`
describes the card format and the checks). This module never searches for files; it opens the
path it is given, or a bundled policy. A card's spaces name the contract it acts on
(:data:`~handover_gym.policies.policy_file.CONTRACTS`): HandOver's binary release, a
grip-commanding HandOver version's, or Receive-v0's (:func:`load_receive_policy`,
``receive-learned``); each plays its own observations only.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from handover_gym.envs.receive_spaces import RECEIVE_OBS_SIZE
from handover_gym.envs.spaces import (
    HOLD_LEVEL,
    OBS,
    OBS_GRIP_COMMAND,
    OBS_SIZE,
    PHASES,
    Action,
    ArmCommand,
)
from handover_gym.policies.grip import (
    FLOOR_LAWS,
    GRADED_OPEN,
    GRADED_RELIGHT,
    GRADED_STALL_PERIODS,
    GRADED_STALL_RISE,
    LADDER,
    binary_as_grip,
    follow_load,
    graded_floor,
    level_for,
    wrist_load,
)
from handover_gym.policies.history import ObservationHistory
from handover_gym.policies.policy_file import PolicyCard, load_policy_file
from handover_gym.policies.scripted import partner_share

#: The policy shipped with the package (reproduced by ``handover-gym train-policy``, see its
#: card for the exact command).
BUNDLED_POLICY = Path(__file__).resolve().parent / "models" / "release_ppo.zip"
#: The bundled policy for a version whose action commands the grip (HandOver-v2): PPO on
#: ``[arm, grip level]`` (``make_policy("learned-grip")``; its card holds the command).
BUNDLED_GRIP_POLICY = Path(__file__).resolve().parent / "models" / "grip_ppo.zip"
#: The bundled Receive-v0 policy: PPO on ``[arm, grip level]``, warm-started from
#: ``receive-scripted`` (``receive-learned``; its card holds the command).
BUNDLED_RECEIVE_POLICY = Path(__file__).resolve().parent / "models" / "receive_ppo.zip"
#: Observation lengths of HandOver's layouts, the only ones the action gates read.
_GATED_SIZES = (OBS_SIZE, OBS_SIZE + 2)
#: SB3's DQN ``exploration_final_eps`` default: a DQN acting non-greedily explores this often.
_DQN_DEFAULT_EPS = 0.05


def _check_gated_layout(observation: np.ndarray, gate: str) -> None:
    """The gates read HandOver's observation (29 entries, 31 on a grip-commanding version):
    any other length, Receive-v0's 27 among them, is a ``ValueError``, not a wrong gate."""
    size = np.asarray(observation).shape[-1:]
    if size not in ((n,) for n in _GATED_SIZES):
        raise ValueError(
            f"the {gate} reads HandOver's observation layout ({' or '.join(map(str, _GATED_SIZES))}"
            f" entries), got observations of shape {np.asarray(observation).shape}; Receive-v0 "
            f"({RECEIVE_OBS_SIZE} entries) has no gate: give it none"
        )


def _commands_grip(action: np.ndarray, observation: np.ndarray) -> bool:
    """Whether ``action`` is ``[arm, grip level]`` (one ``(2,)`` or a batch ``(n, 2)``): the
    observation says so, a grip-commanding version's being longer than :data:`OBS_SIZE`."""
    grip = np.asarray(observation).shape[-1] > OBS_SIZE
    if grip and np.asarray(action).shape[-1:] != (2,):
        raise ValueError(
            f"a grip-commanding version's action is [arm, grip level], shape (2,) or (n, 2); "
            f"got shape {np.asarray(action).shape}"
        )
    return grip


def gate_stop(action: np.ndarray, observation: np.ndarray, gate: float | None) -> np.ndarray:
    """Turn *stop* and *retract* into *continue* while ``force_peak`` is <= ``gate`` (N).

    The one definition of the stop gate: training applies it to every action it sends to the
    env (``handover_gym.evaluation.training.ActionGates``) and :class:`LearnedPolicy` to every
    action it returns, so it is part of the policy: without it PPO learns to freeze (or
    retract) the arm at the start, which keeps the object and avoids every obstacle. ``None``
    disables the gate. Works on one observation ``(29,)`` or a batch ``(n, 29)``; on a
    grip-commanding version's (``(31,)``, ``(n, 31)``) it gates the arm part of
    ``[arm, grip level]`` (:class:`~handover_gym.envs.spaces.ArmCommand`).

    >>> obs = np.zeros((2, 29), dtype=np.float32); obs[1, OBS.force_peak] = 5.0
    >>> gate_stop(np.array([Action.STOP, Action.STOP]), obs, 3.0).tolist()
    [0, 2]
    >>> gate_stop(np.array([[ArmCommand.RETRACT, 9]]), np.zeros((1, 31)), 3.0).tolist()
    [[0, 9]]
    """
    if gate is None:
        return action
    _check_gated_layout(observation, "stop gate")
    force = np.asarray(observation)[..., OBS.force_peak][..., 0]
    action = np.asarray(action).copy()
    if _commands_grip(action, observation):
        arm = action[..., 0]
        away = (arm == ArmCommand.STOP) | (arm == ArmCommand.RETRACT)
        action[..., 0] = np.where(away & (force <= gate), ArmCommand.CONTINUE, arm)
        return action
    moving_away = (action == Action.STOP) | (action == Action.RETRACT)
    action[moving_away & (force <= gate)] = Action.CONTINUE
    return action


def gate_release(action: np.ndarray, observation: np.ndarray, share: float | None) -> np.ndarray:
    """Turn *release* into *continue* while the partner carries less than ``share`` of the
    object's weight, as the wrist measures it (:func:`~handover_gym.policies.scripted.
    partner_share`; NaN, no object, never passes).

    The one definition of the release gate, like :func:`gate_stop`: training applies it to
    every action it sends to the env and :class:`LearnedPolicy` to every action it returns.
    A weak grip's friction in HandOver-v1 never holds more than the top of
    :data:`~handover_gym.envs.scenario.WEAK_GRIP_SHARE` of the weight, and its load transfer
    follows a firm one's until the grip gives out, so a release below that share can drop
    the object whatever the policy has seen; a gate past it (the detector-trigger's is
    :data:`~handover_gym.policies.scripted.LOAD_SHARE_GATE`) rules that out. ``None``
    disables it (the bundled policy has none). Works on one observation ``(29,)`` or a
    batch ``(n, 29)``. On a grip-commanding version (``(31,)``, ``(n, 31)``) the release is
    grip level 0: before the robot has let go, it becomes the hold level
    (:data:`~handover_gym.envs.spaces.HOLD_LEVEL`); other levels, however low, pass.

    >>> from handover_gym.envs.spaces import GRAVITY, GRIPPER_MASS
    >>> obs = np.zeros((2, 29), dtype=np.float32)
    >>> obs[:, OBS.payload_weight] = GRIPPER_MASS * GRAVITY + 8.0
    >>> obs[:, OBS.held_load] = [[GRIPPER_MASS * GRAVITY + 6.0], [GRIPPER_MASS * GRAVITY]]
    >>> gate_release(np.array([Action.RELEASE, Action.RELEASE]), obs, 0.75).tolist()
    [0, 1]
    >>> grip_obs = np.zeros((2, 31), dtype=np.float32); grip_obs[:, :29] = obs
    >>> gate_release(np.array([[0, 0], [0, 0]]), grip_obs, 0.75).tolist()
    [[0, 9], [0, 0]]
    """
    if share is None:
        return action
    _check_gated_layout(observation, "release gate")
    passed = np.asarray(partner_share(observation)) >= share
    return _hold_release(action, observation, passed)


def _hold_release(action: np.ndarray, observation: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """``action`` with every release not ``allowed`` held: a binary *release* becomes
    *continue*; a grip-commanding version's level 0, before the robot has let go, becomes the
    hold level (other levels, however low, pass)."""
    action = np.asarray(action).copy()
    if _commands_grip(action, observation):
        released = np.asarray(observation)[..., OBS.released.start] > 0.5
        level = action[..., 1]
        action[..., 1] = np.where((level == 0) & ~allowed & ~released, HOLD_LEVEL, level)
        return action
    action[(action == Action.RELEASE) & ~allowed] = Action.CONTINUE
    return action


def gate_steady(
    action: np.ndarray,
    observation: np.ndarray,
    previous: np.ndarray | None,
    max_rise: float | None,
) -> np.ndarray:
    """Hold a release while the partner's share (:func:`~handover_gym.policies.scripted.
    partner_share`) rose more than ``max_rise`` since the ``previous`` observation: one
    reading that jumps is a swing of the object on the pads or a grip slipping, not a hand
    taking the load (graded-release's ``max_rise``; the KTH transfer rises about 0.04 a
    period). A binary *release* becomes *continue*; a grip-commanding version's level 0,
    before the robot has let go, becomes the hold level. ``max_rise`` None disables it; with
    no ``previous`` (an episode's first observation) a release is held. One observation
    ``(29,)``/``(31,)`` or a batch with its previous batch.

    >>> from handover_gym.envs.spaces import GRAVITY, GRIPPER_MASS
    >>> obs = np.zeros((2, 31), dtype=np.float32)
    >>> obs[:, OBS.payload_weight] = GRIPPER_MASS * GRAVITY + 8.0
    >>> before = obs.copy()
    >>> before[:, OBS.held_load] = GRIPPER_MASS * GRAVITY + np.array([[6.0], [1.0]])
    >>> obs[:, OBS.held_load] = GRIPPER_MASS * GRAVITY  # the partner carries it all now
    >>> gate_steady(np.array([[0, 0], [0, 0]]), obs, before, 0.15).tolist()
    [[0, 9], [0, 0]]
    """
    if max_rise is None:
        return action
    if previous is None:
        steady = np.zeros(np.asarray(observation).shape[:-1], dtype=bool)
    else:
        rise = np.asarray(partner_share(observation)) - np.asarray(partner_share(previous))
        steady = rise <= max_rise  # NaN never is
    return _hold_release(action, observation, steady)


def gate_latch(
    action: np.ndarray, observation: np.ndarray, latched: bool
) -> tuple[np.ndarray, bool]:
    """Keep a grip-commanding version's let-go: once an observation says the robot has let
    go (``released``: its grip commanded to level 0 took effect), every later grip level is
    0, as every scripted policy's open is final. Returns the action and whether the episode
    is now latched (pass it back with the next observation; False at an episode's start).

    A network that learned the regrip may close again on an object the partner already
    carries: the wrist's share reads nothing once the robot has let go, and the hand-over
    then chatters between open and closed until the time limit (``failure to let go``).
    A let-go while the arm is stopped (phase ``stop``: a collision stop, latched by the env)
    does not latch: pressed on an obstacle, the object reads as carried, and closing again
    is what keeps it. Binary actions pass unchanged (the env's release is final). One
    observation ``(31,)``.

    >>> obs = np.zeros(31, dtype=np.float32); obs[OBS.released] = 1.0
    >>> action, latched = gate_latch(np.array([0, 9]), obs, False)
    >>> action.tolist(), latched
    ([0, 0], True)
    >>> gate_latch(np.array([0, 9]), np.zeros(31, dtype=np.float32), True)[0].tolist()
    [0, 0]
    """
    action = np.asarray(action).copy()
    if not _commands_grip(action, observation):
        return action, latched
    obs = np.asarray(observation)
    stopped = obs[OBS.phase][PHASES.index("stop")] > 0.5
    latched = latched or bool(obs[OBS.released.start] > 0.5 and not stopped)
    if latched:
        action[1] = 0
    return action, latched


class StallGate:
    """graded-release's stall rule around a network (card ``release_stall``): once the robot
    has been at the let-go grip (level 1 commanded) for ``periods`` periods and the
    partner's share has risen less than ``rise`` over them, short of ``open_share``, every
    grip level below the load-following grip (:func:`~handover_gym.policies.grip.
    follow_load`) is raised to it until the share reaches ``relight`` (graded-release's
    defaults: :data:`~handover_gym.policies.grip.GRADED_STALL_PERIODS` and the rest). A
    weak grip stalls at its hold (25-70 % of the weight), where the let-go grip is near its
    limit and the object creeps out of the pads; a firm grasp's share keeps rising. One
    observation at a time (``(31,)``); binary actions pass.

    >>> from handover_gym.envs.spaces import GRAVITY, GRIPPER_MASS, OBS_GRIP_COMMAND
    >>> gate = StallGate()
    >>> obs = np.zeros(31, dtype=np.float32)
    >>> obs[OBS.payload_weight] = GRIPPER_MASS * GRAVITY + 7.4
    >>> obs[OBS.held_load] = GRIPPER_MASS * GRAVITY + 3.3  # the partner carries 55 %
    >>> obs[OBS_GRIP_COMMAND] = 1.9  # at the let-go grip
    >>> [int(gate(np.array([0, 1]), obs)[1]) for _ in range(7)]
    [1, 1, 1, 1, 1, 3, 3]
    """

    periods: ClassVar[int] = GRADED_STALL_PERIODS
    rise: ClassVar[float] = GRADED_STALL_RISE
    relight: ClassVar[float] = GRADED_RELIGHT
    open_share: ClassVar[float] = GRADED_OPEN

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """A new episode: no share history, no stall."""
        self._shares: list[float] = []
        self._stalled = False

    def __call__(self, action: np.ndarray, observation: np.ndarray) -> np.ndarray:
        action = np.asarray(action).copy()
        if not _commands_grip(action, observation):
            return action
        obs = np.asarray(observation)
        if obs[OBS.released.start] > 0.5:
            return action
        share = float(partner_share(obs))
        if abs(float(obs[OBS_GRIP_COMMAND]) - float(LADDER[1])) < 1e-3:
            self._shares.append(share)
        else:
            self._shares.clear()
        if len(self._shares) > self.periods:
            before = self._shares[-1 - self.periods]
            self._stalled |= share < self.open_share and share - before < self.rise
        if self._stalled and not share >= self.relight:  # NaN holds
            held = float(wrist_load(np.asarray(obs, dtype=np.float64))[1])
            action[1] = max(int(action[1]), follow_load(held))
        return action


#: The pads' friction coefficient the grip floor assumes (HandOver-v2's scene: 1.0, as
#: :class:`~handover_gym.policies.grip.GradedReleasePolicy` assumes).
FLOOR_FRICTION = 1.0


def gate_grip_floor(
    action: np.ndarray, observation: np.ndarray, share: float | None, law: str = "holds"
) -> np.ndarray:
    """On a grip-commanding version, raise a grip level below the floor of ``law`` for what
    the robot still carries (the wrist's held-load reading less the gripper's weight), while
    the partner carries less than ``share`` of the weight and the robot has not let go.

    The floor (:data:`FLOOR_LAWS`):

    - ``"holds"``: the weakest level that holds the load (``2 FLOOR_FRICTION F`` per two
      pads), so a grip lowered while the robot still carries the object cannot let it slide
      out under a steady load. It has no margin: when the partner's grasp gives way, the
      load jumps faster than the grip rises (its lag, ``docs/calibration.md``).
    - ``"graded"``: graded-release's law (:func:`~handover_gym.policies.grip.graded_floor`):
      ``0.75 held + 1 N``, and the let-go grip (level 1, 1.9 N) only while the load is at
      most 80 % of what it holds. The margin is the one graded-release keeps the objects
      of partners whose grasp gives way with.

    The graded counterpart of :func:`gate_release`: that gate keeps level 0 until the share,
    this one any level below the floor. It does not guard a release the share gate has
    passed (a weak grip's share reading can jump past it for a period,
    ``docs/reports/benchmark-v2``). Level 0 before the share is :func:`gate_release`'s (the
    hold level). ``None`` disables it; binary actions pass unchanged. Works on one
    observation ``(31,)`` or a batch ``(n, 31)``.

    >>> from handover_gym.envs.spaces import GRAVITY, GRIPPER_MASS
    >>> obs = np.zeros((2, 31), dtype=np.float32)
    >>> obs[:, OBS.payload_weight] = GRIPPER_MASS * GRAVITY + 8.0
    >>> obs[:, OBS.held_load] = [[GRIPPER_MASS * GRAVITY + 7.0], [GRIPPER_MASS * GRAVITY + 1.0]]
    >>> gate_grip_floor(np.array([[0, 1], [0, 1]]), obs, 0.75).tolist()
    [[0, 3], [0, 1]]
    >>> gate_grip_floor(np.array([[0, 1], [0, 1]]), obs, 0.75, "graded").tolist()
    [[0, 5], [0, 1]]
    """
    if law not in FLOOR_LAWS:
        raise ValueError(f"grip floor law must be one of {FLOOR_LAWS}, got {law!r}")
    if share is None:
        return action
    action = np.asarray(action).copy()
    if not _commands_grip(action, observation) or np.asarray(observation).shape[-1] <= OBS_SIZE:
        return action
    obs = np.asarray(observation)
    held = wrist_load(obs)[1]
    if law == "graded":
        floor = np.vectorize(graded_floor, otypes=[np.int64])(held)
    else:
        need = held / (2.0 * FLOOR_FRICTION)  # N per pad
        floor = np.minimum(np.vectorize(level_for, otypes=[np.int64])(need), HOLD_LEVEL)
    passed = np.asarray(partner_share(obs)) >= share
    released = obs[..., OBS.released.start] > 0.5
    level = action[..., 1]
    weak = (level > 0) & (level < floor) & ~passed & ~released
    action[..., 1] = np.where(weak, floor, level)
    return action


class LearnedPolicy:
    """An SB3 policy network behind the same interface as the scripted policies.

    Build with :meth:`load`. ``predict`` forwards to the network (greedy by default) and
    applies the card's ``stop_gate`` (:func:`gate_stop`) and ``release_gate``
    (:func:`gate_release`) to what it returns; the gates read the newest observation. A card
    with ``history`` k > 1 feeds the network the last k observations
    (:class:`~handover_gym.policies.history.ObservationHistory`): such a policy acts on one
    observation at a time and ``reset`` (or ``episode_start``) starts a new window; with
    k = 1 ``reset`` is a no-op (the network is feed-forward).

    Parameters
    ----------
    policy : stable_baselines3.common.policies.BasePolicy
        The network (an ``ActorCriticPolicy`` for PPO, a ``DQNPolicy`` for DQN).
    card : PolicyCard
        Its validated card.
    path : Path
        Where it was loaded from.
    deterministic : bool
        Always act greedily.
    sha256, card_sha256 : str
        SHA-256 of the zip and of the card as read (results files record which model ran).
    """

    name: ClassVar[str] = "learned"
    needs_detector: ClassVar[bool] = True

    def __init__(
        self,
        policy: Any,
        card: PolicyCard,
        path: Path,
        deterministic: bool = True,
        sha256: str = "",
        card_sha256: str = "",
    ) -> None:
        self.policy = policy
        self.card = card
        self.path = path
        if not isinstance(deterministic, bool | np.bool_):
            raise ValueError(f"deterministic must be true or false, got {deterministic!r}")
        self.deterministic = bool(deterministic)
        self.sha256 = sha256[:16]
        self.card_sha256 = card_sha256[:16]
        hyper = card.fields.get("hyperparameters")
        eps = (
            hyper.get("exploration_final_eps", _DQN_DEFAULT_EPS)
            if isinstance(hyper, dict)
            else _DQN_DEFAULT_EPS
        )
        if card.algo != "dqn":
            eps = 0.0
        if type(eps) not in (int, float) or not 0.0 <= eps <= 1.0:
            raise ValueError(
                f"policy card of {str(path)!r}: exploration_final_eps must be in [0, 1]"
            )
        self._epsilon = float(eps)
        self._rng = np.random.default_rng()  # exploration only (unseeded, as SB3's)
        self._previous: np.ndarray | None = None  # for the card's release_max_rise
        self._latched = False  # for the card's release_latch: the robot has let go
        self._stall = StallGate() if card.release_stall else None
        self._history: ObservationHistory | None = None
        if card.history > 1:
            frame = int(self.policy.observation_space.shape[0]) // card.history
            self._history = ObservationHistory(card.history, frame)

    @classmethod
    def load(cls, path: str | Path | None = None, *, deterministic: bool = True) -> LearnedPolicy:
        """Load a policy zip and its card from ``path`` (default: the bundled policy).

        Parameters
        ----------
        path : path, optional
            The ``.zip`` written by ``handover-gym train-policy`` (its ``.json`` card beside).
        deterministic : bool
            Act greedily.

        Raises
        ------
        ValueError
            Missing, oversized, corrupt or foreign file or card, weights that do not fit the
            card's network, or spaces that are not the env's; the message names the file.
        """
        zip_path = Path(path) if path is not None else BUNDLED_POLICY
        try:
            loaded = load_policy_file(zip_path)
        except ValueError as err:
            if path is None:
                raise ValueError(
                    f"{err} (the bundled policy is broken: reinstall the package, or rebuild "
                    "it with 'handover-gym train-policy')"
                ) from None
            raise
        return cls(
            loaded.policy,
            loaded.card,
            zip_path,
            deterministic,
            sha256=loaded.zip_sha256,
            card_sha256=loaded.card_sha256,
        )

    @property
    def commands_grip(self) -> bool:
        """Its actions are ``[arm, grip level]`` (its card's action space): it plays versions
        whose action commands the grip, and only those."""
        return self.card.commands_grip

    def reset(self) -> None:
        """Start a new observation window and forget the previous observation (nothing to
        forget with one frame and no ``release_max_rise``)."""
        self._previous = None
        self._latched = False
        if self._stall is not None:
            self._stall.reset()
        if self._history is not None:
            self._history.reset()

    def env_kwargs(self) -> dict[str, Any]:
        """The detector the policy was trained with (from its card)."""
        return {"detector": self.card.detector}

    def params(self) -> dict[str, Any]:
        """Where it came from and how it was trained, for result headers."""
        params = {
            "path": str(self.path),
            "sha256": self.sha256,
            "card_sha256": self.card_sha256,
            "algo": self.card.algo,
            "total_timesteps": self.card.fields.get("total_timesteps"),
            "seed": self.card.fields.get("seed"),
            "stop_gate": self.card.stop_gate,
            "release_gate": self.card.release_gate,
            "deterministic": self.deterministic,
        }
        if self.card.grip_floor:  # without it: the header every policy without one has
            params["grip_floor"] = True if self.card.grip_floor == "holds" else self.card.grip_floor
        if self.card.release_max_rise is not None:
            params["release_max_rise"] = self.card.release_max_rise
        if self.card.release_latch:
            params["release_latch"] = True
        if self.card.release_stall:
            params["release_stall"] = True
        if self.card.history > 1:  # one frame: the header every policy of one frame has
            params["history"] = self.card.history
        return params

    def predict(
        self,
        observation: np.ndarray,
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """SB3's ``predict``; greedy when the policy or the caller asks for it.

        A DQN acting non-greedily explores with its final epsilon, as SB3's ``DQN.predict``.
        """
        greedy = self.deterministic or deterministic
        full = np.asarray(observation)
        receive = self.card.contract == "receive"
        if receive != (full.shape[-1:] == (RECEIVE_OBS_SIZE,)):
            raise ValueError(
                f"policy {str(self.path)!r} acts on {'Receive-v0' if receive else 'HandOver'}'s "
                f"observations ({RECEIVE_OBS_SIZE if receive else OBS_SIZE} entries"
                f"{'' if receive else f', {OBS_SIZE + 2} on a grip-commanding version'}), "
                f"not on observations of shape {full.shape}"
            )
        grip_version = full.shape[-1] > OBS_SIZE
        if self.card.commands_grip and not (grip_version or receive):
            raise ValueError(
                f"policy {str(self.path)!r} commands the grip ([arm, grip level]): it plays a "
                f"version whose action does (HandOver-v2), not observations of shape {full.shape}"
            )
        if grip_version and not self.card.commands_grip:
            observation = full[..., :OBS_SIZE]  # the network reads what every version shares
        if episode_start is not None and bool(np.any(episode_start)):
            self.reset()  # a new window, no previous observation
        network_input = self._window(observation)
        if not greedy and self._epsilon > 0 and self._rng.random() < self._epsilon:
            obs = np.asarray(observation)
            n = None if obs.ndim == 1 else len(obs)
            space = self.policy.action_space
            action = np.array(space.sample() if n is None else [space.sample() for _ in range(n)])
            new_state = state
        else:
            action, new_state = self.policy.predict(
                network_input, state=state, episode_start=episode_start, deterministic=greedy
            )
        action = gate_stop(np.asarray(action), observation, self.card.stop_gate)
        action = gate_release(action, observation, self.card.release_gate)
        if self.card.grip_floor:
            law = self.card.grip_floor
            action = gate_grip_floor(action, observation, self.card.release_gate, law)
        action = self._steady(action, observation)
        if self._stall is not None:
            stall_obs = self._one_at_a_time(observation, "follows the share at its let-go grip")
            action = self._stall(action, stall_obs)
        if self.card.release_latch:
            why = "keeps its let-go for the episode"
            obs = self._one_at_a_time(observation, why)
            action, self._latched = gate_latch(action, obs, self._latched)
        if grip_version and not self.card.commands_grip:  # hold, then let go: [arm, level]
            released = full[..., OBS.released.start] > 0.5
            grip = binary_as_grip(np.atleast_1d(action), np.atleast_1d(released))
            return (grip[0] if full.ndim == 1 else grip), new_state
        return action, new_state

    def _steady(self, action: np.ndarray, observation: np.ndarray) -> np.ndarray:
        """:func:`gate_steady` with the card's ``release_max_rise`` against the previous
        observation of the episode."""
        rise = self.card.release_max_rise
        if rise is None:
            return action
        obs = self._one_at_a_time(observation, "compares each share with the previous one")
        gated = gate_steady(action, obs, self._previous, rise)
        self._previous = obs.copy()
        return gated

    def _window(self, observation: np.ndarray) -> np.ndarray:
        """What the network reads: ``observation`` itself, or with a card's ``history`` the
        window ending in it."""
        if self._history is None:
            return observation
        why = f"reads its last {self.card.history} observations"
        return self._history.push(self._one_at_a_time(observation, why))

    def _one_at_a_time(self, observation: np.ndarray, why: str) -> np.ndarray:
        """``observation`` as one observation: a policy that remembers the episode (``why``)
        refuses a batch with a ``ValueError``."""
        obs = np.asarray(observation)
        if obs.ndim != 1:
            raise ValueError(
                f"policy {str(self.path)!r} {why}: it acts on one observation at a time "
                f"(shape ({obs.shape[-1]},)), got a batch of shape {obs.shape}"
            )
        return obs

    def __repr__(self) -> str:
        return f"LearnedPolicy({str(self.path)!r}, algo={self.card.algo!r})"


def load_receive_policy(
    path: str | Path | None = None, *, deterministic: bool = True
) -> LearnedPolicy:
    """A learned Receive-v0 policy (``receive-learned``): :meth:`LearnedPolicy.load` of
    ``path`` (default :data:`BUNDLED_RECEIVE_POLICY`), refused with a ``ValueError`` unless
    its card's spaces are Receive-v0's.

    >>> load_receive_policy().card.contract
    'receive'
    """
    policy = LearnedPolicy.load(
        BUNDLED_RECEIVE_POLICY if path is None else path, deterministic=deterministic
    )
    if policy.card.contract != "receive":
        raise ValueError(
            f"policy {str(policy.path)!r} is a HandOver policy (contract "
            f"{policy.card.contract!r}), not a Receive-v0 one: train one with 'handover-gym "
            "train-policy --env-id handover_gym/Receive-v0'"
        )
    return policy
