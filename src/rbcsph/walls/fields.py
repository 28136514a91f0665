r"""The wall fields of every particle, from the analytic wall integrals (:mod:`rbcsph.walls.integrals`):
gamma_a (the kernel's fraction inside the fluid), grad gamma_a and the hydrostatic wall moment H_a, of the
walls at rest (:func:`wall_fields`), of walls that move one by one (:func:`wall_fields_moving`, with the
wall flux) and of a rigid body in its own frame (:func:`rigid_body_fields`); all three share one particle
body (:func:`_body_fields`), each face of a box integrated as clipped by its neighbours (:func:`_box_faces`).
The particle body of the walls at rest, :func:`wall_fields_particle`, allocates nothing: the CUDA kernel of
:mod:`rbcsph.gpu.walls` calls it too.
The walls as these loops take them (the tank box, the obstacles' union as signed boxes, per-face motion)
are built in :mod:`rbcsph.walls.integral_walls`.
"""

from __future__ import annotations

import numpy as np

from rbcsph.jit import njit, pnjit, prange
from rbcsph.walls.geometry import box_distance
from rbcsph.walls.integrals import (box_integral, face_gradient_integral, lattice_wall_moment, rectangle_integral,
                                    rectangle_moment)


# --------------------------------------------------------------------------------------------------
# gamma, grad gamma and the hydrostatic wall moment of every particle
# --------------------------------------------------------------------------------------------------
@njit(inline="always")
def _box_offsets(x, inv_h, lo, hi):
    """The box [lo, hi] relative to ``x`` in units of h: (lo - x) / h and (hi - x) / h, per axis."""
    return ((lo[0] - x[0]) * inv_h, (lo[1] - x[1]) * inv_h, (lo[2] - x[2]) * inv_h,
            (hi[0] - x[0]) * inv_h, (hi[1] - x[1]) * inv_h, (hi[2] - x[2]) * inv_h)


@njit(inline="always")
def _face_pair(tab, k, rl0, rl1, rl2, rh0, rh1, rh2, sign, inv_h, grad):
    """The two faces of a box normal to axis ``k`` (offsets ``rl``, ``rh`` from :func:`_box_offsets`): adds
    their part of grad gamma to ``grad[k]`` and returns ``(seen, t_lo, t_hi, j1, j2, a1, b1, a2, b2, g_lo,
    g_hi, q_lo, q_hi)``: seen False where neither is within the support; their offsets t, the in-plane axes j1 < j2 with
    their intervals (a1, b1), (a2, b2); g = sign F / h with F the face integral (:func:`rectangle_integral`;
    the high face's normal the other way), q the same of the face's gradient integral
    (:func:`face_gradient_integral`)."""
    if k == 0:
        t_lo, t_hi, j1, j2, a1, b1, a2, b2 = rl0, rh0, 1, 2, rl1, rh1, rl2, rh2
    elif k == 1:
        t_lo, t_hi, j1, j2, a1, b1, a2, b2 = rl1, rh1, 0, 2, rl0, rh0, rl2, rh2
    else:
        t_lo, t_hi, j1, j2, a1, b1, a2, b2 = rl2, rh2, 0, 1, rl0, rh0, rl1, rh1
    f_lo = rectangle_integral(tab, t_lo, a1, a2, b1, b2)
    f_hi = rectangle_integral(tab, t_hi, a1, a2, b1, b2)
    if f_lo == 0.0 and f_hi == 0.0:
        return False, t_lo, t_hi, j1, j2, a1, b1, a2, b2, 0.0, 0.0, 0.0, 0.0
    g_lo = sign * f_lo * inv_h
    g_hi = -sign * f_hi * inv_h
    q_lo = sign * face_gradient_integral(tab, t_lo, a1, a2, b1, b2, f_lo) * inv_h  # g_lo: exact walls
    q_hi = -sign * face_gradient_integral(tab, t_hi, a1, a2, b1, b2, f_hi) * inv_h
    grad[k] += q_lo + q_hi
    return True, t_lo, t_hi, j1, j2, a1, b1, a2, b2, g_lo, g_hi, q_lo, q_hi


@njit
def _box_faces(tab, x, h, lo, hi, sign, gvec, grad, hydro):
    """Add sign x (grad of the integral of W over the box [lo, hi]) [1/m] to ``grad`` (3,) and
    sign x the hydrostatic moment of its faces [m/s^2] to ``hydro`` (3,): per face normal to axis k, with n
    its normal (+-e_k),

        int_face g.(y - x) W(x - y, h) n dS = n (g_k (y_k - x_k) F / h + sum_(j != k) g_j mu_j),

    F the face integral (:func:`rectangle_integral`) and mu_j the (dimensionless) first moment of W along
    the in-plane axis j over the face's rectangle (:func:`rectangle_moment`): the wall pressure integrated
    over the face as it is, clipped by the box's other faces, not taken at one point."""
    inv_h = 1.0 / h
    rl0, rl1, rl2, rh0, rh1, rh2 = _box_offsets(x, inv_h, lo, hi)
    for k in range(3):
        seen, t_lo, t_hi, j1, j2, a1, b1, a2, b2, g_lo, g_hi, _, _ = _face_pair(
            tab, k, rl0, rl1, rl2, rh0, rh1, rh2, sign, inv_h, grad)
        if not seen:
            continue
        moment = 0.0  # sum_j g_j (mu_j(lo face) - mu_j(hi face)), the in-plane part of g.(y - x)
        if gvec[j1] != 0.0:
            moment += gvec[j1] * (rectangle_moment(tab, t_lo, a1, b1, a2, b2)
                                  - rectangle_moment(tab, t_hi, a1, b1, a2, b2))
        if gvec[j2] != 0.0:
            moment += gvec[j2] * (rectangle_moment(tab, t_lo, a2, b2, a1, b1)
                                  - rectangle_moment(tab, t_hi, a2, b2, a1, b1))
        hydro[k] += (g_lo * gvec[k] * (lo[k] - x[k]) + g_hi * gvec[k] * (hi[k] - x[k])
                     + sign * moment)


@njit
def face_gravity(tab, gvec):
    """The gravity the faces' exact moment takes in :func:`wall_fields_particle`: ``gvec``, or zero (which
    skips it) with the lattice moment (``tab.moment_s`` > 0), which replaces it."""
    return gvec if tab.moment_s == 0.0 else np.zeros(3)


@pnjit
def wall_fields(pos, h, tank, boxes, signs, tab, gvec, gamma, grad, hydro):
    """For every particle: gamma_a, grad gamma_a [1/m] and the hydrostatic wall moment
    H_a = oint_walls g.(y - x_a) W(x_a - y, h_a) n dS [m/s^2] (n into the fluid), each face integrated as
    clipped by its neighbours (:func:`_box_faces`).

    ``tank`` = [xmin, ymin, zmin, xmax, ymax, zmax] (zmax huge for an open top); the solid inside it is the
    union of the obstacles, given as the signed boxes of its inclusion-exclusion (``boxes`` (M, 6),
    ``signs`` (M,) = +1 for an obstacle, -1 for the intersection of two, ...; :func:`union_terms`), so that
    gamma = int_tank W - sum_m signs_m int_(box m) W, and grad gamma and H likewise (all three linear in the
    fluid's indicator). The wall pressure P_w = P_a + rho_a g.(y - x_a) then gives
    oint (P_a + P_w)/rho_a W n dS = 2 P_a/rho_a grad gamma_a + H_a (the symmetric wall term of
    :mod:`rbcsph.physics.rates`), and for a fluid at rest, P = P_a + rho_a g.(y - x_a), the wall and fluid terms
    together give gamma_a g exactly (:func:`hydrostatic_identity`).
    """
    lo_t = tank[0:3]
    hi_t = tank[3:6]
    g_faces = face_gravity(tab, gvec)
    no_face, no_box = np.zeros((6, 3)), np.zeros((1, 6, 3))  # (no per-face motion)
    for a in prange(pos.shape[0]):
        wall_fields_particle(a, pos, h, lo_t, hi_t, boxes, signs, tab, gvec, g_faces, no_face, no_box, gamma, grad,
                             hydro)


@njit(inline="always")
def wall_fields_particle(a, pos, h, lo_t, hi_t, boxes, signs, tab, gvec, g_faces, no_face, no_box, gamma, grad,
                         hydro):
    """The wall fields of particle ``a`` of the walls at rest (:func:`wall_fields`): gamma[a], grad[a],
    hydro[a], of the tank box [lo_t, hi_t] less the signed ``boxes`` (``signs``), for the gravity ``gvec``;
    ``g_faces`` = :func:`face_gravity`, ``no_face`` (6, 3) and ``no_box`` (1, 6, 3) zeros (no per-face
    motion). Allocates nothing: the one per-particle body of the CPU loop and the CUDA kernel
    (:mod:`rbcsph.gpu.walls`)."""
    g, _, near = _body_fields(tab, pos[a], h[a], lo_t, hi_t, boxes, signs, g_faces, no_face, no_face, no_box,
                              no_box, False, grad[a], hydro[a])
    gamma[a] = g
    if tab.moment_s > 0.0 and near:
        lattice_wall_moment(tab, pos[a], 1.0 / h[a], lo_t, hi_t, boxes, signs, tab.kappa * h[a], g, gvec,
                            hydro[a])


@pnjit
def lattice_moment_correction(pos, h, tank, boxes, signs, tab, gvec, gamma, work, hydro):
    r"""Make the hydrostatic moment of walls that move lattice-consistent (``solver.wall_moment =
    "lattice"`` with :func:`wall_fields_moving`): the moment is linear in each face's effective gravity
    :math:`\mathbf{g}_w = \mathbf{g} - \mathbf{a}_w`, so :math:`\mathbf{H} = \mathbf{H}(\mathbf{g}_w) +
    [\mathbf{H}^s(\mathbf{g}) - \mathbf{H}(\mathbf{g})]` takes the lattice sum (:func:`lattice_wall_moment`) for
    the effective gravity ``gvec`` of the tank, which its walls and the obstacles moving with it share (so a
    tank moving with its contents gets the moment of its own frame), and the exact integral for each face's
    acceleration relative to it (a piston, a towed box). Adds the bracket to ``hydro`` (N, 3) [m/s^2];
    ``gamma`` the particles' fluid fractions (from the same call); ``work`` (N, 9) scratch."""
    kappa = tab.kappa
    lo_t = tank[0:3]
    hi_t = tank[3:6]
    for a in prange(pos.shape[0]):
        x = pos[a]
        reach = kappa * h[a]
        near = _near_box_faces(x, lo_t, hi_t, reach) or _near_any_box(x, boxes, reach)
        if not near:
            continue
        row = work[a]
        grad = row[0:3]
        exact = row[3:6]
        lattice = row[6:9]
        for k in range(6):
            row[k] = 0.0
        _box_faces(tab, x, h[a], lo_t, hi_t, 1.0, gvec, grad, exact)
        for j in range(boxes.shape[0]):
            if box_distance(x[0], x[1], x[2], boxes, j) < reach:
                _box_faces(tab, x, h[a], boxes[j, 0:3], boxes[j, 3:6], -signs[j], gvec, grad, exact)
        lattice_wall_moment(tab, x, 1.0 / h[a], lo_t, hi_t, boxes, signs, reach, gamma[a], gvec, lattice)
        for k in range(3):
            hydro[a, k] += lattice[k] - exact[k]


@njit
def _box_faces_moving(tab, x, h, lo, hi, sign, face_v, face_g, grad, hydro):
    """:func:`_box_faces` with walls that move: face ``2 k`` (low, normal +e_k into the box) and ``2 k + 1``
    (high) of the box each have their own velocity ``face_v[f]`` and effective gravity ``face_g[f]`` =
    g - a_w (6, 3). Returns this box's share of the wall flux sum_w v_w . grad gamma_w [1/s] (times
    ``sign``): face f adds v_f,k times its part of d gamma / d x_k (its normal is along k)."""
    inv_h = 1.0 / h
    rl0, rl1, rl2, rh0, rh1, rh2 = _box_offsets(x, inv_h, lo, hi)
    flux = 0.0
    for k in range(3):
        seen, t_lo, t_hi, j1, j2, a1, b1, a2, b2, g_lo, g_hi, q_lo, q_hi = _face_pair(
            tab, k, rl0, rl1, rl2, rh0, rh1, rh2, sign, inv_h, grad)
        if not seen:
            continue
        flux += face_v[2 * k, k] * q_lo + face_v[2 * k + 1, k] * q_hi
        gl = face_g[2 * k]
        gh = face_g[2 * k + 1]
        moment = 0.0  # the in-plane part of g.(y - x) of each face, with that face's gravity
        if gl[j1] != 0.0 or gh[j1] != 0.0:
            moment += (gl[j1] * rectangle_moment(tab, t_lo, a1, b1, a2, b2)
                       - gh[j1] * rectangle_moment(tab, t_hi, a1, b1, a2, b2))
        if gl[j2] != 0.0 or gh[j2] != 0.0:
            moment += (gl[j2] * rectangle_moment(tab, t_lo, a2, b2, a1, b1)
                       - gh[j2] * rectangle_moment(tab, t_hi, a2, b2, a1, b1))
        hydro[k] += (g_lo * gl[k] * (lo[k] - x[k]) + g_hi * gh[k] * (hi[k] - x[k]) + sign * moment)
    return flux


@njit(inline="always")
def _near_box_faces(x, lo, hi, reach):
    """True if a face of the box [lo, hi] (the tank: ``x`` inside it) is closer to ``x`` than ``reach``."""
    near = False
    for k in range(3):
        if x[k] - lo[k] < reach or hi[k] - x[k] < reach:
            near = True
    return near


@njit(inline="always")
def _near_any_box(x, boxes, reach):
    """True if one of ``boxes`` is closer to ``x`` than ``reach``."""
    for j in range(boxes.shape[0]):
        if box_distance(x[0], x[1], x[2], boxes, j) < reach:
            return True
    return False


@njit(inline="always")
def _box_fraction(tab, x, inv_h, lo, hi):
    """The integral of W(x - y, h) over the box [lo, hi] (:func:`box_integral`)."""
    rl0, rl1, rl2, rh0, rh1, rh2 = _box_offsets(x, inv_h, lo, hi)
    return box_integral(tab, rl0, rl1, rl2, rh0, rh1, rh2)


@njit(inline="always")
def _body_fields(tab, x, h_a, lo_t, hi_t, boxes, signs, gvec, face_v, face_g, box_v, box_g, per_face, ga, hyd):
    """The wall fields at ``x`` of the walls of one body at rest in its frame: the box [lo_t, hi_t] less the
    obstacles' union (the signed ``boxes``, ``signs``: :func:`union_terms`). Fills ``ga`` (grad gamma) and
    ``hyd`` (the hydrostatic moment, for the gravity ``gvec``; with ``per_face`` each face of the box with its
    own velocity and gravity ``face_v``, ``face_g`` (6, 3), each signed box with ``box_v[j]``, ``box_g[j]``:
    :func:`_box_faces_moving`); returns ``(gamma, flux, near)``, the wall flux sum_w v_w . grad gamma_w (0
    without ``per_face``) and whether any wall is within the support. The one particle loop body of
    :func:`wall_fields`, :func:`wall_fields_moving` and :func:`rigid_body_fields`."""
    inv_h = 1.0 / h_a
    reach = tab.kappa * h_a
    for k in range(3):
        ga[k] = 0.0
        hyd[k] = 0.0
    g = 1.0
    fl = 0.0
    near = _near_box_faces(x, lo_t, hi_t, reach)
    if near:
        g = _box_fraction(tab, x, inv_h, lo_t, hi_t)
        if per_face:
            fl += _box_faces_moving(tab, x, h_a, lo_t, hi_t, 1.0, face_v, face_g, ga, hyd)
        else:
            _box_faces(tab, x, h_a, lo_t, hi_t, 1.0, gvec, ga, hyd)
    for j in range(boxes.shape[0]):
        if box_distance(x[0], x[1], x[2], boxes, j) >= reach:
            continue
        lo = boxes[j, 0:3]
        hi = boxes[j, 3:6]
        sj = signs[j]
        g -= sj * _box_fraction(tab, x, inv_h, lo, hi)
        if per_face:
            fl += _box_faces_moving(tab, x, h_a, lo, hi, -sj, box_v[j], box_g[j], ga, hyd)
        else:
            _box_faces(tab, x, h_a, lo, hi, -sj, gvec, ga, hyd)
        near = True
    return g, fl, near


@pnjit
def wall_fields_moving(pos, h, tank, tank_v, tank_g, boxes, signs, box_v, box_g, tab, gamma, grad, hydro, flux):
    """:func:`wall_fields` with walls that move relative to each other: each face of the tank box its own
    velocity and effective gravity (``tank_v``, ``tank_g`` (6, 3): faces low x, high x, low y, ...; a face
    is the tank's wall or the plane that clips it, a piston), each signed box of the obstacles' union those
    of its obstacle (``box_v``, ``box_g`` (M, 6, 3), per face as the tank's). Besides gamma, grad gamma and
    the hydrostatic moment
    H_a = sum_w oint_w (g - a_w).(y - x_a) W n dS, the wall flux flux_a = sum_w v_w . grad gamma_a,w [1/s]
    (the continuity wall term of walls that move: -2 rho_a (v_a . grad gamma_a - flux_a))."""
    lo_t = tank[0:3]
    hi_t = tank[3:6]
    for a in prange(pos.shape[0]):
        gamma[a], flux[a], _ = _body_fields(tab, pos[a], h[a], lo_t, hi_t, boxes, signs, tank_g[0], tank_v, tank_g,
                                            box_v, box_g, True, grad[a], hydro[a])


@pnjit
def rigid_body_fields(pos, h, tank, boxes, signs, origin, centre, rot, v0, omega, a0, alpha, gravity, tab, add,
                      work, gamma, grad, hydro, flux):
    """The wall fields of the walls of one rigid body in its own frame: the box ``tank`` (the tank, clipped
    by its planes; all :data:`FAR` for none) less the union of ``boxes`` (signed boxes, ``signs``:
    :func:`union_terms`), at rest in the body's frame, the body at the pose x = origin + R (x0 - centre)
    (``rot`` R, :class:`rbcsph.walls.motion.Pose`) with the velocity ``v0`` and acceleration ``a0`` of the point
    ``origin``, the angular velocity ``omega`` and acceleration ``alpha`` (lab vectors). With the lattice
    moment (``tab.moment_s`` > 0) the moment is :func:`lattice_wall_moment` in the body's frame with the
    particle's effective gravity (linear in the fluid's indicator, so an obstacle's part, ``add`` = 1, is
    its share of it).

    Per particle (``pos`` in the lab): x' = centre + R^T (x - origin); the effective gravity
    g - a_w(x), a_w(x) = a0 + alpha x r + omega x (omega x r), r = x - origin, turned in (R^T); gamma, grad
    gamma and the hydrostatic moment of the walls there (:func:`_box_faces`), grad gamma and the moment
    turned back (R); the wall flux flux_a = v_w(x_a) . grad gamma_a, v_w(x_a) = v0 + omega x r the rigid
    motion's velocity at the particle.

    The flux is exact: the flux oint v_w(y) . n W dS of the walls' own velocity differs from it by
    oint (omega x (y - x)) . n W dS = int_solid (omega x (y - x)) . grad_y W dy (the divergence theorem;
    omega x (y - x) has no divergence), which is 0, grad_y W being along y - x (a rotation about the particle
    does not change gamma). The wall pressure takes the wall's acceleration at the particle, a_w(x_a), not
    at each wall point y: a_w(y) - a_w(x) = alpha x (y - x) + omega x (omega x (y - x)), whose product with
    y - x is -|omega x (y - x)|^2 (the tangential part is normal to y - x), so the wall pressure
    P_w = P_a + rho (g - a_w(y)).(y - x) is taken without rho |omega x (y - x)|^2, of the order of
    rho omega^2 (kappa h)^2.

    ``add`` = 0: the fields are these walls' (gamma = that of the box less the solids); ``add`` = 1 (a rotating
    obstacle, ``tank`` all FAR): the solid's part is added to the fields there (gamma + g - 1, grad, hydro,
    flux +), and a particle farther than the support from every box is not touched. ``work`` (N, 12): scratch
    (the particle's frame position, gravity, grad gamma and moment there).

    One loop on purpose: it is the particle loop (``prange``) of a turning body's fields, each particle's
    frame position, gravity and fields kept in its row of ``work``; the walls' part is the shared
    :func:`_body_fields`."""
    kappa = tab.kappa
    lo_t = tank[0:3]
    hi_t = tank[3:6]
    no_face, no_box = np.zeros((6, 3)), np.zeros((1, 6, 3))  # (no per-face motion)
    for a in prange(pos.shape[0]):
        xl = pos[a]
        h_a = h[a]
        inv_h = 1.0 / h_a
        reach = kappa * h_a
        row = work[a]
        xb = row[0:3]
        gb = row[3:6]
        ga = row[6:9]
        hyd = row[9:12]
        r0 = xl[0] - origin[0]
        r1 = xl[1] - origin[1]
        r2 = xl[2] - origin[2]
        for k in range(3):
            xb[k] = centre[k] + rot[0, k] * r0 + rot[1, k] * r1 + rot[2, k] * r2
        if add == 1 and not _near_box_faces(xb, lo_t, hi_t, reach) and not _near_any_box(xb, boxes, reach):
            continue
        # the wall's velocity and acceleration at the particle (lab): v0 + omega x r, a0 + alpha x r + omega x
        # (omega x r); the effective gravity turned into the body's frame
        w0, w1, w2 = omega[0], omega[1], omega[2]
        u0 = w1 * r2 - w2 * r1
        u1 = w2 * r0 - w0 * r2
        u2 = w0 * r1 - w1 * r0
        vw0 = v0[0] + u0
        vw1 = v0[1] + u1
        vw2 = v0[2] + u2
        e0 = gravity[0] - a0[0] - (alpha[1] * r2 - alpha[2] * r1) - (w1 * u2 - w2 * u1)
        e1 = gravity[1] - a0[1] - (alpha[2] * r0 - alpha[0] * r2) - (w2 * u0 - w0 * u2)
        e2 = gravity[2] - a0[2] - (alpha[0] * r1 - alpha[1] * r0) - (w0 * u1 - w1 * u0)
        for k in range(3):
            gb[k] = rot[0, k] * e0 + rot[1, k] * e1 + rot[2, k] * e2
        g, _, near = _body_fields(tab, xb, h_a, lo_t, hi_t, boxes, signs, gb, no_face, no_face, no_box, no_box,
                                  False, ga, hyd)
        if tab.moment_s > 0.0 and near:  # one effective gravity per particle here
            lattice_wall_moment(tab, xb, inv_h, lo_t, hi_t, boxes, signs, reach, g, gb, hyd)
        # back to the lab: R grad', R H'; the flux v_w(x) . grad gamma
        d0 = rot[0, 0] * ga[0] + rot[0, 1] * ga[1] + rot[0, 2] * ga[2]
        d1 = rot[1, 0] * ga[0] + rot[1, 1] * ga[1] + rot[1, 2] * ga[2]
        d2 = rot[2, 0] * ga[0] + rot[2, 1] * ga[1] + rot[2, 2] * ga[2]
        m0 = rot[0, 0] * hyd[0] + rot[0, 1] * hyd[1] + rot[0, 2] * hyd[2]
        m1 = rot[1, 0] * hyd[0] + rot[1, 1] * hyd[1] + rot[1, 2] * hyd[2]
        m2 = rot[2, 0] * hyd[0] + rot[2, 1] * hyd[1] + rot[2, 2] * hyd[2]
        fl = vw0 * d0 + vw1 * d1 + vw2 * d2
        if add == 1:
            gamma[a] += g - 1.0
            grad[a, 0] += d0
            grad[a, 1] += d1
            grad[a, 2] += d2
            hydro[a, 0] += m0
            hydro[a, 1] += m1
            hydro[a, 2] += m2
            flux[a] += fl
        else:
            gamma[a] = g
            grad[a, 0] = d0
            grad[a, 1] = d1
            grad[a, 2] = d2
            hydro[a, 0] = m0
            hydro[a, 1] = m1
            hydro[a, 2] = m2
            flux[a] = fl
