"""``docs/case-files.md`` is generated from the models of ``rbcsph.config.models``: regenerating it in memory must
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
    from rbcsph.config.models import Case

    text = (ROOT / "docs" / "case-files.md").read_text(encoding="utf-8")
    for name in Case.model_fields:
        assert f"`{name}" in text
    for key in ("solver.dt", "solver.artificial_pressure.delta_p", "fluid[i].spacing", "probes.pressure[i].point"):
        assert f"`{key}`" in text


def test_case_reference_documents_the_recipes():
    """The recipe key, its table and that the three keys default to it (so a minimal case, docs and code
    agree: a case that leaves them out runs this project's recipe)."""
    from rbcsph.config.models import DEFAULT_RECIPE, RECIPE_KEYS, RECIPES

    text = (ROOT / "docs" / "case-files.md").read_text(encoding="utf-8")
    assert "`solver.recipe`" in text and "## Recipes" in text and "examples/minimal_case.toml" in text
    for key in RECIPE_KEYS:
        row = next(line for line in text.splitlines() if line.startswith(f"| `solver.{key}` |"))
        assert "from `solver.recipe`" in row, row
    assert f'| `"{DEFAULT_RECIPE}"` (default) |' in text and all(f'| `"{name}"`' in text for name in RECIPES)
