"""Acceleration of the back-wall layer, its vertical edges, the bottom back corners and the bulk of the dam
break at t = 0, for one spacing and wall model: the lattice residual of docs/validation.md section 5 and
docs/formulation.md. Seconds at 5.7 mm.
Usage: python tools/wall_residual.py 0.0057 solver.wall_model=boundary-integral     (the built-in dam-break)
       python tools/wall_residual.py 0.0057 solver.wall_model=collisions solver.kernel_correction=off
                                             (the paper's walls; any case override KEY=VALUE may follow)
"""
import sys, numpy as np
from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.solver.simulation import Simulation
dx = float(sys.argv[1])
case = with_spacing(load_case("dam-break", sys.argv[2:]), dx)
sim = Simulation.from_case(case)
rates = sim.rates()
i = np.round(rates.position / dx - 0.5).astype(int)
nx, ny = int(round(0.114/dx)), int(round(0.228/dx))
edge = (i[:,0]==0) & ((i[:,1]==0)|(i[:,1]==ny-1)) & (i[:,2]>3) & (i[:,2] < ny-4)
face = (i[:,0]==0) & (i[:,1]>3) & (i[:,1]<ny-4) & (i[:,2]>3) & (i[:,2] < ny-4)
corner = (i[:,0]==0) & ((i[:,1]==0)|(i[:,1]==ny-1)) & (i[:,2]==0)
bulk = (i[:,0]>3)&(i[:,0]<nx-4)&(i[:,1]>3)&(i[:,1]<ny-4)&(i[:,2]>3)&(i[:,2]<ny-4)
for name, m in (("edge", edge), ("face", face), ("corner", corner), ("bulk", bulk)):
    a = rates.acceleration[m]; print(name, m.sum(), "mean acc", np.round(a.mean(axis=0), 2), "max|a|", np.abs(a).max().round(2),
          "largest magnitude", np.linalg.norm(a, axis=1).max().round(2))
