#!/usr/bin/env python3
"""Learning curves over training seeds and the shipped model of each agent (docs/rl.md).

    python baselines/rl/curves.py [--models baselines/rl/models] [--figures docs/figures] [STEM ...]

For each run directory ``<models>/<stem>/seed*/`` (written by train.py) it reads every seed's
``curve.json`` (held-out training-distribution episodes, seeds agent.HELDOUT_SEED + i, scored at
1 kHz), and writes

* ``<models>/<stem>_curves.csv`` and ``.json``: per evaluation point, the mean over seeds and a
  95 % percentile-bootstrap interval of the mean (rliable style; 10 000 resamples of the seeds,
  numpy only) of the held-out score and mean RMS error, against env steps and wall time;
* ``<figures>/rl_<stem>.png``: both curves (against env steps and against wall time);
* the shipped model ``<models>/<stem>.zip`` (+ ``.json`` sidecar, ``.vecnormalize.pkl``): the seed
  with the best final held-out score (training-distribution episodes only, never a suite); the
  sidecar lists every training seed and the total budget over seeds.
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


def bootstrap_ci(x: np.ndarray, n_boot: int = 10_000, level: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of the samples ``x`` (resampling with
    replacement)."""
    x = np.asarray(x, dtype=float)
    if x.size == 1:
        return float(x[0]), float(x[0])
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, x.size, size=(n_boot, x.size))].mean(axis=1)
    lo, hi = np.quantile(means, [(1 - level) / 2, 1 - (1 - level) / 2])
    return float(lo), float(hi)


def aggregate(curves: list[list[dict]]) -> list[dict]:
    """Align the seeds' curves on their evaluation points (by index: the env steps of point i
    agree between seeds of one config) and aggregate, at each point, the seeds that reached it
    (``n_seeds``: a seed stopped early by ``--max-minutes`` has a shorter curve)."""
    n = max(len(c) for c in curves)
    rows = []
    for i in range(n):
        pts = [c[i] for c in curves if len(c) > i]
        row = {"env_steps": int(np.mean([p["env_steps"] for p in pts])),
               "wall_time_s": float(np.mean([p["wall_time_s"] for p in pts])), "n_seeds": len(pts)}
        for key in ("score", "mean_rms_error", "failures"):
            v = np.array([p[key] for p in pts], dtype=float)
            lo, hi = bootstrap_ci(v)
            row[key] = float(v.mean())
            row[f"{key}_ci_low"], row[f"{key}_ci_high"] = lo, hi
        rows.append(row)
    return rows


def plot(rows: list[dict], per_seed: list[list[dict]], title: str, png: Path, reference: dict[str, float]):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, xkey, xlabel, scale in ((axes[0], "env_steps", "env steps (agent decisions)", 1.0),
                                    (axes[1], "wall_time_s", "wall time (min, 2-core machine, shared)", 60.0)):
        x = np.array([r[xkey] for r in rows]) / scale
        m = np.array([r["score"] for r in rows])
        lo = np.array([r["score_ci_low"] for r in rows])
        hi = np.array([r["score_ci_high"] for r in rows])
        for c in per_seed:
            ax.plot(np.array([p[xkey] for p in c]) / scale, [p["score"] for p in c], color="0.7", lw=0.8)
        ax.plot(x, m, color="C0", lw=2, label=f"mean over the seeds ({rows[0]['n_seeds']} at the start, "
                                               f"{rows[-1]['n_seeds']} at the end)")
        ax.fill_between(x, lo, hi, color="C0", alpha=0.25, label="95 % bootstrap CI")
        allv = np.concatenate([lo, hi] + [[p["score"] for p in c] for c in per_seed])
        ylo, yhi = float(allv.min()) / 1.3, float(allv.max()) * 1.3
        for i, (name, v) in enumerate(reference.items()):
            if ylo / 3 <= v <= yhi * 3:   # only the references in the curve's range
                ax.axhline(v, color=f"C{i + 1}", ls="--", lw=1, label=name)
                ylo, yhi = min(ylo, v / 1.3), max(yhi, v * 1.3)
        ax.set_yscale("log")
        ax.set_ylim(ylo, yhi)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("held-out score (1000·CVaR₀.₂ RMS error, mrad)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    plt.close(fig)


def reference_scores() -> dict[str, float]:
    """P1–P3 on the same held-out episodes (cached in baselines/rl/models/reference_heldout.json)."""
    path = HERE / "models" / "reference_heldout.json"
    if path.is_file():
        return json.loads(path.read_text("utf-8"))
    sys.path.insert(0, str(HERE))
    import agent
    from underwater_arm.benchmark.loading import load_builtin_policy
    from underwater_arm.benchmark.results import atomic_write_json

    out = {}
    for name, label in (("pid", "P1"), ("rbf-smc", "P2"), ("rbf-smc-model", "P3")):
        pol = load_builtin_policy(name)
        ev = agent.heldout_eval(lambda o: pol.predict(o, deterministic=True)[0], n_episodes=8, reset_fn=pol.reset)
        out[f"{label} (same episodes)"] = ev["score"]
    atomic_write_json(path, out)
    return out


def ship(stem: str, models: Path, seeds_dirs: list[Path], curves: list[list[dict]]) -> Path:
    """Copy the best seed's model (+ normalisation) to ``<models>/<stem>.*`` and write its sidecar
    with every training seed and the budget summed over the seeds."""
    from underwater_arm.benchmark.results import atomic_write_json

    finals = [c[-1]["score"] for c in curves]
    best = int(np.argmin(finals))
    src = seeds_dirs[best]
    meta = json.loads((src / "model.json").read_text("utf-8"))
    shutil.copyfile(src / "model.zip", models / f"{stem}.zip")
    norm = meta.get("normalization")
    if norm and norm.get("file"):
        shutil.copyfile(src / norm["file"], models / f"{stem}.vecnormalize.pkl")
        meta["normalization"]["file"] = f"{stem}.vecnormalize.pkl"
    metas = [json.loads((d / "model.json").read_text("utf-8")) for d in seeds_dirs]
    tb = meta["training_budget"]
    tb["seed"] = tb["seeds"][0]
    tb["seeds"] = [m["training_budget"]["seeds"][0] for m in metas]
    tb["env_steps_per_seed"] = [m["training_budget"]["env_steps"] for m in metas]
    tb["wall_time_s_per_seed"] = [m["training_budget"]["wall_time_s"] for m in metas]
    tb["selection"] = ("the seed with the best final score on held-out training-distribution episodes "
                       f"(seeds {800_000_000}+i); scores of all seeds: {finals}")
    meta["model_file"] = f"{stem}.zip"
    atomic_write_json(models / f"{stem}.json", meta)
    return models / f"{stem}.zip"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("stems", nargs="*", help="run names (default: every directory under --models)")
    ap.add_argument("--models", type=Path, default=HERE / "models")
    ap.add_argument("--figures", type=Path, default=ROOT / "docs" / "figures")
    ap.add_argument("--no-ship", action="store_true", help="only curves, do not copy the best seed")
    args = ap.parse_args(argv)
    from underwater_arm.benchmark.results import atomic_write_json

    stems = args.stems or sorted(p.name for p in args.models.iterdir() if p.is_dir() and any(p.glob("seed*/curve.json")))
    ref = reference_scores()
    for stem in stems:
        dirs = sorted(p for p in (args.models / stem).glob("seed*") if (p / "curve.json").is_file())
        if not dirs:
            print(f"curves.py: no finished seed under {args.models / stem}", file=sys.stderr)
            continue
        docs = [json.loads((d / "curve.json").read_text("utf-8")) for d in dirs]
        curves = [d["curve"] for d in docs]
        rows = aggregate(curves)
        atomic_write_json(args.models / f"{stem}_curves.json", {
            "config": docs[0]["config"], "seeds": [d["seed"] for d in docs], "aggregate": rows,
            "per_seed": {str(d["seed"]): d["curve"] for d in docs},
            "note": "held-out training-distribution episodes (UnderwaterArmRandom-v0, seeds 800000000+i) at 1 kHz; "
                    "mean over seeds and 95 % percentile bootstrap interval of the mean"})
        with open(args.models / f"{stem}_curves.csv", "w", newline="", encoding="utf-8") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        plot(rows, curves, f"{docs[0]['config']}: held-out score over {len(docs)} training seeds", args.figures
             / f"rl_{stem}.png", ref)
        if not args.no_ship:
            print(f"{stem}: shipped {ship(stem, args.models, dirs, curves)}")
        print(f"{stem}: final held-out score {rows[-1]['score']:.4g} [{rows[-1]['score_ci_low']:.4g}, "
              f"{rows[-1]['score_ci_high']:.4g}] over seeds {[d['seed'] for d in docs]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
