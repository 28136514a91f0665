"""Regenerate tests/data/dam_break_22mm_300steps_d05fc13.npz: the state of the paper dam break at 22.8 mm
after 300 steps (Euler, the paper's recipe: wall_model = "collisions"), in id order. It was made with
commit d05fc13, the last version before the boundary-integral wall model (whose "dam-break" was the
paper's recipe); tests/test_wall_model.py checks that the paper's recipe still gives it to round-off
(1e-12 relative: floats stored on another machine differ in their last bits). A bit-for-bit check of a
change is a comparison of two runs on one machine: this script at the old and the new commit, then
np.array_equal. Usage: python tools/make_collisions_reference.py OUT.npz
"""
import sys, numpy as np
from rbcsph.config.case_files import load_case
from rbcsph.config.models import with_spacing
from rbcsph.solver.simulation import Simulation
sim = Simulation.from_case(with_spacing(load_case("dam-break-paper"), 0.0228))
for _ in range(300):
    sim.step()
st = sim.state; o = np.argsort(st.ids)
np.savez(sys.argv[1], pos=st.pos[o], vel=st.vel[o], rho=st.rho[o], h=st.h[o])
print(st.n, "particles")
