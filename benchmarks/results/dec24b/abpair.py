# paired A/B: median over adjacent-call ratios (B/A) of batched calls; abpair.py dirA dirB
import sys, os, time, importlib.util, numpy as np
mods = []
for k, d in enumerate(sys.argv[1:3]):
    spec = importlib.util.spec_from_file_location(f"v{k}._core", f"{d}/_core.abi3.so")
    m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m); mods.append(m)
arms = [m.ArmModel.paper() for m in mods]
n = arms[0].dof; rows = int(os.environ.get("ROWS", "10000")); P = int(os.environ.get("PAIRS", "300"))
rng = np.random.default_rng(0)
q = rng.uniform(-1.5,1.5,(rows,n)); v = rng.uniform(-1,1,(rows,n)); a = rng.uniform(-2,2,(rows,n))
for name in os.environ.get("FNS", "id mm fd bd").split():
    fs = [{"id": lambda arm=arm: arm.inverse_dynamics(q,v,a), "mm": lambda arm=arm: arm.mass_matrix(q),
           "fd": lambda arm=arm: arm.forward_dynamics(q,v,a), "bd": lambda arm=arm: arm.torque_breakdown(q,v,a)}[name] for arm in arms]
    r = []; ta = []; tb = []
    for p in range(P):
        order = (0, 1) if p % 2 == 0 else (1, 0)
        t = [0.0, 0.0]
        for i in order:
            t0 = time.perf_counter(); fs[i](); t[i] = time.perf_counter() - t0
        r.append(t[1] / t[0]); ta.append(t[0]); tb.append(t[1])
    r = np.array(r)
    print(f"{name}: B/A median {np.median(r):.4f} (IQR {np.percentile(r,25):.3f}-{np.percentile(r,75):.3f}); best A {min(ta)/rows*1e9:.1f} B {min(tb)/rows*1e9:.1f} ns/row")
