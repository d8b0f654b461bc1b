"""The random channel under fixed seeds: shadowing field statistics, fading, noise."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rf_support import small_mission

from rf_world.radio import RadioScene, ShadowingField, fading_power_gain, rss_dbm, sample_rss_dbm

SIGMA, CORR = 4.0, 6.0


@pytest.fixture(scope="module")
def field() -> ShadowingField:
    return ShadowingField((240.0, 240.0), SIGMA, CORR, np.random.default_rng(7))


def _grid(field: ShadowingField, step: float = 1.0) -> np.ndarray:
    x = np.arange(0.0, 240.0 + 1e-9, step)
    xx, yy = np.meshgrid(x, x)
    return field(np.column_stack([xx.ravel(), yy.ravel()])).reshape(xx.shape)


def test_shadowing_mean_and_std(field: ShadowingField) -> None:
    v = _grid(field)
    # ~240^2 / (2 pi 6^2) = 250 independent patches: the mean is known to ~0.25 dB.
    assert abs(v.mean()) < 0.8
    assert v.std() == pytest.approx(SIGMA, rel=0.1)


def _correlation(v: np.ndarray, lag: int) -> float:
    a = np.concatenate([v[:, :-lag].ravel(), v[:-lag, :].ravel()])
    b = np.concatenate([v[:, lag:].ravel(), v[lag:, :].ravel()])
    return float(np.corrcoef(a, b)[0, 1])


def test_shadowing_correlation_is_exponential_with_the_given_length(field: ShadowingField
                                                                    ) -> None:
    v = _grid(field)
    for lag in (2, 6, 12):
        assert _correlation(v, lag) == pytest.approx(math.exp(-lag / CORR), abs=0.07), lag
    # The 1/e distance, estimated from the lag-6 correlation.
    est = -6.0 / math.log(_correlation(v, 6))
    assert est == pytest.approx(CORR, rel=0.2)
    assert abs(_correlation(v, 40)) < 0.1


def test_shadowing_is_one_consistent_field(field: ShadowingField) -> None:
    pts = np.random.default_rng(0).uniform(0, 240, size=(200, 2))
    whole = field(pts)
    piecewise = np.concatenate([field(pts[i:i + 1]) for i in range(len(pts))])
    np.testing.assert_array_equal(whole, piecewise)
    # Continuous between nodes; the same seed gives the same field, another seed another.
    np.testing.assert_allclose(field(pts + 1e-6), whole, atol=1e-3)
    again = ShadowingField((240.0, 240.0), SIGMA, CORR, np.random.default_rng(7))
    np.testing.assert_array_equal(again(pts), whole)
    other = ShadowingField((240.0, 240.0), SIGMA, CORR, np.random.default_rng(8))
    assert np.corrcoef(other(pts), whole)[0, 1] < 0.5


def test_rayleigh_fading_statistics() -> None:
    g = fading_power_gain("rayleigh", 200_000, np.random.default_rng(1))
    assert g.mean() == pytest.approx(1.0, rel=0.01)
    assert g.var() == pytest.approx(1.0, rel=0.03)  # exponential power
    # Mean of the dB value: -10 gamma / ln 10 = -2.51 dB.
    assert np.mean(10 * np.log10(g)) == pytest.approx(-2.507, abs=0.05)


@pytest.mark.parametrize("k_db", [0.0, 6.0, 12.0])
def test_rician_fading_statistics(k_db: float) -> None:
    g = fading_power_gain("rician", 200_000, np.random.default_rng(2), rician_k_db=k_db)
    k = 10 ** (k_db / 10)
    assert g.mean() == pytest.approx(1.0, rel=0.01)
    assert g.var() == pytest.approx((1 + 2 * k) / (k + 1) ** 2, rel=0.04)


def test_receiver_noise_statistics() -> None:
    out = sample_rss_dbm(np.full(100_000, -50.0), np.random.default_rng(3), noise_db=2.0)
    assert out.mean() == pytest.approx(-50.0, abs=0.03)
    assert out.std() == pytest.approx(2.0, rel=0.02)


def test_rss_random_part_comes_from_the_passed_rng() -> None:
    m = small_mission(radio={"shadowing": {"sigma_db": 6.0, "corr_m": 4.0},
                             "fading": "rician", "noise_db": 1.0})
    pts = np.array([[5.0, 5.0, 1.5]] * 2000)
    det = rss_dbm(m, pts, 0.0)
    assert np.all(det == det[0])
    np.testing.assert_array_equal(rss_dbm(m, pts, 0.0, rng=np.random.default_rng(1),
                                          include_random=False), det)
    a = rss_dbm(m, pts, 0.0, rng=np.random.default_rng(5))
    b = rss_dbm(m, pts, 0.0, rng=np.random.default_rng(5))
    c = rss_dbm(m, pts, 0.0, rng=np.random.default_rng(6))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    # Samples scatter around the local mean: the deterministic value plus the fixed shadowing.
    local = det[0] + RadioScene(m).shadowing_db(pts[:1])[0]
    lin = np.mean(10 ** (a / 10))
    assert 10 * np.log10(lin) == pytest.approx(local + 10 * np.log10(np.mean(
        10 ** (np.random.default_rng(0).normal(0, 1.0, 200_000) / 10))), abs=0.15)
