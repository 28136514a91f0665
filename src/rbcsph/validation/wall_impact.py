r"""A block of water hitting a wall (``rbcsph validate wall-impact``): the water hammer, its release and the
energy budget (issue 29, item 3), and, in 3-D, the stagnation pressure.

**The 1-D impact.** A block of water of length ``L`` = :data:`LENGTH` fills the cross-section of a closed tank
(:data:`TANK`: 0.2 x 0.025 x 0.025 m, the block from the end wall x = 0 to x = L) and moves at ``U`` =
:data:`SPEED` toward that wall, no gravity, the sound speed set to ``c0`` = :data:`C0` (``solver.c0``): the
flow is one-dimensional. In linear acoustics the wall stops the water at once: a compression wave runs from
the wall into the block, behind it the water is at rest at the water-hammer pressure

.. math:: P_{wh} = \rho_0 c_0 U,

it reaches the free end at ``L/c0`` and comes back as a release wave, behind which the water moves away at
``U`` with ``P = 0``; at ``2L/c0`` the whole block leaves the wall at ``U``: the wall pressure is a step of
height ``rho0 c0 U`` over ``0 < t < 2L/c0`` and 0 after, and the block rebounds elastically (its kinetic
energy, turned into internal energy of the compressed water and back, is all returned). At ``U/c0 = 0.05``
the Tait water (gamma = 7) is slightly stiffer than linear: the exact solution is a shock, whose pressure
follows from the Rankine-Hugoniot conditions at the wall, :math:`\rho_1 s = \rho_0 (s + U)`,
:math:`P_1 = \rho_0 U (s + U)` with Tait's :math:`P_1 = B[(\rho_1/\rho_0)^\gamma - 1]` (:func:`tait_shock`:
1.100 rho0 c0 U at ``U/c0 = 0.05``, about :math:`1 + (\gamma + 1) U / (4 c_0)`), and whose release comes back
sooner, at the compressed water's sound speed (at 0.87 of ``2L/c0`` here); both are given beside the
acoustic values.

Measured (a pressure probe on the wall face at mid-section, :mod:`rbcsph.diagnostics.probes`, read every
step; a dry reading, NaN, counts as 0 Pa):

- the **plateau**: the mean wall pressure over ``[0.2, 0.8] x 2L/c0`` (:data:`PLATEAU`) after the first
  contact (t = 0: the block starts against the wall) over ``rho0 c0 U``, and its RMS about that mean;
- the **release**: the mean wall pressure over ``[1.2, 1.8] x 2L/c0`` (:data:`RELEASE`) over ``rho0 c0 U``
  (0 in theory), and the time the wall pressure first falls below half the plateau;
- the **energy budget** (:class:`rbcsph.diagnostics.energy.EnergyBudget`, every :data:`ENERGY_EVERY` steps):
  the kinetic energy at the end (``2.0 x 2L/c0``, :data:`T_END`) over its start (1 in the acoustic limit), the
  kinetic + internal energy lost over the start's kinetic energy, what each numerical term removed over it,
  and the budget's drift (kinetic + internal + all removed, less its start) over it; the block's mean
  velocity at the end over ``U`` (+1: a full rebound).

**The 3-D impact** (``--stagnation``, off by default: measured at 5 mm with the recipe "rbcsph", the water
leaves the centre of the wall after the acoustic phase, the probe dry from t U/L = 0.01 to 0.27, so the
mean below is not yet the stagnation pressure; without gravity the tension limit, rho0 times the square of
the expected speed, is about 0). A block of the same length and speed, of square
section :data:`WIDTH_3D` (0.04 m) centred in a larger closed tank (:data:`TANK_3D`), so that it spreads over
the wall: after the acoustic phase (a few ``width / c0``) the wall pressure at the centre settles to the
stagnation pressure of the jet, :math:`\rho_0 U^2 / 2`. Measured: the mean of the centre probe over ``t U / L``
in [0.2, 0.5] (:data:`STAGNATION_WINDOW`, before the block's rear arrives) over ``rho0 U^2 / 2``.

Targets: the 1-D plateau within :data:`PLATEAU_BAND` of ``rho0 c0 U`` (the band holds the acoustic value
and the Tait shock's; see its comment); the others are reported. Outputs in ``OUT``: ``wall_impact.json``
(the numbers and the series), ``wall_impact.md``, ``wall_impact.png``.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from rbcsph.config.case_files import case_from_dict
from rbcsph.config.models import Case
from rbcsph.validation.results import check

#: The tank of the 1-D impact [m]: the block fills its cross-section (10 x 10 particles at the default spacing;
#: its side walls, parallel to the flow, take no part in the 1-D solution).
TANK = (0.2, 0.025, 0.025)
#: The block's length along x [m].
LENGTH = 0.1
#: The block's speed toward the wall x = 0 [m/s].
SPEED = 1.0
#: The sound speed (solver.c0) [m/s]: U / c0 = 0.05.
C0 = 20.0
#: The default particle spacing [m] (40 particles along the block).
SPACING = 0.0025
#: The time step, as a share of the stability limit (rbcsph.solver.setup.derived_constants), unless --set
#: solver.dt gives one.
DT_FRACTION = 0.4
#: The plateau's window, in units of the acoustic time 2L/c0.
PLATEAU = (0.2, 0.8)
#: The release's window, in units of 2L/c0.
RELEASE = (1.2, 1.8)
#: The end of the 1-D run, in units of 2L/c0.
T_END = 2.0
#: The energy budget's term powers are sampled every this many steps.
ENERGY_EVERY = 5
#: The target band of the plateau / (rho0 c0 U): from the acoustic value 1 to 1.15, which holds the Tait
#: shock's 1.100 at U / c0 = 0.05 and 5 % above it for the kernel's smoothing of the front (the band is not
#: fitted to the measurement: a plateau outside it is a finding, not a band to widen).
PLATEAU_BAND = (1.0, 1.15)
#: The tank of the 3-D impact [m].
TANK_3D = (0.2, 0.16, 0.16)
#: The 3-D impact's spacing, in default spacings (5 mm: 8 particles across the block).
SPACING_3D_FACTOR = 2.0
#: The 3-D block's width and height [m] (centred in y and z).
WIDTH_3D = 0.04
#: The 3-D run's end and the stagnation window, in units of L / U.
T_END_3D = 0.5
STAGNATION_WINDOW = (0.2, 0.5)


def tait_shock(speed: float = SPEED, c0: float = C0, gamma: float = 7.0) -> dict:
    """The exact impact of a Tait fluid moving at ``speed`` against a rigid wall (module docstring): the
    density ratio ``r`` behind the shock, the wall pressure over rho0 c0 U, the shock speed over c0, and the
    time the release wave comes back to the wall over 2L/c0 (the shock meets the free end moving at -U, the
    release's head returns at the compressed water's sound speed c0 r^((gamma - 1)/2))."""
    m = speed / c0

    def mismatch(r):  # Tait's P1 against the Rankine-Hugoniot P1, both over rho0 c0^2
        return (r ** gamma - 1.0) / gamma - m * m * r / (r - 1.0)

    lo, hi = 1.0 + 1e-12, 1.0 + 10.0 * m
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mismatch(mid) > 0.0:
            hi = mid
        else:
            lo = mid
    r = 0.5 * (lo + hi)
    s = m / (r - 1.0)  # shock speed / c0
    t_meet = 1.0 / (s + m)  # in units of L / c0
    back = t_meet + s * t_meet / r ** (0.5 * (gamma - 1.0))
    return {"density_ratio": r, "pressure_over_rho_c_u": s + m, "shock_speed_over_c0": s,
            "release_over_2l_c0": 0.5 * back}


def impact_case(spacing: float = SPACING, overrides: list[str] = (), three_d: bool = False) -> Case:
    """The case of the 1-D impact (or of the 3-D one) at ``spacing``, ``overrides`` (``KEY=VALUE``) applied
    last; ``solver.dt`` is :data:`DT_FRACTION` of the stability limit unless an override sets it."""
    from rbcsph.solver.setup import derived_constants

    if three_d:
        tank, t_end = TANK_3D, T_END_3D * LENGTH / SPEED
        lo_yz = 0.5 * (TANK_3D[1] - WIDTH_3D)
        lo, hi = [0.0, lo_yz, lo_yz], [LENGTH, lo_yz + WIDTH_3D, lo_yz + WIDTH_3D]
    else:
        tank, t_end = TANK, T_END * 2.0 * LENGTH / C0
        lo, hi = [0.0, 0.0, 0.0], [LENGTH, TANK[1], TANK[2]]
    data = {"name": "wall-impact-3d" if three_d else "wall-impact",
            "description": "a block of water thrown at a wall (rbcsph validate wall-impact)",
            "tank": {"size": list(tank)},
            "fluid": [{"lo": lo, "hi": hi, "spacing": float(spacing), "velocity": [-SPEED, 0.0, 0.0]}],
            "physics": {"gravity": [0.0, 0.0, 0.0]},
            "solver": {"c0": C0, "t_end": t_end, "dt": 1e-6},  # below any limit here, replaced below
            "output": {"vtk": False, "hdf5": False, "figures": False},
            "probes": {"every": 0.0, "pressure": [{"name": "wall", "point": [0.0, 0.5 * tank[1], 0.5 * tank[2]]}]}}
    case = case_from_dict(data, list(overrides))
    if not any(o.split("=", 1)[0].strip() == "solver.dt" for o in overrides):
        data["solver"]["dt"] = DT_FRACTION * derived_constants(case).dt_limit
        case = case_from_dict(data, list(overrides))
    return case


def run_impact(case: Case, t_end: float | None = None, energy_every: int = ENERGY_EVERY) -> dict:
    """Run ``case`` to ``t_end`` (default its own), reading the wall probe and the energies every step."""
    from rbcsph.diagnostics.energy import EnergyBudget
    from rbcsph.diagnostics.probes import ProbeSampler
    from rbcsph.solver.simulation import Simulation

    sim = Simulation.from_case(case)
    budget = EnergyBudget(sim, every=energy_every).attach(sim)
    sampler = ProbeSampler(case)
    t_end = case.solver.t_end if t_end is None else float(t_end)
    series = {k: [] for k in ("t", "wall_pa", "kinetic_j", "internal_j", "total_j", "mean_u")}
    removed = []

    def sample():
        row = budget.row(sim)
        series["t"].append(sim.time)
        series["wall_pa"].append(sampler.sample(sim)["wall"])
        series["kinetic_j"].append(budget.kinetic(sim))
        series["internal_j"].append(row["internal_energy"])
        series["total_j"].append(row["energy_total"])
        series["mean_u"].append(float(np.mean(sim.state.vel[:, 0])))
        removed.append({k[len("removed_"):]: v for k, v in row.items() if k.startswith("removed_")})

    start = time.perf_counter()
    sample()
    while sim.time < t_end - 0.5 * sim.dt:
        sim.step()
        sample()
    out = {k: np.asarray(v, dtype=float) for k, v in series.items()}
    out["removed_j"] = removed[-1]
    out["particles"] = int(sim.state.n)
    out["steps"] = int(sim.step_count)
    out["dt_s"] = float(sim.dt)
    out["wall_time_s"] = time.perf_counter() - start
    return out


def _mean_in(t, v, lo, hi) -> tuple[float, float]:
    """(mean, RMS about it) of ``v`` over ``lo <= t <= hi``, a dry sample (NaN) read as 0."""
    inside = (t >= lo - 1e-12) & (t <= hi + 1e-12)
    w = np.nan_to_num(v[inside], nan=0.0)
    if not len(w):
        return math.nan, math.nan
    mean = float(np.mean(w))
    return mean, float(np.sqrt(np.mean((w - mean) ** 2)))


def measure_1d(run: dict, case: Case) -> dict:
    """The numbers of the 1-D impact (module docstring) from :func:`run_impact`'s series."""
    rho0, c0, u = case.physics.rho0, case.solver.c0, SPEED
    scale = rho0 * c0 * u
    acoustic = 2.0 * LENGTH / c0
    tau = run["t"] / acoustic
    p = run["wall_pa"] / scale
    plateau, plateau_rms = _mean_in(tau, p, *PLATEAU)
    release, release_rms = _mean_in(tau, p, *RELEASE)
    late = np.flatnonzero((tau > PLATEAU[1]) & (np.nan_to_num(p, nan=0.0) < 0.5 * plateau))
    k0 = float(run["kinetic_j"][0])
    end_energy = run["kinetic_j"][-1] + run["internal_j"][-1]
    return {"spacing_m": case.spacing, "particles": run["particles"], "steps": run["steps"], "dt_s": run["dt_s"],
            "c0_m_s": c0, "speed_m_s": u, "length_m": LENGTH, "acoustic_time_s": acoustic,
            "water_hammer_pa": scale, "plateau_over_water_hammer": plateau, "plateau_rms_over_water_hammer":
            plateau_rms, "release_over_water_hammer": release, "release_rms_over_water_hammer": release_rms,
            "release_time_over_acoustic": float(tau[late[0]]) if len(late) else None,
            "peak_over_water_hammer": float(np.nanmax(p)) if np.isfinite(p).any() else None,
            "kinetic_ratio_end": float(run["kinetic_j"][-1] / k0),
            "energy_lost_over_kinetic": float((k0 - end_energy) / k0),
            "removed_over_kinetic": {k: float(v / k0) for k, v in run["removed_j"].items()},
            "budget_drift_over_kinetic": float((run["total_j"][-1] - run["total_j"][0]) / k0),
            "mean_u_end_over_u": float(run["mean_u"][-1] / u), "wall_time_s": run["wall_time_s"],
            "theory_tait_shock": tait_shock(u, c0, case.solver.gamma)}


def measure_3d(run: dict, case: Case) -> dict:
    """The stagnation pressure of the 3-D impact (module docstring)."""
    rho0, u = case.physics.rho0, SPEED
    scale = 0.5 * rho0 * u * u
    tau = run["t"] * u / LENGTH
    mean, rms = _mean_in(tau, run["wall_pa"] / scale, *STAGNATION_WINDOW)
    return {"spacing_m": case.spacing, "particles": run["particles"], "steps": run["steps"],
            "stagnation_pa": scale, "stagnation_over_half_rho_u2": mean, "stagnation_rms_over_half_rho_u2": rms,
            "wall_time_s": run["wall_time_s"]}


def validate(out: Path | str, *, spacing: float = SPACING, overrides: list[str] = (), stagnation: bool = False,
             spacing_3d: float | None = None, progress: bool = True) -> dict:
    """Run the 1-D impact (and the 3-D one) into ``out``; return the numbers, with the series for the figure."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    case = impact_case(spacing, list(overrides))
    if progress:
        print(f"1-D impact: spacing {spacing:g} m, dt {case.solver.dt:.3g} s, recipe {case.solver.recipe!r}",
              flush=True)
    run = run_impact(case)
    result = {"recipe": case.solver.recipe, "overrides": list(overrides), "one_d": measure_1d(run, case),
              "series_1d": {"t_over_acoustic": (run["t"] / (2.0 * LENGTH / C0)).tolist(),
                            "wall_over_water_hammer": (run["wall_pa"] / (case.physics.rho0 * C0 * SPEED)).tolist()},
              "three_d": None}
    if stagnation:
        case3 = impact_case(spacing_3d or SPACING_3D_FACTOR * SPACING, list(overrides), three_d=True)
        if progress:
            print(f"3-D impact: spacing {case3.spacing:g} m, dt {case3.solver.dt:.3g} s", flush=True)
        run3 = run_impact(case3)
        result["three_d"] = measure_3d(run3, case3)
        result["series_3d"] = {"t_u_over_l": (run3["t"] * SPEED / LENGTH).tolist(),
                               "wall_over_half_rho_u2": (run3["wall_pa"] / (0.5 * case3.physics.rho0 * SPEED ** 2)).tolist()}
    result["plateau_target_met"] = bool(PLATEAU_BAND[0] <= result["one_d"]["plateau_over_water_hammer"]
                                        <= PLATEAU_BAND[1])
    (out / "wall_impact.json").write_text(json.dumps(_plain(result), indent=1) + "\n")
    (out / "wall_impact.md").write_text(markdown(result))
    write_figure(result, out / "wall_impact.png")
    return result


def _plain(value):
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def stored_checks(result: dict) -> list[dict]:
    """The stored result's rows (:func:`rbcsph.validation.results.check`)."""
    m = result["one_d"]
    th = m["theory_tait_shock"]
    lo, hi = PLATEAU_BAND
    rows = [
        check(f"1-D wall pressure plateau / (rho0 c0 U), mean over {PLATEAU[0]:g}-{PLATEAU[1]:g} x 2L/c0, "
              f"{1e3 * m['spacing_m']:g} mm", m["plateau_over_water_hammer"], "", 3, f"{lo:g} to {hi:g}",
              lo <= m["plateau_over_water_hammer"] <= hi),
        check("the same, Tait shock (exact, U/c0 = 0.05)", th["pressure_over_rho_c_u"], "", 3),
        check("1-D plateau RMS about its mean / (rho0 c0 U)", m["plateau_rms_over_water_hammer"], "", 3),
        check(f"1-D wall pressure after the release, mean over {RELEASE[0]:g}-{RELEASE[1]:g} x 2L/c0 / (rho0 c0 U)",
              m["release_over_water_hammer"], "", 3),
        check("1-D release time / (2L/c0) (wall pressure below half the plateau)", m["release_time_over_acoustic"],
              "", 3),
        check("the same, Tait shock (exact)", th["release_over_2l_c0"], "", 3),
        check(f"1-D kinetic energy at {T_END:g} x 2L/c0 / at the start (1: elastic)", m["kinetic_ratio_end"], "", 3),
        check("1-D kinetic + internal energy lost / initial kinetic", m["energy_lost_over_kinetic"], "%", 1),
        check("1-D energy budget drift (with every term's removal) / initial kinetic", m["budget_drift_over_kinetic"],
              "%", 2),
        check("1-D mean velocity at the end / U (+1: full rebound)", m["mean_u_end_over_u"], "", 3),
    ]
    s = result.get("three_d")
    if s:
        rows.append(check(f"3-D stagnation pressure / (rho0 U^2 / 2), mean over t U/L = {STAGNATION_WINDOW[0]:g}-"
                          f"{STAGNATION_WINDOW[1]:g}, {1e3 * s['spacing_m']:g} mm", s["stagnation_over_half_rho_u2"],
                          "", 3))
    return rows


def markdown(result: dict) -> str:
    """A short Markdown report of ``result``."""
    from rbcsph.validation.results import format_value

    m = result["one_d"]
    lines = [f"Block of water hitting a wall, recipe {result['recipe']!r}: L = {LENGTH:g} m, U = {SPEED:g} m/s, "
             f"c0 = {m['c0_m_s']:g} m/s, {m['particles']} particles at {1e3 * m['spacing_m']:g} mm, {m['steps']} "
             f"steps ({m['wall_time_s']:.0f} s)", "", "| quantity | measured | target | met |", "|---|---|---|---|"]
    for row in stored_checks(result):
        met = {True: "yes", False: "**no**", None: ""}[row["met"]]
        lines.append(f"| {row['quantity']} | {format_value(row)} | {row['target'] or ''} | {met} |")
    lines += ["", "Energy removed by each term / initial kinetic energy: " + ", ".join(
        f"{k} {100 * v:.2f} %" for k, v in m["removed_over_kinetic"].items() if abs(v) > 5e-5)]
    return "\n".join(lines) + "\n"


def write_figure(result: dict, path: Path) -> None:
    """Wall pressure / (rho0 c0 U) against t c0 / (2L), with the theory; the 3-D stagnation beside."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    three = result.get("three_d") is not None
    fig, axes = plt.subplots(1, 2 if three else 1, figsize=(11 if three else 6.5, 4.2), squeeze=False)
    ax = axes[0, 0]
    s = result["series_1d"]
    th = result["one_d"]["theory_tait_shock"]
    ax.plot(s["t_over_acoustic"], s["wall_over_water_hammer"], color="C0", lw=1.0, label="rbcsph, wall probe")
    ax.plot([0, 1, 1, T_END], [1, 1, 0, 0], color="k", lw=1.0, ls="--", label="linear acoustics")
    tr, tp = th["release_over_2l_c0"], th["pressure_over_rho_c_u"]
    ax.plot([0, tr, tr, T_END], [tp, tp, 0, 0], color="0.5", lw=1.0, ls=":", label="Tait shock (exact)")
    ax.axvspan(*PLATEAU, color="0.93", label="plateau window")
    ax.set(xlabel="t c0 / (2L)", ylabel="P_wall / (rho0 c0 U)",
           title=f"1-D impact, {1e3 * result['one_d']['spacing_m']:g} mm, recipe {result['recipe']}")
    ax.legend(fontsize=8)
    if three:
        ax = axes[0, 1]
        s3 = result["series_3d"]
        ax.plot(s3["t_u_over_l"], s3["wall_over_half_rho_u2"], color="C1", lw=0.8, label="rbcsph, centre probe")
        ax.axhline(1.0, color="k", ls="--", lw=1.0, label="rho0 U^2 / 2")
        ax.axvspan(*STAGNATION_WINDOW, color="0.93", label="window")
        ax.set(xlabel="t U / L", ylabel="P_wall / (rho0 U^2 / 2)", ylim=(-2, 10),
               title=f"3-D impact (block {WIDTH_3D * 1e3:g} mm wide), {1e3 * result['three_d']['spacing_m']:g} mm")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
