"""Evaluation of policies on tracking episodes: :func:`evaluate`.

Metrics per episode (docs/model.md §11–§12):

- ``rms_error``, ``max_error``: RMS and max of the tracking error e = q_d − q over all
  steps and joints (rad); ``rms_error_joint``, ``max_error_joint``: the same per joint;
- ``chattering``: chattering index per joint, the standard deviation of the per-step change
  of the applied torque (N·m);
- ``rms_torque`` per joint (N·m); ``saturation_fraction``: fraction of steps where some
  |a_i| ≥ 1 (the command reached the torque limit);
- ``steps`` and ``diverged`` (None, or a message if the simulation diverged).

Three ways to run, all on the environments' one episode engine:

1. ``env=None`` and one of our policies (:mod:`underwater_arm.policies`): the Rust fast path
   (:meth:`~underwater_arm.policies.Policy.run_episodes`) on the paper scenario
   ("UnderwaterArm-v0": paper arm in water, tracking trajectory, σ = [5, 20, 15, 10, 8, 5] N·m
   noise, 15 → 35 °C, 10 000 steps of 1 ms), or on the scenario given by the env's keywords
   (``model``, ``trajectory``, ``disturbance``, ``temperature``, ``frame_skip``,
   ``observation_noise``, ``domain_randomization``, ``preview``, …; ``steps`` caps the
   episode).
2. ``env=None`` and any other policy (a callable obs → action, or an object with SB3's
   ``predict``): the Python loop of 3. over ``UnderwaterArmEnv(**scenario)``, the same
   episode as the fast path bit for bit for our policies.
3. ``env`` given (a Gymnasium env, not vectorised): ``reset(seed=s)``, step until terminated
   or truncated, errors from ``info["tracking_error"]`` (else the obs' e block), torques from
   ``info["tau"]``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from .policies import Policy

__all__ = ["evaluate", "episode_metrics"]


def episode_metrics(errors: np.ndarray, torques: np.ndarray, actions: np.ndarray | None = None) -> dict[str, Any]:
    """Metrics of one episode from (steps × n) errors (rad), applied torques (N·m) and
    optionally normalised actions (for the saturation fraction)."""
    e = np.asarray(errors, dtype=np.float64)
    t = np.asarray(torques, dtype=np.float64)
    n = e.shape[1] if e.ndim == 2 else 0
    out: dict[str, Any] = {"steps": int(e.shape[0]) if e.ndim == 2 else 0}
    if out["steps"] == 0:
        z = np.zeros(n)
        out.update(rms_error=0.0, max_error=0.0, rms_error_joint=z, max_error_joint=z, chattering=z, rms_torque=z, saturation_fraction=0.0)
        return out
    out["rms_error_joint"] = np.sqrt(np.mean(e**2, axis=0))
    out["max_error_joint"] = np.max(np.abs(e), axis=0)
    out["rms_error"] = float(np.sqrt(np.mean(e**2)))
    out["max_error"] = float(np.max(np.abs(e)))
    out["chattering"] = np.std(np.diff(t, axis=0), axis=0) if t.shape[0] > 1 else np.zeros(n)
    out["rms_torque"] = np.sqrt(np.mean(t**2, axis=0))
    out["saturation_fraction"] = float(np.mean(np.any(np.abs(actions) >= 1.0, axis=1))) if actions is not None else float("nan")
    return out


def _action_fn(policy: Any) -> tuple[Callable[[np.ndarray, bool], np.ndarray], Callable[[], None]]:
    """(act(obs, episode_start) → action, reset()) for any supported policy."""
    if isinstance(policy, Policy):
        return (lambda obs, start: policy.predict(obs)[0]), policy.reset
    if hasattr(policy, "predict"):
        holder: dict[str, Any] = {"state": None}

        def act(obs: np.ndarray, start: bool) -> np.ndarray:
            a, holder["state"] = policy.predict(obs, state=holder["state"], episode_start=np.array([start]), deterministic=True)
            return np.asarray(a)

        def reset() -> None:
            holder["state"] = None

        return act, reset
    if callable(policy):
        return (lambda obs, start: np.asarray(policy(obs))), (lambda: None)
    raise TypeError(f"policy {policy!r}: expected a callable obs → action, an object with predict(), or an underwater_arm policy")


def _env_loop(policy: Any, env: Any, seed: int, record: bool, max_steps: int | None) -> dict[str, Any]:
    act, reset = _action_fn(policy)
    obs, info = env.reset(seed=int(seed))
    reset()
    errs, taus, acts = [], [], []
    n = None
    start = True
    k = 0
    while True:
        a = act(np.asarray(obs), start)
        start = False
        obs, _r, terminated, truncated, info = env.step(a)
        o = np.asarray(obs, dtype=np.float64)
        n = n or (len(np.asarray(info["tau"])) if "tau" in info else len(a))
        errs.append(np.asarray(info["tracking_error"]) if "tracking_error" in info else o[2 * n:3 * n])
        taus.append(np.asarray(info["tau"]) if "tau" in info else np.full(n, np.nan))
        acts.append(np.asarray(a, dtype=np.float64).reshape(-1))
        k += 1
        if terminated or truncated or (max_steps is not None and k >= max_steps):
            break
    errors, torques, actions = np.array(errs), np.array(taus), np.array(acts)
    out = episode_metrics(errors, torques, actions)
    core = getattr(getattr(env, "unwrapped", env), "_core", None)
    out["diverged"] = "diverged" if bool(getattr(core, "diverged", False)) else None
    if record:
        out.update(errors=errors, torques=torques, actions=actions)
    return out


def evaluate(policy: Any, env: Any = None, seeds: Iterable[int] = (0,), *, suite: str | None = None, record: bool = False,
             max_steps: int | None = None, progress: bool | None = None, **scenario: Any) -> Any:
    """Run one episode per seed and return per-episode metric dicts (see the module doc).

    ``suite``: instead, a scored benchmark run on a frozen suite (``"v1/paper"``,
    ``"v1/randomized"``, ``"v1/current"``; docs/benchmark.md): returns the result document of
    :func:`underwater_arm.benchmark.run_suite`, to which the remaining keywords (``out``,
    ``episodes``, ``name``, ``batched``, ``plots``) go; ``progress`` defaults to a bar.

    ``policy``: an underwater_arm policy, any object with SB3's ``predict``, or a callable
    obs → action. ``env``: None (paper scenario, or the one given by the scenario keywords)
    or a Gymnasium env. ``record``: also return the per-step "errors", "torques", "actions".
    ``max_steps``: cap the steps of an ``env`` episode (with ``env=None``: the episode length,
    unless ``steps`` is given). ``progress``: tqdm bar over seeds.
    Unknown keywords raise TypeError.
    """
    if suite is not None:
        if env is not None or record or max_steps is not None or tuple(seeds) != (0,):
            raise TypeError("evaluate(suite=...) takes its episodes, seeds and env from the suite: "
                            "pass none of env, seeds, record, max_steps")
        from .benchmark import run_suite

        run_kw = {"out", "episodes", "name", "batched", "plots"}
        bad = set(scenario) - run_kw
        if bad:
            raise TypeError(f"evaluate(suite=...) got unexpected keyword argument(s) {sorted(bad)}; allowed: {sorted(run_kw)}")
        return run_suite(policy, suite, progress=True if progress is None else bool(progress), **scenario)
    from .envs._util import SCENARIO_KEYWORDS

    allowed = set(SCENARIO_KEYWORDS) | {"steps"}
    bad = set(scenario) - allowed
    if bad:
        raise TypeError(f"evaluate() got unexpected keyword argument(s) {sorted(bad)}; scenario keywords are {sorted(allowed)}")
    if env is not None and scenario:
        raise TypeError("scenario keywords apply only when env is None (configure the env instead)")
    seeds = [int(s) for s in seeds]
    if env is None and max_steps is not None:
        scenario.setdefault("steps", int(max_steps))
    if env is None and isinstance(policy, Policy):
        return policy.run_episodes(seeds, record=record, **scenario)
    it = seeds
    if progress:
        from tqdm.auto import tqdm

        it = tqdm(seeds, desc="evaluate", unit="episode")
    if env is None:
        from .envs import UnderwaterArmEnv

        _action_fn(policy)  # a TypeError for an unsupported policy before the env is built
        steps = scenario.pop("steps", None)
        if steps is not None:
            scenario["max_episode_steps"] = steps
        own = UnderwaterArmEnv(**scenario)
        try:
            return [_env_loop(policy, own, s, record, None) for s in it]
        finally:
            own.close()
    return [_env_loop(policy, env, s, record, max_steps) for s in it]
