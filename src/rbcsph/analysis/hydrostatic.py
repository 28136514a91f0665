"""Still water in an open reservoir (paper section 3.1): pressure errors and the Fig. 10 figures.

The reservoir is a tank ``[0, Lx] x [0, Ly] x [0, Lz]`` (1 m x 1 m x 1 m in the paper) filled to the
depth ``H`` with water at rest. The exact gauge pressure is hydrostatic,

.. math:: P - P_0 = \\rho_0 g (H - z),

and the modified pressure of the paper's Eq. (1), :math:`P_{mod} = (P - P_0) - \\rho g (H - z)`, is
identically zero. Pressures passed to these functions are gauge pressures ``P - P0`` in Pa.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from rbcsph.analysis._figures import DPI, save_figure

from rbcsph.errors import InputError



def _positions(pos) -> np.ndarray:
    arr = np.asarray(pos, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InputError(f"pos must have shape (N, 3), got {arr.shape}")
    return arr


def _per_particle(name: str, values, n: int) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64).ravel()
    if arr.size != n:
        raise InputError(f"{name} has {arr.size} values for {n} particles")
    return arr


_save = save_figure


def hydrostatic_pressure(z, rho0: float, g: float, H: float) -> np.ndarray:
    """Exact gauge pressure ``rho0 g (H - z)`` (Pa) at heights ``z`` (m)."""
    return rho0 * g * (H - np.asarray(z, dtype=np.float64))


def _error_stats(err: np.ndarray, scale: float) -> dict:
    n = int(err.size)
    if n == 0:
        return {"rms_pa": None, "max_pa": None, "rms_rel": None, "max_rel": None, "n": 0}
    rms = float(np.sqrt(np.mean(err**2)))
    largest = float(np.max(np.abs(err)))
    return {"rms_pa": rms, "max_pa": largest, "rms_rel": rms / scale, "max_rel": largest / scale,
            "n": n}


def pressure_errors(pos, pressure, rho0: float, g: float, H: float, exclude_distance: float,
                    tank=(1.0, 1.0, 1.0)) -> dict:
    """RMS and largest error of the SPH gauge pressure against ``rho0 g (H - z)``.

    The walls are the planes ``x = 0``, ``x = Lx``, ``y = 0``, ``y = Ly``, ``z = 0`` of
    ``tank = (Lx, Ly, Lz)`` and the free surface is ``z = H``. "Interior" particles are those farther
    than ``exclude_distance`` (m) from every wall and from the free surface, i.e. where the kernel
    support is complete when ``exclude_distance`` is the support radius.

    Returns a JSON-serialisable dict::

        {"all":      {"rms_pa", "max_pa", "rms_rel", "max_rel", "n"},
         "interior": {... the same ...},
         "scale_pa": rho0 g H, "exclude_distance_m": exclude_distance}

    ``max`` is the largest absolute error; ``*_rel`` are relative to ``rho0 g H``; the metrics are
    ``None`` for an empty set.
    """
    p = _positions(pos)
    pressure = _per_particle("pressure", pressure, p.shape[0])
    scale = rho0 * g * H
    if not (math.isfinite(scale) and scale > 0.0):
        raise InputError(f"rho0 g H must be positive, got {scale}")
    lx, ly, _ = (float(v) for v in tank)
    err = pressure - hydrostatic_pressure(p[:, 2], rho0, g, H)
    distance = np.min(np.stack([p[:, 0], lx - p[:, 0], p[:, 1], ly - p[:, 1], p[:, 2],
                                H - p[:, 2]]), axis=0)
    interior = distance > exclude_distance
    return {"all": _error_stats(err, scale), "interior": _error_stats(err[interior], scale),
            "scale_pa": float(scale), "exclude_distance_m": float(exclude_distance)}


def _scatter3d(fig: Figure, slot: int, pos: np.ndarray, values: np.ndarray, cmap: str,
               norm: Normalize, title: str, cbar_label: str, edges: bool = False):
    ax = fig.add_subplot(1, 2, slot, projection="3d")
    # Thin grey edges keep the pale centre of a diverging map visible on the white background.
    sc = ax.scatter(pos[:, 0], pos[:, 1], pos[:, 2], c=values, cmap=cmap, norm=norm, s=5,
                    edgecolors="0.45" if edges else "none", linewidths=0.2 if edges else 0,
                    depthshade=False)
    ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
    extent = np.ptp(pos, axis=0) if pos.size else np.ones(3)
    ax.set_box_aspect(np.where(extent > 0, extent, 1.0))
    ax.view_init(elev=22, azim=-58)
    ax.set_title(title, fontsize=10)
    fig.colorbar(sc, ax=ax, label=cbar_label, shrink=0.65, pad=0.12)
    return ax


def plot_pressure_fields(pos, p_hydrostatic, p_modified, out_path) -> Path:
    """Two 3-D scatter panels like the paper's Fig. 10: particles at their centres coloured by
    (a) the hydrostatic pressure and (b) the modified pressure, each with its colour bar (Pa).

    The modified-pressure colour scale is symmetric about 0, ``[-m, m]`` with ``m = max |P_mod|``;
    when the field is identically zero, ``m = 1 Pa`` (all particles show the middle colour).
    """
    p = _positions(pos)
    ph = _per_particle("p_hydrostatic", p_hydrostatic, p.shape[0])
    pm = _per_particle("p_modified", p_modified, p.shape[0])
    lo, hi = (float(np.min(ph)), float(np.max(ph))) if ph.size else (0.0, 1.0)
    if hi <= lo:
        lo, hi = lo - 1.0, hi + 1.0
    m = float(np.max(np.abs(pm))) if pm.size else 0.0
    zero = not (m > 0.0)
    if zero or not math.isfinite(m):
        m = 1.0

    fig = Figure(figsize=(12.0, 5.4), layout="constrained")
    _scatter3d(fig, 1, p, ph, "viridis", Normalize(lo, hi),
               "(a) hydrostatic pressure $\\rho g (H - z)$", "pressure (Pa)")
    _scatter3d(fig, 2, p, pm, "coolwarm", Normalize(-m, m),
               "(b) modified pressure $P_{mod} = (P - P_0) - \\rho g (H - z)$"
               + ("\n(identically zero)" if zero else ""), "modified pressure (Pa)", edges=True)
    fig.suptitle(f"Still water in an open reservoir: pressure on the {p.shape[0]} particles "
                 "(centres of mass)")
    return _save(fig, out_path)


def plot_pressure_vs_depth(z, p, H: float, rho0: float, g: float, out_path,
                           label: str = "SPH", *, n_bins: int = 25) -> Path:
    """SPH gauge pressure against depth ``H - z`` beside the analytic line ``rho0 g (H - z)``.

    Left panel: every particle (small grey dots), the mean and standard deviation in ``n_bins``
    depth bins, and the analytic line. Right panel: the error ``p - rho0 g (H - z)`` against depth,
    same binning. Depth increases downwards.
    """
    z = np.asarray(z, dtype=np.float64).ravel()
    p = _per_particle("p", p, z.size)
    depth = H - z
    exact = hydrostatic_pressure(z, rho0, g, H)
    err = p - exact

    edges = np.linspace(min(0.0, depth.min()), max(H, depth.max()), n_bins + 1) if z.size else None
    centres, p_mean, p_std, e_mean, e_std = [], [], [], [], []
    if edges is not None:
        which = np.clip(np.digitize(depth, edges) - 1, 0, n_bins - 1)
        for b in range(n_bins):
            sel = which == b
            if sel.any():
                centres.append(depth[sel].mean())
                p_mean.append(p[sel].mean())
                p_std.append(p[sel].std())
                e_mean.append(err[sel].mean())
                e_std.append(err[sel].std())

    fig = Figure(figsize=(10.0, 4.8), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2, sharey=True)
    d_line = np.array([0.0, H])
    ax1.plot(p / 1e3, depth, ".", color="0.7", ms=2, label=f"{label}: particles")
    ax1.errorbar(np.array(p_mean) / 1e3, centres, xerr=np.array(p_std) / 1e3, fmt="o", ms=4,
                 color="C0", capsize=2, label=f"{label}: mean ± std per layer")
    ax1.plot(rho0 * g * d_line / 1e3, d_line, "k-", lw=1.2, label=r"analytic $\rho_0 g (H - z)$")
    ax1.set(xlabel="gauge pressure P − P0 (kPa)", ylabel="depth H − z (m)",
            title="Pressure against depth")
    ax1.invert_yaxis()
    ax1.grid(alpha=0.3)

    ax2.plot(err, depth, ".", color="0.7", ms=2, label=f"{label}: particles")
    err_bars = ax2.errorbar(e_mean, centres, xerr=e_std, fmt="o", ms=4, color="C3", capsize=2,
                            label=f"{label}: error, mean ± std per layer")
    ax2.axvline(0.0, color="k", lw=1.0)
    ax2.set(xlabel=r"error $P - P_0 - \rho_0 g (H - z)$ (Pa)", title="Error against depth")
    ax2.grid(alpha=0.3)
    handles, labels = ax1.get_legend_handles_labels()
    fig.legend(handles + [err_bars], labels + [err_bars.get_label()], loc="outside lower center",
               ncols=4, fontsize=8)
    fig.suptitle(f"Still-water reservoir, H = {H:g} m: SPH pressure vs hydrostatic "
                 f"(ρ0 g H = {rho0 * g * H:.4g} Pa)")
    return _save(fig, out_path)
