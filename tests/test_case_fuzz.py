"""Case-file fuzz: malformed case files generated from every built-in case, each decided in one line.

From each built-in case file the test makes, deterministically (a fixed seed):

- *wrong types*: every scalar key and array item given a value of another kind (a flag for a number, a
  number in quotes, a number for a flag or a name, an array for a scalar, a fraction for an integer);
- *non-finite*: NaN, +inf and -inf for every float;
- *deleted keys*: every key removed in turn (a required one must be named as missing; an optional one
  takes its default, which the test checks, and nothing else changes);
- *unknown keys*: a made-up key and a misspelt known key in every table;
- *broken TOML*: an unclosed array, a key without a value, a value without a key, a duplicated key and
  table, an unterminated string, a bad table header, bytes that are not UTF-8;
- *impossible geometry*: a fluid block reaching outside the tank, inside an obstacle or too close to one,
  a block with hi < lo, a tank of zero size, a plane through the fluid (random normals), a plane with a
  zero normal, a spacing whose particles could not fit in this machine's memory, a gauge outside the tank,
  a time step above the stability limit (with the fixed step: the adaptive one stays within it);
- *wrong overrides*: the same wrong kinds of value given as ``--set KEY=VALUE``;
- *extremes*: every time and physics key at values that cannot run (intervals, t_end and the settling of
  more than 1e9 steps, up to 1e308 s whose step count overflows; a dt of 1e-300 s; rho0 where rho^2 leaves
  the floating-point range; gamma 1e300; c0 below the flow's speed; delta_p outside the kernel support; g,
  nu and c0 too large for any time step (g and nu: of the fixed step)), each refused in one line naming the
  key and the value, and at values that run but are far from any fluid (rho0 = 1e-12, 1e30 kg/m^3), accepted with one warning.

Each is decided by :func:`rbcsph.config.case_files.load_case`, the code ``rbcsph run`` calls before it writes
anything: every one must be refused with a one-line :class:`InputError` naming the key (or the line of the
TOML error), or, where the mutation is in fact valid (an integer for a float, an optional key deleted, a
plane clear of the fluid), accepted with the value the mutation implies; any other exception fails the
test (a traceback), and each decision must take under 5 s. A few of each kind are then run through the
real command line (``rbcsph run FILE --out DIR``): exit status 2, one line on stderr, and no output
directory.
"""

from __future__ import annotations

import copy
import math
import random
import time
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import pytest
import tomli_w
from pydantic import BaseModel
from typer.testing import CliRunner

from rbcsph.config import models as config
from rbcsph.config.case_files import builtin_cases, case_from_dict, load_case
from rbcsph.cli.main import app
from rbcsph.errors import CaseWarning, InputError

SEED = 11
DECIDE_S = 5.0
CASES = sorted(builtin_cases())


@dataclass
class Mutation:
    """One malformed (or, if ``accept`` is set, valid) case: a file text or bytes, plus overrides."""

    case: str
    kind: str
    label: str
    text: str | bytes
    overrides: tuple[str, ...] = ()
    refuse: tuple[str, ...] = ()        # substrings the one-line message must hold (any of each tuple item)
    accept: Callable[[config.Case], None] | None = None  # assertions on the loaded case, if valid
    warns: tuple[str, ...] = ()         # substrings of the one warning a valid case must give (else none)
    ident: str = field(default="")
    warned: list[str] = field(default_factory=list)  # the warnings it gave (set by _decide)


# --------------------------------------------------------------------------------------------------
# Walking the case data alongside the models
# --------------------------------------------------------------------------------------------------
def _dotted(loc) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _model_field(loc):
    """The pydantic field of the key at ``loc`` (list indices skipped), or None for an array item."""
    model = config.Case
    fld = None
    for part in loc:
        if isinstance(part, int):
            continue
        fld = model.model_fields[part]
        sub = _item_model(fld.annotation)
        if sub is not None:
            model = sub
    return fld


def _item_model(annotation):
    import typing
    args = [a for a in typing.get_args(annotation) if a is not type(None)] or [annotation]
    for a in args:
        inner = typing.get_args(a)
        cand = inner[0] if typing.get_origin(a) is tuple and len(inner) == 2 and inner[1] is Ellipsis else a
        if isinstance(cand, type) and issubclass(cand, BaseModel):
            return cand
    return None


def _leaves(data, loc=()):
    """(loc, value) of every scalar of the data, array items included."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _leaves(v, loc + (k,))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from _leaves(v, loc + (i,))
    else:
        yield loc, data


def _keys(data, loc=()):
    """loc of every key of every table (the tables of arrays of tables included)."""
    if isinstance(data, dict):
        for k, v in data.items():
            yield loc + (k,)
            yield from _keys(v, loc + (k,))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            if isinstance(v, dict):
                yield from _keys(v, loc + (i,))


def _tables(data, loc=()):
    if isinstance(data, dict):
        yield loc, data
        for k, v in data.items():
            yield from _tables(v, loc + (k,))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from _tables(v, loc + (i,))


def _set(data, loc, value):
    node = data
    for part in loc[:-1]:
        node = node[part]
    node[loc[-1]] = value


def _get(obj, loc):
    for part in loc:
        obj = obj[part] if isinstance(part, int) else getattr(obj, part)
    return obj


def _toml(data) -> str:
    return tomli_w.dumps(data)


# --------------------------------------------------------------------------------------------------
# The mutations
# --------------------------------------------------------------------------------------------------
def _wrong_values(value, fld=None):
    """(label, wrong value, rule words) for a scalar of the kind of ``value`` (of the field ``fld``)."""
    word = (fld.json_schema_extra or {}).get("or_string") if fld is not None else None
    if word is not None:  # a number or one word (solver.tension_limit = "off")
        return [("bool", True, "must be a number"), ("str", word + "x", f'must be a number or "{word}"')]
    if isinstance(value, bool):
        return [("int", int(value), "true or false"), ("str", "true" if value else "false", "true or false")]
    if isinstance(value, int):
        return [("bool", True, "integer"), ("float", value + 0.5, "integer"), ("str", str(value), "integer")]
    if isinstance(value, float):
        return [("bool", False, "must be a number"), ("str", repr(value), "must be a number"),
                ("array", [value], "must be a number")]
    if isinstance(value, str):
        return [("int", 7, ("must be a string", "must be one of")),
                ("bool", True, ("must be a string", "must be one of"))]
    return []


def _generate(name: str, rng: random.Random) -> list[Mutation]:
    text = builtin_cases()[name].read_text()
    data = tomllib.loads(text)
    original = load_case(name)
    out: list[Mutation] = []

    def add(kind, label, mutated, refuse=(), accept=None, overrides=(), warns=()):
        body = mutated if isinstance(mutated, (str, bytes)) else _toml(mutated)
        refuse = tuple(r if isinstance(r, tuple) else (r,) for r in refuse)
        out.append(Mutation(name, kind, label, body, tuple(overrides), refuse, accept, tuple(warns)))

    # wrong types and non-finite numbers, at every scalar
    for loc, value in _leaves(data):
        path = _dotted(loc)
        for label, bad, rule in _wrong_values(value, _model_field(loc)):
            d = copy.deepcopy(data)
            _set(d, loc, bad)
            add("wrong type", f"{path} as {label}", d, refuse=(f"{path} = ", rule))
        if isinstance(value, float):
            for bad, shown in ((math.nan, "nan"), (math.inf, "inf"), (-math.inf, "-inf")):
                d = copy.deepcopy(data)
                _set(d, loc, bad)
                add("non-finite", f"{path} = {shown}", d, refuse=(f"{path} = {shown}", "finite"))
        if isinstance(value, float) and value == int(value) and not isinstance(value, bool):
            d = copy.deepcopy(data)
            _set(d, loc, int(value))

            def same(case, loc=loc, value=value):
                got = _get(case, loc)
                assert got == value and isinstance(got, float)
                assert case == original
            add("integer for a float (valid)", f"{path} = {int(value)}", d, accept=same)

    # every key deleted
    for loc in _keys(data):
        d = copy.deepcopy(data)
        node = d
        for part in loc[:-1]:
            node = node[part]
        del node[loc[-1]]
        path = _dotted(loc)
        fld = _model_field(loc)
        if loc == ("name",):  # a file without a name is named after the file
            add("deleted key (valid)", "name deleted", d,
                accept=lambda case: (case.name == "mutant" and case.model_copy(update={"name": original.name})
                                     == original) or pytest.fail(f"name {case.name!r}"))
        elif loc in (("solver", "recipe"), ("solver",), ("solver", "wall_model")):  # the default recipe: valid,
            given = copy.deepcopy(data)     # or refused, as that is (moving walls refuse it: galilean-tank; the
            if loc in (("solver",), ("solver", "wall_model")):  # wall integrals refuse flap-wavemaker's flap)
                given = copy.deepcopy(d)
            else:
                given["solver"]["recipe"] = config.DEFAULT_RECIPE
            try:
                reference = case_from_dict(given)
            except InputError as exc:
                add("deleted key", f"{path} deleted", d, refuse=(str(exc),))
            else:
                add("deleted key (valid)", f"{path} deleted", d,
                    accept=lambda case, reference=reference: (case.model_copy(update={"name": reference.name})
                                                              == reference) or pytest.fail(repr(case.solver)))
        elif loc[-1] == "period" and node.get("kind") == "sine":  # a sine motion needs its period
            add("deleted key", f"{path} deleted", d, refuse=("kind = 'sine' needs period",))
        elif fld.is_required():
            add("deleted key", f"{path} deleted", d, refuse=(f"missing key '{path}'",))
        else:
            add("deleted key (valid)", f"{path} deleted", d, accept=_takes_default(original, loc, fld))

    # unknown keys, in every table
    for loc, table in _tables(data):
        path = _dotted(loc)
        d = copy.deepcopy(data)
        _set(d, loc + ("bogus_key",), 1.0) if loc else d.__setitem__("bogus_key", 1.0)
        where = f"{path}.bogus_key" if path else "bogus_key"
        add("unknown key", f"{where}", d, refuse=(f"unknown key '{where}'",))
        known = [k for k, v in table.items() if not isinstance(v, dict)
                 and not (isinstance(v, list) and v and isinstance(v[0], dict))]
        if known:
            key = rng.choice(known)
            typo = key[:-1] if len(key) > 3 else key + "x"
            if typo not in table:
                d = copy.deepcopy(data)
                node = d
                for part in loc:
                    node = node[part]
                node[typo] = node.pop(key)
                where = f"{path}.{typo}" if path else typo
                add("unknown key", f"{where} (misspelt)", d, refuse=(f"unknown key '{where}'",))

    # broken TOML
    lines = text.splitlines()
    first_array = next(i for i, row in enumerate(lines) if row.startswith(("size = [", "lo = [")))
    solver_line = lines.index("[solver]")
    key_line = next(i for i in range(solver_line + 1, len(lines)) if lines[i].startswith("dt = "))
    syntax = {
        "unclosed array": lines[:first_array] + [lines[first_array].split("]")[0]] + lines[first_array + 1:],
        "key without value": lines[:key_line] + ["dt ="] + lines[key_line + 1:],
        "value without key": lines[:key_line] + ["= 0.001"] + lines[key_line:],
        "duplicated key": lines[:key_line + 1] + [lines[key_line]] + lines[key_line + 1:],
        "duplicated table": lines + ["[solver]", "dt = 1e-4"],
        "unterminated string": [row.replace(f'"{name}"', f'"{name}', 1) if row.startswith("name =") else row
                                for row in lines],
        "bad table header": [("[solver" if row == "[solver]" else row) for row in lines],
        "colon for equals": lines[:key_line] + [lines[key_line].replace(" = ", " : ", 1)] + lines[key_line + 1:],
    }
    for label, rows in syntax.items():
        add("broken TOML", label, "\n".join(rows) + "\n", refuse=("invalid TOML", "line "))
    add("broken TOML", "not UTF-8", text.encode("utf-8") + b"\n# \xff\xfe\n", refuse=("cannot read",))
    add("broken TOML", "empty file", "", refuse=("missing key 'tank'",))

    # impossible geometry
    tank = data["tank"]
    size = tank["size"]
    block = data["fluid"][0]
    for axis in range(3):
        d = copy.deepcopy(data)
        d["fluid"][0]["hi"][axis] = size[axis] + 0.1
        add("geometry", f"fluid beyond the tank on axis {axis}", d,
            refuse=(f"fluid[0].hi[{axis}] = ", "outside the tank"))
    d = copy.deepcopy(data)
    d["fluid"][0]["lo"][0] = -0.05
    add("geometry", "fluid before the tank", d, refuse=("fluid[0].lo[0] = -0.05", "outside the tank"))
    d = copy.deepcopy(data)
    d["fluid"][0]["lo"][2], d["fluid"][0]["hi"][2] = block["hi"][2], block["lo"][2]
    add("geometry", "hi below lo", d, refuse=("fluid[0].hi[2]", "must be > lo[2]"))
    d = copy.deepcopy(data)
    d["tank"]["size"][1] = 0.0
    add("geometry", "tank of zero width", d, refuse=("tank.size[1] = 0", "> 0"))
    # an obstacle inside the fluid (a block around the middle of the fluid, or the existing one moved there)
    mid = [0.5 * (a + b) for a, b in zip(block["lo"], block["hi"])]
    # half-width 0.02 m, or a quarter of the block where it is thinner (a one-layer flume is 0.01 m wide)
    half = [min(0.02, 0.25 * (b - a)) for a, b in zip(block["lo"], block["hi"])]
    inner = {"lo": [m - w for m, w in zip(mid, half)], "hi": [m + w for m, w in zip(mid, half)]}
    d = copy.deepcopy(data)
    d["obstacles"] = [inner] + d.get("obstacles", [])[1:]
    add("geometry", "fluid around an obstacle", d, refuse=("fluid[0]", "overlaps obstacles[0]"))
    d = copy.deepcopy(data)
    d["obstacles"] = [{"lo": list(block["lo"]), "hi": list(block["hi"])}]
    add("geometry", "fluid inside an obstacle", d, refuse=("fluid[0]", "overlaps obstacles[0]"))
    # an obstacle clear of the block but closer than the particle radius to its last layer of centres
    # (with the default radius spacing/2 that cannot be: the layer is spacing/2 inside the block's faces)
    d = copy.deepcopy(data)
    d["solver"]["radius"] = 0.6 * block["spacing"]
    near = [block["hi"][0] + 0.05 * block["spacing"], block["lo"][1], block["lo"][2]]
    d["obstacles"] = [{"lo": near, "hi": [near[0] + 0.02, block["hi"][1], block["hi"][2]]}]
    if near[0] + 0.02 < size[0]:  # room for it in the tank (not in the full reservoir)
        add("geometry", "obstacle closer than the radius", d,
            refuse=("closer than the particle radius", "obstacles[0]"))
    # planes through the fluid, random normals; a zero normal; a plane clear of the fluid (valid)
    for k in range(4):
        normal = [rng.uniform(-1, 1) for _ in range(3)]
        d = copy.deepcopy(data)
        d["planes"] = [{"point": mid, "normal": normal}]
        add("geometry", f"plane through the fluid #{k}", d, refuse=("fluid[0]", "planes[0]", "behind it"))
    d = copy.deepcopy(data)
    d["planes"] = [{"point": mid, "normal": [0.0, 0.0, 0.0]}]
    add("geometry", "zero normal", d, refuse=("planes[0].normal", "no direction"))
    d = copy.deepcopy(data)
    fluid_end = max(b["hi"][0] for b in data["fluid"])  # beyond every block (a towed box has several)
    far = [fluid_end + 0.5 * (size[0] - fluid_end), 0.0, 0.0]
    d["planes"] = [{"point": far, "normal": [-1.0, 0.0, 0.0]}]
    if far[0] - fluid_end > block["spacing"]:
        add("geometry (valid)", "plane clear of the fluid", d,
            accept=lambda case, far=far: (case.planes[0].point == tuple(far) and
                                          case.model_copy(update={"planes": ()}) == original)
            or pytest.fail(repr(case.planes)))
    # a spacing whose particles could not fit in any machine's memory (nor in int32 indices)
    for spacing in (1e-7, 1e-12, 5e-324):
        d = copy.deepcopy(data)
        for b in d["fluid"]:  # every block (they must share one spacing)
            b["spacing"] = spacing
        add("geometry", f"spacing {spacing:g}", d, refuse=("].spacing = ", "use a larger spacing"))
    d = copy.deepcopy(data)
    d.setdefault("probes", {})["gauges"] = [{"name": "g", "x": size[0] + 1.0, "y": 0.0}]
    add("geometry", "gauge outside the tank", d, refuse=("probes.gauges[0].x = ", "outside the tank"))
    d = copy.deepcopy(data)
    d["solver"]["dt"] = 0.5 * d["solver"]["t_end"]
    d["solver"]["time_step"] = "fixed"  # with the adaptive step solver.dt is only the largest step
    add("geometry", "dt above the stability limit", d, refuse=("solver.dt = ", "stability limit"))

    # extremes of every time and physics key: refused in one line where they cannot run, warned of where they
    # run but are far from any fluid
    def extreme(loc, value, refuse=(), warns=(), fixed_step=False):
        d = copy.deepcopy(data)
        if fixed_step:  # the stability limit of solver.dt: the fixed step's (the adaptive one stays within it)
            d["solver"]["time_step"] = "fixed"
        node = d
        for part in loc[:-1]:
            node = node.setdefault(part, {})
        node[loc[-1]] = value
        label = f"{_dotted(loc)} = {value!r}"
        if refuse:
            add("extreme", label, d, refuse=refuse)
        else:
            add("extreme (valid)", label, d, warns=warns,
                accept=lambda case: _get(case, loc) == value or pytest.fail(label))

    steps = ("steps of solver.dt", "more than the 1,000,000,000")
    for loc in (("output", "snapshot_every"), ("output", "timeseries_every"), ("probes", "every"),
                ("solver", "t_end")):
        for value in (1e308, 1e12):
            extreme(loc, value, refuse=(f"{_dotted(loc)} = {value:g} s", steps))
    extreme(("solver", "dt"), 1e-300, refuse=("solver.t_end = ", "solver.dt = 1e-300", steps))
    for value in (1e-200, 1e200, 0.0):
        extreme(("physics", "rho0"), value, refuse=(f"physics.rho0 = {value!r}", ("must be >= 1e-100",
                                                                                 "must be <= 1e+100")))
    for value in (1e-12, 1e30):
        extreme(("physics", "rho0"), value, warns=(f"physics.rho0 = {value:g} kg/m^3 is far from the density of "
                                                   "any fluid", "check the unit"))
    extreme(("physics", "nu"), 1e300, refuse=("solver.dt = ", "stability limit", "viscous"), fixed_step=True)
    extreme(("physics", "gravity"), [0.0, 0.0, -1e300], refuse=("|physics.gravity| = inf", "must be a finite"))
    extreme(("physics", "gravity"), [0.0, 0.0, -1e10], refuse=("solver.dt = ", "stability limit", "body force"),
            fixed_step=True)
    extreme(("solver", "c0"), 1e-3, refuse=("solver.c0 = 0.001 m/s is below the largest expected speed",))
    extreme(("solver", "c0"), 1e300, refuse=("the Tait coefficient B = inf", "solver.c0"))
    extreme(("solver", "c0_factor"), 1e300, refuse=("the Tait coefficient B = inf", "solver.c0_factor"))
    extreme(("solver", "gamma"), 1e300, refuse=("solver.gamma = 1e+300", "must be <= 100"))
    extreme(("solver", "radius"), 1e300, refuse=("fluid[0]", ("than the particle radius 1e+300 m",)))
    extreme(("solver", "tension_limit"), 1e300)  # no limit in effect: it runs
    if original.solver.artificial_pressure.enabled:
        extreme(("solver", "artificial_pressure", "delta_p"), 1.0,
                refuse=("solver.artificial_pressure.delta_p = 1 m is outside the kernel support",))

    # the same wrong kinds through --set
    for loc, value in rng.sample(list(_leaves(data)), 10):
        path = _dotted(loc)
        for label, bad, rule in _wrong_values(value, _model_field(loc))[:2]:
            literal = tomli_w.dumps({"v": bad})[4:].strip()
            add("wrong override", f"--set {path}={literal}", text, overrides=(f"{path}={literal}",),
                refuse=(f"{path} = ", rule, "(from --set"))
    return out


def _takes_default(original: config.Case, loc, fld):
    """The case with the key at ``loc`` deleted: that key has the model's default (a key of the recipe: its
    recipe's value), nothing else changed."""
    def check(case: config.Case) -> None:
        parent = _get(case, loc[:-1]) if len(loc) > 1 else case
        default = fld.get_default(call_default_factory=True)
        if loc[0] == "solver" and ".".join(loc[1:]) in config.RECIPE_KEYS:
            default = config.RECIPES[case.solver.recipe][".".join(loc[1:])]
        if loc == ("solver", "delta_sph"):  # the table's keys are its recipe's
            table = config.RECIPES[case.solver.recipe]
            default = config.DeltaSPH(form=table["delta_sph.form"], delta=table["delta_sph.delta"])
        got = getattr(parent, loc[-1])
        # artificial pressure, unset, is on in the standard form only (the modified form has none)
        ap_default = case.solver.formulation == "standard"
        if loc[-1] == "enabled" and loc[-2] == "artificial_pressure":
            default = ap_default
        if loc[-1] == "artificial_pressure":
            default = config.ArtificialPressure(enabled=ap_default)
        assert got == default, (loc, got, default)
        # the rest unchanged: put the original value back and compare
        restored = _replace(case, loc, _get(original, loc))
        if loc == ("solver", "formulation"):  # which also sets the default of artificial_pressure.enabled
            assert case.solver.artificial_pressure.enabled == (
                ap_default if "enabled" not in RAW[original.name]["solver"]["artificial_pressure"]
                else original.solver.artificial_pressure.enabled)
            restored = _replace(restored, ("solver", "artificial_pressure"), original.solver.artificial_pressure)
        assert restored == original, loc
    return check


def _replace(case, loc, value):
    if len(loc) == 1:
        return case.model_copy(update={loc[0]: value})
    head, rest = loc[0], loc[1:]
    child = getattr(case, head) if isinstance(head, str) else case[head]
    if isinstance(rest[0], int):  # an array of tables
        items = list(child)
        items[rest[0]] = _replace(items[rest[0]], rest[1:], value) if len(rest) > 1 else value
        return case.model_copy(update={head: tuple(items)})
    return case.model_copy(update={head: _replace(child, rest, value)})


def _all_mutations() -> list[Mutation]:
    rng = random.Random(SEED)
    found = []
    for name in CASES:
        found.extend(_generate(name, rng))
    for i, m in enumerate(found):
        m.ident = f"{i:03d}-{m.case}-{m.kind}-{m.label}".replace(" ", "_")
    return found


RAW = {name: tomllib.loads(builtin_cases()[name].read_text()) for name in CASES}
MUTATIONS = _all_mutations()


# --------------------------------------------------------------------------------------------------
# The tests
# --------------------------------------------------------------------------------------------------
def _decide(m: Mutation, tmp_path: Path):
    """(message or None, seconds): load the mutated file as ``rbcsph run`` does."""
    path = tmp_path / "mutant.toml"
    if isinstance(m.text, bytes):
        path.write_bytes(m.text)
    else:
        path.write_text(m.text, encoding="utf-8")
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            case = load_case(path, list(m.overrides))
        except InputError as exc:
            return str(exc), time.perf_counter() - start, None
    m.warned = [str(w.message) for w in caught if issubclass(w.category, CaseWarning)]
    return None, time.perf_counter() - start, case


def test_the_fuzz_is_large_and_covers_every_case_and_kind():
    kinds = {m.kind.replace(" (valid)", "") for m in MUTATIONS}
    assert len(MUTATIONS) >= 200
    assert {m.case for m in MUTATIONS} == set(CASES)
    assert {"wrong type", "non-finite", "deleted key", "unknown key", "broken TOML", "geometry",
            "wrong override", "extreme"} <= kinds
    refused = sum(1 for m in MUTATIONS if m.accept is None)
    print(f"case-file fuzz: {len(MUTATIONS)} mutations of {len(CASES)} built-in cases, {refused} to be refused, "
          f"{len(MUTATIONS) - refused} valid ones to be accepted")


@pytest.mark.parametrize("m", MUTATIONS, ids=lambda m: m.ident)
def test_mutation_is_decided_in_one_line(m, tmp_path):
    try:
        message, seconds, case = _decide(m, tmp_path)
    except Exception as exc:  # a traceback where a one-line refusal was due
        pytest.fail(f"{m.ident}: {type(exc).__name__}: {exc}")
    assert seconds < DECIDE_S, f"{m.ident}: decided in {seconds:.1f} s"
    if m.accept is not None:
        assert message is None, f"{m.ident}: a valid mutation was refused: {message}"
        m.accept(case)
        assert len(m.warned) == (1 if m.warns else 0), (m.ident, m.warned)
        for text in m.warns:
            assert text in m.warned[0], (m.ident, text, m.warned)
    else:
        assert message is not None, f"{m.ident}: accepted: {case!r}"[:500]
        assert message.strip() and "\n" not in message and "Traceback" not in message, message
        for options in m.refuse:
            assert any(o in message for o in options), (m.ident, options, message)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mutant.toml"]  # nothing else written


# a few of every kind through the real command line
CLI = [m for m in MUTATIONS if m.accept is None and m.case == "dam-break-obstacle"]
CLI = [next(m for m in CLI if m.kind == kind) for kind in
       ("wrong type", "non-finite", "deleted key", "unknown key", "broken TOML", "geometry", "wrong override",
        "extreme")] + \
      [m for m in CLI if m.label in ("not UTF-8", "spacing 1e-07", "plane through the fluid #0",
                                     "output.snapshot_every = 1e+308", "solver.t_end = 1e+308")]


@pytest.mark.parametrize("m", CLI, ids=lambda m: m.ident)
def test_command_line_refuses_with_status_2_and_writes_nothing(m, tmp_path):
    path = tmp_path / "mutant.toml"
    path.write_bytes(m.text if isinstance(m.text, bytes) else m.text.encode("utf-8"))
    out = tmp_path / "out"
    args = ["run", str(path), "--out", str(out), "--quiet"]
    for o in m.overrides:
        args += ["--set", o]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, (result.exit_code, result.output, result.exception)
    assert result.stderr.startswith("error: ") and result.stderr.count("\n") == 1, result.stderr
    assert not out.exists() and not (Path.cwd() / "runs" / "mutant").exists()


@pytest.mark.parametrize("args", [
    ["--spacing", "1e-9"], ["--spacing", "inf"], ["--spacing", "-0.01"], ["--threads", "100000"],
    ["--set", "solver.cf=true"], ["--set", 'solver.dt="1e-4"'], ["--formulation", "modified"],
])
def test_command_line_refuses_options_and_writes_nothing(args, tmp_path):
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["run", "dam-break-obstacle", "--out", str(out), "--quiet", *args])
    assert result.exit_code == 2, (result.exit_code, result.output, result.exception)
    assert result.stderr.startswith("error: ") and result.stderr.count("\n") == 1, result.stderr
    assert not out.exists()
