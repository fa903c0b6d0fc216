"""Result files of scored runs (docs/benchmark.md, "Result JSON"): atomic writes and run
provenance (package version, git commit, machine). The plots are in :mod:`.plots`."""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import re
import subprocess
import tempfile
from pathlib import Path

import numpy as np

#: Format tag of result files.
RESULT_FORMAT = "uwarm-result/1"


def _fsync_dir(path: Path) -> None:
    """fsync a directory so that a rename in it survives a power cut (no-op where unsupported)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write_bytes(path: "str | os.PathLike", data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same directory, fsync it,
    ``os.replace`` it over ``path`` and fsync the directory: readers see the old file or the new
    one, never a partial one, and a failed write leaves an existing file intact. The temporary
    file is ``.<name>.<pid>.<random>.tmp``; one left by a killed process is removed by
    :func:`clean_orphan_temps` and ignored by every reader (it does not end in .json/.png)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp")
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
    _fsync_dir(path.parent)
    return path


_TMP_RE = re.compile(r"^\..+\.(\d+)\.[A-Za-z0-9_]+\.tmp$")
_LEGACY_TMP_RE = re.compile(r"^\..+\.[A-Za-z0-9_]+\.tmp$")
#: Age (s) after which a temporary file without a writer pid in its name counts as orphaned.
LEGACY_TMP_AGE_S = 3600.0


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def clean_orphan_temps(directory: "str | os.PathLike") -> list[Path]:
    """Remove the temporary files of :func:`atomic_write_bytes` in ``directory`` whose writer
    process is gone (killed mid-write); a live writer's file is left alone. Returns the removed
    paths."""
    import time

    d = Path(directory)
    removed = []
    if not d.is_dir():
        return removed
    now = time.time()
    for p in d.iterdir():
        if not (p.name.startswith(".") and p.name.endswith(".tmp")) or not p.is_file():
            continue
        m = _TMP_RE.match(p.name)
        if m:
            orphan = not _pid_alive(int(m.group(1)))
        else:
            try:
                orphan = bool(_LEGACY_TMP_RE.match(p.name)) and now - p.stat().st_mtime > LEGACY_TMP_AGE_S
            except OSError:
                orphan = False
        if orphan:
            try:
                p.unlink()
                removed.append(p)
            except FileNotFoundError:
                pass
    return removed


def directory_lock(directory: "str | os.PathLike", timeout: float = 600.0):
    """An exclusive inter-process lock on ``directory`` (``filelock`` on ``<directory>/.uwarm.lock``):
    writers of the same leaderboard hold it while they read, merge and rewrite an entry, so
    concurrent ``uwarm evaluate --entry`` runs never lose each other's results."""
    from filelock import FileLock

    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    return FileLock(str(d / ".uwarm.lock"), timeout=timeout)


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
    source, then the working directory), with ``-dirty`` if its code (python/, rust/, envs/, the
Cargo and pyproject files) has uncommitted changes; None
    outside a checkout or without git."""
    cands = [Path(start)] if start else [Path(__file__).resolve().parent, Path.cwd()]
    for c in cands:
        try:
            h = subprocess.run(["git", "-C", str(c), "rev-parse", "HEAD"], capture_output=True,
                               text=True, timeout=10)
            if h.returncode != 0:
                continue
            # "dirty" means uncommitted changes to the code, not to results or docs (a scored
            # run that updates leaderboard/ must not mark the next run dirty)
            d = subprocess.run(["git", "-C", str(c), "status", "--porcelain", "--untracked-files=no", "--",
                                ":/python", ":/rust", ":/envs", ":/Cargo.toml", ":/Cargo.lock", ":/pyproject.toml"],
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
