"""Serial correlation of drive-log residuals: lag-1 autocorrelation and AR(1) whitening within segments,
the Newey–West bandwidth, and the moving-block bootstrap of the drive split (MODEL §15).

Pure functions of arrays; a *segment* is a run of rows without a logging gap, and no pair, lag or
block spans two segments.
"""

from __future__ import annotations

import math

import numpy as np

#: multiple of the AR(1) MSE-optimal block length of the drive-split bootstrap (:mod:`~scraperflow.calibrate.shares`)
BLOCK_FACTOR = 3.0
#: largest AR(1) coefficient the prewhitening uses [-] (ρ → 1 would difference the signal away)
RHO_MAX = 0.98


def prais_winsten(x, segment, rho: float) -> np.ndarray:
    """Quasi-differences of the rows of ``x`` within segments (the AR(1) whitening of Prais–Winsten) [x].

    Notes
    -----
    Row i of a segment becomes x_i − ρ x_{i−1}; its first row √(1 − ρ²) x_0 (no pair spans a gap).
    For AR(1) errors e_i = ρ e_{i−1} + ε_i the transformed errors are the white ε_i.

    References
    ----------
    Prais, S. J., Winsten, C. B. (1954). Trend estimators and serial correlation. Cowles Commission
    Discussion Paper 383.
    """
    x = np.asarray(x, float)
    seg = np.asarray(segment)
    out = x.copy()
    same = seg[1:] == seg[:-1]
    out[1:][same] -= rho * x[:-1][same]
    first = np.r_[True, ~same]
    out[first] *= math.sqrt(1.0 - rho * rho)
    return out


def ar1_coefficient(residual, segment) -> float:
    """AR(1) coefficient of the residuals for the prewhitening: the lag-1 autocorrelation within
    segments, in [0, :data:`RHO_MAX`] [-]."""
    return float(min(max(lag1_autocorrelation(residual, segment), 0.0), RHO_MAX))


def lag1_autocorrelation(residual, segment) -> float:
    """Lag-1 autocorrelation of the residuals, pairs within one segment only [-]."""
    r = np.asarray(residual, float) - np.mean(residual)
    seg = np.asarray(segment)
    same = seg[1:] == seg[:-1]
    den = float(np.sum(r * r))
    return float(np.sum(r[1:][same] * r[:-1][same]) / den) if den > 0 else 0.0


def block_length(n: int, rho: float) -> int:
    """Moving-block length for AR(1)-like residuals [samples].

    Notes
    -----
    l = c (3n/2)^{1/3} (2ρ/(1 − ρ²))^{2/3}: the AR(1) case of the MSE-optimal moving-block length
    (Bühlmann & Künsch 1999) times c = :data:`BLOCK_FACTOR`, at least 1 and at most n/4.
    """
    rho = min(max(rho, 0.0), 0.99)
    if rho <= 0:
        return 1
    b = BLOCK_FACTOR * (1.5 * n) ** (1 / 3) * (2 * rho / (1 - rho * rho)) ** (2 / 3)
    return int(min(max(1, math.ceil(b)), max(1, n // 4)))


def moving_block_indices(segment, length: int, rng: np.random.Generator) -> np.ndarray:
    """Row indices of one moving-block bootstrap series: blocks of ``length`` drawn within each segment.

    Out[i] is the row whose value takes the place of row i; the rows of a segment are drawn from
    that segment only (no block spans a gap).
    """
    seg = np.asarray(segment)
    out = np.empty(seg.size, dtype=int)
    for s in np.unique(seg):
        idx = np.flatnonzero(seg == s)
        n = idx.size
        lb = min(length, n)
        starts = rng.integers(0, n - lb + 1, size=math.ceil(n / lb))
        local = (starts[:, None] + np.arange(lb)[None, :]).ravel()[:n]
        out[idx] = idx[local]
    return out


def moving_block_resample(residual, segment, length: int, rng: np.random.Generator) -> np.ndarray:
    """One moving-block bootstrap series: blocks of ``length`` drawn within each segment, centred."""
    r = np.asarray(residual, float)
    seg = np.asarray(segment)
    centred = r.copy()
    for s in np.unique(seg):
        m = seg == s
        centred[m] -= r[m].mean()
    return centred[moving_block_indices(seg, length, rng)]


def andrews_bandwidth(rho: float, n: int) -> int:
    """Bartlett-kernel bandwidth of a Newey–West covariance for AR(1) scores [lags].

    Notes
    -----
    S = 1.1447 (α̂ n)^{1/3}, α̂ = 4ρ²/((1 − ρ)²(1 + ρ)²): Andrews' (1991) plug-in for the Bartlett
    kernel with an AR(1) approximating model; at least 1 lag, at most n/4.

    References
    ----------
    Andrews, D. W. K. (1991). Heteroskedasticity and autocorrelation consistent covariance matrix
    estimation. Econometrica 59(3), 817–858.
    """
    rho = min(max(float(rho), 0.0), RHO_MAX)
    alpha = 4 * rho * rho / ((1 - rho) ** 2 * (1 + rho) ** 2)
    return int(min(max(1, math.ceil(1.1447 * (alpha * n) ** (1 / 3))), max(1, n // 4)))
