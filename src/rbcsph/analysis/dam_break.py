"""Dam break (paper section 3.2): surge front, residual column, comparison with experiment, figures.

The 3-D dam break of Fraga Filho et al. releases a water column of length ``a = 0.114 m`` (x), width
0.228 m (y, the whole tank) and height ``H0 = 2 a = 0.228 m`` (z) standing against the back wall
``x = 0`` of a 0.420 m x 0.228 m x 0.440 m tank. Its reference is the plane collapse experiment of
Martin & Moyce (1952) with the same aspect ratio ``n^2 = H0 / a = 2``, whose two tables ship in
``rbcsph/data/`` (header comments give the source and the Froude scaling to ``a = 0.114 m``):

- surge front: ``Z = x / a`` against ``T = t sqrt(2 g / a)``;
- residual column height at the back wall: ``eta / H0`` against ``tau = t sqrt(g / a)``.

Everything here works on particle clouds ``pos`` of shape ``(N, 3)`` and on time series; nothing needs
the solver. Figures are drawn with matplotlib's object API (``Figure``, rendered by Agg), never with
``pyplot``, so no global state is touched.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Sequence
from importlib import resources
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from rbcsph.analysis._figures import DPI, save_figure
from matplotlib.ticker import FuncFormatter, NullLocator
from scipy.spatial import cKDTree

from rbcsph.errors import InputError

#: Scale of the reference tables (``t_s``, ``x_m``, ``eta_m`` columns): column length a, height H0, g.
REFERENCE_A = 0.114
REFERENCE_H0 = 0.228
REFERENCE_G = 9.81

FRONT_FILE = "martin_moyce_1952_n2_front.csv"
HEIGHT_FILE = "martin_moyce_1952_n2_height.csv"

_EXPERIMENT_LABEL = "Martin & Moyce (1952), $n^2 = 2$"


# --------------------------------------------------------------------------------------------------
# Measurements on a particle cloud
# --------------------------------------------------------------------------------------------------
def _positions(pos) -> np.ndarray:
    arr = np.asarray(pos, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InputError(f"pos must have shape (N, 3), got {arr.shape}")
    return arr


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise InputError(f"{name} must be a positive finite number, got {value}")
    return value


def _connected_extent(coords: np.ndarray, max_gap: float) -> float:
    """Largest coordinate reached walking up from the smallest one with no gap wider than max_gap."""
    s = np.sort(coords)
    breaks = np.flatnonzero(np.diff(s) > max_gap)
    return float(s[breaks[0]] if breaks.size else s[-1])


def front_position(pos, spacing: float, floor_z: float = 0.0, wall_x: float = 0.0, *,
                   band: float = 2.0, max_gap: float = 2.0) -> float:
    """Surge-front position on the floor, measured from the back wall (the experiment's convention).

    Rule, as implemented:

    1. keep the particles whose centre lies within ``band`` spacings of the floor,
       ``z - floor_z <= band * spacing`` (default two spacings);
    2. sort their x; walk from the smallest x (the foot of the column at the back wall) in increasing x
       and stop before the first gap between consecutive x wider than ``max_gap * spacing`` (default
       two spacings): particles past that gap (droplets, detached splashes, a jet landing ahead) are
       ignored, however many there are;
    3. return ``x_last + spacing / 2 - wall_x``: the last connected centre plus half a spacing, i.e. the
       edge of that particle's volume.

    With this half-spacing convention a block of particles on a lattice with centres at
    ``wall_x + spacing/2, ..., wall_x + L - spacing/2`` gives exactly ``L`` (so ``a`` at t = 0).
    Returns ``nan`` when no particle lies near the floor.
    """
    p = _positions(pos)
    spacing = _positive("spacing", spacing)
    near = p[(p[:, 2] - floor_z) <= band * spacing, 0]
    if near.size == 0:
        return float("nan")
    return _connected_extent(near, max_gap * spacing) + 0.5 * spacing - float(wall_x)


def column_height(pos, spacing: float, wall_x: float = 0.0, floor_z: float = 0.0, *,
                  band: float = 2.0, max_gap: float = 2.0) -> float:
    """Height of the residual column at the back wall, measured from the floor.

    Rule, as implemented (the same as :func:`front_position`, turned by 90 degrees):

    1. keep the particles whose centre lies within ``band`` spacings of the back wall,
       ``x - wall_x <= band * spacing`` (default two spacings);
    2. sort their z; walk up from the lowest and stop before the first gap in z wider than
       ``max_gap * spacing`` (default two spacings): droplets and splashes detached above the column
       are ignored;
    3. return ``z_last + spacing / 2 - floor_z`` (top edge of the last connected particle).

    A lattice block with centres at ``floor_z + spacing/2, ..., floor_z + H - spacing/2`` gives exactly
    ``H``. Returns ``nan`` when no particle lies near the wall.
    """
    p = _positions(pos)
    spacing = _positive("spacing", spacing)
    near = p[(p[:, 0] - wall_x) <= band * spacing, 2]
    if near.size == 0:
        return float("nan")
    return _connected_extent(near, max_gap * spacing) + 0.5 * spacing - float(floor_z)


# --------------------------------------------------------------------------------------------------
# Experimental reference
# --------------------------------------------------------------------------------------------------
def _read_table(name: str) -> tuple[dict[str, list[str]], list[str]]:
    text = (resources.files("rbcsph") / "data" / name).read_text(encoding="utf-8")
    comments, rows = [], []
    for line in text.splitlines():
        if line.startswith("#"):
            comments.append(line[1:].strip())
        elif line.strip():
            rows.append([cell.strip() for cell in line.split(",")])
    header, body = rows[0], rows[1:]
    return {h: [r[i] for r in body] for i, h in enumerate(header)}, comments


def load_reference() -> dict:
    """The Martin & Moyce (1952) tables for ``n^2 = 2``, read from ``rbcsph/data/``.

    Returns a dict::

        {"front":  {"T", "Z", "t_s", "x_m", "inside_tank"},   # arrays; inside_tank is bool
         "height": {"tau", "H", "t_s", "eta_m"},               # H = eta / H0
         "a": 0.114, "H0": 0.228, "g": 9.81,                   # scale of the t_s, x_m, eta_m columns
         "notes": {"front": [...], "height": [...]}}           # the files' header comments (source)

    ``T = t sqrt(2 g / a)``, ``Z = x / a``, ``tau = t sqrt(g / a)``; ``inside_tank`` is False where the
    scaled front lies beyond the far wall of the 0.42 m tank.
    """
    f, f_notes = _read_table(FRONT_FILE)
    h, h_notes = _read_table(HEIGHT_FILE)
    front = {
        "T": np.array(f["T_tsqrt2g_over_a"], dtype=float),
        "Z": np.array(f["Z_x_over_a"], dtype=float),
        "t_s": np.array(f["t_s_for_a0114"], dtype=float),
        "x_m": np.array(f["x_m_for_a0114"], dtype=float),
        "inside_tank": np.array([v.lower() == "yes" for v in f["inside_tank_0p42m"]], dtype=bool),
    }
    height = {
        "tau": np.array(h["tau_tsqrtg_over_a"], dtype=float),
        "H": np.array(h["H_eta_over_2a"], dtype=float),
        "t_s": np.array(h["t_s_for_a0114"], dtype=float),
        "eta_m": np.array(h["eta_m_for_a0114"], dtype=float),
    }
    return {"front": front, "height": height, "a": REFERENCE_A, "H0": REFERENCE_H0,
            "g": REFERENCE_G, "notes": {"front": f_notes, "height": h_notes}}


# --------------------------------------------------------------------------------------------------
# Comparison with experiment
# --------------------------------------------------------------------------------------------------
def _finite_series(t, y, name: str) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if t.shape != y.shape:
        raise InputError(f"t and {name} must have the same length, got {t.size} and {y.size}")
    keep = np.isfinite(t) & np.isfinite(y)
    t, y = t[keep], y[keep]
    order = np.argsort(t, kind="stable")
    return t[order], y[order]


def _difference_stats(prefix: str, diff: np.ndarray, a: float) -> dict:
    n = int(diff.size)
    if n == 0:
        stats = dict.fromkeys(("rms_m", "max_m", "mean_m", "rms_over_a", "max_over_a"))
    else:
        rms = float(np.sqrt(np.mean(diff**2)))
        largest = float(np.max(np.abs(diff)))
        stats = {"rms_m": rms, "max_m": largest, "mean_m": float(np.mean(diff)),
                 "rms_over_a": rms / a, "max_over_a": largest / a}
    stats["n_points"] = n
    return {f"{prefix}_{k}": v for k, v in stats.items()}


def compare_with_experiment(t, front, height, a: float = 0.114, tank_length: float = 0.42,
                            height_t_max: float = 0.3, *, far_wall_margin: float = 0.005) -> dict:
    """Differences between simulated front / height series and the Martin & Moyce points.

    The simulated series (``t`` in s, ``front`` and ``height`` in m, any order, NaNs dropped) are
    linearly interpolated at the experimental times ``t_s`` of :func:`load_reference`; experimental
    points outside the simulated time range are not used (no extrapolation). Differences are
    *simulation minus experiment*.

    - Front: only points flagged ``inside_tank`` and earlier than the first simulated time at which
      ``front >= tank_length - far_wall_margin`` (the simulated front has reached the far wall).
    - Height: only points with ``t_s <= height_t_max`` (later the wave reflected from the far wall
      is back at the column).

    Returns a JSON-serialisable dict of floats/ints: for ``q`` in ``front``, ``height``:
    ``q_rms_m``, ``q_max_m`` (largest |difference|), ``q_mean_m`` (signed mean), ``q_rms_over_a``,
    ``q_max_over_a``, ``q_n_points``; the metrics are ``None`` when no point is usable. Also
    ``front_t_far_wall_s`` (``None`` if never reached) and the parameters used.
    """
    a = _positive("a", a)
    tank_length = _positive("tank_length", tank_length)
    ref = load_reference()
    tf, xf = _finite_series(t, front, "front")
    th, yh = _finite_series(t, height, "height")

    hit = np.flatnonzero(xf >= tank_length - far_wall_margin)
    t_far_wall = float(tf[hit[0]]) if hit.size else None

    fr = ref["front"]
    use = fr["inside_tank"].copy()
    if tf.size:
        use &= (fr["t_s"] >= tf[0]) & (fr["t_s"] <= tf[-1])
    else:
        use[:] = False
    if t_far_wall is not None:
        use &= fr["t_s"] < t_far_wall
    diff_front = np.interp(fr["t_s"][use], tf, xf) - fr["x_m"][use] if use.any() else np.empty(0)

    hr = ref["height"]
    use_h = hr["t_s"] <= height_t_max
    if th.size:
        use_h &= (hr["t_s"] >= th[0]) & (hr["t_s"] <= th[-1])
    else:
        use_h[:] = False
    diff_height = (np.interp(hr["t_s"][use_h], th, yh) - hr["eta_m"][use_h]
                   if use_h.any() else np.empty(0))

    out = {}
    out.update(_difference_stats("front", diff_front, a))
    out["front_t_far_wall_s"] = t_far_wall
    out.update(_difference_stats("height", diff_height, a))
    out.update({"a_m": a, "tank_length_m": tank_length, "height_t_max_s": float(height_t_max),
                "far_wall_margin_m": float(far_wall_margin)})
    return out


# --------------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------------
_save = save_figure


def _run_series(run: dict, key: str):
    if run.get(key) is None:
        return None
    return _finite_series(run["t"], run[key], key)


_RUN_STYLES = ["-", "--", "-.", ":"]


class _Experiment:
    """Martin & Moyce's points, with their times rescaled to this ``a`` by Froude similarity.

    ``t_front = T / sqrt(2 g / a)`` and ``t_height = tau / sqrt(g / a)`` (the identity for the defaults);
    ``inside``: front points inside the tank; ``early``: height points at ``t <= height_t_max``."""

    def __init__(self, a: float, g: float, height_t_max: float):
        ref = load_reference()
        self.front, self.height = ref["front"], ref["height"]
        self.t_front = self.front["T"] / math.sqrt(2.0 * g / a)
        self.t_height = self.height["tau"] / math.sqrt(g / a)
        self.inside = self.front["inside_tank"]
        self.early = self.t_height <= height_t_max
        self.height_t_max = height_t_max

    def plot_front(self, ax, x, y) -> None:
        """The front points, those beyond the far wall drawn open."""
        inside = self.inside
        ax.plot(x[inside], y[inside], "ko", ms=5, label=_EXPERIMENT_LABEL)
        if (~inside).any():
            ax.plot(x[~inside], y[~inside], "o", mfc="none", mec="k", ms=5,
                    label="experiment beyond the far wall (not comparable)")

    def plot_height(self, ax, x, y) -> None:
        """The height points, those after ``height_t_max`` drawn open."""
        early = self.early
        ax.plot(x[early], y[early], "ks", ms=5, label=_EXPERIMENT_LABEL)
        if (~early).any():
            ax.plot(x[~early], y[~early], "s", mfc="none", mec="k", ms=5,
                    label=f"experiment after t = {self.height_t_max:g} s (reflected wave, not compared)")


def _plot_runs(ax, runs: list[dict], key: str, tscale: float, yscale: float) -> None:
    """Each run's ``key`` series against time, scaled by ``tscale`` (time) and ``yscale`` (value)."""
    for i, run in enumerate(runs):
        series = _run_series(run, key)
        if series is not None:
            ax.plot(series[0] * tscale, series[1] * yscale, _RUN_STYLES[i % len(_RUN_STYLES)],
                    color=f"C{i}", lw=1.6, label=str(run.get("label", f"run {i + 1}")))


def _front_figure(runs, exp: _Experiment, a: float, H0: float, tank_length: float) -> Figure:
    """x_front(t) in metres, the far wall dotted."""
    fig = Figure(figsize=(6.4, 4.4), layout="constrained")
    ax = fig.add_subplot()
    _plot_runs(ax, runs, "front", 1.0, 1.0)
    exp.plot_front(ax, exp.t_front, exp.front["Z"] * a)
    ax.axhline(tank_length, color="0.4", ls=":", lw=1, label=f"far wall, x = {tank_length:g} m")
    ax.set(xlabel="time t (s)", ylabel="surge-front position x (m)", xlim=(0, None), ylim=(0, None),
           title=f"Dam break: surge front (a = {a:g} m, H0 = {H0:g} m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    return fig


def _height_figure(runs, exp: _Experiment, a: float, H0: float) -> Figure:
    """eta(t) in metres."""
    fig = Figure(figsize=(6.4, 4.4), layout="constrained")
    ax = fig.add_subplot()
    _plot_runs(ax, runs, "height", 1.0, 1.0)
    exp.plot_height(ax, exp.t_height, exp.height["H"] * H0)
    ax.set(xlabel="time t (s)", ylabel="residual column height η at x = 0 (m)", xlim=(0, None),
           ylim=(0, None), title=f"Dam break: residual column height (a = {a:g} m, H0 = {H0:g} m)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    return fig


def _dimensionless_figure(runs, exp: _Experiment, a: float, H0: float, g: float,
                          tank_length: float) -> Figure:
    """Z = x/a against T = t sqrt(2g/a) and eta/H0 against tau = t sqrt(g/a), the points as tabulated."""
    fig = Figure(figsize=(11.0, 4.4), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    _plot_runs(ax1, runs, "front", math.sqrt(2.0 * g / a), 1.0 / a)
    exp.plot_front(ax1, exp.front["T"], exp.front["Z"])
    ax1.axhline(tank_length / a, color="0.4", ls=":", lw=1, label="far wall")
    ax1.set(xlabel=r"$T = t\,\sqrt{2g/a}$", ylabel=r"$Z = x_{front}/a$", xlim=(0, None),
            ylim=(0, None), title="Surge front (dimensionless)")
    ax1.grid(alpha=0.3)
    ax1.legend(fontsize=8, loc="lower right")
    _plot_runs(ax2, runs, "height", math.sqrt(g / a), 1.0 / H0)
    exp.plot_height(ax2, exp.height["tau"], exp.height["H"])
    ax2.set(xlabel=r"$\tau = t\,\sqrt{g/a}$", ylabel=r"$\eta / H_0$", xlim=(0, None),
            ylim=(0, 1.05), title="Residual column height (dimensionless)")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="upper right")
    fig.suptitle(f"Dam break against Martin & Moyce (1952), aspect ratio H0/a = {H0 / a:g}")
    return fig


def plot_front_height(runs: list[dict], out_dir, *, a: float = 0.114, H0: float = 0.228,
                      g: float = 9.81, tank_length: float = 0.42,
                      height_t_max: float = 0.3) -> list[Path]:
    """Front and residual-column height of one or more runs against Martin & Moyce (1952).

    ``runs``: dicts with ``label``, ``t`` (s), ``front`` (m) and ``height`` (m; may be missing/None).
    Writes three PNGs into ``out_dir`` and returns their paths:

    - ``dam_break_front.png``: x_front(t) in metres, experiment scaled to ``a`` (points beyond the
      far wall drawn open), far wall drawn dotted;
    - ``dam_break_height.png``: eta(t) in metres (experimental points after ``height_t_max``, not
      used by :func:`compare_with_experiment`, drawn open);
    - ``dam_break_dimensionless.png``: ``Z = x/a`` vs ``T = t sqrt(2g/a)`` and ``eta/H0`` vs
      ``tau = t sqrt(g/a)``, with the experimental points as tabulated (no scaling).
    """
    out_dir = Path(out_dir)
    exp = _Experiment(a, g, height_t_max)
    return [_save(_front_figure(runs, exp, a, H0, tank_length), out_dir / "dam_break_front.png"),
            _save(_height_figure(runs, exp, a, H0), out_dir / "dam_break_height.png"),
            _save(_dimensionless_figure(runs, exp, a, H0, g, tank_length),
                  out_dir / "dam_break_dimensionless.png")]


def _typical_spacing(pos: np.ndarray) -> float:
    """Median nearest-neighbour distance (on at most 2000 particles): the particle size to draw."""
    if pos.shape[0] < 2:
        return 0.01
    rng = np.random.default_rng(0)
    sample = rng.choice(pos.shape[0], size=min(2000, pos.shape[0]), replace=False)
    d, _ = cKDTree(pos).query(pos[sample], k=2)
    s = float(np.median(d[:, 1]))
    return s if s > 0 else 0.01


def _draw_side_view(ax, pos: np.ndarray, speed: np.ndarray, tank, vmax: float):
    """x-z projection seen from y < 0 (nearest particles drawn last), with the tank outline."""
    lx, _, lz = tank
    order = np.argsort(-pos[:, 1], kind="stable")
    sc = ax.scatter(pos[order, 0], pos[order, 2], c=speed[order], s=1.0, cmap="viridis",
                    vmin=0.0, vmax=vmax, linewidths=0)
    ax.plot([0, 0, lx, lx], [lz, 0, 0, lz], color="k", lw=1.2)
    ax.plot([0, lx], [lz, lz], color="k", lw=0.6, ls=":")
    pad = 0.02 * lx
    ax.set_xlim(-pad, lx + pad)
    ax.set_ylim(-pad, lz + pad)
    ax.set_aspect("equal")
    return sc


def _size_markers(fig: Figure, ax, scatters, spacing: float, lx: float) -> None:
    """Give markers the on-screen diameter of one particle spacing (after the final layout)."""
    fig.draw_without_rendering()
    width_pt = ax.get_window_extent().width * 72.0 / fig.dpi
    x0, x1 = ax.get_xlim()
    diameter_pt = spacing * width_pt / (x1 - x0)
    for sc in scatters:
        sc.set_sizes([max(diameter_pt, 0.5) ** 2])


def _frame(frame) -> tuple[float, np.ndarray, np.ndarray]:
    t, pos, speed = frame
    pos = _positions(pos)
    speed = np.asarray(speed, dtype=float).ravel()
    if speed.size != pos.shape[0]:
        raise InputError(f"speed has {speed.size} values for {pos.shape[0]} particles")
    return float(t), pos, speed


def plot_side_views(frames: Sequence, out_path, tank=(0.42, 0.228, 0.44), *, ncols: int = 3,
                    vmax: float | None = None, spacing: float | None = None) -> Path:
    """Grid of x-z side views of the dam break (like the paper's Figs. 11-12).

    ``frames``: a sequence of ``(t, pos, speed)`` (s, ``(N, 3)`` m, ``(N,)`` m/s), one panel each in
    the order given (pass the frames at t = 0.1, 0.2, ..., 0.6 s for the paper's figure). The whole
    depth y is projected; the nearest particles are drawn on top. One colour bar is shared, from 0 to
    ``vmax`` (default: the largest speed of all frames). Markers have the diameter of ``spacing``
    (default: the median nearest-neighbour distance of the first frame). Returns ``out_path``.
    """
    frames = [_frame(f) for f in frames]
    if not frames:
        raise InputError("plot_side_views needs at least one frame")
    lx, _, lz = (float(v) for v in tank)
    if vmax is None:
        vmax = max(float(np.max(s)) if s.size else 0.0 for _, _, s in frames)
    vmax = vmax if vmax > 0 else 1.0
    if spacing is None:
        spacing = _typical_spacing(frames[0][1])

    ncols = max(1, min(ncols, len(frames)))
    nrows = math.ceil(len(frames) / ncols)
    panel_w = 3.4
    fig = Figure(figsize=(panel_w * ncols + 1.0, panel_w * lz / lx * nrows + 0.9),
                 layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    scatters = []
    for i, (t, pos, speed) in enumerate(frames):
        ax = axes[i]
        scatters.append(_draw_side_view(ax, pos, speed, tank, vmax))
        ax.set_title(f"t = {t:.2f} s", fontsize=10)
        if i % ncols == 0:
            ax.set_ylabel("z (m)")
        if i >= len(frames) - ncols:
            ax.set_xlabel("x (m)")
    for ax in axes[len(frames):]:
        ax.set_visible(False)
    fig.colorbar(scatters[0], ax=list(axes[: len(frames)]), label="speed |v| (m/s)",
                 shrink=0.9, extend="max")
    fig.suptitle("3-D dam break: side views (x–z, whole depth projected), particles coloured by speed")
    _size_markers(fig, axes[0], scatters, spacing, lx)
    return _save(fig, out_path)


def make_animation(frames_iterable: Iterable, out_path_gif, tank=(0.42, 0.228, 0.44),
                   fps: int = 20, *, max_frames: int = 150, vmax: float | None = None,
                   spacing: float | None = None, g: float = 9.81) -> Path:
    """Write an animated GIF of the x-z side view coloured by speed.

    ``frames_iterable`` yields ``(t, pos, speed)``; it is consumed lazily (one frame in memory). If it
    is a sequence longer than ``max_frames`` (default 150) it is subsampled evenly to ``max_frames``;
    a plain iterator is cut after ``max_frames`` (with a warning). Images are 400 x ~360 pixels. The
    colour scale runs from 0 to ``vmax`` (default ``sqrt(2 g z_top)``, the free-fall speed from the
    highest particle of the first frame, ~2.1 m/s for H0 = 0.228 m). Returns ``out_path_gif``.
    """
    import imageio.v3 as iio

    if fps <= 0:
        raise InputError(f"fps must be positive, got {fps}")
    if isinstance(frames_iterable, Sequence) and len(frames_iterable) > max_frames:
        idx = np.unique(np.linspace(0, len(frames_iterable) - 1, max_frames).round().astype(int))
        frames_iterable = [frames_iterable[i] for i in idx]
    lx, _, lz = (float(v) for v in tank)
    out_path_gif = Path(out_path_gif)
    out_path_gif.parent.mkdir(parents=True, exist_ok=True)

    fig = Figure(figsize=(5.0, 5.0 * lz / lx * 0.8 + 0.5), dpi=80, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    n = 0
    with iio.imopen(out_path_gif, "w", plugin="pillow") as writer:
        for frame in frames_iterable:
            if n == max_frames:
                warnings.warn(f"make_animation: stopped after max_frames = {max_frames} frames",
                              stacklevel=2)
                break
            t, pos, speed = _frame(frame)
            if n == 0:
                if vmax is None:
                    top = float(np.max(pos[:, 2])) if pos.size else 0.0
                    vmax = math.sqrt(2.0 * g * top) if top > 0 else 1.0
                if spacing is None:
                    spacing = _typical_spacing(pos)
                sc = _draw_side_view(ax, pos, speed, tank, vmax)
                fig.colorbar(sc, ax=ax, label="speed |v| (m/s)", shrink=0.8, extend="max")
                ax.set(xlabel="x (m)", ylabel="z (m)")
                _size_markers(fig, ax, [sc], spacing, lx)
                fig.set_layout_engine("none")  # freeze the layout: every image the same size
            else:
                order = np.argsort(-pos[:, 1], kind="stable")
                sc.set_offsets(pos[order][:, [0, 2]])
                sc.set_array(speed[order])
            ax.set_title(f"3-D dam break, t = {t:.3f} s", fontsize=10)
            fig.canvas.draw()
            image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
            writer.write(image, duration=round(1000.0 / fps), loop=0)
            n += 1
    if n == 0:
        out_path_gif.unlink(missing_ok=True)
        raise InputError("make_animation needs at least one frame")
    return out_path_gif


def plot_resolution_study(results: list[dict], out_path, *, a: float = 0.114) -> Path:
    """RMS differences from experiment against particle spacing (log-log).

    ``results``: dicts with ``spacing`` (m), ``front_rms`` and ``height_rms`` (m; ``None``/NaN
    skipped), e.g. built from :func:`compare_with_experiment` (``front_rms_m``, ``height_rms_m``).
    A dotted first-order guide passes through the finest front point; the right axis gives the RMS
    relative to ``a``. Returns ``out_path``.
    """
    if not results:
        raise InputError("plot_resolution_study needs at least one result")

    def column(key):
        return np.array([np.nan if r.get(key) is None else float(r[key]) for r in results])

    dx = column("spacing") * 1e3
    order = np.argsort(dx)
    dx = dx[order]
    fig = Figure(figsize=(6.4, 4.6), layout="constrained")
    ax = fig.add_subplot()
    for key, marker, name in (("front_rms", "o-", "surge front x"),
                              ("height_rms", "s--", "column height η (t ≤ 0.3 s)")):
        y = column(key)[order] * 1e3
        ok = np.isfinite(y) & np.isfinite(dx) & (y > 0)
        if ok.any():
            ax.plot(dx[ok], y[ok], marker, ms=6, label=name)
            if key == "front_rms":
                x0, y0 = dx[ok][0], y[ok][0]
                guide = np.array([x0, dx[ok][-1] if ok.sum() > 1 else 2 * x0])
                ax.plot(guide, y0 * guide / x0, "k:", lw=1, label="first order (∝ dx)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set(xlabel="particle spacing dx (mm)", ylabel="RMS difference from experiment (mm)",
           title="Dam break: resolution study against Martin & Moyce (1952)")
    ax.set_xticks(dx[np.isfinite(dx)], labels=[f"{v:g}" for v in dx[np.isfinite(dx)]])
    ax.xaxis.set_minor_locator(NullLocator())
    sec = ax.secondary_yaxis("right", functions=(lambda v: v / (a * 1e3) * 100.0,
                                                 lambda v: v * (a * 1e3) / 100.0))
    sec.set_ylabel(f"RMS / a (%), a = {a:g} m")
    plain = FuncFormatter(lambda v, _: f"{v:g}")
    for axis in (ax.yaxis, sec.yaxis):
        axis.set_major_formatter(plain)
        axis.set_minor_formatter(plain)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return _save(fig, out_path)
