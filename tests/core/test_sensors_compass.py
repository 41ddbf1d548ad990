"""Tests of the compass error model (Dellicker et al. 2001, 'Sensor Models', Fig. 12)."""

from typing import Any

from agas_sensors.compass import (
    compass_noise_sequence,
    CompassErrorModel,
    CompassParams,
    draw_compass_bias_deg,
    heading_deg_to_yaw_enu_rad,
    heading_difference_deg,
    measure_heading_deg,
    quaternion_xyzw_to_yaw_enu_rad,
    wrap_heading_deg,
    yaw_enu_rad_to_heading_deg,
    yaw_enu_rad_to_quaternion_xyzw,
)
import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest
import scipy.stats


def test_bias_within_two_degrees_and_spread_over_interval():
    """Paper 'Sensor Models': static error uniform within +-2 deg, drawn per drop."""
    bias_deg = draw_compass_bias_deg(np.random.default_rng(1), 20000)
    assert bias_deg.shape == (20000,)
    assert np.all(np.abs(bias_deg) <= 2.0)
    assert bias_deg.min() < -1.99 and bias_deg.max() > 1.99
    counts, _ = np.histogram(bias_deg, bins=8, range=(-2.0, 2.0))
    assert_allclose(counts, 2500, rtol=0.1)
    assert scipy.stats.kstest(bias_deg, scipy.stats.uniform(-2.0, 4.0).cdf).pvalue > 0.01


def test_dynamic_error_bounded_by_two_percent_of_reading():
    """Paper 'Sensor Models': dynamic component +-2 % of the current heading reading (uniform)."""
    rng = np.random.default_rng(2)
    true_heading_deg = rng.uniform(0.0, 360.0, 50000)
    bias_deg = draw_compass_bias_deg(rng, 50000)
    noise = compass_noise_sequence(rng, 50000)
    measured_deg = measure_heading_deg(true_heading_deg, bias_deg, noise)
    reading_deg = wrap_heading_deg(true_heading_deg + bias_deg)
    dynamic_deg = heading_difference_deg(measured_deg, reading_deg)
    ratio = dynamic_deg / (0.02 * reading_deg)
    assert np.all(np.abs(ratio) <= 1.0 + 1e-9)
    assert ratio.min() < -0.99 and ratio.max() > 0.99
    counts, _ = np.histogram(ratio, bins=10, range=(-1.0, 1.0))
    assert_allclose(counts, 5000, rtol=0.1)


def test_normal_dynamic_option_has_two_percent_sigma():
    """Dynamic distribution parameter 'normal': sd = 2 % of the reading."""
    params = CompassParams(bias_bound_deg=0.0, dynamic_distribution='normal')
    noise = compass_noise_sequence(np.random.default_rng(3), 20000)
    measured_deg = measure_heading_deg(100.0, 0.0, noise, params)
    assert_allclose(np.std(measured_deg - 100.0), 2.0, rtol=0.03)


def test_measurement_wraps_to_0_360():
    """Headings are compass headings in [0, 360): near north the reading wraps."""
    noise = compass_noise_sequence(np.random.default_rng(4), 1000)
    measured_deg = measure_heading_deg(359.5, 1.9, noise)
    assert np.all((measured_deg >= 0.0) & (measured_deg < 360.0))
    assert_allclose(heading_difference_deg(measured_deg, 1.4), 0.0, atol=0.02 * 1.4 + 1e-9)
    assert wrap_heading_deg(-1e-17) == 0.0
    assert wrap_heading_deg(360.0) == 0.0


def test_error_model_same_seed_same_draws_different_seed_different():
    """Architecture randomness contract: a drop's seed defines its compass errors."""
    first = CompassErrorModel.draw([np.random.default_rng(s) for s in (5, 6)], 400)
    again = CompassErrorModel.draw([np.random.default_rng(s) for s in (5, 6)], 400)
    other = CompassErrorModel.draw([np.random.default_rng(s) for s in (7, 8)], 400)
    assert_array_equal(first.bias_deg, again.bias_deg)
    assert_array_equal(first.noise, again.noise)
    assert not np.any(first.bias_deg == other.bias_deg)
    assert not np.any(first.noise == other.noise)
    truth_deg = np.array([10.0, 250.0])
    assert_array_equal(first.measure(truth_deg, 17), again.measure(truth_deg, 17))


def test_error_model_rows_are_single_drop_draws_and_prefix_stable():
    """Architecture: sample k of drop i is fixed up front, independent of batch and length."""
    model = CompassErrorModel.draw([np.random.default_rng(s) for s in (21, 22, 23)], 300)
    short = CompassErrorModel.draw([np.random.default_rng(22)], 100)
    rng = np.random.default_rng(22)
    bias_deg = draw_compass_bias_deg(rng, 1)[0]
    noise = compass_noise_sequence(rng, 300)
    assert model.bias_deg[1] == bias_deg
    assert_array_equal(model.noise[1], noise)
    assert_array_equal(short.noise[0], noise[:100])
    truth_deg = np.array([0.0, 123.4, 359.0])
    for k in (0, 99, 299):
        expected = measure_heading_deg(truth_deg, model.bias_deg, model.noise[:, k])
        assert_array_equal(model.measure(truth_deg, k), expected)
    with pytest.raises(IndexError):
        model.measure(truth_deg, 300)


@pytest.mark.parametrize('heading_deg, yaw_rad', [(0.0, np.pi / 2), (90.0, 0.0),
                                                  (180.0, -np.pi / 2), (270.0, -np.pi),
                                                  (45.0, np.pi / 4)])
def test_heading_to_enu_yaw(heading_deg, yaw_rad):
    """Architecture: yaw_enu_rad = pi/2 - radians(heading_deg) (north = +y, east = +x)."""
    assert heading_deg_to_yaw_enu_rad(heading_deg) == pytest.approx(yaw_rad, abs=1e-12)
    assert yaw_enu_rad_to_heading_deg(yaw_rad) == pytest.approx(heading_deg, abs=1e-12)


def test_heading_quaternion_round_trip_including_north():
    """geometry_msgs/Quaternion (x, y, z, w) round trip to 1e-9 deg, also near 0 / 360."""
    heading_deg = np.concatenate([np.linspace(0.0, 360.0, 3601, endpoint=False),
                                  [1e-12, 1e-7, 359.9999999, 360.0 - 1e-10, 359.999999999999]])
    quaternion = yaw_enu_rad_to_quaternion_xyzw(heading_deg_to_yaw_enu_rad(heading_deg))
    assert quaternion.shape == (heading_deg.size, 4)
    assert_allclose(np.linalg.norm(quaternion, axis=-1), 1.0, rtol=1e-15)
    back_deg = yaw_enu_rad_to_heading_deg(quaternion_xyzw_to_yaw_enu_rad(quaternion))
    assert np.all((back_deg >= 0.0) & (back_deg < 360.0))
    assert_allclose(heading_difference_deg(back_deg, heading_deg), 0.0, atol=1e-9)
    # A quaternion of any sign or scale gives the same yaw.
    assert_allclose(quaternion_xyzw_to_yaw_enu_rad(-3.0 * quaternion),
                    quaternion_xyzw_to_yaw_enu_rad(quaternion), atol=1e-12)


def test_invalid_params_raise():
    """Negative bounds and unknown distributions are rejected."""
    with pytest.raises(ValueError):
        CompassParams(bias_bound_deg=-1.0)
    with pytest.raises(ValueError):
        unknown: Any = 'laplace'  # not one of the distribution names
        CompassParams(dynamic_distribution=unknown)
