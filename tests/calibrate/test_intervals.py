"""Intervals of θ under serially correlated residuals (MODEL §15, docs/calibration.md "Uncertainty").

A small linear regression with the shape of a drive log: a constant regressor (the empty chain), a ramp
(the loaded length growing along a pass) and a slowly varying one (the load level), AR(1) errors of
φ = 0.8, in two segments. Over seeded repeats the prewhitened HAC interval of
:func:`~scraperflow.calibrate.fit.theta_intervals` covers the truth at about the nominal 95 %; the
ordinary least-squares interval of the same data does not.
"""

from __future__ import annotations

import numpy as np
import pytest
import statsmodels.api as sm

from scraperflow.calibrate import fit as F

N, PHI, REPEATS = 1000, 0.8, 400
BETA = np.array([0.3, 0.5, 0.2])


def _design(rng):
    t = np.arange(N)
    slow = np.zeros(N)
    for k in range(1, N):
        slow[k] = 0.97 * slow[k - 1] + rng.normal()
    return np.column_stack([np.ones(N), t / N, 1.0 + 0.2 * slow]) * 1e5


def _ar1(rng, n, phi, sigma):
    e = np.empty(n)
    e[0] = rng.normal(0, sigma)
    innov = rng.normal(0, sigma * np.sqrt(1 - phi * phi), n)
    for k in range(1, n):
        e[k] = phi * e[k - 1] + innov[k]
    return e


def _fgls_fit(x, y, seg) -> F.LinearFit:
    """The statistics of fit_power on a linear model: OLS, ρ of its residuals, Prais–Winsten refit."""
    b_ols = np.linalg.lstsq(x, y, rcond=None)[0]
    rho = F.ar1_coefficient(y - x @ b_ols, seg)
    b = np.linalg.lstsq(F.prais_winsten(x, seg, rho), F.prais_winsten(y, seg, rho), rcond=None)[0]
    return F.LinearFit(theta=b, jacobian=x, predicted_w=x @ b, residual_w=y - x @ b, r2=1.0, condition_number=1.0,
                       vif=np.ones(3), singular_values=np.ones(3), iterations=1, ar1=rho)


def test_prewhitened_hac_covers_at_the_nominal_rate_and_ols_does_not():
    rng = np.random.default_rng(190)
    seg = np.repeat([0, 1], N // 2)
    hac, ols, lags = [], [], []
    for _ in range(REPEATS):
        x = _design(rng)
        y = x @ BETA + _ar1(rng, N, PHI, 2e4)
        fit = _fgls_fit(x, y, seg)
        iv = F.theta_intervals(fit, seg, np.ones(N, bool), rng, n_draws=10)
        hac.append((iv.ci_low <= BETA) & (BETA <= iv.ci_high))
        o = sm.OLS(y, x).fit()
        lo, hi = o.conf_int().T
        ols.append((lo <= BETA) & (BETA <= hi))
        lags.append(iv.hac_lags)
        assert iv.ar1 == pytest.approx(PHI, abs=0.15)
    hac, ols = np.mean(hac, axis=0), np.mean(ols, axis=0)
    # 400 repeats: the binomial spread of a 95 % coverage is ±2.2 % (2σ); ρ estimated from 500-row segments is
    # biased low by ≈ (2 + 4ρ)/500 ≈ 0.01 (measured 0.792 for 0.8), which costs about 1 % of coverage
    assert np.all((hac >= 0.92) & (hac <= 0.98)), hac
    assert np.all(ols[1:] < 0.80), ols  # the serially correlated regressors: OLS intervals far too narrow
    assert max(lags) <= 20  # the whitened residuals are nearly white: a short bandwidth


def test_andrews_bandwidth_grows_with_the_autocorrelation():
    assert F.andrews_bandwidth(0.0, 1000) == 1
    assert F.andrews_bandwidth(0.3, 1000) < F.andrews_bandwidth(0.8, 1000) < F.andrews_bandwidth(0.8, 8000)
    # Andrews (1991) AR(1) plug-in: 1.1447 (α n)^(1/3), α = 4ρ²/((1 − ρ)²(1 + ρ)²); ρ 0.5, n 1000: α = 1.778, 13.9
    assert F.andrews_bandwidth(0.5, 1000) == 14
    assert F.andrews_bandwidth(0.9, 40) == 10  # at most n/4


def test_prais_winsten_whitens_ar1_within_segments():
    rng = np.random.default_rng(3)
    e = np.r_[_ar1(rng, 5000, 0.8, 1.0), _ar1(rng, 5000, 0.8, 1.0)]
    seg = np.repeat([0, 1], 5000)
    w = F.prais_winsten(e, seg, 0.8)
    assert abs(F.lag1_autocorrelation(w, seg)) < 0.03
    assert np.std(w) == pytest.approx(0.6, rel=0.03)  # the innovations: σ √(1 − φ²)
    assert w[5000] == pytest.approx(0.6 * e[5000])  # a segment's first row: √(1 − ρ²) e₀, no pair across the gap
    with pytest.raises(ValueError):
        F.theta_intervals(_fgls_fit(np.ones((10, 3)), np.ones(10), np.zeros(10, int)), np.zeros(9, int),
                          np.ones(10, bool), rng)
