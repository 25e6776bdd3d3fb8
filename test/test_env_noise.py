"""The GPS and wind samplers against their densities (KS, chi-square, moments, quadrature)."""

import math

import numpy as np
import pytest
from scipy import integrate, stats

from qmacn_ros.env.config import HORNS_REV_ROSE
from qmacn_ros.env.noise import (
    gps_cdf,
    gps_density,
    gps_noise,
    gps_variance,
    wind,
    wind_direction_density,
    wind_drift,
    wind_speed_density,
)

PAPER = {"k": 0.2, "v": 40.0, "sigma2": 0.22}


def _integrate_log(f, lo, hi):
    """int_lo^hi f(u) du through u = e^s (the density is very sharp at 0)."""
    value, _ = integrate.quad(lambda s: f(math.exp(s)) * math.exp(s), math.log(lo), math.log(hi), limit=400)
    return value


def test_gps_density_integrates_to_one_and_matches_its_cdf():
    f = lambda u: float(gps_density(u, **PAPER))  # noqa: E731
    total = 2 * (_integrate_log(f, 1e-14, 1.0) + _integrate_log(f, 1.0, 1e8))
    assert total == pytest.approx(1.0, abs=1e-6)
    for z in (1e-3, 0.02, 0.3, 3.0, 30.0):
        mass = _integrate_log(f, 1e-14, z)
        assert float(gps_cdf(z, **PAPER)) - 0.5 == pytest.approx(mass, abs=1e-6)
        assert float(gps_cdf(-z, **PAPER)) == pytest.approx(0.5 - mass, abs=1e-6)


def test_gps_variance_formula_against_quadrature():
    f = lambda u: u * u * float(gps_density(u, **PAPER))  # noqa: E731
    second = 2 * (_integrate_log(f, 1e-14, 1.0) + _integrate_log(f, 1.0, 1e9))
    assert gps_variance(**PAPER) == pytest.approx(second, rel=1e-5)
    assert gps_variance(**PAPER) == pytest.approx(1.0, abs=0.01)


def test_gps_sampler_ks_against_the_cdf():
    rng = np.random.default_rng(123)
    z = gps_noise(20000, rng, **PAPER)
    assert stats.kstest(z, lambda x: gps_cdf(x, **PAPER)).pvalue > 1e-3
    assert 0.45 < np.mean(z > 0) < 0.55


def test_gps_sampler_is_not_another_law():
    z = gps_noise(20000, np.random.default_rng(1), **PAPER)
    other = {"k": 0.3, "v": 40.0, "sigma2": 0.22}
    assert stats.kstest(z, lambda x: gps_cdf(x, **other)).pvalue < 1e-6


def test_gps_sampler_moments_light_tailed_case():
    params = {"k": 2.0, "v": 20.0, "sigma2": 0.5}        # Var = sigma^2 v / (v - 1)
    z = gps_noise(200_000, np.random.default_rng(7), **params)
    assert gps_variance(**params) == pytest.approx(0.5 * 20 / 19)
    assert np.var(z) == pytest.approx(gps_variance(**params), rel=0.02)
    assert abs(np.mean(z)) < 0.01
    assert stats.kstest(z, lambda x: gps_cdf(x, **params)).pvalue > 1e-3


def test_gps_rejects_bad_parameters():
    with pytest.raises(ValueError, match="k"):
        gps_noise(3, np.random.default_rng(0), k=0.0, v=1.0, sigma2=1.0)


def test_wind_speed_ks_and_mean():
    rng = np.random.default_rng(5)
    speed, _ = wind(20000, rng, scale=10.97, shape=2.29, rose=HORNS_REV_ROSE)
    law = stats.weibull_min(c=2.29, scale=10.97)
    assert stats.kstest(speed, law.cdf).pvalue > 1e-3
    assert speed.mean() == pytest.approx(10.97 * math.gamma(1 + 1 / 2.29), rel=0.02)
    u = np.linspace(0.1, 40, 50)
    np.testing.assert_allclose(wind_speed_density(u, scale=10.97, shape=2.29), law.pdf(u), rtol=1e-10)
    assert float(wind_speed_density(-1.0, scale=10.97, shape=2.29)) == 0.0


def test_wind_direction_follows_the_rose():
    rng = np.random.default_rng(9)
    _, direction = wind(60000, rng, scale=10.97, shape=2.29, rose=HORNS_REV_ROSE)
    width = 2 * math.pi / 12
    sector = np.mod(np.floor(direction / width + 0.5).astype(int), 12)
    p = np.asarray(HORNS_REV_ROSE) / sum(HORNS_REV_ROSE)
    counts = np.bincount(sector, minlength=12)
    assert stats.chisquare(counts, p * len(direction)).pvalue > 1e-3
    within = np.mod(direction / width + 0.5, 1.0)             # uniform inside each sector
    assert stats.kstest(within, "uniform").pvalue > 1e-3
    assert np.all((direction >= 0) & (direction < 2 * math.pi))
    total, _ = integrate.quad(lambda d: float(wind_direction_density(d, rose=HORNS_REV_ROSE)), 0, 2 * math.pi,
                              points=[(i + 0.5) * width for i in range(12)], limit=200)
    assert total == pytest.approx(1.0, abs=1e-9)


def test_wind_blows_from_its_direction():
    drift = wind_drift(np.array([5.0, 5.0]), np.array([0.0, math.pi / 2]))   # from north, from east
    np.testing.assert_allclose(drift, [[0.0, -5.0], [-5.0, 0.0]], atol=1e-12)


@pytest.mark.parametrize("z", [1e-3, 0.05, 0.5, 3.0, -3.0])
def test_gps_density_is_the_printed_equation(z):
    """Eq. (state_noise) typed literally with math.gamma (normalisation alone would not catch a wrong X)."""
    k, v, s2 = 0.2, 40.0, 0.22
    x = math.sqrt(s2 * math.gamma(1 / k) / math.gamma(3 / k))
    y = k * v ** (-1 / k) * math.gamma(v + 1 / k) / (2 * x * math.gamma(v) * math.gamma(1 / k))
    expected = y / (1 + (abs(z) / x) ** k / v) ** (v + 1 / k)
    assert float(gps_density(z, **PAPER)) == pytest.approx(expected, rel=1e-10)


def test_gps_quantiles_from_the_beta_prime_law():
    """|z| = X (v T)^(1/k), T ~ BetaPrime(1/k, v) (scipy's), gives the documented median 0.018, 99 % 2.6."""
    k, v = 0.2, 40.0
    x = math.sqrt(0.22 * math.gamma(1 / k) / math.gamma(3 / k))
    for q, documented in ((0.5, 0.018), (0.99, 2.6)):
        a = x * (v * stats.betaprime(1 / k, v).ppf(q)) ** (1 / k)
        assert a == pytest.approx(documented, rel=0.03)
        assert float(gps_cdf(a, **PAPER) - gps_cdf(-a, **PAPER)) == pytest.approx(q, abs=1e-9)
