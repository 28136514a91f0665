r"""A box towed through still water (``rbcsph validate towed-box``): drag against resolution, and no
particle ever inside the box.

The built-in case ``towed-box``: a box obstacle moving at the constant velocity :math:`U` along x (linear
motion reached over ``ramp`` seconds) through water at rest. At every step the run records, in its
``timeseries.csv`` (:mod:`rbcsph.diagnostics.obstacle_force`), the force of the fluid on the box (the momentum the
collisions exchange with it; the mean over the steps since the previous row) and the number of particle
centres inside the box (and within one radius of it).

For each spacing the case is run into ``OUT/run-<mm>mm`` (``solver.dt`` scaled with the spacing, as the
stability limit) and

- the **drag coefficient** :math:`C_D = \bar F_x / (\tfrac12 \rho_0 U^2 A)`, :math:`A` the box's frontal
  area (its y-z cross-section below the still-water surface), :math:`\bar F_x` the mean of
  :math:`-F_x \,\mathrm{sign}(U)` (the force against the motion) over the *steady window*: from the end
  of the ramp plus the time the box takes to move two of its lengths, to the end of the run. The standard
  deviation of the force over the window is reported with it (the collisions' force comes in impulses);
- the **hard check**: the largest number of centres inside the box at the end of any step of the run (the
  run's ``summary.json``, ``checks.max_particles_inside_obstacles``), which must be 0; the same for the
  centres closer than the radius to it.

There is no target for :math:`C_D` (the issue asks for it against the resolution). Outputs in ``OUT``:
``towed_box.json``, ``towed_box.md``, ``towed_box.png`` (the force against time at each spacing, and
:math:`C_D` against the spacing).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from rbcsph.io.jsonfile import jsonable
from rbcsph.config.models import Case, with_spacing
from rbcsph.errors import InputError

#: The steady window starts this many box lengths of travel after the ramp.
SETTLE_LENGTHS = 2.0


def tow_parameters(case: Case) -> dict:
    """The towed box of ``case`` (its first obstacle with a ``linear`` motion): velocity, ramp, the box's
    length along the tow and frontal area (below the still-water level), the steady window."""
    j, box = next(((j, o) for j, o in enumerate(case.obstacles) if o.motion is not None
                   and o.motion.kind == "linear"), (None, None))
    if box is None:
        raise InputError("the towed box needs an obstacle with motion.kind = 'linear'")
    v = np.asarray(box.motion.velocity, dtype=float)
    axis = int(np.argmax(np.abs(v)))
    if np.count_nonzero(v) != 1 or axis == 2:
        raise InputError(f"obstacles[{j}].motion.velocity = {list(v)}: the towed box must move along x or y")
    speed = float(abs(v[axis]))
    depth = max(b.hi[2] for b in case.fluid)
    size = np.asarray(box.hi) - np.asarray(box.lo)
    across = 1 - axis
    height = min(box.hi[2], depth) - max(box.lo[2], case.tank.origin[2])
    area = float(size[across] * height)
    length = float(size[axis])
    t1 = box.motion.ramp + SETTLE_LENGTHS * length / speed
    # the still water's push on the top face of a box standing on the floor (nothing under it)
    rho_g = case.physics.rho0 * math.hypot(*case.physics.gravity)
    top = -rho_g * max(depth - box.hi[2], 0.0) * float(size[0] * size[1]) if box.lo[2] <= case.tank.origin[2] else None
    return {"hydrostatic_vertical_force_N": top, "obstacle": j, "axis": "xy"[axis], "sign": float(np.sign(v[axis])), "speed_m_s": speed,
            "ramp_s": box.motion.ramp, "length_m": length, "frontal_area_m2": area, "rho0": case.physics.rho0,
            "window_s": [t1, case.solver.t_end]}


def drag_from_series(series: dict, tow: dict) -> dict:
    """C_D and the force statistics over the steady window from a run's time series (columns of
    :class:`rbcsph.diagnostics.obstacle_force.ObstacleForce`)."""
    j, ax = tow["obstacle"], tow["axis"]
    t = np.asarray(series["t"], dtype=float)
    f = -tow["sign"] * np.asarray(series[f"obstacle{j}_f{ax}"], dtype=float)
    t1, t2 = tow["window_s"]
    sel = (t > t1 + 1e-9) & (t <= t2 + 1e-9)
    inside = np.asarray(series[f"obstacle{j}_inside"], dtype=float)
    if not np.any(sel):
        return {"ok": False, "reason": f"no row in the steady window {t1:.3f}-{t2:.3f} s",
                "max_inside_rows": int(np.nanmax(inside)) if len(inside) else 0}
    mean, std = float(np.mean(f[sel])), float(np.std(f[sel]))
    q = 0.5 * tow["rho0"] * tow["speed_m_s"] ** 2 * tow["frontal_area_m2"]
    lift = np.asarray(series[f"obstacle{j}_fz"], dtype=float)[sel]
    return {"ok": True, "rows": int(sel.sum()), "drag_N": mean, "drag_std_N": std, "dynamic_force_N": q,
            "cd": mean / q, "cd_std_of_mean": std / q / math.sqrt(sel.sum()), "vertical_force_N": float(np.mean(lift)),
            "max_inside_rows": int(np.nanmax(inside))}


def validate(out: Path, *, spacings=(0.03, 0.02), overrides=(), progress: bool = True,
             threads: int | None = None, reuse: bool = False) -> dict:
    """Run the case at each spacing, measure, write the outputs; return the result (``inside_ok`` is the
    hard check: no centre inside the box at any step of any run)."""
    from rbcsph.config.case_files import load_case
    from rbcsph.errors import RbcsphError
    from rbcsph.io import read_timeseries
    from rbcsph.solver.runner import SUMMARY, TIMESERIES, run_case

    out = Path(out)
    base = load_case("towed-box", list(overrides))
    runs = []
    for spacing in spacings:
        if isinstance(spacing, bool) or not (isinstance(spacing, (int, float)) and math.isfinite(spacing)
                                             and spacing > 0):
            raise InputError(f"--spacings = {spacing!r}: must be a finite number > 0")
        case = with_spacing(base, spacing)
        case = case.model_copy(update={"solver": case.solver.model_copy(
            update={"dt": base.solver.dt * spacing / base.spacing})})
        run_dir = out / f"run-{spacing * 1e3:g}mm"
        error = None
        summary_path = run_dir / SUMMARY
        done = reuse and summary_path.exists() and not json.loads(summary_path.read_text()).get("error")
        if not done:
            try:
                run_case(case, run_dir, progress=progress, threads=threads, figures=False)
            except RbcsphError as exc:
                error = str(exc)
        summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
        error = error or summary.get("error")
        tow = tow_parameters(case)
        series = read_timeseries(run_dir / TIMESERIES) if (run_dir / TIMESERIES).exists() else None
        checks = summary.get("checks", {})
        inside = checks.get("max_particles_inside_obstacles", [None])[tow["obstacle"]] if checks else None
        close = checks.get("max_particles_closer_than_radius_to_obstacles", [None])[tow["obstacle"]] \
            if checks else None
        drag = drag_from_series(series, tow) if series is not None else {"ok": False, "reason": "no time series"}
        if inside is None and series is not None:  # a failed run: the rows it wrote
            inside = drag.get("max_inside_rows")
        runs.append({"spacing_m": spacing, "dt_s": case.solver.dt, "particles": summary.get("derived", {}).get("particles"),
                     "wall_time_s": summary.get("run", {}).get("wall_time_s"),
                     "steps": summary.get("run", {}).get("steps"), "error": error, "tow": tow, "drag": drag,
                     "max_inside_any_step": inside, "max_closer_than_radius_any_step": close,
                     "run_dir": str(run_dir),
                     "series": None if series is None else {
                         "t": [float(x) for x in series["t"]],
                         "fx": [float(x) for x in series[f"obstacle{tow['obstacle']}_f{tow['axis']}"]]}})
    result = {"case": base.name, "wall_model": base.solver.wall_model, "runs": runs,
              "inside_ok": all(r["max_inside_any_step"] == 0 for r in runs),
              "runs_ok": all(r["error"] is None for r in runs)}
    out.mkdir(parents=True, exist_ok=True)
    (out / "towed_box.json").write_text(json.dumps(jsonable(result), indent=1))
    (out / "towed_box.md").write_text(markdown(result))
    plot(result, out / "towed_box.png")
    return result


def markdown(result: dict) -> str:
    tow = result["runs"][0]["tow"]
    lines = [f"Towed box (wall model {result['wall_model']}): U = {tow['speed_m_s']:g} m/s along {tow['axis']}, "
             f"A = {tow['frontal_area_m2']:.4g} m^2, steady window from {tow['window_s'][0]:.3f} s to "
             f"{tow['window_s'][1]:.3f} s", "",
             "| spacing (mm) | particles | C_D | +- (std of the mean) | drag (N) | vertical force (N) | centres inside the box, any step | closer than the radius | wall time (s) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in result["runs"]:
        d = r["drag"]
        if d.get("ok"):
            cells = f"{d['cd']:.3f} | {d['cd_std_of_mean']:.3f} | {d['drag_N']:.4f} | {d['vertical_force_N']:.4f}"
        else:
            cells = f"- | - | - | - ({d.get('reason')})"
        wall = f"{r['wall_time_s']:.0f}" if r["wall_time_s"] else "-"
        lines.append(f"| {r['spacing_m'] * 1e3:g} | {r['particles']} | {cells} | {r['max_inside_any_step']} | "
                     f"{r['max_closer_than_radius_any_step']} | {wall} |")
        if r["error"]:
            lines.append(f"\nrun at {r['spacing_m'] * 1e3:g} mm failed: {r['error']}\n")
    lines.append("")
    if tow.get("hydrostatic_vertical_force_N") is not None:
        lines.append(f"vertical force of still water on the box's top face (rho0 g (d - h) A_top, a box on the floor): "
                     f"{tow['hydrostatic_vertical_force_N']:.3f} N")
    lines.append("no centre inside the box at any step: " + ("yes" if result["inside_ok"] else "NO"))
    return "\n".join(lines) + "\n"


def plot(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), gridspec_kw={"width_ratios": [2.2, 1]})
    tow = result["runs"][0]["tow"]
    q = 0.5 * tow["rho0"] * tow["speed_m_s"] ** 2 * tow["frontal_area_m2"]
    for r in result["runs"]:
        if r["series"] is None:
            continue
        t = np.asarray(r["series"]["t"])
        f = -tow["sign"] * np.asarray(r["series"]["fx"]) / q
        n = max(1, int(round(0.05 / max(t[1] - t[0], 1e-12)))) if len(t) > 1 else 1
        smooth = np.convolve(f, np.ones(n) / n, mode="same")
        axes[0].plot(t, smooth, lw=1.0, label=f"dx = {r['spacing_m'] * 1e3:g} mm (50 ms mean)")
    axes[0].axvspan(*tow["window_s"], color="0.92", label="steady window")
    axes[0].set(xlabel="t [s]", ylabel="F_x / (0.5 rho U^2 A)", title="force on the box against the motion")
    axes[0].legend(fontsize=8)
    ok = [r for r in result["runs"] if r["drag"].get("ok")]
    if ok:
        axes[1].errorbar([1e3 * r["spacing_m"] for r in ok], [r["drag"]["cd"] for r in ok],
                         yerr=[r["drag"]["cd_std_of_mean"] for r in ok], marker="o", capsize=3)
    axes[1].set(xlabel="spacing [mm]", ylabel="C_D", title="drag coefficient (steady window)")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"Towed box, U = {tow['speed_m_s']:g} m/s, wall model {result['wall_model']}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def stored_checks(result: dict) -> list[dict]:
    """The rows of the stored result (:mod:`rbcsph.validation.results`) of :func:`validate`'s ``result``."""
    from rbcsph.validation.results import check

    rows = []
    for run in result["runs"]:
        mm = f"{1e3 * run['spacing_m']:g} mm"
        drag = run["drag"]
        rows.append(check(f"drag coefficient C_D, {mm}", drag.get("cd") if drag.get("ok") else None, "", 2))
        rows.append(check(f"particle centres inside the box at any step, {mm}", run["max_inside_any_step"], "", 0,
                          "0", run["max_inside_any_step"] == 0 and run["error"] is None))
    return rows
