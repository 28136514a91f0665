"""The Python interface: load or build a case, run it, read the results back as NumPy arrays.

Everything here is also importable from ``rbcsph`` itself::

    import rbcsph

    case = rbcsph.load_case("dam-break", ["solver.t_end=0.2"], spacing=0.0114)
    results = rbcsph.run(case, "runs/quick", callbacks=[lambda sim: None])
    t = results.timeseries()["t"]
    last = results.snapshot(-1)            # dict of arrays, in the particle order of t = 0
    print(last["position"].shape, last["pressure"].max())

Force budget of a set of particles (which term of the momentum equation moves them, and what the
collisions take out): ``rbcsph.force_budget(sim, ids)`` at one instant, or
``rbcsph.record_budget(case, out_dir, {"wall": "back-wall-layer"}, t_end=0.25)`` over a run
(``rbcsph budget`` on the command line; :mod:`rbcsph.diagnostics.budget`).

A case can also be built in Python from the configuration classes (:class:`Case`, :class:`Tank`,
:class:`FluidBlock`, :class:`BoxObstacle`, :class:`Plane`, :class:`Solver`, ...; the keys are those of a
case file, see ``docs/case-files.md``); the objects are frozen: change one with
``case.model_copy(update=...)`` or build it again. :func:`run` refuses an invalid case with
:class:`InputError`, as the command line does.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np

from rbcsph.config.case_files import builtin_cases, case_to_toml, respace, validate_case
from rbcsph.config.case_files import load_case as _load_case
from rbcsph.config.models import (ArtificialPressure, ArtificialViscosity, BoxObstacle, Case, DeltaSPH, FluidBlock,
                           GaugeProbe, Output, Physics, Plane, PressureProbe, Probes, Solver, Tank, with_spacing)
from rbcsph.diagnostics.budget import TERMS as BUDGET_TERMS
from rbcsph.diagnostics.budget import ForceBudget, force_budget
from rbcsph.diagnostics.budget_recorder import BudgetRecord, record_budget
from rbcsph.diagnostics.budget_recorder import Box as BudgetBox
from rbcsph.errors import CollisionError, InputError, RbcsphError, SimulationError
from rbcsph.diagnostics.probes import ProbeSampler
from rbcsph.solver.simulation import Simulation

__all__ = [
    "load_case", "run", "Results", "Simulation", "ProbeSampler",
    "force_budget", "ForceBudget", "record_budget", "BudgetRecord", "BudgetBox", "BUDGET_TERMS",
    "Case", "Tank", "FluidBlock", "BoxObstacle", "Plane", "Physics", "Solver", "ArtificialViscosity",
    "ArtificialPressure", "DeltaSPH", "Output", "Probes", "GaugeProbe", "PressureProbe",
    "with_spacing", "builtin_cases", "case_to_toml", "validate_case",
    "RbcsphError", "InputError", "SimulationError", "CollisionError",
]

#: The particle fields :meth:`Results.snapshot` returns (SI units; see :meth:`Simulation.fields`).
SNAPSHOT_FIELDS = ("position", "velocity", "speed", "density", "pressure", "modified_pressure",
                   "smoothing_length", "free_surface")


def load_case(name_or_path: str | os.PathLike, overrides: Sequence[str] = (), *,
              spacing: float | None = None) -> Case:
    """A built-in case by name (``"dam-break"``) or a TOML case file by path, with ``--set``-style overrides.

    ``overrides`` are ``"KEY=VALUE"`` strings (``"solver.t_end=0.2"``, ``"fluid[0].spacing=0.01"``);
    ``spacing`` sets the particle spacing of every fluid block [m], as ``rbcsph run --spacing``.
    """
    case = _load_case(name_or_path, list(overrides))
    if spacing is not None:
        case = respace(case, spacing, option="spacing")
    return case


def run(case: Case | str | os.PathLike, out_dir: str | os.PathLike,
        callbacks: Iterable[Callable[[Simulation], None]] = (), progress: bool = False,
        t_end: float | None = None, *, resume: bool = False, threads: int | None = None,
        figures: bool | None = None) -> "Results":
    """Run ``case`` (a :class:`Case`, or a built-in name or file for :func:`load_case`) into ``out_dir``.

    Writes what ``rbcsph run`` writes (ParaView series, ``snapshots.h5``, ``timeseries.csv``,
    ``probes.csv`` when the case has probes, ``summary.json``, figures) and returns the
    :class:`Results` of ``out_dir``. Each callback is called as ``callback(sim)`` after every time step
    (``sim.time``, ``sim.step_count``, ``sim.fields()``...). ``t_end`` [s] overrides ``solver.t_end``;
    ``resume=True`` continues the run stored in ``out_dir``; ``threads`` sets the Numba threads;
    ``figures`` overrides ``output.figures``. A run that fails (NaN, blow-up) raises
    :class:`SimulationError` after writing ``summary.json`` and keeping its last good snapshot.
    """
    from rbcsph.solver.runner import run_case  # the runner pulls in the figures' modules: only when running

    if not isinstance(case, Case):
        case = load_case(case)
    else:  # built in Python: the checks a case file gets when it is loaded
        validate_case(case)
    run_case(case, out_dir, t_end=t_end, resume=resume, progress=progress, threads=threads,
             callbacks=tuple(callbacks), figures=figures)
    return Results(out_dir)


class Results:
    """The output folder of a run, read back as Python objects and NumPy arrays.

    >>> r = Results("runs/dam-break")                      # doctest: +SKIP
    >>> r.summary["run"]["steps"], r.case.name             # doctest: +SKIP
    >>> r.timeseries()["front"]                            # doctest: +SKIP
    >>> r.snapshot(time=0.1)["pressure"]                   # doctest: +SKIP
    """

    def __init__(self, out_dir: str | os.PathLike):
        self.out_dir = Path(out_dir)
        if not self.out_dir.is_dir():
            raise InputError(f"results: {self.out_dir} is not a directory")
        self._summary: dict | None = None
        self._case: Case | None = None
        self._sim: Simulation | None = None  # set up once, to turn stored arrays into output fields

    def __repr__(self) -> str:
        return f"Results({str(self.out_dir)!r})"

    # ----------------------------------------------------------------------------------------------
    @property
    def summary(self) -> dict:
        """``summary.json`` as a dict (inputs, derived constants, run statistics, checks, error)."""
        if self._summary is None:
            path = self.out_dir / "summary.json"
            if not path.exists():
                raise InputError(f"results: no summary.json in {self.out_dir} (the run has not finished)")
            self._summary = json.loads(path.read_text())
        return self._summary

    @property
    def case(self) -> Case:
        """The case the run was made with (from ``summary.json``, else from ``snapshots.h5``)."""
        if self._case is None:
            if (self.out_dir / "summary.json").exists():
                self._case = Case.model_validate(self.summary["inputs"])
            else:
                from rbcsph.solver.runner import stored_case
                self._case = stored_case(self.out_dir)
        return self._case

    def timeseries(self) -> dict[str, np.ndarray]:
        """``timeseries.csv``: one array per column (``t``, ``kinetic_energy``, ... see its comments)."""
        return self._csv("timeseries.csv")

    def probes(self) -> dict[str, np.ndarray]:
        """``probes.csv``: ``t`` and one array per probe (heights in m, pressures in Pa, NaN where dry)."""
        return self._csv("probes.csv", "the case has no probes ([probes] in the case file)")

    def _csv(self, name: str, why: str = "") -> dict[str, np.ndarray]:
        from rbcsph.io import read_timeseries

        path = self.out_dir / name
        if not path.exists():
            raise InputError(f"results: no {name} in {self.out_dir}" + (f" ({why})" if why else ""))
        return read_timeseries(path)

    # ----------------------------------------------------------------------------------------------
    def _snapshots(self):
        from rbcsph.io import SnapshotFile

        path = self.out_dir / "snapshots.h5"
        if not path.exists():
            raise InputError(f"results: no snapshots.h5 in {self.out_dir} (output.hdf5 = false?)")
        return SnapshotFile(path, mode="r")

    def snapshot_times(self) -> np.ndarray:
        """The times of the stored snapshots [s], increasing."""
        with self._snapshots() as f:
            return np.array(f.times(), dtype=float)

    def snapshot(self, index: int | None = None, *, time: float | None = None) -> dict[str, np.ndarray]:
        """The particles of one snapshot: by ``index`` into :meth:`snapshot_times` (negative from the end;
        default the last), or the one nearest to ``time`` [s].

        Returns a dict of arrays in the particle order of t = 0 (row i is particle i in every snapshot):
        ``position`` (N, 3) [m], ``velocity`` (N, 3) [m/s], ``speed`` [m/s], ``density`` [kg/m^3],
        ``pressure`` (gauge pressure) and ``modified_pressure`` [Pa], ``smoothing_length`` [m],
        ``free_surface`` (1: marked at t = 0, pressure kept 0); and ``t`` [s] and ``step`` as 0-d arrays.
        """
        if index is not None and time is not None:
            raise InputError("results.snapshot: give an index or a time, not both")
        with self._snapshots() as f:
            steps = f.steps()
            if not steps:
                raise InputError(f"results: {f.path} holds no snapshot")
            if time is not None:
                times = np.array(f.times())
                step = steps[int(np.argmin(np.abs(times - float(time))))]
            else:
                i = -1 if index is None else int(index)
                if not -len(steps) <= i < len(steps):
                    raise InputError(f"results.snapshot({i}): there are {len(steps)} snapshots")
                step = steps[i]
            step, t, arrays = f.read_snapshot(step)
        sim = self._simulation()
        from rbcsph.solver.state import ParticleState
        sim.state = ParticleState.from_arrays(arrays)   # as Simulation.from_snapshot, without a new set-up
        sim.step_count = step
        fields = sim.fields()
        out = {name: fields[name] for name in SNAPSHOT_FIELDS}
        out["t"] = np.array(t)
        out["step"] = np.array(step)
        return out

    def _simulation(self) -> Simulation:
        if self._sim is None:
            self._sim = Simulation.from_case(self.case)
        return self._sim
