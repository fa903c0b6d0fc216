"""The hand-written `_core.pyi` matches the compiled module (mypy.stubtest)."""

from __future__ import annotations

import subprocess
import sys


def test_core_stub_matches_runtime(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "underwater_arm._core", "--mypy-config-file", str(tmp_path / "none.ini")],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stdout + r.stderr
