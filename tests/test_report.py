"""``rbcsph report`` (:mod:`rbcsph.validation.report`): the README's and docs/validation.md's results tables are
what docs/results/*.json give, and a table or a JSON changed alone is found."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rbcsph.cli.main import app
from rbcsph.errors import InputError
from rbcsph.validation.report import load_results, report
from rbcsph.validation.results import check, format_value, store

ROOT = Path(__file__).resolve().parents[1]


def test_repository_tables_match_their_stored_results():
    """Every results block of README.md and docs/validation.md is what its docs/results/NAME.json gives: a table
    edited by hand, or a JSON changed without `rbcsph report`, fails here."""
    stale = report(ROOT, check_only=True)
    assert not any(stale.values()), f"run `rbcsph report`: {stale}"


def _tiny_repo(tmp_path: Path, value: float) -> Path:
    store(tmp_path / "docs/results/tiny.json", "tiny",
          [check("an error", value, "%", 2, "<= 1 %", value <= 0.01), check("a number", 3.14159, "m/s", 3)],
          passed=value <= 0.01, threads=1)
    (tmp_path / "README.md").write_text("# x\n<!-- results:summary -->\n<!-- /results -->\nend\n")
    (tmp_path / "docs/validation.md").write_text("# y\n<!-- results:tiny -->\nby hand\n<!-- /results -->\n")
    return tmp_path


def test_report_rebuilds_and_checks_a_synthetic_result(tmp_path):
    """A synthetic stored result: --check finds both tables out of date and exits 1; `rbcsph report` rebuilds
    them (the value in its unit, the target, the command and commit), then --check passes; changing the JSON's
    number, or the table's, makes --check fail again."""
    root = _tiny_repo(tmp_path, 0.0019)
    runner = CliRunner()
    assert runner.invoke(app, ["report", "--check", "--root", str(root)]).exit_code == 1
    assert runner.invoke(app, ["report", "--root", str(root)]).exit_code == 0
    assert runner.invoke(app, ["report", "--check", "--root", str(root)]).exit_code == 0
    table = (root / "docs/validation.md").read_text()
    assert "| an error | 0.19 % | <= 1 % | yes |" in table and "| a number | 3.142 m/s |  |  |" in table
    readme = (root / "README.md").read_text()
    assert "| tiny | an error | 0.19 % | <= 1 % | yes |" in readme and readme.endswith("<!-- /results -->\nend\n")
    assert "a number" not in readme  # no target: the README's table leaves it out

    path = root / "docs/results/tiny.json"
    result = json.loads(path.read_text())
    result["checks"][0]["value"] = 0.0021
    path.write_text(json.dumps(result))
    assert report(root, check_only=True) == {"README.md": ["summary"], "docs/validation.md": ["tiny"]}
    report(root)
    (root / "docs/validation.md").write_text(table.replace("0.19 %", "0.18 %"))
    assert report(root, check_only=True)["docs/validation.md"] == ["tiny"]


def test_a_block_without_its_result_and_a_misnamed_result_are_refused(tmp_path):
    """A block naming a validation with no stored result is refused and no file is written (the README's
    block, fine on its own, stays as it was); a JSON is named after its validation, with or without a suffix."""
    root = _tiny_repo(tmp_path, 0.0019)
    readme = (root / "README.md").read_text()
    (root / "docs/validation.md").write_text("<!-- results:nothing -->\n<!-- /results -->\n")
    with pytest.raises(InputError, match="no docs/results/nothing.json"):
        report(root)
    assert (root / "README.md").read_text() == readme
    (root / "docs/results/tiny.json").rename(root / "docs/results/tiny-second.json")
    assert list(load_results(root / "docs/results")) == ["tiny-second"]
    (root / "docs/results/tiny-second.json").rename(root / "docs/results/other.json")
    with pytest.raises(InputError, match="holds the result of 'tiny'"):
        load_results(root / "docs/results")


def test_format_value():
    assert format_value(check("q", 0.0019, "%", 2)) == "0.19 %"
    assert format_value(check("q", 2.8e-14, "m/s", 3)) == "2.8e-14 m/s"
    assert format_value(check("q", 45, "", 0)) == "45"
    assert format_value(check("q", None)) == "-"
