"""``rbcsph validate hydrostatic`` (:mod:`rbcsph.validation.hydrostatic`): still water in the standard form on a
tiny reservoir (10^3 particles, 0.12 s), its stored result, and the exit status of a missed target."""

from __future__ import annotations

import json
import shlex
import sys

import pytest
from typer.testing import CliRunner

from rbcsph.cli.main import app
from rbcsph.config.recipes import RECIPE_KEYS


@pytest.mark.slow
def test_validate_hydrostatic_tiny_reservoir(tmp_path, one_thread, monkeypatch):
    """At 10^3 particles after 0.12 s the water is still: the RMS and floor-probe targets (RMS <= 1 %, floor
    probe within 1 %) are met (measured with the live surface: 0.48 %, 0.6 %); the largest speed, whose target
    (< 0.01 m/s) is for the 20^3 and 25^3 runs of the validation, is still the start's transient of the live
    surface at this spacing (its top layer starts at rho0 g dx/2 = 490 Pa with no water above it; measured
    0.016 m/s), so it is bounded here by 0.05 m/s, and the exit status is whatever ``passed`` says. The stored
    JSON carries the numbers of the run's summary.json and where they were measured. The same run measured
    again against an RMS target of 1e-6 misses it: exit status 1, ``passed`` false."""
    run, stored = tmp_path / "run", tmp_path / "hydrostatic.json"
    args = ["validate", "hydrostatic", "--spacing", "0.1", "--t-end", "0.12", "--threads", "1", "--out", str(run),
            "--json", str(stored)]
    monkeypatch.setattr(sys, "argv", ["/somewhere/bin/rbcsph", *args])  # as the rbcsph script is called
    done = CliRunner().invoke(app, args)
    result = json.loads(stored.read_text())
    assert done.exit_code == (0 if result["passed"] else 1), (done.output, done.exception)
    summary = json.loads((run / "summary.json").read_text())
    rows = {row["quantity"].split(",")[0]: row for row in result["checks"]}
    rms = rows["RMS pressure error"]
    assert rms["value"] == summary["checks"]["pressure_error"]["all"]["rms_rel"]
    assert rms["met"] and rms["value"] <= 0.01
    speed = rows["largest speed after 0.1 s"]
    assert speed["value"] < 0.05 and speed["met"] == (speed["value"] < 0.01)
    assert rows["floor probe"]["met"] is True
    assert result["passed"] == all(row["met"] is not False for row in result["checks"])
    assert result["numbers"]["particles"] == 1000
    assert result["recipe"]["name"] == "rbcsph" and len(result["recipe"]["keys"]) == len(RECIPE_KEYS)
    assert result["machine"]["threads"] == 1 and result["command"] == shlex.join(["rbcsph", *args])

    missed = CliRunner().invoke(app, ["validate", "hydrostatic", "--from-run", str(run), "--rms-target", "1e-6",
                                      "--json", str(stored)])
    assert missed.exit_code == 1, (missed.output, missed.exception)
    again = json.loads(stored.read_text())
    assert again["passed"] is False and again["checks"][0]["value"] == rms["value"]
