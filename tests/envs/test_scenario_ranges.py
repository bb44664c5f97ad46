"""A scenario's fields stay in their physical ranges: values MuJoCo cannot simulate (a meeting
offset or bump depth of 1e300 m made the simulation unstable while the episode was scored) are
refused when the scenario is built, naming the field."""

from __future__ import annotations

import dataclasses

import pytest

from handover_gym.envs import scenario as sc
from handover_gym.envs.scenario import Scenario, ScenarioDistribution, draw_scenario


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("meeting_offset", (1e300, 0.0, 0.0), r"meeting_offset\[0\] must be <= 1"),
        ("meeting_offset", (0.0, -2.0, 0.0), r"meeting_offset\[1\] must be >= -1"),
        ("miss_offset", (0.0, 0.0, 1e300), r"miss_offset\[2\] must be <= 1"),
        ("bump_depth", 1e300, "bump_depth must be <= 0.2"),
        ("reach_duration", 1e300, "reach_duration must be <= 60"),
        ("reach_start", 61.0, "reach_start must be <= 60"),
        ("patience", 1e300, "patience must be <= 60"),
        ("pull_delay", 1e9, "pull_delay must be <= 60"),
        ("close_duration", 100.0, "close_duration must be <= 60"),
        ("grasp_force", 1e300, "grasp_force must be <= 500"),
        ("pull_force", 1e300, "pull_force must be <= 1000"),
        ("take_fraction", 1e300, "take_fraction must be <= 10"),
    ],
)
def test_out_of_range_fields_are_refused(field: str, value: object, message: str) -> None:
    base = Scenario(behaviour="bump", grasp_force=5.0)
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(base, **{field: value})
    doc = {**base.to_dict(), field: list(value) if isinstance(value, tuple) else value}
    with pytest.raises(ValueError, match=message):
        Scenario.from_dict(doc)


@pytest.mark.parametrize("calibrated", [False, True])
def test_every_drawn_scenario_is_inside_the_ranges(calibrated: bool) -> None:
    dist = ScenarioDistribution.create(calibrated_partner=calibrated, noise_scale=10.0)
    for seed in range(300):
        s = draw_scenario(seed, dist)  # building it checks the ranges
        assert max(abs(v) for v in s.meeting_offset) < sc.MAX_OFFSET / 2
        assert s.patience < sc.MAX_SCENARIO_TIME / 4 and s.bump_depth < sc.MAX_BUMP_DEPTH / 4


@pytest.mark.parametrize("calibrated", [False, True])
def test_a_weak_grip_holds_its_named_share_of_the_weight(calibrated: bool) -> None:
    """The draw of a weak grasp's grip is :data:`~handover_gym.envs.scenario.WEAK_GRIP_SHARE`
    of the weight, the one place the docstrings cite (a firm one's: ``FIRM_GRIP_SHARE``)."""
    low, high = sc.WEAK_GRIP_SHARE
    assert (low, high) == (0.25, 0.70) and high < 1.0
    for behaviour, (lo, hi) in (
        ("weak_grasp", sc.WEAK_GRIP_SHARE),
        ("firm_grasp", sc.FIRM_GRIP_SHARE),
    ):
        dist = ScenarioDistribution(behaviours=(behaviour,), calibrated_partner=calibrated)
        for seed in range(40):
            s = draw_scenario(seed, dist)
            share = s.grip_capacity / (sc.object_mass(s.rings) * sc.GRAVITY)
            # a calibrated partner's firm grip is its drawn profile's peak instead
            capped = behaviour == "firm_grasp" and (calibrated or s.grasp_force >= 45.0)
            assert lo - 1e-9 <= share <= hi + 1e-9 or capped, (behaviour, seed, share)
