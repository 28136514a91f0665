"""``rbcsph collide``: one particle bouncing off walls, step by step (a collision calculator).

Runs the same engine as the SPH solver (:func:`rbcsph.walls.collisions.collide_particles`) on one particle and
prints, for every step, the paper's columns: ``V0``, ``C0``, ``C1`` (free motion), ``Cf``, ``Vf`` and the
number of collisions. Example (the paper's Test VI)::

    rbcsph collide --radius 0.01 --dt 0.25 --steps 5 --position 0.01 0.01 0.01 \\
        --velocity 1.5 1 1 --cr 1 --cf 0.1 --box 0.5 0.5 0.5
"""

from __future__ import annotations

import json
from typing import Annotated, Any, Optional

import numpy as np
import typer
from typer.core import TyperCommand

from rbcsph.cli._common import user_errors
from rbcsph.errors import InputError
from rbcsph.walls.collisions import make_boxes, make_planes, step_particle, tank_planes

_SIX = {"plane": 6, "obstacle": 6}  # repeatable options that take six numbers each


class _SixNumberOptions(TyperCommand):
    """Command whose ``--plane`` and ``--obstacle`` options take six values each (Typer cannot declare a
    repeatable option of several values; click can, with ``nargs`` and ``multiple``)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        for param in self.params:
            if param.name in _SIX:
                param.nargs = _SIX[param.name]


def _numbers(option: str, values) -> list[float]:
    out = []
    for v in values:
        try:
            out.append(float(v))
        except (TypeError, ValueError):
            raise InputError(f"{option}: {v!r} is not a number") from None
    return out


def _walls(box, planes, obstacles) -> tuple[np.ndarray, np.ndarray]:
    rows = []
    if box is not None:
        rows.append(tank_planes(*box))
    if planes:
        p = np.array([_numbers("--plane", row) for row in planes], dtype=np.float64)
        rows.append(make_planes(p[:, :3], p[:, 3:]))
    boxes = make_boxes([_numbers("--obstacle", row) for row in obstacles] if obstacles else None)
    if not rows and len(boxes) == 0:
        raise InputError("no walls: give --box LX LY LZ and/or --plane PX PY PZ NX NY NZ")
    planes_arr = np.vstack(rows) if rows else np.zeros((0, 6))
    return np.ascontiguousarray(planes_arr), boxes


def _fmt(v) -> str:
    return " ".join(f"{x: .4f}" for x in v)


def collide(
    radius: Annotated[float, typer.Option("--radius", help="Particle radius r, in m.")],
    dt: Annotated[float, typer.Option("--dt", help="Time step, in s.")],
    position: Annotated[tuple[float, float, float],
                        typer.Option("--position", metavar="X Y Z", help="Start centre C0, in m.")],
    velocity: Annotated[tuple[float, float, float],
                        typer.Option("--velocity", metavar="VX VY VZ", help="Start velocity V0, in m/s.")],
    steps: Annotated[int, typer.Option("--steps", min=1, help="Number of steps.")] = 1,
    cr: Annotated[float, typer.Option("--cr", help="Coefficient of restitution CR in [0, 1].")] = 1.0,
    cf: Annotated[float, typer.Option("--cf", help="Coefficient of friction CF in [0, 1].")] = 0.0,
    box: Annotated[Optional[tuple[float, float, float]],
                   typer.Option("--box", metavar="LX LY LZ",
                                help="Closed tank (0..LX) x (0..LY) x (0..LZ), in m.")] = None,
    plane: Annotated[Optional[list[Any]],
                     typer.Option("--plane", metavar="PX PY PZ NX NY NZ",
                                  help="A wall: a point (m) and its normal towards the fluid (repeatable).")] = None,
    obstacle: Annotated[Optional[list[Any]],
                        typer.Option("--obstacle", metavar="XMIN YMIN ZMIN XMAX YMAX ZMAX",
                                     help="A solid box obstacle, bounds in m (repeatable).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="One JSON object per step, one per line.")] = False,
) -> None:
    """Move one particle for a few steps against walls with the paper's collision rules (section 2)."""
    planes, boxes = _walls(box, plane, obstacle)
    c = np.array(position, dtype=np.float64)
    v = np.array(velocity, dtype=np.float64)
    records = []
    for k in range(1, steps + 1):
        c1, c_final, v_final, ncoll = step_particle(c, v, dt, radius, planes, boxes, cr, cf)
        records.append({"step": k, "t": k * dt, "v_start": v.tolist(), "c_start": c.tolist(),
                        "c_free": c1.tolist(), "c_final": c_final.tolist(),
                        "v_final": v_final.tolist(), "collisions": ncoll})
        c, v = c_final, v_final
    if as_json:
        for rec in records:
            typer.echo(json.dumps(rec))
        return
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    table = Table(title=f"One particle, r = {radius:g} m, dt = {dt:g} s, CR = {cr:g}, CF = {cf:g}")
    for name in ("step", "t [s]", "V0 [m/s]", "C0 [m]", "C1 [m] (free)", "Cf [m]", "Vf [m/s]", "coll."):
        table.add_column(escape(name), justify="right", no_wrap=True)
    for rec in records:
        table.add_row(str(rec["step"]), f"{rec['t']:.4g}", _fmt(rec["v_start"]), _fmt(rec["c_start"]),
                      _fmt(rec["c_free"]), _fmt(rec["c_final"]), _fmt(rec["v_final"]),
                      str(rec["collisions"]))
    console = Console()
    if not console.is_terminal and console.width < 170:
        console = Console(width=170)
    console.print(table)


def register(app: typer.Typer) -> None:
    """Add ``rbcsph collide`` to the main app."""
    app.command("collide", cls=_SixNumberOptions)(user_errors(collide))
