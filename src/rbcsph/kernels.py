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
# Cubic B-spline, support 2h, sigma_3 = 1/pi.
#   f(q) = 1 - 3/2 q^2 + 3/4 q^3      (0 <= q < 1)
#        = 1/4 (2 - q)^3              (1 <= q < 2)
# ---------------------------------------------------------------------------------------------------
@njit(inline="always")
def cubic_w(q, h):
    """Cubic B-spline value W(q h, h) in 3-D (Monaghan & Lattanzio 1985)."""
    s = 1.0 / (math.pi * h * h * h)
    if q < 1.0:
        return s * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
    if q < 2.0:
        t = 2.0 - q
        return s * 0.25 * t * t * t
    return 0.0


@njit(inline="always")
def cubic_dw(q, h):
    """Cubic B-spline radial derivative dW/dr at r = q h."""
    s = 1.0 / (math.pi * h * h * h * h)
    if q < 1.0:
        return s * (-3.0 * q + 2.25 * q * q)
    if q < 2.0:
        t = 2.0 - q
        return -s * 0.75 * t * t
    return 0.0


# ---------------------------------------------------------------------------------------------------
# Wendland C2, support 2h, sigma_3 = 21 / (16 pi).
#   f(q) = (1 - q/2)^4 (1 + 2 q)       (0 <= q < 2)
#   f'(q) = -5 q (1 - q/2)^3
# ---------------------------------------------------------------------------------------------------
@njit(inline="always")
def wendland_c2_w(q, h):
    """Wendland C2 value in 3-D (Wendland 1995; support 2h as in Dehnen & Aly 2012 / DualSPHysics)."""
    if q >= 2.0:
        return 0.0
    t = 1.0 - 0.5 * q
    t2 = t * t
    return 21.0 / (16.0 * math.pi * h * h * h) * t2 * t2 * (1.0 + 2.0 * q)


@njit(inline="always")
def wendland_c2_dw(q, h):
    """Wendland C2 radial derivative dW/dr."""
    if q >= 2.0:
        return 0.0
    t = 1.0 - 0.5 * q
    return -21.0 / (16.0 * math.pi * h * h * h * h) * 5.0 * q * t * t * t


# ---------------------------------------------------------------------------------------------------
# Quintic spline, support 3h, sigma_3 = 1 / (120 pi)   (Morris et al. 1997; Liu & Liu 2003 eq. 3.xx).
#   f(q) = (3-q)^5 - 6 (2-q)^5 + 15 (1-q)^5, each bracket only where positive.
# ---------------------------------------------------------------------------------------------------
@njit(inline="always")
def quintic_w(q, h):
    """Quintic spline value in 3-D (Morris, Fox & Zhu 1997)."""
    if q >= 3.0:
        return 0.0
    t3 = 3.0 - q
    f = t3 ** 5
    if q < 2.0:
        t2 = 2.0 - q
        f -= 6.0 * t2 ** 5
        if q < 1.0:
            t1 = 1.0 - q
            f += 15.0 * t1 ** 5
    return f / (120.0 * math.pi * h * h * h)


@njit(inline="always")
def quintic_dw(q, h):
    """Quintic spline radial derivative dW/dr."""
    if q >= 3.0:
        return 0.0
    t3 = 3.0 - q
    f = -5.0 * t3 ** 4
    if q < 2.0:
        t2 = 2.0 - q
        f += 30.0 * t2 ** 4
        if q < 1.0:
            t1 = 1.0 - q
            f -= 75.0 * t1 ** 4
    return f / (120.0 * math.pi * h * h * h * h)


# ---------------------------------------------------------------------------------------------------
# Dispatch by kernel id.
# ---------------------------------------------------------------------------------------------------
@njit(inline="always")
def kernel_w(kid, r, h):
    """W(r, h) for kernel ``kid`` (one of CUBIC, WENDLAND_C2, QUINTIC)."""
    q = r / h
    if kid == CUBIC:
        return cubic_w(q, h)
    if kid == WENDLAND_C2:
        return wendland_c2_w(q, h)
    return quintic_w(q, h)


@njit(inline="always")
def kernel_dw(kid, r, h):
    """dW/dr (r, h) for kernel ``kid``; negative inside the support."""
    q = r / h
    if kid == CUBIC:
        return cubic_dw(q, h)
    if kid == WENDLAND_C2:
        return wendland_c2_dw(q, h)
    return quintic_dw(q, h)


@njit(inline="always")
def kernel_f(kid, r, h):
    """F = (1/r) dW/dr, so that grad_a W = F (x_a - x_b); 0 at r = 0 (the gradient vanishes there)."""
    if r <= 0.0:
        return 0.0
    return kernel_dw(kid, r, h) / r
