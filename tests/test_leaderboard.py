"""Leaderboard: schema validation naming the bad field, builder sorted by score, escaping, and
the HTML page rendered in a real headless Chromium (Debian's package)."""

from __future__ import annotations

import copy
import json
import os
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest

from underwater_arm.benchmark import leaderboard as LB

REPO = Path(__file__).resolve().parents[1]


def result_block(score, complete=True, plot=None):
    r = {"score": score, "rms_error": score / 1000, "max_error": 3 * score / 1000, "cvar_rms_error": score / 1000,
         "rms_error_per_joint": [score / 1000] * 6, "max_error_per_joint": [score / 500] * 6,
         "rms_torque": 50.0, "chattering_index": [1.0] * 6, "chattering_index_normalized": 0.01,
         "saturation_fraction": 0.0, "failures": 0, "episodes": 10, "complete": complete,
         "package_version": "0.1.0", "git_commit": None}
    if plot:
        r["plot"] = plot
    return r


def entry(name, scores: dict, kind="classical", budget=None):
    e = {"format": "uwarm-leaderboard-entry/1", "name": name, "policy": {"kind": kind, "spec": name.lower()},
         "results": {k: result_block(v) for k, v in scores.items()}}
    if budget:
        e["training_budget"] = budget
    return e


BUDGET = {"env_steps": 200_000, "wall_time_s": 1800.0, "machine": {"platform": "Linux", "cpu_count": 2}}


def write_board(root: Path, entries: dict[str, dict]):
    (root / "entries").mkdir(parents=True, exist_ok=True)
    for fname, e in entries.items():
        (root / "entries" / fname).write_text(json.dumps(e))


def test_valid_entry_passes():
    assert LB.validate_entry(entry("P1 PID", {"v1/paper": 4.2})) == []
    assert LB.validate_entry(entry("SAC", {"v1/paper": 4.2}, kind="rl", budget=BUDGET)) == []


@pytest.mark.parametrize("mutate, field", [
    (lambda e: e["results"]["v1/paper"].__setitem__("score", "fast"), "results/v1/paper/score"),
    (lambda e: e["results"]["v1/paper"].pop("failures"), "results/v1/paper/failures"),
    (lambda e: e["results"]["v1/paper"].__setitem__("score", -1.0), "results/v1/paper/score"),
    (lambda e: e["policy"].__setitem__("kind", "magic"), "policy/kind"),
    (lambda e: e.pop("name"), "name"),
    (lambda e: e.__setitem__("pickle", "gASV..."), "pickle"),
    (lambda e: e["results"]["v1/paper"].__setitem__("plot", "../../etc/passwd.png"), "results/v1/paper/plot"),
    (lambda e: e["policy"].__setitem__("kind", "rl"), "training_budget"),
    (lambda e: e["results"]["v1/paper"].__setitem__("saturation_fraction", 1.5), "results/v1/paper/saturation_fraction"),
])
def test_schema_rejects_a_bad_entry_naming_its_field(mutate, field):
    e = entry("P1 PID", {"v1/paper": 4.2})
    mutate(e)
    errs = LB.validate_entry(e, "entries/p1.json")
    assert errs, "the bad entry was accepted"
    assert field in [f for _, f, _ in errs], errs
    with pytest.raises(LB.EntryError) as ei:
        LB.check_entry(e, "entries/p1.json")
    assert f"field '{field}'" in str(ei.value) and "entries/p1.json" in str(ei.value)
    assert isinstance(ei.value, ValueError)


def test_build_rejects_a_bad_file_and_writes_nothing(tmp_path):
    bad = entry("Bad", {"v1/paper": 1.0})
    bad["results"]["v1/paper"]["episodes"] = 0
    write_board(tmp_path, {"good.json": entry("Good", {"v1/paper": 2.0}), "bad.json": bad})
    (tmp_path / "entries" / "broken.json").write_text("{not json")
    with pytest.raises(LB.EntryError) as ei:
        LB.build(tmp_path)
    msg = str(ei.value)
    assert "entries/bad.json: field 'results/v1/paper/episodes'" in msg
    assert "entries/broken.json" in msg and "not valid JSON" in msg
    assert not (tmp_path / "README.md").exists() and not (tmp_path / "index.html").exists()


def test_builder_tables_sorted_by_score_per_suite(tmp_path):
    write_board(tmp_path, {
        "a.json": entry("P1 PID", {"v1/paper": 9.0, "v1/current": 30.0}),
        "b.json": entry("P3 RBF-SMC+model", {"v1/paper": 0.3}),
        "c.json": entry("P2 RBF-SMC", {"v1/paper": 1.1, "v1/current": 2.0}),
        "d.json": entry("SAC", {"v1/paper": 55.0}, kind="rl", budget=BUDGET),
    })
    out = LB.build(tmp_path)
    md = out["readme"].read_text()
    paper = md[md.index("## v1/paper"):md.index("## v1/current")]
    order = [line.split("|")[2].strip() for line in paper.splitlines() if line.startswith("| ") and "Entry" not in line]
    assert order == ["P3 RBF-SMC+model", "P2 RBF-SMC", "P1 PID", "SAC"]
    cur = md[md.index("## v1/current"):]
    assert cur.index("P2 RBF-SMC") < cur.index("P1 PID")
    assert md.index("## v1/paper") < md.index("## v1/current")
    assert "200,000 steps, 30.0 min, 2 CPU" in md
    assert json.loads(out["schema"].read_text()) == LB.schema()


def test_partial_results_rank_after_complete_ones(tmp_path):
    part = entry("Quick", {"v1/paper": 0.1})
    part["results"]["v1/paper"]["complete"] = False
    write_board(tmp_path, {"q.json": part, "p.json": entry("Full", {"v1/paper": 5.0})})
    rows = LB.tables(LB.load_entries(tmp_path))["v1/paper"]
    assert [r["name"] for r in rows] == ["Full", "Quick"]


def test_builder_escapes_entry_text(tmp_path):
    e = entry("Evil", {"v1/paper": 1.0})
    e["policy"]["spec"] = "<script>alert(1)</script>"
    e["name"] = "Evil & co"
    write_board(tmp_path, {"e.json": e})
    page = LB.build(tmp_path)["html"].read_text()
    assert "<script" not in page and "Evil &amp; co" in page


def test_repo_schema_file_is_the_packaged_schema():
    repo_schema = REPO / "leaderboard" / "schema.json"
    if not repo_schema.exists():
        pytest.skip("not run from a source checkout")
    assert json.loads(repo_schema.read_text()) == LB.schema()


def test_repo_entries_are_valid():
    root = REPO / "leaderboard"
    if not (root / "entries").is_dir():
        pytest.skip("not run from a source checkout")
    for _, e in LB.load_entries(root):
        assert e["results"]


# ---------------------------------------------------------------- real browser

def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        p = shutil.which(name)
        if p:
            return p
    if os.environ.get("CI", "").strip().lower() in ("1", "true", "yes"):
        pytest.fail("Chromium is not installed: in CI the page test must run (scripts/test.sh installs it as root)")
    pytest.skip("Chromium is not installed and installing it needs root (sudo apt-get install -y chromium); "
                "in CI this test fails instead of skipping")


class TableReader(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tables, self.imgs, self._cell, self._row = [], [], None, None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self.tables.append({"suite": a.get("data-suite"), "rows": []})
        elif tag == "tr":
            self._row = []
        elif tag in ("td", "th"):
            self._cell = ""
        elif tag == "img":
            self.imgs.append(a.get("src"))

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._row.append(self._cell.strip())
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.tables[-1]["rows"].append(self._row)
            self._row = None


def _png(path: Path, w=40, h=20):
    import numpy as np
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plt.imsave(path, np.linspace(0, 1, w * h).reshape(h, w))


def test_html_page_renders_sorted_tables_and_plots_in_headless_chromium(tmp_path):
    exe = chromium()
    (tmp_path / "plots").mkdir()
    _png(tmp_path / "plots" / "p1.png")
    p1 = entry("P1 PID", {"v1/paper": 9.0})
    p1["results"]["v1/paper"]["plot"] = "plots/p1.png"
    write_board(tmp_path, {"p1.json": p1, "p3.json": entry("P3", {"v1/paper": 0.3, "v1/randomized": 0.8}),
                           "p2.json": entry("P2", {"v1/paper": 1.1})})
    page = LB.build(tmp_path)["html"]
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--no-first-run",
             f"--user-data-dir={tmp_path / 'profile'}"]
    dom = subprocess.run([exe, *flags, "--dump-dom", page.as_uri()], capture_output=True, text=True, timeout=120)
    assert dom.returncode == 0, dom.stderr[-2000:]
    reader = TableReader()
    reader.feed(dom.stdout)
    suites = [t["suite"] for t in reader.tables]
    assert suites == ["v1/paper", "v1/randomized"]
    paper = reader.tables[0]["rows"]
    assert paper[0][:4] == ["#", "Entry", "Kind", "Score (mrad) ↓"]
    assert [r[1] for r in paper[1:]] == ["P3", "P2", "P1 PID"]
    assert [float(r[3]) for r in paper[1:]] == [0.3, 1.1, 9.0]
    assert reader.imgs == ["plots/p1.png"]
    # and a screenshot of the rendered page is a real, non-blank image
    shot = tmp_path / "shot.png"
    s = subprocess.run([exe, *flags, f"--screenshot={shot}", "--window-size=1200,800", page.as_uri()],
                       capture_output=True, text=True, timeout=120)
    assert s.returncode == 0 and shot.exists(), s.stderr[-2000:]
    import matplotlib.image as mpimg

    img = mpimg.imread(shot)
    assert img.shape[0] == 800 and img.shape[1] == 1200
    assert img[..., :3].std() > 0.01      # not a blank page


def test_builder_puts_the_paper_table_between_the_project_readme_markers(tmp_path):
    board = tmp_path / "leaderboard"
    write_board(board, {"a.json": entry("P1 PID", {"v1/paper": 9.0}), "b.json": entry("P3", {"v1/paper": 0.3})})
    readme = tmp_path / "README.md"
    readme.write_text("# Project\n\nintro\n\n<!-- leaderboard:start -->\nold table\n<!-- leaderboard:end -->\n\n## After\n")
    out = LB.build(board)
    text = readme.read_text()
    assert out["project_readme"] == readme
    assert "old table" not in text and text.startswith("# Project\n\nintro\n") and text.endswith("## After\n")
    assert text.index("| 1 | P3 |") < text.index("| 2 | P1 PID |")
    LB.build(board)                      # idempotent
    assert readme.read_text() == text
    plain = tmp_path / "other.md"
    plain.write_text("no markers")
    assert "project_readme" not in LB.build(board, readme=plain) and plain.read_text() == "no markers"
