"""Policies by name for ``uwarm evaluate --policy`` (docs/leaderboard.md, "Trust model"):

* ``pid``, ``rbf-smc``, ``rbf-smc-model``: the reference policies P1–P3 (:mod:`.builtin`);
* ``PATH.onnx`` with its sidecar ``PATH.onnx.json``: a submitted policy, run as data by ONNX
  Runtime (:mod:`.onnx_policy`); the leaderboard's submission format;
* ``PATH.zip``: a stable-baselines3 model. Loading one unpickles Python objects and so may run
  arbitrary code: it is refused unless the caller passes ``trust_code=True``
  (``--trust-code``). Its optional training sidecar ``PATH.json`` (written by
  ``baselines/rl/train.py``) names the algorithm, the residual base and bound, the training
  budget and the observation normalisation; without one the algorithm is read from the zip's
  metadata (JSON, nothing unpickled) and the result records what was assumed.

The leaderboard builder never calls this module.
"""

from __future__ import annotations

import json
from pathlib import Path

from .action_repeat import HeldActionPolicy, check_action_repeat, control_rate_hz
from .builtin import BUILTIN, BUILTIN_KIND, PolicySpecError, load_builtin_policy
from .export import SB3_ALGORITHMS, infer_algorithm, open_sb3_zip
from . import onnx_policy as _onnx

SIDECAR_FORMAT = "uwarm-sb3-model/1"


def sidecar_path(model_path: "str | Path") -> Path:
    """``model.zip`` → ``model.json`` (the training sidecar of an SB3 model)."""
    return Path(model_path).with_suffix(".json")


def read_sb3_sidecar(model_path: "str | Path", required: bool = True) -> dict | None:
    """The training sidecar of an SB3 model, checked: ``algorithm`` in :data:`SB3_ALGORITHMS`,
    an optional ``residual`` = {"base": built-in name, "bound": β}, an optional
    ``action_repeat``, ``observation_normalization`` or ``vecnormalize``. None if it is absent
    and not ``required``."""
    side = sidecar_path(model_path)
    if not side.is_file():
        if not required:
            return None
        raise PolicySpecError(f"{model_path}: no metadata sidecar {side}; write one with at least "
                              '{"algorithm": "PPO"} (or SAC, TD3); baselines/rl/train.py writes it')
    meta = _onnx.load_json_strict(side, "model sidecar")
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
        if isinstance(b, bool) or not isinstance(b, (int, float)) or not 0 < b <= 2:
            raise PolicySpecError(f"{side}: field 'residual/bound' must be a number in (0, 2], got {b!r}")
    if "action_repeat" in meta:
        try:
            check_action_repeat(meta["action_repeat"])
        except ValueError as exc:
            raise PolicySpecError(f"{side}: field {exc}") from None
    norm = meta.get("observation_normalization")
    if norm is not None:
        _onnx.check_sidecar({"format": _onnx.SIDECAR_FORMAT, "observation_normalization": norm, "action_repeat": 1,
                             "kind": "other"}, str(side))
    return meta


#: Backwards-compatible name.
read_sidecar = read_sb3_sidecar


def refusal(spec: str) -> str:
    stem = Path(spec).with_suffix(".onnx")
    return (f"refusing to load {spec}: a stable-baselines3 .zip holds pickled Python objects, and loading it can run "
            f"arbitrary code; score its ONNX export instead (uwarm export --policy {spec} --out {stem}, which reads "
            "the weights only), or pass --trust-code (trust_code=True) if you trust this file")


def describe_policy(spec: str, trust_code: bool = False) -> dict:
    """What a ``--policy`` value names, reading JSON only: {"spec", "label", "kind"} and, for a
    model, "algorithm", "training_budget", "residual", "action_repeat" (and "assumed": what was
    inferred for a .zip without a sidecar)."""
    if spec in BUILTIN:
        return {"spec": spec, "label": BUILTIN[spec][1], "kind": BUILTIN_KIND.get(spec, "classical")}
    p = Path(spec)
    if p.suffix not in (".zip", ".onnx"):
        raise PolicySpecError(f"--policy must be one of {sorted(BUILTIN)}, a PATH.onnx policy (with PATH.onnx.json) or "
                              f"a PATH.zip of a stable-baselines3 model, got {spec!r}")
    if not p.is_file():
        raise PolicySpecError(f"--policy {spec}: no such file")
    if p.suffix == ".onnx":
        return _onnx.describe_onnx(spec)
    if not trust_code:
        raise PolicySpecError(refusal(spec))
    meta = read_sb3_sidecar(p, required=False)
    info = {"spec": spec, "label": p.stem, "kind": "rl", "format": "sb3-zip"}
    if meta is None:
        _, data = open_sb3_zip(p)
        algo = infer_algorithm(data, spec)
        info["algorithm"] = algo
        info["assumed"] = {"sidecar": f"none ({sidecar_path(p).name} absent)", "algorithm": f"{algo} (from the zip's "
                           "metadata)", "action_repeat": 1, "observation_normalization": None, "residual": None}
        info["action_repeat"], info["control_rate_hz"] = 1, control_rate_hz(1)
        return info
    info["label"] = str(meta.get("name", p.stem))
    info["algorithm"] = meta["algorithm"]
    k = int(meta.get("action_repeat", 1))
    info["action_repeat"], info["control_rate_hz"] = k, control_rate_hz(k)
    if meta.get("training_budget"):
        info["training_budget"] = meta["training_budget"]
    if meta.get("residual"):
        info["kind"] = "residual-rl"
        info["residual"] = meta["residual"]
    return info


def sb3_load(path: "str | Path", algorithm: str):
    """SB3's own ``<Algorithm>.load`` (unpickles the file: trusted files only), on the CPU; a
    corrupt file gives one PolicySpecError line naming it."""
    try:
        import stable_baselines3 as sb3
    except ImportError as exc:
        raise PolicySpecError(f"{path}: loading an SB3 model needs stable-baselines3 (pip install '.[rl]')") from exc
    open_sb3_zip(path)           # a clear error for a corrupt or foreign zip
    try:
        return getattr(sb3, algorithm).load(str(path), device="cpu")
    except Exception as exc:
        raise PolicySpecError(f"{path}: stable-baselines3 cannot load it as {algorithm} "
                              f"({type(exc).__name__}: {str(exc).splitlines()[0][:200] if str(exc) else ''})") from None


class NormalizedSB3Policy:
    """An SB3 model behind VecNormalize's observation normalisation (trusted path)."""

    def __init__(self, model, normalization: dict, name: str = "sb3"):
        self.model, self.name = model, name
        self.norm = _onnx.normalization_tuple(normalization)   # the ONNX harness's formula

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        import numpy as np

        return self.model.predict(_onnx.normalize_obs(np.asarray(obs, dtype=np.float64), self.norm), deterministic=True)


def load_policy(spec: str, trust_code: bool = False):
    """(policy, info) for a ``--policy`` value (info from :func:`describe_policy`). A ``.zip``
    needs ``trust_code=True``."""
    info = describe_policy(spec, trust_code=trust_code)
    if spec in BUILTIN:
        return load_builtin_policy(spec), info
    if spec.endswith(".onnx"):
        return _onnx.load_onnx_policy(spec)
    import torch

    # Small MLPs run fastest on one thread: on this 2-core machine a batch-of-10 predict took
    # 0.9 ms with 1 thread against 19.6 ms with 2 (thread contention).
    torch.set_num_threads(1)
    model = sb3_load(spec, info["algorithm"])
    meta = read_sb3_sidecar(spec, required=False) or {}
    agent = model
    norm = meta.get("observation_normalization")
    if meta.get("vecnormalize"):
        import pickle

        from .export import normalization_from_vecnormalize

        vpath = Path(spec).parent / str(meta["vecnormalize"])
        with open(vpath, "rb") as f:       # trusted path: the caller passed trust_code
            norm = normalization_from_vecnormalize(pickle.load(f))
    if norm:
        agent = NormalizedSB3Policy(model, norm, name=info["label"])
    if info.get("action_repeat", 1) > 1:
        agent = HeldActionPolicy(agent, info["action_repeat"])
    if info["kind"] == "residual-rl":
        from .residual import ResidualPolicy

        r = info["residual"]
        return ResidualPolicy(load_builtin_policy(r["base"]), agent, r["bound"], name=info["label"]), info
    return agent, info


__all__ = ["BUILTIN", "PolicySpecError", "SB3_ALGORITHMS", "describe_policy", "load_builtin_policy", "load_policy",
           "read_sb3_sidecar", "read_sidecar", "sidecar_path"]
