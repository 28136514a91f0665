"""Side views (x-z) and the animated GIF of a run, in the tank's frame or the lab's (``output.view_frame``).

A snapshot holds the particles in the lab. For ``view_frame = "tank"`` (the default) each frame is carried
into the tank's reference frame, where the case file puts the tank at t = 0 (:func:`rbcsph.diagnostics.probes.
to_tank_frame`), and the colour is the speed relative to the tank, ``|v - v_w(x)|``: the tank's outline is
fixed and the water's motion in it is what is seen (a sloshing tank). For ``"lab"`` the particles are drawn
where they are with their speed in the lab, and the tank's outline where it is at each instant (its face at
the smallest y, :meth:`rbcsph.walls.motion.WallMotion.tank_corners`), the axes wide enough for the whole motion. For
a tank at rest both frames are the same.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from rbcsph.config.models import Case
from rbcsph.errors import InputError

#: Corners of the tank's face at its smallest y, in the order of rbcsph.walls.motion.WallMotion.tank_corners.
_FACE = [0, 1, 5, 4, 0]


def _motion(case: Case):
    from rbcsph.walls.motion import WallMotion
    from rbcsph.solver.setup import wall_arrays

    planes, boxes = wall_arrays(case)
    return WallMotion.from_case(case, planes, boxes)


def view_frames(case: Case, frames, frame: str | None = None):
    """Yield ``(t, pos, speed, outline)`` for each ``(t, pos, vel)`` of ``frames`` in the frame ``frame``
    (default ``case.output.view_frame``; module docstring); ``outline`` is the x-z polygon ``(5, 2)`` of the
    tank."""
    from rbcsph.diagnostics.probes import to_tank_frame

    frame = case.output.view_frame if frame is None else frame
    if frame not in ("tank", "lab"):
        raise InputError(f"view frame {frame!r}: choose from tank, lab")
    motion = _motion(case)
    lo = np.asarray(case.tank.origin, dtype=float)
    hi = lo + np.asarray(case.tank.size, dtype=float)
    rest = np.array([[lo[0], lo[2]], [hi[0], lo[2]], [hi[0], hi[2]], [lo[0], hi[2]], [lo[0], lo[2]]])
    for t, pos, vel in frames:
        pos, vel = np.asarray(pos, dtype=float), np.asarray(vel, dtype=float)
        pose = None if motion is None or motion.tank is None else motion.tank_pose(t)
        if pose is None:
            yield t, pos, np.linalg.norm(vel, axis=1), rest
        elif frame == "tank":
            rel = vel - pose.point_velocity(pos)
            yield t, to_tank_frame(pose, pos), np.linalg.norm(rel @ pose.rotation, axis=1), rest
        else:
            corners = motion.tank_corners(t)
            yield t, pos, np.linalg.norm(vel, axis=1), corners[_FACE][:, [0, 2]]


def snapshot_frames(path: Path):
    """``(t, pos, vel)`` of every snapshot of ``snapshots.h5`` (particles in id order)."""
    from rbcsph.io import SnapshotFile

    if not Path(path).exists():
        return
    with SnapshotFile(path, mode="r") as f:
        for step in f.steps():
            _, t, arrays = f.read_snapshot(step)
            order = np.argsort(arrays["ids"], kind="stable")
            yield t, arrays["pos"][order], arrays["vel"][order]


def _limits(outlines, pad: float):
    pts = np.vstack(outlines)
    return (pts[:, 0].min() - pad, pts[:, 0].max() + pad), (pts[:, 1].min() - pad, pts[:, 1].max() + pad)


def _draw(ax, pos, speed, outline, vmax):
    order = np.argsort(-pos[:, 1], kind="stable")
    sc = ax.scatter(pos[order, 0], pos[order, 2], c=speed[order], s=1.0, cmap="viridis", vmin=0.0, vmax=vmax,
                    linewidths=0)
    (line,) = ax.plot(outline[:, 0], outline[:, 1], color="k", lw=1.0)
    ax.set_aspect("equal")
    return sc, line


def plot_views(frames: list, out_path, title: str, spacing: float, frame: str, ncols: int = 3) -> Path:
    """A grid of x-z side views of ``frames`` (from :func:`view_frames`), one colour scale."""
    from matplotlib.figure import Figure

    from rbcsph.analysis._figures import save_figure
    from rbcsph.analysis.dam_break import _size_markers

    if not frames:
        raise InputError("plot_views needs at least one frame")
    vmax = max(float(np.max(s)) if s.size else 0.0 for _, _, s, _ in frames) or 1.0
    (x0, x1), (z0, z1) = _limits([o for *_, o in frames], 0.02 * float(np.ptp(frames[0][3][:, 0])))
    ncols = max(1, min(ncols, len(frames)))
    nrows = math.ceil(len(frames) / ncols)
    fig = Figure(figsize=(3.6 * ncols + 1.0, 3.6 * (z1 - z0) / (x1 - x0) * nrows + 1.0), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    scatters = []
    for i, (t, pos, speed, outline) in enumerate(frames):
        sc, _ = _draw(axes[i], pos, speed, outline, vmax)
        scatters.append(sc)
        axes[i].set(xlim=(x0, x1), ylim=(z0, z1))
        axes[i].set_title(f"t = {t:.2f} s", fontsize=9)
    for ax in axes[len(frames):]:
        ax.set_visible(False)
    label = "speed relative to the tank (m/s)" if frame == "tank" else "speed (m/s)"
    fig.colorbar(scatters[0], ax=list(axes[: len(frames)]), label=label, shrink=0.9)
    fig.suptitle(f"{title}: x-z side views in the {frame}'s frame (whole width projected)", fontsize=10)
    _size_markers(fig, axes[0], scatters, spacing, x1 - x0)
    return save_figure(fig, out_path)


def animate(frames: list, out_path, title: str, spacing: float, frame: str, fps: int = 20) -> Path:
    """An animated GIF of the x-z side view of ``frames`` (from :func:`view_frames`)."""
    import imageio.v3 as iio
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from rbcsph.analysis.dam_break import _size_markers

    if not frames:
        raise InputError("animate needs at least one frame")
    vmax = max(float(np.max(s)) if s.size else 0.0 for _, _, s, _ in frames) or 1.0
    (x0, x1), (z0, z1) = _limits([o for *_, o in frames], 0.02 * float(np.ptp(frames[0][3][:, 0])))
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(5.5, 5.5 * (z1 - z0) / (x1 - x0) + 0.8), dpi=80, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    with iio.imopen(out_path, "w", plugin="pillow") as writer:
        for n, (t, pos, speed, outline) in enumerate(frames):
            if n == 0:
                sc, line = _draw(ax, pos, speed, outline, vmax)
                ax.set(xlim=(x0, x1), ylim=(z0, z1), xlabel="x (m)", ylabel="z (m)")
                fig.colorbar(sc, ax=ax, shrink=0.8,
                             label="speed relative to the tank (m/s)" if frame == "tank" else "speed (m/s)")
                _size_markers(fig, ax, [sc], spacing, x1 - x0)
                fig.set_layout_engine("none")
            else:
                order = np.argsort(-pos[:, 1], kind="stable")
                sc.set_offsets(pos[order][:, [0, 2]])
                sc.set_array(speed[order])
                line.set_data(outline[:, 0], outline[:, 1])
            ax.set_title(f"{title} ({frame} frame), t = {t:.2f} s", fontsize=9)
            fig.canvas.draw()
            writer.write(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy(), duration=round(1000.0 / fps), loop=0)
    return out_path


def draw_case_views(case: Case, snapshots: Path, out: Path, stem: str, panels: int = 6,
                    max_frames: int = 120, frame: str | None = None) -> list[Path]:
    """``STEM_side_views.png`` (``panels`` instants spread over the run) and ``STEM.gif`` (at most
    ``max_frames``) in ``out`` from a run's ``snapshots.h5``, in the frame ``frame`` (default
    ``output.view_frame``); nothing if there are no snapshots."""
    frame = case.output.view_frame if frame is None else frame
    raw = list(snapshot_frames(snapshots))
    if not raw:
        return []
    frames = list(view_frames(case, raw, frame))
    out = Path(out)
    pick = np.unique(np.linspace(0, len(frames) - 1, min(panels, len(frames))).round().astype(int))
    gif = np.unique(np.linspace(0, len(frames) - 1, min(max_frames, len(frames))).round().astype(int))
    return [plot_views([frames[i] for i in pick], out / f"{stem}_side_views.png", case.name, case.spacing, frame),
            animate([frames[i] for i in gif], out / f"{stem}.gif", case.name, case.spacing, frame)]
