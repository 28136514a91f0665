"""The piston and flap wave makers' theory and measurement (rbcsph.validation.wavemaker): dispersion relation,
transfer function, group velocity, window, and the gauge analysis on synthetic signals."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rbcsph.config.case_files import load_case
from rbcsph.validation.wavemaker import (analyse_gauge, case_at_spacing, evanescent_wavenumber, fit_frequency,
                                         flap_transfer, flume_parameters,
                                         group_velocity, harmonic_fit, measurement_window, piston_transfer,
                                         wavenumber, zero_upcrossings)

G = 9.81


@settings(max_examples=200, deadline=None)
@given(period=st.floats(0.2, 20.0), depth=st.floats(0.01, 100.0))
def test_dispersion_relation_holds(period, depth):
    w = 2 * math.pi / period
    k = wavenumber(w, depth, G)
    assert k > 0
    assert G * k * math.tanh(k * depth) == pytest.approx(w * w, rel=1e-12)


def test_dispersion_limits_and_a_known_approximation():
    # deep water: k = w^2/g; shallow water: k = w / sqrt(g d)
    w = 2 * math.pi / 0.5
    assert wavenumber(w, 50.0) == pytest.approx(w * w / G, rel=1e-12)
    w = 2 * math.pi / 60.0
    assert wavenumber(w, 0.1) == pytest.approx(w / math.sqrt(G * 0.1), rel=1e-3)
    # Fenton & McKee (1990): L = L0 tanh((2 pi sqrt(d/g)/T)^(3/2))^(2/3), within 1.7 % everywhere
    for period, depth in [(0.8, 0.15), (2.0, 1.0), (8.0, 10.0), (1.5, 0.3)]:
        l0 = G * period ** 2 / (2 * math.pi)
        approx = l0 * math.tanh((2 * math.pi * math.sqrt(depth / G) / period) ** 1.5) ** (2 / 3)
        assert 2 * math.pi / wavenumber(2 * math.pi / period, depth) == pytest.approx(approx, rel=0.017)


def test_transfer_function_limits_and_values():
    # shallow water: H/S -> kd (the piston's displacement spread over the depth); deep water: H/S -> 2
    for kd in (1e-3, 1e-2):
        assert piston_transfer(kd) == pytest.approx(kd, rel=1e-3 if kd > 1e-3 else 1e-5)
    assert piston_transfer(20.0) == pytest.approx(2.0, rel=1e-12)
    kd = np.linspace(0.01, 10, 200)
    ratio = np.array([piston_transfer(x) for x in kd])
    assert np.all(np.diff(ratio) > 0)
    # the same function written with 2 sinh^2(kd) = cosh(2kd) - 1 (Dean & Dalrymple eq. 6.23, other form)
    for x in (0.3, 1.0, 1.1523, 3.0):
        assert piston_transfer(x) == pytest.approx(4 * math.sinh(x) ** 2 / (math.sinh(2 * x) + 2 * x), rel=1e-13)
    assert piston_transfer(1.0) == pytest.approx(0.98178, abs=1e-5)


def test_flap_transfer_function_limits_and_values():
    """The flap hinged at the bottom: H/S -> kd/2 in shallow water (half the piston's: its displacement is
    linear from 0 at the floor to S/2 at the surface), 2 (1 - 1/kd) -> 2 in deep water (the piston's); below
    the piston's at every kd; and the wave maker theory's projection of the paddle's displacement profile
    f(z) = 1 + z/d on the progressive mode, H/S = 4 sinh kd k int_{-d}^0 f cosh k(d + z) dz / (sinh 2kd + 2kd)
    (the piston's f = 1 gives its 4 sinh^2 kd / (sinh 2kd + 2kd)), by quadrature."""
    for kd in (1e-3, 1e-2):
        assert flap_transfer(kd) == pytest.approx(0.5 * kd, rel=1e-2)
    for kd in (20.0, 30.0):
        assert flap_transfer(kd) == pytest.approx(2.0 * (1.0 - 1.0 / kd), rel=1e-8)
    kd = np.linspace(0.05, 10, 200)
    flap = np.array([flap_transfer(x) for x in kd])
    assert np.all(np.diff(flap) > 0) and np.all(flap < np.array([piston_transfer(x) for x in kd]))
    z = np.linspace(-1.0, 0.0, 20001)  # d = 1, k = kd
    for x in (0.3, 1.0, 1.1523, 3.0):
        for profile, transfer in ((1.0 + z, flap_transfer), (np.ones_like(z), piston_transfer)):
            f = profile * np.cosh(x * (1.0 + z))
            integral = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(z)))
            assert transfer(x) == pytest.approx(4.0 * math.sinh(x) * x * integral / (math.sinh(2 * x) + 2 * x),
                                                rel=1e-7)


def test_the_flap_case_theory():
    """The built-in flap-wavemaker: the stroke at the still water level 2 d tan(10 deg), the flap's transfer
    function, the same flume and window as the piston's; a hinge off the floor is refused."""
    th = flume_parameters(load_case("flap-wavemaker"))
    assert th["maker"] == "flap" and th["depth_m"] == pytest.approx(0.15)
    assert th["stroke_m"] == pytest.approx(0.3 * math.tan(math.radians(10.0)), rel=1e-12)
    assert th["transfer_H_over_S"] == pytest.approx(flap_transfer(th["kd"]), rel=1e-14)
    assert th["height_theory_m"] == pytest.approx(0.0325, abs=1e-4)
    assert th["gauge_distance_m"] == pytest.approx(0.36) and th["window_periods"] == 3
    assert flume_parameters(load_case("piston-wavemaker"))["maker"] == "piston"
    from rbcsph.errors import InputError

    with pytest.raises(InputError, match="hinged at the bottom"):
        flume_parameters(load_case("flap-wavemaker", [
            "planes[0].motion={kind='sine', angle_amplitude=10.0, period=0.8, centre=[0.05, 0, 0.05], "
            "axis=[0, 1, 0]}"]))


def test_group_velocity_is_dw_dk():
    depth = 0.15
    k = 7.7
    omega = lambda q: math.sqrt(G * q * math.tanh(q * depth))  # noqa: E731
    dk = 1e-6
    numeric = (omega(k + dk) - omega(k - dk)) / (2 * dk)
    assert group_velocity(omega(k), k, depth) == pytest.approx(numeric, rel=1e-8)


def test_evanescent_mode():
    w, d = 2 * math.pi / 0.8, 0.15
    k1 = evanescent_wavenumber(w, d, G)
    assert 0.5 * math.pi < k1 * d < math.pi
    assert w * w == pytest.approx(-G * k1 * math.tan(k1 * d), rel=1e-9)


def test_measurement_window():
    # t1 = ramp + x/cg + T/2; reflections back at (2 Lf - x)/cg; cut to whole periods
    t1, t2, n = measurement_window(1.0, 2.0, 1.0, 5.0, 1.0)
    assert t1 == pytest.approx(3.5) and n == 5 and t2 == pytest.approx(8.5)
    assert measurement_window(1.0, 2.0, 1.0, 1.5, 1.0)[2] == 0


def test_gauge_analysis_recovers_a_known_wave():
    rng = np.random.default_rng(1)
    period, height = 0.8, 0.03
    theory = {"window_s": [1.0, 1.0 + 4 * period], "window_periods": 4, "period_s": period,
              "height_theory_m": height}
    t = np.arange(0.0, 5.0, 0.01)
    w = 2 * math.pi / (period * 1.005)  # the wave's own period 0.5 % off the piston's
    eta = 0.15 + 0.5 * height * np.cos(w * t + 0.3) + 0.002 * np.cos(2 * w * t) + 2e-4 * rng.standard_normal(t.size)
    m = analyse_gauge(t, eta, theory)
    assert m["ok"]
    assert m["height_first_harmonic_m"] == pytest.approx(height, rel=0.02)
    assert m["period_zero_crossing_s"] == pytest.approx(period * 1.005, rel=1e-3)
    assert m["period_fit_s"] == pytest.approx(period * 1.005, rel=1e-3)
    assert m["period_target_met"] and m["height_target_met"]
    assert m["second_harmonic_share"] == pytest.approx(0.002 / 0.015, rel=0.1)
    assert len(m["zero_crossing_heights_m"]) >= 3
    # a sinking mean level does not change the fitted height
    drift = analyse_gauge(t, eta - 0.004 * t, theory)
    assert drift["height_first_harmonic_with_trend_m"] == pytest.approx(height, rel=0.02)
    assert drift["level_trend_m_s"] == pytest.approx(-0.004, rel=0.05)
    # a wave 20 % low misses the height target
    low = analyse_gauge(t, 0.15 + 0.8 * (eta - 0.15), theory)
    assert not low["height_target_met"] and low["height_error"] == pytest.approx(-0.2, abs=0.02)


def test_harmonic_fit_and_crossings_exact():
    t = np.linspace(0, 4, 401)
    w = 2 * math.pi
    fit = harmonic_fit(t, 1.0 + 0.2 * np.sin(w * t) + 0.05 * np.cos(2 * w * t), w)
    assert fit["mean"] == pytest.approx(1.0) and fit["amplitude_1"] == pytest.approx(0.2)
    assert fit["amplitude_2"] == pytest.approx(0.05)
    assert fit_frequency(t, np.cos(1.03 * w * t + 1.0), w) == pytest.approx(1.03 * w, rel=1e-5)
    ups = zero_upcrossings(t, np.sin(w * (t - 0.25)), 0.0)
    assert np.allclose(ups, [0.25, 1.25, 2.25, 3.25], atol=1e-3)
    spiky = np.sin(w * (t - 0.25))
    spiky[150] = 1.0 if spiky[150] < 0 else -1.0  # a spike at t = 1.5 s crosses the level twice
    assert len(zero_upcrossings(t, spiky, 0.0)) == 5
    assert np.allclose(zero_upcrossings(t, spiky, 0.0, min_gap=0.5), [0.25, 1.25, 2.25, 3.25], atol=1e-3)


def test_builtin_case_theory_and_spacing():
    case = load_case("piston-wavemaker")
    th = flume_parameters(case)
    assert th["kd"] == pytest.approx(1.1523, abs=1e-3)
    assert th["window_periods"] >= 3 and th["evanescent_factor_at_gauge"] < 0.01
    assert th["window_s"][1] <= case.solver.t_end
    fine = case_at_spacing(case, 0.0075)
    assert fine.spacing == 0.0075 and fine.tank.size[1] == pytest.approx(0.0075)
    assert fine.solver.dt == pytest.approx(case.solver.dt * 0.75)
    assert flume_parameters(fine)["height_theory_m"] == pytest.approx(th["height_theory_m"])
