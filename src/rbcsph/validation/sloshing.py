r"""Sloshing in a rectangular tank: free decay of the first mode and forced surge near resonance (issue 17).

``rbcsph validate sloshing-decay`` (built-in case ``sloshing-decay``) and ``rbcsph validate sloshing-forced``
(``sloshing-forced``) run the case through :func:`rbcsph.solver.runner.run_case` and read the free-surface elevation
at the two gauges near the end walls (``probes.csv``; the gauges are fixed to the tank, ``probes.frame =
"tank"``), as ``eta = h - d``, ``d`` the mean depth.

**Linear theory** (potential flow, small amplitude; Faltinsen & Timokha, *Sloshing*, Cambridge University
Press 2009, chapter 5, the linear modal theory for a rectangular tank; Faltinsen, J. Ship Res. 22, 1978). A
tank of length ``L`` along x (x from 0 at the wall at ``tank.origin``), mean depth ``d``, has the natural modes
:math:`\eta_n = \cos(k_n x)`, :math:`k_n = n\pi/L`, of frequencies

.. math:: \omega_n^2 = g\,k_n \tanh(k_n d),

so the first natural period is :math:`T_1 = 2\pi/\omega_1`. For a tank moving along x by :math:`X(t)` the
flow relative to the tank has the potential :math:`\phi = \sum_n \dot b_n(t)\,\cos(k_n x)\,\cosh(k_n(z + d))
/ (k_n \sinh(k_n d))`, the elevation :math:`\eta = \sum_n b_n(t)\cos(k_n x)`; the linear free-surface
conditions in the tank's frame, :math:`\partial_t\phi + g\eta + \ddot X x = 0` (Bernoulli with the inertial
force :math:`-\ddot X`) and :math:`\partial_t\eta = \partial_z\phi` at z = 0, projected on the modes (with
:math:`x - L/2 = -\sum_{n\ \mathrm{odd}} (4L/(n^2\pi^2)) \cos(k_n x)`) give for each mode

.. math:: \ddot b_n + 2\zeta\omega_n \dot b_n + \omega_n^2 b_n = \frac{4L}{n^2\pi^2}\,\frac{\omega_n^2}{g}\,
          \ddot X(t) \quad (n \text{ odd}), \qquad b_n = 0 \quad (n \text{ even}),

(``zeta`` = 0 in potential flow; with ``zeta`` a linear damping of each mode). A tank accelerating steadily
gives :math:`b_n = (4L/(n^2\pi^2))\ddot X/g`, summing to the tilted plane :math:`\eta = -(\ddot X/g)(x - L/2)`.
For :math:`X = X_0 \sin\Omega t` the steady state is :math:`b_n = -\frac{4L}{n^2\pi^2}\frac{\omega_n^2
\Omega^2 X_0/g}{\omega_n^2 - \Omega^2}\sin\Omega t`: at 0.9 and 1.1 times :math:`\omega_1` the first mode is
5 and 6.7 times ``X0`` here.

**What is compared (forced).** Near resonance the free oscillation at :math:`\omega_1` that the start sets off
beats with the forced one over :math:`2\pi/|\omega_1 - \Omega|` (9 s at 0.9) and decays only as slowly as the
damping lets it, so within a run there is no steady state to read. The SPH elevation is therefore compared
with the linear solution of the *same* motion from rest: the modal equations above integrated with the tank's
acceleration :math:`\ddot X(t)` of :mod:`rbcsph.walls.motion` (the ramp included), from :math:`b_n = \dot b_n = 0`
(flat water at rest in the tank at t = 0), 8 odd modes, at the gauges' x. The measure is the amplitude of
each forcing period, half of max - min of the elevation over it (:func:`cycle_amplitudes`), and the target is
on the largest of them after the ramp: within 15 % of the theory's. It is taken on the antisymmetric part of
the two gauges, :math:`(\eta_{left} - \eta_{right})/2` (the gauges stand symmetrically about the middle): the
linear surge response has odd modes only, antisymmetric about the middle, while the symmetric part of the SPH
gauges is what linear theory has not, chiefly the settling of the water started on a lattice (its level
falls by a few mm in the first half second, the same at both ends: measured). Each gauge alone is reported
too. The theory with ``zeta`` = 0 is the reference; one with a given damping ratio (``--zeta``, e.g. the free
decay's) can be shown beside.

**Free decay.** The water starts at rest from the first mode's surface (``[fluid.surface]``, cosine, mode 1).
The antisymmetric part of the two gauges, :math:`s = (\eta_{left} - \eta_{right})/2`, holds the odd modes
only (the first, and what the start puts in the third and higher) and none of a common offset. Fitted by
least squares (scipy ``curve_fit``) with :math:`s = c + A e^{-\zeta\omega_n t}\cos(\omega_d t + \varphi)`,
:math:`\omega_d = \omega_n\sqrt{1 - \zeta^2}`; the period reported is the damped one, :math:`2\pi/\omega_d`,
checked against the mean interval between up-crossings, and the damping as :math:`\zeta` and as the
logarithmic decrement :math:`\delta = 2\pi\zeta/\sqrt{1 - \zeta^2}` (and from successive extremes).
Target: the period within 2 % of :math:`T_1`. Cross-check (where the run has snapshots): the same fit to the
first mode read from the water's horizontal centre of mass (:func:`centre_of_mass_mode`), a measure of the
whole water that no gauge rule enters and the third mode only at 1/9 (the gauges 0.04 m from the walls see it
at 0.81).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from rbcsph.config.case_files import load_case
from rbcsph.config.models import Case

#: Target of the free decay: the period within this fraction of the linear T1.
PERIOD_TARGET = 0.02
#: Target of the forced runs: the largest forcing-period amplitude within this fraction of linear theory.
AMPLITUDE_TARGET = 0.15
#: Odd modes summed in the forced linear solution (the 15th adds 1/225 of the first's static part).
FORCED_MODES = 8
#: The name of the antisymmetric part of the two gauges, on which the forced target is.
ANTI = "(left - right)/2"
#: The forcing frequency ratios Omega / omega_1 of the forced runs, and their tank amplitude [m] ...
FORCED_RATIOS = (0.9, 1.1)
FORCED_AMPLITUDE = 0.002
#: ... and the larger amplitude shown as a figure (no target), at this ratio.
LARGE_AMPLITUDE = 0.01
LARGE_RATIO = 0.9


# --------------------------------------------------------------------------------------------------
# Linear theory
# --------------------------------------------------------------------------------------------------
def natural_frequency(length: float, depth: float, g: float, mode: int = 1) -> float:
    """omega_n = sqrt(g k_n tanh(k_n d)), k_n = n pi / L [rad/s] (module docstring)."""
    k = mode * math.pi / length
    return math.sqrt(g * k * math.tanh(k * depth))


def linear_period(length: float, depth: float, g: float, mode: int = 1) -> float:
    """T_n = 2 pi / omega_n [s]."""
    return 2.0 * math.pi / natural_frequency(length, depth, g, mode)


def forced_elevation(t, x, length: float, depth: float, g: float, acceleration, zeta: float = 0.0,
                     modes: int = FORCED_MODES) -> np.ndarray:
    """Linear elevation eta(t, x) [m] of a tank moving along x with the acceleration ``acceleration(t)``
    [m/s^2], from rest: the modal equations of the module docstring for the first ``modes`` odd modes,
    integrated by scipy ``solve_ivp`` (DOP853, rtol 1e-9) on the times ``t`` (from t = 0); ``x`` [m] from the
    wall at the tank's origin, a scalar or an array (then the result is ``(len(t), len(x))``)."""
    from scipy.integrate import solve_ivp

    t = np.asarray(t, dtype=float)
    xs = np.atleast_1d(np.asarray(x, dtype=float))
    ns = [2 * j + 1 for j in range(modes)]
    w = np.array([natural_frequency(length, depth, g, n) for n in ns])
    force = np.array([4.0 * length / (n * n * math.pi ** 2) for n in ns]) * w * w / g

    def rhs(time, y):
        b, v = y[:modes], y[modes:]
        return np.concatenate([v, force * acceleration(time) - 2.0 * zeta * w * v - w * w * b])

    sol = solve_ivp(rhs, (0.0, float(t[-1])), np.zeros(2 * modes), method="DOP853", t_eval=t, rtol=1e-9,
                    atol=1e-12, max_step=0.05 * 2.0 * math.pi / w[-1])
    shapes = np.cos(np.outer(np.array(ns) * math.pi / length, xs))  # (modes, len(x))
    eta = sol.y[:modes].T @ shapes
    return eta[:, 0] if np.ndim(x) == 0 else eta


def steady_amplitude(length: float, depth: float, g: float, omega: float, x0: float, x: float,
                     modes: int = FORCED_MODES) -> float:
    """|eta| of the steady linear response at ``x`` to X = x0 sin(omega t) (module docstring) [m]."""
    total = 0.0
    for j in range(modes):
        n = 2 * j + 1
        wn = natural_frequency(length, depth, g, n)
        total += -4.0 * length / (n * n * math.pi ** 2) * wn * wn * omega * omega * x0 / g / (wn * wn - omega * omega) \
            * math.cos(n * math.pi * x / length)
    return abs(total)


# --------------------------------------------------------------------------------------------------
# Signals
# --------------------------------------------------------------------------------------------------
def up_crossings(t, y) -> np.ndarray:
    """Times where ``y`` crosses 0 upwards, linearly interpolated."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    k = np.flatnonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))
    return t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])


def extremes(t, y) -> tuple[np.ndarray, np.ndarray]:
    """``(times, values)`` of the largest |y| of each half cycle (between successive zero crossings)."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    sign = np.sign(y)
    cuts = np.flatnonzero(sign[1:] != sign[:-1]) + 1
    times, values = [], []
    for a, b in zip(cuts[:-1], cuts[1:]):  # whole half cycles only
        k = a + int(np.argmax(np.abs(y[a:b])))
        times.append(t[k])
        values.append(y[k])
    return np.array(times), np.array(values)


def fit_decay(t, y, period_guess: float) -> dict:
    """Least-squares fit of ``y = c + A exp(-zeta w t) cos(w sqrt(1 - zeta^2) t + phi)`` (module docstring):
    the damped period, zeta, the log decrement, the amplitude, and the RMS residual; plus the period from
    the up-crossings and the log decrement from successive extremes."""
    from scipy.optimize import curve_fit

    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    ok = np.isfinite(y)
    t, y = t[ok], y[ok]

    def model(tt, c, a, w, zeta, phi):
        return c + a * np.exp(-zeta * w * tt) * np.cos(w * math.sqrt(max(1.0 - zeta * zeta, 1e-12)) * tt + phi)

    w0 = 2.0 * math.pi / period_guess
    a0 = float(np.max(np.abs(y - np.mean(y))))
    params, _ = curve_fit(model, t, y, p0=[float(np.mean(y)), a0, w0, 0.01, 0.0], maxfev=20000)
    c, a, w, zeta, phi = (float(v) for v in params)
    if a < 0:
        a, phi = -a, phi + math.pi
    wd = w * math.sqrt(1.0 - zeta * zeta)
    residual = float(np.sqrt(np.mean((model(t, *params) - y) ** 2)))
    ups = up_crossings(t, y - c)
    _, ext = extremes(t, y - c)
    ratios = np.abs(ext[:-1]) / np.abs(ext[1:]) if len(ext) > 1 else np.array([])
    return {"period_s": 2.0 * math.pi / wd, "natural_period_s": 2.0 * math.pi / w, "zeta": zeta,
            "log_decrement": 2.0 * math.pi * zeta / math.sqrt(1.0 - zeta * zeta), "amplitude_m": a,
            "offset_m": c, "rms_residual_m": residual,
            "crossing_period_s": float(np.mean(np.diff(ups))) if len(ups) > 1 else math.nan,
            "crossings": int(len(ups)),
            # successive half-cycle extremes: two per period, so the decrement per period is twice the mean
            "extremes_log_decrement": float(2.0 * np.mean(np.log(ratios))) if len(ratios) else math.nan}


def centre_of_mass_mode(x_cm, length: float, depth: float) -> np.ndarray:
    r"""The first mode's amplitude [m] read from the water's horizontal centre of mass ``x_cm`` [m, from the
    wall at the tank's origin], a measure of the whole water that no gauge rule enters.

    For :math:`\eta = \sum_n b_n \cos(n\pi x/L)` over the mean depth ``d`` (linear, uniform density), the
    mass moved shifts the centre by :math:`x_{cm} - L/2 = (1/(L d))\int_0^L (x - L/2)\,\eta\,dx =
    -(2L/(\pi^2 d))\sum_{n\ \mathrm{odd}} b_n/n^2` (the even modes leave it), so
    :math:`-(\pi^2 d/(2L))(x_{cm} - L/2) = b_1 + b_3/9 + b_5/25 + \dots`: the first mode with a ninth of the
    third (at a gauge 0.04 m from a 0.6 m tank's wall the third mode enters at 0.81 of its amplitude)."""
    return -(math.pi ** 2 * depth / (2.0 * length)) * (np.asarray(x_cm, dtype=float) - 0.5 * length)


def centre_of_mass_series(path, origin_x: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``(t, x_cm)`` [s, m]: the mass-weighted mean x of the particles (from ``origin_x``) at every snapshot
    of ``snapshots.h5`` at ``path``."""
    from rbcsph.io import SnapshotFile

    times, xs = [], []
    with SnapshotFile(path, mode="r") as f:
        for step in f.steps():
            _, t, arrays = f.read_snapshot(step)
            m = arrays["mass"]
            times.append(t)
            xs.append(float(np.sum(m * arrays["pos"][:, 0]) / np.sum(m)) - origin_x)
    return np.array(times), np.array(xs)


def cycle_amplitudes(t, y, period: float, t_from: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``(centres, amplitudes)``: over each whole window of ``period`` from ``t_from``, half of max - min of
    ``y`` [same unit]."""
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    n = int(math.floor((t[-1] - t_from) / period + 1e-9))
    centres, amps = [], []
    for k in range(n):
        a, b = t_from + k * period, t_from + (k + 1) * period
        sel = (t >= a - 1e-12) & (t <= b + 1e-12) & np.isfinite(y)
        if np.count_nonzero(sel) < 3:
            continue
        centres.append(0.5 * (a + b))
        amps.append(0.5 * float(np.max(y[sel]) - np.min(y[sel])))
    return np.array(centres), np.array(amps)


# --------------------------------------------------------------------------------------------------
# Runs
# --------------------------------------------------------------------------------------------------
def tank_geometry(case: Case) -> dict:
    """Length, mean depth (fluid[0] top above the floor), g and the gauges' x from the tank's wall at its
    origin, of a sloshing case (gauges named first the left, then the right)."""
    t = case.tank
    g = math.sqrt(sum(c * c for c in case.physics.gravity))
    depth = case.fluid[0].hi[2] - t.origin[2]
    gauges = case.probes.gauges
    if len(gauges) < 2:
        raise ValueError(f"case {case.name!r}: a sloshing validation needs two gauges (left, right)")
    return {"length": t.size[0], "depth": depth, "g": g, "gauges": [gg.name for gg in gauges[:2]],
            "gauge_x": [gg.x - t.origin[0] for gg in gauges[:2]]}


def _same_run(folder: Path, case: Case) -> bool:
    """A finished run of exactly ``case`` is in ``folder`` (its summary.json)."""
    path = folder / "summary.json"
    if not path.exists():
        return False
    summary = json.loads(path.read_text())
    return summary.get("error") is None and summary.get("inputs") == case.model_dump(mode="json") and \
        abs(summary["run"]["t_end_s"] - case.solver.t_end) < 0.5 * case.solver.dt


def run_or_reuse(case: Case, folder: Path, reuse: bool = True, threads: int | None = 1,
                 partial: bool = False) -> dict:
    """Run ``case`` into ``folder`` (unless a finished run of the same case is there and ``reuse``); return
    the probes as arrays (``t`` and one per gauge). ``partial``: never run, read the probes the folder has
    (a run still going, or stopped early: the validation then covers the time it reached)."""
    from rbcsph.io import read_timeseries
    from rbcsph.solver.runner import run_case

    if partial:
        if not (folder / "probes.csv").exists():
            raise RuntimeError(f"--partial: no probes.csv in {folder}")
    elif not (reuse and _same_run(folder, case)):
        summary = run_case(case, folder, progress=False, threads=threads, figures=False)
        if summary.get("error"):
            raise RuntimeError(f"the run of {case.name} failed: {summary['error']}")
    data = read_timeseries(folder / "probes.csv")
    return {k: np.asarray(v, dtype=float) for k, v in data.items()}


def elevations(case: Case, probes: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t, eta_left, eta_right)`` [s, m]: the gauges' heights less the mean depth."""
    geo = tank_geometry(case)
    left, right = geo["gauges"]
    return probes["t"], probes[left] - geo["depth"], probes[right] - geo["depth"]


def _at_spacing(name: str, spacing: float | None, overrides=()) -> list[str]:
    """The overrides of the built-in ``name`` at ``spacing`` (every fluid block's, first, so that the user's
    ``overrides`` such as ``solver.dt`` are checked at it) followed by ``overrides``."""
    if spacing is None:
        return list(overrides)
    blocks = len(load_case(name).fluid)
    return [f"fluid[{j}].spacing={float(spacing)!r}" for j in range(blocks)] + list(overrides)


def decay_case(spacing: float | None = None, overrides=()) -> Case:
    """The built-in ``sloshing-decay`` at ``spacing`` if given, with ``overrides`` (``--set``)."""
    return load_case("sloshing-decay", _at_spacing("sloshing-decay", spacing, overrides))


def validate_decay(out: Path, spacing: float | None = None, t_end: float | None = None, overrides=(),
                   reuse: bool = True, threads: int | None = 1) -> dict:
    """Run (or reuse) the free decay, fit, write ``sloshing_decay.json``, ``.md``, ``.png`` (and the side
    views and GIF of the run, :mod:`rbcsph.analysis.views`) in ``out``; return the numbers."""
    case = decay_case(spacing, overrides)
    if t_end is not None:
        case = Case.model_validate({**case.model_dump(), "solver": {**case.solver.model_dump(), "t_end": t_end}})
    out = Path(out)
    folder = out / f"run-{case.spacing * 1e3:g}mm"
    probes = run_or_reuse(case, folder, reuse, threads)
    t, left, right = elevations(case, probes)
    geo = tank_geometry(case)
    t1 = linear_period(geo["length"], geo["depth"], geo["g"])
    anti = 0.5 * (left - right)
    fit = fit_decay(t, anti, t1)
    fit_left, fit_right = fit_decay(t, left, t1), fit_decay(t, right, t1)
    surface = case.fluid[0].surface
    a0 = surface.amplitude if surface is not None and surface.kind == "cosine" else math.nan
    expected = [a0 * math.cos(math.pi * x / geo["length"]) for x in geo["gauge_x"]]
    result = {
        "case": case.name, "spacing_m": case.spacing, "t_end_s": case.solver.t_end, "dt_s": case.solver.dt,
        "wall_model": case.solver.wall_model, "recipe": case.solver.recipe,
        "length_m": geo["length"], "depth_m": geo["depth"], "gauge_x_m": geo["gauge_x"],
        "initial_amplitude_m": a0, "initial_elevation_at_gauges_m": expected,
        "linear_period_s": t1, "fit": fit, "fit_left": fit_left, "fit_right": fit_right,
        "period_error": fit["period_s"] / t1 - 1.0, "period_target": PERIOD_TARGET,
        "crossing_period_error": fit["crossing_period_s"] / t1 - 1.0,
        "series": {"t": t.tolist(), "left": left.tolist(), "right": right.tolist()},
        "run_folder": str(folder),
    }
    result["period_target_met"] = abs(result["period_error"]) <= PERIOD_TARGET
    snapshots = folder / "snapshots.h5"
    if snapshots.exists():  # the cross-check of the gauges: the first mode from the centre of mass
        ts, xcm = centre_of_mass_series(snapshots, case.tank.origin[0])
        b1 = centre_of_mass_mode(xcm, geo["length"], geo["depth"])
        if len(ts) >= 8:
            result["fit_centre_of_mass"] = fit_decay(ts, b1, t1)
            result["period_error_centre_of_mass"] = result["fit_centre_of_mass"]["period_s"] / t1 - 1.0
            result["series"]["t_snapshots"] = ts.tolist()
            result["series"]["mode1_centre_of_mass"] = b1.tolist()
    _decay_outputs(result, out)
    _views(case, folder, out, "sloshing_decay")
    return result


def forced_case(ratio: float, amplitude: float, spacing: float | None = None, overrides=()) -> Case:
    """``sloshing-forced`` forced at ``ratio`` times the first natural frequency (``tank.motion.period =
    T1 / ratio``) with the tank amplitude ``amplitude`` [m] along x."""
    overrides = _at_spacing("sloshing-forced", spacing, overrides)
    geo = tank_geometry(load_case("sloshing-forced", overrides))
    period = linear_period(geo["length"], geo["depth"], geo["g"]) / ratio
    return load_case("sloshing-forced", [*overrides, f"tank.motion.period={period!r}",
                                         f"tank.motion.amplitude=[{amplitude!r}, 0.0, 0.0]"])


def forced_run(case: Case, folder: Path, reuse: bool, threads: int | None, zeta: float | None,
               partial: bool = False) -> dict:
    """One forced run against the linear solution (module docstring)."""
    from rbcsph.walls.motion import motion_from_config

    probes = run_or_reuse(case, folder, reuse, threads, partial)
    t, left, right = elevations(case, probes)
    geo = tank_geometry(case)
    motion = motion_from_config(case.tank.motion, "tank.motion")
    m = case.tank.motion
    period, ramp = m.period, m.ramp
    w1 = natural_frequency(geo["length"], geo["depth"], geo["g"])
    ratio = 2.0 * math.pi / period / w1

    def accel(time):
        return float(motion.pose(time).acceleration[0])

    theory = forced_elevation(t, geo["gauge_x"], geo["length"], geo["depth"], geo["g"], accel)
    damped = forced_elevation(t, geo["gauge_x"], geo["length"], geo["depth"], geo["g"], accel, zeta) \
        if zeta else None
    start = ramp
    out = {"ratio": ratio, "period_s": period, "ramp_s": ramp, "tank_amplitude_m": m.amplitude[0],
           "folder": str(folder), "t": t.tolist(), "t_reached_s": float(t[-1]), "gauges": {}}
    series = [(name, geo["gauge_x"][k], eta, theory[:, k], None if damped is None else damped[:, k])
              for k, (name, eta) in enumerate(zip(geo["gauges"], (left, right)))]
    series.append(("(left - right)/2", geo["gauge_x"][0], 0.5 * (left - right), 0.5 * (theory[:, 0] - theory[:, 1]),
                   None if damped is None else 0.5 * (damped[:, 0] - damped[:, 1])))
    if t[-1] < start + period:
        raise RuntimeError(f"{folder}: the run reaches t = {t[-1]:.3g} s, not one whole forcing period after the "
                           f"ramp (to t = {start + period:.3g} s)")
    for name, x, eta, th, dth in series:
        c_sph, a_sph = cycle_amplitudes(t, eta, period, start)
        _, a_th = cycle_amplitudes(t, th, period, start)
        g = {"x_m": x, "eta": eta.tolist(), "theory": th.tolist(),
             "cycle_t": c_sph.tolist(), "cycle_sph_m": a_sph.tolist(), "cycle_theory_m": a_th.tolist(),
             "max_cycle_sph_m": float(np.max(a_sph)), "max_cycle_theory_m": float(np.max(a_th)),
             "steady_theory_m": steady_amplitude(geo["length"], geo["depth"], geo["g"], 2 * math.pi / period,
                                                 m.amplitude[0], x)}
        g["max_cycle_error"] = g["max_cycle_sph_m"] / g["max_cycle_theory_m"] - 1.0
        g["mean_cycle_error"] = float(np.mean(np.abs(a_sph / a_th - 1.0)))
        if dth is not None:
            _, a_d = cycle_amplitudes(t, dth, period, start)
            g["damped_theory"] = dth.tolist()
            g["cycle_damped_theory_m"] = a_d.tolist()
            g["max_cycle_damped_theory_m"] = float(np.max(a_d))
            g["max_cycle_error_damped"] = g["max_cycle_sph_m"] / g["max_cycle_damped_theory_m"] - 1.0
        out["gauges"][name] = g
    return out


def validate_forced(out: Path, ratios=FORCED_RATIOS, amplitude: float = FORCED_AMPLITUDE,
                    large_amplitude: float | None = LARGE_AMPLITUDE, spacing: float | None = None,
                    overrides=(), reuse: bool = True, threads: int | None = 1,
                    zeta: float | None = None, partial: bool = False) -> dict:
    """The forced runs at ``ratios`` (amplitude ``amplitude``) against linear theory, and one at
    ``large_amplitude`` (ratio :data:`LARGE_RATIO`, no target); ``zeta``: a damping ratio for the damped
    theory shown beside (e.g. the free decay's); outputs ``sloshing_forced.json``, ``.md``, ``.png``,
    ``sloshing_forced_large.png`` in ``out``."""
    out = Path(out)
    runs = []
    for ratio in ratios:
        case = forced_case(ratio, amplitude, spacing, overrides)
        folder = out / f"run-r{ratio:.2f}-a{amplitude * 1e3:g}mm"
        runs.append(forced_run(case, folder, reuse, threads, zeta, partial))
    large = None
    if large_amplitude:
        case = forced_case(LARGE_RATIO, large_amplitude, spacing, overrides)
        folder = out / f"run-r{LARGE_RATIO:.2f}-a{large_amplitude * 1e3:g}mm"
        large = forced_run(case, folder, reuse, threads, zeta, partial)
        _views(case, folder, out, "sloshing_forced_large")
    case0 = forced_case(ratios[0], amplitude, spacing, overrides)
    result = {"case": "sloshing-forced", "spacing_m": case0.spacing, "dt_s": case0.solver.dt,
              "t_end_s": case0.solver.t_end, "wall_model": case0.solver.wall_model,
              "recipe": case0.solver.recipe, "zeta": zeta, "amplitude_target": AMPLITUDE_TARGET,
              "linear_period_s": linear_period(*(tank_geometry(case0)[k] for k in ("length", "depth", "g"))),
              "runs": runs, "large": large}
    result["target_met"] = all(abs(r["gauges"][ANTI]["max_cycle_error"]) <= AMPLITUDE_TARGET for r in runs)
    _forced_outputs(result, out)
    return result


# --------------------------------------------------------------------------------------------------
# Outputs
# --------------------------------------------------------------------------------------------------
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _views(case: Case, folder: Path, out: Path, stem: str) -> None:
    """Side views and GIF of a run from its snapshots, in the frame ``output.view_frame``."""
    from rbcsph.analysis.views import draw_case_views

    draw_case_views(case, folder / "snapshots.h5", out, stem)


def _decay_outputs(result: dict, out: Path) -> None:
    plt = _plt()
    out.mkdir(parents=True, exist_ok=True)
    (out / "sloshing_decay.json").write_text(json.dumps(result, indent=1))
    (out / "sloshing_decay.md").write_text(decay_markdown(result))
    s = result["series"]
    t = np.array(s["t"])
    fit = result["fit"]
    fig, ax = plt.subplots(figsize=(10, 4))
    ax.plot(t, 1e3 * np.array(s["left"]), lw=1.0, label=f"gauge x = {result['gauge_x_m'][0]:g} m")
    ax.plot(t, 1e3 * np.array(s["right"]), lw=1.0, label=f"gauge x = {result['gauge_x_m'][1]:g} m")
    wn = 2 * math.pi / fit["natural_period_s"]
    anti = 0.5 * (np.array(s["left"]) - np.array(s["right"]))
    ax.plot(t, 1e3 * anti, "k", lw=0.6, alpha=0.5, label="(left - right) / 2")
    env = fit["amplitude_m"] * np.exp(-fit["zeta"] * wn * t)
    ax.plot(t, 1e3 * (fit["offset_m"] + env), "k--", lw=0.8, label="fitted envelope")
    ax.plot(t, 1e3 * (fit["offset_m"] - env), "k--", lw=0.8)
    a = result["initial_elevation_at_gauges_m"][0]
    t1 = result["linear_period_s"]
    ax.plot(t, 1e3 * a * np.cos(2 * math.pi * t / t1), ":", color="grey", lw=1.0,
            label=f"linear, undamped: T1 = {t1:.4f} s")
    ax.set(xlabel="t [s]", ylabel="elevation [mm]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=3, loc="lower left")
    ax.set_title(f"Sloshing free decay, dx = {1e3 * result['spacing_m']:g} mm, {result['wall_model']}: period "
                 f"{fit['period_s']:.4f} s ({100 * result['period_error']:+.2f} % of T1), zeta = {fit['zeta']:.4f}",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "sloshing_decay.png", dpi=120)
    plt.close(fig)


def decay_markdown(r: dict) -> str:
    f = r["fit"]
    rows = ["| | value |", "|---|---|",
            f"| linear first period T1 = 2 pi / sqrt(g k tanh(k d)) | {r['linear_period_s']:.4f} s |",
            f"| fitted damped period, (left - right)/2 | {f['period_s']:.4f} s ({100 * r['period_error']:+.2f} %) |",
            f"| mean up-crossing interval | {f['crossing_period_s']:.4f} s ({100 * r['crossing_period_error']:+.2f} %)"
            f", {f['crossings']} crossings |",
            f"| fitted period, left / right gauge alone | {r['fit_left']['period_s']:.4f} / "
            f"{r['fit_right']['period_s']:.4f} s |",
            f"| damping ratio zeta (fit) | {f['zeta']:.4f} |",
            f"| log decrement (fit) / (successive extremes) | {f['log_decrement']:.4f} / "
            f"{f['extremes_log_decrement']:.4f} |",
            f"| fitted initial amplitude / linear at the gauges | {1e3 * f['amplitude_m']:.2f} mm / "
            f"{1e3 * r['initial_elevation_at_gauges_m'][0]:.2f} mm |",
            f"| RMS residual of the fit | {1e3 * f['rms_residual_m']:.2f} mm |"]
    if "fit_centre_of_mass" in r:
        c = r["fit_centre_of_mass"]
        rows.append(f"| cross-check: first mode from the centre of mass (snapshots), fitted period, zeta | "
                    f"{c['period_s']:.4f} s ({100 * r['period_error_centre_of_mass']:+.2f} %), {c['zeta']:.4f} |")
    verdict = "met" if r["period_target_met"] else "MISSED"
    rows.append(f"\nPeriod target (within {100 * r['period_target']:g} % of T1): {verdict}. "
                f"dx = {1e3 * r['spacing_m']:g} mm, dt = {r['dt_s']:g} s, to t = {r['t_end_s']:g} s, wall model "
                f"{r['wall_model']} (recipe {r['recipe']}).")
    return "\n".join(rows) + "\n"


def _forced_outputs(result: dict, out: Path) -> None:
    plt = _plt()
    out.mkdir(parents=True, exist_ok=True)
    (out / "sloshing_forced.json").write_text(json.dumps(result, indent=1))
    (out / "sloshing_forced.md").write_text(forced_markdown(result))
    runs = result["runs"]
    fig, axes = plt.subplots(len(runs), 1, figsize=(10, 3.3 * len(runs)), squeeze=False)
    for ax, run in zip(axes[:, 0], runs):
        t = np.array(run["t"])
        for (name, g), colour in zip(run["gauges"].items(), ("C0", "C1", "k")):
            ax.plot(t, 1e3 * np.array(g["eta"]), color=colour, lw=1.0 if name == ANTI else 0.6,
                    label=f"SPH, {name}" + ("" if name == ANTI else f" (x = {g['x_m']:g} m)"))
            ax.plot(t, 1e3 * np.array(g["theory"]), color=colour, lw=0.8, ls="--",
                    label=f"linear theory from rest, {name}")
            if "damped_theory" in g:
                ax.plot(t, 1e3 * np.array(g["damped_theory"]), color=colour, lw=0.6, ls=":",
                        label=f"linear, zeta = {result['zeta']:.4f}")
        anti = run["gauges"][ANTI]
        ax.set_title(f"surge at {run['ratio']:.2f} omega_1, X0 = {1e3 * run['tank_amplitude_m']:g} mm: largest "
                     f"period amplitude of {ANTI}, SPH / theory - 1 = {100 * anti['max_cycle_error']:+.1f} %",
                     fontsize=10)
        ax.axvline(run["ramp_s"], color="grey", lw=0.6, ls=":")
        ax.set(xlabel="t [s]", ylabel="elevation [mm]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2, loc="lower left")
    fig.suptitle(f"Forced sloshing, dx = {1e3 * result['spacing_m']:g} mm, wall model {result['wall_model']}",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "sloshing_forced.png", dpi=120)
    plt.close(fig)
    large = result["large"]
    if large is not None:
        fig, ax = plt.subplots(figsize=(10, 3.6))
        t = np.array(large["t"])
        for (name, g), colour in zip(large["gauges"].items(), ("C0", "C1", "k")):
            ax.plot(t, 1e3 * np.array(g["eta"]), color=colour, lw=1.0, label=f"SPH, {name}")
            ax.plot(t, 1e3 * np.array(g["theory"]), color=colour, lw=0.8, ls="--", label=f"linear theory, {name}")
        ax.set(xlabel="t [s]", ylabel="elevation [mm]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=2)
        ax.set_title(f"Forced sloshing at {large['ratio']:.2f} omega_1, larger amplitude X0 = "
                     f"{1e3 * large['tank_amplitude_m']:g} mm (nonlinear: no target)", fontsize=10)
        fig.tight_layout()
        fig.savefig(out / "sloshing_forced_large.png", dpi=120)
        plt.close(fig)


def forced_markdown(result: dict) -> str:
    rows = ["| ratio Omega/omega_1 | X0 [mm] | gauge | largest period amplitude SPH [mm] | linear from rest [mm] | "
            "SPH / linear - 1 | mean abs. error of the period amplitudes | steady linear [mm] |",
            "|---|---|---|---|---|---|---|---|"]
    for run in result["runs"] + ([result["large"]] if result["large"] else []):
        for name, g in run["gauges"].items():
            rows.append(f"| {run['ratio']:.2f} | {1e3 * run['tank_amplitude_m']:g} | {name} (x = {g['x_m']:g} m), to t = "
                        f"{run['t_reached_s']:.2f} s | "
                        f"{1e3 * g['max_cycle_sph_m']:.2f} | {1e3 * g['max_cycle_theory_m']:.2f} | "
                        f"{100 * g['max_cycle_error']:+.1f} % | {100 * g['mean_cycle_error']:.1f} % | "
                        f"{1e3 * g['steady_theory_m']:.2f} |")
    verdict = "met" if result["target_met"] else "MISSED"
    rows.append(f"\nTarget (the small-amplitude runs, {ANTI}, within {100 * result['amplitude_target']:g} %): "
                f"{verdict}. dx = {1e3 * result['spacing_m']:g} mm, dt = {result['dt_s']:g} s, to t = "
                f"{result['t_end_s']:g} s, wall model {result['wall_model']} (recipe {result['recipe']}); the "
                "period amplitudes are taken over whole forcing periods after the ramp.")
    return "\n".join(rows) + "\n"


def decay_checks(result: dict) -> list[dict]:
    """The rows of the stored result (:mod:`rbcsph.validation.results`) of :func:`validate_decay`'s ``result``."""
    from rbcsph.validation.results import check

    return [check(f"first-mode period (fitted) against linear T1 = {result['linear_period_s']:.4f} s, spacing "
                  f"{1e3 * result['spacing_m']:g} mm", result["period_error"], "%", 2,
                  f"within {100 * result['period_target']:g} %", result["period_target_met"]),
            check("damping ratio zeta (fitted)", result["fit"]["zeta"], "", 3)]


def forced_checks(result: dict) -> list[dict]:
    """The rows of the stored result (:mod:`rbcsph.validation.results`) of :func:`validate_forced`'s ``result``."""
    from rbcsph.validation.results import check

    target = result["amplitude_target"]
    rows = []
    for run in [*result["runs"], *([result["large"]] if result["large"] else [])]:
        err = run["gauges"][ANTI]["max_cycle_error"]
        graded = run is not result["large"]
        rows.append(check(f"largest forcing-period amplitude of (left - right)/2 against linear theory, "
                          f"Omega/omega1 = {run['ratio']:g}, X0 = {1e3 * run['tank_amplitude_m']:g} mm", err, "%", 1,
                          f"within {100 * target:g} %" if graded else None,
                          abs(err) <= target if graded else None))
    return rows
