"""Argument handling shared by the single and the vector environment."""

from __future__ import annotations

import copy
import math
import os
from typing import Any

import numpy as np

from .. import errors
from .._core import ArmModel


def resolve_model(model: Any) -> ArmModel:
    """``None`` → the paper arm; an :class:`ArmModel`; or a path to a TOML arm file
    (``.urdf``: imported with :meth:`ArmModel.from_urdf`, in air unless the file says so)."""
    if model is None:
        return ArmModel.paper()
    if isinstance(model, ArmModel):
        return model
    if isinstance(model, (str, os.PathLike)):
        path = os.fspath(model)
        if path.lower().endswith(".urdf"):
            return ArmModel.from_urdf(path)
        return ArmModel.from_file(path)
    raise errors.InvalidParameterError(
        f"model = {model!r}: expected an ArmModel or a path to an arm file (TOML or URDF)"
    )


def frame_skip_from(model: ArmModel, frame_skip: Any, control_period: Any) -> int | None:
    """The frame skip from either ``frame_skip`` or ``control_period`` (s), not both."""
    if control_period is None:
        if frame_skip is None:
            return None
        if isinstance(frame_skip, bool) or not isinstance(frame_skip, int) or frame_skip < 1:
            raise errors.InvalidParameterError(f"frame_skip = {frame_skip!r}: expected an integer ≥ 1")
        return frame_skip
    if frame_skip is not None:
        raise errors.InvalidParameterError(
            f"frame_skip = {frame_skip!r} and control_period = {control_period!r}: give one of them, not both"
        )
    try:
        cp = float(control_period)
    except (TypeError, ValueError):
        raise errors.InvalidParameterError(
            f"control_period = {control_period!r}: expected a time in seconds"
        ) from None
    k = cp / model.dt
    if not (math.isfinite(k) and k >= 0.5 and abs(k - round(k)) <= 1e-9 * max(1.0, k)):
        raise errors.InvalidParameterError(
            f"control_period = {control_period!r}: expected a positive multiple of the model's time step {model.dt} s"
        )
    return int(round(k))


def core_kwargs(model: ArmModel, **kw: Any) -> dict[str, Any]:
    """The keyword arguments of the Rust env: everything given, ``None`` dropped (the
    scenario default), except ``disturbance`` where ``None`` means no disturbance."""
    fs = frame_skip_from(model, kw.pop("frame_skip"), kw.pop("control_period"))
    if not isinstance(kw.get("hydrodynamic_info", False), bool):
        raise errors.InvalidParameterError(f"hydrodynamic_info = {kw['hydrodynamic_info']!r}: expected True or False")
    out = {k: v for k, v in kw.items() if v is not None and k != "disturbance"}
    out["disturbance"] = kw["disturbance"]
    if fs is not None:
        out["frame_skip"] = fs
    return out


#: The scenario keywords of the environments (``UnderwaterArmEnv`` without the rendering ones),
#: also taken by the controllers' fast path (``Policy.run_episodes``, ``evaluate(env=None)``).
SCENARIO_KEYWORDS = (
    "model", "frame_skip", "control_period", "episode_duration", "trajectory", "disturbance",
    "disturbance_scale", "disturbance_params", "temperature", "hydrodynamics", "buoyancy",
    "friction", "current", "observation_noise", "domain_randomization", "preview",
    "preview_interval", "tracking_weight", "effort_weight", "terminate_on_joint_limit",
    "max_episode_steps", "hydrodynamic_info",
)


def scenario_kwargs(where: str, steps: Any = None, **scenario: Any) -> tuple[ArmModel, dict[str, Any]]:
    """(model, keyword arguments of the Rust env) for the scenario keywords of the envs
    (defaults: the paper scenario of ``UnderwaterArm-v0``); ``steps`` is an alias of
    ``max_episode_steps``. Unknown keywords raise TypeError naming ``where``."""
    bad = set(scenario) - set(SCENARIO_KEYWORDS)
    if bad:
        raise TypeError(f"{where} got unexpected keyword argument(s) {sorted(bad)}; "
                        f"scenario keywords are {sorted(SCENARIO_KEYWORDS + ('steps',))}")
    if steps is not None:
        if scenario.get("max_episode_steps") is not None:
            raise errors.InvalidParameterError(
                f"steps = {steps!r} and max_episode_steps = {scenario['max_episode_steps']!r}: give one of them, not both")
        scenario["max_episode_steps"] = steps
    full: dict[str, Any] = {k: None for k in SCENARIO_KEYWORDS}
    full["disturbance"] = "gaussian"
    full["hydrodynamic_info"] = False
    full.update(scenario)
    model = resolve_model(full.pop("model"))
    return model, core_kwargs(model, **full)


def reset_trajectory(options: dict[str, Any] | None) -> Any:
    """The trajectory of ``reset(options={"trajectory": ...})`` (or None)."""
    if options is None:
        return None
    if not isinstance(options, dict):
        raise errors.InvalidParameterError(f"options = {options!r}: expected a dict or None")
    unknown = set(options) - {"trajectory"}
    if unknown:
        raise errors.InvalidParameterError(
            f"options keys {sorted(unknown)!r}: expected only 'trajectory'"
        )
    from .._core import FourierTrajectory

    t = options.get("trajectory")
    if t is not None and not isinstance(t, FourierTrajectory):
        raise errors.InvalidParameterError(
            f"options['trajectory'] = {t!r}: expected an underwater_arm.FourierTrajectory"
        )
    return t


def rebuild_random_trajectories(cls: type, kwargs: dict[str, Any]) -> Any:
    """Unpickling helper of :class:`RandomFourierTrajectories` (keyword-only constructor)."""
    return cls(**kwargs)


def capture_state(env: Any, obs_attr: str) -> dict[str, Any]:
    """The running state of a single or batched env (its Rust core's snapshot, the seeding
    flags, the Python RNG and the last observation kept in ``env.<obs_attr>``); picklable.
    :func:`restore_state` on an env made with the same arguments continues bit-identically."""
    obs = getattr(env, obs_attr)
    return {
        "core": env._core.get_state(),
        "seeded": env._seeded,
        "np_random": copy.deepcopy(env._np_random),
        "np_random_seed": env._np_random_seed,
        "obs": None if obs is None else np.array(obs),
    }


def restore_state(env: Any, state: Any, obs_attr: str) -> None:
    """Continue ``env`` from :func:`capture_state` of an env made with the same arguments."""
    if not isinstance(state, dict) or "core" not in state:
        raise errors.InvalidParameterError(f"state = {type(state).__name__}: expected a dict from get_state()")
    env._core.set_state(state["core"])
    env._seeded = bool(state["seeded"])
    env._np_random = copy.deepcopy(state["np_random"])
    env._np_random_seed = state["np_random_seed"]
    setattr(env, obs_attr, None if state["obs"] is None else np.array(state["obs"]))
