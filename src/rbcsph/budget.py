r"""Force budget: the acceleration of a set of particles split into the terms of the momentum equation.

For each selected particle *a* the acceleration of :mod:`rbcsph.equations` is split, pair by pair, into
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
  :math:`\sum_w (P_a \pm P_w)/\rho_a\,\nabla\gamma_{a,w}/\gamma_a` of :mod:`rbcsph.equations`; with that
  model the columns before ``gravity`` are the pair sums divided by :math:`\gamma_a`, as in the rate loop.
- ``collisions`` (column ``N_SPH_TERMS``, added by :func:`force_budget`): the velocity change the
  collision engine (:func:`rbcsph.walls.collide_particles`) makes in a drift of ``dt`` with the kicked
  velocity :math:`\mathbf{v} + \Delta t\,\mathbf{a}`, divided by ``dt``: the momentum per unit mass and
  time the walls take out (or put in). The engine acts on each particle alone, so running it on the
  selected particles gives exactly what it does to them in the full drift.

The pair terms are those of :func:`rbcsph.equations.rate_sums`, evaluated with the same inline helpers
(:func:`~rbcsph.equations.pair_kernel_values`, :func:`~rbcsph.equations.correction_matrix`,
:func:`~rbcsph.corrections.monaghan_viscosity`, :func:`~rbcsph.equations.particle_terms`), so the SPH
columns sum to the acceleration of :func:`~rbcsph.equations.compute_rates` to round-off (tested; the
solver's float32 pair cache differs from it by about 1e-7 relative).

Adding a term (e.g. a wall boundary-integral pressure): one more column constant before ``N_SPH_TERMS``,
its name in ``TERMS``, and its pair (or per-particle) sum in :func:`budget_sums`.

Code layout: the Numba gather loop over the selected particles (:func:`budget_sums`), the orchestration
for a :class:`~rbcsph.simulation.Simulation` (:func:`force_budget`), the selections
(:func:`back_wall_layer`, :func:`box_selection`). Recording a budget during a run is
:mod:`rbcsph.budget_record`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rbcsph import walls
from rbcsph.corrections import monaghan_viscosity
from rbcsph.equations import (INV_RHO, MODIFIED, MODIFIED_SYMMETRIC, N_TERMS, P_OVER_RHO2, SOUND,
                              STANDARD_DIFFERENCE, STANDARD_SYMMETRIC, AP_COEF, correction_matrix,
                              pair_kernel_values, particle_terms)
from rbcsph.errors import CollisionError, InputError
from rbcsph.jit import pnjit, prange
from rbcsph.neighbours import VerletList
from rbcsph.state import CORRECTION_MODE, correction_flags, update_pressure

# columns of the SPH terms (the rate loop's); the collisions follow as column N_SPH_TERMS
PRESSURE_OWN = 0
PRESSURE_NEIGHBOURS = 1
ARTIFICIAL_PRESSURE = 2
ARTIFICIAL_VISCOSITY = 3
LAMINAR_VISCOSITY = 4
GRAVITY = 5
WALL_PRESSURE = 6
N_SPH_TERMS = 7
COLLISIONS = N_SPH_TERMS

SPH_TERMS = ("pressure_own", "pressure_neighbours", "artificial_pressure", "artificial_viscosity",
             "laminar_viscosity", "gravity", "wall_pressure")
TERMS = SPH_TERMS + ("collisions",)


@pnjit
def budget_sums(sel, pos, vel, rho, mass, h, p, terms, correct, offsets, indices, prm, out, corrected):
    """``out[i, k, :]``: term ``k`` (column constants above) of the acceleration of particle ``sel[i]``;
    ``corrected[i]`` = 1 where its kernel gradient was corrected (asked, and L not singular).

    The pair terms of :func:`rbcsph.equations.rate_sums` (``terms`` filled by
    :func:`~rbcsph.equations.particle_terms`), each summed into its own column. Gather loop over the
    selection; no allocation."""
    kid = prm.kid
    support = prm.support
    symmetric_all = prm.form == STANDARD_SYMMETRIC or prm.form == MODIFIED_SYMMETRIC
    viscous_av = prm.alpha + prm.beta > 0.0
    ap_on = prm.form < MODIFIED and prm.ap_epsilon > 0.0
    for i in prange(sel.shape[0]):
        a = sel[i]
        for k in range(N_SPH_TERMS):
            out[i, k, 0] = 0.0
            out[i, k, 1] = 0.0
            out[i, k, 2] = 0.0
        xa = pos[a, 0]
        ya = pos[a, 1]
        za = pos[a, 2]
        ha = h[a]
        rhoa = rho[a]
        m00, m01, m02, m10, m11, m12, m20, m21, m22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
        flag = 0.0
        if correct[a]:
            m00, m01, m02, m10, m11, m12, m20, m21, m22, flag = correction_matrix(
                a, pos, rho, mass, h, offsets, indices, kid, support)
        corrected[i] = 1 if flag > 0.0 else 0
        symmetric = symmetric_all or (prm.form == STANDARD_DIFFERENCE and flag == 0.0)
        pa = p[a]
        pa_rho2 = terms[a, P_OVER_RHO2]
        ca = terms[a, SOUND]
        ra = terms[a, AP_COEF]
        inv_rhoa = terms[a, INV_RHO]
        for k in range(offsets[a], offsets[a + 1]):
            b = indices[k]
            dx = xa - pos[b, 0]
            dy = ya - pos[b, 1]
            dz = za - pos[b, 2]
            r2 = dx * dx + dy * dy + dz * dz
            hab = 0.5 * (ha + h[b])
            if r2 >= (support * hab) ** 2 or r2 == 0.0:
                continue
            f, fn = pair_kernel_values(kid, r2, hab, ap_on, prm.ap_dp, prm.ap_n)
            gx0 = f * dx
            gy0 = f * dy
            gz0 = f * dz
            if flag > 0.0:
                gx = m00 * gx0 + m01 * gy0 + m02 * gz0
                gy = m10 * gx0 + m11 * gy0 + m12 * gz0
                gz = m20 * gx0 + m21 * gy0 + m22 * gz0
            else:
                gx = gx0
                gy = gy0
                gz = gz0
            mb = mass[b]
            vbx = vel[a, 0] - vel[b, 0]
            vby = vel[a, 1] - vel[b, 1]
            vbz = vel[a, 2] - vel[b, 2]
            inv_rhob = terms[b, INV_RHO]
            inv_den = 1.0 / (r2 + 0.01 * hab * hab)
            # pressure, split by whose pressure the part carries
            if symmetric:
                own = -mb * pa_rho2
                other = -mb * terms[b, P_OVER_RHO2]
            else:  # -(m_b / rho_b)(P_b - P_a) / rho_a
                own = mb * inv_rhob * pa * inv_rhoa
                other = -mb * inv_rhob * p[b] * inv_rhoa
            out[i, PRESSURE_OWN, 0] += own * gx
            out[i, PRESSURE_OWN, 1] += own * gy
            out[i, PRESSURE_OWN, 2] += own * gz
            out[i, PRESSURE_NEIGHBOURS, 0] += other * gx
            out[i, PRESSURE_NEIGHBOURS, 1] += other * gy
            out[i, PRESSURE_NEIGHBOURS, 2] += other * gz
            if viscous_av:
                mu = hab * min(vbx * dx + vby * dy + vbz * dz, 0.0) * inv_den
                cbar = 0.5 * (ca + terms[b, SOUND])
                av = -mb * monaghan_viscosity(mu, cbar, 0.5 * (rhoa + rho[b]), prm.alpha, prm.beta)
                out[i, ARTIFICIAL_VISCOSITY, 0] += av * gx
                out[i, ARTIFICIAL_VISCOSITY, 1] += av * gy
                out[i, ARTIFICIAL_VISCOSITY, 2] += av * gz
            if ap_on:
                ap = -mb * (ra + terms[b, AP_COEF]) * fn
                out[i, ARTIFICIAL_PRESSURE, 0] += ap * gx
                out[i, ARTIFICIAL_PRESSURE, 1] += ap * gy
                out[i, ARTIFICIAL_PRESSURE, 2] += ap * gz
            visc = 2.0 * prm.nu * mb * (dx * gx + dy * gy + dz * gz) * inv_rhob * inv_den
            out[i, LAMINAR_VISCOSITY, 0] += visc * vbx
            out[i, LAMINAR_VISCOSITY, 1] += visc * vby
            out[i, LAMINAR_VISCOSITY, 2] += visc * vbz
        if prm.form < MODIFIED:
            out[i, GRAVITY, 0] = prm.gx
            out[i, GRAVITY, 1] = prm.gy
            out[i, GRAVITY, 2] = prm.gz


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


def _neighbours(sim, pos, h):
    """The run's neighbour list if it covers the support of ``h`` at ``pos`` (it does inside a step),
    else a fresh one (the run's list is not touched: a run with a budget stays bit-identical)."""
    reach = 0.5 * sim.const.support * h
    if not sim.neighbours.needs_rebuild(pos, reach=reach):
        return sim.neighbours.offsets, sim.neighbours.indices
    own = VerletList(skin=0.0)
    own.update(pos, reach=reach)
    return own.offsets, own.indices


def force_budget(sim, select=None, *, per_particle: bool = False, vel=None, rho=None, h=None,
                 acc=None) -> ForceBudget:
    """The force budget of the selected particles of ``sim`` at its present state.

    ``select``: particle ids (numbering of t = 0) or a boolean mask over them; None: all particles.
    ``vel``, ``rho``, ``h`` (internal order, default the state's) are the arrays the forces are evaluated
    with, as :meth:`Simulation._rates` passes them (the symplectic step's predicted values); the pressure
    and the kernel-correction flags are computed from them as the step does. The collision column runs the
    collision engine on the selected particles from their positions with the velocity
    ``state.vel + dt * acc`` (``acc``: default the sum of the SPH columns; a recorder passes the
    solver's own): for the Euler step, inside the step, that is the drift of the step bit for bit (tested);
    for the symplectic one, the next step's drift up to the round-off of its two half kicks.
    """
    st = sim.state
    case = sim.case
    s = case.solver
    vel = st.vel if vel is None else vel
    rho = st.rho if rho is None else rho
    h = st.h if h is None else h
    sel = selected_indices(sim, select)
    p = np.empty_like(rho)
    update_pressure(rho, st.p_fixed, case.physics.rho0, sim.const.b, s.gamma, sim.const.p_min, p)
    correct = np.zeros(st.n, dtype=np.uint8)
    correction_flags(CORRECTION_MODE[s.kernel_correction], st.pos, h, sim.const.support, sim.planes, sim.boxes,
                     st.p_fixed, correct)
    terms = np.empty((st.n, N_TERMS))
    particle_terms(rho, p, sim.params, terms)
    offsets, indices = _neighbours(sim, st.pos, h)
    out = np.zeros((len(sel), len(TERMS), 3))
    sph = np.zeros((len(sel), N_SPH_TERMS, 3))
    corrected = np.zeros(len(sel), dtype=np.uint8)
    budget_sums(sel, st.pos, vel, rho, st.mass, h, p, terms, correct, offsets, indices, sim.params, sph, corrected)
    if sim.wall_geometry is not None:
        _wall_columns(sim, sel, rho, h, terms, corrected, sph)
    out[:, :N_SPH_TERMS] = sph
    kick = sph.sum(axis=1) if acc is None else np.asarray(acc)[sel]
    out[:, COLLISIONS] = collision_acceleration(sim, sel, st.vel[sel] + sim.dt * kick)
    return ForceBudget(names=TERMS, mean=out.mean(axis=0), per_particle=out if per_particle else None,
                       ids=st.ids[sel].copy(), acceleration=kick.mean(axis=0), pressure=p[sel],
                       density=rho[sel].copy(), time=sim.time)


def _wall_columns(sim, sel, rho, h, terms, corrected, sph) -> None:
    """Boundary-integral model: the pair columns divided by gamma_a and the wall pressure column, as the
    rate loop (:func:`rbcsph.equations.rate_sums`) computes them (``corrected``: per selected particle, its
    kernel gradient corrected, which in that model replaces the wall terms)."""
    gamma, grad, hydro = sim.wall_terms(h)
    prm = sim.params
    walls = corrected == 0
    g = np.where(walls, gamma[sel], 1.0)[:, None]
    sph[:, :GRAVITY] /= g[:, :, None]
    symmetric = np.full(len(sel), prm.form in (STANDARD_SYMMETRIC, MODIFIED_SYMMETRIC))
    if prm.form == STANDARD_DIFFERENCE:
        symmetric = walls
    wcoef = np.where(symmetric, 2.0 * terms[sel, P_OVER_RHO2] * rho[sel], 0.0)[:, None]
    hyd = 1.0 if prm.form < MODIFIED else 0.0
    sph[:, WALL_PRESSURE] = np.where(walls[:, None], (wcoef * grad[sel] + hyd * hydro[sel]) / g, 0.0)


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
