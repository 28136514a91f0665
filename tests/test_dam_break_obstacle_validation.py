"""``rbcsph validate dam-break-obstacle`` (:mod:`rbcsph.validation.dam_break_obstacle`): the command on a very
coarse dam break against the box (500 particles, 0.15 s: the water reaches the box at about 0.13 s), its stored
rows and exit status, and the probe's statistics on fabricated series whose answers are known."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from rbcsph.cli.main import app
from rbcsph.validation.dam_break_obstacle import (LOWEST_TARGET, NOISE_TARGET, PROBE, PROBE_EVERY, obstacle_case,
                                                  pressure_scale, probe_numbers, stored_checks, targets_met)

SCALE = 1000.0 * 9.81 * 0.114  # rho0 g a of the case [Pa]


def _series(dip: float = 0.0, noise: float = 0.0, seed: int = 1):
    """A probe dry until 0.1 s, then a smooth rise to 0.5 rho0 g a; ``dip`` (in rho0 g a) added at one
    sample at 0.2 s, and white ``noise`` of that RMS (in rho0 g a) on every wet sample."""
    t = np.round(np.arange(0.0, 0.3 + 1e-12, PROBE_EVERY), 10)
    p = 0.5 * SCALE * (1 - np.exp(-(t - 0.1) / 0.02))
    p += noise * SCALE * np.random.default_rng(seed).standard_normal(len(t))
    p[np.argmin(abs(t - 0.2))] += dip * SCALE
    p[t < 0.1 - 1e-9] = np.nan
    return t, p


def _rows(numbers: dict) -> dict:
    result = {"probe": numbers, "particle_count_constant": True, "max_particles_outside": 0,
              "energy_drift_over_released": 0.004, "isolated_late": None, "particles": 500, "spacing_m": 0.0228,
              "threads": 1, "wall_time_s": 1.0}
    return {row["quantity"]: row for row in stored_checks(result)}


def test_scale_is_rho0_g_a_of_the_column():
    """rho0 g a with a the column's side along x: 1000 x 9.81 x 0.114 = 1118 Pa."""
    scale, a = pressure_scale(obstacle_case())
    assert a == pytest.approx(0.114) and scale == pytest.approx(SCALE)
    assert obstacle_case().probes.every == PROBE_EVERY


def test_statistics_of_fabricated_series():
    """A smooth series meets both targets (its noise is the curvature of the rise only); the same series with
    one sample 0.6 rho0 g a below zero misses the lowest target, and with white noise of 0.3 rho0 g a the
    noise target; the wet time is the first finite sample and the highest 5-ms average is near the end."""
    t, p = _series()
    smooth = probe_numbers(t, p, SCALE)
    assert smooth["wet_from_s"] == pytest.approx(0.1)
    assert smooth["lowest_over_scale"] == pytest.approx(0.0, abs=1e-12)
    assert smooth["noise_over_scale"] < 0.01
    assert smooth["highest_average_time_s"] > 0.28
    rows = _rows(smooth)
    assert rows[f"{PROBE}: lowest reading once wet / (rho0 g a)"]["met"] is True
    assert targets_met(list(rows.values()))

    t, p = _series(dip=-0.6 - 0.5)  # 0.5 rho0 g a at 0.2 s, less 1.1: -0.6
    dipped = probe_numbers(t, p, SCALE)
    assert dipped["lowest_over_scale"] == pytest.approx(-0.6, abs=0.01)
    rows = _rows(dipped)
    lowest = rows[f"{PROBE}: lowest reading once wet / (rho0 g a)"]
    assert lowest["met"] is False and lowest["value"] < LOWEST_TARGET
    assert not targets_met(list(rows.values()))

    t, p = _series(noise=0.3)
    noisy = probe_numbers(t, p, SCALE)
    assert noisy["noise_over_scale"] == pytest.approx(0.3, rel=0.15)
    assert _rows(noisy)[f"{PROBE}: noise, RMS about the 5-ms centred average / (rho0 g a)"]["met"] is False

    t, p = _series()
    dry = probe_numbers(t, np.full_like(p, np.nan), SCALE)
    assert dry["wet_from_s"] is None
    assert all(row["met"] is False for row in list(_rows(dry).values())[:2])  # never wet: both missed

    with pytest.raises(ValueError, match="too coarse"):
        probe_numbers(t[::10], p[::10], SCALE)  # the case's own 5 ms


def test_validate_coarse_run(tmp_path, one_thread):
    """The command on 500 particles to 0.15 s: its rows in order with their targets, the values those of the
    run's probes.csv and summary.json, and an exit status that is 1 exactly when a target is missed."""
    out, stored = tmp_path / "out", tmp_path / "dam-break-obstacle.json"
    args = ["validate", "dam-break-obstacle", "--spacing", "0.0228", "--t-end", "0.15", "--out", str(out),
            "--json", str(stored)]
    done = CliRunner().invoke(app, args)
    assert done.exit_code in (0, 1), (done.output, done.exception)
    result = json.loads(stored.read_text())
    assert result["validation"] == "dam-break-obstacle" and result["case"] == "dam-break-obstacle"
    assert done.exit_code == (0 if result["passed"] else 1)
    assert result["passed"] == all(row["met"] is not False for row in result["checks"])
    rows = result["checks"]
    names = [row["quantity"].split(" (count")[0].split(" (500")[0] for row in rows]
    assert names == [f"{PROBE}: lowest reading once wet / (rho0 g a)",
                     f"{PROBE}: noise, RMS about the 5-ms centred average / (rho0 g a)",
                     f"{PROBE}: highest 5-ms average / (rho0 g a)", f"{PROBE}: time of the highest 5-ms average",
                     f"{PROBE}: wet from", "particles outside the tank and the box, largest at any sample",
                     "energy budget: largest drift of the total / potential energy released",
                     "particles with fewer than 5 others within 2.4 spacings, largest share at 0.4-0.6 s",
                     "wall time"]
    assert [row["target"] for row in rows] == [f">= {LOWEST_TARGET:g} rho0 g a", f"<= {NOISE_TARGET:g} rho0 g a",
                                               None, None, None, "0", "<= 1 %", None, None]

    run = out / "run-22.8mm"
    summary = json.loads((run / "summary.json").read_text())
    assert summary["inputs"]["probes"]["every"] == PROBE_EVERY
    from rbcsph.io import read_timeseries

    probes = read_timeseries(run / "probes.csv")
    numbers = probe_numbers(probes["t"], probes[PROBE], SCALE)
    assert numbers["wet_from_s"] is not None  # the water reaches the box before 0.15 s
    assert rows[0]["value"] == pytest.approx(numbers["lowest_over_scale"])
    assert rows[0]["met"] == (numbers["lowest_over_scale"] >= LOWEST_TARGET)
    assert rows[1]["value"] == pytest.approx(numbers["noise_over_scale"])
    assert rows[4]["value"] == pytest.approx(numbers["wet_from_s"])
    assert rows[5]["value"] == summary["checks"]["max_particles_outside"]
    assert rows[6]["value"] == pytest.approx(summary["energy"]["drift_over_released"])
    assert rows[7]["value"] is None  # the run ends before 0.4 s
    assert rows[8]["value"] == pytest.approx(summary["run"]["wall_time_s"])
    assert result["numbers"]["particles"] == 500 and math.isclose(result["numbers"]["scale_Pa"], SCALE)
    assert (out / "dam_break_obstacle.png").stat().st_size > 0

    again = CliRunner().invoke(app, args)  # reused: the same numbers, no new run
    assert again.exit_code == done.exit_code
    assert json.loads(stored.read_text())["checks"] == rows
