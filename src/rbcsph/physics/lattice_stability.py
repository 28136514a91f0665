r"""Linear stability of the simple cubic lattice under pressure, for a kernel and h/dx (beyond the paper;
docs/formulation.md, "Which kernel keeps the initial lattice still"; docs/history.md section 23).

In the symmetric pressure term of the standard form, a fluid at uniform pressure P is a set of particles that
repel each other by the pair potential

.. math:: U = \sum_{\text{pairs}} m^2 \frac{2P}{\rho^2} W(r_{ab}),

so that :math:`\mathbf{a}_a = -\sum_b m (2P/\rho^2) \nabla_a W_{ab}`. Every built-in case starts from a simple
cubic lattice. A displacement :math:`\mathbf{u}\,e^{i\mathbf{k}\cdot\mathbf{x}}` of it obeys
:math:`\ddot{\mathbf{u}} = -(2P/\rho) V D(\mathbf{k})\,\mathbf{u}` with the dynamical matrix

.. math:: D(\mathbf{k}) = \sum_{b \ne 0} (1 - \cos \mathbf{k}\cdot\mathbf{x}_b)\, \nabla\nabla W(\mathbf{x}_b),

so a mode grows at :math:`\sigma = \sqrt{-(2P/\rho) V \lambda}` where an eigenvalue :math:`\lambda` of D is
negative. A change of density adds a positive term to the compressive modes only; the shear modes, in
which columns or layers slide past each other, change no density at first order. Whether the lattice is
stable is so a property of the kernel and h/dx alone (with dx = 1 here). Plain NumPy: an analysis, not a
hot loop.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from rbcsph.physics.kernels import kernel_dw, kernel_info


def lattice_sites(reach: float) -> np.ndarray:
    """The sites x_b != 0 of the unit simple cubic lattice with |x_b| < reach (n x 3)."""
    n = int(np.ceil(reach))
    grid = np.arange(-n, n + 1)
    sites = np.array(list(itertools.product(grid, grid, grid)), dtype=float)
    norm = np.linalg.norm(sites, axis=1)
    return sites[(norm > 0) & (norm < reach)]


def kernel_hessians(kid: int, sites: np.ndarray, h: float) -> np.ndarray:
    """The Hessian of W at each site (n x 3 x 3):
    W''(r) e e^T + (W'(r)/r) (I - e e^T), e = x/r, W'' a central difference of the package's W' (every
    kernel here is at least C2)."""
    r = np.linalg.norm(sites, axis=1)
    e = sites / r[:, None]
    step = 1e-6 * h
    dw = np.array([kernel_dw(kid, x, h) for x in r])
    d2w = np.array([(kernel_dw(kid, x + step, h) - kernel_dw(kid, x - step, h)) / (2.0 * step) for x in r])
    radial = np.einsum("bi,bj->bij", e, e)
    return (d2w - dw / r)[:, None, None] * radial + (dw / r)[:, None, None] * np.eye(3)


def dynamical_matrix(k: np.ndarray, sites: np.ndarray, hessians: np.ndarray) -> np.ndarray:
    """D(k) = sum_b (1 - cos k.x_b) Hess W(x_b) (3 x 3)."""
    return np.einsum("b,bij->ij", 1.0 - np.cos(sites @ np.asarray(k, dtype=float)), hessians)


@dataclass(frozen=True)
class LatticeMode:
    """The least stable plane-wave mode of the lattice: the smallest eigenvalue ``eigenvalue`` of D(k)
    (dx = 1, so in units of 1/dx^5), its wave vector ``k`` (in units of pi/dx) and ``polarisation``."""

    eigenvalue: float
    k: np.ndarray
    polarisation: np.ndarray

    @property
    def stable(self) -> bool:
        """No mode grows (the smallest eigenvalue is not negative, to round-off)."""
        return self.eigenvalue >= -1e-9

    def growth_rate(self, p_over_rho: float, dx: float) -> float:
        """sigma = sqrt(-(2 P/rho) V lambda) [1/s] at pressure P/rho [m^2/s^2] and spacing dx [m] (0 if
        stable): with lambda in 1/dx^5 and V = dx^3, sigma = sqrt(-2 (P/rho) lambda) / dx."""
        return float(np.sqrt(max(-2.0 * p_over_rho * self.eigenvalue, 0.0)) / dx)


def least_stable_mode(kernel: str, h_over_dx: float, nk: int = 13) -> LatticeMode:
    """The mode of smallest eigenvalue of D(k) over an ``nk``^3 grid of k in [0, pi/dx]^3 (by the lattice's
    symmetry this covers the Brillouin zone), for ``kernel`` at h = ``h_over_dx`` dx."""
    info = kernel_info(kernel)
    sites = lattice_sites(info.support * h_over_dx)
    hessians = kernel_hessians(info.kid, sites, h_over_dx)
    best = None
    axis = np.linspace(0.0, np.pi, nk)
    for k in itertools.product(axis, axis, axis):
        if not any(k):
            continue
        values, vectors = np.linalg.eigh(dynamical_matrix(np.array(k), sites, hessians))
        if best is None or values[0] < best.eigenvalue:
            best = LatticeMode(float(values[0]), np.array(k) / np.pi, vectors[:, 0])
    return best
