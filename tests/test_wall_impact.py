"""The block of water hitting a wall (rbcsph.validation.wall_impact), coarse: the water hammer.

Theory: a block moving at U against a rigid wall, no gravity, stops at the wall behind a compression wave;
in linear acoustics the wall pressure is rho0 c0 U until the release comes back from the free end at 2L/c0;
for the Tait water (gamma = 7) at U/c0 = 0.05 the exact shock gives 1.100 rho0 c0 U, the release at 0.870 of
2L/c0 (tait_shock, checked here against the first-order expansion 1 + (gamma + 1) U / (4 c0)).

The run (2.5 mm: 40 x 10 x 10 particles, the default recipe) must read a plateau, the mean wall pressure
over [0.2, 0.8] x 2L/c0, within PLATEAU_BAND = [1.0, 1.15] rho0 c0 U (the acoustic value and the Tait
shock's, 5 % above it for the smoothing of the front). Measured with the recipe of the Riemann solver: 1.036
at 2.5 mm, 0.960 at 5 mm, where the front, smoothed over about 2h = 14 mm, takes a seventh of the block
(the recipe before, with the artificial viscosity: 1.10 and 1.05). And
nothing after the release (the mean over [1.2, 1.8] x 2L/c0 within 2 % of rho0 c0 U of 0), with the block
moving away from the wall at the end.
"""

import pytest

from rbcsph.validation.wall_impact import (PLATEAU_BAND, impact_case, measure_1d, run_impact, tait_shock)

pytestmark = pytest.mark.usefixtures("one_thread")


def test_tait_shock_against_its_weak_limit():
    for m in (0.01, 0.05):
        shock = tait_shock(1.0, 1.0 / m, 7.0)
        assert shock["pressure_over_rho_c_u"] == pytest.approx(1.0 + 8.0 * m / 4.0, abs=2 * m * m)
        assert shock["release_over_2l_c0"] < 1.0
    assert tait_shock(1.0, 1e4)["pressure_over_rho_c_u"] == pytest.approx(1.0, abs=1e-3)


@pytest.fixture(scope="module")
def coarse():
    case = impact_case(0.0025)
    return measure_1d(run_impact(case), case)


def test_water_hammer_plateau(coarse):
    lo, hi = PLATEAU_BAND
    print(f"plateau {coarse['plateau_over_water_hammer']:.4f} rho0 c0 U, release {coarse['release_over_water_hammer']:.2e}, "
          f"kinetic ratio {coarse['kinetic_ratio_end']:.3f}")
    assert lo <= coarse["plateau_over_water_hammer"] <= hi


def test_release_and_rebound(coarse):
    assert abs(coarse["release_over_water_hammer"]) < 0.02
    assert 0.5 < coarse["release_time_over_acoustic"] < 1.1
    assert coarse["mean_u_end_over_u"] > 0.5            # moving away from the wall (it came at -U)
