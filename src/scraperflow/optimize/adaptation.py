"""Survivor-count update of the SBX share ps and of the rotation (docs/model.md §7.6)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from scraperflow.optimize.operators.rsbx import rotation_basis
from scraperflow.optimize.operators.split import TAG_RSBX, TAG_SBX


def default_ps_slope(n_obj: int, n_var: int) -> float:
    """k = M √D [-] (PlatEMO ``UpdateParameter.m``; 3.4641 for M = 2, D = 3)."""
    return n_obj * math.sqrt(n_var)


def ps_update(n_sbx: int, n_rsbx: int, fe: int, max_fe: int, slope: float) -> float:
    """SBX share from the survivor counts.

    Parameters
    ----------
    n_sbx, n_rsbx : int
        n1, n2: current population members tagged 1 (SBX) and 2 (RSBX) [-].
    fe, max_fe : int
        Evaluations so far and budget [-].
    slope : float
        k [-].

    Returns
    -------
    float
        ps ∈ (0, 1).

    Notes
    -----
    r = [(n1 + 1)/(n1 + n2 + 2) − ½]·FE/maxFE,  ps = 1/(1 + exp(−k r))  ((79), (80)).
    ps = ½ at FE = 0 and whenever n1 = n2. For N members and FE ≤ maxFE,
    ps ∈ [σ(−k(N+1)/(N+2) + k/2), σ(k(N+1)/(N+2) − k/2)] = [0.1547, 0.8453] for N = 100, k = 2√3.
    """
    if n_sbx < 0 or n_rsbx < 0:
        raise ValueError("survivor counts must be >= 0")
    if max_fe <= 0 or not 0 <= fe <= max_fe:
        raise ValueError(f"need 0 <= fe <= max_fe and max_fe > 0, got fe={fe}, max_fe={max_fe}")
    r = ((n_sbx + 1.0) / (n_sbx + n_rsbx + 2.0) - 0.5) * fe / max_fe
    return 1.0 / (1.0 + math.exp(-slope * r))


@dataclass(frozen=True)
class AdaptiveState:
    """ARSBX parameters after an update.

    Attributes
    ----------
    basis : numpy.ndarray
        Rotation basis B (D, D).
    centre : numpy.ndarray
        Centring point m (D,).
    ps : float
        SBX share [-].
    n_sbx, n_rsbx : int
        Survivor counts n1, n2 the update used [-].
    """

    basis: np.ndarray
    centre: np.ndarray
    ps: float
    n_sbx: int
    n_rsbx: int


def update_parameters(
    population_x: np.ndarray,
    tags: np.ndarray,
    fe: int,
    max_fe: int,
    slope: float,
    *,
    scale: np.ndarray | None = None,
) -> AdaptiveState:
    """PlatEMO's ``UpdateParameter``: (B, m) from the population, ps from the survivor tags.

    Parameters
    ----------
    population_x : numpy.ndarray
        Current population (after environmental selection), shape (N, D).
    tags : numpy.ndarray
        Operator tags of the members (0 initial, 1 SBX, 2 RSBX).
    fe, max_fe : int
        Evaluations so far and budget.
    slope : float
        k of the logistic update.
    scale : numpy.ndarray, optional
        Rotation in x/scale units (``rotation_normalise``).
    """
    tags = np.asarray(tags)
    n1 = int(np.count_nonzero(tags == TAG_SBX))
    n2 = int(np.count_nonzero(tags == TAG_RSBX))
    x = np.asarray(population_x, dtype=float)
    basis, centre = rotation_basis(x if scale is None else x / scale)
    return AdaptiveState(basis=basis, centre=centre, ps=ps_update(n1, n2, fe, max_fe, slope), n_sbx=n1, n_rsbx=n2)
