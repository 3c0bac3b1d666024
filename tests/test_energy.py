"""The energy model (service/core/energy.py) by hand-computed values, and its torch mirror."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from service.core import ChargerParams, UavParams
from service.core.energy import EnergyModel

P_FLY_W = 62.48247238814453  # P(10 m/s), PROBLEM.md section 2
LIMITED = ChargerParams(max_charge_power_w=87.6)


def test_flight_energy_and_time():
    energy = EnergyModel(UavParams(), ChargerParams())
    assert_allclose(energy.joules_per_m, P_FLY_W / 10.0)
    assert_allclose(energy.flight_energy_j(1000.0), 6248.247, rtol=1e-6)
    assert_allclose(energy.flight_time_s([1000.0, 250.0]), [100.0, 25.0])


def test_recharge_after_a_trip_under_a_charge_cap():
    # 10 km at 6.248 J/m spends 62 482.5 J; a 1 km final leg harvests 15 008.2 J (PROBLEM.md
    # section 3, limited charger); the rest is recharged at the 87.6 W cap: 541.95 s
    energy = EnergyModel(UavParams(), LIMITED)
    expected_s = (62482.47 - 15008.2) / 87.6
    assert_allclose(energy.trip_recharge_s(10000.0, 1000.0), expected_s, rtol=1e-5)
    assert_allclose(
        energy.recharge_s_scalar(10000.0, float(energy.approach_harvest_j(1000.0)), 87.6),
        expected_s,
        rtol=1e-5,
    )
    # a harvest larger than what was spent needs no hover
    assert energy.trip_recharge_s(100.0, 1000.0) == 0.0
    assert energy.recharge_s_scalar(100.0, 15008.2, 87.6) == 0.0


def test_paper_charger_recharges_almost_at_once():
    energy = EnergyModel(UavParams(), ChargerParams())
    # 1.62 MW in hover: a whole battery (157 680 J) in about 0.1 s
    assert energy.recharge_s(157680.0, 0.0) == pytest.approx(157680.0 / (1.62296e6 - 82.45116), rel=1e-5)


@pytest.mark.parametrize("after_last", [False, True])
def test_counted_recharge(after_last):
    energy = EnergyModel(UavParams(), LIMITED, recharge_after_last_trip=after_last)
    recharge = [30.0, 50.0, 20.0]
    # as flown: the last trip's 20 s are free; in the best order the longest (50 s) is flown last
    assert energy.counted_recharge_s(recharge) == (100.0 if after_last else 80.0)
    assert energy.best_order_counted_recharge_s(recharge) == (100.0 if after_last else 50.0)
    assert energy.best_order_counted_recharge_s_scalar(recharge) == (100.0 if after_last else 50.0)
    rows = np.array([recharge, [10.0, 0.0, 0.0]])
    assert_allclose(energy.best_order_counted_recharge_s(rows), [100.0, 10.0] if after_last else [50.0, 0.0])
    assert energy.mission_time_s(2000.0, 80.0) == 280.0


def test_torch_mirror_equals_the_numpy_model():
    torch = pytest.importorskip("torch")
    from model_export.env import approach_harvest_j, physics_constants, recharge_s
    from service.core.instance import Instance

    legs_m = np.array([0.0, 5.0, 80.0, 900.0, 2000.0, 5000.0])
    trips_m = np.array([10.0, 3000.0, 8000.0, 12000.0, 15000.0, 20000.0])
    for charger in (ChargerParams(), LIMITED):
        instance = Instance.build([0.0, 0.0], [[1000.0, 0.0]], charger=charger)
        phys = physics_constants(instance)
        energy = instance.energy
        legs = torch.tensor(legs_m, dtype=torch.float64)
        assert_allclose(approach_harvest_j(legs, phys).numpy(), energy.approach_harvest_j(legs_m), rtol=1e-12)
        got = recharge_s(torch.tensor(trips_m, dtype=torch.float64), legs, phys).numpy()
        assert_allclose(got, energy.trip_recharge_s(trips_m, legs_m), rtol=1e-12)
