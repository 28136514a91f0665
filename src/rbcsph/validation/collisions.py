"""Validation of the collision engine against the paper's Tables I-IX and Figures 1-9 (section 2).

Each test moves one particle (radius 0.01 m) inside the closed box [0, 0.5]^3 m for five steps of
0.25 s, starting from the test's ``C0`` and ``V0`` with its ``CR`` and ``CF``. Each step starts from
the *computed* end of the previous one (the algorithm is run, not re-fed with the printed values). Every
printed value of a step (``V0``, ``C0``, ``C1``, ``Cf``, ``Vf``) matches if
``|computed - printed| <= 0.005 + 1e-9`` (the tables are rounded to two decimals), and the number of
collisions must equal the table's footnote.

The numbers come from :func:`rbcsph.walls.collisions.step_particle`, i.e. the same :func:`collide_particles`
loop the SPH solver calls every step; the figures' paths come from :func:`rbcsph.walls.collisions.trace_step`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from rbcsph.walls.collisions import step_particle, tank_planes, trace_step

MATCH_TOL = 0.005 + 1e-9
"""A computed value matches a printed (two-decimal) value if they differ by at most this."""

QUANTITIES = ("v0", "c0", "c1", "cf", "vf")
"""The vectors printed in each row of the tables, in the tables' order."""


def load_paper_tables() -> dict:
    """The nine tables as transcribed in ``rbcsph/data/paper_tables.json``."""
    text = resources.files("rbcsph").joinpath("data/paper_tables.json").read_text(encoding="utf-8")
    return json.loads(text)


@dataclass(frozen=True)
class StepResult:
    """One row of a table: computed values, printed values and how far apart they are."""

    t: float
    computed: dict[str, np.ndarray]  # keys QUANTITIES, arrays of 3
    printed: dict[str, np.ndarray]
    collisions: int
    printed_collisions: int
    path: np.ndarray  # (K, 3): C0, the contact points, Cf

    @property
    def max_diff(self) -> float:
        return max(float(np.max(np.abs(self.computed[q] - self.printed[q]))) for q in QUANTITIES)

    @property
    def values_match(self) -> bool:
        return self.max_diff <= MATCH_TOL

    @property
    def collisions_match(self) -> bool:
        return self.collisions == self.printed_collisions

    @property
    def ok(self) -> bool:
        return self.values_match and self.collisions_match


@dataclass(frozen=True)
class CollisionTestResult:
    """One validation test (one table, one figure)."""

    number: int
    table: str
    c0: tuple[float, float, float]
    v0: tuple[float, float, float]
    cr: float
    cf: float
    steps: tuple[StepResult, ...]

    @property
    def max_diff(self) -> float:
        return max(s.max_diff for s in self.steps)

    @property
    def ok(self) -> bool:
        return all(s.ok for s in self.steps)


def run_test(spec: dict, radius: float, box: tuple[float, float, float], dt: float) -> CollisionTestResult:
    """Run one test of the paper (``spec`` = one entry of the JSON ``tests`` list)."""
    planes = tank_planes(*box)
    c = np.array(spec["c0"], dtype=np.float64)
    v = np.array(spec["v0"], dtype=np.float64)
    steps = []
    for row in spec["steps"]:
        c1, cf_pos, vf, ncoll = step_particle(c, v, dt, radius, planes, None, spec["cr"], spec["cf"])
        path, vf_traced, n_traced = trace_step(c, v, dt, radius, planes, None, spec["cr"], spec["cf"])
        assert n_traced == ncoll and np.array_equal(path[-1], cf_pos) and np.array_equal(vf_traced, vf)
        computed = {"v0": v, "c0": c, "c1": c1, "cf": cf_pos, "vf": vf}
        printed = {q: np.array(row[q], dtype=np.float64) for q in QUANTITIES}
        steps.append(StepResult(float(row["t"]), computed, printed, ncoll, int(row["collisions"]), path))
        c, v = cf_pos, vf
    return CollisionTestResult(int(spec["test"]), spec["table"], tuple(spec["c0"]), tuple(spec["v0"]),
                      float(spec["cr"]), float(spec["cf"]), tuple(steps))


def run_all(tables: dict | None = None) -> list[CollisionTestResult]:
    """Run the nine tests; each result says whether its table is reproduced."""
    tables = load_paper_tables() if tables is None else tables
    box = tuple(float(x) for x in tables["box"])
    return [run_test(spec, float(tables["radius"]), box, float(tables["dt"])) for spec in tables["tests"]]


# --------------------------------------------------------------------------------------------------
# Figures 1-9
# --------------------------------------------------------------------------------------------------
def _box_edges(ax, box):
    lx, ly, lz = box
    corners = np.array([[x, y, z] for x in (0, lx) for y in (0, ly) for z in (0, lz)], dtype=float)
    for i in range(8):
        for j in range(i + 1, 8):
            if np.count_nonzero(corners[i] != corners[j]) == 1:
                seg = corners[[i, j]]
                ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color="0.55", lw=0.8)


def plot_test(result: CollisionTestResult, path: Path, box=(0.5, 0.5, 0.5)) -> Path:
    """Draw the centre's path of one test in the box (the paper's Figure ``result.number``)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 6.0), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    _box_edges(ax, box)
    full = np.vstack([s.path if k == 0 else s.path[1:] for k, s in enumerate(result.steps)])
    ax.plot(full[:, 0], full[:, 1], full[:, 2], color="tab:blue", lw=1.6, label="path of the centre")
    first_free = True
    for s in result.steps:
        if s.collisions:  # free motion past the first contact, as if there were no wall
            seg = np.vstack([s.path[1], s.computed["c1"]])
            ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color="tab:red", lw=1.0, ls="--",
                    label="free motion to $C_1$" if first_free else None)
            ax.scatter(*s.computed["c1"], color="tab:red", marker="x", s=25)
            first_free = False
    c0 = result.steps[0].computed["c0"]
    ax.scatter(*c0, color="black", marker="s", s=30, label="$C_0$ (start)")
    ends = np.array([s.computed["cf"] for s in result.steps])
    ax.scatter(ends[:, 0], ends[:, 1], ends[:, 2], color="tab:orange", edgecolor="black", s=40,
               depthshade=False, label="$C_f$ after each step", zorder=5)
    for k, e in enumerate(ends, start=1):
        ax.text(e[0], e[1], e[2] + 0.012 * box[2], f" {k}", fontsize=10, weight="bold", zorder=6)
    # the axes show the box and every free-motion end point C1 (some lie outside the box)
    c1s = np.array([s.computed["c1"] for s in result.steps])
    lo = np.minimum(0.0, c1s.min(axis=0)) - 0.01
    hi = np.maximum(np.asarray(box, dtype=float), c1s.max(axis=0)) + 0.01
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    vec = lambda a: "(" + ", ".join(f"{x:.2f}" for x in a) + ")"  # noqa: E731
    ax.set_title(f"Test {result.table}: $C_0$ = {vec(result.c0)} m, $V_0$ = {vec(result.v0)} m/s\n"
                 f"CR = {result.cr:.2f}, CF = {result.cf:.2f}, r = 0.01 m, dt = 0.25 s",
                 fontsize=10)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.9)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def write_figures(results: list[CollisionTestResult], out_dir: Path | str, box=(0.5, 0.5, 0.5)) -> list[Path]:
    """Write ``fig01_collision_test.png`` ... ``fig09_collision_test.png`` into ``out_dir``."""
    out = Path(out_dir)
    return [plot_test(r, out / f"fig{r.number:02d}_collision_test.png", box) for r in results]


def stored_checks(results: list) -> list[dict]:
    """The rows of the stored result (:mod:`rbcsph.validation.results`) of :func:`run_all`'s ``results``."""
    from rbcsph.validation.results import check

    steps = [s for r in results for s in r.steps]
    same = sum(s.collisions_match for s in steps)
    return [check("tables reproduced (every printed value and collision count)", sum(r.ok for r in results), "", 0,
                  f"{len(results)} of {len(results)}", all(r.ok for r in results)),
            check("largest difference from a printed value", max(r.max_diff for r in results), "", 4,
                  f"<= {MATCH_TOL:.3f}", max(r.max_diff for r in results) <= MATCH_TOL),
            check(f"steps with the paper's collision count (of {len(steps)})", same, "", 0, f"{len(steps)}",
                  same == len(steps))]
