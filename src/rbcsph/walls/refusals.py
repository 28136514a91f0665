"""What the walls cannot take exactly, refused at set-up with one line each (docs/moving-walls.md).

:func:`check_motion_support` is the one entry: it is called when a case is validated
(:func:`rbcsph.config.case_files.validate_case`) and again when its walls are built
(:meth:`rbcsph.walls.motion.WallMotion.from_case`, from :func:`rbcsph.walls.system.wall_system`). The collisions
take every rigid motion of every wall; what is refused is what the wall integrals
(``solver.wall_model = "boundary-integral"``) or the modified pressure form cannot do exactly. An inclined plane
that cuts the tank is refused with the wall integrals too, by :func:`rbcsph.walls.integral_walls.plane_refusal`
(a plane at rest or moving).
"""

from __future__ import annotations

import math

import numpy as np

from rbcsph.errors import InputError
from rbcsph.walls.motion import (AccelerationProfile, LinearProfile, SineProfile, TableProfile, ZeroProfile,
                                 motion_from_config)


def _motion_items(case) -> list[tuple[str, object]]:
    """``(key, motion table or None)`` of every wall: the tank, then each obstacle, then each extra plane."""
    items = [("tank.motion", case.tank.motion)]
    items += [(f"obstacles[{k}].motion", o.motion) for k, o in enumerate(case.obstacles)]
    items += [(f"planes[{k}].motion", p.motion) for k, p in enumerate(case.planes)]
    return items


def check_motion_support(case) -> None:
    """Refuse, with one line, the moving walls this version cannot do exactly (see docs/moving-walls.md):
    a tank moving vertically with the modified pressure form. The collisions take every rigid motion of every
    wall (:func:`rbcsph.walls.collisions_turning.collide_rotating` for the rotating ones); with ``solver.wall_model = "boundary-integral"`` what :func:`wall_integral_mode`
    refuses (a rotating plane of its own, a rotating tank with walls that do not move with it, a rotating
    obstacle too close to another wall, a wall that accelerates with the modified form)."""
    moving = [(key, cfg) for key, cfg in _motion_items(case) if cfg is not None]
    if not moving:
        return
    rigid = {key: motion_from_config(cfg, key) for key, cfg in moving}  # reads the tables: their errors first
    s = case.solver
    tank = rigid.get("tank.motion")
    if tank is not None and s.formulation == "modified" and _moves_vertically(tank.translation):
        raise InputError('tank.motion: a tank moving vertically with solver.formulation = "modified": the modified '
                         "pressure carries rho0 g (H - z) with the free surface H fixed in the lab; use "
                         'solver.formulation = "standard", or move the tank horizontally')
    if s.wall_model == "boundary-integral":
        wall_integral_mode(case, rigid)


def _with_the_tank(cfg, tank_cfg) -> bool:
    """True if a wall's ``motion`` table is the tank's (it moves with the tank)."""
    return cfg is not None and tank_cfg is not None and cfg == tank_cfg


#: How the wall integrals take moving walls (:func:`wall_integral_mode`): every wall moves with the tank, the
#: rates taken in its frame ...
TANK_FRAME = "tank-frame"
#: ... or walls that move relative to each other, each face of the wall fields with its own wall's motion.
PER_WALL = "per-wall"


def wall_integral_mode(case, rigid: dict | None = None) -> str | None:
    """How the wall integrals (``solver.wall_model = "boundary-integral"``) take the moving walls of
    ``case``: None (no wall moves), :data:`TANK_FRAME` (a translating tank, each obstacle and extra plane
    given the tank's own ``motion`` table, or none in the case: the rates in the tank's frame) or
    :data:`PER_WALL`, in the lab frame: walls that move relative to each other, translating, each face of the
    wall fields with its own wall's velocity and acceleration (:func:`rbcsph.walls.integrals.
    wall_fields_moving`); a rotating tank, its obstacles and extra planes given its own ``motion`` table (or
    none), the wall fields in its own frame (:func:`rbcsph.walls.fields.rigid_body_fields`); an obstacle
    that rotates on its own (in a tank at rest or translating), its part of the fields in its own frame,
    added to the other walls' (:func:`rotating_obstacle_refusal`).

    Refused (:class:`InputError`, one line): any wall that accelerates with ``solver.formulation =
    "modified"`` (the modified wall pressure P_mod,w = P_mod,a has no place for the wall's acceleration); a
    rotating plane of its own (a flap: it turns out of the axis directions and meets the tank walls, where
    the integrals are not exact, :func:`rbcsph.walls.integral_walls.plane_refusal`); a rotating tank with an
    obstacle or a plane that does not move with it; an obstacle that rotates on its own and comes closer
    to another wall than the support's diameter and a spacing."""
    tank_cfg = case.tank.motion
    s = case.solver
    note = f'solver.wall_model = "boundary-integral"{s.recipe_note("wall_model")}'
    fix = 'set solver.wall_model = "collisions" (or solver.recipe = "paper")'
    items = _motion_items(case)
    if all(cfg is None for _, cfg in items):
        return None
    rigid = _rigid_motions(items, rigid)
    tank = rigid.get("tank.motion")
    turning_tank = tank is not None and tank.rotates
    own_turn = _obstacles_turning_on_their_own(items, rigid, s.formulation, note, tank_cfg, turning_tank)
    _refuse_turned_boxes_with_shifting(own_turn, turning_tank and case.obstacles, s.shifting.enabled)
    if turning_tank:
        _refuse_walls_apart_from_a_rotating_tank(items, tank_cfg, note, fix)
        return PER_WALL
    for j in own_turn:
        why = rotating_obstacle_refusal(case, j, rigid)
        if why:
            raise InputError(why)
    if tank is not None and all(_with_the_tank(cfg, tank_cfg) for _, cfg in items[1:]):
        return TANK_FRAME
    return PER_WALL


def _rigid_motions(items, rigid: dict | None) -> dict:
    """``rigid`` (key -> rigid motion) completed with the motions of ``items`` (key, motion table) not in it."""
    rigid = dict(rigid or {})
    for key, cfg in items:
        if cfg is not None and key not in rigid:
            rigid[key] = motion_from_config(cfg, key)
    return rigid


def _obstacles_turning_on_their_own(items, rigid: dict, formulation: str, note: str, tank_cfg,
                                    turning_tank: bool) -> list[int]:
    """The indices of the obstacles that rotate on their own; refused on the way, wall by wall in order: a
    wall that accelerates with the modified form, a rotating plane of its own."""
    own_turn = []
    for key, cfg in items:
        motion = rigid.get(key)
        if motion is None:
            continue
        if formulation == "modified" and (accelerates(motion.translation) or motion.rotates):
            raise InputError(f"{key}: an accelerating wall (kind = {cfg.kind!r}) with solver.formulation = "
                             f'"modified" and {note}: the modified wall pressure carries no wall acceleration; '
                             'use solver.formulation = "standard", or kind = "linear" with ramp = 0')
        if not motion.rotates or key == "tank.motion" or (turning_tank and _with_the_tank(cfg, tank_cfg)):
            continue
        if key.startswith("planes"):
            raise InputError(f"{key}: a rotating plane (kind = {cfg.kind!r} with an angle, a flap) turns out of the "
                             "axis directions and meets the tank walls inside the tank, where the wall integrals "
                             f"of {note} are not exact (an inclined plane's half-space is superposed on the "
                             'tank\'s box, refused as for a plane at rest); set solver.wall_model = "collisions"')
        if turning_tank:
            continue  # refused later, with the other walls that do not turn with the tank
        own_turn.append(int(key[len("obstacles["):key.index("]")]))
    return own_turn


def _refuse_turned_boxes_with_shifting(own_turn: list[int], turned_with_tank, shifting: bool) -> None:
    """Refuse the shifting with obstacles that turn (on their own, or with a rotating tank)."""
    turned = own_turn or turned_with_tank
    if turned and shifting:
        which = (f"obstacles[{own_turn[0]}] rotates on its own" if own_turn else
                 "the obstacles turn with the rotating tank")
        raise InputError(f"{which}, with solver.shifting.enabled = true: the shifting and its surface detection "
                         "take the boxes axis-aligned in the lab; set solver.shifting.enabled = false")


def _refuse_walls_apart_from_a_rotating_tank(items, tank_cfg, note: str, fix: str) -> None:
    """Refuse a rotating tank with obstacles or extra planes that do not move with it."""
    apart = [key.rsplit(".", 1)[0] for key, cfg in items[1:] if not _with_the_tank(cfg, tank_cfg)]
    if apart:
        raise InputError(f"tank.motion: a rotating tank with obstacles or extra planes that do not move with it "
                         f"({', '.join(apart)}) and {note}: its walls are taken in its own frame; give each "
                         f"the tank's own motion table, or remove them; or {fix}")


def rotating_obstacle_refusal(case, j: int, rigid: dict | None = None) -> str:
    """Why the wall integrals cannot take obstacle ``j``, which rotates on its own ('' if they can): its
    part of gamma, grad gamma and the hydrostatic moment is computed in its own frame and added to the
    other walls' fields, which is exact only where no particle's support meets both it and another wall;
    so, over its prescribed motion up to ``solver.t_end`` (sampled at every step, at most
    :data:`rbcsph.walls.geometry.CLEARANCE_SAMPLES` times), it must keep farther than the support's
    diameter 2 kappa h0 (a particle between the two walls sees both below it) and a spacing from the tank's
    walls, the extra planes and the other obstacles (:func:`rbcsph.walls.geometry.rotating_box_clearance`)."""
    from rbcsph.solver.setup import derived_constants
    from rbcsph.walls.geometry import CLEARANCE_SAMPLES, rotating_box_clearance

    rigid = rigid or {}

    def motion_of(key, cfg):
        return rigid.get(key) if key in rigid else motion_from_config(cfg, key)

    const = derived_constants(case)
    need = 2.0 * const.support * const.h0 + const.spacing
    s = case.solver
    n = int(min(CLEARANCE_SAMPLES, max(1, math.ceil(s.t_end / s.dt - 1e-9))))
    times = np.linspace(0.0, s.t_end, n + 1)
    t = case.tank
    lo = np.asarray(t.origin, dtype=float)
    obstacle = case.obstacles[j]
    others = [k for k in range(len(case.obstacles)) if k != j]
    planes = np.array([list(p.point) + list(p.normal) for p in case.planes], dtype=float).reshape(-1, 6)
    planes[:, 3:] /= np.maximum(np.linalg.norm(planes[:, 3:], axis=1), 1e-300)[:, None]
    distance, what, when = rotating_box_clearance(
        np.array(list(obstacle.lo) + list(obstacle.hi), dtype=float),
        motion_of(f"obstacles[{j}].motion", obstacle.motion), times, lo, lo + np.asarray(t.size, dtype=float), t.open_top, motion_of("tank.motion", t.motion), planes,
        [motion_of(f"planes[{k}].motion", p.motion) for k, p in enumerate(case.planes)],
        np.array([list(case.obstacles[k].lo) + list(case.obstacles[k].hi) for k in others], dtype=float),
        [motion_of(f"obstacles[{k}].motion", case.obstacles[k].motion) for k in others],
        [f"obstacles[{k}]" for k in others])
    if distance >= need:
        return ""
    where = (f"comes {distance:.4g} m from {what}" if distance > 0.0 else
             f"reaches {what}" if distance == 0.0 else f"cuts {what} by {-distance:.4g} m")
    return (f"obstacles[{j}].motion: obstacles[{j}] rotates on its own and {where} at "
            f"t = {when:.4g} s, closer than the kernel support's diameter and a spacing, {need:.4g} m: with "
            f'solver.wall_model = "boundary-integral"{s.recipe_note("wall_model")} its wall fields are added to '
            "the other walls', exact only where no particle's support meets both; keep it farther from the "
            'other walls, or set solver.wall_model = "collisions"')


def accelerates(profile) -> bool:
    """True if a translation profile ever has a non-zero second derivative (all but a constant rate
    without a ramp, and no motion)."""
    if isinstance(profile, ZeroProfile):
        return False
    if isinstance(profile, LinearProfile):
        return profile.ramp > 0.0
    return True


def _moves_vertically(profile) -> bool:
    """True if a translation profile has a z component."""
    if isinstance(profile, SineProfile):
        return bool(profile.amplitude[2] != 0.0)
    if isinstance(profile, (LinearProfile, AccelerationProfile)):
        return bool(profile.rate[2] != 0.0)
    if isinstance(profile, TableProfile):
        return bool(np.any(profile.values[:, 2] != 0.0))
    return False
