"""Case files: the built-in cases load and validate with the paper's particle counts, ``--set`` overrides
apply, every bad input is refused with a one-line InputError naming the key and the value, and
``case_to_toml`` gives back the same case.
"""

import tomllib

import pytest

from rbcsph.case_files import builtin_cases, case_from_dict, case_to_toml, load_case, particle_count
from rbcsph.cli.main import app
from rbcsph.config import Case
from rbcsph.errors import InputError
from rbcsph.setup import lattice


def _particles(case: Case) -> int:
    return sum(len(lattice(block)) for block in case.fluid)


def test_builtin_cases_are_shipped():
    cases = builtin_cases()
    assert set(cases) >= {"hydrostatic", "dam-break", "dam-break-modern", "dam-break-obstacle"}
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
    ("solver.dt=0.01", ["solver.dt = 0.01", "stability limit"]),                   # dt above the limit
    ("solver.t_end=inf", ["solver.t_end = inf", "finite"]),
    ("solver.radius=0.01", ["fluid[0]", "radius 0.01"]),
    ("probes.gauges=[{name = 'g', x = 0.5, y = 0.1}]", ["probes.gauges[0].x = 0.5", "outside the tank"]),
])
def test_bad_values_name_key_and_value(override, expected):
    message = _error([override])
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
