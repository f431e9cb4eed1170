"""Simulated binary crossover (SBX), unbounded, as in PlatEMO's ARSBX (docs/model.md §7.3)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SbxDraws:
    """The random numbers one SBX application consumes.

    Attributes
    ----------
    u : numpy.ndarray
        Spread draws U(0,1), shape (n_pairs, n_var) [-].
    flip : numpy.ndarray
        True where β changes sign, shape (n_pairs, n_var).
    keep : numpy.ndarray
        True where β is set to 1 (variable exchanged, not blended), shape (n_pairs, n_var).
    crossed : numpy.ndarray
        True where the pair is crossed at all (U(0,1) ≤ p_c), shape (n_pairs,).
    """

    u: np.ndarray
    flip: np.ndarray
    keep: np.ndarray
    crossed: np.ndarray


def draw_sbx(rng: np.random.Generator, n_pairs: int, n_var: int, crossover_probability: float) -> SbxDraws:
    """Draw the random numbers of one SBX application.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of all randomness.
    n_pairs : int
        Number of parent pairs [-].
    n_var : int
        Number of decision variables D [-].
    crossover_probability : float
        p_c, probability that a pair is crossed [-].

    Notes
    -----
    Draw order (fixed, for reproducibility): u, sign flips, β = 1 sites, pair crossing.
    """
    if n_pairs < 0 or n_var < 1:
        raise ValueError("n_pairs must be >= 0 and n_var >= 1")
    if not 0.0 <= crossover_probability <= 1.0:
        raise ValueError(f"crossover_probability must lie in [0, 1], got {crossover_probability}")
    u = rng.random((n_pairs, n_var))
    flip = rng.random((n_pairs, n_var)) < 0.5
    keep = rng.random((n_pairs, n_var)) < 0.5
    crossed = rng.random(n_pairs) <= crossover_probability
    return SbxDraws(u=u, flip=flip, keep=keep, crossed=crossed)


def sbx_beta(draws: SbxDraws, eta_c: float) -> np.ndarray:
    """Spread factors β of SBX, shape (n_pairs, n_var) [-].

    Notes
    -----
    β = (2u)^{1/(η_c+1)} for u ≤ ½, else (2 − 2u)^{−1/(η_c+1)}; β ← −β where ``flip``;
    β ← 1 where ``keep``; β ← 1 for every variable of a pair that is not ``crossed``.

    References
    ----------
    Deb K., Agrawal R.B. (1995), Complex Systems 9, 115–148; PlatEMO ``ARSBX.m`` (Pan et al. 2021).
    """
    if eta_c < 0:
        raise ValueError(f"eta_c must be >= 0, got {eta_c}")
    u = draws.u
    e = 1.0 / (eta_c + 1.0)
    beta = np.where(u <= 0.5, (2.0 * u) ** e, (2.0 - 2.0 * u) ** -e)  # u < 1: finite
    beta = np.where(draws.flip, -beta, beta)
    beta = np.where(draws.keep, 1.0, beta)
    beta = np.where(draws.crossed[:, None], beta, 1.0)
    return beta


def sbx_children(p1: np.ndarray, p2: np.ndarray, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Children of SBX for parent arrays of shape (n_pairs, n_var) and spread factors β.

    Parameters
    ----------
    p1, p2 : numpy.ndarray
        First and second parents, rows are pairs.
    beta : numpy.ndarray
        Spread factors from :func:`sbx_beta`, same shape.

    Returns
    -------
    (c1, c2) : tuple of numpy.ndarray
        First and second children; no bounds are applied.

    Notes
    -----
    c₁ = (p₁+p₂)/2 + β∘(p₁−p₂)/2,  c₂ = (p₁+p₂)/2 − β∘(p₁−p₂)/2.
    """
    p1 = np.asarray(p1, dtype=float)
    p2 = np.asarray(p2, dtype=float)
    if p1.shape != p2.shape or p1.shape != np.shape(beta):
        raise ValueError(f"shape mismatch: p1 {p1.shape}, p2 {p2.shape}, beta {np.shape(beta)}")
    mid = 0.5 * (p1 + p2)
    half = 0.5 * beta * (p1 - p2)
    return mid + half, mid - half
