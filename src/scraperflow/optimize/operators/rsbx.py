"""Rotation-based SBX (RSBX): SBX in the eigenbasis of the population covariance (§7.4)."""

from __future__ import annotations

import numpy as np

from scraperflow.optimize.operators.sbx import sbx_children


def rotation_basis(population_x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenbasis and mean of the current population in decision space.

    Parameters
    ----------
    population_x : numpy.ndarray
        Decision vectors, shape (N, D), in the units the rotation works in.

    Returns
    -------
    basis : numpy.ndarray
        B, shape (D, D), orthonormal columns = eigenvectors of cov(X), sorted by descending
        eigenvalue.
    mean : numpy.ndarray
        m = mean(X), shape (D,).

    Notes
    -----
    C = cov(X) (unbiased, N − 1) = B Λ Bᵀ by a symmetric eigendecomposition (``eigh``), as
    PlatEMO's ``UpdateParameter.m`` does with ``eig``. The full basis is used, not only the
    leading eigenvector (docs/model.md §7.4 Δ).
    """
    x = np.asarray(population_x, dtype=float)
    if x.ndim != 2 or x.shape[0] < 2:
        raise ValueError(f"population_x must have shape (N >= 2, D), got {x.shape}")
    cov = np.cov(x, rowvar=False, ddof=1).reshape(x.shape[1], x.shape[1])
    eigval, eigvec = np.linalg.eigh(cov)
    order = np.argsort(-eigval, kind="stable")
    return eigvec[:, order], x.mean(axis=0)


def rsbx_children(
    p1: np.ndarray, p2: np.ndarray, beta: np.ndarray, basis: np.ndarray, centre: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Children of rotation-based SBX.

    Parameters
    ----------
    p1, p2 : numpy.ndarray
        Parents, shape (n_pairs, D).
    beta : numpy.ndarray
        SBX spread factors in the rotated coordinates, shape (n_pairs, D).
    basis : numpy.ndarray
        Orthonormal basis B, shape (D, D).
    centre : numpy.ndarray
        Centring point m, shape (D,) (no effect on the result, kept for fidelity).

    Returns
    -------
    (c1, c2) : tuple of numpy.ndarray
        Children in the original coordinates; no bounds applied.

    Notes
    -----
    y = (x − m) B; SBX on (y₁, y₂); x = y Bᵀ + m. Equivalently
    x = (p₁+p₂)/2 ± [β∘((p₁−p₂)B)] Bᵀ/2, so m cancels and B = I gives plain SBX.

    References
    ----------
    Pan L., Xu W., Li L., He C., Cheng R. (2021), Swarm Evol. Comput. 60, 100759; PlatEMO ``ARSBX.m``.
    """
    basis = np.asarray(basis, dtype=float)
    centre = np.asarray(centre, dtype=float)
    y1 = (np.asarray(p1, dtype=float) - centre) @ basis
    y2 = (np.asarray(p2, dtype=float) - centre) @ basis
    c1, c2 = sbx_children(y1, y2, beta)
    return c1 @ basis.T + centre, c2 @ basis.T + centre
