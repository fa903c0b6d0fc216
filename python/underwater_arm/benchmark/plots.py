"""Figures of scored runs (docs/benchmark.md): the per-policy tracking-error plot written beside
each result file, and the comparison figure of several policies on one suite that
``uwarm benchmark`` writes. PNGs are written atomically.

Axis notation everywhere: t (s); e_j = q_d,j − q_j, the tracking error of joint j;
max_j |e_j|, the largest error over the joints at one instant. Linear axes are in mrad (plain
tick labels, no offset or exponent), log axes in rad.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .results import atomic_write_bytes, safe_name

#: Colours of the policies in the comparison figure (matplotlib's tab10 order).
_COLOURS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:gray"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path, dpi: int) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    _pyplot().close(fig)
    return atomic_write_bytes(path, buf.getvalue())


def _terminated_at(record: dict | None, dt_step: float) -> float | None:
    """The time (s) at which an episode terminated early, or None if it ran to its end."""
    if not record or not record.get("terminated"):
        return None
    return float(record.get("steps", 0)) * dt_step


def plot_tracking(path, traces: dict, title: str, dt: float, *, episodes: Sequence[dict] | None = None,
                  step_dt: float = 1e-3, duration: float | None = None) -> Path:
    """Tracking-error plot of one policy on one suite, written atomically as PNG.

    Top panels: e_j(t) (mrad) of each joint j in the suite's first episode ("episode 1 of N").
    Bottom panel: max_j |e_j|(t) of every episode, one coloured line per episode.

    ``traces``: {"first": (samples × dof) array, "envelope": list of (samples,) arrays, one per
    episode in suite order}; samples are ``dt`` seconds apart. ``episodes``: the episodes'
    result records (same order), used to name them and to mark a terminated episode with a
    vertical line at the time it terminated (``steps`` × ``step_dt``). ``duration``: the planned
    episode length (s), the extent of the time axis (default: the longest trace).
    """
    plt = _pyplot()
    first = np.asarray(traces["first"])
    envelopes = [np.asarray(e) for e in traces["envelope"]]
    records = list(episodes) if episodes is not None else [None] * len(envelopes)
    n, n_ep = first.shape[1], len(envelopes)
    fig, axes = plt.subplots(n + 1, 1, figsize=(8, 1.45 * (n + 1) + 0.9), sharex=True)
    t = np.arange(1, first.shape[0] + 1) * dt
    first_name = (records[0] or {}).get("id") if records else None
    for j in range(n):
        axes[j].plot(t, 1e3 * first[:, j], lw=0.8, color="tab:blue")
        axes[j].set_ylabel(f"$e_{{{j + 1}}}$ (mrad)")
        axes[j].grid(alpha=0.3)
    t_max = max([duration or 0.0] + [e.size * dt for e in envelopes] + [first.shape[0] * dt])
    t_end0 = _terminated_at(records[0] if records else None, step_dt)
    if t_end0 is not None:
        for ax in axes[:n]:
            ax.axvline(t_end0, color="k", ls="--", lw=0.9)
        right = t_end0 > 0.7 * t_max
        axes[0].annotate(f"terminated at t = {t_end0:.3f} s", (t_end0, 1.0), xycoords=("data", "axes fraction"),
                         xytext=(-4 if right else 4, -10), textcoords="offset points", fontsize=8,
                         ha="right" if right else "left")
    label0 = f"episode 1 of {n_ep}" + (f" ({first_name})" if first_name else "")
    axes[0].set_title(f"{title}\njoint panels: {label0}", fontsize=10)

    ax = axes[n]
    cmap = plt.get_cmap("tab10")
    ends: list[tuple[int, float]] = []
    for k, env in enumerate(envelopes):
        rec = records[k] if k < len(records) else None
        colour = cmap(k % 10)
        ax.plot(np.arange(1, env.size + 1) * dt, 1e3 * env, lw=0.6, alpha=0.8, color=colour)
        t_end = _terminated_at(rec, step_dt)
        if t_end is not None:
            ax.axvline(t_end, color=colour, ls="--", lw=0.9)
            ends.append((k + 1, t_end))
    if ends:
        if len(ends) <= 3:
            text = "; ".join(f"episode {k} terminated at t = {te:.3f} s" for k, te in ends)
        else:
            lo, hi = min(te for _, te in ends), max(te for _, te in ends)
            span = f"t = {lo:.3f} s" if hi - lo < 5e-4 else f"t = {lo:.3f}–{hi:.3f} s"
            text = f"{len(ends)} of {n_ep} episodes terminated, at {span} (dashed lines)"
        ax.text(0.99, 0.95, text, transform=ax.transAxes, ha="right", va="top", fontsize=7,
                bbox={"boxstyle": "round", "fc": "white", "ec": "0.7", "alpha": 0.9})
    ax.set_ylabel(r"$\max_j |e_j|$ (mrad)")
    ax.set_xlabel("t (s)")
    ax.set_xlim(0.0, t_max)
    for a in axes:
        a.ticklabel_format(axis="y", style="plain", useOffset=False)
    ax.grid(alpha=0.3)
    ax.set_title(f"largest joint error, one coloured line per episode ({n_ep} episode{'s' if n_ep != 1 else ''}; "
                 f"episode 1 in blue)", fontsize=8)
    fig.tight_layout()
    return _save(fig, path, dpi=80)


def plot_comparison(path, runs: Sequence[tuple[dict, dict[str, np.ndarray]]], *, dt: float,
                    title: str | None = None, step_dt: float = 1e-3) -> Path:
    """Comparison figure of several policies on one suite, written atomically as PNG.

    ``runs``: (result, traces) per policy, with ``result`` a result document (docs/benchmark.md)
    and ``traces`` its {episode id: (samples × dof) error trace}, samples ``dt`` seconds apart;
    a terminated episode is marked by a dashed line at ``steps`` × ``step_dt``.

    Top: per-joint RMS tracking error (mean over the episodes) as grouped bars, log scale.
    Bottom: max_j |e_j|(t) of each policy, the median over the episodes as a line and their
    range (min to max) as a band, log scale.
    """
    if not runs:
        raise ValueError("plot_comparison needs at least one (result, traces) pair")
    plt = _pyplot()
    fig, (ax_bar, ax_t) = plt.subplots(2, 1, figsize=(9, 7.6), gridspec_kw={"height_ratios": [1, 1.15]})
    dof = len(runs[0][0]["aggregate"]["mean_rms_error_per_joint"])
    width = 0.8 / len(runs)
    x = np.arange(dof)
    suite = runs[0][0]["suite"]["key"]
    n_eps = len(runs[0][0]["episodes"])
    for k, (res, traces) in enumerate(runs):
        colour = _COLOURS[k % len(_COLOURS)]
        name = res["policy"]["name"]
        agg = res["aggregate"]
        per_joint = np.asarray(agg["mean_rms_error_per_joint"], dtype=float)
        ax_bar.bar(x - 0.4 + width * (k + 0.5), per_joint, width, color=colour,
                   label=f"{name} (score {res['score']:.3g} mrad)")
        ids = [r["id"] for r in res["episodes"] if r["id"] in traces and np.asarray(traces[r["id"]]).shape[0]]
        if not ids:
            continue
        env = [np.abs(np.asarray(traces[i])).max(axis=1) for i in ids]
        length = max(e.size for e in env)
        stack = np.full((len(env), length), np.nan)
        for i, e in enumerate(env):
            stack[i, :e.size] = e
        t = np.arange(1, length + 1) * dt
        with np.errstate(all="ignore"):
            lo, med, hi = np.nanmin(stack, axis=0), np.nanmedian(stack, axis=0), np.nanmax(stack, axis=0)
        ax_t.fill_between(t, lo, hi, color=colour, alpha=0.2, lw=0)
        ax_t.plot(t, med, color=colour, lw=0.9)
        n_eps = len(env)
        for r in res["episodes"]:
            t_end = _terminated_at(r, step_dt)
            if t_end is not None:
                ax_t.axvline(t_end, color=colour, ls="--", lw=0.8)
    ax_bar.set_yscale("log")
    ax_bar.set_xticks(x, [f"joint {j + 1}" for j in range(dof)])
    ax_bar.set_ylabel(r"RMS of $e_j$ (rad)")
    ax_bar.set_title("per-joint RMS tracking error, mean over the episodes (log scale)", fontsize=10)
    ax_bar.grid(axis="y", which="both", alpha=0.3)
    ax_t.set_yscale("log")
    ax_t.set_xlabel("t (s)")
    ax_t.set_ylabel(r"$\max_j |e_j|$ (rad)")
    ax_t.set_title(f"largest joint error over time: median of the {n_eps} episodes, band from min to max (log scale)",
                   fontsize=10)
    ax_t.grid(which="both", alpha=0.3)
    handles, labels = ax_bar.get_legend_handles_labels()
    fig.suptitle(title or f"Reference controllers on {suite}", fontsize=12)
    fig.tight_layout(rect=(0, 0.035 * len(labels) + 0.01, 1, 1))
    fig.legend(handles, labels, loc="lower center", ncol=1, fontsize=9, frameon=False)
    return _save(fig, path, dpi=100)


def write_comparison(out, results: Sequence[dict[str, Any]]) -> Path:
    """Write ``<out>/comparison_<suite>.png``, the :func:`plot_comparison` of results returned by
    ``run_suite(..., keep_traces=True)`` (which hold their traces under ``"traces"`` and the
    traces' sample spacing under ``"trace_dt"``). Returns the path."""
    if not results:
        raise ValueError("write_comparison needs at least one result")
    suite = results[0]["suite"]["key"]
    dt = float(results[0].get("trace_dt") or 1e-2)
    step_dt = dt / float(results[0].get("trace_stride", 10))
    return plot_comparison(Path(out) / f"comparison_{safe_name(suite)}.png",
                           [(r, r.get("traces") or {}) for r in results], dt=dt, step_dt=step_dt)
