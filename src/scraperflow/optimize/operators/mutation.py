"""Clamping and polynomial mutation (docs/model.md §7.5)."""

from __future__ import annotations

from typing import Literal

import numpy as np

ClampOrder = Literal["clamp_pm_clamp", "reference"]


def clamp(x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Clamp decision vectors to the box [lower, upper] per coordinate."""
    return np.minimum(np.maximum(np.asarray(x, dtype=float), lower), upper)


def draw_polynomial_mutation(
    rng: np.random.Generator, shape: tuple[int, int], mutation_probability: float
) -> tuple[np.ndarray, np.ndarray]:
    """Draw the mutation sites and the r values of polynomial mutation.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of randomness.
    shape : tuple of int
        (n, D) of the decision matrix.
    mutation_probability : float
        p_m, probability that a variable is mutated [-].

    Returns
    -------
    (site, r) : tuple of numpy.ndarray
        Boolean mutation mask and U(0,1) draws, both of ``shape``; drawn in that order
        (as PlatEMO: ``Site = rand < proM/D; mu = rand``).
    """
    if not 0.0 <= mutation_probability <= 1.0:
        raise ValueError(f"mutation_probability must lie in [0, 1], got {mutation_probability}")
    site = rng.random(shape) < mutation_probability
    r = rng.random(shape)
    return site, r


def _real_root(base: np.ndarray, degree: float) -> np.ndarray:
    """Real root sign(b)|b|^(1/degree) (MATLAB ``nthroot`` for odd ``degree``)."""
    return np.sign(base) * np.abs(base) ** (1.0 / degree)


def polynomial_mutation(
    x: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    site: np.ndarray,
    r: np.ndarray,
    eta_m: float,
    *,
    clamp_order: ClampOrder = "clamp_pm_clamp",
) -> np.ndarray:
    """Polynomial mutation with the given draws, including the clamping steps.

    Parameters
    ----------
    x : numpy.ndarray
        Decision vectors after crossover, shape (n, D) (may lie outside the box).
    lower, upper : numpy.ndarray
        Box bounds l, u, shape (D,).
    site, r : numpy.ndarray
        Mutation mask and U(0,1) draws from :func:`draw_polynomial_mutation`.
    eta_m : float
        Distribution index η_m [-].
    clamp_order : {"clamp_pm_clamp", "reference"}
        ``"clamp_pm_clamp"``: clamp, mutate, clamp (default). ``"reference"``: mutate the
        unclamped vector and clamp afterwards, as PlatEMO (which clamps at evaluation); the
        root is then the real odd root, which requires η_m + 1 to be an odd integer.

    Returns
    -------
    numpy.ndarray
        Mutated vectors inside the box.

    Notes
    -----
    δ1 = (x−l)/(u−l), δ2 = (u−x)/(u−l), q = η_m + 1:
    r ≤ ½: x ← x + (u−l)[(2r + (1−2r)(1−δ1)^q)^{1/q} − 1];
    r > ½: x ← x + (u−l)[1 − (2(1−r) + 2(r−½)(1−δ2)^q)^{1/q}].

    References
    ----------
    Deb K., Goyal M. (1996), Comput. Sci. Inform. 26(4), 30–45; PlatEMO ``ARSBX.m``.
    """
    q = float(eta_m) + 1.0
    if clamp_order == "reference":
        if not (q.is_integer() and int(q) % 2 == 1):
            raise ValueError(f'clamp_order="reference" needs eta_m + 1 odd (real odd root), got eta_m={eta_m}')
        y = np.asarray(x, dtype=float).copy()
    elif clamp_order == "clamp_pm_clamp":
        y = clamp(x, lower, upper)
    else:
        raise ValueError(f"unknown clamp_order {clamp_order!r}")
    lower = np.broadcast_to(np.asarray(lower, dtype=float), y.shape)
    upper = np.broadcast_to(np.asarray(upper, dtype=float), y.shape)
    span = upper - lower
    d1 = (y - lower) / span
    d2 = (upper - y) / span
    low = site & (r <= 0.5)
    high = site & (r > 0.5)
    # far outside the box ("reference" order) the powers may overflow to ±inf in IEEE
    # arithmetic, exactly as in MATLAB; the final clamp then returns a bound
    with np.errstate(over="ignore", invalid="ignore"):
        step_low = span * (_real_root(2.0 * r + (1.0 - 2.0 * r) * (1.0 - d1) ** q, q) - 1.0)
        step_high = span * (1.0 - _real_root(2.0 * (1.0 - r) + 2.0 * (r - 0.5) * (1.0 - d2) ** q, q))
        mutated = np.where(low, y + step_low, np.where(high, y + step_high, y))
    mutated = np.where(np.isnan(mutated), y, mutated)
    return clamp(mutated, lower, upper)
