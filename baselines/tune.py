"""Tune the three reference controllers with one procedure and the same budget each.

Procedure (documented in baselines/README.md):

- training set: ``--episodes`` random tracking trajectories
  (``identification.random_tracking_trajectory(s)``, s = 1000, 1001, …; peak speed ≤ 1.4 rad/s
  like the paper's) on the paper arm in water with the paper's disturbance and 15 → 35 °C
  ramp, physics seeds s as well. Disjoint from every evaluation episode (paper trajectory,
  seeds 0–99). The paper's tracking trajectory is never used.
- search: seeded random search in log space, multipliers in [1/3, 3] on each tuned gain
  around the docs/model.md §11 defaults; candidate 0 is the defaults; ``--budget`` candidates
  per controller (the same for all three).
- objective: mean RMS tracking error over the training set (rad); a candidate is rejected
  if an episode diverges, if more than 1 % of its steps saturate, or if its mean chattering
  index exceeds the defaults' by more than 5 % (tuning buys accuracy, not rougher torque;
  this also keeps out the period-2 chatter hazard of docs/model.md §11).
- P3 uses the identified model of ``python -m underwater_arm.identification`` (saved next
  to the gains as ``p3_identified_model.toml``), never the true one.

Usage: ``python baselines/tune.py [--budget 24] [--episodes 4] [--steps 10000] [--seed 0]``
writes ``p1_pid.toml``, ``p2_rbf_smc.toml``, ``p3_model_compensated_rbf_smc.toml``,
``p3_identified_model.toml`` and ``tuning_log.json`` into this directory (atomically).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np
from tqdm.auto import tqdm

from underwater_arm import ArmModel
from underwater_arm.identification import paper_identified_model, random_tracking_trajectory
from underwater_arm.policies import MPC, PID, RBFSMC, ComputedTorque, ModelCompensatedRBFSMC

HERE = os.path.dirname(os.path.abspath(__file__))
TRAIN_SEED0 = 1000

#: Tuned gains per controller: vector gains are scaled as a whole by one multiplier each.
SPACES = {
    "pid": ["k_pp", "k_pv", "k_iv"],
    "rbf_smc": ["c", "eta", "phi", "gamma1"],
    "model_compensated_rbf_smc": ["c", "eta", "phi", "gamma1"],
    "computed_torque": ["k_p", "k_d", "k_i"],
    "mpc": ["bandwidth", "velocity_weight", "observer_time_constant"],
}
#: Gains files of the model-based controllers (they load the same identified model as P3).
MODEL_BASED_FILES = {"computed_torque": "computed_torque.toml", "mpc": "mpc.toml"}


def _scaled(defaults: dict, keys: list[str], mult: np.ndarray) -> dict:
    out = {}
    for k, m in zip(keys, mult):
        v = defaults[k]
        out[k] = [x * float(m) for x in v] if isinstance(v, list) else v * float(m)
    return out


def _score(policy, trajs, steps):
    rms, chat, sat, div = [], [], [], False
    for s, tr in trajs:
        r = policy.run_episodes([s], trajectory=tr, steps=steps, record=False)[0]
        div |= r["diverged"] is not None
        rms.append(r["rms_error"])
        chat.append(float(np.mean(r["chattering"])))
        sat.append(r["saturation_fraction"])
    return float(np.mean(rms)), float(np.mean(chat)), float(np.max(sat)), div


def tune(make, kind: str, budget: int, trajs, steps: int, seed: int):
    rng = np.random.default_rng(seed)
    keys = SPACES[kind]
    defaults = make(None).gains
    log = []
    best = None
    ref_chat = None
    for i in tqdm(range(budget), desc=f"tune {kind}", unit="cand"):
        mult = np.ones(len(keys)) if i == 0 else np.exp(rng.uniform(np.log(1 / 3), np.log(3), len(keys)))
        gains = _scaled(defaults, keys, mult)
        try:
            pol = make(gains)
        except ValueError as e:  # invalid combination
            log.append({"multipliers": mult.tolist(), "rejected": str(e)})
            continue
        rms, chat, sat, div = _score(pol, trajs, steps)
        if i == 0:
            ref_chat = chat
        ok = (not div) and sat <= 0.01 and chat <= 1.05 * ref_chat
        log.append({"multipliers": dict(zip(keys, mult.tolist())), "rms_error": rms, "chattering": chat, "saturation": sat, "diverged": div, "accepted": ok})
        if ok and (best is None or rms < best[0]):
            best = (rms, gains, pol)
    return best, log


def _write(path: str, text: str) -> None:
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, path)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--budget", type=int, default=24, help="candidates per controller (same for all)")
    p.add_argument("--episodes", type=int, default=4, help="training trajectories")
    p.add_argument("--steps", type=int, default=10000, help="steps per training episode (1 ms each)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random search")
    p.add_argument("--out", default=HERE, help="output directory")
    p.add_argument("--controllers", nargs="+", default=list(SPACES), choices=list(SPACES),
                   help="controllers to tune (default: all); the log keeps the others' entries")
    a = p.parse_args(argv)
    trajs = [(TRAIN_SEED0 + k, random_tracking_trajectory(TRAIN_SEED0 + k)) for k in range(a.episodes)]
    ident_path = os.path.join(a.out, "p3_identified_model.toml")
    if "model_compensated_rbf_smc" not in a.controllers and os.path.exists(ident_path):
        # Tuning only the model-based controllers: they use the model P3 ships with.
        from underwater_arm.identification import IdentifiedModel

        ident = IdentifiedModel.load(ident_path)
    else:
        ident = paper_identified_model()
        ident.save(ident_path)
    makers = {
        "pid": (lambda g: PID(gains=g), "p1_pid.toml", PID),
        "rbf_smc": (lambda g: RBFSMC(gains=g), "p2_rbf_smc.toml", RBFSMC),
        "model_compensated_rbf_smc": (lambda g: ModelCompensatedRBFSMC(gains=g, identified_model=ident), "p3_model_compensated_rbf_smc.toml", ModelCompensatedRBFSMC),
        "computed_torque": (lambda g: ComputedTorque(gains=g, identified_model=ident), MODEL_BASED_FILES["computed_torque"], ComputedTorque),
        "mpc": (lambda g: MPC(gains=g, identified_model=ident), MODEL_BASED_FILES["mpc"], MPC),
    }
    report = {"budget": a.budget, "episodes": a.episodes, "steps": a.steps, "seed": a.seed, "train_seeds": [s for s, _ in trajs], "controllers": {}}
    log_path = os.path.join(a.out, "tuning_log.json")
    if set(a.controllers) != set(SPACES) and os.path.exists(log_path):
        with open(log_path, encoding="utf-8") as f:
            old = json.load(f)
        if all(old.get(k) == report[k] for k in ("budget", "episodes", "steps", "seed", "train_seeds")):
            report["controllers"] = old.get("controllers", {})
    for kind, (make, fname, _cls) in makers.items():
        if kind not in a.controllers:
            continue
        best, log = tune(make, kind, a.budget, trajs, a.steps, a.seed)
        rms, gains, pol = best
        header = (f"# Tuned by baselines/tune.py (random search, budget {a.budget}, {a.episodes} training trajectories "
                  f"seeds {trajs[0][0]}..{trajs[-1][0]}, {a.steps} steps, search seed {a.seed}).\n"
                  f"# Training objective (mean RMS error): {rms:.6g} rad; defaults: {log[0]['rms_error']:.6g} rad.\n"
                  f'controller = "{kind}"\n')
        if kind in ("model_compensated_rbf_smc", *MODEL_BASED_FILES):
            header += 'identified_model = "p3_identified_model.toml"\n'
        body = "".join(line + "\n" for line in pol._core.gains_toml.splitlines())
        _write(os.path.join(a.out, fname), header + body)
        report["controllers"][kind] = {"best_rms_error": rms, "default_rms_error": log[0]["rms_error"], "log": log}
        print(f"{kind}: training RMS {log[0]['rms_error']:.3e} (defaults) -> {rms:.3e} rad")
    _write(log_path, json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
