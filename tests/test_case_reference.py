"""``docs/case-files.md`` is generated from the models of ``rbcsph.config``: regenerating it in memory must
give the committed file (run ``python tools/gen_case_reference.py`` after changing a model or a case)."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _generator():
    spec = importlib.util.spec_from_file_location("gen_case_reference", ROOT / "tools" / "gen_case_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_case_reference_is_up_to_date():
    committed = (ROOT / "docs" / "case-files.md").read_text(encoding="utf-8")
    assert _generator().render() == committed, "docs/case-files.md is stale: run python tools/gen_case_reference.py"


def test_case_reference_lists_every_key():
    from rbcsph.config import Case

    text = (ROOT / "docs" / "case-files.md").read_text(encoding="utf-8")
    for name in Case.model_fields:
        assert f"`{name}" in text
    for key in ("solver.dt", "solver.artificial_pressure.delta_p", "fluid[i].spacing", "probes.pressure[i].point"):
        assert f"`{key}`" in text
