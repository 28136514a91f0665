"""Recording a force budget during a run: ``budget.csv``, ``selection.csv``, ``budget.png``.

A :class:`BudgetRecorder` is a force observer of the :class:`~rbcsph.solver.simulation.Simulation` (called right
after the momentum rates of a step, with the arrays they used): at every step it evaluates
:func:`rbcsph.diagnostics.budget.force_budget` of its selections with the solver's own acceleration for the kick, so
that the collision column is the drift of that very step (Euler), and it writes the mean over windows of
``every`` seconds. The selections are fixed at t = 0 by particle ids. :func:`record_budget` runs a case
with one and writes (every value a window mean, ``t`` the mean time of the window's positions [s]):

- ``budget.csv``: ``t, selection, term, ax, ay, az``: the mean over the selection of each term
  (:data:`rbcsph.diagnostics.budget.TERMS`), then ``sph_sum`` (the SPH terms), ``solver_acceleration`` (the mean of
  the solver's acceleration, which ``sph_sum`` must equal up to the float32 pair cache) and ``total``
  (SPH terms + collisions: the mean velocity change over the window / its length) [m/s^2];
- ``selection.csv``: ``t, selection, particles, x, y, z, vx, vy, vz, p, rho, colliding``: the mean
  position [m], velocity [m/s], pressure [Pa] and density [kg/m^3] of the selection (those the forces
  used), and how many of its particles a step's drift reflected (per step);
- ``budget.png``: the x and z components of each term against time, one row per selection.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rbcsph.diagnostics.budget import COLLISIONS, N_SPH_TERMS, TERMS, back_wall_layer, box_selection, force_budget
from rbcsph.config.models import Case
from rbcsph.errors import InputError
from rbcsph.solver.simulation import Simulation

#: rows of budget.csv after the terms
SUMMARY_ROWS = ("sph_sum", "solver_acceleration", "total")
ROWS = TERMS + SUMMARY_ROWS
MOTION_COLUMNS = ("particles", "x", "y", "z", "vx", "vy", "vz", "p", "rho", "colliding")
BUDGET_CSV = "budget.csv"
SELECTION_CSV = "selection.csv"
BUDGET_PNG = "budget.png"


@dataclass(frozen=True)
class Box:
    """A selection box [m]: the particles whose centre lies in ``lo <= x < hi`` at t = 0."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]


def resolve_selection(sim: Simulation, spec) -> np.ndarray:
    """Particle ids of a selection spec at the sim's present state: ``"back-wall-layer"`` (the particles
    within one spacing of the wall x = tank origin), ``"back-wall-layer-K"`` (between K - 1 and K
    spacings), ``"all"``, a :class:`Box`, or particle ids / a boolean mask over them."""
    if isinstance(spec, str):
        if spec == "all":
            return np.arange(sim.state.n, dtype=np.int64)
        if spec == "back-wall-layer":
            return back_wall_layer(sim, 1)
        prefix = "back-wall-layer-"
        if spec.startswith(prefix) and spec[len(prefix):].isdigit():
            return back_wall_layer(sim, int(spec[len(prefix):]))
        raise InputError(f"selection {spec!r}: use 'back-wall-layer', 'back-wall-layer-K' (K = 2, 3, ...), "
                         "'all' or a box")
    if isinstance(spec, Box):
        return box_selection(sim, spec.lo, spec.hi)
    arr = np.asarray(spec)
    if arr.dtype == np.bool_:
        return np.flatnonzero(arr)
    return arr.astype(np.int64).reshape(-1)


@dataclass
class BudgetRecorder:
    """Force observer that evaluates the budget of named selections (particle ids) at every step and
    keeps its mean over windows of ``every`` steps.

    Averaging over every step, not sampling one, matters for the collisions: a particle at a wall is
    reflected in one step out of several, so one step's collision term is a spike, while the window mean
    is the momentum the walls took out over the window per unit time. ``times``: the mean time of the
    positions in each window [s]; ``means``: one ``(n_selections, len(ROWS), 3)`` array per window;
    ``motion``: one ``(n_selections, len(MOTION_COLUMNS))`` array per window (window means too).
    """

    selections: dict[str, np.ndarray]
    every: int
    times: list = field(default_factory=list)
    means: list = field(default_factory=list)
    motion: list = field(default_factory=list)
    _last_step: int = -1

    def __post_init__(self):
        if self.every < 1:
            raise InputError(f"budget: average over {self.every} steps: must be >= 1")
        for name, ids in self.selections.items():
            if len(ids) == 0:
                raise InputError(f"budget: selection {name!r} holds no particle")
        self._union = np.unique(np.concatenate([np.asarray(v, dtype=np.int64) for v in self.selections.values()]))
        self._rows = {name: np.searchsorted(self._union, np.asarray(ids, dtype=np.int64))
                      for name, ids in self.selections.items()}
        self._reset()

    def _reset(self) -> None:
        n = len(self.selections)
        self._count = 0
        self._t = 0.0
        self._sum = np.zeros((n, len(ROWS), 3))
        self._motion = np.zeros((n, len(MOTION_COLUMNS)))

    def attach(self, sim: Simulation) -> "BudgetRecorder":
        sim.force_observers.append(self)
        return self

    def __call__(self, sim: Simulation, vel, rho, h) -> None:
        if sim.step_count == self._last_step:  # (the symplectic step's first call, on resume)
            return
        self._last_step = sim.step_count
        st = sim.state
        b = force_budget(sim, self._union, per_particle=True, vel=vel, rho=rho, h=h, acc=st.acc)
        where = np.empty(st.n, dtype=np.int64)
        where[st.ids] = np.arange(st.n)
        idx = where[self._union]
        pos, v, acc = st.pos[idx], vel[idx], st.acc[idx]
        per = b.per_particle
        for s, rows in enumerate(self._rows.values()):
            terms = per[rows].mean(axis=0)
            self._sum[s, :len(TERMS)] += terms
            self._sum[s, len(TERMS)] += terms[:N_SPH_TERMS].sum(axis=0)
            self._sum[s, len(TERMS) + 1] += acc[rows].mean(axis=0)
            self._sum[s, len(TERMS) + 2] += terms.sum(axis=0)
            hit = np.any(per[rows, COLLISIONS] != 0.0, axis=1)
            self._motion[s] += (len(rows), *pos[rows].mean(axis=0), *v[rows].mean(axis=0),
                                b.pressure[rows].mean(), b.density[rows].mean(), hit.sum())
        self._t += sim.time
        self._count += 1
        if (sim.step_count + 1) % self.every == 0:
            self._flush()

    def _flush(self) -> None:
        if self._count:
            self.times.append(self._t / self._count)
            self.means.append(self._sum / self._count)
            self.motion.append(self._motion / self._count)
        self._reset()

    # ----------------------------------------------------------------------------------------------
    def record(self) -> "BudgetRecord":
        """The windows so far (a last, partial window included)."""
        self._flush()
        n = len(self.selections)
        return BudgetRecord(
            selections=tuple(self.selections), rows=ROWS, t=np.array(self.times),
            mean=np.array(self.means).reshape(-1, n, len(ROWS), 3),
            motion=np.array(self.motion).reshape(-1, n, len(MOTION_COLUMNS)))


@dataclass(frozen=True)
class BudgetRecord:
    """A recorded budget: ``t`` ``(T,)`` [s]; ``mean`` ``(T, n_selections, len(rows), 3)`` [m/s^2];
    ``motion`` ``(T, n_selections, len(MOTION_COLUMNS))`` (count, mean x, y, z [m], vx, vy, vz [m/s],
    p [Pa], rho [kg/m^3], particles reflected in the step)."""

    selections: tuple[str, ...]
    rows: tuple[str, ...]
    t: np.ndarray
    mean: np.ndarray
    motion: np.ndarray

    def term(self, selection: str, row: str) -> np.ndarray:
        """``(T, 3)`` series of one row of one selection."""
        return self.mean[:, self.selections.index(selection), self.rows.index(row)]

    def position(self, selection: str) -> np.ndarray:
        """``(T, 3)`` mean position of one selection [m]."""
        return self.motion[:, self.selections.index(selection), 1:4]

    @classmethod
    def read(cls, out_dir: str | os.PathLike) -> "BudgetRecord":
        """The record written by :meth:`write` into ``out_dir`` (budget.csv and selection.csv)."""
        out = Path(out_dir)
        for name in (BUDGET_CSV, SELECTION_CSV):
            if not (out / name).exists():
                raise InputError(f"budget: no {name} in {out}")
        budget = _read_csv(out / BUDGET_CSV)
        motion = _read_csv(out / SELECTION_CSV)
        times = sorted({float(r["t"]) for r in budget}, key=float)
        selections = tuple(dict.fromkeys(r["selection"] for r in budget))
        rows = tuple(dict.fromkeys(r["term"] for r in budget))
        ti = {t: i for i, t in enumerate(times)}
        mean = np.full((len(times), len(selections), len(rows), 3), np.nan)
        for r in budget:
            mean[ti[float(r["t"])], selections.index(r["selection"]), rows.index(r["term"])] = (
                float(r["ax"]), float(r["ay"]), float(r["az"]))
        mot = np.full((len(times), len(selections), len(MOTION_COLUMNS)), np.nan)
        for r in motion:
            mot[ti[float(r["t"])], selections.index(r["selection"])] = [float(r[c]) for c in MOTION_COLUMNS]
        return cls(selections=selections, rows=rows, t=np.array(times), mean=mean, motion=mot)

    def write(self, out_dir: str | os.PathLike) -> tuple[Path, Path]:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        with open(out / BUDGET_CSV, "w", newline="") as f:
            f.write("# force budget: mean acceleration of the selected particles by term [m/s^2] "
                    "(rbcsph.diagnostics.budget), averaged over the steps of a window; t [s]: mean time of the window\n")
            w = csv.writer(f, lineterminator="\n")
            w.writerow(("t", "selection", "term", "ax", "ay", "az"))
            for i, t in enumerate(self.t):
                for s, name in enumerate(self.selections):
                    for r, row in enumerate(self.rows):
                        w.writerow((repr(float(t)), name, row, *(repr(float(v)) for v in self.mean[i, s, r])))
        with open(out / SELECTION_CSV, "w", newline="") as f:
            f.write("# mean position [m], velocity [m/s], pressure [Pa], density [kg/m^3] of each selection; "
                    "colliding: particles reflected by a step's drift; means over the window\n")
            w = csv.writer(f, lineterminator="\n")
            w.writerow(("t", "selection", *MOTION_COLUMNS))
            for i, t in enumerate(self.t):
                for s, name in enumerate(self.selections):
                    m = self.motion[i, s]
                    w.writerow((repr(float(t)), name, int(round(m[0])), *(repr(float(v)) for v in m[1:])))
        return out / BUDGET_CSV, out / SELECTION_CSV


def record_budget(case: Case, out_dir: str | os.PathLike, selections=None, *, every: float = 0.005,
                  t_end: float | None = None, threads: int | None = None, progress: bool = False,
                  figure: bool = True, callbacks=()) -> BudgetRecord:
    """Run ``case`` to ``t_end`` (default ``solver.t_end``) recording the force budget of ``selections``
    at every step, averaged over windows of ``every`` seconds, and write ``budget.csv``, ``selection.csv`` and (``figure``) ``budget.png``
    into ``out_dir``.

    ``selections``: a dict ``name -> spec`` or a list of specs (named by themselves; see
    :func:`resolve_selection`), fixed at t = 0; default ``["back-wall-layer"]``. Only the budget is
    written (no snapshots); ``callbacks`` are called as ``callback(sim)`` after every step (e.g. to keep
    positions for a side view). Returns the :class:`BudgetRecord`.
    """
    from rbcsph.jit import set_threads
    from rbcsph.solver.runner import _progress_bar

    set_threads(threads)
    sim = Simulation.from_case(case)
    if selections is None:
        selections = ["back-wall-layer"]
    if not isinstance(selections, dict):
        selections = {_spec_name(spec, k): spec for k, spec in enumerate(selections)}
    ids = {name: resolve_selection(sim, spec) for name, spec in selections.items()}
    if not (math.isfinite(every) and every > 0):
        raise InputError(f"budget: --every = {every}: must be > 0")
    recorder = BudgetRecorder(ids, every=max(1, int(round(every / sim.dt)))).attach(sim)
    t_end = case.solver.t_end if t_end is None else t_end
    update, bar = _progress_bar(sim, int(round(t_end / sim.dt)), progress)
    with bar:
        sim.run(t_end=t_end, callbacks=[*callbacks, *([update] if update else [])])
    record = recorder.record()
    record.write(out_dir)
    if figure:
        from rbcsph.analysis.budget import budget_figure
        budget_figure(record, Path(out_dir) / BUDGET_PNG, title=f"{case.name}, spacing {sim.const.spacing * 1e3:g} mm")
    return record


def _read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def _spec_name(spec, k: int) -> str:
    if isinstance(spec, str):
        return spec
    if isinstance(spec, Box):
        return "box"
    return f"selection-{k + 1}"
