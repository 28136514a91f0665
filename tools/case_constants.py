"""The derived constants of a case that docs/formulation.md and docs/validation.md quote: c0, B, the
stability limits and the Courant number, the tension limit's pressure, density and speed bound, and the
pressure scales (rho0 g H, rho0 U^2, P_atm, rho0 g a). Arithmetic only, no simulation (a second).

    python tools/case_constants.py                          # dam-break (5.7 mm)
    python tools/case_constants.py dam-break-modern --spacing 0.0114
    python tools/case_constants.py hydrostatic KEY=VALUE ...
"""

from __future__ import annotations

import argparse
import math

from rbcsph.api import load_case
from rbcsph.physics.eos import tait_density, tait_pressure
from rbcsph.solver.setup import COURANT_MAX, FORCE_MAX, VISCOUS_MAX, derived_constants

P_ATM = 101325.0  # [Pa]


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("case", nargs="?", default="dam-break")
    parser.add_argument("overrides", nargs="*", help="KEY=VALUE, as rbcsph run --set")
    parser.add_argument("--spacing", type=float)
    args = parser.parse_args(argv)
    case = load_case(args.case, args.overrides, spacing=args.spacing)
    c = derived_constants(case)
    s = case.solver
    rho0, g, height = case.physics.rho0, c.g, c.fluid_height
    u = math.sqrt(2.0 * g * height)
    dt = s.dt
    print(f"{case.name}: spacing {c.spacing * 1e3:.2f} mm, h0 = {c.h0 * 1e3:.2f} mm, fluid height H = {height:.3f} m")
    print(f"  U = sqrt(2 g H) = {u:.3f} m/s, c0 = {c.c0:.2f} m/s, B = rho0 c0^2 / gamma = {c.b / 1e3:.2f} kPa")
    limits = {"Courant": COURANT_MAX * c.h0 / c.c0, "body force": FORCE_MAX * math.sqrt(c.h0 / g)}
    if case.physics.nu > 0:
        limits["viscous"] = VISCOUS_MAX * c.h0 ** 2 / case.physics.nu
    print(f"  dt = {dt:g} s, Courant number dt c0 / h0 = {dt * c.c0 / c.h0:.3f}; limits (s): "
          + ", ".join(f"{k} {v:.3g}" for k, v in limits.items()))
    print(f"  pressure scales: rho0 g H = {rho0 * g * height:.0f} Pa, rho0 U^2 = {rho0 * u * u:.0f} Pa "
          f"(= 2 rho0 g H), P_atm = {P_ATM / (rho0 * g * height):.1f} rho0 g H")
    if len(case.fluid) == 1:
        a = case.fluid[0].hi[0] - case.fluid[0].lo[0]
        print(f"  column length a = {a:.3f} m: rho0 g a = {rho0 * g * a:.0f} Pa; "
              f"rho0 g x 0.6 spacing = {rho0 * g * 0.6 * c.spacing:.0f} Pa")
    k = s.tension_limit if s.tension_limit is not None else 1.0
    pt = k * rho0 * u * u
    rho_t = tait_density(-pt, rho0, c.b, s.gamma)
    print(f"  tension limit {k:g}{'' if s.tension_limit is not None else ' (not set in this case; shown for 1)'}: "
          f"Pt = {pt:.0f} Pa, its density rho_t = {rho_t:.1f} kg/m^3, speed bound sqrt(2 Pt / rho_t) = "
          f"{math.sqrt(2.0 * pt / rho_t):.2f} m/s")
    for rho in (457.0, 1550.0):
        print(f"  at rho = {rho:g} kg/m^3: Tait P = {tait_pressure(rho, rho0, c.b, s.gamma) / 1e3:.1f} kPa, "
              f"local sound speed c0 (rho/rho0)^((gamma-1)/2) = {(rho / rho0) ** ((s.gamma - 1) / 2):.2f} c0")


if __name__ == "__main__":
    main()
