r"""A tank accelerated uniformly (``rbcsph validate uniform-acceleration``, built-in case
``uniform-acceleration``): the free surface settles to a plane tilted at :math:`\tan\theta = a/g`.

In the frame of a tank that translates with the acceleration :math:`\mathbf a` (horizontal), the water feels
the effective gravity :math:`\mathbf g - \mathbf a`; at rest in that frame its free surface is normal to it,
:math:`z = c - (a_x x + a_y y)/g`, so :math:`\tan\theta = |\mathbf a_h|/g` (higher at the back wall). The
case ramps the acceleration in smoothly (``kind = "acceleration"`` with a ramp), then holds it.

Every ``sample_every`` seconds the run records, in the tank's frame (positions less the tank's displacement
:math:`\mathbf d(t)`): the top of the water, the highest particle centre of each column of the lattice's
width (the spacing) in x and y, and the plane :math:`z = c + s_x x + s_y y` fitted to those tops by least
squares; :math:`\tan\theta = |(s_x, s_y)|`; and the largest speed relative to the tank. The water does not
come to rest at once after the ramp: what is left of the first sloshing mode (linear period
:math:`T_1 = 2\pi/\sqrt{g k \tanh(k d)}`, :math:`k = \pi/L`, L the tank's length along the acceleration)
oscillates about the equilibrium, so :math:`\tan\theta` is averaged over the whole periods :math:`T_1` that
fit between the end of the ramp and the end of the run (from the end), which removes that oscillation; its
amplitude (the half range over the window) is reported. The target (issue 17): the angle within 2 %.

Outputs in ``OUT``: ``uniform_acceleration.json``, ``uniform_acceleration.md`` and
``uniform_acceleration.png`` (tan theta against time with the quasi-static a(t)/g, and the final surface in
the tank's frame with the fitted and the exact planes).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from rbcsph.config.case_files import load_case
from rbcsph.config.models import Case
from rbcsph.solver.time_step import next_stop, reached

#: The issue's target: the relative error of the tilt angle theta.
ANGLE_TARGET = 0.02


def surface_tops(pos_rel: np.ndarray, lo: np.ndarray, spacing: float) -> np.ndarray:
    """The top of the water: for every column of width ``spacing`` in x and y (from the tank's corner
    ``lo``) that holds particles, its highest centre, ``(M, 3)``; ``pos_rel`` in the tank's frame."""
    ix = np.floor((pos_rel[:, 0] - lo[0]) / spacing).astype(np.int64)
    iy = np.floor((pos_rel[:, 1] - lo[1]) / spacing).astype(np.int64)
    key = ix * 1_000_003 + iy
    order = np.lexsort((pos_rel[:, 2], key))
    key_sorted = key[order]
    last = np.r_[key_sorted[1:] != key_sorted[:-1], True]  # the highest of each column comes last
    return pos_rel[order[last]]


def fit_plane(points: np.ndarray) -> tuple[float, float, float]:
    """``(c, s_x, s_y)`` of the least-squares plane ``z = c + s_x x + s_y y`` through ``points`` (M, 3)."""
    a = np.column_stack([np.ones(len(points)), points[:, 0], points[:, 1]])
    coef, *_ = np.linalg.lstsq(a, points[:, 2], rcond=None)
    return float(coef[0]), float(coef[1]), float(coef[2])


def first_mode_period(length: float, depth: float, g: float) -> float:
    """Linear first sloshing period ``2 pi / sqrt(g k tanh(k d))``, ``k = pi / length`` [s]."""
    k = math.pi / length
    return 2.0 * math.pi / math.sqrt(g * k * math.tanh(k * depth))


class _Tilt:
    """What the check needs of ``case``: the acceleration ``acc``, ``g``, the horizontal magnitude
    ``|a_h|``, the exact slope ``-a_h/g``, the tank's corner ``lo`` and the first mode's period ``T1``
    along the acceleration (the water's depth and the tank's length in that direction)."""

    def __init__(self, case: Case):
        motion = case.tank.motion
        if motion is None or motion.kind != "acceleration":
            raise ValueError("the uniform-acceleration check needs tank.motion with kind = 'acceleration'")
        self.ramp = motion.ramp
        self.acc = np.asarray(motion.acceleration, dtype=float)
        gravity = np.asarray(case.physics.gravity, dtype=float)
        self.g = float(np.linalg.norm(gravity))
        acc = self.acc
        self.horizontal = math.hypot(acc[0], acc[1])
        if self.horizontal == 0.0 or acc[2] != 0.0 or gravity[0] != 0.0 or gravity[1] != 0.0:
            raise ValueError("the check needs a horizontal acceleration and a vertical gravity")
        self.expected_slope = -acc[:2] / self.g
        self.lo = np.asarray(case.tank.origin, dtype=float)
        size = np.asarray(case.tank.size, dtype=float)
        depth = max(b.hi[2] for b in case.fluid) - self.lo[2]
        direction = acc[:2] / self.horizontal
        length = float(abs(direction[0]) * size[0] + abs(direction[1]) * size[1])
        self.period = first_mode_period(length, depth, self.g)


def _tank_frame_tops(sim, lo: np.ndarray, spacing: float):
    """The tank's pose now and the water's top in the tank's frame (:func:`surface_tops`)."""
    pose = sim.wall_motion.tank_pose(sim.time)
    return pose, surface_tops(sim.state.pos - (pose.origin - pose.centre), lo, spacing)


def _sample(sim, tilt: _Tilt, spacing: float, series: dict) -> None:
    """Append to ``series`` the plane fit of the top, tan(theta), the largest speed relative to the tank and
    the quasi-static |a_h(t)|/g."""
    pose, tops = _tank_frame_tops(sim, tilt.lo, spacing)
    _, sx, sy = fit_plane(tops)
    series["t"].append(sim.time)
    series["slope_x"].append(sx)
    series["slope_y"].append(sy)
    series["tan_theta"].append(math.hypot(sx, sy))
    series["max_relative_speed"].append(float(np.max(np.linalg.norm(sim.state.vel - pose.velocity, axis=1))))
    series["tan_theta_quasi_static"].append(float(np.linalg.norm(pose.acceleration[:2])) / tilt.g)


def _run_sampled(sim, case: Case, tilt: _Tilt, sample_every: float, progress) -> dict:
    """Step ``sim`` to ``t_end``, sampling at the start and at the first step that reaches each multiple of
    ``sample_every`` seconds of simulated time (the adaptive step lands on them: ``Simulation.run``'s
    ``stops``)."""
    series = {"t": [], "tan_theta": [], "slope_x": [], "slope_y": [], "max_relative_speed": [],
              "tan_theta_quasi_static": []}
    _sample(sim, tilt, case.spacing, series)
    tol = sim.stop_tolerance
    due = next_stop(sim.time, sample_every, tol)

    def sample(sim) -> None:
        nonlocal due
        if reached(sim.time, due, tol):
            _sample(sim, tilt, case.spacing, series)
            due = next_stop(sim.time, sample_every, tol)
            if progress is not None:
                progress(sim)

    sim.run(t_end=case.solver.t_end, callbacks=[sample], stops=[sample_every])
    return series


def _averaging_window(t: np.ndarray, ramp: float, period: float) -> tuple[np.ndarray, str]:
    """The samples to average over, and their description: the whole periods T1 that fit between the end
    of the ramp and the end of the run (from the end), or, if none fits, the last half of that time."""
    t_end = float(t[-1])
    periods = int(math.floor((t_end - ramp) / period))
    if periods >= 1:
        return t >= t_end - periods * period, f"{periods} period(s) T1 = {period:.4g} s before the end"
    # the run ends less than a period after the ramp: the last half of what follows it
    return (t >= 0.5 * (ramp + t_end),
            f"t >= {0.5 * (ramp + t_end):.4g} s (less than one period T1 = {period:.4g} s after the ramp)")


def _result(case: Case, sim, tilt: _Tilt, series: dict) -> dict:
    """The numbers of the check, from the sampled ``series`` and the final surface."""
    t = np.asarray(series["t"])
    tan = np.asarray(series["tan_theta"])
    t_end = float(t[-1])
    window, what = _averaging_window(t, tilt.ramp, tilt.period)
    mean_tan = float(np.mean(tan[window]))
    mean_sx = float(np.mean(np.asarray(series["slope_x"])[window]))
    mean_sy = float(np.mean(np.asarray(series["slope_y"])[window]))
    theta = math.atan(mean_tan)
    theta_exact = math.atan(tilt.horizontal / tilt.g)
    _, final_tops = _tank_frame_tops(sim, tilt.lo, case.spacing)
    c, sx, sy = fit_plane(final_tops)
    result = {
        "case": case.name, "particles": int(sim.state.n), "spacing_m": case.spacing, "dt_s": case.solver.dt,
        "time_step": case.solver.time_step, "steps": sim.step_count,
        "t_end_s": t_end, "acceleration_m_s2": tilt.acc.tolist(), "ramp_s": tilt.ramp, "g_m_s2": tilt.g,
        "recipe": case.solver.recipe, "wall_model": case.solver.wall_model,
        "first_mode_period_s": tilt.period, "averaging_window": what,
        "window_samples": int(np.count_nonzero(window)),
        "tan_theta_expected": tilt.horizontal / tilt.g, "tan_theta": mean_tan,
        "slope_expected": tilt.expected_slope.tolist(), "slope": [mean_sx, mean_sy],
        "theta_deg": math.degrees(theta), "theta_expected_deg": math.degrees(theta_exact),
        "angle_error": (theta - theta_exact) / theta_exact,
        "tan_theta_oscillation": float(0.5 * (tan[window].max() - tan[window].min())),
        "max_relative_speed_end_m_s": series["max_relative_speed"][-1],
        "max_relative_speed_window_m_s": float(np.max(np.asarray(series["max_relative_speed"])[window])),
        "angle_target": ANGLE_TARGET,
        "final_surface": {"tops": final_tops.tolist(), "plane": [c, sx, sy]},
        "series": series,
    }
    result["target_met"] = abs(result["angle_error"]) <= ANGLE_TARGET
    return result


def run_check(case: Case | None = None, sample_every: float = 0.01, progress=None) -> dict:
    """Run ``case`` (default: the built-in ``uniform-acceleration``) and return the numbers (see the module
    docstring)."""
    from rbcsph.solver.simulation import Simulation

    case = load_case("uniform-acceleration") if case is None else case
    tilt = _Tilt(case)
    sim = Simulation.from_case(case)
    series = _run_sampled(sim, case, tilt, sample_every, progress)
    return _result(case, sim, tilt, series)


def markdown(result: dict) -> str:
    """The numbers as a Markdown table."""
    rows = ["| quantity | SPH | exact |", "|---|---|---|",
            f"| tan(theta), mean over the window | {result['tan_theta']:.4f} | {result['tan_theta_expected']:.4f} (a/g) |",
            f"| theta [deg] | {result['theta_deg']:.3f} | {result['theta_expected_deg']:.3f} |",
            f"| surface slope (d z/d x, d z/d y) | ({result['slope'][0]:.4f}, {result['slope'][1]:.4f}) | "
            f"({result['slope_expected'][0]:.4f}, {result['slope_expected'][1]:.4f}) |",
            f"| angle error | {100 * result['angle_error']:+.2f} % | target within {100 * ANGLE_TARGET:.0f} % "
            f"({'met' if result['target_met'] else 'NOT met'}) |",
            f"| tan(theta) oscillation (half range over the window) | {result['tan_theta_oscillation']:.4f} | |",
            f"| largest speed relative to the tank, over the window [m/s] | "
            f"{result['max_relative_speed_window_m_s']:.4f} | 0 |"]
    a = result["acceleration_m_s2"]
    step = (f"dt = {result['dt_s']:g} s" if result.get("time_step", "fixed") == "fixed" else
            f"{result['steps']} steps of dt chosen by the flow, at most {result['dt_s']:g} s")
    rows.append(f"\n{result['particles']} particles (spacing {result['spacing_m']:g} m), {step}, "
                f"t_end = {result['t_end_s']:g} s, a = ({a[0]:g}, {a[1]:g}, {a[2]:g}) m/s^2 ramped in over "
                f"{result['ramp_s']:g} s, recipe '{result['recipe']}' ({result['wall_model']}); window: "
                f"{result['averaging_window']} ({result['window_samples']} samples).")
    return "\n".join(rows) + "\n"


def write_outputs(result: dict, out: Path) -> None:
    """``uniform_acceleration.json``, ``.md`` and ``.png`` in ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    (out / "uniform_acceleration.json").write_text(json.dumps(result, indent=1))
    (out / "uniform_acceleration.md").write_text(markdown(result))
    s = result["series"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    axes[0].plot(s["t"], s["tan_theta"], label="SPH: plane fit of the water's top")
    axes[0].plot(s["t"], s["tan_theta_quasi_static"], "--", label="a(t)/g (quasi-static)")
    axes[0].axhline(result["tan_theta"], color="C2", lw=0.8, ls=":",
                    label=f"mean over the window: {result['tan_theta']:.4f}")
    axes[0].set(xlabel="t [s]", ylabel="tan(theta)")
    tops = np.asarray(result["final_surface"]["tops"])
    c, sx, sy = result["final_surface"]["plane"]
    axes[1].plot(tops[:, 0], tops[:, 2], ".", ms=4, label="top particle of each column")
    x = np.linspace(tops[:, 0].min(), tops[:, 0].max(), 50)
    y = float(np.mean(tops[:, 1]))
    axes[1].plot(x, c + sx * x + sy * y, label="fitted plane")
    ex, ey = result["slope_expected"]
    centre = np.mean(tops, axis=0)
    axes[1].plot(x, centre[2] + ex * (x - centre[0]), "--", label="tan(theta) = a/g through the mean")
    axes[1].set(xlabel="x in the tank's frame [m]", ylabel="z [m]", title=f"t = {result['t_end_s']:g} s")
    for ax in axes:
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(f"Uniform acceleration a = {np.linalg.norm(result['acceleration_m_s2']):.4g} m/s^2: angle error "
                 f"{100 * result['angle_error']:+.2f} % ({result['particles']} particles)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "uniform_acceleration.png", dpi=120)
    plt.close(fig)


def stored_checks(result: dict) -> list[dict]:
    """The rows of the stored result (:mod:`rbcsph.validation.results`) of :func:`run_check`'s ``result``."""
    from rbcsph.validation.results import check

    return [check(f"free-surface angle against tan(theta) = a/g, {result['particles']} particles, spacing "
                  f"{1e3 * result['spacing_m']:g} mm", result["angle_error"], "%", 2,
                  f"within {100 * result['angle_target']:g} %", result["target_met"]),
            check("residual oscillation of tan(theta) (half range over the window)", result["tan_theta_oscillation"],
                  "", 4)]
