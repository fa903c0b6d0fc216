"""Speed of the simulation core against Pinocchio and MuJoCo, measured in the same run.

- Physics step: our full step of the paper arm (hydrodynamics, friction, disturbance,
  semi-implicit integration), run in Rust by ``Simulator.rollout``, against MuJoCo's
  ``mj_step`` of the same arm (same links, inertias, armature, 1 kHz) with its ellipsoid fluid
  model on (water density 1000 kg/m³), run in C by ``mujoco.rollout``. Both loops are native.
- Inverse dynamics from Python: ``ArmModel.inverse_dynamics`` (wet, every effect) and the dry
  model, against ``pinocchio.rnea`` on the dry arm; both called from Python with numpy arrays.

- Derivatives: ``ArmModel.forward_dynamics_derivatives`` of the dry 6-DOF arm against
  ``pinocchio.computeABADerivatives`` (and the inverse-dynamics pair against
  ``computeRNEADerivatives``), both from Python.

Usage: python benchmarks/bench_core.py [--json out.json] [--markdown out.md]
Targets: step ≤ 0.35× mj_step; Python inverse_dynamics ≤ 1.0× pinocchio.rnea;
forward_dynamics_derivatives (dry) ≤ 2× pinocchio.computeABADerivatives.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import timeit

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests"))
import underwater_arm as ua  # noqa: E402
from test_dynamics_pinocchio import (  # noqa: E402  (the independent reference builder)
    ARMATURE,
    COM,
    DH,
    INERTIA_O,
    MASS,
    pinocchio_paper_arm,
)

CYLINDERS = [  # docs/model.md §2: start, axis, length, diameter (link frame)
    ((0, 0, -0.11145), (0, 0, 1), 0.2229, 0.164),
    ((0, 0, 0), (1, 0, 0), 0.758, 0.132),
    ((0, 0, 0), (1, 0, 0), 0.3615, 0.130),
    ((0, 0, -0.1474), (0, 0, 1), 0.1474, 0.106),
    ((0, 0, -0.0623), (0, 0, 1), 0.0623, 0.106),
    None,
]


def paper_arm_mjcf() -> str:
    """The paper arm in MJCF, with geoms carrying the fluid model (fluidshape=ellipsoid)."""

    def quat_x(alpha_deg):
        a = np.deg2rad(alpha_deg) / 2
        return f"{np.cos(a):.17g} {np.sin(a):.17g} 0 0"

    body_xml = ""
    close = ""
    for i, (alpha, a, d) in enumerate(DH):
        ca, sa = np.cos(np.deg2rad(alpha)), np.sin(np.deg2rad(alpha))
        pos = np.array([a, -sa * d, ca * d])  # Tx(a) then Rx(α)·(0, 0, d)
        xx, xy, xz, yy, yz, zz = INERTIA_O[i]
        c = np.array(COM[i], float)
        i_o = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        i_c = i_o - MASS[i] * (c @ c * np.eye(3) - np.outer(c, c))
        geom = ""
        if CYLINDERS[i]:
            start, axis, length, dia = CYLINDERS[i]
            p0 = np.array(start, float)
            p1 = p0 + np.array(axis, float) * length
            geom = (
                f'<geom type="cylinder" fromto="{" ".join(map(str, p0))} {" ".join(map(str, p1))}" '
                f'size="{dia / 2}" mass="0" fluidshape="ellipsoid" contype="0" conaffinity="0"/>'
            )
        body_xml += (
            f'<body name="link{i + 1}" pos="{" ".join(map(str, pos))}" quat="{quat_x(alpha)}">'
            f'<joint name="j{i + 1}" type="hinge" axis="0 0 1" armature="{ARMATURE[i]}"/>'
            f'<inertial pos="{" ".join(map(str, c))}" mass="{MASS[i]}" '
            f'fullinertia="{i_c[0, 0]} {i_c[1, 1]} {i_c[2, 2]} {i_c[0, 1]} {i_c[0, 2]} {i_c[1, 2]}"/>{geom}'
        )
        close += "</body>"
    motors = "".join(f'<motor joint="j{i + 1}" gear="1" ctrllimited="false"/>' for i in range(6))
    return (
        '<mujoco model="paper_arm"><compiler angle="radian" inertiafromgeom="false"/>'
        '<option timestep="0.001" gravity="0 0 -9.7988" density="1000" viscosity="0.0009"/>'
        f"<worldbody>{body_xml}{close}</worldbody><actuator>{motors}</actuator></mujoco>"
    )


def best_of(fn, repeat=5):
    return min(fn() for _ in range(repeat))


def bench_step(nstep=5000):
    import mujoco
    from mujoco import rollout

    arm = ua.ArmModel.paper()
    traj = ua.FourierTrajectory.paper_tracking()
    t = np.arange(nstep) * arm.dt
    refs = [traj(ti) for ti in t]
    taus = np.array([arm.inverse_dynamics(q, v, a, 25.0) for q, v, a in refs])
    sim = ua.Simulator(arm, disturbance=ua.Disturbance.paper(), temperature=ua.TemperatureSchedule.linear(15, 35, 10))
    q0, v0, _ = refs[0]

    def ours():
        sim.reset(seed=0, q=q0, qd=v0)
        t0 = time.perf_counter()
        sim.rollout(taus)
        return (time.perf_counter() - t0) / nstep

    m = mujoco.MjModel.from_xml_string(paper_arm_mjcf())
    d = mujoco.MjData(m)
    d.qpos[:] = q0
    d.qvel[:] = v0
    mujoco.mj_forward(m, d)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.zeros(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state0, spec)
    ctrl = taus[None, :, :]

    def mj():
        t0 = time.perf_counter()
        rollout.rollout(m, d, state0[None, :], ctrl)
        return (time.perf_counter() - t0) / nstep

    def mj_python_loop():
        mujoco.mj_setState(m, d, state0, spec)
        t0 = time.perf_counter()
        for k in range(nstep):
            d.ctrl[:] = taus[k]
            mujoco.mj_step(m, d)
        return (time.perf_counter() - t0) / nstep

    ours(), mj()  # warm-up
    return {"ours_step_s": best_of(ours), "mujoco_step_s": best_of(mj), "mujoco_python_loop_step_s": best_of(mj_python_loop, 3)}


def bench_inverse_dynamics(number=20000):
    import pinocchio as pin

    wet = ua.ArmModel.paper()
    dry = wet.with_effects(hydrodynamics=False, buoyancy=False, friction=False)
    pm = pinocchio_paper_arm()
    pd = pm.createData()
    rng = np.random.default_rng(0)
    q, v, a = (np.ascontiguousarray(x) for x in rng.uniform(-1, 1, (3, 6)))

    def per_call(stmt):
        return best_of(lambda: timeit.timeit(stmt, number=number)) / number

    return {
        "ours_wet_inverse_dynamics_s": per_call(lambda: wet.inverse_dynamics(q, v, a)),
        "ours_dry_inverse_dynamics_s": per_call(lambda: dry.inverse_dynamics(q, v, a)),
        "pinocchio_rnea_s": per_call(lambda: pin.rnea(pm, pd, q, v, a)),
    }


def bench_derivatives(number=5000):
    import pinocchio as pin

    dry = ua.ArmModel.paper().with_effects(hydrodynamics=False, buoyancy=False, friction=False)
    wet = ua.ArmModel.paper()
    pm = pinocchio_paper_arm()
    pd = pm.createData()
    rng = np.random.default_rng(0)
    q, v, a = (np.ascontiguousarray(x) for x in rng.uniform(-1, 1, (3, 6)))

    def per_call(stmt):
        return best_of(lambda: timeit.timeit(stmt, number=number)) / number

    return {
        "ours_dry_fd_derivatives_s": per_call(lambda: dry.forward_dynamics_derivatives(q, v, a)),
        "ours_wet_fd_derivatives_s": per_call(lambda: wet.forward_dynamics_derivatives(q, v, a)),
        "ours_dry_id_derivatives_s": per_call(lambda: dry.inverse_dynamics_derivatives(q, v, a)),
        "pinocchio_aba_derivatives_s": per_call(lambda: pin.computeABADerivatives(pm, pd, q, v, a)),
        "pinocchio_rnea_derivatives_s": per_call(lambda: pin.computeRNEADerivatives(pm, pd, q, v, a)),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write results as JSON here")
    ap.add_argument("--markdown", help="write a Markdown table here")
    args = ap.parse_args()
    import mujoco
    import pinocchio

    load = os.getloadavg()[0]
    r = {**bench_step(), **bench_inverse_dynamics(), **bench_derivatives()}
    step_ratio = r["ours_step_s"] / r["mujoco_step_s"]
    id_ratio = r["ours_wet_inverse_dynamics_s"] / r["pinocchio_rnea_s"]
    id_dry_ratio = r["ours_dry_inverse_dynamics_s"] / r["pinocchio_rnea_s"]
    fdd_ratio = r["ours_dry_fd_derivatives_s"] / r["pinocchio_aba_derivatives_s"]
    idd_ratio = r["ours_dry_id_derivatives_s"] / r["pinocchio_rnea_derivatives_s"]
    r.update(
        load_average_before=load,
        fd_derivatives_ratio_vs_pinocchio=fdd_ratio,
        id_derivatives_ratio_vs_pinocchio=idd_ratio,
        step_ratio_vs_mujoco=step_ratio,
        inverse_dynamics_ratio_vs_pinocchio=id_ratio,
        dry_inverse_dynamics_ratio_vs_pinocchio=id_dry_ratio,
        machine={"platform": platform.platform(), "processor": platform.processor(), "cpus": os.cpu_count()},
        versions={"underwater_arm": ua.__version__, "mujoco": mujoco.__version__, "pinocchio": pinocchio.__version__},
    )
    rows = [
        ("full physics step (paper arm, water, friction, disturbance)", r["ours_step_s"], "MuJoCo mj_step, fluid on (mujoco.rollout)", r["mujoco_step_s"], step_ratio, 0.35),
        ("Python inverse_dynamics, wet (every effect)", r["ours_wet_inverse_dynamics_s"], "pinocchio.rnea from Python (dry)", r["pinocchio_rnea_s"], id_ratio, 1.0),
        ("Python inverse_dynamics, dry", r["ours_dry_inverse_dynamics_s"], "pinocchio.rnea from Python (dry)", r["pinocchio_rnea_s"], id_dry_ratio, 1.0),
        ("Python forward_dynamics_derivatives, dry", r["ours_dry_fd_derivatives_s"], "pinocchio.computeABADerivatives (dry)", r["pinocchio_aba_derivatives_s"], fdd_ratio, 2.0),
        ("Python inverse_dynamics_derivatives, dry", r["ours_dry_id_derivatives_s"], "pinocchio.computeRNEADerivatives (dry)", r["pinocchio_rnea_derivatives_s"], idd_ratio, 2.0),
    ]
    md = ["| ours | time | anchor | anchor time | ratio | target | met |", "|---|---|---|---|---|---|---|"]
    for name, t, anchor, ta, ratio, target in rows:
        md.append(f"| {name} | {t * 1e6:.2f} µs | {anchor} | {ta * 1e6:.2f} µs | {ratio:.2f}× | ≤ {target}× | {'yes' if ratio <= target else 'no'} |")
    md.append(f"\n(MuJoCo's mj_step in a Python loop: {r['mujoco_python_loop_step_s'] * 1e6:.2f} µs per step. "
              f"forward_dynamics_derivatives, wet (every effect): {r['ours_wet_fd_derivatives_s'] * 1e6:.2f} µs. "
              f"Load average before the run: {load:.2f}.)")
    text = "\n".join(md)
    print(text)
    if args.json:
        with open(args.json + ".tmp", "w") as f:
            json.dump(r, f, indent=2)
        os.replace(args.json + ".tmp", args.json)
    if args.markdown:
        with open(args.markdown + ".tmp", "w") as f:
            f.write(text + "\n")
        os.replace(args.markdown + ".tmp", args.markdown)


if __name__ == "__main__":
    main()
