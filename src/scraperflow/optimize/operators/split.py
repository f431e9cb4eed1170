"""The ARSBX operator: deterministic SBX/RSBX split of the mating pool (docs/model.md §7.2)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from scraperflow.optimize.operators.mutation import ClampOrder, draw_polynomial_mutation, polynomial_mutation
from scraperflow.optimize.operators.rsbx import rsbx_children
from scraperflow.optimize.operators.sbx import draw_sbx, sbx_beta, sbx_children

#: Tags stored on solutions: 0 initial population, 1 SBX child, 2 RSBX child.
TAG_INITIAL, TAG_SBX, TAG_RSBX = 0, 1, 2


def operator_split(n_offspring: int, ps: float) -> tuple[int, int]:
    """Numbers of SBX and RSBX pairs (n_S, n_R) for a mating pool of ``n_offspring`` rows.

    Parameters
    ----------
    n_offspring : int
        N, even [-].
    ps : float
        Probability (share) of SBX pairs, in [0, 1] [-].

    Notes
    -----
    n_S = floor(ps·N/2 + ½), n_R = N/2 − n_S, so n_S + n_R = N/2 always. **Δ** PlatEMO's
    2·round(N ps/2) + 2·round(N(1−ps)/2) can total N + 2 at exact .5 ties.
    """
    if n_offspring < 2 or n_offspring % 2:
        raise ValueError(f"n_offspring must be even and >= 2, got {n_offspring}")
    if not 0.0 <= ps <= 1.0:
        raise ValueError(f"ps must lie in [0, 1], got {ps}")
    half = n_offspring // 2
    n_s = min(half, int(math.floor(ps * half + 0.5)))
    return n_s, half - n_s


@dataclass(frozen=True)
class VariationSettings:
    """Operator settings of one ARSBX application.

    Attributes
    ----------
    crossover_probability : float
        p_c per pair [-].
    crossover_eta : float
        η_c [-].
    mutation_probability : float
        p_m per variable [-].
    mutation_eta : float
        η_m [-].
    clamp_order : {"clamp_pm_clamp", "reference"}
        See :func:`~scraperflow.optimize.operators.mutation.polynomial_mutation`.
    """

    crossover_probability: float
    crossover_eta: float
    mutation_probability: float
    mutation_eta: float
    clamp_order: ClampOrder = "clamp_pm_clamp"


def arsbx_variation(
    pool_x: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    basis: np.ndarray,
    centre: np.ndarray,
    ps: float,
    settings: VariationSettings,
    rng: np.random.Generator,
    *,
    scale: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Offspring of ARSBX from a mating pool, with their operator tags.

    Parameters
    ----------
    pool_x : numpy.ndarray
        Mating pool, shape (N, D), N even.
    lower, upper : numpy.ndarray
        Box bounds, shape (D,).
    basis, centre : numpy.ndarray
        Rotation basis B (D, D) and centring point m (D,) of RSBX, in the rotation units.
    ps : float
        SBX share [-]; 1 gives plain SBX (NSGA-II), 0 RSBX only.
    settings : VariationSettings
        Crossover and mutation settings.
    rng : numpy.random.Generator
        Source of all randomness.
    scale : numpy.ndarray, optional
        If given (shape (D,)), RSBX works in x/scale units (``rotation_normalise``); B and m
        must then be computed in the same units.

    Returns
    -------
    (offspring_x, tags) : tuple of numpy.ndarray
        N offspring inside the box, and their tags (1 SBX, 2 RSBX).

    Notes
    -----
    Rows 0…2n_S−1 form the SBX pairs (i, i + n_S); the remaining 2n_R rows the RSBX pairs
    (i, i + n_R) of their block. Offspring order: SBX first children, SBX second children,
    RSBX first children, RSBX second children. Draw order: SBX, RSBX, mutation.
    Then clamp → polynomial mutation → clamp (docs/model.md §7.5).
    """
    x = np.asarray(pool_x, dtype=float)
    n, d = x.shape
    n_s, n_r = operator_split(n, ps)
    sbx_block = x[: 2 * n_s]
    rsbx_block = x[2 * n_s:]

    draws_s = draw_sbx(rng, n_s, d, settings.crossover_probability)
    c1s, c2s = sbx_children(sbx_block[:n_s], sbx_block[n_s:], sbx_beta(draws_s, settings.crossover_eta))

    draws_r = draw_sbx(rng, n_r, d, settings.crossover_probability)
    beta_r = sbx_beta(draws_r, settings.crossover_eta)
    if scale is None:
        c1r, c2r = rsbx_children(rsbx_block[:n_r], rsbx_block[n_r:], beta_r, basis, centre)
    else:
        c1r, c2r = rsbx_children(rsbx_block[:n_r] / scale, rsbx_block[n_r:] / scale, beta_r, basis, centre)
        c1r, c2r = c1r * scale, c2r * scale

    children = np.vstack([c1s, c2s, c1r, c2r])
    tags = np.concatenate([np.full(2 * n_s, TAG_SBX), np.full(2 * n_r, TAG_RSBX)]).astype(np.int8)
    site, r = draw_polynomial_mutation(rng, children.shape, settings.mutation_probability)
    offspring = polynomial_mutation(
        children, lower, upper, site, r, settings.mutation_eta, clamp_order=settings.clamp_order
    )
    return offspring, tags
