"""Case files: the built-in cases load and validate with the paper's particle counts, ``--set`` overrides
apply, every bad input is refused with a one-line InputError naming the key and the value, and
``case_to_toml`` gives back the same case.
"""

import tomllib

import pytest

from rbcsph.config.case_files import builtin_cases, case_from_dict, case_to_toml, load_case, particle_count
from rbcsph.cli.main import app
from rbcsph.config.models import DEFAULT_RECIPE, RECIPE_KEYS, RECIPES, Case, DeltaSPH, recipe_value, recipe_values
from rbcsph.errors import InputError
from rbcsph.solver.setup import lattice


def _particles(case: Case) -> int:
    return sum(len(lattice(block)) for block in case.fluid)


def test_builtin_cases_are_shipped():
    cases = builtin_cases()
    assert set(cases) >= {"hydrostatic", "dam-break", "dam-break-paper", "dam-break-modern", "dam-break-obstacle"}
    for name, path in cases.items():
        assert path.is_file() and path.suffix == ".toml"
        assert tomllib.loads(path.read_text())["name"] == name  # the file is named after its case


@pytest.mark.parametrize("name", sorted(builtin_cases()))
def test_builtin_case_loads_and_validates(name):
    case = load_case(name)
    assert case.name == name and case.description
    assert particle_count(case) == _particles(case)


def test_paper_particle_counts():
    """Paper 3.1: 25 particles per side = 15,625; paper 3.2: 20 x 40 x 40 = 32,000 at 5.70 mm."""
    hydro, dam = load_case("hydrostatic"), load_case("dam-break")
    assert _particles(hydro) == 15_625
    assert _particles(dam) == 32_000
    assert hydro.tank.open_top and not dam.tank.open_top
    assert hydro.solver.formulation == "modified" and dam.solver.formulation == "standard"
    assert dam.solver.dt == 1e-4 and dam.solver.t_end == 0.6 and dam.solver.shepard_every == 30


def test_paper_case_is_the_dam_break_with_the_papers_recipe():
    """dam-break-paper differs from dam-break only in the recipe key (and its name): the three departures
    from the paper (wall model, free-surface correction, tension limit) are the recipe "rbcsph", the paper's
    are the recipe "paper", and the wall recipes of rbcsph.solver.bench and the tools turn each case into the other."""
    from rbcsph.config.recipes import WALL_RECIPES, wall_recipe

    raw = {name: tomllib.loads(builtin_cases()[name].read_text()) for name in ("dam-break", "dam-break-paper")}
    for data in raw.values():
        for key in ("name", "description"):
            del data[key]
    assert raw["dam-break"]["solver"].pop("recipe") == "rbcsph"
    assert raw["dam-break-paper"]["solver"].pop("recipe") == "paper"
    assert raw["dam-break"] == raw["dam-break-paper"]
    paper, ours = load_case("dam-break-paper"), load_case("dam-break")
    assert (paper.solver.wall_model, paper.solver.kernel_correction, paper.solver.tension_limit) == \
        ("collisions", "off", None)
    assert recipe_values(ours.solver) == RECIPES["rbcsph"]
    assert recipe_values(paper.solver) == RECIPES["paper"]
    flat = {key: value for key, value in RECIPES["paper"].items() if "." not in key}
    diffusion = {key.split(".")[1]: value for key, value in RECIPES["paper"].items() if key.startswith("delta_sph.")}
    assert ours.solver.model_copy(update={"recipe": "paper", **flat, "delta_sph": DeltaSPH(**diffusion)}) == \
        paper.solver
    assert load_case("dam-break", WALL_RECIPES["collisions"]).solver == paper.solver
    assert load_case("dam-break", ["solver.recipe=paper"]).solver == paper.solver
    assert load_case("dam-break-paper", WALL_RECIPES["boundary-integral"]).solver == ours.solver
    assert paper.model_copy(update={"name": ours.name, "description": ours.description,
                                    "solver": ours.solver}) == ours
    with pytest.raises(InputError, match="ghosts.*choose from boundary-integral, collisions"):
        wall_recipe("ghosts")


#: Each built-in case: its recipe and the keys of the recipe its file overrides. Before solver.recipe existed
#: the files spelt the three keys; each resolves to the values it had then (checked against that version,
#: 86cd742, for the whole case: only the key solver.recipe is new), so its runs are unchanged, except
#: hydrostatic, which gained the recipe's tension limit (still water carries no tension: a run with it is
#: bit-identical to one without, measured at 10^3 in the standard form to 0.5 s).
BUILTIN_RECIPES = {
    "dam-break": ("rbcsph", {}),
    "dam-break-obstacle": ("rbcsph", {}),
    "spheric-test2": ("rbcsph", {}),
    "hydrostatic": ("rbcsph", {}),  # its tension limit is inactive on still water (a run is bit-identical)
    "dam-break-paper": ("paper", {}),
    # the paper's walls with a tension limit, the Molteni diffusion, the symplectic integrator and no
    # zero-pressure surface
    "dam-break-modern": ("paper", {"tension_limit": 1.0, "kernel": "wendland-c2", "h_factor": 1.3,
                                   "delta_sph.delta": 0.1, "integrator": "symplectic",
                                   "free_surface_zero_pressure": False}),
    "galilean-tank": ("rbcsph", {}),  # a translating tank: the wall integrals in the tank's frame
    "uniform-acceleration": ("rbcsph", {}),  # an accelerating tank: the wall integrals in the tank's frame
    "piston-wavemaker": ("rbcsph", {}),  # measured with both wall models (history.md, section 14)
    # the force on a moving box is the collisions' (docs/moving-walls.md)
    "towed-box": ("rbcsph", {"wall_model": "collisions"}),
    # a rotating plane meeting the floor: the wall integrals refuse it, the collisions take it
    "flap-wavemaker": ("rbcsph", {"wall_model": "collisions"}),
    "sloshing-decay": ("rbcsph", {}),
    "sloshing-forced": ("rbcsph", {}),
}


def test_every_builtin_case_has_its_recipe():
    assert set(BUILTIN_RECIPES) == set(builtin_cases())


@pytest.mark.parametrize("name", sorted(BUILTIN_RECIPES))
def test_builtin_case_resolves_to_its_recipe(name):
    """The recipe table against the case files: each resolves to its recipe's values but for the keys its
    file overrides, which are the only keys of the recipe it spells; the file shows every other one as a
    comment with its value and its recipe ("rbcsph case show NAME" prints them)."""
    import re

    recipe, overrides = BUILTIN_RECIPES[name]
    case = load_case(name)
    assert case.solver.recipe == recipe
    assert recipe_values(case.solver) == {**RECIPES[recipe], **overrides}
    assert set(case.solver.overridden) == set(overrides)
    text = builtin_cases()[name].read_text()
    solver = tomllib.loads(text)["solver"]
    spelt = {key for key in RECIPE_KEYS
             if ("." in key and key.split(".")[1] in solver.get(key.split(".")[0], {})) or key in solver}
    assert spelt == set(overrides)
    full = {key.split(".")[-1]: key for key in RECIPE_KEYS}  # a key of a sub-table is shown by its leaf
    shown = {full[m.group(1)]: (tomllib.loads(f"v = {m.group(2)}")["v"], m.group(3)) for m in
             re.finditer(r'^# (\w+) = (.+?)\s+# from recipe "([\w-]+)"', text, flags=re.MULTILINE)}
    assert set(shown) == set(case.solver.from_recipe)
    for key, (value, source) in shown.items():
        assert source == recipe and value == ("off" if recipe_value(case.solver, key) is None else
                                              recipe_value(case.solver, key)), key


def test_one_recipe_by_default():
    """A case that names no recipe, in a file, with --set or built in Python, runs this project's recipe;
    single keys override it; "off" unsets the recipe's tension limit; dumps, copies and respacing keep it."""
    from rbcsph.config.models import FluidBlock, Solver, Tank, with_spacing

    assert recipe_values(Solver()) == RECIPES[DEFAULT_RECIPE] == RECIPES["rbcsph"]
    assert Solver().from_recipe == RECIPE_KEYS and Solver().overridden == ()
    minimal = Case(name="minimal", tank=Tank(size=(0.4, 0.1, 0.3)),
                   fluid=(FluidBlock(lo=(0.0, 0.0, 0.0), hi=(0.1, 0.1, 0.2), spacing=0.02),))
    assert minimal.solver == Solver()
    data = minimal.model_dump()
    del data["solver"]
    assert case_from_dict(data) == minimal
    single = load_case("dam-break", ["solver.wall_model=collisions"]).solver
    assert (single.recipe, single.wall_model, single.kernel_correction, single.tension_limit) == \
        ("rbcsph", "collisions", RECIPES["rbcsph"]["kernel_correction"], 1.0)
    assert single.overridden == ("wall_model",)
    off = Solver(tension_limit="off")
    assert off.tension_limit is None and off.overridden == ("tension_limit",)
    assert Solver(recipe="paper", tension_limit="off") == Solver(recipe="paper")
    for solver in (Solver(), Solver(recipe="paper"), off, single):
        assert Solver.model_validate(solver.model_dump()) == solver
        assert Solver.model_validate(solver.model_dump(mode="json")) == solver
    assert with_spacing(load_case("dam-break-paper"), 0.0114).solver == load_case("dam-break-paper").solver
    assert minimal.model_copy(update={"name": "copy"}).solver.from_recipe == RECIPE_KEYS


def test_recipe_errors_name_the_recipe():
    message = _error(["solver.recipe=ours"])
    assert message.startswith('solver.recipe = "ours": must be one of \'rbcsph\', \'paper\'')
    assert ";" not in message  # only that error: the keys left to the recipe are not reported too
    # the Euler step asked for with this project's recipe, whose adaptive step needs the symplectic one
    message = _error(["solver.recipe=rbcsph", "solver.integrator=euler"], name="dam-break-paper")
    for text in ('solver.time_step = "adaptive" (from solver.recipe = "rbcsph")', "solver.integrator = 'euler'",
                 "(from --set solver.recipe=rbcsph)"):
        assert text in message, message
    assert "wall_model = 'boundary-integral' (from solver.recipe" in \
        _error(['solver.kernel_correction="walls"'])


def test_obstacle_case_geometry():
    case = load_case("dam-break-obstacle")
    (box,) = case.obstacles
    assert box.lo == (0.24, 0.09, 0.0) and box.hi == (0.28, 0.138, 0.05)
    assert case.probes.pressure[0].point == (0.24, 0.114, 0.025)
    assert (case.probes.gauges[0].x, case.probes.gauges[0].y) == (0.2, 0.114)
    assert _particles(case) == 4_000


def test_overrides_apply():
    case = load_case("dam-break", ["solver.dt=5e-5", "tank.open_top=true", "solver.kernel=quintic",
                                   "fluid[0].spacing=0.0114", "tank.size[0]=0.5",
                                   "solver.artificial_pressure.epsilon=0.2", 'description="a b"'])
    assert case.solver.dt == 5e-5 and case.tank.open_top and case.solver.kernel == "quintic"
    assert case.fluid[0].spacing == 0.0114 and case.tank.size == (0.5, 0.228, 0.44)
    assert case.solver.artificial_pressure.epsilon == 0.2 and case.description == "a b"
    # a table that the file does not have is created; later overrides win
    case = load_case("dam-break-modern", ["solver.delta_sph.delta=0.2", "solver.delta_sph.delta=0.3"])
    assert case.solver.delta_sph.delta == 0.3


def test_case_from_a_file(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(builtin_cases()["dam-break"].read_text().replace('name = "dam-break"', "")
                    .replace("t_end = 0.6", "t_end = 0.3"))
    case = load_case(path)
    assert case.name == "mine" and case.solver.t_end == 0.3


def test_case_to_toml_round_trip(tmp_path):
    for name in builtin_cases():
        case = load_case(name, ["solver.c0=30"])
        text = case_to_toml(case)
        assert Case.model_validate(tomllib.loads(text)) == case
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        assert load_case(path) == case


# -- bad input: one line, naming the key and the value ---------------------------------------------------
def _error(overrides, name="dam-break") -> str:
    with pytest.raises(InputError) as info:
        load_case(name, overrides)
    message = str(info.value)
    assert "\n" not in message
    return message


@pytest.mark.parametrize("override, expected", [
    ("solver.dtt=1", ["solver.dtt", "did you mean 'dt'"]),                        # unknown key
    ("solverr.dt=1", ["solverr", "did you mean 'solver'"]),
    ("solver.dt=abc", ["solver.dt", '"abc"', "must be a number"]),                  # wrong type
    ("solver.shepard_every=1.5", ["solver.shepard_every", "1.5", "integer"]),
    ("tank.open_top=maybe", ["tank.open_top", '"maybe"', "true or false"]),
    ("solver.kernel=quintc", ["solver.kernel", '"quintc"', "did you mean 'quintic'"]),
    ("solver.dt=-1", ["solver.dt = -1", "must be > 0"]),                           # out of range
    ("fluid[0].spacing=-0.01", ["fluid[0].spacing = -0.01", "must be > 0"]),        # negative length
    ("tank.size[1]=-0.2", ["tank.size[1] = -0.2", "> 0"]),
    ("tank.size=[1, 1]", ["tank.size = [1, 1]", "3 items"]),
    ("fluid[0].hi[0]=0.5", ["fluid[0].hi[0] = 0.5", "outside the tank", "0.42"]),   # block outside the tank
    ("obstacles=[{lo = [0.05, 0.0, 0.0], hi = [0.2, 0.1, 0.1]}]",                  # block overlaps obstacle
     ["fluid[0]", "overlaps obstacles[0]", "[0.05, 0.0, 0.0]"]),
    ("obstacles=[{lo = [0.3, 0.0, 0.0], hi = [0.5, 0.1, 0.1]}]", ["obstacles[0].hi[0] = 0.5", "outside the tank"]),
    (["solver.time_step=fixed", "solver.dt=0.01"], ["solver.dt = 0.01", "stability limit"]),  # above the limit
    ("solver.t_end=inf", ["solver.t_end = inf", "finite"]),
    ("solver.radius=0.01", ["fluid[0]", "radius 0.01"]),
    ("probes.gauges=[{name = 'g', x = 0.5, y = 0.1}]", ["probes.gauges[0].x = 0.5", "outside the tank"]),
])
def test_bad_values_name_key_and_value(override, expected):
    message = _error(override if isinstance(override, list) else [override])
    for text in expected:
        assert text in message, (text, message)


def test_pressure_probe_inside_obstacle_is_refused():
    message = _error(["probes.pressure[0].point=[0.26, 0.114, 0.025]"], name="dam-break-obstacle")
    assert "probes.pressure[0].point" in message and "inside obstacles[0]" in message


@pytest.mark.parametrize("override, expected", [
    ("solver.dt", "bad override 'solver.dt'"),             # no '='
    ("=1", "bad override '=1'"),                           # no key
    ("solver..dt=1", "bad override 'solver..dt=1'"),       # empty segment
    ("solver.dt[0]=1", "'solver.dt' is not an array"),
    ("solver.dt.x=1", "'solver.dt' is not a table"),
    ("fluid[2].spacing=0.01", "'fluid[2]' does not exist"),
])
def test_bad_override_syntax(override, expected):
    assert expected in _error([override])


def test_errors_in_files(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[tank]\nsize = [1, 1, 1\n')
    with pytest.raises(InputError, match=r"bad\.toml: line \d+"):
        load_case(bad)
    unknown = tmp_path / "unknown.toml"
    unknown.write_text(builtin_cases()["hydrostatic"].read_text().replace("[solver]\n", "[solver]\nsteps = 3\n"))
    with pytest.raises(InputError, match=r"unknown key 'solver.steps'.*\(in unknown.toml\)"):
        load_case(unknown)
    with pytest.raises(InputError, match="did you mean 'dam-break'"):
        load_case("dam-brake")


def test_missing_key_and_overlapping_blocks():
    data = tomllib.loads(builtin_cases()["hydrostatic"].read_text())
    del data["tank"]["size"]
    with pytest.raises(InputError, match=r"missing key 'tank\.size'"):
        case_from_dict(data)
    data = tomllib.loads(builtin_cases()["hydrostatic"].read_text())
    data["fluid"].append({"lo": [0.5, 0.5, 0.5], "hi": [0.9, 0.9, 0.9], "spacing": 0.04})
    with pytest.raises(InputError, match=r"fluid\[1\].*overlaps fluid\[0\]"):
        case_from_dict(data)


# -- command line -----------------------------------------------------------------------------------------
def test_cli_cases_and_show(tmp_path):
    from typer.testing import CliRunner

    runner = CliRunner()
    listing = runner.invoke(app, ["cases"], terminal_width=160)
    assert listing.exit_code == 0, listing.output
    assert "dam-break-obstacle" in listing.output and "15,625" in listing.output
    shown = runner.invoke(app, ["case", "show", "dam-break"])
    assert shown.exit_code == 0 and shown.stdout == builtin_cases()["dam-break"].read_text()
    missing = runner.invoke(app, ["case", "show", "dam-brek"])
    assert missing.exit_code == 2 and "did you mean 'dam-break'" in missing.stderr
    bad = runner.invoke(app, ["case", "show", "dam-break", "--set", "solver.dt=-1"])
    assert bad.exit_code == 2 and bad.stderr.startswith("error: solver.dt = -1")
    resolved = runner.invoke(app, ["case", "show", "hydrostatic", "--set", "solver.kernel=quintic"])
    assert tomllib.loads(resolved.stdout)["solver"]["kernel"] == "quintic"


# -- strict types: no coercion between booleans, strings and numbers (issue 11) -----------------------------
# each: (TOML key in the dam-break file, the line as written there, the bad value, what the message says)
STRICT_IN_FILES = [
    ("[solver]", "cf = 0.0", "cf = true", ["solver.cf = true", "must be a number, not true/false"]),
    ("[solver]", "shepard_every = 30", "shepard_every = true", ["solver.shepard_every = true", "integer"]),
    ("[solver.artificial_pressure]", "n = 4.0", "n = true", ["solver.artificial_pressure.n = true", "number"]),
    ("[solver.artificial_pressure]", "n = 4.0", 'n = "1e-4"', ['solver.artificial_pressure.n = "1e-4"',
                                                               "not a string"]),
    ("[probes]", "every = 0.005", 'every = "1e-4"', ['probes.every = "1e-4"', "must be a number"]),
    ("[solver]", "dt = 1.0e-4", 'dt = "1e-4"', ['solver.dt = "1e-4"', "must be a number"]),
    ("[tank]", "open_top = false", "open_top = 0", ["tank.open_top = 0", "true or false"]),
    ("[tank]", "open_top = false", 'open_top = "false"', ['tank.open_top = "false"', "true or false"]),
    ("[solver]", "shepard_every = 30", "shepard_every = 30.0", ["solver.shepard_every = 30.0", "integer"]),
    ("[[fluid]]", "spacing = 0.0057", "spacing = false", ["fluid[0].spacing = false", "number"]),
    ("[tank]", "size = [0.420, 0.228, 0.440]", 'size = [0.420, "0.228", 0.440]', ['tank.size[1] = "0.228"',
                                                                                   "number"]),
    ("[solver]", "dt = 1.0e-4", "dt = nan", ["solver.dt = nan", "finite"]),
    ("[physics]", "gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, -inf]", ["physics.gravity[2] = -inf",
                                                                               "finite"]),
]


def _dam_break_with(line: str, replacement: str) -> str:
    text = builtin_cases()["dam-break"].read_text()
    assert sum(1 for row in text.splitlines() if row.split("#")[0].strip() == line) == 1, line
    return "\n".join(replacement if row.split("#")[0].strip() == line else row for row in text.splitlines())


@pytest.mark.parametrize("table, line, bad, expected", STRICT_IN_FILES)
def test_files_are_strictly_typed(tmp_path, table, line, bad, expected):
    path = tmp_path / "strict.toml"
    path.write_text(_dam_break_with(line, bad))
    with pytest.raises(InputError) as info:
        load_case(path)
    message = str(info.value)
    assert "\n" not in message and "strict.toml" in message
    for text in expected:
        assert text in message, (text, message)


@pytest.mark.parametrize("override, expected", [
    ("solver.cf=true", "solver.cf = true: must be a number, not true/false"),
    ('solver.dt="1e-4"', 'solver.dt = "1e-4": must be a number, not a string'),
    ("solver.variable_h=1", "solver.variable_h = 1: must be true or false"),
    ('solver.variable_h="true"', 'solver.variable_h = "true": must be true or false'),
    ("name=3", "name = 3: must be a string"),
    ("solver.max_collision_passes=1e3", "solver.max_collision_passes = 1000.0: must be an integer"),
    ("solver.c0=-inf", "solver.c0 = -inf: must be a finite number"),
    ("solver.artificial_pressure.delta_p=nan", "solver.artificial_pressure.delta_p = nan: must be a finite"),
])
def test_overrides_are_strictly_typed(override, expected):
    assert expected in _error([override])


def test_an_integer_is_a_number():
    """A TOML integer for a float key is the same number (dt = 1 is dt = 1.0): accepted, stored as a float."""
    case = load_case("dam-break", ["physics.rho0=998", "tank.size=[1, 1, 1]"])
    assert case.physics.rho0 == 998.0 and isinstance(case.physics.rho0, float)
    assert case.tank.size == (1.0, 1.0, 1.0) and all(isinstance(x, float) for x in case.tank.size)


def test_python_api_is_strict(tmp_path):
    """Building a case in Python gets the same strict types; rbcsph.run validates a built Case, refusing it
    before it writes anything; load_case(spacing=) refuses what --spacing refuses."""
    import pydantic

    import rbcsph
    from rbcsph.config.models import ArtificialPressure, FluidBlock, Solver, Tank

    for build in (lambda: Solver(cf=True), lambda: Solver(dt="1e-4"), lambda: Solver(shepard_every=True),
                  lambda: ArtificialPressure(n=True), lambda: Tank(size=(1.0, 1.0, float("nan"))),
                  lambda: Tank(size=(1.0, 1.0, 1.0), open_top=1)):
        with pytest.raises(pydantic.ValidationError):
            build()
    assert Solver(dt=1, t_end=2).dt == 1.0
    outside = Case(name="outside", tank=Tank(size=(0.4, 0.1, 0.3)),
                   fluid=(FluidBlock(lo=(0.0, 0.0, 0.0), hi=(0.5, 0.1, 0.2), spacing=0.02),))
    out = tmp_path / "never"
    with pytest.raises(InputError, match=r"fluid\[0\]\.hi\[0\] = 0.5 is outside the tank"):
        rbcsph.run(outside, out)
    assert not out.exists()
    for spacing in (True, float("inf"), float("nan"), -0.01, "0.01"):
        with pytest.raises(InputError, match="spacing = .*: must be a finite number > 0"):
            rbcsph.load_case("dam-break", spacing=spacing)


# -- accepted-then-ignored combinations are refused (issue 11) ----------------------------------------------
@pytest.mark.parametrize("overrides, expected", [
    (["fluid=[{lo = [0, 0, 0], hi = [0.1, 0.2, 0.2], spacing = 0.01}, "
      "{lo = [0.2, 0, 0], hi = [0.3, 0.2, 0.2], spacing = 0.02}]"],
     ["fluid[1].spacing = 0.02 differs from fluid[0].spacing = 0.01", "same spacing"]),
    (['solver.formulation="modified"'],  # dam-break.toml says enabled = true
     ["solver.artificial_pressure.enabled = true", '"modified"', "enabled = false"]),
    (['solver.formulation="modified"', "solver.artificial_pressure.enabled=false", "physics.gravity=[1, 0, -9.81]"],
     ["physics.gravity = [1.0, 0.0, -9.81]", "along -z"]),
    (['solver.pressure_gradient="difference"', 'solver.kernel_correction="off"'],
     ['solver.pressure_gradient = "difference"', "kernel_correction"]),
    (['solver.kernel_correction="free-surface"', "solver.free_surface_zero_pressure=false"],
     ['solver.kernel_correction = "free-surface"', "free_surface_zero_pressure = false"]),
    (['solver.kernel_correction="walls"'], ["kernel_correction = 'walls'", "'free-surface'"]),
    (["solver.artificial_pressure.enabled=false", "solver.artificial_pressure.delta_p=0.01"],
     ["solver.artificial_pressure.delta_p = 0.01", "enabled = false"]),
])
def test_ignored_combinations_are_refused(overrides, expected):
    message = _error(overrides)
    for text in expected:
        assert text in message, (text, message)


def test_artificial_pressure_follows_the_formulation():
    """Unset, artificial pressure is off in the modified form (which has none) and on in the standard form:
    hydrostatic.toml leaves it unset, so '--formulation standard' applies it; the allowed combinations load."""
    hydro = load_case("hydrostatic")
    assert hydro.solver.formulation == "modified" and not hydro.solver.artificial_pressure.enabled
    assert load_case("hydrostatic", ['solver.formulation="standard"']).solver.artificial_pressure.enabled
    load_case("dam-break", ['solver.pressure_gradient="difference"', 'solver.kernel_correction="walls"',
                            'solver.wall_model="collisions"'])
    load_case("dam-break", ['solver.formulation="modified"', "solver.artificial_pressure.enabled=false"])
    load_case("dam-break", ["solver.artificial_pressure.delta_p=0.005"])


def test_particles_that_cannot_fit_are_refused_at_once():
    """A spacing whose particles exceed the int32 neighbour indices or a lower bound of the machine's memory
    is refused before any array is made (so in well under a second, not after filling the memory)."""
    import time

    from rbcsph.config.checks import MIN_BYTES_PER_PAIR, MIN_BYTES_PER_PARTICLE, machine_memory

    for spacing in (1e-6, 1e-300):
        start = time.perf_counter()
        message = _error([f"fluid[0].spacing={spacing!r}"])
        assert time.perf_counter() - start < 1.0
        assert f"fluid[0].spacing = {spacing:g}" in message and "larger spacing" in message
    memory = machine_memory()
    if memory is None:
        pytest.skip("this system does not report its memory")
    # a spacing whose lower bound of memory is twice the machine's (and below the int32 bound when it can be)
    per_particle = MIN_BYTES_PER_PARTICLE + MIN_BYTES_PER_PAIR * 4.0 / 3.0 * 3.141592653589793 * 2.4 ** 3
    particles = 2.0 * memory / per_particle
    spacing = (0.114 * 0.228 * 0.228 / particles) ** (1.0 / 3.0)
    message = _error([f"fluid[0].spacing={spacing!r}"])
    assert ("GiB of memory" in message) or (particles > 2 ** 31 - 1 and "can index" in message), message


# -- combinations measured to fail: allowed, with one warning line saying what was measured (issue 15) -------
MEASURED_TO_FAIL = [
    ("dam-break", ["solver.tension_limit=off", "solver.kernel_correction=off"],
     ['solver.wall_model = "boundary-integral" (from solver.recipe = "rbcsph") with no solver.tension_limit',
      'kernel_correction = "off"', "blew up on a splash off the far wall (t = 0.431 s at 11.4 mm",
      "docs/formulation.md"]),
    ("dam-break-paper", ["solver.wall_model=boundary-integral"], ["with no solver.tension_limit", "0.431 s"]),
    ("dam-break-paper", ['solver.kernel_correction="walls"'],
     ['solver.kernel_correction = "walls" with solver.wall_model = "collisions" (from solver.recipe = "paper")',
      "measured at 11.4 mm", "18 m/s at t = 0.46 s", "docs/formulation.md"]),
]


def _warnings_of(name, overrides):
    import warnings

    from rbcsph.errors import CaseWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        case = load_case(name, overrides)
    return case, [str(w.message) for w in caught if issubclass(w.category, CaseWarning)]


@pytest.mark.parametrize("name, overrides, expected", MEASURED_TO_FAIL)
def test_a_combination_measured_to_fail_runs_with_one_warning(name, overrides, expected):
    case, lines = _warnings_of(name, overrides)
    assert len(lines) == 1 and "\n" not in lines[0], lines
    for text in expected:
        assert text in lines[0], (text, lines[0])


@pytest.mark.parametrize("name, overrides", [
    *[(name, []) for name in sorted(builtin_cases())],
    ("hydrostatic", ["solver.formulation=standard"]),          # no tension limit, but not a dam break
    ("dam-break-obstacle", ["solver.tension_limit=off", "solver.kernel_correction=off"]),  # not measured there
    # with the held surface and its free-surface correction it ran to 0.6 s (11.4 mm)
    ("dam-break", ["solver.tension_limit=off", "solver.free_surface_zero_pressure=true",
                   "solver.kernel_correction=free-surface"]),
    ("dam-break-paper", ['solver.kernel_correction="all"']),   # not measured
    ("dam-break-paper", ['solver.kernel_correction="walls"', 'solver.pressure_gradient="difference"']),
])
def test_no_warning_where_nothing_was_measured_to_fail(name, overrides):
    assert _warnings_of(name, overrides)[1] == []


def test_command_line_prints_a_warning_as_one_line(tmp_path):
    """rbcsph case show and rbcsph run print the warning on one line of stderr and go on; summary.json
    records it, with every resolved key and where the keys of the recipe came from."""
    import json

    from typer.testing import CliRunner

    runner = CliRunner()
    for _ in range(2):  # every time, not once per process
        shown = runner.invoke(app, ["case", "show", "dam-break", "--set", "solver.tension_limit=off", "--set",
                                    "solver.kernel_correction=off"])
        assert shown.exit_code == 0, shown.output
        assert shown.stderr.startswith("warning: solver.wall_model") and shown.stderr.count("\n") == 1
        assert 'tension_limit = "off"  # overrides recipe "rbcsph": 1.0' in shown.stdout
    out = tmp_path / "run"
    done = runner.invoke(app, ["run", "dam-break", "--spacing", "0.0228", "--t-end", "0.0004", "--set",
                               "solver.tension_limit=off", "--set", "solver.kernel_correction=off", "--no-figures",
                               "--quiet", "--out", str(out)])
    assert done.exit_code == 0, (done.output, done.exception)
    assert done.stderr.startswith("warning: ") and done.stderr.count("\n") == 1, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["warnings"] == [done.stderr[len("warning: "):].strip()]
    assert summary["inputs"]["solver"]["recipe"] == "rbcsph"
    assert summary["inputs"]["solver"]["wall_model"] == "boundary-integral"
    assert summary["recipe"] == {"name": "rbcsph", "keys": {
        "solver.wall_model": {"value": "boundary-integral", "from": 'recipe "rbcsph"'},
        "solver.wall_gradient": {"value": "lattice", "from": 'recipe "rbcsph"'},
        "solver.wall_moment": {"value": "lattice", "from": 'recipe "rbcsph"'},
        "solver.gradient_normalisation": {"value": "lattice", "from": 'recipe "rbcsph"'},
        "solver.kernel_correction": {"value": "off", "from": 'recipe "rbcsph"'},
        "solver.tension_limit": {"value": None, "from": "case", "recipe_value": 1.0},
        "solver.kernel": {"value": "wendland-c2", "from": 'recipe "rbcsph"'},
        "solver.h_factor": {"value": 1.4, "from": 'recipe "rbcsph"'},
        **{f"solver.{key}": {"value": RECIPES["rbcsph"][key], "from": 'recipe "rbcsph"'}
           for key in ("delta_sph.form", "delta_sph.delta", "scheme", "free_surface_zero_pressure",
                       "shifting.enabled", "integrator", "time_step")}}}


def test_show_resolved_prints_every_key_and_its_recipe():
    from typer.testing import CliRunner

    shown = CliRunner().invoke(app, ["case", "show", "dam-break-modern", "--resolved"])
    assert shown.exit_code == 0 and shown.stderr == "", shown.output
    lines = shown.stdout.splitlines()
    assert '# wall_model = "collisions"  # from recipe "paper"' in lines
    assert '# kernel_correction = "off"  # from recipe "paper"' in lines
    assert 'tension_limit = 1.0  # overrides recipe "paper": "off"' in lines
    assert Case.model_validate(tomllib.loads(shown.stdout)) == load_case("dam-break-modern")
    # edited to the other recipe, the file follows it but for the key it overrides
    mine = Case.model_validate(tomllib.loads(shown.stdout.replace('recipe = "paper"', 'recipe = "rbcsph"')))
    assert (mine.solver.wall_model, mine.solver.scheme, mine.solver.time_step, mine.solver.tension_limit) == \
        ("boundary-integral", "riemann", "adaptive", 1.0)


def test_resume_compares_the_resolved_values_not_the_recipe_name(tmp_path):
    """A run stored before solver.recipe existed (the three keys spelt, no recipe) resumes with the case
    that now names the paper's recipe: the values are the same; a changed value is still refused."""
    from rbcsph.solver.runner import check_resume_case

    paper = load_case("dam-break-paper")
    old = paper.model_dump(mode="json")
    del old["solver"]["recipe"]  # as a snapshots.h5 of 86cd742 stores it: every key, no recipe
    stored = Case.model_validate(old)
    assert stored.solver.recipe == "rbcsph" and stored.solver.wall_model == "collisions"
    check_resume_case(paper, stored, tmp_path)
    # the first key that differs, in sorted order (the recipes differ in the diffusion's form too)
    with pytest.raises(InputError, match="made with solver.delta_sph.form = 'molteni', not 'fourtakas'"):
        check_resume_case(paper.model_copy(update={"solver": load_case("dam-break").solver}), stored, tmp_path)


def test_a_run_longer_than_any_is_refused_before_it_starts(tmp_path):
    import rbcsph

    out = tmp_path / "never"
    with pytest.raises(InputError, match=r"^t_end = 1e\+308 s is inf steps of solver.dt = 0.0001 s"):
        rbcsph.run(load_case("dam-break-obstacle"), out, t_end=1e308)
    assert not out.exists()
