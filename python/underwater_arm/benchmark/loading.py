"""Policies by name for ``uwarm evaluate --policy``: the reference policies P1–P3 of
``underwater_arm.policies`` (docs/model.md §11) and stable-baselines3 models saved as ``PATH.zip``
with a metadata sidecar ``PATH.json`` (written by ``baselines/rl/train.py``) naming the
algorithm and, for residual agents, the base policy and bound.

Loading an SB3 model runs SB3's own ``load``; do it only for models you trust. The leaderboard
builder never calls this module.
"""

from __future__ import annotations

import json
from pathlib import Path

#: Built-in policy names → (class name in underwater_arm.policies, leaderboard label).
BUILTIN = {
    "pid": ("PID", "P1 double-loop PID"),
    "rbf-smc": ("RBFSMC", "P2 RBF adaptive sliding mode"),
    "rbf-smc-model": ("ModelCompensatedRBFSMC", "P3 RBF-SMC + identified model"),
    "computed-torque": ("ComputedTorque", "Computed torque on the identified model"),
    "mpc": ("MPC", "iLQR-MPC on the identified model"),
}
#: Built-in policies whose leaderboard kind is not "classical".
BUILTIN_KIND = {"computed-torque": "model-based", "mpc": "model-based"}
#: SB3 algorithms a sidecar may name.
SB3_ALGORITHMS = ("PPO", "SAC", "TD3", "A2C", "DDPG")
SIDECAR_FORMAT = "uwarm-sb3-model/1"


class PolicySpecError(ValueError):
    """A ``--policy`` value that names no policy, or a model whose sidecar is missing or bad."""


def load_builtin_policy(name: str):
    """``underwater_arm.policies.<Class>.paper()`` for ``pid``, ``rbf-smc``, ``rbf-smc-model``."""
    if name not in BUILTIN:
        raise PolicySpecError(f"unknown built-in policy {name!r}; expected one of {sorted(BUILTIN)}")
    try:
        from .. import policies
    except ImportError as exc:
        raise PolicySpecError(f"policy {name!r} needs underwater_arm.policies, which is not installed: {exc}") from exc
    return getattr(policies, BUILTIN[name][0]).paper()


def sidecar_path(model_path: "str | Path") -> Path:
    """``model.zip`` → ``model.json``."""
    return Path(model_path).with_suffix(".json")


def read_sidecar(model_path: "str | Path") -> dict:
    """The metadata of an SB3 model, checked: ``algorithm`` in :data:`SB3_ALGORITHMS`, and an
    optional ``residual`` = {"base": built-in name, "bound": β}."""
    side = sidecar_path(model_path)
    if not side.is_file():
        raise PolicySpecError(f"{model_path}: no metadata sidecar {side} (it names the SB3 algorithm; "
                              f"baselines/rl/train.py writes it)")
    try:
        meta = json.loads(side.read_text("utf-8"))
    except json.JSONDecodeError as exc:
        raise PolicySpecError(f"{side}: not valid JSON: {exc}") from exc
    if not isinstance(meta, dict):
        raise PolicySpecError(f"{side}: expected a JSON object")
    algo = meta.get("algorithm")
    if algo not in SB3_ALGORITHMS:
        raise PolicySpecError(f"{side}: field 'algorithm' must be one of {list(SB3_ALGORITHMS)}, got {algo!r}")
    res = meta.get("residual")
    if res is not None:
        if not isinstance(res, dict) or res.get("base") not in BUILTIN:
            raise PolicySpecError(f"{side}: field 'residual/base' must be one of {sorted(BUILTIN)}, got {res!r}")
        b = res.get("bound")
        if not isinstance(b, (int, float)) or not 0 < b <= 2:
            raise PolicySpecError(f"{side}: field 'residual/bound' must be a number in (0, 2], got {b!r}")
    return meta


def describe_policy(spec: str) -> dict:
    """What a ``--policy`` value names, without loading anything but JSON: {"spec", "label",
    "kind"} and, for a model, "algorithm", "training_budget", "residual" from its sidecar."""
    if spec in BUILTIN:
        return {"spec": spec, "label": BUILTIN[spec][1], "kind": BUILTIN_KIND.get(spec, "classical")}
    p = Path(spec)
    if p.suffix != ".zip":
        raise PolicySpecError(f"--policy must be one of {sorted(BUILTIN)} or a PATH.zip of a stable-baselines3 "
                              f"model, got {spec!r}")
    if not p.is_file():
        raise PolicySpecError(f"--policy {spec}: no such file")
    meta = read_sidecar(p)
    info = {"spec": spec, "label": str(meta.get("name", p.stem)), "kind": "rl", "algorithm": meta["algorithm"]}
    if meta.get("training_budget"):
        info["training_budget"] = meta["training_budget"]
    if meta.get("residual"):
        info["kind"] = "residual-rl"
        info["residual"] = meta["residual"]
    return info


def load_policy(spec: str):
    """(policy, info) for a ``--policy`` value: a built-in name or a ``PATH.zip`` SB3 model
    (``info`` from :func:`describe_policy`)."""
    info = describe_policy(spec)
    if spec in BUILTIN:
        return load_builtin_policy(spec), info
    try:
        import stable_baselines3 as sb3
    except ImportError as exc:
        raise PolicySpecError(f"{spec}: loading an SB3 model needs stable-baselines3 (pip install '.[rl]')") from exc
    import torch

    # Small MLPs run fastest on one thread: on this 2-core machine a batch-of-10 predict took
    # 0.9 ms with 1 thread against 19.6 ms with 2 (thread contention).
    torch.set_num_threads(1)
    model = getattr(sb3, info["algorithm"]).load(str(spec), device="cpu")
    if info["kind"] == "residual-rl":
        from .residual import ResidualPolicy

        r = info["residual"]
        return ResidualPolicy(load_builtin_policy(r["base"]), model, r["bound"], name=info["label"]), info
    return model, info
