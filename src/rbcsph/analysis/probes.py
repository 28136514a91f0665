r"""Statistics of a probe's time series (``probes.csv``): when it is wet, its lowest reading, its noise, and
the numbers a designer compares (peak, time of peak, impulse, moving averages; :func:`pressure_summary`).

Used for the wall-pressure targets of the boundary-integral wall model (docs/history.md, section 5):

- **wet from**: the first sample that is not NaN (a pressure probe is NaN while no particle is within its
  support, :mod:`rbcsph.diagnostics.probes`); the statistics below are over the samples from there on, NaN samples
  (the water gone again) left out;
- **lowest reading** after that, also divided by ``rho0 g a`` (a the column's width, the dam-break scale);
- **noise**: the RMS of the raw series about its centred moving average over ``window`` seconds (5 ms by
  default), i.e. the part of the signal faster than the flow:

  .. math:: \mathrm{noise} = \Big[\frac{1}{N}\sum_k \big(p_k - \bar p_k\big)^2\Big]^{1/2}, \qquad
            \bar p_k = \frac{1}{|J_k|}\sum_{j \in J_k} p_j,\; J_k = \{j: |t_j - t_k| \le \mathrm{window}/2\}

  with the wet samples only in both sums. It needs the probe sampled well inside the window (``probes.every``
  of one time step, 1e-4 s, gives 50 samples per 5 ms); a series sampled more coarsely than half the
  window is refused, since its "moving average" would be the sample itself.
"""

from __future__ import annotations

import math

import numpy as np


def moving_average(t, values, window: float) -> np.ndarray:
    """Centred moving average of ``values`` over ``window`` seconds (every sample within window/2 of t_k);
    NaN samples are left out of every average, and a NaN sample gets NaN."""
    t = np.asarray(t, dtype=float)
    v = np.asarray(values, dtype=float)
    if t.shape != v.shape or t.ndim != 1:
        raise ValueError(f"moving_average: t and values must be 1-D of one length, got {t.shape} and {v.shape}")
    if not window > 0:
        raise ValueError(f"moving_average: window must be > 0 s, got {window}")
    wet = np.isfinite(v)
    csum = np.concatenate(([0.0], np.cumsum(np.where(wet, v, 0.0))))
    ccount = np.concatenate(([0], np.cumsum(wet)))
    lo = np.searchsorted(t, t - 0.5 * window * (1 + 1e-9), side="left")
    hi = np.searchsorted(t, t + 0.5 * window * (1 + 1e-9), side="right")
    count = ccount[hi] - ccount[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = (csum[hi] - csum[lo]) / count
    return np.where(wet, mean, np.nan)


def probe_statistics(t, values, *, window: float = 0.005, scale: float | None = None) -> dict:
    """Wet time, lowest and highest reading, and noise of one probe series (module docstring).

    ``scale`` (e.g. rho0 g a in Pa) adds the lowest reading and the noise divided by it. A probe that is
    never wet gives NaN statistics and ``wet_from_s = None``.
    """
    t = np.asarray(t, dtype=float)
    v = np.asarray(values, dtype=float)
    if len(t) > 1 and np.median(np.diff(t)) > 0.5 * window:
        raise ValueError(f"probe_statistics: the series is sampled every {np.median(np.diff(t)):g} s, too "
                         f"coarse for a {window:g} s moving average (sample at least every {window / 10:g} s: "
                         "probes.every)")
    wet = np.flatnonzero(np.isfinite(v))
    out = {"wet_from_s": None, "samples_wet": int(len(wet)), "window_s": float(window),
           "lowest": math.nan, "highest": math.nan, "noise_rms": math.nan}
    if len(wet):
        first = wet[0]
        tt, vv = t[first:], v[first:]
        smooth = moving_average(tt, vv, window)
        ok = np.isfinite(vv)
        out.update(wet_from_s=float(t[first]), lowest=float(np.min(vv[ok])), highest=float(np.max(vv[ok])),
                   noise_rms=float(np.sqrt(np.mean((vv[ok] - smooth[ok]) ** 2))))
    if scale is not None:
        out["scale"] = float(scale)
        out["lowest_over_scale"] = out["lowest"] / scale
        out["noise_rms_over_scale"] = out["noise_rms"] / scale
    return out


#: The moving-average windows of :func:`pressure_summary` [s].
SUMMARY_WINDOWS = (0.005, 0.010)


def _peak(t: np.ndarray, v: np.ndarray) -> tuple[float, float]:
    """(largest finite value, the first time it is reached); (NaN, NaN) if none is finite."""
    ok = np.isfinite(v)
    if not ok.any():
        return math.nan, math.nan
    k = int(np.flatnonzero(ok)[np.argmax(v[ok])])
    return float(v[k]), float(t[k])


def wet_impulse(t, values) -> tuple[float, float]:
    """(impulse [value x s], wet time [s]): the trapezoidal integral over every pair of consecutive samples
    that are both finite (wet), and the time those pairs span (module docstring)."""
    t = np.asarray(t, dtype=float)
    v = np.asarray(values, dtype=float)
    if len(t) < 2:
        return 0.0, 0.0
    both = np.isfinite(v[:-1]) & np.isfinite(v[1:])
    step = np.diff(t)[both]
    return float(np.sum(step * 0.5 * (v[:-1][both] + v[1:][both]))), float(np.sum(step))


def pressure_summary(t, values, windows=SUMMARY_WINDOWS) -> dict:
    """Peak, time of peak, impulse over the wet time, lowest reading and the peaks of the moving averages
    of one pressure series (module docstring); NaN entries for a probe never wet. In the moving averages
    (``avg_5ms``, ``avg_10ms``) a dry sample (NaN) counts as 0 Pa, the gauge pressure of the air a sensor
    reads, so that the average over a window where the water only touches the sensor is not the touch's
    value."""
    t = np.asarray(t, dtype=float)
    v = np.asarray(values, dtype=float)
    peak, t_peak = _peak(t, v)
    impulse, wet_time = wet_impulse(t, v)
    wet = np.flatnonzero(np.isfinite(v))
    out = {"peak_Pa": peak, "peak_time_s": t_peak, "impulse_Pa_s": impulse, "wet_time_s": wet_time,
           "lowest_Pa": float(np.min(v[wet])) if len(wet) else math.nan,
           "wet_from_s": float(t[wet[0]]) if len(wet) else None, "samples": int(len(t))}
    sampled = float(np.median(np.diff(t))) if len(t) > 1 else math.inf
    # in the averages a dry sample is the air's gauge pressure, 0, as a sensor reads it (and as the
    # validations average: rbcsph.validation.spheric_test2.first_peak): a window holding one wet sample among
    # dry ones is not that sample's value
    read = np.nan_to_num(v, nan=0.0)
    for window in windows:
        key = f"avg_{window * 1e3:g}ms"
        if sampled > 0.5 * window or not len(wet):
            out[f"{key}_peak_Pa"], out[f"{key}_peak_time_s"] = math.nan, math.nan
            continue
        out[f"{key}_peak_Pa"], out[f"{key}_peak_time_s"] = _peak(t, moving_average(t, read, window))
    return out


def gauge_summary(t, values) -> dict:
    """Highest reading and its time, and the first wet time, of one gauge series [m, s]."""
    t = np.asarray(t, dtype=float)
    v = np.asarray(values, dtype=float)
    top, t_top = _peak(t, v)
    wet = np.flatnonzero(np.isfinite(v))
    return {"highest_m": top, "highest_time_s": t_top, "wet_from_s": float(t[wet[0]]) if len(wet) else None}


def probes_summary(case, path) -> dict:
    """``{probe name: summary}`` of a run's ``probes.csv`` at ``path``: :func:`pressure_summary` for the
    pressure probes, :func:`gauge_summary` for the gauges."""
    from rbcsph.io import read_timeseries

    data = read_timeseries(path)
    t = data["t"]
    out = {}
    for g in case.probes.gauges:
        out[g.name] = gauge_summary(t, data[g.name])
    for p in case.probes.pressure:
        out[p.name] = pressure_summary(t, data[p.name])
    return out
