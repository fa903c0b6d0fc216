"""Generated sources stay what their generators write."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_scalar_tables_are_what_the_generator_writes():
    # The exp/ln tables of the kernel's pow and tanh (docs/model.md §7), from 60-digit decimal
    # arithmetic: a hand edit of the Rust file, or a generator change not rerun, fails here.
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "gen_scalar_tables.py")], capture_output=True, text=True, check=True)
    assert out.stdout == (ROOT / "rust" / "core" / "src" / "scalar_tables.rs").read_text(encoding="utf-8")
