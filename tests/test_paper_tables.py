"""The paper's Tables I-IX (section 2) through the engine the SPH loop uses, to their printed decimals.

Theory: each table follows one particle (r = 0.01 m) in the closed box [0, 0.5]^3 for five steps of
0.25 s; every printed value (V0, C0, C1, Cf, Vf, rounded to two decimals) must be within 0.005 of the
computed one, and the number of collisions must be the table's footnote. Each step starts from the
computed end of the previous one.
"""

from __future__ import annotations

import numpy as np
import pytest

from rbcsph.validation.collisions import MATCH_TOL, load_paper_tables, run_all
from rbcsph.walls.collisions import MAX_PASSES, collide_particles, tank_planes

TABLES = load_paper_tables()


@pytest.mark.parametrize("spec", TABLES["tests"], ids=lambda s: f"table-{s['table']}")
def test_table_through_collide_particles(spec):
    planes = tank_planes(*TABLES["box"])
    dt, radius = TABLES["dt"], TABLES["radius"]
    pos = np.array([spec["c0"]], dtype=np.float64)
    vel = np.array([spec["v0"]], dtype=np.float64)
    ncoll = np.zeros(1, dtype=np.int32)
    for k, row in enumerate(spec["steps"], start=1):
        computed = {"v0": vel[0].copy(), "c0": pos[0].copy(), "c1": pos[0] + vel[0] * dt}
        assert collide_particles(pos, vel, dt, radius, planes, np.zeros((0, 6)), spec["cr"], spec["cf"],
                                 MAX_PASSES, ncoll) == -1
        computed.update(cf=pos[0].copy(), vf=vel[0].copy())
        for q, value in computed.items():
            diff = np.abs(value - np.array(row[q]))
            assert np.all(diff <= MATCH_TOL), (
                f"Table {spec['table']} step {k} {q}: computed {value.tolist()}, printed {row[q]}")
        assert ncoll[0] == row["collisions"], f"Table {spec['table']} step {k}: collisions"


def test_transcription_is_complete():
    assert len(TABLES["tests"]) == 9
    assert [t["table"] for t in TABLES["tests"]] == ["I", "II", "III", "IV", "V", "VI", "VII", "VIII", "IX"]
    for t in TABLES["tests"]:
        assert len(t["steps"]) == 5
        assert t["steps"][0]["c0"] == t["c0"] and t["steps"][0]["v0"] == t["v0"]
        for a, b in zip(t["steps"], t["steps"][1:]):  # the printed tables chain: Cf, Vf -> next C0, V0
            assert b["c0"] == a["cf"] and b["v0"] == a["vf"]


def test_edge_rule_is_what_table_vi_needs():
    """Table VI step 2: wall x (s = 0.07), then the y-z edge together. Friction applied once per wall
    of the edge gives |Vy| = |Vz| = 1.00 * 0.9 (wall x) * 0.9 (the other wall of the edge) = 0.81, as
    printed; friction once per collision would give 0.90."""
    row = TABLES["tests"][5]["steps"][1]
    assert row["vf"] == [-1.22, -0.81, -0.81] and row["collisions"] == 2
    assert abs(1.5 * 0.9 * 0.9 - 1.22) <= MATCH_TOL and abs(1.0 * 0.9 * 0.9 - 0.81) <= MATCH_TOL


def test_validation_runner_reproduces_all_tables():
    results = run_all()
    assert len(results) == 9
    assert all(r.ok for r in results), [(r.table, r.max_diff) for r in results if not r.ok]
    assert max(r.max_diff for r in results) <= MATCH_TOL
    assert [s.collisions for s in results[5].steps] == [0, 2, 1, 0, 2]
