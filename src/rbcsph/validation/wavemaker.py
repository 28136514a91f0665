r"""The piston and flap wave makers against linear wave-maker theory (``rbcsph validate piston-wavemaker``,
``rbcsph validate flap-wavemaker``).

The built-in case ``piston-wavemaker``: a flume with a vertical piston (an extra plane, normal +x) moving as
:math:`x_p(t) = x_0 + (S/2)\,R(t)\sin(\omega t)` (stroke :math:`S`, period :math:`T = 2\pi/\omega`, the
smooth ramp :math:`R` of :mod:`rbcsph.walls.motion`), water of depth :math:`d`, a far wall that reflects, and a
water-height gauge at :math:`x_g` from the piston's mean position.

Theory (Dean & Dalrymple, *Water Wave Mechanics for Engineers and Scientists*, 1991, section 6.2, the
piston of small stroke in water of constant depth):

- dispersion relation :math:`\omega^2 = g k \tanh(kd)` for the progressive wave's wavenumber :math:`k`
  (:func:`wavenumber`, Newton's method);
- transfer function of the piston, wave height over stroke,
  :math:`H/S = 2(\cosh 2kd - 1) / (\sinh 2kd + 2kd)` (:func:`piston_transfer`); the standing evanescent
  modes the piston also makes decay as :math:`e^{-k_1 x}` with :math:`k_1 d > \pi/2` (:func:`evanescent_decay`
  gives the first one's factor at the gauge, from :math:`\omega^2 = -g k_1 \tan(k_1 d)`);
- the flap hinged at the bottom (Dean & Dalrymple 1991, section 6.2; built-in case ``flap-wavemaker``: an extra
  plane through the hinge line on the floor, turning by :math:`\theta_a R(t) \sin\omega t`), its stroke at the
  still water level :math:`S = 2 d \tan\theta_a` (the plane's horizontal displacement at the height :math:`d`
  above the hinge; linear theory has :math:`2 d \theta_a`, 1 % less at 10 degrees):
  :math:`H/S = 4 (\sinh kd / kd)(kd \sinh kd - \cosh kd + 1)/(\sinh 2kd + 2kd)` (:func:`flap_transfer`);
  the same window and measurement as the piston's;
- energy travels at the group velocity :math:`c_g = \tfrac12 (\omega/k)(1 + 2kd/\sinh 2kd)`
  (:func:`group_velocity`).

The measurement window at the gauge (:func:`measurement_window`): it opens when the waves made after the
ramp have arrived, :math:`t_1 = t_r + x_g / c_g + T/2` (half a period of margin for the spreading of the
train's front), and closes when the first energy reflected by the far wall, at :math:`L_f` from the piston,
can be back: :math:`t_2 = (2 L_f - x_g)/c_g` (the train's front leaves the piston at :math:`t \approx 0`;
the front travels at :math:`c_g`). The window is cut to a whole number of periods from :math:`t_1`.

What is measured in the window, from the gauge's readings :math:`\eta(t)` (``probes.csv``, the gauge's
fluid-fraction rule of :mod:`rbcsph.diagnostics.probes`):

1. **the first harmonic**: the least-squares fit of :math:`\eta = a_0 + a_1 \cos\omega t + b_1 \sin\omega t
   + a_2 \cos 2\omega t + b_2 \sin 2\omega t` at the piston's :math:`\omega`; the wave height is
   :math:`H_1 = 2\sqrt{a_1^2 + b_1^2}` (the height linear theory predicts) and the second harmonic's
   share :math:`\sqrt{a_2^2 + b_2^2}/\sqrt{a_1^2 + b_1^2}` says how far from linear the wave is. **This
   height is the one compared with the target** (within 10 %). As a sensitivity, the same fit with a linear
   drift :math:`c\,(t - t_m)` of the mean level added (the level at the gauge sinks over the window in the
   runs) is reported, with :math:`c`.
2. **the period**: the same fit with the frequency free, :math:`\omega'` the one of least residual
   (:func:`fit_frequency`: a scan of :math:`[0.7, 1.3]\,\omega`, refined by a parabola through the best three);
   :math:`T' = 2\pi/\omega'` **is the period compared with the target** (within 1 %). It uses every sample
   of the window. (The first version of this module compared the mean interval between zero up-crossings;
   the window of the built-in case holds three periods, so that is one or two intervals, each moved by the
   noise of single samples: +3.5 % at 10 mm on a wave whose fitted period was within 1 %. It is still
   reported.)
3. **zero up-crossings** of :math:`\eta - a_0`, interpolated linearly between samples (one less than
   half a period after the previous is a noise spike and dropped: at 7.5 mm a spike crossed the level
   twice in 15 ms): their mean interval
   (the zero-crossing period) and each wave's height (highest minus lowest reading between two
   up-crossings), with their mean :math:`H_{zc}`, which also holds the second harmonic and the noise.

Outputs in ``OUT``: ``wavemaker.json``, ``wavemaker.md``, ``wavemaker.png`` (the gauge against time with
the window and the linear wave, and the theory's numbers); the run in ``OUT/run-<mm>mm``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from rbcsph.io.jsonfile import jsonable
from rbcsph.config.models import Case
from rbcsph.errors import InputError

#: The issue's targets: the wave height within 10 % of linear theory, the period within 1 %.
HEIGHT_TOL = 0.10
PERIOD_TOL = 0.01


# --------------------------------------------------------------------------------------------------
# Linear theory
# --------------------------------------------------------------------------------------------------
def wavenumber(omega: float, depth: float, g: float = 9.81) -> float:
    r"""The root :math:`k > 0` of the dispersion relation :math:`\omega^2 = g k \tanh(kd)` [1/m], by
    Newton's method from Eckart's estimate :math:`k_0 = (\omega^2/g)/\sqrt{\tanh(\omega^2 d/g)}`."""
    if not (omega > 0 and depth > 0 and g > 0):
        raise ValueError(f"need omega, depth, g > 0; got {omega!r}, {depth!r}, {g!r}")
    k0 = omega * omega / g
    k = k0 / math.sqrt(math.tanh(k0 * depth))
    for _ in range(50):
        t = math.tanh(k * depth)
        f = g * k * t - omega * omega
        df = g * t + g * k * depth * (1.0 - t * t)
        step = f / df
        k -= step
        if abs(step) <= 1e-15 * k:
            break
    return k


def piston_transfer(kd: float) -> float:
    r"""Wave height over stroke of a piston wave maker, :math:`H/S = 2(\cosh 2kd - 1)/(\sinh 2kd + 2kd)`
    (Dean & Dalrymple 1991, eq. 6.23): :math:`\to kd` in shallow water, :math:`\to 2` in deep water."""
    x = 2.0 * kd
    return 2.0 * (math.cosh(x) - 1.0) / (math.sinh(x) + x)


def flap_transfer(kd: float) -> float:
    r"""Wave height over stroke (at the still water level) of a flap hinged at the bottom,
    :math:`H/S = 4 (\sinh kd / kd)(kd \sinh kd - \cosh kd + 1)/(\sinh 2kd + 2kd)` (Dean & Dalrymple 1991,
    section 6.2): :math:`\to kd/2` in shallow water (half the piston's), :math:`\to 2` in deep water."""
    sh = math.sinh(kd)
    return 4.0 * (sh / kd) * (kd * sh - math.cosh(kd) + 1.0) / (math.sinh(2.0 * kd) + 2.0 * kd)


def group_velocity(omega: float, k: float, depth: float) -> float:
    r""":math:`c_g = \tfrac12 (\omega/k)\,(1 + 2kd/\sinh 2kd)` [m/s]."""
    x = 2.0 * k * depth
    return 0.5 * (omega / k) * (1.0 + x / math.sinh(x))


def evanescent_wavenumber(omega: float, depth: float, g: float = 9.81) -> float:
    r"""The first evanescent mode's :math:`k_1`, root of :math:`\omega^2 = -g k_1 \tan(k_1 d)` in
    :math:`(\pi/2, \pi)/d` (bisection) [1/m]."""
    lo, hi = (0.5 * math.pi + 1e-12) / depth, (math.pi - 1e-12) / depth
    f = lambda k: omega * omega + g * k * math.tan(k * depth)  # noqa: E731 - < 0 at lo, > 0 at hi
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f(mid) < 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def evanescent_decay(omega: float, depth: float, distance: float, g: float = 9.81) -> float:
    """:math:`e^{-k_1 x}` of the first evanescent mode at ``distance`` from the piston."""
    return math.exp(-evanescent_wavenumber(omega, depth, g) * distance)


def measurement_window(period: float, ramp: float, gauge_distance: float, flume_length: float,
                       cg: float) -> tuple[float, float, int]:
    """``(t1, t2, n)``: the window at the gauge (module docstring), ``n`` whole periods from ``t1``
    (``t2 = t1 + n T``); ``n = 0`` if the flume is too short for one."""
    t1 = ramp + gauge_distance / cg + 0.5 * period
    t_reflect = (2.0 * flume_length - gauge_distance) / cg
    n = max(0, int(math.floor((t_reflect - t1) / period + 1e-9)))
    return t1, t1 + n * period, n


# --------------------------------------------------------------------------------------------------
# The case
# --------------------------------------------------------------------------------------------------
def flume_parameters(case: Case) -> dict:
    """The wave maker of ``case`` and its linear theory: stroke, period, ramp, depth, wave maker and gauge
    positions, flume length; k, L, kd, H/S, H, c_g, the evanescent factor at the gauge, the window.
    The wave maker is the first extra plane with a ``sine`` motion: a flap if it has an ``angle_amplitude``
    (turning about its ``centre``, which must be on the floor: the hinge), else a piston (along x); the gauge
    the first gauge."""
    piston = next((p for p in case.planes if p.motion is not None and p.motion.kind == "sine"), None)
    if piston is None:
        raise InputError("the wave maker needs an extra plane ([[planes]]) with motion.kind = 'sine' (the piston "
                         "or the flap)")
    m = piston.motion
    if not case.probes.gauges:
        raise InputError("the wave maker needs a gauge ([[probes.gauges]])")
    g = math.hypot(*case.physics.gravity)
    floor = case.tank.origin[2]
    depth = max(b.hi[2] for b in case.fluid) - floor
    flap = m.angle_amplitude != 0.0
    if flap:
        if abs(m.centre[2] - floor) > 1e-9 or any(abs(a) > 1e-12 for a in m.amplitude):
            raise InputError(f"the flap's motion: centre = {list(m.centre)}, amplitude = {list(m.amplitude)}: the "
                             f"flap's transfer function is for a flap hinged at the bottom (centre z = {floor:g}) "
                             "that only turns (amplitude = [0, 0, 0])")
        stroke = 2.0 * depth * math.tan(math.radians(abs(m.angle_amplitude)))
    else:
        stroke = 2.0 * abs(m.amplitude[0])
    period = m.period
    omega = 2.0 * math.pi / period
    k = wavenumber(omega, depth, g)
    x0 = piston.point[0]
    gauge = case.probes.gauges[0]
    far = case.tank.origin[0] + case.tank.size[0]
    cg = group_velocity(omega, k, depth)
    ratio = flap_transfer(k * depth) if flap else piston_transfer(k * depth)
    t1, t2, n = measurement_window(period, m.ramp, gauge.x - x0, far - x0, cg)
    return {"maker": "flap" if flap else "piston", "stroke_m": stroke, "period_s": period, "ramp_s": m.ramp, "depth_m": depth, "gravity": g,
            "piston_x_m": x0, "gauge": gauge.name, "gauge_x_m": gauge.x, "gauge_distance_m": gauge.x - x0,
            "flume_length_m": far - x0, "k_per_m": k, "wavelength_m": 2.0 * math.pi / k, "kd": k * depth,
            "transfer_H_over_S": ratio, "height_theory_m": ratio * stroke, "group_velocity_m_s": cg,
            "phase_velocity_m_s": omega / k, "steepness_H_over_L": ratio * stroke * k / (2.0 * math.pi),
            "evanescent_factor_at_gauge": evanescent_decay(omega, depth, gauge.x - x0, g),
            "window_s": [t1, t2], "window_periods": n}


def case_at_spacing(case: Case, spacing: float) -> Case:
    """``case`` at particle ``spacing`` [m] with the same number of particle layers across the flume (the
    tank's and the blocks' width follow) and ``solver.dt`` scaled with the spacing (the stability limit
    scales with h)."""
    from rbcsph.config.case_files import case_from_dict

    if isinstance(spacing, bool) or not isinstance(spacing, (int, float)) or not math.isfinite(spacing) \
            or not spacing > 0:
        raise InputError(f"--spacing = {spacing!r}: must be a finite number > 0")
    old = case.spacing
    layers = max(1, int(round(case.tank.size[1] / old)))
    width = layers * spacing
    data = case.model_dump(mode="json")
    data["tank"]["size"][1] = width
    for block in data["fluid"]:
        block["spacing"] = float(spacing)
        block["lo"][1], block["hi"][1] = case.tank.origin[1], case.tank.origin[1] + width
    for gauge in data["probes"]["gauges"]:
        gauge["y"] = case.tank.origin[1] + 0.5 * width
    data["solver"]["dt"] = case.solver.dt * spacing / old
    return case_from_dict(data, source=f"--spacing {spacing!r}")


# --------------------------------------------------------------------------------------------------
# The measurement
# --------------------------------------------------------------------------------------------------
def harmonic_fit(t: np.ndarray, eta: np.ndarray, omega: float, trend: bool = False) -> dict:
    """Least-squares ``eta = a0 + c (t - t_mid) + a1 cos wt + b1 sin wt + a2 cos 2wt + b2 sin 2wt``
    (``t_mid`` the middle of the samples; without ``trend``, ``c = 0``): mean, trend of the mean level
    [m/s], first and second harmonic amplitudes, phase of the first (``eta_1 = A cos(wt + phase)``), RMS of
    the residual."""
    t = np.asarray(t, dtype=float)
    cols = [np.ones_like(t), np.cos(omega * t), np.sin(omega * t), np.cos(2 * omega * t), np.sin(2 * omega * t)]
    if trend:
        cols.append(t - 0.5 * (t[0] + t[-1]))
    basis = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(basis, eta, rcond=None)
    resid = eta - basis @ coef
    return {"mean": float(coef[0]), "trend": float(coef[5]) if trend else 0.0,
            "amplitude_1": float(math.hypot(coef[1], coef[2])),
            "amplitude_2": float(math.hypot(coef[3], coef[4])), "phase_1": float(math.atan2(-coef[2], coef[1])),
            "residual_rms": float(np.sqrt(np.mean(resid ** 2)))}


def fit_frequency(t: np.ndarray, eta: np.ndarray, omega: float, span: float = 0.3, n: int = 601) -> float:
    """The angular frequency in ``[(1 - span), (1 + span)] omega`` whose :func:`harmonic_fit` leaves the least
    residual on ``(t, eta)``, refined by a parabola through the best scan point and its neighbours."""
    grid = np.linspace((1.0 - span) * omega, (1.0 + span) * omega, n)
    res = np.array([harmonic_fit(t, eta, w)["residual_rms"] for w in grid])
    i = int(np.argmin(res))
    if 0 < i < n - 1:
        r0, r1, r2 = res[i - 1], res[i], res[i + 1]
        den = r0 - 2.0 * r1 + r2
        if den > 0:
            return float(grid[i] + 0.5 * (r0 - r2) / den * (grid[1] - grid[0]))
    return float(grid[i])


def zero_upcrossings(t: np.ndarray, eta: np.ndarray, level: float, min_gap: float = 0.0) -> np.ndarray:
    """Times where ``eta`` crosses ``level`` upwards, interpolated linearly between samples; a crossing less
    than ``min_gap`` after the last one kept is dropped (a noise spike across the level)."""
    e = eta - level
    idx = np.flatnonzero((e[:-1] < 0.0) & (e[1:] >= 0.0))
    times = t[idx] - e[idx] * (t[idx + 1] - t[idx]) / (e[idx + 1] - e[idx])
    kept = []
    for x in times:
        if not kept or x - kept[-1] >= min_gap:
            kept.append(float(x))
    return np.array(kept)


def analyse_gauge(t: np.ndarray, eta: np.ndarray, theory: dict) -> dict:
    """The measurement of the module docstring on the gauge series ``(t, eta)`` [s, m] in the window of
    ``theory`` (:func:`flume_parameters`)."""
    t = np.asarray(t, dtype=float)
    eta = np.asarray(eta, dtype=float)
    t1, t2 = theory["window_s"]
    inside = (t >= t1 - 1e-9) & (t <= t2 + 1e-9) & np.isfinite(eta)
    out = {"samples_in_window": int(inside.sum())}
    if theory["window_periods"] < 1 or inside.sum() < 8:
        out.update(ok=False, reason="no whole period in the measurement window (flume too short, or run too short)")
        return out
    tw, ew = t[inside], eta[inside]
    omega = 2.0 * math.pi / theory["period_s"]
    fit = harmonic_fit(tw, ew, omega)
    height = 2.0 * fit["amplitude_1"]
    drifting = harmonic_fit(tw, ew, omega, trend=True)
    ups = zero_upcrossings(tw, ew, fit["mean"], min_gap=0.5 * theory["period_s"])
    heights = [float(np.max(ew[(tw >= a) & (tw <= b)]) - np.min(ew[(tw >= a) & (tw <= b)]))
               for a, b in zip(ups[:-1], ups[1:])]
    period_zc = float((ups[-1] - ups[0]) / (len(ups) - 1)) if len(ups) >= 2 else math.nan
    period = 2.0 * math.pi / fit_frequency(tw, ew, omega)
    h_th, t_th = theory["height_theory_m"], theory["period_s"]
    out.update(ok=True, fit=fit, height_first_harmonic_m=height,
               height_first_harmonic_with_trend_m=2.0 * drifting["amplitude_1"], level_trend_m_s=drifting["trend"],
               height_error=height / h_th - 1.0, second_harmonic_share=fit["amplitude_2"] / max(fit["amplitude_1"], 1e-300),
               upcrossings_s=[float(x) for x in ups], zero_crossing_heights_m=heights,
               height_zero_crossing_mean_m=float(np.mean(heights)) if heights else math.nan,
               period_fit_s=period, period_error=period / t_th - 1.0,
               period_zero_crossing_s=period_zc,
               period_zero_crossing_error=period_zc / t_th - 1.0 if np.isfinite(period_zc) else math.nan)
    out["height_target_met"] = bool(abs(out["height_error"]) <= HEIGHT_TOL)
    out["period_target_met"] = bool(np.isfinite(period) and abs(out["period_error"]) <= PERIOD_TOL)
    return out


# --------------------------------------------------------------------------------------------------
# Run, report
# --------------------------------------------------------------------------------------------------
def validate(out: Path, *, spacing: float | None = None, from_run: Path | None = None, overrides=(),
             progress: bool = True, threads: int | None = None, case_name: str = "piston-wavemaker") -> dict:
    """Run the case ``case_name`` (``piston-wavemaker`` or ``flap-wavemaker``; at ``spacing``, default the
    case's) into ``OUT/run-<mm>mm``, or read ``from_run``;
    measure, write ``wavemaker.json``, ``wavemaker.md``, ``wavemaker.png``; return the result."""
    from rbcsph.config.case_files import load_case
    from rbcsph.errors import RbcsphError
    from rbcsph.io import read_timeseries
    from rbcsph.solver.runner import PROBES, SUMMARY, run_case, stored_case

    out = Path(out)
    run_error = None
    if from_run is None:
        case = load_case(case_name, list(overrides))
        if spacing is not None:
            case = case_at_spacing(case, spacing)
        run_dir = out / f"run-{case.spacing * 1e3:g}mm"
        try:
            run_case(case, run_dir, progress=progress, threads=threads, figures=False)
        except RbcsphError as exc:
            run_error = str(exc)
    else:
        run_dir = Path(from_run)
        case = stored_case(run_dir)
    probes = run_dir / PROBES
    if not probes.exists():
        raise InputError(f"{run_dir}: no {PROBES} there (run the case first, or give the run folder)")
    series = read_timeseries(probes)
    summary_path = run_dir / SUMMARY
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    if run_error is None and summary.get("error"):
        run_error = summary["error"]
    theory = flume_parameters(case)
    floor = case.tank.origin[2]
    measured = analyse_gauge(series["t"], series[theory["gauge"]], theory)
    result = {"case": case.name, "spacing_m": case.spacing, "dt_s": case.solver.dt,
              "wall_model": case.solver.wall_model, "recipe": case.solver.recipe,
              "particles": summary.get("derived", {}).get("particles"),
              "wall_time_s": summary.get("run", {}).get("wall_time_s"),
              "t_end_s": summary.get("run", {}).get("t_end_s"), "run_dir": str(run_dir), "run_error": run_error,
              "theory": theory, "measured": measured,
              "height_over_spacing": theory["height_theory_m"] / case.spacing,
              "series": {"t": [float(x) for x in series["t"]],
                         "eta": [float(x) for x in series[theory["gauge"]]], "floor_z": floor}}
    out.mkdir(parents=True, exist_ok=True)
    (out / "wavemaker.json").write_text(json.dumps(jsonable(result), indent=1))
    (out / "wavemaker.md").write_text(markdown(result))
    plot(result, out / "wavemaker.png")
    return result


def targets_met(result: dict) -> bool:
    m = result["measured"]
    return bool(result["run_error"] is None and m.get("ok") and m["height_target_met"] and m["period_target_met"])


def markdown(result: dict) -> str:
    th, m = result["theory"], result["measured"]
    lines = [f"{_maker(th)} wave maker, dx = {result['spacing_m'] * 1e3:g} mm ({result['particles']} particles, "
             f"wall model {result['wall_model']}), run {result['run_dir']}",
             "",
             f"theory: T = {th['period_s']:g} s, S = {th['stroke_m'] * 1e3:.4g} mm, d = {th['depth_m']:g} m; "
             f"k = {th['k_per_m']:.4f} 1/m, L = {th['wavelength_m']:.4f} m, kd = {th['kd']:.4f}, "
             f"H/S = {th['transfer_H_over_S']:.4f}, H = {th['height_theory_m'] * 1e3:.3f} mm "
             f"({result['height_over_spacing']:.2f} spacings, H/L = {th['steepness_H_over_L']:.4f}), "
             f"c_g = {th['group_velocity_m_s']:.4f} m/s; gauge {th['gauge_distance_m']:g} m from the {th.get('maker', 'piston')} "
             f"(evanescent factor {th['evanescent_factor_at_gauge']:.1e}); window "
             f"{th['window_s'][0]:.3f}-{th['window_s'][1]:.3f} s ({th['window_periods']} periods)", ""]
    if result["run_error"]:
        lines += [f"the run failed: {result['run_error']}", ""]
    if not m.get("ok"):
        lines.append(f"no measurement: {m.get('reason')}")
        return "\n".join(lines) + "\n"
    lines += ["| quantity | measured | linear theory | error | target |", "|---|---|---|---|---|",
              f"| wave height, first harmonic (mm) | {m['height_first_harmonic_m'] * 1e3:.3f} | "
              f"{th['height_theory_m'] * 1e3:.3f} | {100 * m['height_error']:+.1f} % | 10 % "
              f"{'met' if m['height_target_met'] else 'NOT met'} |",
              f"| period, fitted frequency (s) | {m['period_fit_s']:.4f} | {th['period_s']:.4f} | "
              f"{100 * m['period_error']:+.2f} % | 1 % {'met' if m['period_target_met'] else 'NOT met'} |",
              f"| period, zero up-crossings (s) | {m['period_zero_crossing_s']:.4f} | {th['period_s']:.4f} | "
              f"{100 * m['period_zero_crossing_error']:+.2f} % | - |",
              f"| mean zero-crossing height (mm) | {m['height_zero_crossing_mean_m'] * 1e3:.3f} | "
              f"{th['height_theory_m'] * 1e3:.3f} | {100 * (m['height_zero_crossing_mean_m'] / th['height_theory_m'] - 1):+.1f} % | - |",
              "",
              f"second harmonic / first: {m['second_harmonic_share']:.3f}; first-harmonic height with a drift of the "
              f"mean level in the fit {m['height_first_harmonic_with_trend_m'] * 1e3:.3f} mm (drift "
              f"{m['level_trend_m_s'] * 1e3:+.2f} mm/s); residual RMS of the fit "
              f"{m['fit']['residual_rms'] * 1e3:.3f} mm; mean level {(m['fit']['mean'] - th['depth_m']) * 1e3:+.2f} mm "
              f"from d; zero-crossing heights (mm): " + ", ".join(f"{h * 1e3:.2f}" for h in m["zero_crossing_heights_m"])]
    return "\n".join(lines) + "\n"


def _maker(theory: dict) -> str:
    """"Piston" or "Flap" (a result written before the flap case has no ``maker``: the piston)."""
    return theory.get("maker", "piston").capitalize()


def plot(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    th, m, s = result["theory"], result["measured"], result["series"]
    t = np.asarray(s["t"])
    eta = np.asarray(s["eta"]) - th["depth_m"]
    fig, ax = plt.subplots(figsize=(10, 3.8))
    ax.plot(t, 1e3 * eta, lw=1.0, label=f"gauge {th['gauge_distance_m']:g} m from the {th.get('maker', 'piston')}")
    t1, t2 = th["window_s"]
    ax.axvspan(t1, t2, color="0.9", label="window (developed, before reflections)")
    if m.get("ok"):
        w = 2 * math.pi / th["period_s"]
        tw = t[(t >= t1) & (t <= t2)]
        mean = m["fit"]["mean"] + m["fit"]["trend"] * (tw - 0.5 * (tw[0] + tw[-1])) - th["depth_m"]
        ax.plot(tw, 1e3 * (mean + 0.5 * th["height_theory_m"] * np.cos(w * tw + m["fit"]["phase_1"])), "k--",
                lw=0.9, label=f"linear theory H = {th['height_theory_m'] * 1e3:.1f} mm (phase of the fit)")
        title = (f"H1 = {m['height_first_harmonic_m'] * 1e3:.2f} mm ({100 * m['height_error']:+.1f} %), "
                 f"T = {m['period_fit_s']:.4f} s ({100 * m['period_error']:+.2f} %)")
    else:
        title = "no measurement"
    ax.set(xlabel="t [s]", ylabel="elevation at the gauge [mm]",
           title=f"{_maker(th)} wave maker, dx = {result['spacing_m'] * 1e3:g} mm, {result['wall_model']}: {title}")
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def stored_checks(result: dict) -> list[dict]:
    """The rows of the stored result (:mod:`rbcsph.validation.results`) of :func:`validate`'s ``result``."""
    from rbcsph.validation.results import check

    m = result["measured"]
    mm = f"{1e3 * result['spacing_m']:g} mm"
    if not m.get("ok"):
        return [check(f"wave height at the gauge, {mm}: {m.get('reason', result['run_error'])}", None, "%", 1,
                      f"within {100 * HEIGHT_TOL:g} %", False)]
    return [check(f"wave height H1 (first harmonic) against linear theory, {mm}", m["height_error"], "%", 1,
                  f"within {100 * HEIGHT_TOL:g} %", m["height_target_met"]),
            check("wave period (fitted) against the maker's", m["period_error"], "%", 2,
                  f"within {100 * PERIOD_TOL:g} %", m["period_target_met"]),
            check("mean zero-crossing height against linear theory",
                  m["height_zero_crossing_mean_m"] / result["theory"]["height_theory_m"] - 1.0, "%", 1)]
