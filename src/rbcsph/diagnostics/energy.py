r"""The energy budget of a run: kinetic, potential and internal energy, and what each numerical term removes.

The fluid's energy is :math:`E = K + V + U` with

- :math:`K = \sum_a \tfrac12 m_a |\mathbf{v}_a|^2`,
- :math:`V = -\sum_a m_a\,\mathbf{g}\cdot\mathbf{x}_a`,
- :math:`U = \sum_a m_a\,e(\rho_a)`, the internal energy of the barotropic Tait fluid,
  :math:`e(\rho) = \int_{\rho_0}^{\rho} P(\rho')/\rho'^2\,d\rho'`, which for
  :math:`P = B[(\rho/\rho_0)^\gamma - 1]` is, in closed form (:func:`tait_internal_energy`),
  :math:`e(\rho) = \frac{B}{\rho_0}\left[\frac{(\rho/\rho_0)^{\gamma-1} - 1}{\gamma - 1}
  + \frac{\rho_0}{\rho} - 1\right]`; below the tension limit's density :math:`\rho_{min}`, where the
  pressure is held at :math:`p_{min}`, :math:`e(\rho) = e(\rho_{min}) + p_{min}(1/\rho_{min} - 1/\rho)`.
  The particles held at :math:`P = 0` on the free surface (their density never changes) carry none.

The SPH equations conserve :math:`E` in the limit of small steps, up to the numerical terms; each of these
is a column of *energy removed* (J, cumulative since t = 0; positive: taken out of :math:`K + V + U`), so
that :math:`E(t) + \sum_T R_T(t)` stays at :math:`E(0)` up to the time-integration error:

- ``artificial_viscosity``, ``laminar_viscosity``, ``artificial_pressure``: :math:`R_T = -\int\sum_a m_a
  \bar{\mathbf{v}}_a\cdot\mathbf{a}_{T,a}\,dt`, with :math:`\mathbf{a}_T` the rate loop run with that term
  alone (:data:`rbcsph.physics.rates.TERM_NAMES`, as the force budget) and :math:`\bar{\mathbf{v}} =
  \mathbf{v} + \tfrac12\Delta t\,\mathbf{a}` the velocity of the kick (with it :math:`\sum_T` of these
  powers is the kick's :math:`\Delta K/\Delta t` exactly);
- ``density_diffusion``: :math:`R = -\int\sum_a m_a \frac{P_a}{\rho_a^2} D_a\,dt`, :math:`D_a` the
  diffusion's share of :math:`\dot\rho_a` (the density sweep with that term alone): the internal energy the
  diffusion moves is not given back as work;
- ``pressure_terms``: :math:`-\int\sum_a m_a[\bar{\mathbf{v}}_a\cdot\mathbf{a}_{P,a} + \frac{P_a}{\rho_a^2}
  \dot\rho_{c,a}]\,dt`, the pressure terms' work against the internal energy the continuity pair sum
  stores: zero for the symmetric form by the SPH identity (to the kick's :math:`\bar{\mathbf{v}}` against
  the continuity's :math:`\mathbf{v}`), not for a corrected kernel gradient (the free-surface particles held
  at P = 0 with ``kernel_correction = "free-surface"``) or the difference form;
- ``wall_terms`` (boundary-integral model): the energy the walls exchange, :math:`-\int\sum_a m_a
  [\bar{\mathbf{v}}_a\cdot\mathbf{a}_{wall,a} + \frac{P_a}{\rho_a^2}\dot\rho_{wall,a}]\,dt` (wall pressure
  force and continuity wall term; zero for the particle's own pressure with the factor 2 of
  :data:`rbcsph.physics.terms.WALL_CONTINUITY`, what remains is the hydrostatic part of the wall pressure);
- ``holds``: the rate holds of :mod:`rbcsph.physics.modifiers` (the tension hold stops a particle's density
  falling while its pressure works on it): :math:`\int\sum_a m_a \frac{P_a}{\rho_a^2}(\dot\rho_a^{raw}
  - \dot\rho_a^{held})\,dt`;
- stages, exact at every step they act (:meth:`EnergyBudget.record_stage`, the change of :math:`E` the
  stage makes): ``collisions`` (the drift's change of :math:`K + V` less the free drift's
  :math:`-\Delta t\sum m\,\mathbf{g}\cdot\mathbf{v}`; CR < 1 and CF > 0 remove energy), ``shepard`` (the
  filter's change of :math:`U`), and any stage a module adds by name (particle shifting: the change of
  :math:`V + U` of its position update).

The term powers cost a rate sweep each, so they are evaluated every ``output.energy_every`` seconds (a
sample at the step's own forces, inside the step: a force observer of :class:`~rbcsph.solver.simulation.Simulation`)
and integrated by the rectangle rule, each sample standing for the ``every`` steps of its block (one step
of each block, scrambled: :func:`sample_offset`); the stages
are exact. The step's own float32 pair cache is not used by the samples (they recompute the kernel): the
difference is about 1e-7 relative.
"""

from __future__ import annotations

import math

import numpy as np

from rbcsph.physics.rates import (CONTINUITY, CONTINUITY_TERM_NAMES, MOMENTUM, RIEMANN, TERM_NAMES, RateArrays,
                              compute_rates)
from rbcsph.physics.modifiers import modify_rates

#: The rate-loop terms whose power is sampled (momentum: their bit in TERM_NAMES), in column order.
POWER_TERMS = ("artificial_viscosity", "laminar_viscosity", "artificial_pressure")
#: The columns of energy removed, in order: sampled terms, then the exact stages this module records.
REMOVED = (*POWER_TERMS, "pressure_terms", "density_diffusion", "wall_terms", "holds", "collisions", "shepard")
#: Stage names known to the time series besides :data:`REMOVED` (added by other stages of the step).
EXTRA_STAGES = ("shifting",)


def typical_step(sim) -> float:
    """The step the energy budget counts its sampling in [s]: ``solver.dt``; with the adaptive step the
    acoustic limit at rest, cfl h0 / c0, when smaller."""
    s = sim.case.solver
    if s.time_step != "adaptive":
        return s.dt
    return min(s.dt, s.cfl * sim.const.h0 / sim.const.c0)


def sample_instants(t0: float, t1: float, interval: float) -> int:
    """How many of the sample instants ``(k + u_k) interval``, k = 0, 1, ..., lie in ``(t0, t1]``; ``u_k`` in
    [0, 1) a fixed scramble of k (:func:`sample_offset`), so that a periodic stage is not always sampled at
    the same phase."""
    count = 0
    first = max(0, int(math.floor(t0 / interval)) - 1)
    for k in range(first, int(math.floor(t1 / interval)) + 2):
        at = (k + sample_offset(k, 1024) / 1024.0) * interval
        if t0 < at <= t1:
            count += 1
    return count


def sample_offset(block: int, every: int) -> int:
    """The step of block ``block`` (steps ``block * every`` to ``block * every + every - 1``) at which the
    powers are sampled: a fixed scramble of the block number (Knuth's multiplicative hash), so that a
    periodic stage (the Shepard filter every 30 steps, after which the density rates ring) is not sampled
    at the same phase every time (measured: sampling every 5th step at a fixed phase put 1.6 % of the
    released potential energy in the budget's drift at 22.8 mm, against 0.5 % sampled at every step)."""
    return (block * 2654435761) % 4294967296 % every if every > 1 else 0


def tait_internal_energy(rho, rho0: float, b: float, gamma: float, p_min: float = -math.inf,
                         rho_min: float = 0.0):
    r"""Internal energy per unit mass [J/kg] of the Tait fluid, :math:`e = \int_{\rho_0}^{\rho} P/\rho'^2
    d\rho'` (module docstring), with the pressure floor ``p_min`` below ``rho_min`` (none: -inf, 0)."""
    rho = np.asarray(rho, dtype=float)

    def tait(r):
        return b / rho0 * (((r / rho0) ** (gamma - 1.0) - 1.0) / (gamma - 1.0) + rho0 / r - 1.0)

    e = tait(rho)
    if rho_min > 0.0 and math.isfinite(p_min):
        low = rho < rho_min
        if np.any(low):
            e = np.where(low, tait(rho_min) + p_min * (1.0 / rho_min - 1.0 / np.where(low, rho, rho_min)), e)
    return e


def energy_columns(stages=()) -> list[str]:
    """The time-series columns of the budget (module docstring); ``stages``: extra stage names."""
    names = list(REMOVED) + [s for s in (*EXTRA_STAGES, *stages) if s not in REMOVED]
    return (["potential_energy", "internal_energy"] + [f"removed_{n}" for n in names]
            + ["energy_total"])


ENERGY_COMMENTS = ["potential_energy [J] = -sum m g.x; internal_energy [J] = sum m e(rho), Tait; removed_NAME "
                   "[J]: energy taken out by that term or stage since t = 0 (rbcsph.diagnostics.energy); energy_total [J] = "
                   "kinetic + potential + internal + all removed (constant up to the time-integration error)"]


class EnergyBudget:
    """The energy budget of a :class:`~rbcsph.solver.simulation.Simulation` (module docstring).

    Attach with :meth:`attach` (the runner does, with ``output.energy``); then the step calls
    :meth:`before_drift` / :meth:`after_drift` and :meth:`record_stage`, the force observer samples the term
    powers every ``every`` steps, and :meth:`row` gives the time-series columns. Another stage of the step
    records its energy change by name: ``before = budget.total(sim)``, the stage, then
    ``budget.record_stage("shifting", before, budget.total(sim))``.
    """

    def __init__(self, sim, every: int = 1):
        self.every = max(1, int(every))
        self.removed = {name: 0.0 for name in (*REMOVED, *EXTRA_STAGES)}
        c, s = sim.const, sim.case.solver
        self._eos = (sim.case.physics.rho0, c.b, s.gamma, c.p_min, c.rho_min)
        self._g = np.asarray(sim.case.physics.gravity, dtype=float)
        self._drift_before = 0.0
        #: the adaptive step's sampling interval [s]: ``every`` steps of :func:`typical_step`
        self.interval = self.every * typical_step(sim)

    # -------------------------------------------------------------------------------------------------
    def attach(self, sim) -> "EnergyBudget":
        sim.energy = self
        sim.force_observers.append(self.observe)
        return self

    def kinetic(self, sim) -> float:
        st = sim.state
        return float(0.5 * np.dot(st.mass, np.einsum("ij,ij->i", st.vel, st.vel)))

    def potential(self, sim) -> float:
        st = sim.state
        return float(-np.dot(st.mass, st.pos @ self._g))

    def internal(self, sim) -> float:
        st = sim.state
        e = tait_internal_energy(st.rho, *self._eos)
        return float(np.dot(st.mass, np.where(st.p_fixed != 0, 0.0, e)))

    def total(self, sim) -> float:
        """:math:`K + V + U` of the present state [J]."""
        return self.kinetic(sim) + self.potential(sim) + self.internal(sim)

    # -------------------------------------------------------------------------------------------------
    def record_stage(self, name: str, before: float, after: float) -> None:
        """A stage of the step changed the energy from ``before`` to ``after`` [J]: ``before - after`` is
        added to the energy it removed (a new name becomes a new column only if the time series has it:
        :data:`EXTRA_STAGES`)."""
        self.removed[name] = self.removed.get(name, 0.0) + (before - after)

    def before_drift(self, sim) -> None:
        """Before the drift with collisions: K + V and the free drift's change of V."""
        st = sim.state
        free = -sim.dt * float(np.dot(st.mass, st.vel @ self._g))
        self._drift_before = self.kinetic(sim) + self.potential(sim) + free

    def after_drift(self, sim) -> None:
        """After it: what the collisions changed, K + V against the free drift's (stage ``collisions``)."""
        self.record_stage("collisions", self._drift_before, self.kinetic(sim) + self.potential(sim))

    # -------------------------------------------------------------------------------------------------
    def observe(self, sim, vel, rho, h) -> None:
        """Force observer: every ``every`` steps, the powers of the sampled terms at the step's forces
        (``sim.state.acc``), times ``every`` dt (rectangle rule); with the adaptive step
        (``solver.time_step``), whose steps differ in length, once per ``interval`` of simulated time, times
        that interval (:func:`sample_instants`)."""
        if sim.case.solver.time_step == "adaptive":
            # steps of different lengths: one sample instant in each interval of length ``interval`` (at a
            # scrambled phase, as sample_offset does for blocks of steps); a step that holds k of them
            # samples the powers once, for k intervals (rectangle rule in time; from the time alone, so that
            # a resumed run samples where the run in one go did)
            if sim.step_count == 0:  # the rates of the initial state, before any step
                return
            held = sample_instants(sim.time - sim.dt, sim.time, self.interval)
            if held == 0:
                return
            powers = self.powers(sim, vel, rho, h, sim.state.acc)
            for name, power in powers.items():
                self.removed[name] -= power * held * self.interval
            return
        if sim.step_count % self.every != sample_offset(sim.step_count // self.every, self.every):
            return
        powers = self.powers(sim, vel, rho, h, sim.state.acc)
        span = self.every * sim.dt
        for name, power in powers.items():
            self.removed[name] -= power * span

    def powers(self, sim, vel, rho, h, acc) -> dict[str, float]:
        """The power [W] of each sampled term (module docstring) with velocities ``vel``, densities ``rho``,
        smoothing lengths ``h`` (internal order) and the step's acceleration ``acc``."""
        st = sim.state
        n = st.n
        part, nbr, walls_now = sim.rate_inputs(vel, rho, h)
        vbar = vel + 0.5 * sim.dt * acc
        out = RateArrays(np.zeros(n), np.zeros((n, 3)), np.zeros(n), np.zeros(n, dtype=np.uint8))
        mass = st.mass
        prm = sim.params
        # the Riemann solver's dissipation is summed under the bits of the artificial viscosity (momentum) and
        # the density diffusion (continuity), whatever their coefficients (rbcsph.physics.rates)
        riemann = prm.scheme == RIEMANN
        result = {}
        for name in POWER_TERMS:
            on = {"artificial_viscosity": prm.alpha + prm.beta > 0.0 or riemann, "laminar_viscosity": prm.nu > 0.0,
                  "artificial_pressure": prm.ap_epsilon > 0.0}[name]
            if not on:
                result[name] = 0.0
                continue
            compute_rates(part, nbr, prm._replace(enabled=1 << TERM_NAMES.index(name)), out, MOMENTUM,
                          walls=walls_now)
            result[name] = float(np.dot(mass, np.einsum("ij,ij->i", vbar, out.acc)))
        # the density sweep as the step runs it: no kernel correction where it is for the free surface
        from rbcsph.physics.free_surface import density_sweep_needs_correction
        cpart = part if density_sweep_needs_correction(sim.case.solver.kernel_correction) else \
            part._replace(correct=np.zeros_like(part.correct))
        p_over_rho2 = part.p / (rho * rho)
        weight = mass * p_over_rho2

        def density_rate(bits):
            compute_rates(cpart, nbr, prm._replace(enabled=bits), out, CONTINUITY, walls=walls_now)
            return out.drho.copy()

        bit = {name: 1 << (len(TERM_NAMES) + k) for k, name in enumerate(CONTINUITY_TERM_NAMES)}
        result["density_diffusion"] = (float(np.dot(weight, density_rate(bit["density_diffusion"])))
                                       if prm.delta > 0.0 or riemann else 0.0)
        if prm.wall_bi:
            compute_rates(part, nbr, prm._replace(enabled=1 << TERM_NAMES.index("wall_pressure")), out, MOMENTUM,
                          walls=walls_now)
            wall_force = float(np.dot(mass, np.einsum("ij,ij->i", vbar, out.acc)))
            result["wall_terms"] = wall_force + float(np.dot(weight, density_rate(bit["wall_continuity"])))
        else:
            result["wall_terms"] = 0.0
        # the pressure terms against the continuity pair sum: zero for the symmetric form (the SPH identity
        # sum_a m_a v_a . a_p,a = -sum_a m_a P_a/rho_a^2 drho_a); not where a kernel gradient is corrected
        # (the free surface held at P = 0) or the difference form is used
        pressure_bits = (1 << TERM_NAMES.index("pressure_own")) | (1 << TERM_NAMES.index("pressure_neighbours"))
        compute_rates(part, nbr, prm._replace(enabled=pressure_bits), out, MOMENTUM, walls=walls_now)
        pressure_force = float(np.dot(mass, np.einsum("ij,ij->i", vbar, out.acc)))
        result["pressure_terms"] = pressure_force + float(np.dot(weight, density_rate(bit["continuity"])))
        raw = density_rate(sum(bit.values()))
        held = raw.copy()
        modify_rates(held, np.zeros(n), rho, st.p_fixed, sim.case.solver.free_surface_zero_pressure,
                     sim.const.rho_min)
        result["holds"] = float(np.dot(weight, held - raw))
        return result

    # -------------------------------------------------------------------------------------------------
    def row(self, sim) -> dict:
        """The time-series columns (:func:`energy_columns`) of the present state."""
        k, v, u = self.kinetic(sim), self.potential(sim), self.internal(sim)
        row = {"potential_energy": v, "internal_energy": u}
        row.update({f"removed_{name}": value for name, value in self.removed.items()})
        row["energy_total"] = k + v + u + sum(self.removed.values())
        return row

    def restore(self, row: dict) -> None:
        """Continue the cumulative columns of a time-series row (``--resume``)."""
        for name in self.removed:
            key = f"removed_{name}"
            if key in row:
                self.removed[name] = float(row[key])


def energy_summary(rows: list[dict]) -> dict:
    """The budget's check over a run's rows: the potential energy released (largest drop of V from t = 0),
    the largest drift of ``energy_total`` from its start, and their ratio (target: below 0.01)."""
    if not rows or "energy_total" not in rows[0]:
        return {}
    v = np.array([r["potential_energy"] for r in rows])
    total = np.array([r["energy_total"] for r in rows])
    released = float(v[0] - v.min())
    drift = float(np.max(np.abs(total - total[0])))
    out = {"potential_released_J": released, "largest_energy_drift_J": drift,
           "drift_over_released": drift / released if released > 0 else None,
           "removed_J": {k[len("removed_"):]: float(rows[-1][k]) for k in rows[-1] if k.startswith("removed_")}}
    return out


def plot_energy(rows: list[dict], path) -> None:
    """energy.png: K, V - V(0), U - U(0), each removed column and the total's drift, against t."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.array([r["t"] for r in rows])
    col = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    fig, ax = plt.subplots(figsize=(8, 5), constrained_layout=True)
    ax.plot(t, col["kinetic_energy"], label="kinetic K")
    ax.plot(t, col["potential_energy"] - col["potential_energy"][0], label="potential V - V(0)")
    ax.plot(t, col["internal_energy"] - col["internal_energy"][0], label="internal U - U(0)")
    for k in col:
        if k.startswith("removed_") and np.any(col[k] != 0.0):
            ax.plot(t, col[k], lw=0.9, ls="--", label=f"removed: {k[len('removed_'):]}")
    ax.plot(t, col["energy_total"] - col["energy_total"][0], color="k", lw=1.5,
            label="K + V + U + removed, less its start")
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("energy [J]")
    ax.legend(fontsize=7, ncol=2)
    fig.savefig(path, dpi=110)
    plt.close(fig)
