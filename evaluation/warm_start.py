"""Behaviour cloning of a scripted policy into an SB3 policy before PPO trains it
(``handover-gym train-policy --warm-start NAME``).

PPO from a random start on HandOver-v2 has to find, by chance, a sequence of grip levels that
lets go of the object without dropping it; 60,000 steps of it never let go (the first
``learned-grip``). A warm start is the usual remedy (DAPG, Rajeswaran et al. 2018; the
"BC then RL" baselines of the imitation literature): the actor is first fitted to a
teacher's actions, the critic to the teacher's discounted returns, and PPO then improves on
the teacher with the env's own reward. What is learned still comes from the observation only:
the teacher's internal state (its stage, its streak counters) is not shown to the student.

The demonstrations are episodes of the training env on seeds of the ``training`` block
(:mod:`handover_gym.evaluation.seeds`): seed ``seed +`` :data:`DEMO_SEED_OFFSET` ``+ i`` for
the ``i``-th episode over all rounds (never a suite's). Each label is the teacher's action
through the same action gates the training applies
(:func:`~handover_gym.policies.learned.gate_stop`,
:func:`~handover_gym.policies.learned.gate_release`). Cloning the teacher's own episodes alone
leaves the student where a small early difference takes it (it holds on at 35 N into states
the teacher never visits, and never lets go: 75 % failures to let go on standard-v2 after
300 episodes at 99 % agreement per step); so, as in DAgger (Ross, Gordon & Bagnell 2011), the
next ``rounds`` play the student's actions while the teacher, fed the same observations,
labels them, and the student is fitted again to everything gathered.

>>> discounted_returns(np.array([0.0, 0.0, 1.0]), gamma=0.5).tolist()
[0.25, 0.5, 1.0]
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from handover_gym.evaluation.seeds import seed_range
from handover_gym.policies.grip import floor_law
from handover_gym.policies.history import ObservationHistory
from handover_gym.policies.learned import (
    gate_grip_floor,
    gate_release,
    gate_steady,
    gate_stop,
)

__all__ = [
    "DEMO_SEED_OFFSET",
    "Demonstrations",
    "check_counts",
    "collect_demonstrations",
    "discounted_returns",
    "merge",
    "pretrain",
]

#: Demonstration episode ``i`` plays seed ``seed + DEMO_SEED_OFFSET + i`` (training block).
DEMO_SEED_OFFSET = 5_000
#: Most demonstration episodes (the training block holds the seeds).
MAX_DEMO_EPISODES = 4_000
#: Most behaviour-cloning epochs.
MAX_EPOCHS = 500


@dataclass(frozen=True)
class Demonstrations:
    """A teacher's episodes as arrays: one row per env step.

    ``observations`` (n, obs_dim) float32, ``actions`` (n,) or (n, k) int64 (as executed),
    ``returns`` (n,) float32 (the discounted return from each step), ``episodes`` and the
    first and last seed played, ``outcomes`` (outcome name -> count).
    """

    observations: np.ndarray
    actions: np.ndarray
    returns: np.ndarray
    episodes: int
    seeds: tuple[int, int]
    outcomes: dict[str, int]
    seconds: float


def discounted_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """The discounted return from every step of one episode (``G_t = r_t + gamma G_{t+1}``)."""
    out = np.empty(len(rewards), dtype=np.float64)
    acc = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        acc = float(rewards[t]) + gamma * acc
        out[t] = acc
    return out


def check_counts(episodes: int, seed: int) -> None:
    if isinstance(episodes, bool) or not isinstance(episodes, int):
        raise ValueError(f"warm-start episodes must be an int, got {episodes!r}")
    if not 1 <= episodes <= MAX_DEMO_EPISODES:
        raise ValueError(f"warm-start episodes must be in [1, {MAX_DEMO_EPISODES}], got {episodes}")
    block = seed_range("training").seeds
    first, last = seed + DEMO_SEED_OFFSET, seed + DEMO_SEED_OFFSET + episodes - 1
    if first not in block or last not in block:
        raise ValueError(
            f"the demonstrations' seeds {first}-{last} (seed + {DEMO_SEED_OFFSET} + i) leave "
            f"the training block {block.start}-{block.stop - 1}; lower --seed or the episodes"
        )


def collect_demonstrations(
    env: Any,
    teacher: Any,
    episodes: int,
    seed: int,
    gamma: float,
    stop_gate: float | None = None,
    release_gate: float | None = None,
    progress: bool = False,
    student: Any = None,
    first_episode: int = 0,
    history: int = 1,
    grip_floor: bool | str = False,
    max_rise: float | None = None,
) -> Demonstrations:
    """Play ``episodes`` episodes of ``env`` (a Gymnasium env, not wrapped in the gates) and
    label every step with ``teacher``'s action (a policy with ``predict`` and ``reset``).

    Without ``student`` the teacher's actions are executed; with one (anything with SB3's
    ``predict``) the student's are, and the teacher, fed the same observations, only labels.
    Episode ``k`` plays seed ``seed + DEMO_SEED_OFFSET + first_episode + k``. A teacher with
    an ``executed`` method (the binary scripted policies,
    :meth:`~handover_gym.policies.scripted.ScriptedPolicy.executed`) is told the executed
    action each step (the student's, or its own through the gates), so its latches (a release
    made, a stop held) follow the episode as played: otherwise it labels *release* once, at
    its own moment, and *continue* after it while the student still holds the object. With
    ``history`` k > 1 the student reads, and the demonstrations record, the window of the last
    k observations (:class:`~handover_gym.policies.history.ObservationHistory`); the teacher
    and the gates read the newest observation."""
    from tqdm import tqdm

    check_counts(episodes, seed)
    check_counts(first_episode + episodes, seed)
    start = time.perf_counter()
    observations: list[np.ndarray] = []
    actions: list[np.ndarray] = []
    returns: list[np.ndarray] = []
    outcomes: dict[str, int] = {}
    first = seed + DEMO_SEED_OFFSET + first_episode
    window = ObservationHistory(history, int(env.observation_space.shape[0]))
    gates = (stop_gate, release_gate, grip_floor, max_rise)
    for i in tqdm(range(episodes), desc="demonstrations", disable=not progress):
        seen, labels, rewards, info = _play(env, teacher, student, window, first + i, gates)
        observations += seen
        actions += labels
        returns.append(discounted_returns(np.asarray(rewards), gamma))
        outcome = str(info.get("outcome") or "truncated")
        outcomes[outcome] = outcomes.get(outcome, 0) + 1
    return Demonstrations(
        observations=np.stack(observations),
        actions=np.stack(actions),
        returns=np.concatenate(returns).astype(np.float32),
        episodes=episodes,
        seeds=(first, first + episodes - 1),
        outcomes=dict(sorted(outcomes.items())),
        seconds=time.perf_counter() - start,
    )


def _play(
    env: Any,
    teacher: Any,
    student: Any,
    window: ObservationHistory,
    seed: int,
    gates: tuple[float | None, float | None, bool | str, float | None],
) -> tuple[list[np.ndarray], list[np.ndarray], list[float], dict[str, Any]]:
    """One episode on ``seed``: per step the window the network reads, the teacher's gated
    label and the reward; and the last ``info``. The student's gated action is executed when
    there is one, else the label; a teacher with ``executed`` is told which."""
    teacher.reset()
    window.reset()
    obs, _ = env.reset(seed=seed)
    seen: list[np.ndarray] = []
    labels: list[np.ndarray] = []
    rewards: list[float] = []
    info: dict[str, Any] = {}
    previous = None
    done = False
    while not done:
        label = _gated(teacher.predict(obs, deterministic=True)[0], obs, previous, *gates)
        seen.append(window.push(obs))  # what the network reads
        action = label
        if student is not None:
            proposed = student.predict(seen[-1], deterministic=True)[0]
            action = _gated(proposed, obs, previous, *gates)
        previous = obs
        labels.append(np.asarray(label, dtype=np.int64))
        if hasattr(teacher, "executed"):
            teacher.executed(action)  # its latches follow what the env does (gated too)
        obs, reward, terminated, truncated, info = env.step(
            int(action) if np.ndim(action) == 0 else action
        )
        rewards.append(float(reward))
        done = bool(terminated or truncated)
    return seen, labels, rewards, info


def _gated(
    action: Any,
    obs: np.ndarray,
    previous: np.ndarray | None,
    stop_gate: float | None,
    share: float | None,
    grip_floor: bool | str = False,
    max_rise: float | None = None,
) -> Any:
    """``action`` through the training's action gates (``previous``: the episode's previous
    observation, for :func:`~handover_gym.policies.learned.gate_steady`)."""
    gated = gate_release(gate_stop(np.asarray(action), obs, stop_gate), obs, share)
    law = floor_law(grip_floor)
    gated = gate_grip_floor(gated, obs, share, law) if law else gated
    return gate_steady(gated, obs, previous, max_rise)


def merge(a: Demonstrations, b: Demonstrations) -> Demonstrations:
    """Two sets of demonstrations as one (the seeds span both)."""
    outcomes = dict(a.outcomes)
    for key, count in b.outcomes.items():
        outcomes[key] = outcomes.get(key, 0) + count
    return Demonstrations(
        observations=np.concatenate([a.observations, b.observations]),
        actions=np.concatenate([a.actions, b.actions]),
        returns=np.concatenate([a.returns, b.returns]),
        episodes=a.episodes + b.episodes,
        seeds=(min(a.seeds[0], b.seeds[0]), max(a.seeds[1], b.seeds[1])),
        outcomes=dict(sorted(outcomes.items())),
        seconds=a.seconds + b.seconds,
    )


def pretrain(
    model: Any,
    demos: Demonstrations,
    epochs: int = 30,
    batch_size: int = 256,
    learning_rate: float = 1e-3,
    value_weight: float = 0.5,
    seed: int = 0,
) -> dict[str, Any]:
    """Fit ``model.policy`` (an SB3 actor-critic) to ``demos``: the actor by maximum likelihood
    of the executed actions, the critic to the discounted returns (weight ``value_weight``).

    Returns the figures the policy card records: epochs, steps, the final mean negative
    log-likelihood and value loss, and the share of steps whose most likely action (every
    part of it) is the teacher's.
    """
    import torch
    import torch.nn.functional as F

    if isinstance(epochs, bool) or not isinstance(epochs, int) or not 1 <= epochs <= MAX_EPOCHS:
        raise ValueError(f"warm-start epochs must be an int in [1, {MAX_EPOCHS}], got {epochs!r}")
    policy = model.policy
    obs = torch.as_tensor(demos.observations)
    act = torch.as_tensor(demos.actions)
    ret = torch.as_tensor(demos.returns)
    n = len(obs)
    generator = torch.Generator().manual_seed(int(seed))
    optimizer = torch.optim.Adam(policy.parameters(), lr=float(learning_rate))
    policy.set_training_mode(True)
    start = time.perf_counter()
    nll = value_loss = float("nan")
    for _ in range(epochs):
        order = torch.randperm(n, generator=generator)
        nll_sum = value_sum = 0.0
        for begin in range(0, n, batch_size):
            idx = order[begin : begin + batch_size]
            values, log_prob, _ = policy.evaluate_actions(obs[idx], act[idx])
            v_loss = F.mse_loss(values.flatten(), ret[idx])
            loss = -log_prob.mean() + value_weight * v_loss
            optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(policy.parameters(), 0.5)
            optimizer.step()
            nll_sum += float(-log_prob.detach().sum())
            value_sum += float(v_loss.detach()) * len(idx)
        nll, value_loss = nll_sum / n, value_sum / n
    policy.set_training_mode(False)
    with torch.no_grad():
        mode = policy.get_distribution(obs).mode()
    agree = (mode.reshape(act.shape) == act).reshape(n, -1).all(dim=1)
    return {
        "epochs": epochs,
        "steps": n,
        "batch_size": batch_size,
        "learning_rate": learning_rate,
        "value_weight": value_weight,
        "final_nll": round(nll, 4),
        "final_value_loss": round(value_loss, 4),
        "action_agreement": round(float(agree.float().mean()), 4),
        "seconds": round(time.perf_counter() - start, 1),
    }
