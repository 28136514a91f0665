"""Regenerate tests/data/dam_break_22mm_300steps_d05fc13.npz: the state of the paper dam break at 22.8 mm
after 300 steps (Euler, wall_model = "collisions"), in id order. It was made with commit d05fc13, the last
version before the boundary-integral wall model; tests/test_wall_model.py checks that the collisions model
still gives it bit for bit. Usage: python tools/make_collisions_reference.py OUT.npz
"""
import sys, numpy as np
from rbcsph.case_files import load_case
from rbcsph.config import with_spacing
from rbcsph.simulation import Simulation
sim = Simulation.from_case(with_spacing(load_case("dam-break"), 0.0228))
for _ in range(300):
    sim.step()
st = sim.state; o = np.argsort(st.ids)
np.savez(sys.argv[1], pos=st.pos[o], vel=st.vel[o], rho=st.rho[o], h=st.h[o])
print(st.n, "particles")
