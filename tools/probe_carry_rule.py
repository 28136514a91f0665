"""The lowest P1-P4 of a spheric-test2 run at its snapshots, read by the hydrostatic probe rule with the
carried pressure stopped at 0 above the particle's hydrostatic surface (rbcsph.diagnostics.probes.pressure_at, the rule
now) and without that stop (the rule before; docs/validation.md, section 16).

    python tools/probe_carry_rule.py RUN
"""
import sys, numpy as np
from rbcsph.api import Results
from rbcsph.diagnostics.probes import pressure_at
from rbcsph.physics.modifiers import update_pressure
from rbcsph.solver.state import ParticleState
run = Results(sys.argv[1]); sim = run._simulation(); case = run.case
g = np.asarray(case.physics.gravity, float)
low = {"clamped": {}, "old": {}}
with run._snapshots() as f:
    for step in f.steps():
        step, t, arrays = f.read_snapshot(step)
        sim.state = ParticleState.from_arrays(arrays); st = sim.state
        p = np.empty(st.n)
        update_pressure(st.rho, st.p_fixed, case.physics.rho0, sim.const.b, case.solver.gamma, sim.const.p_min, p,
                        case.solver.surface_hold.pressure == "floor")
        vol = st.mass / st.rho
        for pr in case.probes.pressure:
            if pr.name not in ("P1", "P2", "P3", "P4"): continue
            x = np.array(pr.point)
            new = pressure_at(x, st.pos, p, vol, st.h, case.solver.kernel, sim.boxes, sim.planes, st.rho, g)
            old = pressure_at(x, st.pos, p + st.rho * ((x - st.pos) @ g), vol, st.h, case.solver.kernel, sim.boxes, sim.planes)
            for rule, v in (("clamped", new), ("old", old)):
                if np.isfinite(v):
                    low[rule][pr.name] = min(low[rule].get(pr.name, 0.0), v)
for rule in low:
    print(sys.argv[1], rule, "lowest at the snapshots:", " ".join(f"{n} {low[rule].get(n, 0)/1000:.2f}" for n in ("P1", "P2", "P3", "P4")))
