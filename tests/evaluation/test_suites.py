"""Tests of the scenario suites: bundled files, validation, user files."""

from __future__ import annotations

import collections
import copy
import doctest
import json
from pathlib import Path

import pytest

from handover_gym.envs.spaces import NARROWING
from handover_gym.evaluation import suites
from handover_gym.evaluation.seeds import SEED_RANGES
from handover_gym.evaluation.suites import BUILTIN_SUITES, Suite, load_suite, save_suite


@pytest.mark.parametrize("name", BUILTIN_SUITES)
def test_bundled_file_matches_its_definition(name: str) -> None:
    shipped = load_suite(name)
    generated = suites.generate_builtin()[name]
    assert shipped == generated
    assert shipped.digest == generated.digest
    assert shipped.name == name


def test_sizes_and_stratification() -> None:
    assert len(load_suite("quick")) == 24
    std = load_suite("standard-v0")
    assert 150 <= len(std) <= 500
    for key, (values, _) in NARROWING.items():
        counts = collections.Counter(e.env_kwargs[key][0] for e in std.episodes)
        assert set(counts) == set(values), key
    for key in ("behaviours", "speeds", "rings", "orientations"):
        counts = collections.Counter(e.env_kwargs[key][0] for e in std.episodes)
        assert max(counts.values()) - min(counts.values()) <= 1, key
    obstacles = collections.Counter(e.env_kwargs["obstacles"][0] for e in std.episodes)
    assert obstacles["none"] == 3 * len(std) // 4
    coll = load_suite("collisions-v0")
    assert all(e.env_kwargs["obstacles"] != ["none"] for e in coll.episodes)
    weak = load_suite("weak-grasps-v0")
    assert {e.env_kwargs["behaviours"][0] for e in weak.episodes} == {"weak_grasp", "bump"}


def test_unknown_name_lists_known() -> None:
    with pytest.raises(ValueError, match=r"unknown suite 'nope'.*standard-v1.*quick.*standard-v0"):
        load_suite("nope")


def _good() -> dict:
    return {
        "name": "mine",
        "version": 3,
        "episodes": [{"seed": 1, "env_kwargs": {"behaviours": ["bump"], "rings": [2]}}],
    }


def test_user_file_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "mine.json"
    path.write_text(json.dumps(_good()))
    suite = load_suite(path)
    assert suite.version == 3 and suite.episode_env_kwargs(0) == {
        "behaviours": ["bump"],
        "rings": [2],
    }
    save_suite(suite, tmp_path / "again.json")
    assert load_suite(str(tmp_path / "again.json")) == suite


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda d: d.update(colour="red"), "colour"),
        (lambda d: d.pop("version"), "version"),
        (lambda d: d.update(version=-1), "version"),
        (lambda d: d.update(version="1"), "version"),
        (lambda d: d.update(name=""), "name"),
        (lambda d: d.update(episodes=[]), "episodes"),
        (lambda d: d["episodes"][0].update(seed=-5), r"episodes\[0\]\.seed"),
        (lambda d: d["episodes"][0].update(seed=True), r"episodes\[0\]\.seed"),
        (lambda d: d["episodes"][0].pop("seed"), r"episodes\[0\]\.seed"),
        (lambda d: d["episodes"][0].update(extra=1), "extra"),
        (lambda d: d["episodes"][0]["env_kwargs"].update(behaviours=["dance"]), "behaviours"),
        (lambda d: d["episodes"][0]["env_kwargs"].update(rings=["2"]), "rings"),
        (lambda d: d["episodes"][0]["env_kwargs"].update(speeds=[]), "speeds"),
        (lambda d: d["episodes"][0]["env_kwargs"].update(gravity=[1]), "gravity"),
        (lambda d: d.update(env_kwargs={"detector": "wpt-rvm"}), "detector"),
        (lambda d: d["episodes"].append(copy.deepcopy(d["episodes"][0])), "duplicate"),
    ],
)
def test_bad_fields_name_the_field(mutate, field: str, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    data = _good()
    mutate(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match=field):
        load_suite(path)


def test_not_json_and_missing_file(tmp_path: Path) -> None:
    bad = tmp_path / "x.json"
    bad.write_text("{nope")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_suite(bad)
    with pytest.raises(ValueError, match="does not exist"):
        load_suite(tmp_path / "missing.json")


def test_digest_changes_with_episodes() -> None:
    a = Suite.from_dict(_good())
    data = _good()
    data["episodes"][0]["seed"] = 2
    assert Suite.from_dict(data).digest != a.digest


def test_doctests() -> None:
    failed, attempted = doctest.testmod(suites)
    assert attempted >= 1 and failed == 0


def test_v1_suites_are_their_v0_twins_on_v1() -> None:
    for family in ("standard", "collisions", "weak-grasps"):
        v0, v1 = load_suite(f"{family}-v0"), load_suite(f"{family}-v1")
        assert v0.env_id == "handover_gym/HandOver-v0" and v1.env_id == "handover_gym/HandOver-v1"
        assert v0.episodes == v1.episodes
    assert load_suite("quick").env_id == "handover_gym/HandOver-v1"


#: Seeds training and detector selection use (the registry's blocks, ``evaluation/seeds.py``).
_TRAINING_SEEDS = SEED_RANGES["training"].seeds
_DETECTOR_SEEDS = SEED_RANGES["selection"].seeds


def test_heldout_seeds_are_disjoint_from_every_other_suite_and_training() -> None:
    held = {e.seed for e in load_suite("heldout-v1").episodes}
    assert len(held) == len(load_suite("heldout-v1"))
    for name in BUILTIN_SUITES:
        if name.startswith("heldout-v"):  # one design on each version
            assert {e.seed for e in load_suite(name).episodes} == held, name
            continue
        other = {e.seed for e in load_suite(name).episodes}
        assert not held & other, name
    assert not any(s in _TRAINING_SEEDS or s in _DETECTOR_SEEDS for s in held)


def test_heldout_conditions_are_stratified_narrowings() -> None:
    suite = load_suite("heldout-v1")
    assert suite.env_id == "handover_gym/HandOver-v1"
    by_condition = collections.defaultdict(list)
    for e in suite.episodes:
        by_condition[e.condition].append(e)
    orientations = list(NARROWING["orientations"][0])
    assert list(by_condition) == ["fast+2rings", "slow+0rings", *orientations]
    for name, episodes in by_condition.items():
        behaviours = collections.Counter(e.env_kwargs["behaviours"][0] for e in episodes)
        assert behaviours == dict(suites.HELDOUT_BEHAVIOURS), name
        assert all(e.env_kwargs["obstacles"] == ["none"] for e in episodes)
        for key, value in suites.HELDOUT_CONDITIONS[name].items():
            assert all(e.env_kwargs[key] == value for e in episodes), (name, key)
    fast = by_condition["fast+2rings"][0].env_kwargs
    assert fast["speeds"] == ["fast"] and fast["rings"] == [2]


def test_condition_field_round_trips_and_is_checked(tmp_path: Path) -> None:
    data = _good()
    plain = Suite.from_dict(data)
    assert "condition" not in plain.to_dict()["episodes"][0]
    data["episodes"][0]["condition"] = "windy"
    tagged = Suite.from_dict(data)
    assert tagged.episodes[0].condition == "windy"
    assert tagged.digest != plain.digest
    save_suite(tagged, tmp_path / "t.json")
    assert load_suite(tmp_path / "t.json") == tagged
    for bad in ("", 3, ["a"]):
        data["episodes"][0]["condition"] = bad
        with pytest.raises(ValueError, match=r"episodes\[0\]\.condition"):
            Suite.from_dict(data)


_SELECTION = Path(__file__).resolve().parents[2] / "docs" / "reports" / "policy-selection"


@pytest.mark.parametrize(
    "name", ["policy-selection-v1", "trigger-selection-v1", "grip/grip-selection-v2"]
)
def test_selection_suites_use_only_the_held_out_detector_block(name: str) -> None:
    # the seeds the policies' arguments were chosen on: never a bundled suite's
    suite = load_suite(str(_SELECTION / f"{name}.json"))
    seeds = [e.seed for e in suite.episodes]
    assert len(set(seeds)) == len(seeds)
    assert all(s in _DETECTOR_SEEDS for s in seeds)
    for other in BUILTIN_SUITES:
        assert not set(seeds) & {e.seed for e in load_suite(other).episodes}, other


def test_the_two_selection_suites_do_not_share_seeds() -> None:
    first = {e.seed for e in load_suite(str(_SELECTION / "policy-selection-v1.json")).episodes}
    second = load_suite(str(_SELECTION / "trigger-selection-v1.json"))
    assert not first & {e.seed for e in second.episodes}
    assert {e.condition for e in second.episodes} == {"weak grasps", "firm, no obstacle"}
    grip = load_suite(str(_SELECTION / "grip" / "grip-selection-v2.json"))
    assert not (first | {e.seed for e in second.episodes}) & {e.seed for e in grip.episodes}
    assert {e.condition for e in grip.episodes} == {"weak grasps", "firm grasps"}


# -- hostile names and env ids ----------------------------------------------------------------
def _suite_doc(**changes: object) -> dict:
    doc = load_suite("quick").to_dict()
    doc.update(changes)
    return doc


@pytest.mark.parametrize(
    "name",
    ["/some/where", "../../elsewhere", "a/b", "..", ".", "x\\y", "a\x00b", "tab\tname", "n" * 101],
)
def test_a_suite_name_must_be_a_plain_name(tmp_path: Path, name: str) -> None:
    # the benchmark writes OUT/<name>/: a path for a name wrote outside --out
    path = tmp_path / "s.json"
    path.write_text(json.dumps(_suite_doc(name=name)))
    with pytest.raises(ValueError, match=r"s\.json\.name: "):
        load_suite(path)


def test_benchmark_never_writes_outside_out(tmp_path: Path) -> None:
    from handover_gym.evaluation.cli import main

    path = tmp_path / "s.json"
    path.write_text(json.dumps(_suite_doc(name="../escaped")))
    out = tmp_path / "deep" / "out"
    code = main(
        ["benchmark", "--suite", str(path), "--policies", "never-release", "--out", str(out)]
    )
    assert code == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.json"]


@pytest.mark.parametrize(
    ("env_id", "message"),
    [
        ("this:Foo-v0", "names the module 'this', which is not imported"),
        ("Foo-v0", "is not a registered Gymnasium id"),
        ("a:b:c", "is not a Gymnasium id"),
        (":Foo-v0", "is not a Gymnasium id"),
        (3, "must be a non-empty string"),
    ],
)
def test_an_env_id_must_be_registered_and_never_imports(env_id: object, message: str) -> None:
    import sys

    assert "this" not in sys.modules
    with pytest.raises(ValueError, match=message):
        Suite.from_dict(_suite_doc(env_id=env_id), source="s.json")
    assert "this" not in sys.modules  # validating the suite imported nothing


def test_a_module_beside_the_suite_is_never_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    marker = tmp_path / "ran"
    (tmp_path / "evilmod_suite.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    path = tmp_path / "s.json"
    path.write_text(json.dumps(_suite_doc(env_id="evilmod_suite:Foo-v0")))
    with pytest.raises(ValueError, match="evilmod_suite"):
        load_suite(path)
    assert not marker.exists()


def test_ids_the_user_registered_are_accepted() -> None:
    import fake_handover  # noqa: F401  (imported and registered by the user's own code)

    for env_id in ("FakeHandOver-v0", "fake_handover:FakeHandOver-v0", "CartPole-v1"):
        assert suites.check_env_id(env_id) == env_id
