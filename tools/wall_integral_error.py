"""The largest error of the analytic wall integrals (rbcsph.walls.integrals) against brute-force quadrature.

Uses the points and the quadrature reference of tests/test_wall_integrals.py (a plane, a tank edge and
corner, a narrow channel, an obstacle's face, edge and corner, a box on the floor, a plate thinner than the
support; tensor Gauss-Legendre rules split at the particle) and prints, for each kernel, the largest error
of gamma (in units of the kernel's integral, 1) and of grad gamma (largest component, in units of G_1(0),
the whole-plane integral), with the case where it occurs; then the largest over all kernels, the figures
that the test bounds and the docs state. As a check on the reference itself, the same errors with 64 nodes
per interval instead of 48: they agree to far below the error, so what is printed is the tables' error.

Usage: python tools/wall_integral_error.py
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import test_wall_integrals as ref  # noqa: E402  (the test's points and quadrature)

from rbcsph.physics.kernels import KERNELS  # noqa: E402
from rbcsph.walls.integrals import wall_tables  # noqa: E402


def errors(nodes: int) -> dict[str, dict[str, tuple[float, str]]]:
    """{kernel: {"gamma": (largest error, case), "grad": (...)}} with ``nodes`` Gauss points per interval."""
    ref.GL_X, ref.GL_W = np.polynomial.legendre.leggauss(nodes)
    out = {}
    for kernel, info in KERNELS.items():
        scale = wall_tables(info.kid, info.support).g1[0]
        worst = {"gamma": (0.0, ""), "grad": (0.0, "")}
        for name, c in ref.CASES.items():
            lo, hi = (0.0, 0.0, 0.0), c.get("hi", (ref.BIG,) * 3)
            boxes = c.get("boxes", ())
            gamma, grad, _ = ref._computed(info, c["x"], lo, hi, boxes)
            r_gamma, r_grad = ref._reference(info.kid, info.support, c["x"], lo, hi, boxes)
            for key, err in (("gamma", abs(gamma - r_gamma)), ("grad", np.max(np.abs(grad - r_grad)) / scale)):
                if err > worst[key][0]:
                    worst[key] = (float(err), name)
        out[kernel] = worst
    return out


def main() -> None:
    base = errors(48)
    print("largest error against quadrature (gamma: of the kernel's integral; grad gamma: of G_1(0))")
    for kernel, w in base.items():
        print(f"  {kernel:12s} gamma {w['gamma'][0]:.2e} ({w['gamma'][1]})   grad gamma {w['grad'][0]:.2e} "
              f"({w['grad'][1]})")
    for key, label in (("gamma", "gamma     "), ("grad", "grad gamma")):
        print(f"largest, all kernels, {label}: {max(w[key][0] for w in base.values()):.2e}")
    fine = errors(64)
    shift = max(abs(fine[k][key][0] - base[k][key][0]) for k in base for key in ("gamma", "grad"))
    print(f"reference check: 64 nodes instead of 48 move these figures by at most {shift:.1e}")


if __name__ == "__main__":
    main()
