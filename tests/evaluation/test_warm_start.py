"""The warm start: demonstrations as executed, behaviour cloning that fits them, clear errors."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import handover_gym.envs  # noqa: F401  (registers the ids)
from handover_gym.evaluation import warm_start
from handover_gym.evaluation.training import train
from handover_gym.policies import make_policy


def test_discounted_returns_count_back_from_the_end() -> None:
    out = warm_start.discounted_returns(np.array([1.0, 0.0, 2.0]), gamma=0.9)
    np.testing.assert_allclose(out, [1.0 + 0.81 * 2.0, 1.8, 2.0])


@pytest.mark.parametrize("episodes", [0, -1, 1.5, True, warm_start.MAX_DEMO_EPISODES + 1])
def test_bad_episode_counts_are_refused(episodes: object) -> None:
    with pytest.raises(ValueError, match="warm-start episodes"):
        warm_start.check_counts(episodes, 0)  # type: ignore[arg-type]


def test_seeds_outside_the_training_block_are_refused() -> None:
    with pytest.raises(ValueError, match="training block"):
        warm_start.check_counts(10, 9_000)


def test_an_unknown_teacher_fails_before_anything_is_built(tmp_path) -> None:
    with pytest.raises(ValueError, match="no-such-policy"):
        train(timesteps=64, warm_start="no-such-policy", out=tmp_path / "p.zip")
    assert not (tmp_path / "p.zip").exists()


def test_demonstrations_record_the_executed_gated_actions() -> None:
    env = gym.make("handover_gym/HandOver-v2", detector=None, behaviours=("firm_grasp",))
    teacher = make_policy("graded-release", detector=None)
    demos = warm_start.collect_demonstrations(env, teacher, 1, seed=0, gamma=0.99)
    assert demos.seeds == (warm_start.DEMO_SEED_OFFSET, warm_start.DEMO_SEED_OFFSET)
    assert demos.observations.shape == (len(demos.actions), 31)
    assert demos.actions.shape[1] == 2 and demos.returns.shape == (len(demos.actions),)
    assert sum(demos.outcomes.values()) == 1
    # the release gate turns a let-go (level 0) before the partner carries the share into the
    # hold level: a gate at share 1.5 is never passed, so no executed action lets go
    teacher.reset()
    gated = warm_start.collect_demonstrations(env, teacher, 1, seed=0, gamma=0.99, release_gate=1.5)
    assert 0 in demos.actions[:, 1] and 0 not in gated.actions[:, 1]


def test_pretrain_fits_the_teachers_actions() -> None:
    from stable_baselines3 import PPO

    rng = np.random.default_rng(0)
    obs = rng.normal(size=(2_000, 4)).astype(np.float32)
    actions = (obs[:, 0] > 0).astype(np.int64)  # a rule the actor can learn
    demos = warm_start.Demonstrations(
        observations=obs,
        actions=actions,
        returns=obs[:, 1].copy(),
        episodes=1,
        seeds=(0, 0),
        outcomes={},
        seconds=0.0,
    )
    model = PPO("MlpPolicy", "CartPole-v1", seed=0, device="cpu")
    before = warm_start.pretrain(model, demos, epochs=1, learning_rate=1e-9)
    after = warm_start.pretrain(model, demos, epochs=20)
    assert before["action_agreement"] < 0.8 < 0.97 < after["action_agreement"]
    assert after["final_value_loss"] < before["final_value_loss"]
    with pytest.raises(ValueError, match="epochs"):
        warm_start.pretrain(model, demos, epochs=0)


class _Holder:
    """A student that always holds at 35 N and tracks (``[0, 9]``)."""

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, None]:
        return np.array([0, 9]), None


def test_a_students_round_executes_its_actions_and_keeps_the_teachers_labels() -> None:
    env = gym.make("handover_gym/HandOver-v2", detector=None, behaviours=("firm_grasp",))
    teacher = make_policy("graded-release", detector=None)
    demos = warm_start.collect_demonstrations(
        env, teacher, 1, seed=0, gamma=0.99, student=_Holder(), first_episode=3
    )
    start = warm_start.DEMO_SEED_OFFSET + 3
    assert demos.seeds == (start, start)
    # the student never let go, so the object was never handed over; the teacher, fed the
    # same observations, would have lowered the grip
    assert "handed_over" not in demos.outcomes
    assert set(demos.actions[:, 1].tolist()) - {9}
    both = warm_start.merge(demos, demos)
    assert len(both.actions) == 2 * len(demos.actions) and both.episodes == 2


def test_rounds_without_a_teacher_are_refused(tmp_path) -> None:
    with pytest.raises(ValueError, match="need a warm-start teacher"):
        train(timesteps=64, warm_start_rounds=1, out=tmp_path / "p.zip")
    with pytest.raises(ValueError, match="rounds must be"):
        train(
            timesteps=64, warm_start="graded-release", warm_start_rounds=-1, out=tmp_path / "p.zip"
        )
