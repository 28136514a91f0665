r"""SPH kernels (interpolation functions) in 3-D, with their analytic gradients.

Every kernel is written as :math:`W(r, h) = \frac{\sigma}{h^3} f(q)`, :math:`q = r/h`, with compact support
:math:`q < \kappa`; its gradient with respect to :math:`\mathbf{x}_a` is

.. math:: \nabla_a W(\mathbf{x}_a - \mathbf{x}_b, h) = \frac{\sigma}{h^4} f'(q)\,\frac{\mathbf{x}_a - \mathbf{x}_b}{r}.

The solver needs, per pair, the value ``W`` and the scalar ``F = (1/r) dW/dr`` so that
:math:`\nabla_a W = F\,(\mathbf{x}_a - \mathbf{x}_b)`; :func:`kernel_w` and :func:`kernel_f` give those.
Kernels are chosen by a small integer (Numba dispatches on it without function objects), mapped from names
by :data:`KERNELS`.

References: Monaghan & Lattanzio (1985) cubic B-spline; Wendland (1995), Dehnen & Aly (2012) Wendland C2;
Morris, Fox & Zhu (1997) quintic spline; Liu & Liu (2003), *Smoothed Particle Hydrodynamics: a Meshfree
Particle Method*, ch. 3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rbcsph.errors import InputError
from rbcsph.jit import njit

CUBIC = 0
WENDLAND_C2 = 1
QUINTIC = 2


@dataclass(frozen=True)
class KernelInfo:
    """Name, Numba id and support radius (in units of h) of a kernel."""

    name: str
    kid: int
    support: float


KERNELS: dict[str, KernelInfo] = {
    "cubic": KernelInfo("cubic", CUBIC, 2.0),
    "wendland-c2": KernelInfo("wendland-c2", WENDLAND_C2, 2.0),
    "quintic": KernelInfo("quintic", QUINTIC, 3.0),
}


def kernel_info(name: str) -> KernelInfo:
    """Look a kernel up by name; unknown names raise :class:`InputError` listing the known ones."""
    try:
        return KERNELS[name]
    except KeyError:
        raise InputError(f"unknown kernel {name!r}; choose one of {', '.join(KERNELS)}") from None


# ---------------------------------------------------------------------------------------------------
# Each kernel is a shape f(q) and its derivative f'(q) (no normalisation, no h), so that the hot loops can
# evaluate W = sigma f(q) / h^3 and F = sigma f'(q) / (h^4 r) with multiplications by 1/h and 1/r
# computed once per pair (a division costs as much as ten multiplications; see docs/performance.md).
# The piecewise polynomials are written with truncated powers (x)_+ = max(x, 0) rather than branches on q:
# in a disordered flow the branch q < 1 goes either way at random, and a mispredicted branch costs more
# than the few extra multiplications.
# ---------------------------------------------------------------------------------------------------
# Cubic B-spline, support 2h, sigma_3 = 1/pi.
#   f(q) = 1 - 3/2 q^2 + 3/4 q^3      (0 <= q < 1)
#        = 1/4 (2 - q)^3              (1 <= q < 2)
# ---------------------------------------------------------------------------------------------------
CUBIC_SIGMA = 1.0 / math.pi


@njit(inline="always")
def cubic_shape(q):
    """Cubic B-spline shape f(q) = (2-q)_+^3 / 4 - (1-q)_+^3 (Monaghan & Lattanzio 1985), with
    (x)_+ = max(x, 0): the same polynomial pieces without a branch on q."""
    t2 = max(2.0 - q, 0.0)
    t1 = max(1.0 - q, 0.0)
    return 0.25 * t2 * t2 * t2 - t1 * t1 * t1


@njit(inline="always")
def cubic_shape_derivative(q):
    """Cubic B-spline f'(q) = -3/4 (2-q)_+^2 + 3 (1-q)_+^2 (= -3q + 9/4 q^2 for q < 1)."""
    t2 = max(2.0 - q, 0.0)
    t1 = max(1.0 - q, 0.0)
    return -0.75 * t2 * t2 + 3.0 * t1 * t1


# ---------------------------------------------------------------------------------------------------
# Wendland C2, support 2h, sigma_3 = 21 / (16 pi)  (Wendland 1995; support 2h as in Dehnen & Aly 2012 and
# DualSPHysics).
#   f(q) = (1 - q/2)^4 (1 + 2 q)       (0 <= q < 2)
#   f'(q) = -5 q (1 - q/2)^3
# ---------------------------------------------------------------------------------------------------
WENDLAND_C2_SIGMA = 21.0 / (16.0 * math.pi)


@njit(inline="always")
def wendland_c2_shape(q):
    """Wendland C2 shape f(q) = (1 - q/2)_+^4 (1 + 2q)."""
    t = max(1.0 - 0.5 * q, 0.0)
    t2 = t * t
    return t2 * t2 * (1.0 + 2.0 * q)


@njit(inline="always")
def wendland_c2_shape_derivative(q):
    """Wendland C2 f'(q) = -5 q (1 - q/2)_+^3."""
    t = max(1.0 - 0.5 * q, 0.0)
    return -5.0 * q * t * t * t


# ---------------------------------------------------------------------------------------------------
# Quintic spline, support 3h, sigma_3 = 1 / (120 pi)   (Morris, Fox & Zhu 1997; Liu & Liu 2003 ch. 3).
#   f(q) = (3-q)^5 - 6 (2-q)^5 + 15 (1-q)^5, each bracket only where positive.
# ---------------------------------------------------------------------------------------------------
QUINTIC_SIGMA = 1.0 / (120.0 * math.pi)


@njit(inline="always")
def _pow4(x):
    x2 = x * x
    return x2 * x2


@njit(inline="always")
def quintic_shape(q):
    """Quintic spline shape f(q) = (3-q)_+^5 - 6 (2-q)_+^5 + 15 (1-q)_+^5."""
    t3 = max(3.0 - q, 0.0)
    t2 = max(2.0 - q, 0.0)
    t1 = max(1.0 - q, 0.0)
    return _pow4(t3) * t3 - 6.0 * _pow4(t2) * t2 + 15.0 * _pow4(t1) * t1


@njit(inline="always")
def quintic_shape_derivative(q):
    """Quintic spline f'(q) = -5 (3-q)_+^4 + 30 (2-q)_+^4 - 75 (1-q)_+^4."""
    return (-5.0 * _pow4(max(3.0 - q, 0.0)) + 30.0 * _pow4(max(2.0 - q, 0.0))
            - 75.0 * _pow4(max(1.0 - q, 0.0)))


# ---------------------------------------------------------------------------------------------------
# Dispatch by kernel id.
# ---------------------------------------------------------------------------------------------------
@njit(inline="always")
def kernel_sigma(kid):
    """Normalisation sigma of kernel ``kid`` in 3-D (W = sigma f(q) / h^3)."""
    if kid == CUBIC:
        return CUBIC_SIGMA
    if kid == WENDLAND_C2:
        return WENDLAND_C2_SIGMA
    return QUINTIC_SIGMA


@njit(inline="always")
def kernel_shape(kid, q):
    """Shape f(q) of kernel ``kid``: W(r, h) = sigma f(r/h) / h^3."""
    if kid == CUBIC:
        return cubic_shape(q)
    if kid == WENDLAND_C2:
        return wendland_c2_shape(q)
    return quintic_shape(q)


@njit(inline="always")
def kernel_shape_derivative(kid, q):
    """f'(q) of kernel ``kid``: dW/dr = sigma f'(r/h) / h^4."""
    if kid == CUBIC:
        return cubic_shape_derivative(q)
    if kid == WENDLAND_C2:
        return wendland_c2_shape_derivative(q)
    return quintic_shape_derivative(q)


@njit(inline="always")
def kernel_w(kid, r, h):
    """W(r, h) for kernel ``kid`` (one of CUBIC, WENDLAND_C2, QUINTIC)."""
    inv_h = 1.0 / h
    return kernel_sigma(kid) * inv_h * inv_h * inv_h * kernel_shape(kid, r * inv_h)


@njit(inline="always")
def kernel_dw(kid, r, h):
    """dW/dr (r, h) for kernel ``kid``; negative inside the support."""
    inv_h = 1.0 / h
    inv_h2 = inv_h * inv_h
    return kernel_sigma(kid) * inv_h2 * inv_h2 * kernel_shape_derivative(kid, r * inv_h)


@njit(inline="always")
def kernel_f(kid, r, h):
    """F = (1/r) dW/dr, so that grad_a W = F (x_a - x_b); 0 at r = 0 (the gradient vanishes there)."""
    if r <= 0.0:
        return 0.0
    return kernel_dw(kid, r, h) / r


@njit(inline="always")
def kernel_f_fast(kid, q, inv_r, inv_h):
    """F = (1/r) dW/dr from q = r/h, 1/r and 1/h, with multiplications only (r > 0): the pair-loop form of
    :func:`kernel_f`, for loops that already need 1/r and 1/h."""
    inv_h2 = inv_h * inv_h
    return kernel_sigma(kid) * inv_h2 * inv_h2 * kernel_shape_derivative(kid, q) * inv_r
