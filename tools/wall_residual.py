"""Acceleration of the back-wall layer, its edges and the bulk of the paper dam break at t = 0, for one
spacing and wall model: the lattice residual of docs/validation.md section 5.
Usage: python tools/wall_residual.py 0.0057 solver.wall_model=boundary-integral
"""
import sys, numpy as np
from rbcsph.case_files import load_case
from rbcsph.config import with_spacing
from rbcsph.simulation import Simulation
dx = float(sys.argv[1])
case = with_spacing(load_case("dam-break", sys.argv[2:]), dx)
sim = Simulation.from_case(case)
rates = sim.rates()
i = np.round(rates.position / dx - 0.5).astype(int)
nx, ny = int(round(0.114/dx)), int(round(0.228/dx))
edge = (i[:,0]==0) & ((i[:,1]==0)|(i[:,1]==ny-1)) & (i[:,2]>3) & (i[:,2] < ny-4)
face = (i[:,0]==0) & (i[:,1]>3) & (i[:,1]<ny-4) & (i[:,2]>3) & (i[:,2] < ny-4)
bulk = (i[:,0]>3)&(i[:,0]<nx-4)&(i[:,1]>3)&(i[:,1]<ny-4)&(i[:,2]>3)&(i[:,2]<ny-4)
for name, m in (("edge", edge), ("face", face), ("bulk", bulk)):
    a = rates.acceleration[m]; print(name, m.sum(), "mean acc", np.round(a.mean(axis=0), 2), "max|a|", np.abs(a).max().round(2))
