"""The rows each validation stores (``stored_checks`` and friends, :mod:`rbcsph.validation.results`) for the
two validations too long to run in the tests: SPHERIC test 2 and the forced sloshing, on synthetic results."""

from __future__ import annotations

from rbcsph.validation.results import format_value
from rbcsph.validation.sloshing import ANTI, forced_checks
from rbcsph.validation.spheric_test2 import stored_checks


def test_spheric_rows_keep_each_check_its_target_and_verdict():
    result = {"checks": {"gauge_rms_H1": {"value": 0.06, "target": "<= 0.02 m", "pass": False},
                         "p1_peak": {"value": -0.885, "target": "|rel. error| <= 0.15", "pass": False},
                         "p1_rms": {"value": 2.29, "target": "<= 1.0 kPa", "pass": False}}}
    rows = stored_checks(result)
    assert [r["quantity"] for r in rows] == ["gauge rms H1", "p1 peak", "p1 rms"]
    assert [format_value(r) for r in rows] == ["0.060 m", "-88.5 %", "2.29 kPa"]
    assert all(r["met"] is False for r in rows) and rows[2]["target"] == "<= 1.0 kPa"


def test_forced_sloshing_rows_grade_the_small_amplitudes_only():
    def run(ratio, amplitude, error):
        return {"ratio": ratio, "tank_amplitude_m": amplitude, "gauges": {ANTI: {"max_cycle_error": error}}}

    result = {"amplitude_target": 0.15, "runs": [run(0.9, 0.002, -0.425), run(1.1, 0.002, 0.14)],
              "large": run(0.9, 0.01, -0.213)}
    rows = forced_checks(result)
    assert [r["met"] for r in rows] == [False, True, None]
    assert rows[2]["target"] is None and "X0 = 10 mm" in rows[2]["quantity"]
    assert format_value(rows[0]) == "-42.5 %"
