"""Figures of scored runs (underwater_arm.benchmark.plots): what the reader is told is on them.
The figures are drawn for real and inspected through matplotlib's objects before saving."""

from __future__ import annotations

import numpy as np
import pytest

from underwater_arm.benchmark import plots


@pytest.fixture
def figures(monkeypatch):
    """Capture each figure instead of only writing it (the PNG is still written)."""
    seen = []
    save = plots._save

    def keep(fig, path, dpi):
        seen.append(fig)
        return save(fig, path, dpi)

    monkeypatch.setattr(plots, "_save", keep)
    return seen


def record(i, steps, terminated):
    return {"id": f"ep-{i}", "steps": steps, "terminated": terminated, "truncated": not terminated}


def texts(fig):
    out = [t.get_text() for t in fig.texts]
    for ax in fig.axes:
        out += [ax.get_title(), ax.get_xlabel(), ax.get_ylabel()] + [t.get_text() for t in ax.texts]
    return " | ".join(out)


def test_tracking_plot_names_the_episode_and_marks_where_one_terminated(tmp_path, figures):
    rng = np.random.default_rng(0)
    first = rng.normal(0, 1e-3, (100, 6))          # 100 samples, 10 ms apart: a full 1 s episode
    short = np.abs(rng.normal(0, 1e-2, 50))        # the second episode stopped at 0.5 s
    recs = [record(0, 1000, False), record(1, 500, True), record(2, 1000, False)]
    path = plots.plot_tracking(tmp_path / "p.png", {"first": first, "envelope": [np.abs(first).max(1), short, np.abs(first).max(1)]},
                               "P0 on test", 0.01, episodes=recs, step_dt=1e-3, duration=1.0)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    (fig,) = figures
    t = texts(fig)
    assert "episode 1 of 3" in t and "ep-0" in t
    assert "episode 2 terminated at t = 0.500 s" in t
    assert "one coloured line per episode" in t
    bottom = fig.axes[-1]
    assert bottom.get_xlim() == (0.0, 1.0)
    vlines = [ln for ln in bottom.get_lines() if np.allclose(ln.get_xdata(), 0.5)]
    assert len(vlines) == 1, "a vertical line where episode 2 terminated"
    # the joint panels show the first episode, which ran to its end: no termination marked there
    assert all(not np.allclose(ln.get_xdata(), 0.5) for ax in fig.axes[:-1] for ln in ax.get_lines())
    assert [ax.get_ylabel() for ax in fig.axes[:6]] == [f"$e_{{{j}}}$ (mrad)" for j in range(1, 7)]
    # plotted in mrad, from the traces in rad
    assert np.allclose(fig.axes[0].get_lines()[0].get_ydata(), 1e3 * first[:, 0])


def fake_result(name, level, n_ep=3, fail=None):
    per_joint = [level * (j + 1) for j in range(6)]
    eps = [record(i, 1000 if i != fail else 300, i == fail) for i in range(n_ep)]
    return {"policy": {"name": name}, "suite": {"key": "v1/test"}, "score": 1000 * level,
            "aggregate": {"mean_rms_error_per_joint": per_joint}, "episodes": eps}


def test_comparison_figure_has_log_bars_per_joint_and_overlaid_error_curves(tmp_path, figures):
    rng = np.random.default_rng(1)
    runs = []
    for name, level, fail in (("P1", 1e-2, None), ("P2", 1e-3, 1), ("P3", 1e-4, None)):
        res = fake_result(name, level, fail=fail)
        traces = {r["id"]: rng.normal(0, level, (r["steps"] // 10, 6)) for r in res["episodes"]}
        runs.append((res, traces))
    path = plots.plot_comparison(tmp_path / "c.png", runs, dt=0.01)
    assert path.stat().st_size > 10_000
    (fig,) = figures
    bars, curves = fig.axes
    assert bars.get_yscale() == "log" and curves.get_yscale() == "log"
    assert [t.get_text() for t in bars.get_xticklabels()] == [f"joint {j}" for j in range(1, 7)]
    heights = sorted(round(p.get_height(), 12) for p in bars.patches)
    assert len(heights) == 18 and heights[-1] == pytest.approx(6e-2)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert [x.split(" ")[0] for x in legend] == ["P1", "P2", "P3"]
    assert len([ln for ln in curves.get_lines() if len(ln.get_xdata()) > 2]) == 3, "one curve per policy"
    assert any(np.allclose(ln.get_xdata(), 0.3) for ln in curves.get_lines()), "P2's terminated episode is marked"
    assert "median of the 3 episodes" in curves.get_title()


def test_write_comparison_names_the_file_after_the_suite(tmp_path):
    res = fake_result("P1", 1e-2)
    res.update(traces={r["id"]: np.full((100, 6), 1e-2) for r in res["episodes"]}, trace_dt=0.01, trace_stride=10)
    assert plots.write_comparison(tmp_path, [res]).name == "comparison_v1-test.png"
    with pytest.raises(ValueError, match="at least one"):
        plots.write_comparison(tmp_path, [])
