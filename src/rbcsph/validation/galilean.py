"""The Galilean check of the moving walls (``rbcsph validate galilean``).

Still water in a tank moving at constant velocity (built-in case ``galilean-tank``) must stay at rest
relative to the tank, with the pressure of the same tank at rest. The case is run twice, side by side in one
process: as given (moving) and with ``tank.motion`` removed (at rest). Every ``sample_every`` seconds each
run records

- the largest speed relative to the tank, ``max_a |v_a - v_tank(x_a, t)|`` [m/s];
- the RMS difference of the pressure from the hydrostatic ``rho0 g (H - z_rel)`` (``z_rel`` the height
  above the tank's floor, ``H`` the free surface of the case at rest), over ``rho0 g H``;

and at the end the largest distance between the particle positions relative to the tank in the two runs.
The samples are taken in simulated time: at the first step that reaches each multiple of ``sample_every``
(with the adaptive step, ``solver.time_step = "adaptive"``, the steps land on them, and each run takes its
own steps; both end at ``t_end``). The steps are timed in interleaved chunks (the two runs alternate every
``chunk`` steps after a warm-up of ``chunk`` steps each, where Numba compiles), so that the cost ratio
moving / at rest (per step) is measured in one run on a shared machine. Outputs in ``OUT``: ``galilean.json``, ``galilean.md``, ``galilean.png``.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rbcsph.config.case_files import load_case
from rbcsph.config.models import Case
from rbcsph.physics.free_surface import free_surface_height
from rbcsph.solver.time_step import next_stop, reached

#: The issue's target: the largest speed relative to the tank over the run [m/s].
SPEED_TARGET = 0.01


@dataclass
class _Run:
    label: str
    sim: object
    times: list = field(default_factory=list)
    rel_speed: list = field(default_factory=list)
    p_error: list = field(default_factory=list)
    step_seconds: float = 0.0
    timed_steps: int = 0
    collision_seconds: float = 0.0
    due: float = 0.0  # the next sampling time [s]

    def tank_shift(self, t: float) -> np.ndarray:
        motion = self.sim.wall_motion
        if motion is None or motion.tank is None:
            return np.zeros(3)
        pose = motion.tank_pose(t)
        return pose.origin - pose.centre

    def sample(self, case: Case) -> None:
        sim = self.sim
        t = sim.time
        out = sim.fields()
        pos, vel, p = out["position"], out["velocity"], out["pressure"]
        motion = sim.wall_motion
        v_tank = np.zeros_like(vel) if motion is None else motion.tank_velocity(pos, t)
        rel = np.sqrt(np.sum((vel - v_tank) ** 2, axis=1))
        z_rel = pos[:, 2] - self.tank_shift(t)[2]
        top = free_surface_height(case)
        scale = case.physics.rho0 * sim.const.g * (top - case.tank.origin[2])
        hydro = case.physics.rho0 * sim.const.g * (top - z_rel)
        self.times.append(t)
        self.rel_speed.append(float(np.max(rel)))
        self.p_error.append(float(np.sqrt(np.mean((p - hydro) ** 2)) / scale))

    def done(self, t_end: float) -> bool:
        """Whether the run has reached ``t_end``: round(t_end / dt) steps with the fixed step, the time with
        the adaptive one (as :meth:`rbcsph.solver.simulation.Simulation.run`)."""
        sim = self.sim
        if not sim.adaptive:
            return sim.step_count >= int(round(t_end / sim.dt))
        return reached(sim.time, t_end, sim.stop_tolerance)

    def advance(self, case: Case, steps: int, t_end: float, sample_every: float) -> float:
        """At most ``steps`` steps towards ``t_end``, sampling at each multiple of ``sample_every`` reached;
        the seconds spent sampling (not the step's cost)."""
        sim, spent = self.sim, 0.0
        tol = sim.stop_tolerance
        for _ in range(steps):
            if self.done(t_end):
                break
            sim.step(min(t_end, self.due))  # the adaptive step lands on it; the fixed one does not read it
            if reached(sim.time, self.due, tol):
                t1 = time.perf_counter()
                self.sample(case)
                spent += time.perf_counter() - t1
                self.due = next_stop(sim.time, sample_every, tol)
        return spent

    def relative_positions(self) -> np.ndarray:
        return self.sim.fields()["position"] - self.tank_shift(self.sim.time)


def run_check(case: Case | None = None, t_end: float | None = None, sample_every: float = 0.01,
              chunk: int = 50) -> dict:
    """Run ``case`` (default: the built-in ``galilean-tank``) moving and at rest; return the numbers."""
    from rbcsph.solver.simulation import Simulation

    case = load_case("galilean-tank") if case is None else case
    if case.tank.motion is None:
        raise ValueError("the Galilean check needs a case with tank.motion")
    t_end = case.solver.t_end if t_end is None else float(t_end)
    at_rest = Case.model_validate({**case.model_dump(), "tank": {**case.tank.model_dump(), "motion": None}})
    runs = [_Run("at rest", Simulation.from_case(at_rest)), _Run("moving", Simulation.from_case(case))]
    for run in runs:
        run.sample(case)
        run.due = next_stop(run.sim.time, sample_every, run.sim.stop_tolerance)
    first = True
    while not all(run.done(t_end) for run in runs):
        for run in runs:
            t0, c0, n0 = time.perf_counter(), run.sim.timers.collisions, run.sim.step_count
            sampling = run.advance(case, chunk, t_end, sample_every)
            if not first:  # the first chunk compiles
                run.step_seconds += time.perf_counter() - t0 - sampling
                run.collision_seconds += run.sim.timers.collisions - c0
                run.timed_steps += run.sim.step_count - n0
        first = False
    rest, moving = runs
    gap = float(np.max(np.linalg.norm(moving.relative_positions() - rest.relative_positions(), axis=1)))
    result = {
        "case": case.name, "particles": int(rest.sim.state.n), "t_end_s": t_end, "dt_s": case.solver.dt,
        "time_step": case.solver.time_step, "steps": {r.label: r.sim.step_count for r in runs},
        "tank_velocity_m_s": list(case.tank.motion.velocity),
        "max_relative_speed_m_s": {r.label: max(r.rel_speed) for r in runs},
        "final_pressure_error": {r.label: r.p_error[-1] for r in runs},
        "max_pressure_error": {r.label: max(r.p_error) for r in runs},
        "max_position_difference_m": gap,
        "formulation": case.solver.formulation,
        "step_ms": {r.label: 1e3 * r.step_seconds / max(r.timed_steps, 1) for r in runs},
        "collisions_ms": {r.label: 1e3 * r.collision_seconds / max(r.timed_steps, 1) for r in runs},
        "timed_steps": {r.label: r.timed_steps for r in runs},
        "speed_target_m_s": SPEED_TARGET,
        "series": {r.label: {"t": r.times, "max_relative_speed": r.rel_speed, "pressure_error": r.p_error}
                   for r in runs},
    }
    # a run of one chunk times nothing (its steps compile): no ratio then
    at_rest = result["step_ms"]["at rest"]
    result["step_cost_ratio"] = result["step_ms"]["moving"] / at_rest if at_rest > 0 else None
    result["speed_target_met"] = result["max_relative_speed_m_s"]["moving"] < SPEED_TARGET
    return result


def write_outputs(result: dict, out: Path) -> None:
    """``galilean.json``, ``galilean.md`` and ``galilean.png`` in ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    (out / "galilean.json").write_text(json.dumps(result, indent=1))
    (out / "galilean.md").write_text(markdown(result))
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for label, style in (("at rest", "-"), ("moving", "--")):
        s = result["series"][label]
        axes[0].plot(s["t"], s["max_relative_speed"], style, label=f"tank {label}")
        axes[1].plot(s["t"], s["pressure_error"], style, label=f"tank {label}")
    axes[0].axhline(SPEED_TARGET, color="grey", lw=0.8, ls=":", label="target 0.01 m/s")
    axes[0].set(xlabel="t [s]", ylabel="largest speed relative to the tank [m/s]", yscale="log")
    axes[1].set(xlabel="t [s]", ylabel="RMS (P - rho0 g (H - z)) / (rho0 g H)")
    for ax in axes:
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    v = result["tank_velocity_m_s"]
    fig.suptitle(f"Galilean check ({result['formulation']} form): still water, tank at rest and moving at "
                 f"({v[0]:g}, {v[1]:g}, {v[2]:g}) m/s, {result['particles']} particles", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "galilean.png", dpi=120)
    plt.close(fig)


def markdown(result: dict) -> str:
    """The numbers as a Markdown table."""
    rows = ["| | tank at rest | tank moving |", "|---|---|---|"]
    for key, what, fmt in (("max_relative_speed_m_s", "largest speed relative to the tank [m/s]", ".3g"),
                           ("final_pressure_error", "RMS pressure error / (rho0 g H) at the end", ".3g"),
                           ("max_pressure_error", "largest RMS pressure error / (rho0 g H)", ".3g"),
                           ("step_ms", "step cost [ms]", ".3f"),
                           ("collisions_ms", "of which the drift with the collisions [ms]", ".3f")):
        rows.append(f"| {what} | {result[key]['at rest']:{fmt}} | {result[key]['moving']:{fmt}} |")
    ratio = result["step_cost_ratio"]
    timed = result["timed_steps"]
    if isinstance(timed, dict):  # one count per run (a result stored before had one for both)
        timed = " and ".join(f"{timed[label]}" for label in ("at rest", "moving")) if \
            timed["at rest"] != timed["moving"] else timed["at rest"]
    cost = (f"{ratio:.3f} per step ({timed} steps each, interleaved)" if ratio is not None
            else "not measured (the run is shorter than the steps that compile)")
    rows.append(f"\nLargest distance between the positions relative to the tank, moving vs at rest, at "
                f"t = {result['t_end_s']:g} s: {result['max_position_difference_m']:.3g} m. Step cost ratio moving / "
                f"at rest: {cost}.")
    return "\n".join(rows) + "\n"


def stored_checks(result: dict) -> list[dict]:
    """The rows of the stored result (:mod:`rbcsph.validation.results`) of :func:`run_check`'s ``result``."""
    from rbcsph.validation.results import check

    speed = result["max_relative_speed_m_s"]
    return [check("largest speed relative to the tank, moving", speed["moving"], "m/s", 3,
                  f"< {result['speed_target_m_s']:g} m/s", result["speed_target_met"]),
            check("largest speed, the same tank at rest", speed["at rest"], "m/s", 3),
            check("largest distance between the positions relative to the tank, moving / at rest",
                  result["max_position_difference_m"], "m", 3),
            check("RMS pressure error / (rho0 g H) at the end, moving", result["final_pressure_error"]["moving"],
                  "%", 2)]
