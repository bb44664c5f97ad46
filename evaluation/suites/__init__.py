"""Named, versioned suites of seeded hand-over scenarios, stored as JSON data.

A suite is a list of episodes; each episode is a seed for ``env.reset`` plus the scenario
*narrowing* keyword arguments of the hand-over envs (``behaviours``, ``speeds``, ``rings``,
``orientations``, ``obstacles``, each a list of allowed values). The env samples the episode's
scenario from the seed within those values, so a suite pins every scenario without copying
the scenario fields (which belong to the env).

File format (``evaluation/suites/<name>.json``)::

    {
      "format": "handover-gym/suite",
      "name": "quick",
      "version": 1,
      "description": "...",
      "env_id": "handover_gym/HandOver-v1",
      "env_kwargs": {},
      "episodes": [{"seed": 400000, "env_kwargs": {"behaviours": ["firm_grasp"]}}, ...]
    }

An episode may also carry a ``"condition"`` name (a string, for grouping in reports) and
``"options"``, the ``reset`` options it is played with: ``{"scenario": {...}}``, a whole
scenario (:meth:`~handover_gym.envs.scenario.Scenario.to_dict`) replayed exactly instead of
the one the seed draws (a study's perturbed scenario). Only the key ``scenario`` is known;
the scenario is checked with :meth:`~handover_gym.envs.scenario.Scenario.from_dict` and
stored in its ``to_dict`` form; an episode with options narrows nothing (its scenario is
whole). Options are part of the suite's digest.

``env_kwargs`` at the top apply to every episode; an episode's own ``env_kwargs`` add to
them. The detector is not part of a suite: it belongs to the policy being scored.

Bundled suites (:data:`BUILTIN_SUITES`) on HandOver-v1: ``standard-v1`` (the benchmark's
default, stratified over behaviours, speeds, masses, orientations and obstacles),
``collisions-v1`` (obstacles in the way), ``weak-grasps-v1`` (partners who touch without
holding), ``heldout-v1`` (held-out conditions, each episode tagged with its ``condition``: a
fast partner with two rings, a slow one with none, each orientation), ``quick`` (the README's
couple of dozen episodes); the same designs on HandOver-v0 stay as ``standard-v0``,
``collisions-v0``, ``weak-grasps-v0`` (``quick`` version 0 ran on v0; version 1 runs on v1),
and on HandOver-v2 (the grip as the action) as ``standard-v2``, ``collisions-v2``,
``weak-grasps-v2`` and ``heldout-v2`` (``heldout-v1``'s episodes). Each v1 and v2 suite
uses its v0 twin's seeds, so every version draws the same partner behaviour, pace, object,
orientation and obstacle for each episode. Each family draws its seeds from its own block
of :data:`~handover_gym.evaluation.seeds.SEED_RANGES`; a file without ``env_id`` plays
:data:`~handover_gym.envs.DEFAULT_ENV_ID` (HandOver-v1).
:func:`generate_builtin` rebuilds the files; a test checks the
shipped files against it. A user passes a path to a file of their own instead of a name.
"""

from __future__ import annotations

import hashlib
import inspect
import itertools
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
from gymnasium.envs.registration import load_env_creator

from handover_gym.envs import DEFAULT_ENV_ID, HANDOVER_ENVS
from handover_gym.envs.scenario import Scenario
from handover_gym.envs.spaces import NARROWING
from handover_gym.evaluation.seeds import seed_range

FORMAT = "handover-gym/suite"

_TOP_FIELDS = {"format", "name", "version", "description", "env_id", "env_kwargs", "episodes"}
_REQUIRED_TOP = {"name", "version", "episodes"}
_EPISODE_FIELDS = {"seed", "env_kwargs", "condition", "options"}
#: Keys of an episode's ``options`` (the hand-over envs' ``reset`` options).
OPTION_FIELDS = ("scenario",)

#: Bundled suite names, in the order the CLI lists them.
BUILTIN_SUITES: tuple[str, ...] = (
    "standard-v1",
    "collisions-v1",
    "weak-grasps-v1",
    "heldout-v1",
    "quick",
    "standard-v0",
    "collisions-v0",
    "weak-grasps-v0",
    "standard-v2",
    "collisions-v2",
    "weak-grasps-v2",
    "heldout-v2",
)
DEFAULT_SUITE = "standard-v1"
#: Largest suite file read (bytes; the bundled suites are at most 28 kB).
MAX_SUITE_BYTES = 16 << 20
QUICK_SUITE = "quick"


@dataclass(frozen=True)
class SuiteEpisode:
    """One episode of a suite: a reset seed and the env's narrowing keyword arguments.

    ``condition`` optionally names the held-out condition the episode belongs to
    (``heldout-v1``: ``fast+2rings``, ``antenna_up``...), so a report can group by it; it
    does not change what is played. An episode without one writes no ``condition`` field, so
    the files and digests of suites without conditions are what they were.
    """

    seed: int
    env_kwargs: dict[str, Any]
    condition: str | None = None
    options: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (``condition`` and ``options`` only when set)."""
        out: dict[str, Any] = {"seed": self.seed, "env_kwargs": dict(self.env_kwargs)}
        if self.condition is not None:
            out["condition"] = self.condition
        if self.options is not None:
            out["options"] = dict(self.options)
        return out


@dataclass(frozen=True)
class Suite:
    """A named, versioned list of seeded episodes (see the module docstring)."""

    name: str
    version: int
    episodes: tuple[SuiteEpisode, ...]
    description: str = ""
    env_id: str = DEFAULT_ENV_ID
    env_kwargs: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.episodes)

    def episode_env_kwargs(self, index: int) -> dict[str, Any]:
        """Env keyword arguments of episode ``index`` (suite-wide ones, then its own)."""
        return {**self.env_kwargs, **self.episodes[index].env_kwargs}

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form, the file format."""
        return {
            "format": FORMAT,
            "name": self.name,
            "version": self.version,
            "description": self.description,
            "env_id": self.env_id,
            "env_kwargs": dict(self.env_kwargs),
            "episodes": [e.to_dict() for e in self.episodes],
        }

    @property
    def digest(self) -> str:
        """SHA-256 (first 16 hex digits) of what determines the episodes."""
        payload = {
            "env_id": self.env_id,
            "env_kwargs": self.env_kwargs,
            "episodes": [e.to_dict() for e in self.episodes],
        }
        text = json.dumps(payload, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "suite") -> Suite:
        """Validate and build a suite; any bad field raises ``ValueError`` naming it."""
        return _parse_suite(data, source)


# -- validation -----------------------------------------------------------------------------
#: Longest suite name (it names a folder of results).
MAX_NAME_LENGTH = 100


def check_suite_name(name: Any, what: str = "name") -> str:
    """``name`` if it is a plain name: one path component (no slash, backslash, ``..``, NUL or
    control characters; not ``.``), at most :data:`MAX_NAME_LENGTH` characters.

    The benchmark writes a suite's results under ``<out>/<name>/``, so a name that is a path
    (``/elsewhere``, ``../../elsewhere``) would write outside the output folder.

    >>> check_suite_name("standard-v1")
    'standard-v1'
    >>> check_suite_name("../../elsewhere")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: name: must be a plain name (no slash, backslash, '..' ...), got '../../elsewhere'
    """
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"{what}: must be a non-empty string, got {name!r}")
    if len(name) > MAX_NAME_LENGTH:
        raise ValueError(f"{what}: at most {MAX_NAME_LENGTH} characters, got {len(name)}")
    if (
        "/" in name
        or "\\" in name
        or ".." in name
        or name == "."
        or any(ord(c) < 32 or ord(c) == 127 for c in name)
    ):
        raise ValueError(
            f"{what}: must be a plain name (no slash, backslash, '..' or control characters), "
            f"got {name!r}"
        )
    return name


def check_env_id(env_id: Any, what: str = "env_id") -> str:
    """``env_id`` if Gymnasium's registry holds it already; never imports a module.

    Accepted: an id registered in this process (the project's ``handover_gym/...`` ids, or
    one the user's own code registered before calling), or ``"module:Id"`` when ``module``
    is imported already and has registered ``Id`` (Gymnasium would import ``module`` on the
    id's say-so: a file naming ``"evilmod:Foo-v0"`` would run ``evilmod.py``).

    Raises
    ------
    ValueError
        Not a string, an unregistered id, or a module that is not imported; the message
        names ``what`` and the id.
    """
    import sys

    if not isinstance(env_id, str) or not env_id:
        raise ValueError(f"{what}: must be a non-empty string, got {env_id!r}")
    module, sep, name = env_id.partition(":")
    if sep:
        if not module or ":" in name:
            raise ValueError(f"{what}: {env_id!r} is not a Gymnasium id ('Id' or 'module:Id')")
        if module not in sys.modules:
            raise ValueError(
                f"{what}: {env_id!r} names the module {module!r}, which is not imported; "
                "handover-gym never imports a module a file names: register the env in your "
                "own code first, or use a registered id"
            )
    else:
        name = env_id
    if name not in gym.registry:
        handover = ", ".join(HANDOVER_ENVS)
        raise ValueError(
            f"{what}: {env_id!r} is not a registered Gymnasium id (the hand-over envs: "
            f"{handover}; register your own env before calling)"
        )
    return env_id


def _env_parameters(env_id: str) -> set[str] | None:
    """Keyword arguments the registered env's constructor accepts (None: cannot tell)."""
    try:
        entry = gym.spec(env_id).entry_point
    except gym.error.Error:
        return None
    env_class = load_env_creator(entry) if isinstance(entry, str) else entry
    if env_class is None:
        return None
    params = inspect.signature(env_class).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return None
    return set(params)


def _check_narrowing(where: str, key: str, value: Any) -> list:
    allowed, item_type = NARROWING[key]
    if not isinstance(value, list | tuple) or not value:
        raise ValueError(f"{where}.{key}: must be a non-empty list, got {value!r}")
    for item in value:
        if not isinstance(item, item_type) or isinstance(item, bool):
            raise ValueError(f"{where}.{key}: items must be {item_type.__name__}, got {item!r}")
        if item not in allowed:
            raise ValueError(f"{where}.{key}: unknown value {item!r}; known: {allowed}")
    return list(value)


def _check_env_kwargs(
    where: str,
    kwargs: Any,
    env_params: set[str] | None,
    narrowing_only: bool,
) -> dict[str, Any]:
    if not isinstance(kwargs, dict):
        raise ValueError(f"{where}: must be an object, got {type(kwargs).__name__}")
    out: dict[str, Any] = {}
    for key, value in kwargs.items():
        if not isinstance(key, str):
            raise ValueError(f"{where}: keys must be strings, got {key!r}")
        if key == "detector":
            raise ValueError(
                f"{where}.detector: the detector belongs to the policy, not to the suite"
            )
        if key in NARROWING:
            out[key] = _check_narrowing(where, key, value)
        elif narrowing_only:
            raise ValueError(
                f"{where}.{key}: unknown field; an episode may narrow {sorted(NARROWING)}"
            )
        elif env_params is not None and key not in env_params:
            raise ValueError(
                f"{where}.{key}: not an argument of the env; known: {sorted(env_params)}"
            )
        else:
            out[key] = value
    return out


def check_options(where: str, options: Any) -> dict[str, Any]:
    """An episode's ``options`` in their stored form, or ``ValueError`` naming the bad part.

    >>> from handover_gym.envs.scenario import Scenario
    >>> check_options("ep", {"scenario": Scenario().to_dict()})["scenario"]["behaviour"]
    'firm_grasp'
    >>> check_options("ep", {"seed": 3})
    Traceback (most recent call last):
    ...
    ValueError: ep.options: unknown field(s) ['seed']; known: ['scenario']
    """
    if not isinstance(options, dict):
        raise ValueError(f"{where}.options: must be an object, got {type(options).__name__}")
    unknown = sorted(set(options) - set(OPTION_FIELDS))
    if unknown:
        raise ValueError(
            f"{where}.options: unknown field(s) {unknown}; known: {list(OPTION_FIELDS)}"
        )
    out: dict[str, Any] = {}
    if "scenario" in options:
        try:
            scenario = Scenario.from_dict(options["scenario"])
        except (TypeError, ValueError) as err:
            raise ValueError(f"{where}.options.scenario: {err}") from None
        out["scenario"] = scenario.to_dict()
    return out


def _parse_suite(data: Mapping[str, Any], source: str) -> Suite:
    if not isinstance(data, Mapping):
        raise ValueError(f"{source}: a suite must be a JSON object")
    extra = set(data) - _TOP_FIELDS
    if extra:
        raise ValueError(
            f"{source}: unknown field(s) {sorted(extra)}; known: {sorted(_TOP_FIELDS)}"
        )
    missing = _REQUIRED_TOP - set(data)
    if missing:
        raise ValueError(f"{source}: missing field(s) {sorted(missing)}")
    if data.get("format", FORMAT) != FORMAT:
        raise ValueError(f"{source}.format: expected {FORMAT!r}, got {data['format']!r}")
    name = check_suite_name(data["name"], f"{source}.name")
    version = data["version"]
    if not isinstance(version, int) or isinstance(version, bool) or version < 0:
        raise ValueError(f"{source}.version: must be an integer >= 0, got {version!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ValueError(f"{source}.description: must be a string")
    env_id = check_env_id(data.get("env_id", DEFAULT_ENV_ID), f"{source}.env_id")
    env_params = _env_parameters(env_id)
    common = _check_env_kwargs(
        f"{source}.env_kwargs", data.get("env_kwargs", {}), env_params, False
    )
    raw_episodes = data["episodes"]
    if not isinstance(raw_episodes, list) or not raw_episodes:
        raise ValueError(f"{source}.episodes: must be a non-empty list")
    episodes: list[SuiteEpisode] = []
    seen: dict[str, int] = {}
    for i, raw in enumerate(raw_episodes):
        where = f"{source}.episodes[{i}]"
        if not isinstance(raw, dict):
            raise ValueError(f"{where}: must be an object")
        bad = set(raw) - _EPISODE_FIELDS
        if bad:
            raise ValueError(
                f"{where}: unknown field(s) {sorted(bad)}; known: {sorted(_EPISODE_FIELDS)}"
            )
        if "seed" not in raw:
            raise ValueError(f"{where}.seed: missing")
        seed = raw["seed"]
        if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed < 2**63:
            raise ValueError(f"{where}.seed: must be an integer in [0, 2**63), got {seed!r}")
        kwargs = _check_env_kwargs(
            f"{where}.env_kwargs", raw.get("env_kwargs", {}), env_params, True
        )
        condition = raw.get("condition")
        if condition is not None and (not isinstance(condition, str) or not condition.strip()):
            raise ValueError(f"{where}.condition: must be a non-empty string, got {condition!r}")
        options = None if raw.get("options") is None else check_options(where, raw["options"])
        if options and "scenario" in options and kwargs:
            raise ValueError(
                f"{where}: options.scenario is a whole scenario; env_kwargs {sorted(kwargs)} "
                "would narrow nothing (leave them out)"
            )
        episode = SuiteEpisode(seed=seed, env_kwargs=kwargs, condition=condition, options=options)
        key = json.dumps(episode.to_dict(), sort_keys=True)
        if key in seen:
            raise ValueError(f"{where}: duplicate of episodes[{seen[key]}]")
        seen[key] = i
        episodes.append(episode)
    return Suite(
        name=name,
        version=version,
        episodes=tuple(episodes),
        description=description,
        env_id=env_id,
        env_kwargs=common,
    )


# -- loading --------------------------------------------------------------------------------
def _builtin_path(name: str) -> Path:
    return Path(__file__).with_name(f"{name}.json")


def load_suite(name_or_path: str | Path) -> Suite:
    """Load a bundled suite by name or a user's suite file by path.

    Raises
    ------
    ValueError
        Unknown name (the message lists the bundled suites) or an invalid file.
    """
    text = str(name_or_path)
    path = Path(text)
    if text in BUILTIN_SUITES:
        path = _builtin_path(text)
    elif not (text.endswith(".json") or path.exists()):
        raise ValueError(
            f"unknown suite {text!r}; known suites: {', '.join(BUILTIN_SUITES)} "
            "(or give the path to a suite .json file)"
        )
    if not path.is_file():
        raise ValueError(f"suite file {str(path)!r} does not exist or is not a regular file")
    try:
        size = path.stat().st_size
        if size > MAX_SUITE_BYTES:
            raise ValueError(f"{path}: {size} bytes, above the limit of {MAX_SUITE_BYTES}")
        raw = path.read_bytes()
    except OSError as err:
        raise ValueError(f"suite file {str(path)!r} cannot be read ({err.strerror})") from err
    try:
        data = json.loads(raw.decode("utf-8"))
    except (ValueError, RecursionError) as err:  # JSONDecodeError, UnicodeDecodeError
        raise ValueError(f"{path}: not valid JSON ({err})") from err
    return Suite.from_dict(data, source=path.name)


def save_suite(suite: Suite, path: str | Path) -> None:
    """Write ``suite`` as JSON (one episode a line, so diffs stay readable)."""
    data = suite.to_dict()
    episodes = data.pop("episodes")
    head = json.dumps(data, indent=2)[:-2]
    lines = ",\n".join("    " + json.dumps(e, sort_keys=True) for e in episodes)
    Path(path).write_text(f'{head},\n  "episodes": [\n{lines}\n  ]\n}}\n')


# -- the bundled suites ---------------------------------------------------------------------
def stratified_episodes(
    factors: Mapping[str, Sequence[Any]], seed0: int, repeats: int = 1
) -> tuple[SuiteEpisode, ...]:
    """Full factorial design: one episode per combination of ``factors`` values per repeat.

    Each episode narrows every factor to a single value; seeds run from ``seed0`` upwards.

    >>> eps = stratified_episodes({"behaviours": ["bump", "miss"], "rings": [0, 2]}, 7)
    >>> [(e.seed, e.env_kwargs["behaviours"], e.env_kwargs["rings"]) for e in eps]
    [(7, ['bump'], [0]), (8, ['bump'], [2]), (9, ['miss'], [0]), (10, ['miss'], [2])]
    """
    keys = list(factors)
    episodes = []
    seed = seed0
    for _ in range(repeats):
        for combo in itertools.product(*(factors[k] for k in keys)):
            kwargs = {k: [v] for k, v in zip(keys, combo, strict=True)}
            episodes.append(SuiteEpisode(seed=seed, env_kwargs=kwargs))
            seed += 1
    return tuple(episodes)


def standard_episodes(seed0: int, repeats: int = 1) -> tuple[SuiteEpisode, ...]:
    """The stratified design of ``standard-v0``.

    Full factorial over behaviour x speed x rings x orientation; within every group of four
    orientations one episode (rotating through the orientations) carries an obstacle, the
    obstacle type cycling through the real ones, so a quarter of the episodes meet an
    obstacle (the env's default ``obstacle_probability``) and every factor stays balanced.
    """
    v = {key: allowed for key, (allowed, _) in NARROWING.items()}
    real = [o for o in v["obstacles"] if o != "none"]
    episodes = []
    seed, cell = seed0, 0
    for _ in range(repeats):
        for b, sp, r in itertools.product(v["behaviours"], v["speeds"], v["rings"]):
            for j, orientation in enumerate(v["orientations"]):
                obstacle = real[cell % len(real)] if j == cell % len(v["orientations"]) else "none"
                kwargs = {
                    "behaviours": [b],
                    "speeds": [sp],
                    "rings": [r],
                    "orientations": [orientation],
                    "obstacles": [obstacle],
                }
                episodes.append(SuiteEpisode(seed=seed, env_kwargs=kwargs))
                seed += 1
            cell += 1
    return tuple(episodes)


#: First seed of ``heldout-v1``: its block of :data:`~handover_gym.evaluation.seeds.SEED_RANGES`,
#: disjoint from every other suite's, the selection sets' and training's (a test checks it).
HELDOUT_SEED0 = seed_range("heldout").seeds.start
#: The held-out conditions of ``heldout-v1`` (the generalisation table of the leaderboard: a
#: fast partner with two rings, a slow partner with none, each orientation): name -> narrowing
#: of the env's arguments.
HELDOUT_CONDITIONS: dict[str, dict[str, list[Any]]] = {
    "fast+2rings": {"speeds": ["fast"], "rings": [2]},
    "slow+0rings": {"speeds": ["slow"], "rings": [0]},
    **{str(o): {"orientations": [o]} for o in NARROWING["orientations"][0]},
}
#: Episodes per partner behaviour in each held-out condition (no obstacles): firm grasps
#: weigh most, they carry the hand-over targets.
HELDOUT_BEHAVIOURS: tuple[tuple[str, int], ...] = (
    ("firm_grasp", 6),
    ("weak_grasp", 2),
    ("bump", 2),
    ("miss", 2),
    ("none", 2),
)


def heldout_episodes(seed0: int = HELDOUT_SEED0) -> tuple[SuiteEpisode, ...]:
    """The design of ``heldout-v1``: every :data:`HELDOUT_CONDITIONS` entry stratified over
    behaviours (:data:`HELDOUT_BEHAVIOURS`), obstacle-free, each episode tagged with its
    condition; what a condition does not narrow (pace, mass, orientation) the env draws.

    >>> eps = heldout_episodes()
    >>> len(eps), eps[0].condition, eps[0].env_kwargs["speeds"], eps[0].env_kwargs["rings"]
    (84, 'fast+2rings', ['fast'], [2])
    """
    episodes = []
    seed = seed0
    for name, narrowing in HELDOUT_CONDITIONS.items():
        for behaviour, count in HELDOUT_BEHAVIOURS:
            for _ in range(count):
                kwargs = {**narrowing, "behaviours": [behaviour], "obstacles": ["none"]}
                episodes.append(SuiteEpisode(seed=seed, env_kwargs=kwargs, condition=name))
                seed += 1
    return tuple(episodes)


def _designs() -> dict[str, tuple[str, tuple[SuiteEpisode, ...]]]:
    """The bundled designs by family: (description, episodes)."""
    v = {key: allowed for key, (allowed, _) in NARROWING.items()}
    real_obstacles = [o for o in v["obstacles"] if o != "none"]
    return {
        "standard": (
            "Default benchmark suite, stratified: every partner behaviour x speed x object mass "
            "(0/1/2 bronze rings) x orientation, a quarter of them with an obstacle (table, "
            "bottle, box in turn) in the arm's path.",
            standard_episodes(seed0=seed_range("standard").seeds.start),
        ),
        "collisions": (
            "An obstacle in the arm's path in every episode; every behaviour, speed.",
            stratified_episodes(
                {"behaviours": v["behaviours"], "speeds": v["speeds"], "obstacles": real_obstacles},
                seed0=seed_range("collisions").seeds.start,
                repeats=2,
            ),
        ),
        "weak-grasps": (
            "Partners who touch the object without holding it (weak grasps and bumps), every "
            "speed and mass, no obstacles: where a premature release drops it.",
            stratified_episodes(
                {
                    "behaviours": ["weak_grasp", "bump"],
                    "speeds": v["speeds"],
                    "rings": v["rings"],
                    "obstacles": ["none"],
                },
                seed0=seed_range("weak-grasps").seeds.start,
                repeats=4,
            ),
        ),
    }


def generate_builtin() -> dict[str, Suite]:
    """Build the bundled suites from their definitions (the shipped files must match)."""
    v0_id, v1_id, v2_id = "handover_gym/HandOver-v0", DEFAULT_ENV_ID, "handover_gym/HandOver-v2"
    suites: dict[str, Suite] = {}
    for family, (description, episodes) in _designs().items():
        for version, env_id in ((0, v0_id), (1, v1_id), (2, v2_id)):
            name = f"{family}-v{version}"
            suites[name] = Suite(
                name=name, version=0, description=description, env_id=env_id, episodes=episodes
            )
    v = {key: allowed for key, (allowed, _) in NARROWING.items()}
    suites["quick"] = Suite(
        name="quick",
        version=1,
        description=(
            "README suite on HandOver-v1: 24 episodes, four behaviours x three speeds x two "
            "seeds; mass, orientation and obstacles drawn by the env."
        ),
        env_id=v1_id,
        episodes=stratified_episodes(
            {"behaviours": ["firm_grasp", "weak_grasp", "bump", "miss"], "speeds": v["speeds"]},
            seed0=seed_range("quick").seeds.start,
            repeats=2,
        ),
    )
    suites["heldout-v1"] = Suite(
        name="heldout-v1",
        version=0,
        description=(
            "Held-out conditions on HandOver-v1 (the leaderboard's generalisation table): a fast "
            "partner with two rings, a slow partner with none, and each orientation; each "
            "condition 6 firm grasps and 2 of every other behaviour, no obstacles; seeds "
            f"{HELDOUT_SEED0}+, outside every other suite and training."
        ),
        env_id=v1_id,
        episodes=heldout_episodes(),
    )
    suites["heldout-v2"] = Suite(
        name="heldout-v2",
        version=0,
        description=(
            "heldout-v1's held-out conditions and seeds on HandOver-v2 (the grip as the "
            "action): the grip-commanding policies' generalisation table."
        ),
        env_id=v2_id,
        episodes=heldout_episodes(),
    )
    return {name: suites[name] for name in BUILTIN_SUITES}


def write_builtin() -> None:
    """Rewrite the bundled suite files from :func:`generate_builtin`.

    ``python -c "from handover_gym.evaluation.suites import write_builtin; write_builtin()"``
    """
    for name, suite in generate_builtin().items():
        save_suite(suite, _builtin_path(name))
        print(f"wrote {name}: {len(suite)} episodes, digest {suite.digest}")
