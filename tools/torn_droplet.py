"""The torn droplets of tests/test_tension_limit.py, with and without the tension limit: the speeds that
docs/formulation.md ("Tension limit") quotes. The set-up is the test's own (imported from it: an n^3
droplet at 5.7 mm, torn apart at a uniform expansion rate, the modern dam-break numerics, 600 steps), so
the tool and the test cannot drift apart. Seconds.

    python tools/torn_droplet.py
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_tension_limit import droplet_case, tear  # noqa: E402

from rbcsph.errors import SimulationError  # noqa: E402
from rbcsph.solver.setup import derived_constants  # noqa: E402


def main() -> None:
    for n, rate in ((2, 100.0), (2, 300.0), (3, 100.0), (3, 300.0)):
        const = derived_constants(droplet_case(n, 1.0))
        bound = math.sqrt(2.0 * -const.p_min / const.rho_min)
        v0, vmax, sim = tear(n, rate, 1.0)
        text = (f"{n}^3 droplet torn at {rate:g} 1/s: start {v0:.3f} m/s; with the limit largest {vmax:.2f} m/s "
                f"(bound start + {bound:.2f}), lowest density {sim.state.rho.min():.0f} kg/m^3; without: ")
        try:
            v0, vmax, sim = tear(n, rate, None)
            text += f"largest {vmax:.1f} m/s, lowest density {sim.state.rho.min():.0f} kg/m^3"
        except SimulationError as err:
            text += f"blew up ({str(err).splitlines()[0][:80]})"
        print(text, flush=True)


if __name__ == "__main__":
    main()
