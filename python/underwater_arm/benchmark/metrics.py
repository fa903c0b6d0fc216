"""Benchmark metrics of protocol v1 (docs/benchmark.md, "Metrics").

Per episode, from the per-step ``info["tracking_error"]`` e = q_d − q (rad, docs/model.md §1) and
``info["tau"]`` (applied torque after clipping to ±τ_max, N·m, docs/model.md §7):

* ``rms_error`` / ``rms_error_per_joint``: sqrt(mean e²) over all steps (and joints), rad;
* ``max_error`` / ``max_error_per_joint``: max |e|, rad;
* ``rms_torque`` / ``rms_torque_per_joint``: sqrt(mean τ²), N·m;
* ``chattering_index``: per joint, the population standard deviation of the per-step torque
  change Δτ_k = τ_k − τ_{k−1} (N·m); ``chattering_index_normalized`` is the mean over joints of
  that value divided by τ_max (dimensionless);
* ``saturation_fraction`` / ``saturation_fraction_per_joint``: share of (step, joint) samples
  with |τ| ≥ τ_max (1 − 1e−9);
* ``terminated``: the episode ended by termination (divergence or joint-limit violation), a
  *failure*.

Across episodes (:func:`aggregate`): means of the scalars, worst values, the CVaR of the
per-episode RMS and max errors at tail fraction α = :data:`CVAR_ALPHA`, the failure count and
the primary score (:func:`primary_score`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

#: Tail fraction α of the CVaR: the mean of the worst ⌈α·N⌉ of N episodes.
CVAR_ALPHA = 0.2
#: Per-episode error (rad) that a failed (terminated) episode counts as in the primary score.
FAILURE_ERROR = math.pi
#: Relative tolerance of "at the torque limit" for the saturation fraction.
SATURATION_RTOL = 1e-9


def _as_2d(name: str, x, n: int | None = None) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim != 2 or a.shape[0] == 0:
        raise ValueError(f"{name} must be a non-empty (steps, dof) array, got shape {a.shape}")
    if n is not None and a.shape[1] != n:
        raise ValueError(f"{name} must have {n} columns (one per joint), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} holds NaN or inf")
    return a


def cvar(values: Sequence[float], alpha: float = CVAR_ALPHA) -> float:
    """Conditional value at risk of a loss sample: the mean of its worst ⌈α·N⌉ values.

    α ∈ (0, 1]; α = 1 gives the mean, α → 0 the maximum. For N = 10 and α = 0.2 it is the mean
    of the two largest values.
    """
    v = np.asarray(values, dtype=float).ravel()
    if v.size == 0:
        raise ValueError("cvar needs at least one value")
    if not (0.0 < alpha <= 1.0):
        raise ValueError(f"alpha must be in (0, 1], got {alpha}")
    k = max(1, math.ceil(alpha * v.size - 1e-12))
    worst = np.sort(v)[::-1][:k]
    return float(np.mean(worst))


def chattering_index(tau) -> np.ndarray:
    """Per joint, std of the per-step torque change Δτ_k = τ_k − τ_{k−1} (N·m); 0 for one step."""
    t = _as_2d("tau", tau)
    if t.shape[0] < 2:
        return np.zeros(t.shape[1])
    return np.std(np.diff(t, axis=0), axis=0)


def episode_metrics(tracking_error, tau, tau_max, *, terminated: bool = False,
                    truncated: bool = True) -> dict:
    """Metrics of one episode from its per-step errors (steps × dof, rad) and applied torques
    (steps × dof, N·m), with torque limits ``tau_max`` (dof, N·m). Returns plain floats/lists
    (JSON-ready)."""
    tm = np.asarray(tau_max, dtype=float).ravel()
    e = _as_2d("tracking_error", tracking_error, tm.size)
    t = _as_2d("tau", tau, tm.size)
    if e.shape != t.shape:
        raise ValueError(f"tracking_error {e.shape} and tau {t.shape} must have the same shape")
    if not np.all(tm > 0):
        raise ValueError(f"tau_max must be positive, got {tm}")
    ae = np.abs(e)
    ci = chattering_index(t)
    sat = np.abs(t) >= tm * (1.0 - SATURATION_RTOL)
    return {
        "steps": int(e.shape[0]),
        "terminated": bool(terminated),
        "truncated": bool(truncated),
        "rms_error": float(np.sqrt(np.mean(e * e))),
        "rms_error_per_joint": np.sqrt(np.mean(e * e, axis=0)).tolist(),
        "max_error": float(ae.max()),
        "max_error_per_joint": ae.max(axis=0).tolist(),
        "rms_torque": float(np.sqrt(np.mean(t * t))),
        "rms_torque_per_joint": np.sqrt(np.mean(t * t, axis=0)).tolist(),
        "chattering_index": ci.tolist(),
        "chattering_index_normalized": float(np.mean(ci / tm)),
        "saturation_fraction": float(np.mean(sat)),
        "saturation_fraction_per_joint": np.mean(sat, axis=0).tolist(),
    }


def score_errors(episodes: Sequence[dict]) -> list[float]:
    """Per-episode error that enters the score: ``rms_error``, or :data:`FAILURE_ERROR` for a
    failed (terminated) episode."""
    return [FAILURE_ERROR if ep["terminated"] else float(ep["rms_error"]) for ep in episodes]


def primary_score(episodes: Sequence[dict], alpha: float = CVAR_ALPHA) -> float:
    """The primary score of protocol v1 (lower is better), in milliradians:
    1000 · CVaR_α of the per-episode overall RMS tracking error, a failed episode counting as
    π rad."""
    return 1000.0 * cvar(score_errors(episodes), alpha)


_SCALARS = ("rms_error", "max_error", "rms_torque", "chattering_index_normalized",
            "saturation_fraction")
_VECTORS = ("rms_error_per_joint", "max_error_per_joint", "rms_torque_per_joint",
            "chattering_index", "saturation_fraction_per_joint")


def aggregate(episodes: Sequence[dict], alpha: float = CVAR_ALPHA) -> dict:
    """Aggregate per-episode metrics over a suite: ``mean_*`` of every scalar and per-joint
    vector, ``worst_rms_error`` / ``worst_max_error`` (max over episodes), ``cvar_rms_error`` /
    ``cvar_max_error`` (CVaR_α, failures counted as π rad), ``failures`` (terminated episodes),
    ``episodes``, ``cvar_alpha`` and ``score`` (:func:`primary_score`)."""
    if len(episodes) == 0:
        raise ValueError("aggregate needs at least one episode")
    out: dict = {"episodes": len(episodes), "cvar_alpha": alpha}
    for k in _SCALARS:
        out[f"mean_{k}"] = float(np.mean([ep[k] for ep in episodes]))
    for k in _VECTORS:
        out[f"mean_{k}"] = np.mean([ep[k] for ep in episodes], axis=0).tolist()
    out["worst_rms_error"] = float(max(ep["rms_error"] for ep in episodes))
    out["worst_max_error"] = float(max(ep["max_error"] for ep in episodes))
    out["cvar_rms_error"] = cvar(score_errors(episodes), alpha)
    out["cvar_max_error"] = cvar(
        [FAILURE_ERROR if ep["terminated"] else ep["max_error"] for ep in episodes], alpha)
    out["failures"] = int(sum(bool(ep["terminated"]) for ep in episodes))
    out["score"] = primary_score(episodes, alpha)
    return out
