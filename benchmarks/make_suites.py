#!/usr/bin/env python3
"""Generate the frozen evaluation suites of benchmark protocol v1 (run once; the output is
committed and must not be regenerated with other choices under the same version).

    python benchmarks/make_suites.py [--out python/underwater_arm/benchmark/suites/v1]

Every random draw comes from numpy's PCG64 seeded inside the reserved evaluation range
[900_000_000, 901_000_000) (docs/benchmark.md): suite k (paper 0, randomized 1, current 2)
uses generator seed 900_000_000 + 1000·k + 999 and episode (disturbance) seeds
900_000_000 + 1000·k + i, i = 0, 1, ... Training and tuning must use seeds outside the range.

Trajectories are eq. (29) with coefficients in rad/s (docs/model.md §9). The paper suite uses the
paper tracking trajectory (Table 2 × 2.5 deg/s, q_init = q_c, ω_f = 2π·0.1 rad/s). The
randomized suite draws A, B ~ κ·U(−8, 8) deg/s, κ ~ U(1.5, 2.5), q_init = q_c + U(−15°, 15°),
and keeps a draw only if peak |q̇_d| ≤ 1.4 rad/s, peak |q̈_d| ≤ 4 rad/s² and |q_d − q_c| ≤ 65°
on every joint over the episode (the paper trajectory's envelope: 1.36 rad/s).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

VERSION = "v1"
BASE = 900_000_000
DOF = 6
DURATION = 10.0
STEPS = 10_000
OMEGA_F = 2 * np.pi * 0.1
Q_C = np.deg2rad([0.0, 30.0, -60.0, -60.0, -90.0, 0.0])
DISTURBANCE = {"kind": "gaussian", "sigma": [5.0, 20.0, 15.0, 10.0, 8.0, 5.0]}
TEMPERATURE = {"kind": "linear", "start": 15.0, "end": 35.0, "duration": DURATION}
# Table 2 (deg/s), docs/model.md §9: rows A1..A5, then B1..B5.
TABLE2_A = [[6.456, -6.090, -6.960, -1.226, -2.516, -4.262],
            [-0.658, -3.999, 6.402, 7.399, -5.453, -6.304],
            [6.674, -4.390, 6.148, 7.696, 6.184, -1.603],
            [1.729, 6.192, 6.661, -6.111, 6.982, 6.552],
            [3.752, 0.274, 7.985, 3.605, 7.305, -3.889]]
TABLE2_B = [[6.857, -3.340, -1.701, -1.850, -7.570, 4.585],
            [6.914, 5.384, 5.473, -6.050, -7.808, -7.085],
            [3.448, 6.980, 0.288, 2.183, 4.043, -0.635],
            [-4.971, 7.308, -1.035, 3.577, 0.603, -6.837],
            [-6.934, -1.322, -6.248, -7.173, 3.457, 0.345]]
MAX_QD, MAX_QDD, MAX_DEV = 1.4, 4.0, np.deg2rad(65.0)


def fourier(a, b, q_init, w, t):
    """Eq. (29) and its derivatives at times t: (q, q̇, q̈), each (len(t), dof)."""
    a, b = np.asarray(a), np.asarray(b)
    j = np.arange(1, a.shape[0] + 1)[:, None]            # harmonics × 1
    wt = w * j[None, :, 0] * t[:, None]                   # T × harmonics
    s, c = np.sin(wt), np.cos(wt)
    wj = (w * j).T                                        # 1 × harmonics
    q = s @ (a / (w * j)) - c @ (b / (w * j)) + q_init
    qd = c @ a + s @ b
    qdd = (-s * wj) @ a + (c * wj) @ b
    return q, qd, qdd


def traj_dict(a, b, q_init):
    return {"a": np.asarray(a).tolist(), "b": np.asarray(b).tolist(),
            "q_init": np.asarray(q_init).tolist(), "base_frequency": float(OMEGA_F)}


def paper_trajectory():
    """Table 2 × 2.5 (deg/s → rad/s), q_init = q_c. The floats are taken from the installed
    core's ``FourierTrajectory.paper_tracking()`` (bit-identical to the environment's default
    reference) after checking them against Table 2 here."""
    import underwater_arm as ua

    a = np.deg2rad(np.array(TABLE2_A) * 2.5)
    b = np.deg2rad(np.array(TABLE2_B) * 2.5)
    core = ua.FourierTrajectory.paper_tracking()
    for mine, theirs in ((a, core.a), (b, core.b), (Q_C, core.q_init), (OMEGA_F, core.base_frequency)):
        if not np.allclose(mine, theirs, rtol=1e-12, atol=1e-12):
            raise SystemExit(f"the core's paper_tracking() differs from docs/model.md §9: {theirs} vs {mine}")
    return {"a": core.a.tolist(), "b": core.b.tolist(), "q_init": core.q_init.tolist(),
            "base_frequency": float(core.base_frequency)}


def random_trajectory(rng):
    t = np.linspace(0.0, DURATION, 2001)
    for _ in range(10_000):
        kappa = rng.uniform(1.5, 2.5)
        a = np.deg2rad(kappa * rng.uniform(-8.0, 8.0, size=(5, DOF)))
        b = np.deg2rad(kappa * rng.uniform(-8.0, 8.0, size=(5, DOF)))
        q_init = Q_C + np.deg2rad(rng.uniform(-15.0, 15.0, size=DOF))
        q, qd, qdd = fourier(a, b, q_init, OMEGA_F, t)
        if (np.abs(qd).max() <= MAX_QD and np.abs(qdd).max() <= MAX_QDD
                and np.abs(q - Q_C).max() <= MAX_DEV):
            return traj_dict(a, b, q_init)
    raise RuntimeError("no admissible random trajectory in 10 000 draws")


def nominal_model():
    return {"base": "paper", "mass_scale": [1.0] * DOF, "friction_scale": [1.0] * DOF,
            "drag_scale": 1.0, "added_mass_scale": 1.0, "current": [0.0, 0.0, 0.0]}


def episode(suite, i, seed, trajectory, model):
    return {"id": f"{suite}-{i:03d}", "seed": int(seed), "trajectory": trajectory,
            "duration": DURATION, "steps": STEPS, "model": model,
            "disturbance": DISTURBANCE, "temperature": TEMPERATURE}


def make_paper():
    k = 0
    eps = [episode("paper", i, BASE + 1000 * k + i, paper_trajectory(), nominal_model()) for i in range(10)]
    return {"description": "The paper's tracking trajectory (docs/model.md §9: Table 2 × 2.5, q_init = q_c, "
                           "10 s) on the nominal paper arm, paper disturbance, 15 → 35 °C; 10 disturbance seeds.",
            "episodes": eps}


def make_randomized():
    k = 1
    rng = np.random.default_rng(BASE + 1000 * k + 999)
    eps = []
    for i in range(20):
        tr = random_trajectory(rng)
        ang = rng.uniform(0.0, 2 * np.pi)
        speed = rng.uniform(0.0, 0.3)
        model = {"base": "paper",
                 "mass_scale": rng.uniform(0.9, 1.1, DOF).round(6).tolist(),
                 "friction_scale": rng.uniform(0.8, 1.2, DOF).round(6).tolist(),
                 "drag_scale": round(float(rng.uniform(0.8, 1.2)), 6),
                 "added_mass_scale": round(float(rng.uniform(0.8, 1.2)), 6),
                 "current": [round(speed * np.cos(ang), 6), round(speed * np.sin(ang), 6), 0.0]}
        eps.append(episode("randomized", i, BASE + 1000 * k + i, tr, model))
    return {"description": "Held-out random Fourier trajectories (eq. (29), A, B ~ κ·U(−8, 8) deg/s, "
                           "κ ~ U(1.5, 2.5)) and start poses (q_init = q_c + U(−15°, 15°)) under domain "
                           "randomisation: link masses/inertias ×U(0.9, 1.1), friction ×U(0.8, 1.2), "
                           "C_D and C_A ×U(0.8, 1.2), horizontal current U(0, 0.3) m/s; 20 episodes.",
            "episodes": eps}


def make_current():
    k = 2
    rng = np.random.default_rng(BASE + 1000 * k + 999)
    eps = []
    for i in range(10):
        ang = rng.uniform(0.0, 2 * np.pi)
        model = nominal_model()
        model["current"] = [round(1.0 * np.cos(ang), 6), round(1.0 * np.sin(ang), 6), 0.0]
        eps.append(episode("current", i, BASE + 1000 * k + i, paper_trajectory(), model))
    return {"description": "The paper's tracking trajectory in a strong uniform horizontal water current "
                           "of 1.0 m/s from a seeded direction, nominal arm, paper disturbance, "
                           "15 → 35 °C; 10 episodes.",
            "episodes": eps}


def write_atomic(path: Path, text: str):
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path,
                    default=Path(__file__).resolve().parents[1] / "python/underwater_arm/benchmark/suites" / VERSION)
    args = ap.parse_args(argv)
    for name, make in (("paper", make_paper), ("randomized", make_randomized), ("current", make_current)):
        d = make()
        doc = {"version": VERSION, "name": name, "description": d["description"], "env_id": "UnderwaterArm-v0",
               "generated_by": "benchmarks/make_suites.py", "reserved_seed_range": [BASE, BASE + 1_000_000],
               "episodes": d["episodes"]}
        write_atomic(args.out / f"{name}.json", json.dumps(doc, indent=1, ensure_ascii=False) + "\n")
        print(f"{args.out / (name + '.json')}: {len(d['episodes'])} episodes")


if __name__ == "__main__":
    sys.exit(main())
