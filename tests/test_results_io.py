"""No result is lost: concurrent ``uwarm evaluate --entry`` processes on different suites of one
entry all land (the leaderboard lock), and a writer killed with SIGKILL mid-write leaves the old
file intact and an orphaned temporary file that the next run removes and the builder ignores."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from underwater_arm import cli
from underwater_arm.benchmark import leaderboard as LB

TESTS = Path(__file__).resolve().parent
SUITES = ["v1/paper", "v1/randomized", "v1/current"]


def _spawn(code: str, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", textwrap.dedent(code), *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


CHILD = """
import sys, time
from pathlib import Path
sys.path.insert(0, sys.argv[1])
from test_benchmark import linear_make_env
from underwater_arm import cli
from underwater_arm.benchmark import leaderboard as LB, runner

runner.default_make_env = linear_make_env(200)      # a fast stand-in env: the merge is what is tested
orig = LB.merge_result

def slow_merge(*a, **k):                            # widen the read-merge-write window
    time.sleep(0.5)
    return orig(*a, **k)

LB.merge_result = slow_merge
board, suite, out, go = sys.argv[2:6]
Path(out).mkdir(parents=True, exist_ok=True)
(Path(out) / "ready").write_text("1")
while not Path(go).exists():
    time.sleep(0.01)
sys.exit(cli.main(["evaluate", "--policy", "pid", "--suite", suite, "--episodes", "1", "--out", out, "--entry",
                   "--leaderboard", board, "--quiet", "--no-plots", "--name", "Concurrent PID"]))
"""


@pytest.mark.parametrize("round_", range(2))
def test_concurrent_entry_runs_on_different_suites_lose_nothing(tmp_path, round_):
    board = tmp_path / "leaderboard"
    (board / "entries").mkdir(parents=True)
    go = tmp_path / "go"
    procs = [_spawn(CHILD, str(TESTS), str(board), s, str(tmp_path / f"out{i}"), str(go)) for i, s in enumerate(SUITES)]
    deadline = time.time() + 120
    while not all((tmp_path / f"out{i}" / "ready").exists() for i in range(len(SUITES))):
        assert time.time() < deadline and all(p.poll() is None for p in procs), [p.communicate() for p in procs]
        time.sleep(0.05)
    go.write_text("go")
    for p in procs:
        out, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    (entry_file,) = (board / "entries").glob("*.json")
    e = json.loads(entry_file.read_text())
    assert sorted(e["results"]) == sorted(SUITES)
    for key in SUITES:
        assert (board / e["results"][key]["result_file"]).is_file()
    rep = LB.build(board)
    assert rep.entries == 1 and rep.results == 3
    assert not list(board.rglob("*.tmp"))


KILLED_WRITER = """
import os, sys, time
from pathlib import Path
from underwater_arm.benchmark import results as R

target, data = Path(sys.argv[1]), sys.argv[2].encode()

def hang(fd):                      # the process is killed while its data is not yet renamed
    (target.parent / "writing").write_text("1")
    time.sleep(600)

os.fsync = hang
R.atomic_write_bytes(target, data)
"""


def _kill_mid_write(target: Path, data: str):
    p = _spawn(KILLED_WRITER, str(target), data)
    flag = target.parent / "writing"
    deadline = time.time() + 120
    while not flag.exists():
        assert time.time() < deadline and p.poll() is None, p.communicate()
        time.sleep(0.02)
    os.kill(p.pid, signal.SIGKILL)
    p.wait(timeout=60)
    flag.unlink()
    return p


def test_a_writer_killed_mid_write_leaves_the_old_file_and_an_orphan_the_next_run_removes(tmp_path, capsys):
    sys.path.insert(0, str(TESTS))
    from test_leaderboard import entry, write_board

    board = tmp_path / "leaderboard"
    e = entry("Kept", {"v1/paper": 2.0})
    write_board(board, {"kept.json": e})
    rf = board / e["results"]["v1/paper"]["result_file"]
    old = rf.read_bytes()
    # killed while replacing a committed result file and while writing an entry
    _kill_mid_write(rf, "{}")
    _kill_mid_write(board / "entries" / "kept.json", "")
    assert rf.read_bytes() == old
    orphans = sorted(board.rglob(".*.tmp"))
    assert len(orphans) == 2
    # the builder does not read them; the next run removes them and says so
    assert [f for f, _ in LB.load_entries(board)] == ["entries/kept.json"]
    rc = cli.main(["leaderboard", "--dir", str(board)])
    out = capsys.readouterr().out
    assert rc == 0 and "validated 1 entry and 1 result" in out
    for o in orphans:
        assert not o.exists() and f"removed orphaned temporary file {o}" in out
