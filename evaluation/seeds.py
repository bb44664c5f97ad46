"""The one registry of scenario-seed ranges: which seeds each suite, training set and selection
set draws its episodes from, and why.

An episode's scenario is drawn from its reset seed (``draw_scenario(seed, ...)``), so two sets
of episodes share a scenario exactly when they share a seed. Scores are only comparable, and a
held-out set only held out, when the ranges below do not overlap; ``tests/evaluation/
test_seeds.py`` checks that they are pairwise disjoint and that every bundled suite and both
policy-selection suites (``docs/reports/policy-selection/*.json``) keep to their range.

The code that draws seeds reads its range here: the bundled suites' first seeds
(``evaluation/suites``), the in-loop detector scoring (``detector_inloop.TRIGGER_SEEDS``), the
loop recordings (``detector_loop.TRAIN_SEEDS`` / ``TEST_SEEDS``), ``train-policy``'s default
``--seed``, the sensitivity study (``studies/detector_sensitivity.py``) and the Receive loop
recordings (``receive_loop.TRAIN_SEEDS`` / ``TEST_SEEDS``).

>>> SEED_RANGES["standard"].seeds
range(100000, 200000)
>>> seed_range("heldout").seeds.start
800000
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["SEED_RANGES", "SeedRange", "seed_range"]


class SeedRange(NamedTuple):
    """A named block of reset seeds and what draws from it."""

    name: str
    seeds: range
    purpose: str


def _block(name: str, start: int, stop: int, purpose: str) -> tuple[str, SeedRange]:
    return name, SeedRange(name, range(start, stop), purpose)


#: Every seed block by name, in increasing order of seeds.
SEED_RANGES: dict[str, SeedRange] = dict(
    [
        _block(
            "training",
            0,
            10_000,
            "policy training: train-policy seeds env i with --seed + i (default --seed 0); "
            "the HandOver-v0 detector-trigger threshold was chosen on seeds 7000-7149",
        ),
        _block(
            "standard",
            100_000,
            200_000,
            "the standard-vN suites, one per env version on the same seeds (every behaviour x "
            "pace x mass x orientation, a quarter with an obstacle)",
        ),
        _block("collisions", 200_000, 300_000, "the collisions-vN suites"),
        _block("weak-grasps", 300_000, 400_000, "the weak-grasps-vN suites"),
        _block("quick", 400_000, 500_000, "the quick suite (the README's)"),
        _block(
            "selection",
            500_000,
            510_000,
            "held-out selection: the detector candidates' in-loop scoring "
            "(detector_inloop.TRIGGER_SEEDS), the policy-selection-v1 (500000-500099) and "
            "trigger-selection-v1 (500100-500279) suites the policies' arguments were chosen on, "
            "and grip-selection-v2 (505000-505215, docs/reports/policy-selection/grip)",
        ),
        _block("heldout", 800_000, 900_000, "the heldout-v1 suite (held-out conditions)"),
        _block(
            "receive-standard",
            30_000_000,
            30_100_000,
            "the standard-receive-v0 suite (Receive-v0: the robot takes the object)",
        ),
        _block("receive-heldout", 30_100_000, 30_200_000, "the heldout-receive-v0 suite"),
        _block(
            "receive-training",
            30_200_000,
            30_300_000,
            "Receive-v0's training episodes: the scripted policy's collision rule, soft close, "
            "plateau and give-back were chosen on seeds 30200000-30279999 (and on "
            "standard-receive-v0); validate-physics's giver rows play 30290000 onwards "
            "(evaluation/physics_giver.py, SEED_OFFSET)",
        ),
        _block(
            "sensitivity",
            900_000,
            1_000_000,
            "the sensitivity study (studies/detector_sensitivity.py: 10000 seeds per behaviour)",
        ),
        _block(
            "loop-train",
            10_000_000,
            20_000_000,
            "the training episodes of the detector's loop recordings (make-dataset / "
            "train-detector --protocol loop)",
        ),
        _block(
            "loop-test",
            20_000_000,
            30_000_000,
            "the held-out episodes of the detector's loop recordings",
        ),
        _block(
            "receive-loop-train",
            30_300_000,
            30_400_000,
            "the training episodes of the Receive detector's loop recordings (make-dataset / "
            "train-detector --protocol receive-loop)",
        ),
        _block(
            "receive-loop-test",
            30_400_000,
            30_500_000,
            "the held-out episodes of the Receive detector's loop recordings",
        ),
    ]
)


def seed_range(name: str) -> SeedRange:
    """The block ``name`` of :data:`SEED_RANGES`; ``ValueError`` naming the known ones."""
    try:
        return SEED_RANGES[name]
    except KeyError:
        raise ValueError(f"unknown seed range {name!r}; known: {', '.join(SEED_RANGES)}") from None
