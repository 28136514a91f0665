"""Where the negative readings of the face sensors P1-P4 of a spheric-test2 run come from (docs/validation.md,
section 16): the lowest readings in probes.csv and when they fall below -1 kPa, then, at every snapshot from
0.3 s where a sensor reads below -0.5 kPa, the particles in its support (on the water side of the face
x = 0.8245 m) with their share of the Shepard weight, pressure, hold, lambda (the wall-completed surface
detection), distance to the face, height, velocity and density. Seconds to a minute per run.

    python tools/face_pressure_sources.py RUN
"""
import sys, numpy as np
from rbcsph.api import Results
from rbcsph.diagnostics.probes import ProbeSampler, pressure_at
from rbcsph.solver.state import ParticleState
from rbcsph.physics.kernels import kernel_info, kernel_w
from rbcsph.physics.free_surface import detect_free_surface
run = Results(sys.argv[1])
pr = run.probes()
t = pr["t"]
for name in ("P1", "P2", "P3", "P4"):
    p = pr[name]; wet = np.isfinite(p)
    neg = wet & (p < -1000)
    if neg.any():
        i = np.nanargmin(np.where(wet, p, np.nan))
        ts = t[neg]
        print(f"{name}: lowest {p[i]:.0f} Pa at {t[i]:.4f}; below -1 kPa in {neg.sum()} of {wet.sum()} wet samples, "
              f"first {ts.min():.4f} last {ts.max():.4f}; windows:",
              np.unique(np.round(ts, 2)))
sim = run._simulation()
case = run.case
sampler = ProbeSampler(case)
info = kernel_info(case.solver.kernel)
probes = {p.name: np.array(p.point) for p in case.probes.pressure}
with run._snapshots() as f:
    steps = f.steps()
    for step in steps:
        step, tt, arrays = f.read_snapshot(step)
        if tt < 0.3: continue
        sim.state = ParticleState.from_arrays(arrays); sim.step_count = step
        row = sampler.sample(sim)
        st = sim.state
        low = [n for n in ("P1","P2","P3","P4") if np.isfinite(row[n]) and row[n] < -500]
        if not low: continue
        sim._refresh_neighbours()
        nb = sim.neighbours
        lam,_,_ = detect_free_surface(st.pos, st.mass, st.rho, st.h, nb.offsets, nb.indices, sim.const.kid,
                                      sim.const.support, sim.wall_terms(st.h, own=True), sim.planes, sim.boxes)
        p = np.empty_like(st.rho)
        from rbcsph.physics.modifiers import update_pressure
        update_pressure(st.rho, st.p_fixed, case.physics.rho0, sim.const.b, case.solver.gamma, sim.const.p_min, p)
        for n in low:
            x = probes[n]
            d = np.linalg.norm(st.pos - x, axis=1)
            idx = np.flatnonzero((d < info.support * st.h) & (st.pos[:, 0] > 0.8245))
            w = np.array([st.mass[b] / st.rho[b] * kernel_w(info.kid, d[b], st.h[b]) for b in idx])
            share = w / w.sum()
            order = np.argsort(-share)
            print(f"t={tt:.2f} {n} reads {row[n]:.0f} Pa, {len(idx)} particles, sum VW = {w.sum():.3f}; "
                  f"at p_min {np.sum(p[idx] <= sim.const.p_min + 1)}; held {st.p_fixed[idx].sum()}")
            for k in order[:6]:
                b = idx[k]
                print(f"   share {share[k]:.2f} P {p[b]:8.0f} held {st.p_fixed[b]} lam {lam[b]:.2f} "
                      f"x-face {st.pos[b,0]-0.8245:.3f} z {st.pos[b,2]:.3f} v ({st.vel[b,0]:.2f},{st.vel[b,2]:.2f}) rho {st.rho[b]:.1f}")
