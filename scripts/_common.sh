# Shared set-up of scripts/test.sh and scripts/benchmark.sh (sourced, not run).
#
# Python: $PYTHON if set; else the active virtualenv ($VIRTUAL_ENV); else the repository's own
# virtualenv .venv/ (git-ignored), created with `python3 -m venv` on first use. That works with
# an "externally managed" system Python (Debian 12, PEP 668), where `pip install` outside a
# virtualenv is refused.
#
# The Rust core is built once by maturin into the workspace's target/ directory (cargo's
# progress is shown), the wheel is installed with pip, and `cargo test` reuses the same target/
# directory, so the dependencies are compiled once.

# --- phases with their duration ------------------------------------------------------------
_uw_t0=0
_uw_name=""
uw_phase() {  # uw_phase "what happens" ["how long it usually takes"]
  uw_phase_end
  _uw_name=$1
  _uw_t0=$SECONDS
  if [ -n "${2:-}" ]; then echo "== $1 (usually $2)"; else echo "== $1"; fi
}
uw_phase_end() {
  if [ -n "$_uw_name" ]; then
    local d=$((SECONDS - _uw_t0))
    if [ "$d" -ge 120 ]; then echo "   done in $d s ($((d / 60)) min $((d % 60)) s)"; else echo "   done in $d s"; fi
    _uw_name=""
  fi
}

uw_is_root() { [ "$(id -u)" = 0 ]; }
uw_is_ci() { case "${CI:-}" in 1 | true | TRUE | True | yes) return 0 ;; *) return 1 ;; esac; }

# --- the Python interpreter ----------------------------------------------------------------
# Sets PY (absolute path of the interpreter everything is installed into and run with).
uw_python() {
  if [ -n "${PYTHON:-}" ]; then
    PY=$PYTHON
    echo "== Python: $PY (from PYTHON)"
  elif [ -n "${VIRTUAL_ENV:-}" ]; then
    PY="$VIRTUAL_ENV/bin/python"
    echo "== Python: the active virtualenv $VIRTUAL_ENV"
  else
    if [ ! -x .venv/bin/python ]; then
      uw_make_venv
    else
      echo "== Python: the repository's virtualenv .venv/ (no virtualenv is active; delete .venv/ to start afresh, or set PYTHON=...)"
    fi
    PY="$PWD/.venv/bin/python"
  fi
  if ! "$PY" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)' 2>/dev/null; then
    echo "error: $PY is not Python >= 3.11 (underwater-arm needs 3.11 or newer)" >&2
    exit 1
  fi
  # the virtualenv's scripts (uwarm, maturin) on PATH, as if it were activated
  if [ -z "${PYTHON:-}" ]; then export PATH="$(dirname "$PY"):$PATH"; fi
}

uw_make_venv() {
  local base
  base=$(command -v python3 || true)
  if [ -z "$base" ]; then
    echo "error: python3 not found on PATH; install Python >= 3.11 or set PYTHON=/path/to/python" >&2
    exit 1
  fi
  if ! "$base" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)'; then
    echo "error: $base is Python $("$base" -c 'import platform; print(platform.python_version())'), underwater-arm needs >= 3.11; set PYTHON=/path/to/python3.11+" >&2
    exit 1
  fi
  # Debian and Ubuntu ship venv's ensurepip in a separate package.
  if ! "$base" -c 'import ensurepip, venv' 2>/dev/null; then
    local pkg="python3-venv"
    if uw_is_root && command -v apt-get >/dev/null 2>&1; then
      uw_phase "installing $pkg (Debian package; $base cannot create virtualenvs without it)" "under a minute"
      apt-get update -q >/dev/null
      DEBIAN_FRONTEND=noninteractive apt-get install -y -q "$pkg" >/dev/null
      uw_phase_end
    else
      echo "error: $base cannot create a virtualenv (the venv/ensurepip module is missing)." >&2
      echo "       Install it with:  sudo apt-get install -y $pkg" >&2
      echo "       or run with an interpreter that has it:  PYTHON=/path/to/python bash $0" >&2
      exit 1
    fi
  fi
  uw_phase "no virtualenv is active: creating .venv/ in the repository with $base (set PYTHON=... to use another interpreter)" "a few seconds"
  if ! "$base" -m venv .venv; then
    rm -rf .venv
    echo "error: '$base -m venv .venv' failed (see above)" >&2
    exit 1
  fi
  uw_phase_end
}

# --- building and installing the package ---------------------------------------------------
# uw_install [EXTRAS]: builds the wheel with maturin (cargo's progress visible) and installs it
# with the given extras (e.g. "test,rl").
uw_install() {
  local extras=${1:-}
  uw_phase "pip: upgrading pip and installing the build tool maturin" "seconds"
  "$PY" -m pip install --disable-pip-version-check -q --upgrade pip "maturin>=1.7,<2"

  uw_phase "building the Rust core (cargo, release profile, into target/)" "5-6 min on 2 idle cores the first time (10 on a busy machine), seconds when up to date"
  local wheels=target/uwarm-wheels
  rm -rf "$wheels"
  "$PY" -m maturin build --release --interpreter "$PY" --out "$wheels"
  local wheel
  wheel=$(ls "$wheels"/underwater_arm-*.whl | head -n 1)
  uw_phase_end

  if [ -n "$extras" ]; then
    if case ",$extras," in *,rl,* | *,test,*) true ;; *) false ;; esac \
      && ! "$PY" -c 'import torch' >/dev/null 2>&1; then
      echo "   note: the '$extras' extras need PyTorch (for stable-baselines3). PyPI's Linux torch is the"
      echo "   CUDA build: about 3 GB to download (torch and the nvidia-* libraries), about 6.5 GB in"
      echo "   the virtualenv. A CPU-only torch exists only on download.pytorch.org, not on PyPI. To use"
      echo "   it instead, install it first:  $PY -m pip install torch --index-url https://download.pytorch.org/whl/cpu"
    fi
    uw_phase "pip: installing the package with the [$extras] extras" "10-20 min the first time (downloads), about a minute from pip's cache"
    "$PY" -m pip uninstall --disable-pip-version-check -q -y underwater-arm >/dev/null 2>&1 || true
    uw_pip_install "$wheel[$extras]"
  else
    uw_phase "pip: installing the package" "under a minute"
    "$PY" -m pip uninstall --disable-pip-version-check -q -y underwater-arm >/dev/null 2>&1 || true
    uw_pip_install "$wheel"
  fi
  uw_phase_end
}

# pip install, printing what it downloads and installs (not the "already satisfied" and upgrade chatter).
uw_pip_install() {
  "$PY" -m pip install --disable-pip-version-check --progress-bar off "$@" \
    | { grep --line-buffered -v -e '^Requirement already satisfied' -e '^  Using cached' -e '^  Attempting uninstall' \
      -e '^    Found existing installation' -e '^    Uninstalling' -e '^      Successfully uninstalled' || true; }
}
