"""iLQR-MPC on the identified model beside P3, on the paper scenario (``UnderwaterArm-v0``).

Runs one episode (seed 0, 10 s at 1 kHz, disturbance, water, 15 → 35 °C) of
``MPC.paper()``, ``ComputedTorque.paper()`` and P3 (``ModelCompensatedRBFSMC.paper()``) through
the Gymnasium env with SB3-style ``predict``, and plots the tracking error beside each other.

Usage: ``python examples/mpc_paper.py [--out docs/figures/mpc_vs_p3.png] [--steps 10000]``.
"""

from __future__ import annotations

import argparse
import os

import gymnasium as gym
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import underwater_arm as ua  # noqa: E402,F401  (registers the envs)
from underwater_arm.evaluation import evaluate  # noqa: E402
from underwater_arm.policies import MPC, ComputedTorque, ModelCompensatedRBFSMC  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    p.add_argument("--out", default=os.path.join(here, "docs", "figures", "mpc_vs_p3.png"))
    p.add_argument("--steps", type=int, default=10000)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args(argv)
    runs = {}
    for label, pol in (("P3 RBF-SMC + identified model", ModelCompensatedRBFSMC.paper()),
                       ("computed torque (identified model)", ComputedTorque.paper()),
                       ("iLQR-MPC (identified model)", MPC.paper())):
        env = gym.make("UnderwaterArm-v0")
        r = evaluate(pol, env=env, seeds=[a.seed], record=True, max_steps=a.steps)[0]
        env.close()
        st = getattr(pol, "solve_time", None)
        runs[label] = (r, st)
        extra = f", CPU time per step mean {st['mean_s'] * 1e6:.0f} µs, max {st['max_s'] * 1e6:.0f} µs" if st else ""
        print(f"{label}: RMS {r['rms_error']:.3e} rad, max {r['max_error']:.3e} rad{extra}")

    dt = 1e-3
    fig, ax = plt.subplots(2, 1, figsize=(9, 7.5), gridspec_kw={"height_ratios": [3, 2]})
    colours = ("tab:blue", "tab:green", "tab:red")
    for (label, (r, st)), c in zip(runs.items(), colours):
        e = np.abs(np.asarray(r["errors"]))
        t = np.arange(1, len(e) + 1) * dt
        # max over joints of |e|, as a 20 ms moving maximum for readability
        m = e.max(axis=1)
        w = 20
        mm = np.array([m[max(0, k - w):k + 1].max() for k in range(0, len(m), w)])
        ax[0].semilogy(t[::w], mm, color=c, lw=1.0, label=f"{label}: RMS {r['rms_error']:.2e} rad")
    ax[0].set_xlabel("time (s)")
    ax[0].set_ylabel("max over joints |e| (rad), 20 ms max")
    ax[0].set_title(f"UnderwaterArm-v0 (paper scenario), seed {a.seed}")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[0].grid(True, which="both", alpha=0.3)
    width = 0.27
    x = np.arange(6)
    for k, ((label, (r, st)), c) in enumerate(zip(runs.items(), colours)):
        ax[1].bar(x + (k - 1) * width, np.asarray(r["rms_error_joint"]) * 1e6, width, color=c, label=label)
    ax[1].set_xticks(x, [f"joint {i + 1}" for i in range(6)])
    ax[1].set_ylabel("RMS error (µrad)")
    mpc_st = runs["iLQR-MPC (identified model)"][1]
    ax[1].set_title(f"per joint; MPC CPU time per 1 ms step: mean {mpc_st['mean_s'] * 1e6:.0f} µs, max {mpc_st['max_s'] * 1e6:.0f} µs", fontsize=9)
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    tmp = a.out + ".tmp.png"
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, a.out)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
