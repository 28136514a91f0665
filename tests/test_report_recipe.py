"""The report marks a stored result measured with an earlier version of its recipe (rbcsph.validation.report)."""

from rbcsph.config.recipes import RECIPES
from rbcsph.validation.report import earlier_recipe, recipe_words


def _result(keys):
    return {"recipe": {"name": "rbcsph", "keys": keys}}


def test_a_result_of_todays_recipe_is_not_marked():
    result = _result(dict(RECIPES["rbcsph"]))
    assert not earlier_recipe(result)
    assert recipe_words(result) == 'recipe "rbcsph"'


def test_a_result_of_an_earlier_recipe_is_marked():
    changed = {**RECIPES["rbcsph"], "scheme": "something else"}
    assert earlier_recipe(_result(changed))
    missing = {k: v for k, v in RECIPES["rbcsph"].items() if k != "scheme"}  # stored before the key existed
    assert earlier_recipe(_result(missing))
    assert "not re-measured" in recipe_words(_result(missing))
    assert not earlier_recipe({"recipe": None})


def test_a_case_that_overrides_recipe_keys_is_compared_with_itself():
    """flap-wavemaker overrides recipe keys (the paper's walls): its result of today's code is not marked,
    one stored before a key of its recipe changed is."""
    from rbcsph.config.case_files import load_case
    from rbcsph.config.recipes import recipe_values

    keys = recipe_values(load_case("flap-wavemaker").solver)
    assert keys != dict(RECIPES["rbcsph"])
    assert not earlier_recipe({"case": "flap-wavemaker", "recipe": {"name": "rbcsph", "keys": keys}})
    assert earlier_recipe({"case": "flap-wavemaker", "recipe": {"name": "rbcsph", "keys": {**keys, "scheme": "x"}}})
