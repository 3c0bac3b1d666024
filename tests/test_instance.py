"""Instance validation: every failure names the field and the point indices."""

import numpy as np
import pytest

from service.core import ChargerParams, Instance, InstanceError
from service.core.instance import pairwise_distance_m


def test_no_points():
    with pytest.raises(InstanceError) as err:
        Instance.build([0, 0], np.zeros((0, 2)))
    assert err.value.field == "points" and "at least one" in err.value.message


def test_too_many_points():
    with pytest.raises(InstanceError, match="exceed the limit of 5"):
        Instance.build([0, 0], np.ones((6, 2)), max_points=5)


def test_non_finite_points_are_named():
    with pytest.raises(InstanceError) as err:
        Instance.build([0, 0], [[1, 1], [np.nan, 0], [0, np.inf]])
    assert err.value.point_indices == [2, 3]
    assert "points[1]" in err.value.message


def test_unreachable_points_are_named():
    with pytest.raises(InstanceError) as err:
        Instance.build([0, 0], [[100, 0], [15000, 0], [0, -12000]])
    assert err.value.point_indices == [2, 3]
    assert "out of range" in err.value.message and "20188.7" in err.value.message


def test_charger_that_cannot_recharge():
    with pytest.raises(InstanceError) as err:
        Instance.build([0, 0], [[100, 0]], charger=ChargerParams(tx_power_dbw=10.0, tx_gain_dbi=0.0))
    assert err.value.field == "charger" and "cannot recharge" in err.value.message


def test_charger_activation_below_hover_height():
    with pytest.raises(InstanceError, match="activation distance"):
        Instance.build([0, 0], [[100, 0]], charger=ChargerParams(activation_power_dbw=80.0))


def test_point_at_the_base_is_fine():
    inst = Instance.build([5, 5], [[5, 5], [10, 5]])
    assert inst.depot_distance_m.tolist() == [0.0, 0.0, 5.0]


def test_normalised_trip_range_is_the_range_over_the_farthest_point():
    from service.core.features import normalised_trip_range, policy_frame

    # base at (1000, 1000); the farthest point is (4000, 5000): a 3-4-5 triangle, 5 km away
    instance = Instance.build([1000.0, 1000.0], [[2000.0, 1000.0], [4000.0, 5000.0]])
    assert normalised_trip_range(instance) == pytest.approx(instance.max_trip_distance_m / 5000.0)
    assert normalised_trip_range(instance) == pytest.approx(policy_frame(instance).range_norm)
    # every point at the base: s is taken as 1 m, as normalise_coords does, so R/s is R in metres
    at_base = Instance.build([5.0, 5.0], [[5.0, 5.0]])
    assert normalised_trip_range(at_base) == at_base.max_trip_distance_m
    assert policy_frame(at_base).range_norm == at_base.max_trip_distance_m


def test_the_distance_matrix_of_a_3_4_5_triangle():
    d = pairwise_distance_m(np.array([[0.0, 0.0], [3.0, 4.0], [6.0, 8.0]]))
    assert d.tolist() == [[0.0, 5.0, 10.0], [5.0, 0.0, 5.0], [10.0, 5.0, 0.0]]


def test_the_distance_matrix_is_sqrt_dx2_plus_dy2_to_the_bit():
    # the same float operations in the same order as the per-pair formula, so every mission
    # time built on it is unchanged
    coords = np.random.default_rng(7).uniform(-7000.0, 7000.0, (300, 2))
    diff = coords[:, None, :] - coords[None, :, :]
    per_pair = np.sqrt(diff[..., 0] * diff[..., 0] + diff[..., 1] * diff[..., 1])
    assert np.array_equal(pairwise_distance_m(coords), per_pair)
    assert np.allclose(pairwise_distance_m(coords), np.hypot(diff[..., 0], diff[..., 1]), rtol=1e-15, atol=0)
