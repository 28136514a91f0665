"""What each kind of case samples into its time series and checks at the end (a table, not an if-chain).

- ``generic``: time, kinetic energy, particle count, largest speed.
- ``hydrostatic`` (paper 3.1): + largest displacement and largest |P_mod|; at the end the pressure errors
  against rho0 g (H - z) and the figures (Fig. 10 like, pressure against depth).
- ``dam-break`` (paper 3.2): + surge front on the floor and column height at the back wall; at the end the
  comparison with Martin & Moyce (1952), the figures (front, height, side views, animation).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rbcsph.walls import collisions as walls
from rbcsph.config.models import Case
from rbcsph.solver.setup import free_surface_height, lattice

BASE_COLUMNS = ["t", "step", "kinetic_energy", "particles", "max_speed", "particles_outside"]
BASE_COMMENTS = ["t [s]; step; kinetic_energy [J]; particles [-]; max_speed [m/s]; "
                 "particles_outside: centres closer than the radius to a wall (must be 0)"]


class GenericAnalysis:
    """Time series of energy, count, speed; end checks that no particle was lost."""

    extra_columns: list[str] = []
    extra_comments: list[str] = []

    def __init__(self, case: Case):
        self.case = case
        # a case with a moving box obstacle: its force and the centres inside it, every step
        # (rbcsph.diagnostics.obstacle_force, attached to the run at its first sample)
        self.obstacle_force = None
        self._moving_boxes = any(o.motion is not None for o in case.obstacles)

    def _obstacle_columns(self) -> list[str]:
        from rbcsph.diagnostics.obstacle_force import ObstacleForce

        return ObstacleForce.columns(len(self.case.obstacles)) if self._moving_boxes else []

    def columns(self) -> list[str]:
        return BASE_COLUMNS + self.extra_columns + self._obstacle_columns()

    def column_comments(self) -> list[str]:
        from rbcsph.diagnostics.obstacle_force import ObstacleForce

        return BASE_COMMENTS + self.extra_comments + (ObstacleForce.comments() if self._moving_boxes else [])

    def sample(self, sim) -> dict:
        st = sim.state
        v2 = np.einsum("ij,ij->i", st.vel, st.vel)
        motion = sim.wall_motion
        if motion is not None and motion.boxes_rotate:  # turned boxes, each in its own frame
            outside = len(motion.clearance_violations(st.pos, sim.const.radius, sim.time, tol=1e-9))
        else:
            outside = len(walls.clearance_violations(st.pos, sim.const.radius, sim.planes, sim.boxes, tol=1e-9))
        row = {"t": sim.time, "step": sim.step_count, "kinetic_energy": float(0.5 * np.dot(st.mass, v2)),
               "particles": st.n, "max_speed": float(np.sqrt(v2.max())) if st.n else 0.0,
               "particles_outside": outside}
        row.update(self.sample_extra(sim))
        if self._moving_boxes:
            if self.obstacle_force is None:
                from rbcsph.diagnostics.obstacle_force import ObstacleForce

                self.obstacle_force = ObstacleForce(len(self.case.obstacles)).attach(sim)
            row.update(self.obstacle_force.row())
        return row

    def sample_extra(self, sim) -> dict:
        return {}

    def finish(self, sim, rows: list[dict], out_dir: Path, figures: bool = True) -> dict:
        counts = [r["particles"] for r in rows]
        outside = [r["particles_outside"] for r in rows]
        checks = {"particle_count_constant": bool(len(set(counts)) <= 1),
                  "max_particles_outside": int(max(outside)) if outside else 0,
                  "max_speed_m_per_s": float(max(r["max_speed"] for r in rows)) if rows else 0.0}
        if self.obstacle_force is not None:  # every step of the run, not only the rows
            checks["max_particles_inside_obstacles"] = [int(v) for v in self.obstacle_force.max_inside_run]
            checks["max_particles_closer_than_radius_to_obstacles"] = [
                int(v) for v in self.obstacle_force.max_too_close_run]
        checks.update(self.finish_extra(sim, rows, Path(out_dir), figures))
        return checks

    def finish_extra(self, sim, rows, out_dir: Path, figures: bool) -> dict:
        return {}


class HydrostaticAnalysis(GenericAnalysis):
    """Still water in a reservoir (paper 3.1): nothing may move; pressure must be hydrostatic."""

    extra_columns = ["max_displacement", "max_abs_modified_pressure"]
    extra_comments = ["max_displacement [m] from t = 0; max_abs_modified_pressure [Pa]"]

    def __init__(self, case: Case):
        super().__init__(case)
        # the positions at t = 0 are the lattice of the blocks, in particle-id order (also after --resume)
        self._pos0 = np.vstack([lattice(block) for block in case.fluid])

    def sample_extra(self, sim) -> dict:
        f = sim.fields()
        disp = float(np.sqrt(np.max(np.sum((f["position"] - self._pos0) ** 2, axis=1))))
        return {"max_displacement": disp,
                "max_abs_modified_pressure": float(np.abs(f["modified_pressure"]).max())}

    def finish_extra(self, sim, rows, out_dir, figures) -> dict:
        from rbcsph.analysis.hydrostatic import (plot_pressure_fields, plot_pressure_vs_depth,
                                                 pressure_errors)

        f = sim.fields()
        rho0 = self.case.physics.rho0
        top = free_surface_height(self.case)
        hydro = rho0 * sim.const.g * (top - f["position"][:, 2])
        exclude = 2.0 * sim.const.h0  # "excluding particles within 2h of a wall or the surface" (issue 3)
        errors = pressure_errors(f["position"], f["pressure"], rho0, sim.const.g, top, exclude,
                                 tank=self.case.tank.size)
        out = {"max_displacement_m": max(r["max_displacement"] for r in rows),
               "max_abs_modified_pressure_Pa": max(r["max_abs_modified_pressure"] for r in rows),
               "pressure_error": errors, "pressure_error_excluding_within_m": exclude}
        if figures:
            plot_pressure_fields(f["position"], hydro if self.case.solver.formulation == "modified"
                                 else f["pressure"], f["modified_pressure"], out_dir / "fig10_pressure_fields.png")
            plot_pressure_vs_depth(f["position"][:, 2], f["pressure"], top, rho0, sim.const.g,
                                   out_dir / "pressure_vs_depth.png",
                                   label=f"SPH ({self.case.solver.formulation} form, {self.case.solver.kernel})")
        return out


class DamBreakAnalysis(GenericAnalysis):
    """3-D dam break (paper 3.2): front and column height against Martin & Moyce (1952)."""

    extra_columns = ["front", "height"]
    extra_comments = ["front [m]: surge front on the floor from the back wall; height [m]: residual column "
                      "at the back wall (rules in rbcsph.analysis.dam_break)"]

    def sample_extra(self, sim) -> dict:
        from rbcsph.analysis.dam_break import column_height, front_position

        o = self.case.tank.origin
        pos = sim.state.pos
        dx = sim.const.spacing
        return {"front": front_position(pos, dx, floor_z=o[2], wall_x=o[0]),
                "height": column_height(pos, dx, wall_x=o[0], floor_z=o[2])}

    def finish_extra(self, sim, rows, out_dir, figures) -> dict:
        from rbcsph.analysis.dam_break import (compare_with_experiment, make_animation, plot_front_height,
                                               plot_side_views)

        t = np.array([r["t"] for r in rows])
        front = np.array([r["front"] for r in rows])
        height = np.array([r["height"] for r in rows])
        block = self.case.fluid[0]
        a = block.hi[0] - block.lo[0]
        cmp = compare_with_experiment(t, front, height, a=a, tank_length=self.case.tank.size[0])
        if figures:
            plot_front_height([{"label": f"rbcsph, dx = {sim.const.spacing * 1e3:.1f} mm", "t": t,
                                "front": front, "height": height}], out_dir, a=a,
                              H0=block.hi[2] - block.lo[2], tank_length=self.case.tank.size[0])
            if self.case.tank.motion is not None:  # in the tank's frame or the lab's (output.view_frame)
                from rbcsph.analysis.views import draw_case_views

                draw_case_views(self.case, out_dir / "snapshots.h5", out_dir, "dam_break")
                return {"comparison_with_martin_moyce_1952": cmp}
            frames = list(snapshot_frames(out_dir / "snapshots.h5"))
            wanted = [min(frames, key=lambda fr: abs(fr[0] - tw)) for tw in (0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
                      if frames and tw <= frames[-1][0] + 1e-9]
            tank = self.case.tank.size
            if wanted:
                plot_side_views(wanted, out_dir / "side_views.png", tank=tank, spacing=sim.const.spacing)
            if len(frames) > 1:
                make_animation(frames, out_dir / "dam_break.gif", tank=tank, spacing=sim.const.spacing)
        return {"comparison_with_martin_moyce_1952": cmp}


def snapshot_frames(path: Path):
    """(t, pos, speed) of every snapshot in ``snapshots.h5`` (original particle order): the frames of
    :func:`rbcsph.analysis.views.snapshot_frames` with the speed."""
    from rbcsph.analysis.views import snapshot_frames as snapshot_states

    for t, pos, vel in snapshot_states(path):
        yield t, pos, np.sqrt(np.einsum("ij,ij->i", vel, vel))


ANALYSES = {"generic": GenericAnalysis, "hydrostatic": HydrostaticAnalysis, "dam-break": DamBreakAnalysis}


def analysis_for(case: Case) -> GenericAnalysis:
    """The analysis object of a case's kind."""
    return ANALYSES[case.kind](case)
