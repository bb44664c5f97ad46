"""The rules that used to have several definitions now have one, and the places that use
them agree: success and the env's outcome reward, the obstacle-hit rule, the firm grasps
handed over."""

from __future__ import annotations

import gymnasium as gym
import pytest

import handover_gym.envs  # noqa: F401  (registers the ids)
from handover_gym.envs import spaces
from handover_gym.evaluation import metrics
from handover_gym.evaluation.runner import episode_setup, play_steps
from handover_gym.policies import make_policy


@pytest.mark.parametrize(
    ("policy", "behaviour", "obstacle"),
    [
        ("oracle", "firm_grasp", "none"),
        ("never-release", "firm_grasp", "none"),  # timeout: a failure, rewarded -1
        ("fixed-delay", "weak_grasp", "none"),  # released onto a weak grip: dropped
        ("never-release", "bump", "none"),  # kept: a success
        ("oracle", "firm_grasp", "box"),
    ],
)
def test_the_outcome_reward_agrees_with_the_benchmarks_success(
    policy: str, behaviour: str, obstacle: str
) -> None:
    kwargs = {"behaviours": [behaviour], "obstacles": [obstacle], "obstacle_probability": 1.0}
    if obstacle == "none":
        kwargs.pop("obstacle_probability")
    build, options = episode_setup("handover_gym/HandOver-v1", kwargs, 7)
    env = gym.make("handover_gym/HandOver-v1", **build)
    steps = list(play_steps(env, make_policy(policy), 7, options))
    last = steps[-1].info
    truth = last["truth"]
    outcome = last["outcome"] or env.unwrapped.outcome_at_time_limit()
    collided = bool(spaces.obstacle_hits(truth["collision_times"], truth["collision_objects"]))
    result = metrics.EpisodeResult(
        episode_index=0,
        seed=7,
        scenario={},
        outcome=outcome,
        behaviour=behaviour,
        collision_times=tuple(truth["collision_times"]),
        collision_objects=tuple(truth["collision_objects"]),
    )
    assert result.success == spaces.is_success(outcome, behaviour, collided)
    if last["outcome"]:  # terminated: the outcome reward was paid with the success's sign
        assert (last["reward_outcome"] > 0) == result.success, (outcome, collided)
    env.close()


def test_obstacle_hits_is_the_rule_of_the_record_and_the_policies() -> None:
    r = metrics.EpisodeResult(
        episode_index=0,
        seed=0,
        scenario={},
        outcome="kept",
        behaviour="bump",
        collision_times=(0.4, 0.9),
        collision_objects=(spaces.PARTNER, "table"),
    )
    assert r.obstacle_collision_times == (0.9,) and r.collided
    assert spaces.obstacle_hits(r.collision_times, r.collision_objects) == [0.9]
    assert [spaces.is_obstacle(o) for o in r.collision_objects] == [False, True]


def test_firm_grasps_handed_over_counts_the_episodes_without_an_obstacle_hit() -> None:
    def ep(i: int, outcome: str, obstacle: str, hit: bool) -> metrics.EpisodeResult:
        return metrics.EpisodeResult(
            episode_index=i,
            seed=i,
            scenario={"obstacle": obstacle},
            outcome=outcome,
            behaviour="firm_grasp",
            collision_times=(1.0,) if hit else (),
            collision_objects=(obstacle,) if hit else (),
        )

    # an obstacle in the path that was never hit counts; one that was hit does not
    runs = [ep(0, "handed_over", "none", False), ep(1, "timeout", "box", False)]
    runs.append(ep(2, "collision_handled", "box", True))
    assert [r.episode_index for r in metrics.clear_firm_grasps(runs)] == [0, 1]
    assert metrics.clear_firm_handed_over(runs).rate == 0.5
