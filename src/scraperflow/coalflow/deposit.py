"""Exact-mass deposit weights of a moving loading zone on the grid (docs/model.md §3.2).

For each step and drum the mass m_d^n loaded during the step is distributed over cells
with weights ω_i = I_i / Σ_j I_j, where I_i is the time integral of the overlap between the
loading zone and the pre-image of cell i. With the *characteristic* pre-image (CFL = 1, full
step) the deposit lands exactly where the coal is at the end of the step, which makes the
CFL = 1 scheme the exact solution of the cell-averaged problem.
"""

from __future__ import annotations

import numpy as np


def _p(z):
    """P(z) = max(z, 0)² / 2 [m²]."""
    zp = np.maximum(z, 0.0)
    return 0.5 * zp * zp


def _overlap(a, b, c, e):
    """|[a, b] ∩ [c, e]| [m]."""
    return np.maximum(0.0, np.minimum(b, e) - np.maximum(a, c))


def swept_overlap_integral(a, b, c, e, u, dt):
    """I = ∫_0^Δt |[a + uτ, b + uτ] ∩ [c, e]| dτ [m s].

    Parameters
    ----------
    a, b : array_like
        Window [a, b] at τ = 0 [m].
    c, e : array_like
        Loading zone [c, e] [m] (fixed during the step).
    u : array_like
        Speed of the window relative to the zone [m/s].
    dt : array_like
        Step length Δt [s].

    Notes
    -----
    I = [G(uΔt) − G(0)]/u with G(s) = P(b+s−c) − P(a+s−c) − P(b+s−e) + P(a+s−e),
    P(z) = max(z, 0)²/2; for u → 0, I = Δt |[a, b] ∩ [c, e]| (docs/model.md §3.2).
    """
    a, b, c, e, u, dt = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (a, b, c, e, u, dt)))

    def g(s):
        return _p(b + s - c) - _p(a + s - c) - _p(b + s - e) + _p(a + s - e)

    s1 = u * dt
    small = np.abs(s1) <= 1e-9 * np.maximum(b - a, 1e-300)
    u_safe = np.where(small, 1.0, u)
    swept = (g(s1) - g(np.zeros_like(s1))) / u_safe
    # for a (nearly) fixed window use the midpoint overlap: exact for |uΔt| → 0
    fixed = dt * _overlap(a + 0.5 * s1, b + 0.5 * s1, c, e)
    return np.where(small, fixed, swept)


def deposit_weights(
    *,
    dx_m: float,
    zone_lo_m,
    zone_hi_m,
    shift_m,
    rel_speed_m_per_s,
    dt_s,
):
    """Cell indices and weights of a deposit, vectorised over rows (steps × drums).

    Parameters
    ----------
    dx_m : float
        Cell width Δx [m].
    zone_lo_m, zone_hi_m : array_like, shape (R,)
        Loading zone [c, e] clipped to [0, L] [m].
    shift_m : array_like, shape (R,)
        Pre-image shift: v_c Δt for the characteristic deposit, 0 for the cell average [m].
    rel_speed_m_per_s : array_like, shape (R,)
        u = v_c − u_d (characteristic) or −u_d (cell average) [m/s].
    dt_s : array_like, shape (R,)
        Step length [s].

    Returns
    -------
    idx : ndarray of int, shape (R, K)
        Cell indices (may be ≥ N: coal that reaches the head within the step; never < 0).
    weight : ndarray, shape (R, K)
        ω, each row summing to 1 (0 for padded entries).

    Notes
    -----
    Cell i's pre-image is [x_{i−1/2} − shift, x_{i+1/2} − shift]; I_i by
    :func:`swept_overlap_integral`; ω_i = I_i / Σ_j I_j (docs/model.md §3.2).
    """
    c = np.atleast_1d(np.asarray(zone_lo_m, dtype=float))
    e = np.atleast_1d(np.asarray(zone_hi_m, dtype=float))
    shift = np.broadcast_to(np.asarray(shift_m, dtype=float), c.shape)
    u = np.broadcast_to(np.asarray(rel_speed_m_per_s, dtype=float), c.shape)
    dt = np.broadcast_to(np.asarray(dt_s, dtype=float), c.shape)
    sweep = u * dt
    smax = np.maximum(sweep, 0.0)
    width = np.max(e - c + np.abs(sweep)) if c.size else 0.0
    k = int(np.ceil(width / dx_m)) + 4
    i_lo = np.floor((c + shift - smax) / dx_m).astype(np.int64) - 1
    idx = i_lo[:, None] + np.arange(k)[None, :]
    a = idx * dx_m - shift[:, None]
    integral = swept_overlap_integral(a, a + dx_m, c[:, None], e[:, None], u[:, None], dt[:, None])
    integral = np.where(idx >= 0, integral, 0.0)
    total = integral.sum(axis=1)
    # degenerate zone (zero width after clipping): put everything into the cell holding c
    bad = total <= 0.0
    if np.any(bad):
        cell = np.floor((c[bad] + shift[bad]) / dx_m).astype(np.int64).clip(0)
        integral[bad] = (idx[bad] == cell[:, None]).astype(float)
        total = integral.sum(axis=1)
    weight = integral / total[:, None]
    idx = np.maximum(idx, 0)
    return idx, weight
