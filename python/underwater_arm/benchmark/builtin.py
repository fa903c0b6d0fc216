"""The built-in reference policies (P1–P3, computed torque and MPC) of ``underwater_arm.policies`` (docs/model.md §11) by
name. Both the policy loader (:mod:`.loading`) and the residual wrapper (:mod:`.residual`)
build their classical controllers from here, so neither needs the other."""

from __future__ import annotations

#: Built-in policy names → (class name in underwater_arm.policies, leaderboard label).
BUILTIN = {
    "pid": ("PID", "P1 double-loop PID"),
    "rbf-smc": ("RBFSMC", "P2 RBF adaptive sliding mode"),
    "rbf-smc-model": ("ModelCompensatedRBFSMC", "P3 RBF-SMC + identified model"),
    "computed-torque": ("ComputedTorque", "Computed torque on the identified model"),
    "mpc": ("MPC", "iLQR-MPC on the identified model"),
}
#: Built-in policies whose leaderboard kind is not "classical".
BUILTIN_KIND = {"computed-torque": "model-based", "mpc": "model-based"}


class PolicySpecError(ValueError):
    """A ``--policy`` value that names no policy, or a model file or sidecar that is missing,
    corrupt or refused (the message names the file and what was expected)."""


def load_builtin_policy(name: str):
    """``underwater_arm.policies.<Class>.paper()`` for a name of :data:`BUILTIN`."""
    if name not in BUILTIN:
        raise PolicySpecError(f"unknown built-in policy {name!r}; expected one of {sorted(BUILTIN)}")
    try:
        from .. import policies
    except ImportError as exc:
        raise PolicySpecError(f"policy {name!r} needs underwater_arm.policies, which is not installed: {exc}") from exc
    return getattr(policies, BUILTIN[name][0]).paper()
