"""Result files of scored runs (docs/benchmark.md, "Result JSON"): atomic writes and run
provenance (package version, git commit, machine). The plots are in :mod:`.plots`."""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import subprocess
import tempfile
from pathlib import Path

import numpy as np

#: Format tag of result files.
RESULT_FORMAT = "uwarm-result/1"


def atomic_write_bytes(path: "str | os.PathLike", data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same directory and
    ``os.replace``: readers see the old file or the new one, never a partial one, and a failed
    write leaves an existing file intact."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_text(path, text: str) -> Path:
    """:func:`atomic_write_bytes` of UTF-8 text."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path, obj) -> Path:
    """Serialise ``obj`` first (so a non-serialisable object leaves ``path`` untouched), then
    write it atomically."""
    text = json.dumps(obj, indent=2, ensure_ascii=False, allow_nan=False) + "\n"
    return atomic_write_text(path, text)


def git_commit(start: "str | os.PathLike | None" = None) -> str | None:
    """The commit hash of the git checkout containing ``start`` (default: this package's
    source, then the working directory), with ``-dirty`` if it has uncommitted changes; None
    outside a checkout or without git."""
    cands = [Path(start)] if start else [Path(__file__).resolve().parent, Path.cwd()]
    for c in cands:
        try:
            h = subprocess.run(["git", "-C", str(c), "rev-parse", "HEAD"], capture_output=True,
                               text=True, timeout=10)
            if h.returncode != 0:
                continue
            d = subprocess.run(["git", "-C", str(c), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
            return h.stdout.strip() + ("-dirty" if d.stdout.strip() else "")
        except (OSError, subprocess.SubprocessError):
            return None
    return None


def machine_info() -> dict:
    """Platform, processor and CPU count of this machine."""
    return {"platform": platform.platform(), "machine": platform.machine(),
            "processor": platform.processor() or None, "python": platform.python_version(),
            "cpu_count": os.cpu_count()}


def package_version() -> str:
    from .. import __version__

    return str(__version__)


def utc_now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()


def safe_name(text: str) -> str:
    """A file-name-safe version of ``text`` (letters, digits, ``-``, ``_``, ``.``)."""
    import re

    out = "".join(c if (c.isascii() and (c.isalnum() or c in "-_.")) else "-" for c in text)
    out = re.sub(r"-+", "-", out)
    out = re.sub(r"-*_-*", "_", out)
    return out.strip("-._") or "policy"


def plot_tracking(path, traces: dict, title: str, dt: float, **kwargs) -> Path:
    """The per-policy tracking-error plot; it lives in :mod:`.plots` (kept here for callers of
    ``results.plot_tracking``)."""
    from .plots import plot_tracking as _plot_tracking

    return _plot_tracking(path, traces, title, dt, **kwargs)
