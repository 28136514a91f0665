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
    """At 10^3 particles after 0.12 s the water is still (measured: RMS about 0.2 %, speed about 0.002 m/s at
    0.5 s), so the targets (RMS <= 1 %, speed < 0.01 m/s, floor probe within 1 %) are met and the exit status
    is 0; the stored JSON carries the numbers of the run's summary.json and where they were measured. The same
    run measured again against an RMS target of 1e-6 misses it: exit status 1, ``passed`` false."""
    run, stored = tmp_path / "run", tmp_path / "hydrostatic.json"
    args = ["validate", "hydrostatic", "--spacing", "0.1", "--t-end", "0.12", "--threads", "1", "--out", str(run),
            "--json", str(stored)]
    monkeypatch.setattr(sys, "argv", ["/somewhere/bin/rbcsph", *args])  # as the rbcsph script is called
    done = CliRunner().invoke(app, args)
    assert done.exit_code == 0, (done.output, done.exception)
    result = json.loads(stored.read_text())
    summary = json.loads((run / "summary.json").read_text())
    rows = {row["quantity"].split(",")[0]: row for row in result["checks"]}
    rms = rows["RMS pressure error"]
    assert rms["value"] == summary["checks"]["pressure_error"]["all"]["rms_rel"]
    assert rms["met"] and rms["value"] <= 0.01
    assert rows["largest speed after 0.1 s"]["value"] < 0.01
    assert rows["floor probe"]["met"] is True
    assert result["passed"] is True and result["numbers"]["particles"] == 1000
    assert result["recipe"]["name"] == "rbcsph" and len(result["recipe"]["keys"]) == len(RECIPE_KEYS)
    assert result["machine"]["threads"] == 1 and result["command"] == shlex.join(["rbcsph", *args])

    missed = CliRunner().invoke(app, ["validate", "hydrostatic", "--from-run", str(run), "--rms-target", "1e-6",
                                      "--json", str(stored)])
    assert missed.exit_code == 1, (missed.output, missed.exception)
    again = json.loads(stored.read_text())
    assert again["passed"] is False and again["checks"][0]["value"] == rms["value"]
