"""Post-processing: dam-break measurements, comparison with Martin & Moyce (1952), hydrostatic errors
and figures, all on synthetic particle clouds (no solver)."""

from __future__ import annotations

import json
import warnings

import imageio.v3 as iio
import numpy as np
import pytest

from rbcsph.analysis import (
    column_height,
    compare_with_experiment,
    front_position,
    hydrostatic_pressure,
    load_reference,
    make_animation,
    plot_front_height,
    plot_pressure_fields,
    plot_pressure_vs_depth,
    plot_resolution_study,
    plot_side_views,
    pressure_errors,
)
from rbcsph.errors import InputError

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def lattice_block(lengths, spacing, origin=(0.0, 0.0, 0.0)):
    """Cell-centred lattice filling the box origin + [0, lengths]: centres at spacing/2 + k spacing."""
    axes = [o + spacing * (np.arange(round(n / spacing)) + 0.5) for o, n in zip(origin, lengths)]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grid], axis=1)


def assert_png(path):
    data = path.read_bytes()
    assert len(data) > 1000 and data.startswith(PNG_SIGNATURE)


# --------------------------------------------------------------------------------------------------
# front and column height
# --------------------------------------------------------------------------------------------------
DX = 0.01


def test_block_gives_its_length_and_height():
    """A lattice block of length L and height H: front = L and height = H exactly (the last centre
    plus half a spacing), also for a shifted wall and floor."""
    block = lattice_block((0.12, 0.05, 0.24), DX)
    assert front_position(block, DX) == pytest.approx(0.12, abs=1e-12)
    assert column_height(block, DX) == pytest.approx(0.24, abs=1e-12)
    shifted = lattice_block((0.12, 0.05, 0.24), DX, origin=(0.3, 0.0, -0.1))
    assert front_position(shifted, DX, floor_z=-0.1, wall_x=0.3) == pytest.approx(0.12, abs=1e-12)
    assert column_height(shifted, DX, wall_x=0.3, floor_z=-0.1) == pytest.approx(0.24, abs=1e-12)


def test_isolated_droplets_do_not_move_front_or_height():
    block = lattice_block((0.12, 0.05, 0.24), DX)
    drops = np.array([[0.35, 0.02, 0.005],     # on the floor far ahead of the front
                      [0.36, 0.02, 0.012],
                      [0.005, 0.02, 0.40]])    # splash above the column at the wall
    cloud = np.vstack([block, drops])
    assert front_position(cloud, DX) == pytest.approx(0.12, abs=1e-12)
    assert column_height(cloud, DX) == pytest.approx(0.24, abs=1e-12)


def test_connected_particle_extends_front():
    """The rule: a particle within two spacings of the last connected one belongs to the front."""
    block = lattice_block((0.12, 0.05, 0.24), DX)
    tip = np.array([[0.115 + 1.5 * DX, 0.02, 0.005]])
    assert front_position(np.vstack([block, tip]), DX) == pytest.approx(0.115 + 2.0 * DX)


def test_front_and_height_without_particles_nearby_are_nan():
    high = lattice_block((0.1, 0.1, 0.1), DX, origin=(0.2, 0.0, 0.2))
    assert np.isnan(front_position(high, DX))
    assert np.isnan(column_height(high, DX))


@pytest.mark.parametrize("pos, spacing", [(np.zeros((4, 2)), DX), (np.zeros((4, 3)), 0.0),
                                          (np.zeros((4, 3)), -1.0)])
def test_bad_input_raises_input_error(pos, spacing):
    with pytest.raises(InputError):
        front_position(pos, spacing)


# --------------------------------------------------------------------------------------------------
# reference data and comparison
# --------------------------------------------------------------------------------------------------
def test_reference_tables_are_consistent():
    ref = load_reference()
    fr, hr = ref["front"], ref["height"]
    a, g, h0 = ref["a"], ref["g"], ref["H0"]
    assert fr["t_s"].size == 15 and hr["t_s"].size == 17
    assert fr["inside_tank"].sum() == 13 and not fr["inside_tank"][-2:].any()
    np.testing.assert_allclose(fr["T"], fr["t_s"] * np.sqrt(2 * g / a), atol=1e-4)
    np.testing.assert_allclose(fr["x_m"], fr["Z"] * a, atol=1e-6)
    np.testing.assert_allclose(hr["tau"], hr["t_s"] * np.sqrt(g / a), atol=1e-4)
    np.testing.assert_allclose(hr["eta_m"], hr["H"] * h0, atol=1e-6)
    assert any("Martin" in line for line in ref["notes"]["front"])
    assert any("Martin" in line for line in ref["notes"]["height"])


def shifted_reference(front_offset, height_offset):
    """Simulated series = the experiment shifted by constant offsets, sampled at every
    experimental time (so linear interpolation is exact there)."""
    ref = load_reference()
    fr, hr = ref["front"], ref["height"]
    t = np.union1d(np.union1d(fr["t_s"], hr["t_s"]), [0.0])
    front = np.interp(t, fr["t_s"], fr["x_m"]) + front_offset
    height = np.interp(t, hr["t_s"], hr["eta_m"]) + height_offset
    return t, front, height


def test_shifted_reference_gives_the_offset():
    t, front, height = shifted_reference(0.01, -0.004)
    out = compare_with_experiment(t, front, height, tank_length=10.0)
    assert out["front_n_points"] == 13            # inside-tank points only
    assert out["front_rms_m"] == pytest.approx(0.01)
    assert out["front_max_m"] == pytest.approx(0.01)
    assert out["front_mean_m"] == pytest.approx(0.01)
    assert out["front_rms_over_a"] == pytest.approx(0.01 / 0.114)
    assert out["front_t_far_wall_s"] is None
    assert out["height_n_points"] == 12           # t <= 0.3 s
    assert out["height_rms_m"] == pytest.approx(0.004)
    assert out["height_mean_m"] == pytest.approx(-0.004)
    assert out["height_max_over_a"] == pytest.approx(0.004 / 0.114)
    json.dumps(out, allow_nan=False)


def test_front_points_after_reaching_far_wall_are_dropped():
    t, front, height = shifted_reference(0.01, 0.0)
    out = compare_with_experiment(t, front, height)   # 0.42 m tank, margin 5 mm
    # front + 0.01 >= 0.415 first at the experimental point x = 0.41838 m, t = 0.227153 s
    assert out["front_t_far_wall_s"] == pytest.approx(0.227153)
    assert out["front_n_points"] == 12
    assert out["front_rms_m"] == pytest.approx(0.01)


def test_no_overlap_in_time_gives_no_points():
    t = np.array([0.0, 0.01, 0.02])
    out = compare_with_experiment(t, 0.114 + 0 * t, 0.228 + 0 * t)
    assert out["front_n_points"] == 0 and out["front_rms_m"] is None
    assert out["height_n_points"] == 0 and out["height_max_m"] is None
    json.dumps(out, allow_nan=False)


# --------------------------------------------------------------------------------------------------
# hydrostatics
# --------------------------------------------------------------------------------------------------
RHO0, G, H = 1000.0, 9.81, 1.0


def test_exact_hydrostatic_field_has_zero_error():
    pos = lattice_block((1.0, 1.0, 1.0), 0.1)
    out = pressure_errors(pos, hydrostatic_pressure(pos[:, 2], RHO0, G, H), RHO0, G, H, 0.2)
    assert out["all"]["n"] == 1000 and out["interior"]["n"] == 6**3
    for group in ("all", "interior"):
        assert out[group]["rms_pa"] == pytest.approx(0.0, abs=1e-9)
        assert out[group]["max_rel"] == pytest.approx(0.0, abs=1e-12)
    assert out["scale_pa"] == pytest.approx(RHO0 * G * H)
    json.dumps(out, allow_nan=False)


def test_perturbed_field_gives_known_errors():
    pos = lattice_block((1.0, 1.0, 1.0), 0.1)
    p = hydrostatic_pressure(pos[:, 2], RHO0, G, H) + 5.0
    corner = np.argmin(pos.sum(axis=1))              # particle at (0.05, 0.05, 0.05), by a wall
    p[corner] += 100.0
    out = pressure_errors(pos, p, RHO0, G, H, 0.2)
    assert out["interior"]["rms_pa"] == pytest.approx(5.0)
    assert out["interior"]["max_pa"] == pytest.approx(5.0)
    assert out["interior"]["rms_rel"] == pytest.approx(5.0 / (RHO0 * G * H))
    assert out["all"]["max_pa"] == pytest.approx(105.0)
    expected_rms = np.sqrt((999 * 25.0 + 105.0**2) / 1000)
    assert out["all"]["rms_pa"] == pytest.approx(expected_rms)


# --------------------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------------------
def synthetic_frames(n):
    """A small collapsing block: n frames (t, pos, speed) with t from 0 to 0.6 s."""
    base = lattice_block((0.114, 0.057, 0.228), 0.019)
    frames = []
    for t in np.linspace(0.0, 0.6, n):
        stretch = 1.0 + 2.0 * t
        pos = base * np.array([stretch, 1.0, 1.0 / stretch])
        frames.append((float(t), pos, np.hypot(pos[:, 0], pos[:, 2]) * t * 4))
    return frames


def test_plot_front_height_writes_three_pngs(tmp_path):
    t, front, height = shifted_reference(0.005, -0.002)
    runs = [{"label": "shifted reference", "t": t, "front": front, "height": height},
            {"label": "front only", "t": t, "front": front - 0.01, "height": None}]
    paths = plot_front_height(runs, tmp_path / "figs")
    assert len(paths) == 3
    for path in paths:
        assert_png(path)


def test_plot_side_views_writes_png(tmp_path):
    frames = synthetic_frames(6)
    assert_png(plot_side_views(frames[1:], tmp_path / "side.png"))


def test_make_animation_writes_small_gif(tmp_path):
    out = make_animation(synthetic_frames(10), tmp_path / "anim.gif", max_frames=4, fps=10)
    images = iio.imread(out, index=None)
    assert images.shape[0] == 4 and images.shape[2] <= 400
    with pytest.warns(UserWarning, match="max_frames"):
        make_animation(iter(synthetic_frames(5)), tmp_path / "cut.gif", max_frames=3)
    assert iio.imread(tmp_path / "cut.gif", index=None).shape[0] == 3


def test_plot_resolution_study_writes_png(tmp_path):
    results = [{"spacing": 0.0114, "front_rms": 0.02, "height_rms": 0.012},
               {"spacing": 0.0076, "front_rms": 0.013, "height_rms": None},
               {"spacing": 0.0057, "front_rms": 0.011, "height_rms": 0.006}]
    assert_png(plot_resolution_study(results, tmp_path / "res.png"))


def test_pressure_figures_write_pngs_also_for_a_zero_modified_field(tmp_path):
    pos = lattice_block((1.0, 1.0, 1.0), 0.125)
    p_h = hydrostatic_pressure(pos[:, 2], RHO0, G, H)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                # a zero field must not warn (e.g. vmin == vmax)
        assert_png(plot_pressure_fields(pos, p_h, np.zeros_like(p_h), tmp_path / "fields0.png"))
    assert_png(plot_pressure_fields(pos, p_h, 0.01 * p_h - 20.0, tmp_path / "fields1.png"))
    assert_png(plot_pressure_vs_depth(pos[:, 2], p_h + 3.0, H, RHO0, G, tmp_path / "depth.png",
                                      label="synthetic"))


# --------------------------------------------------------------------------------------------------
# Probe statistics (rbcsph.analysis.probes)
# --------------------------------------------------------------------------------------------------
def test_moving_average_of_a_line_is_the_line_away_from_the_ends():
    from rbcsph.analysis.probes import moving_average

    t = np.arange(0, 0.1, 1e-4)
    line = 3.0 + 20.0 * t
    smooth = moving_average(t, line, 0.005)
    inner = (t > 0.003) & (t < 0.097)
    assert np.allclose(smooth[inner], line[inner], atol=1e-12)


def test_probe_noise_is_the_rms_of_a_fast_oscillation_and_ignores_a_slow_one():
    """A 2 kHz sine of amplitude A has RMS A/sqrt(2) about a 5 ms average (10 periods); a 2 Hz one passes."""
    from rbcsph.analysis.probes import probe_statistics

    t = np.arange(0, 0.6, 1e-4)
    slow = 500.0 * np.sin(2 * np.pi * 2.0 * t)
    fast = 40.0 * np.sin(2 * np.pi * 2000.0 * t)
    values = np.where(t < 0.1, np.nan, slow + fast)                   # dry for the first 0.1 s
    stats = probe_statistics(t, values, scale=1000.0)
    assert stats["wet_from_s"] == pytest.approx(0.1, abs=1.5e-4)
    assert stats["noise_rms"] == pytest.approx(40.0 / np.sqrt(2), rel=0.03)
    assert stats["noise_rms_over_scale"] == pytest.approx(stats["noise_rms"] / 1000.0)
    assert stats["lowest"] == pytest.approx(np.nanmin(values)) and stats["lowest_over_scale"] < -0.5
    assert probe_statistics(t, slow)["noise_rms"] < 0.01 * 40.0


def test_probe_statistics_of_a_dry_probe_and_of_a_coarse_series():
    from rbcsph.analysis.probes import probe_statistics

    t = np.arange(0, 0.1, 1e-4)
    dry = probe_statistics(t, np.full_like(t, np.nan))
    assert dry["wet_from_s"] is None and np.isnan(dry["noise_rms"]) and dry["samples_wet"] == 0
    with pytest.raises(ValueError, match="too coarse"):
        probe_statistics(np.arange(0, 0.6, 0.005), np.zeros(120))
