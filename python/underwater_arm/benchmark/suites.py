"""Frozen evaluation suites of the benchmark protocol (docs/benchmark.md, "Suites").

A suite is a JSON file shipped in this package, ``suites/<version>/<name>.json``, generated
once by ``benchmarks/make_suites.py`` from seeds in the reserved evaluation range
(:data:`RESERVED_SEEDS`). Each episode lists everything it needs, written out explicitly:

* ``seed``: the seed of ``env.reset(seed=...)``, i.e. of the physics stream that draws the
  torque disturbance (docs/model.md §8);
* ``trajectory``: the reference, eq. (29) ``FourierTrajectory(a, b, q_init, base_frequency)``
  with ``a``, ``b`` (harmonics × dof) in rad/s, ``q_init`` in rad, ``base_frequency`` in rad/s;
  the episode starts on it (q(0) = q_d(0)), so its start pose is q_d(0);
* ``duration`` (s) and ``steps`` (control steps at the env's default 1 ms period);
* ``disturbance`` (kind, σ in N·m) and ``temperature`` (linear 15 → 35 °C over the episode,
  docs/model.md §4): the environment's defaults, recorded here so that the protocol is readable;
* ``model``: the arm, the paper arm with domain-randomisation factors ``mass_scale`` (per link),
  ``friction_scale`` (per joint), ``drag_scale`` (C_D factor), ``added_mass_scale`` (C_A
  factor) and the water ``current`` (m/s, base frame), realised with
  ``ArmModel.paper().scaled(...).with_current(...)``.

The integration point with the environments is :func:`env_kwargs`: the keyword arguments of
``gymnasium.make(suite.env_id, **kwargs)`` for one episode.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

from ..errors import ConfigError

#: Seeds reserved for evaluation suites of protocol v1: [900_000_000, 901_000_000). Training and
#: tuning must use seeds outside this range.
RESERVED_SEEDS = (900_000_000, 901_000_000)
#: The environment's default disturbance (docs/model.md §8), as written in the suite files.
PAPER_DISTURBANCE = {"kind": "gaussian", "sigma": [5.0, 20.0, 15.0, 10.0, 8.0, 5.0]}
#: The environment's default temperature drift (docs/model.md §4), °C over the episode's duration.
PAPER_TEMPERATURE = {"kind": "linear", "start": 15.0, "end": 35.0}
#: Protocol versions shipped.
VERSIONS = ("v1",)
#: Suites of each version.
SUITES = {"v1": ("paper", "randomized", "current")}


def is_reserved_seed(seed: int) -> bool:
    """Whether ``seed`` lies in the evaluation range that training and tuning must not use."""
    return RESERVED_SEEDS[0] <= int(seed) < RESERVED_SEEDS[1]


@dataclass(frozen=True)
class Episode:
    """One frozen evaluation episode (see the module docs for the fields)."""

    id: str
    seed: int
    trajectory: dict
    duration: float
    steps: int
    model: dict
    disturbance: dict
    temperature: dict

    def make_trajectory(self):
        """The episode's ``underwater_arm.FourierTrajectory`` (eq. (29))."""
        from .. import FourierTrajectory

        t = self.trajectory
        return FourierTrajectory(t["a"], t["b"], t["q_init"], float(t["base_frequency"]))

    def make_model(self):
        """The episode's ``underwater_arm.ArmModel``: the paper arm, scaled and with the current."""
        from .. import ArmModel

        m = self.model
        arm = ArmModel.paper()
        if m.get("base", "paper") != "paper":
            raise ConfigError(f"episode {self.id}: model.base must be 'paper', got {m.get('base')!r}")
        if any(k in m for k in ("mass_scale", "friction_scale", "drag_scale", "added_mass_scale")):
            n = arm.dof
            arm = arm.scaled(m.get("mass_scale", [1.0] * n), m.get("friction_scale", [1.0] * n),
                             float(m.get("drag_scale", 1.0)), float(m.get("added_mass_scale", 1.0)))
        cur = m.get("current", [0.0, 0.0, 0.0])
        if any(c != 0.0 for c in cur):
            arm = arm.with_current(cur)
        return arm

    @property
    def is_nominal_model(self) -> bool:
        """True when the episode uses the unmodified paper arm in still water."""
        m = self.model
        ones = all(all(v == 1.0 for v in m.get(k, [])) for k in ("mass_scale", "friction_scale"))
        return (ones and m.get("drag_scale", 1.0) == 1.0 and m.get("added_mass_scale", 1.0) == 1.0
                and all(c == 0.0 for c in m.get("current", [0.0, 0.0, 0.0])))

    @property
    def trajectory_key(self) -> str:
        """A canonical text of the trajectory (episodes with equal keys share it)."""
        return json.dumps(self.trajectory, sort_keys=True)

    @property
    def model_key(self) -> str:
        """A canonical text of the model spec (episodes with equal keys share the arm)."""
        return json.dumps(self.model, sort_keys=True)


@dataclass(frozen=True)
class Suite:
    """A frozen list of episodes, e.g. ``v1/paper``."""

    version: str
    name: str
    description: str
    env_id: str
    episodes: tuple[Episode, ...]
    meta: dict = field(default_factory=dict)

    @property
    def key(self) -> str:
        """``"<version>/<name>"``."""
        return f"{self.version}/{self.name}"

    @property
    def seeds(self) -> list[int]:
        return [e.seed for e in self.episodes]

    def select(self, episodes: int | list[str] | None) -> "Suite":
        """The first ``episodes`` episodes (an int ≥ 1), or those with the given ids."""
        if episodes is None:
            return self
        if isinstance(episodes, int) and not isinstance(episodes, bool):
            if not 1 <= episodes <= len(self.episodes):
                raise ValueError(f"episodes must be in [1, {len(self.episodes)}] for suite {self.key}, got {episodes}")
            chosen = self.episodes[:episodes]
        else:
            ids = list(episodes)
            by_id = {e.id: e for e in self.episodes}
            missing = [i for i in ids if i not in by_id]
            if missing:
                raise ValueError(f"suite {self.key} has no episode(s) {missing}")
            chosen = tuple(by_id[i] for i in ids)
        return Suite(self.version, self.name, self.description, self.env_id, tuple(chosen), self.meta)


_EP_FIELDS = ("id", "seed", "trajectory", "duration", "steps", "model", "disturbance", "temperature")


def suite_from_dict(d: dict, source: str = "<dict>") -> Suite:
    """Parse a suite document (the JSON format written by ``benchmarks/make_suites.py``)."""
    for k in ("version", "name", "env_id", "episodes"):
        if k not in d:
            raise ConfigError(f"{source}: missing field {k!r}")
    eps = []
    for i, e in enumerate(d["episodes"]):
        for k in _EP_FIELDS:
            if k not in e:
                raise ConfigError(f"{source}: episodes[{i}] is missing field {k!r}")
        tr = e["trajectory"]
        for k in ("a", "b", "q_init", "base_frequency"):
            if k not in tr:
                raise ConfigError(f"{source}: episodes[{i}].trajectory is missing field {k!r}")
        if int(e["steps"]) < 1:
            raise ConfigError(f"{source}: episodes[{i}].steps must be ≥ 1, got {e['steps']}")
        eps.append(Episode(str(e["id"]), int(e["seed"]), tr, float(e["duration"]), int(e["steps"]),
                           dict(e["model"]), dict(e["disturbance"]), dict(e["temperature"])))
    if not eps:
        raise ConfigError(f"{source}: a suite needs at least one episode")
    meta = {k: v for k, v in d.items() if k not in ("version", "name", "description", "env_id", "episodes")}
    return Suite(str(d["version"]), str(d["name"]), str(d.get("description", "")), str(d["env_id"]),
                 tuple(eps), meta)


def load_suite(suite: "str | Suite") -> Suite:
    """Load a shipped suite by key ``"v1/paper"``, ``"v1/randomized"``, ``"v1/current"``, or
    return a :class:`Suite` unchanged."""
    if isinstance(suite, Suite):
        return suite
    if not isinstance(suite, str) or suite.count("/") != 1:
        raise ValueError(f"suite must be '<version>/<name>', one of {available_suites()}, got {suite!r}")
    version, name = suite.split("/")
    if version not in SUITES or name not in SUITES[version]:
        raise ValueError(f"unknown suite {suite!r}; expected one of {available_suites()}")
    text = resources.files(__package__).joinpath("suites", version, f"{name}.json").read_text("utf-8")
    return suite_from_dict(json.loads(text), f"suites/{version}/{name}.json")


def available_suites() -> list[str]:
    """Every shipped suite key."""
    return [f"{v}/{n}" for v in VERSIONS for n in SUITES[v]]


def env_kwargs(episode: Episode) -> dict[str, Any]:
    """Keyword arguments of ``gymnasium.make(env_id, **kwargs)`` for one episode.

    The v1 suites use the environment's default disturbance (the paper's Gaussian) and
    temperature drift (15 → 35 °C over the episode); they pass the trajectory always and the arm
    only when it is not the nominal paper arm.
    """
    if episode.disturbance != PAPER_DISTURBANCE:
        raise ConfigError(f"episode {episode.id}: disturbance {episode.disturbance} is not the env default "
                          f"{PAPER_DISTURBANCE}; protocol v1 has no mapping for it")
    expected_temp = dict(PAPER_TEMPERATURE, duration=episode.duration)
    if episode.temperature != expected_temp:
        raise ConfigError(f"episode {episode.id}: temperature {episode.temperature} is not the env default "
                          f"{expected_temp}; protocol v1 has no mapping for it")
    kw: dict[str, Any] = {"trajectory": episode.make_trajectory()}
    if not episode.is_nominal_model:
        kw["model"] = episode.make_model()
    return kw
