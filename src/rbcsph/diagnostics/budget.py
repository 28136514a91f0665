r"""Force budget: the acceleration of a set of particles split into the terms of the momentum equation.

For each selected particle *a* the acceleration of :mod:`rbcsph.physics.rates` is split, pair by pair, into
named columns of an ``(N_SPH_TERMS, 3)`` array (``TERMS`` gives the names, in order), plus the collisions:

- ``pressure_own``: the part of the pressure term that carries the particle's own pressure,
  :math:`-\sum_b m_b \frac{P_a}{\rho_a^2}\nabla W_{ab} = -\frac{P_a}{\rho_a^2}\sum_b m_b\nabla W_{ab}`
  (symmetric forms). It vanishes for a full, uniform support and does not where the support is cut by a
  wall: there :math:`\sum_b m_b\nabla W_{ab}` points away from the wall, so for :math:`P_a > 0` this term
  pushes the particle *into* the wall.
- ``pressure_neighbours``: :math:`-\sum_b m_b \frac{P_b}{\rho_b^2}\nabla W_{ab}`.

  In the difference forms (``pressure_gradient = "difference"``, for the particles it applies to), the term
  :math:`-\frac{1}{\rho_a}\sum_b\frac{m_b}{\rho_b}(P_b - P_a)\nabla W_{ab}` is split in the same way, by
  whose pressure each part carries: own :math:`+\frac{P_a}{\rho_a}\sum_b\frac{m_b}{\rho_b}\nabla W_{ab}`,
  neighbours :math:`-\frac{1}{\rho_a}\sum_b\frac{m_b}{\rho_b}P_b\nabla W_{ab}`. In the modified form
  (eq. 3) both columns are those of :math:`P_{mod}` and ``gravity`` is zero (it is inside
  :math:`P_{mod}`).
- ``artificial_pressure``: :math:`-\sum_b m_b R_{ab} f_{ab}^n \nabla W_{ab}` (Monaghan 2000; standard
  form only, as in the rate loop).
- ``artificial_viscosity``: :math:`-\sum_b m_b \Pi_{ab}\nabla W_{ab}`.
- ``laminar_viscosity``: :math:`\sum_b m_b \frac{2\nu\,\mathbf{x}_{ab}\cdot\nabla W_{ab}}
  {\rho_b(|\mathbf{x}_{ab}|^2 + 0.01h_{ab}^2)}\mathbf{v}_{ab}`.
- ``gravity``: :math:`\mathbf{g}` (standard form).
- ``wall_pressure`` (``solver.wall_model = "boundary-integral"`` only, else 0): the wall pressure term
  :math:`\sum_w (P_a \pm P_w)/\rho_a\,\nabla\gamma_{a,w}/\gamma_a` of :mod:`rbcsph.physics.rates`; with that
  model the columns before ``gravity`` are the pair sums divided by :math:`\gamma_a`, as in the rate loop.
- ``collisions`` (column ``N_SPH_TERMS``, added by :func:`force_budget`): the velocity change the
  collision engine (:func:`rbcsph.walls.collisions.collide_particles`) makes in a drift of ``dt`` with the kicked
  velocity :math:`\mathbf{v} + \Delta t\,\mathbf{a}`, divided by ``dt``: the momentum per unit mass and
  time the walls take out (or put in). The engine acts on each particle alone, so running it on the
  selected particles gives exactly what it does to them in the full drift.

The columns are not re-derived here: column k is the rate loop of :mod:`rbcsph.physics.rates` itself, run
over the selected particles with only the term of bit k switched on (``RateParams.enabled``; the names
are :data:`rbcsph.physics.rates.TERM_NAMES`), so the SPH columns sum to the acceleration of a step's rate loop
to round-off (tested) and a new term of the momentum equation is a new column by itself (one more name in
``TERM_NAMES``, see :mod:`rbcsph.physics.terms`). The solver's float32 pair cache differs from this by about 1e-7
relative.

Code layout: the orchestration for a :class:`~rbcsph.solver.simulation.Simulation` (:func:`force_budget`,
:func:`budget_columns`), the collision column (:func:`collision_acceleration`), the selections
(:func:`back_wall_layer`, :func:`box_selection`). Recording a budget during a run is
:mod:`rbcsph.budget_record`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rbcsph.walls import collisions as walls
from rbcsph.physics.rates import MOMENTUM, N_TERMS, TERM_NAMES, RateArrays, compute_rates
from rbcsph.errors import CollisionError, InputError

# columns of the SPH terms (the rate loop's, bit k = column k); the collisions follow as column N_SPH_TERMS
PRESSURE_OWN = TERM_NAMES.index("pressure_own")
PRESSURE_NEIGHBOURS = TERM_NAMES.index("pressure_neighbours")
ARTIFICIAL_PRESSURE = TERM_NAMES.index("artificial_pressure")
ARTIFICIAL_VISCOSITY = TERM_NAMES.index("artificial_viscosity")
LAMINAR_VISCOSITY = TERM_NAMES.index("laminar_viscosity")
GRAVITY = TERM_NAMES.index("gravity")
WALL_PRESSURE = TERM_NAMES.index("wall_pressure")
N_SPH_TERMS = len(TERM_NAMES)
COLLISIONS = N_SPH_TERMS

SPH_TERMS = TERM_NAMES
TERMS = SPH_TERMS + ("collisions",)


def budget_columns(sim, sel, vel, rho, h) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(columns, pressure, corrected)``: the SPH columns ``(len(sel), N_SPH_TERMS, 3)`` of the particles
    ``sel`` (internal indices) of ``sim`` with velocities, densities and smoothing lengths ``vel``,
    ``rho``, ``h`` (internal order): the rate loop once per term, that term alone switched on; the pressure
    (N,) the forces used and the flags (N,) of a corrected kernel gradient. The pressure and correction
    flags are computed from these arrays as the step does; nothing of the run is touched."""
    n = sim.state.n
    part, nbr, walls_now = sim.rate_inputs(vel, rho, h)
    terms = np.empty((n, N_TERMS))
    out = RateArrays(np.zeros(n), np.zeros((n, 3)), np.zeros(n), np.zeros(n, dtype=np.uint8))
    columns = np.empty((len(sel), N_SPH_TERMS, 3))
    for k in range(N_SPH_TERMS):
        compute_rates(part, nbr, sim.params._replace(enabled=1 << k), out, MOMENTUM, terms=terms, walls=walls_now,
                      rows=sel)
        columns[:, k] = out.acc[sel]
    return columns, part.p, out.corrected


@dataclass(frozen=True)
class ForceBudget:
    """The budget of a selection at one instant (SI units, accelerations in m/s^2).

    ``names``: the column names (``TERMS``); ``mean``: ``(n_terms, 3)``, the mean over the selected
    particles of each term; ``per_particle``: ``(n_selected, n_terms, 3)`` or None; ``ids``: the selected
    particles (numbering of t = 0); ``acceleration``: ``(3,)``, the mean acceleration of the kick the
    collision column assumed (the sum of the SPH columns unless given); ``pressure`` [Pa] and ``density``
    [kg/m^3]: ``(n_selected,)``, those the forces used (P_mod in the modified form); ``time`` [s].
    """

    names: tuple[str, ...]
    mean: np.ndarray
    per_particle: np.ndarray | None
    ids: np.ndarray
    acceleration: np.ndarray
    pressure: np.ndarray
    density: np.ndarray
    time: float

    def term(self, name: str) -> np.ndarray:
        """The mean of one term, ``(3,)``."""
        return self.mean[self.names.index(name)]

    @property
    def sph_sum(self) -> np.ndarray:
        """Mean of the SPH columns (all but the collisions): the rate loop's acceleration, ``(3,)``."""
        return self.mean[:N_SPH_TERMS].sum(axis=0)

    @property
    def total(self) -> np.ndarray:
        """Mean of all columns: the selection's mean velocity change over the step / dt, ``(3,)``."""
        return self.mean.sum(axis=0)


def selected_indices(sim, select) -> np.ndarray:
    """Internal indices (the solver's current order) of a selection given as particle ids (numbering of
    t = 0, as in :meth:`Simulation.fields`) or as a boolean mask over the ids; None: every particle."""
    st = sim.state
    n = st.n
    if select is None:
        ids = np.arange(n, dtype=np.int64)
    else:
        arr = np.asarray(select)
        if arr.dtype == np.bool_:
            if arr.shape != (n,):
                raise InputError(f"a boolean selection needs one entry per particle ({n}), got shape {arr.shape}")
            ids = np.flatnonzero(arr)
        else:
            ids = arr.astype(np.int64).reshape(-1)
            if ids.size and (ids.min() < 0 or ids.max() >= n):
                raise InputError(f"particle ids must be in [0, {n}), got {ids.min()} .. {ids.max()}")
    if ids.size == 0:
        raise InputError("the selection holds no particle")
    where = np.empty(n, dtype=np.int64)
    where[st.ids] = np.arange(n, dtype=np.int64)
    return np.ascontiguousarray(where[ids])


def force_budget(sim, select=None, *, per_particle: bool = False, vel=None, rho=None, h=None,
                 acc=None) -> ForceBudget:
    """The force budget of the selected particles of ``sim`` at its present state.

    ``select``: particle ids (numbering of t = 0) or a boolean mask over them; None: all particles.
    ``vel``, ``rho``, ``h`` (internal order, default the state's) are the arrays the forces are evaluated
    with, as the step passes them to its rate loop (the symplectic step's predicted values); the pressure
    and the kernel-correction flags are computed from them as the step does. The collision column runs the
    collision engine on the selected particles from their positions with the velocity
    ``state.vel + dt * acc`` (``acc``: default the sum of the SPH columns; a recorder passes the
    solver's own): for the Euler step, inside the step, that is the drift of the step bit for bit (tested);
    for the symplectic one, the next step's drift up to the round-off of its two half kicks.
    """
    st = sim.state
    vel = st.vel if vel is None else vel
    rho = st.rho if rho is None else rho
    h = st.h if h is None else h
    sel = selected_indices(sim, select)
    sph, p, _ = budget_columns(sim, sel, vel, rho, h)
    out = np.zeros((len(sel), len(TERMS), 3))
    out[:, :N_SPH_TERMS] = sph
    kick = sph.sum(axis=1) if acc is None else np.asarray(acc)[sel]
    out[:, COLLISIONS] = collision_acceleration(sim, sel, st.vel[sel] + sim.dt * kick)
    return ForceBudget(names=TERMS, mean=out.mean(axis=0), per_particle=out if per_particle else None,
                       ids=st.ids[sel].copy(), acceleration=kick.mean(axis=0), pressure=p[sel],
                       density=rho[sel].copy(), time=sim.time)


def collision_acceleration(sim, sel, v_drift) -> np.ndarray:
    """(v after - v before) / dt of the collision engine's drift of the particles ``sel`` (internal
    indices) from their positions with the velocities ``v_drift`` ``(len(sel), 3)``."""
    s = sim.case.solver
    pos = np.ascontiguousarray(sim.state.pos[sel])
    before = np.ascontiguousarray(v_drift, dtype=np.float64)
    after = before.copy()
    ncoll = np.zeros(len(sel), dtype=np.int32)
    bad = walls.collide_particles(pos, after, sim.dt, sim.const.radius, sim.planes, sim.boxes, s.cr, s.cf,
                                  s.max_collision_passes, ncoll)
    if bad >= 0:
        raise CollisionError(f"force budget: particle {sim.state.ids[sel[bad]]} needed more than "
                             f"{s.max_collision_passes} collision passes")
    return (after - before) / sim.dt


# --------------------------------------------------------------------------------------------------
# Selections (particle ids, numbering of t = 0)
# --------------------------------------------------------------------------------------------------
def box_selection(sim, lo, hi) -> np.ndarray:
    """Ids of the particles whose centre lies now in the box ``lo <= x < hi`` [m]."""
    lo = np.asarray(lo, dtype=float).reshape(3)
    hi = np.asarray(hi, dtype=float).reshape(3)
    if not np.all(lo < hi):
        raise InputError(f"selection box: need min < max on every axis, got {lo.tolist()} .. {hi.tolist()}")
    pos = sim.state.pos
    inside = np.all((pos >= lo) & (pos < hi), axis=1)
    return np.sort(sim.state.ids[inside])


def back_wall_layer(sim, layer: int = 1) -> np.ndarray:
    """Ids of the particles whose centre lies now between ``layer - 1`` and ``layer`` initial spacings
    from the back wall x = tank origin (at t = 0, ``layer = 1`` is the layer touching that wall)."""
    if layer < 1:
        raise InputError(f"back-wall layer {layer}: layers are numbered from 1")
    x = sim.state.pos[:, 0] - sim.case.tank.origin[0]
    ds = sim.const.spacing
    inside = (x >= (layer - 1) * ds) & (x < layer * ds)
    return np.sort(sim.state.ids[inside])
