"""PROBLEM.md section 2-3 test vectors."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from service.core import ChargerParams, ParameterError, RotorParams, UavParams


def test_rotor_test_vectors():
    rotor = RotorParams()
    assert_allclose(rotor.disc_area_m2, 0.1963495, rtol=1e-6)
    assert_allclose(rotor.blade_profile_power_w, 36.00707, rtol=1e-6)
    assert_allclose(rotor.induced_power_w, 46.44409, rtol=1e-6)
    assert_allclose(rotor.induced_velocity_mps, 4.513517, rtol=1e-6)
    assert_allclose(rotor.power_w(10.0), 62.48247, rtol=1e-6)
    assert_allclose(rotor.power_w(0.0), 82.45116, rtol=1e-6)


def test_paper_rounded_area_gives_paper_powers():
    # With A = 0.19634 (R chosen so pi R^2 = 0.19634) the paper prints 62.49 / 82.46.
    rotor = RotorParams(rotor_radius_m=math.sqrt(0.19634 / math.pi))
    assert round(rotor.power_w(0.0), 2) == pytest.approx(82.45, abs=0.02)


def test_max_trip_distance():
    assert_allclose(UavParams().max_trip_distance_m, 20188.7, rtol=1e-6)
    # R = 0.8 * 157680 J * 10 m/s / P(10)
    assert_allclose(UavParams().max_trip_distance_m, 0.8 * 157680 * 10 / 62.48247238814453)


def test_charger_test_vectors():
    charger = ChargerParams()
    assert_allclose(charger.link_budget_db, 84.3216, atol=1e-4)
    assert_allclose(charger.harvest_constant_w_m2, 1.62296e8, rtol=1e-5)
    assert_allclose(charger.activation_distance_m, 2323.16, rtol=1e-6)
    assert_allclose(charger.harvest_w(10.0), 1.62296e6, rtol=1e-5)
    assert charger.harvest_w(2400.0) == 0.0


def test_in_flight_harvest_vectors():
    p_fly = RotorParams().power_w(10.0)
    assert_allclose(ChargerParams().approach_harvest_j(1000.0, 10.0, p_fly), 2.5331e6, rtol=1e-4)
    limited = ChargerParams(max_charge_power_w=87.6)
    assert_allclose(limited.approach_harvest_j(1000.0, 10.0, p_fly), 15008.2, rtol=1e-5)
    # Beyond the activation radius nothing more is harvested.
    x_act = ChargerParams().activation_radius_m
    far = ChargerParams().approach_harvest_j(np.array([x_act, 5 * x_act]), 10.0, p_fly)
    assert far[0] == far[1]


def test_capped_harvest_matches_numeric_integral():
    charger = ChargerParams(max_charge_power_w=20.0)
    p_fly, v = 62.48247238814453, 10.0
    for leg_m in (50.0, 800.0, 1500.0, 3000.0):
        x0 = min(leg_m, charger.activation_radius_m)
        x = np.linspace(0.0, x0, 200_001)
        power = np.minimum(charger.harvest_constant_w_m2 / (x**2 + 100.0), p_fly + 20.0)
        numeric = np.trapezoid(power, x) / v
        assert_allclose(charger.approach_harvest_j(leg_m, v, p_fly), numeric, rtol=1e-6)


def test_hover_rate():
    assert_allclose(ChargerParams().hover_charge_rate_w(82.45116), 1.62296e6 - 82.45116, rtol=1e-5)
    assert ChargerParams(max_charge_power_w=87.6).hover_charge_rate_w(82.45) == 87.6


def test_charger_that_cannot_recharge():
    weak = ChargerParams(tx_power_dbw=0.0, tx_gain_dbi=0.0)
    with pytest.raises(ParameterError, match="cannot recharge"):
        weak.hover_charge_rate_w(82.45)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"speed_mps": 0.0}, "uav.speed_mps"),
        ({"speed_mps": -3.0}, "uav.speed_mps"),
        ({"battery_wh": 0.0}, "uav.battery_wh"),
        ({"soc_min": 1.0}, "uav.soc_min"),
        ({"soc_min": -0.1}, "uav.soc_min"),
        ({"flight_power_override_w": 50.0}, "uav.hover_power_w"),
    ],
)
def test_bad_uav_parameters_name_the_field(kwargs, field):
    with pytest.raises(ParameterError) as err:
        UavParams(**kwargs)
    assert err.value.field == field
