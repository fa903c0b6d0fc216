#!/usr/bin/env python3
"""Train an RL entry of the benchmark with stable-baselines3 (docs/benchmark.md, "RL entries").

    python baselines/rl/train.py --config baselines/rl/configs/sac.toml [--steps N] [--seed S]
                                 [--out baselines/rl/models] [--tensorboard runs/] [--no-progress]

Hyperparameters, the training scenario and the budget live in the TOML file
(``configs/{ppo,sac,td3,residual_sac}.toml``). The model is saved small (policy and optimiser,
no replay buffer) as ``<out>/<stem>.zip`` with the metadata sidecar ``<stem>.json`` that
``uwarm evaluate --policy <out>/<stem>.zip`` reads: the algorithm, the residual base and bound,
the hyperparameters and the training budget (env steps, wall time, machine, seeds). Training
seeds must lie outside the evaluation range [900000000, 901000000); the script refuses others.
Then score it with ``uwarm evaluate --policy <out>/<stem>.zip --suite v1/paper --entry``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
import tomllib
from pathlib import Path

ALGORITHMS = ("PPO", "SAC", "TD3")
OFF_POLICY = ("SAC", "TD3")
_TOP = {"name", "algorithm", "env", "train", "hyperparameters", "residual"}
_TRAIN = {"total_timesteps", "seed", "n_envs", "action_noise_sigma"}


class ConfigError(ValueError):
    """A training config names an unknown field or has a bad value (the message names it)."""


def load_config(path: "str | Path") -> dict:
    """Read and check a training config (TOML)."""
    from underwater_arm.benchmark.suites import is_reserved_seed

    path = Path(path)
    try:
        cfg = tomllib.loads(path.read_text("utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from exc
    unknown = set(cfg) - _TOP
    if unknown:
        raise ConfigError(f"{path}: unknown top-level field(s) {sorted(unknown)}; expected {sorted(_TOP)}")
    for k in ("name", "algorithm", "env", "train", "hyperparameters"):
        if k not in cfg:
            raise ConfigError(f"{path}: missing field '{k}'")
    if cfg["algorithm"] not in ALGORITHMS:
        raise ConfigError(f"{path}: field 'algorithm' must be one of {list(ALGORITHMS)}, got {cfg['algorithm']!r}")
    if not isinstance(cfg["env"].get("id"), str):
        raise ConfigError(f"{path}: field 'env.id' must be a Gymnasium id string")
    tr = cfg["train"]
    unknown = set(tr) - _TRAIN
    if unknown:
        raise ConfigError(f"{path}: unknown field(s) train.{sorted(unknown)}; expected {sorted(_TRAIN)}")
    steps = tr.get("total_timesteps")
    if not isinstance(steps, int) or steps < 1:
        raise ConfigError(f"{path}: field 'train.total_timesteps' must be a positive integer, got {steps!r}")
    seed = tr.get("seed", 0)
    if not isinstance(seed, int) or seed < 0 or is_reserved_seed(seed):
        raise ConfigError(f"{path}: field 'train.seed' must be an integer ≥ 0 outside the evaluation range "
                          f"[900000000, 901000000), got {seed!r}")
    if "policy" not in cfg["hyperparameters"]:
        raise ConfigError(f"{path}: missing field 'hyperparameters.policy'")
    if "residual" in cfg:
        from underwater_arm.benchmark.loading import BUILTIN

        r = cfg["residual"]
        if r.get("base") not in BUILTIN:
            raise ConfigError(f"{path}: field 'residual.base' must be one of {sorted(BUILTIN)}, got {r.get('base')!r}")
        b = r.get("bound")
        if not isinstance(b, (int, float)) or not 0 < b <= 2:
            raise ConfigError(f"{path}: field 'residual.bound' must be in (0, 2], got {b!r}")
        if cfg["algorithm"] not in OFF_POLICY:
            raise ConfigError(f"{path}: a residual agent must use SAC or TD3, got {cfg['algorithm']}")
    return cfg


def make_env(cfg: dict):
    """The training env: ``gymnasium.make(env.id, **env.kwargs)``, wrapped by the residual
    wrapper when the config has a [residual] table."""
    import gymnasium as gym

    import underwater_arm  # noqa: F401  (registers the environments)

    env_id = cfg["env"]["id"]
    if env_id not in gym.registry:
        ours = sorted(k for k in gym.registry if "UnderwaterArm" in k)
        raise ConfigError(f"env.id {env_id!r} is not registered; registered UnderwaterArm ids: {ours}")
    env = gym.make(env_id, **cfg["env"].get("kwargs", {}))
    if "residual" in cfg:
        from underwater_arm.benchmark.loading import load_builtin_policy
        from underwater_arm.benchmark.residual import ResidualActionWrapper

        env = ResidualActionWrapper(env, load_builtin_policy(cfg["residual"]["base"]), cfg["residual"]["bound"])
    return env


def build_model(cfg: dict, env, tensorboard: str | None = None, seed: int | None = None):
    """The SB3 model of ``cfg`` on ``env`` (hyperparameters passed through unchanged)."""
    import numpy as np
    import stable_baselines3 as sb3

    hp = dict(cfg["hyperparameters"])
    policy = hp.pop("policy")
    algo = cfg["algorithm"]
    if algo == "TD3" and "action_noise_sigma" in cfg["train"]:
        from stable_baselines3.common.noise import NormalActionNoise

        n = env.action_space.shape[0]
        hp["action_noise"] = NormalActionNoise(np.zeros(n), np.full(n, float(cfg["train"]["action_noise_sigma"])))
    s = cfg["train"].get("seed", 0) if seed is None else seed
    return getattr(sb3, algo)(policy, env, seed=s, tensorboard_log=tensorboard, device="cpu", verbose=0, **hp)


def progress_callback(total: int):
    """A tqdm progress bar over env steps, as an SB3 callback."""
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm.auto import tqdm

    class Tqdm(BaseCallback):
        def _on_training_start(self):
            self.bar = tqdm(total=total, unit="step", unit_scale=True, desc="train")

        def _on_step(self):
            self.bar.update(self.training_env.num_envs)
            return True

        def _on_training_end(self):
            self.bar.close()

    return Tqdm()


def sidecar(cfg: dict, model_path: Path, *, env_steps: int, wall_time_s: float, seed: int) -> dict:
    """The metadata written beside the model (read by ``uwarm evaluate``)."""
    import stable_baselines3
    import torch

    from underwater_arm.benchmark.loading import SIDECAR_FORMAT
    from underwater_arm.benchmark.results import git_commit, machine_info, package_version, utc_now

    data = model_path.read_bytes()
    return {
        "format": SIDECAR_FORMAT, "name": cfg["name"], "algorithm": cfg["algorithm"],
        "env_id": cfg["env"]["id"], "env_kwargs": cfg["env"].get("kwargs", {}),
        "residual": cfg.get("residual"), "hyperparameters": cfg["hyperparameters"], "train": cfg["train"],
        "training_budget": {"env_steps": int(env_steps), "wall_time_s": round(float(wall_time_s), 3),
                            "machine": machine_info(), "seeds": [int(seed)]},
        "model_file": model_path.name, "model_bytes": len(data), "model_sha256": hashlib.sha256(data).hexdigest(),
        "package_version": package_version(), "git_commit": git_commit(Path(__file__).parent),
        "stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__, "trained_at": utc_now(),
    }


def save(model, cfg: dict, out: Path, stem: str, *, wall_time_s: float, seed: int) -> tuple[Path, Path]:
    """Save the model without its replay buffer, then its sidecar (both atomically)."""
    import io

    from underwater_arm.benchmark.results import atomic_write_bytes, atomic_write_json

    out.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    model.save(buf, exclude=["replay_buffer", "rollout_buffer", "_last_obs", "_last_original_obs", "ep_info_buffer",
                             "ep_success_buffer", "tensorboard_log", "action_noise"])
    zpath = atomic_write_bytes(out / f"{stem}.zip", buf.getvalue())
    meta = sidecar(cfg, zpath, env_steps=model.num_timesteps, wall_time_s=wall_time_s, seed=seed)
    return zpath, atomic_write_json(out / f"{stem}.json", meta)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Train an SB3 agent for the underwater-arm benchmark.")
    ap.add_argument("--config", type=Path, required=True, help="TOML config (baselines/rl/configs/*.toml)")
    ap.add_argument("--steps", type=int, help="override train.total_timesteps")
    ap.add_argument("--seed", type=int, help="override train.seed (outside [900000000, 901000000))")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "models")
    ap.add_argument("--stem", help="file stem of the saved model (default: the config's stem)")
    ap.add_argument("--tensorboard", help="TensorBoard log directory (off by default)")
    ap.add_argument("--threads", type=int, default=1,
                    help="torch threads (default 1: fastest for 64×64 MLPs on a small machine)")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    try:
        cfg = load_config(args.config)
        if args.steps is not None:
            if args.steps < 1:
                raise ConfigError(f"--steps must be positive, got {args.steps}")
            cfg["train"]["total_timesteps"] = args.steps
        if args.seed is not None:
            cfg["train"]["seed"] = args.seed
            from underwater_arm.benchmark.suites import is_reserved_seed

            if args.seed < 0 or is_reserved_seed(args.seed):
                raise ConfigError(f"--seed {args.seed} is negative or in the evaluation range [900000000, 901000000)")
        env = make_env(cfg)
    except ConfigError as exc:
        print(f"train.py: {exc}", file=sys.stderr)
        return 2
    import torch

    torch.set_num_threads(max(1, args.threads))
    seed = cfg["train"].get("seed", 0)
    model = build_model(cfg, env, args.tensorboard, seed)
    total = cfg["train"]["total_timesteps"]
    t0 = time.perf_counter()
    model.learn(total_timesteps=total, callback=None if args.no_progress else progress_callback(total),
                tb_log_name=args.stem or args.config.stem)
    wall = time.perf_counter() - t0
    zpath, jpath = save(model, cfg, args.out, args.stem or args.config.stem, wall_time_s=wall, seed=seed)
    print(f"model: {zpath} ({zpath.stat().st_size / 1024:.0f} kB), metadata: {jpath}")
    print(f"trained {model.num_timesteps} env steps in {wall / 60:.1f} min")
    print(f"score it: uwarm evaluate --policy {zpath} --suite v1/paper --entry")
    return 0


if __name__ == "__main__":
    sys.exit(main())
