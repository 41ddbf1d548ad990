"""The sensor models' normal distribution function agrees with scipy's ndtr."""

from agas_sensors import distributions
from agas_sensors.distributions import standard_normal_cdf
import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest
import scipy.special


@pytest.fixture(params=['math.erfc', 'numba', 'ahead-of-time'])
def compiled(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> bool:
    """Each way of evaluating erfc: per element, numba's ufunc, the ahead-of-time loop."""
    if request.param != 'ahead-of-time':
        monkeypatch.setattr(distributions.ERFC_AHEAD_OF_TIME, 'compiled', lambda: None)
    return bool(request.param != 'math.erfc')


def test_standard_normal_cdf_is_scipys_ndtr(compiled: bool) -> None:
    """Over the range the models draw from (|x| <= 10), tails included, shapes kept.

    In the lower tail both differ from the exact value by the rounding of ``x`` times
    about ``x**2`` (the slope of ``log Phi``): 1e-13 relative covers it at ``x = -10``.
    """
    x = np.concatenate([np.clip(np.random.default_rng(2).standard_normal(200_000) * 3.0,
                                -10.0, 10.0), np.linspace(-10.0, 9.0, 4001), [0.0, -0.0]])
    phi = standard_normal_cdf(x, compiled=compiled)
    assert_allclose(phi, scipy.special.ndtr(x), rtol=1e-13, atol=0.0)
    assert phi[-1] == 0.5 and phi[-2] == 0.5
    assert_array_equal(standard_normal_cdf([np.inf, -np.inf], compiled=compiled), [1.0, 0.0])
    grid = x[:12].reshape(3, 4)
    assert_array_equal(standard_normal_cdf(grid, compiled=compiled), phi[:12].reshape(3, 4))
    assert standard_normal_cdf(np.empty((0, 3)), compiled=compiled).shape == (0, 3)


def test_compiled_and_interpreted_paths_give_the_same_bits(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Every path draws the same sensor noise: built ahead of time, numba, math.erfc."""
    x = np.random.default_rng(9).standard_normal((300, 190, 3)) * 2.0
    assert distributions.ERFC_AHEAD_OF_TIME.compiled() is not None, (
        'no ahead-of-time build of the current erfc loop: run scripts/setup.sh')
    ahead = standard_normal_cdf(x, compiled=True)
    per_element = standard_normal_cdf(x, compiled=False)
    monkeypatch.setattr(distributions.ERFC_AHEAD_OF_TIME, 'compiled', lambda: None)
    assert_array_equal(ahead, per_element)
    assert_array_equal(standard_normal_cdf(x, compiled=True), per_element)
