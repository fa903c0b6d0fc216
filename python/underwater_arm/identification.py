"""Dynamic-parameter identification of the paper's §4.2, eqs. (26)–(32) (docs/model.md §10).

The regressor H(q, q̇, q̈) of (27)–(28) has 14 columns per joint
(:data:`PARAMETER_NAMES`: XX, XY, XZ, YY, YZ, ZZ about the joint frame, first moments
mX, mY, mZ, mass m, rotor inertia I_motor, friction f_c, f_1, f_2 of (26)'s approximation
f_c sgn(q̇) + f_1 q̇ + f_2 q̇|q̇|, with sgn smoothed as tanh(q̇/0.02)). The base parameters come
from QR with column pivoting (tolerance 1e-8·|r₁₁|): 58 for our kinematics. Least squares
gives β̂; the :class:`IdentifiedModel` keeps δ̂ with the non-base entries at zero and evaluates
inverse dynamics and the mass matrix. Data come from the simulator's dry model at 25 °C
(:func:`generate_identification_data`), optionally with seeded torque noise.

Command line: ``python -m underwater_arm.identification --output identified.toml``
(``--help`` for the options, including the excitation optimisation (31)).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

import numpy as np

from . import _core
from ._core import (
    PARAMETER_NAMES,
    IdentifiedModel,
    base_parameter_indices,
    generate_identification_data,
    identify,
    paper_identification,
    paper_identification_trajectory,
    random_tracking_trajectory,
    regressor,
    true_parameters,
    validate,
)

__all__ = [
    "PARAMETER_NAMES",
    "PAPER_VALIDATION_ERROR",
    "IdentifiedModel",
    "base_parameter_indices",
    "generate_identification_data",
    "identify",
    "optimise_excitation",
    "paper_identification",
    "paper_identification_trajectory",
    "paper_identified_model",
    "random_tracking_trajectory",
    "regressor",
    "true_parameters",
    "validate",
    "main",
]

#: The paper's validation error per joint (§4.2), fraction: 5.66, 7.74, 9.97, 1.79, 5.16, 1.29 %.
PAPER_VALIDATION_ERROR = np.array([5.66, 7.74, 9.97, 1.79, 5.16, 1.29]) / 100.0


def paper_identified_model(seed: int = 0, torque_noise: Sequence[float] | None = None) -> IdentifiedModel:
    """The paper's identification on the paper arm: excitation trajectory
    (:func:`paper_identification_trajectory`, Table 2 × 2), 10 s at 1 kHz, dry, 25 °C, optional
    torque noise σ (N·m per joint, seeded), validated on the tracking trajectory. Deterministic."""
    return paper_identification(None, torque_noise=torque_noise, seed=seed)


def optimise_excitation(model: _core.ArmModel | None = None, start: _core.FourierTrajectory | None = None, *, progress: bool = True, **options):
    """Excitation optimisation (31): minimise cond(Φ_b) over the Fourier coefficients with a
    seeded genetic algorithm under position/velocity/acceleration limits. Options:
    ``population`` (24), ``generations`` (15), ``coefficient_bound`` (rad/s, default 8°/s),
    ``samples`` (200), ``position_excursion`` (rad, 60°), ``velocity_limit`` (1 rad/s),
    ``acceleration_limit`` (2.5 rad/s²), ``seed`` (0). Shows a tqdm bar if ``progress``.
    Returns (trajectory, cost, initial_cost, history)."""
    model = model or _core.ArmModel.paper()
    start = start or _core.FourierTrajectory.paper_excitation()
    gens = int(options.get("generations", 15))
    if not progress:
        return _core.optimise_excitation(model, start, **options)
    from tqdm.auto import tqdm

    bar = tqdm(total=gens, desc="excitation GA", unit="gen")

    def cb(gen: int, cost: float) -> bool:
        bar.update(1)
        bar.set_postfix(cond=f"{cost:.4g}")
        return True

    try:
        return _core.optimise_excitation(model, start, progress=cb, **options)
    finally:
        bar.close()


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry: run the paper identification and save the identified model."""
    p = argparse.ArgumentParser(prog="python -m underwater_arm.identification", description=__doc__.split("\n\n")[0])
    p.add_argument("--output", "-o", default="identified_model.toml", help="output TOML file (written atomically)")
    p.add_argument("--seed", type=int, default=0, help="seed of the measurement noise")
    p.add_argument("--noise", type=float, nargs="*", default=None, help="torque-noise σ per joint (N·m); one value for all joints")
    p.add_argument("--optimise-excitation", action="store_true", help="also run the excitation optimisation (31) and report its cond")
    p.add_argument("--generations", type=int, default=15)
    p.add_argument("--population", type=int, default=24)
    args = p.parse_args(argv)
    from tqdm.auto import tqdm

    model = _core.ArmModel.paper()
    noise = None
    if args.noise:
        noise = args.noise * model.dof if len(args.noise) == 1 else args.noise
    if args.optimise_excitation:
        traj, cost, c0, _ = optimise_excitation(model, population=args.population, generations=args.generations, seed=args.seed)
        print(f"excitation optimisation (31): cond {c0:.4g} (Table 2) -> {cost:.4g}")
    stages = tqdm(total=2, desc="identification", unit="stage")
    ident = paper_identification(model, torque_noise=noise, seed=args.seed)
    stages.update(1)
    ident.save(os.fspath(args.output))
    stages.update(1)
    stages.close()
    err = ident.validation_error
    print(f"base parameters: {len(ident.base_parameters)}; cond(Φ_b) = {ident.condition_number:.4g}")
    print("validation error per joint (%):   " + " ".join(f"{100 * e:6.2f}" for e in err))
    print("paper (§4.2) per joint (%):       " + " ".join(f"{100 * e:6.2f}" for e in PAPER_VALIDATION_ERROR))
    print(f"saved {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
