"""Mating and environmental selection of NSGA-II as in PlatEMO (docs/model.md §7.1, §7.7).

Pure functions of objective and constraint arrays; rows are solutions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting


def constraint_violation(g: np.ndarray) -> np.ndarray:
    """Total constraint violation CV = Σ_i max(0, g_i) per row [-]; g ≤ 0 is feasible."""
    g = np.asarray(g, dtype=float)
    if g.ndim != 2:
        raise ValueError(f"g must have shape (n, n_constr), got {g.shape}")
    if g.shape[1] == 0:
        return np.zeros(g.shape[0])
    return np.maximum(g, 0.0).sum(axis=1)


def constrained_objectives(f: np.ndarray, cv: np.ndarray) -> np.ndarray:
    """Objectives used for sorting: infeasible rows get max_P f_m + CV in every objective.

    Notes
    -----
    PlatEMO ``NDSort``: ``PopObj(Infeasible,:) = max(PopObj,[],1) + sum(max(0,PopCon),2)``;
    the maximum is taken over the whole set, feasible and infeasible.
    """
    f = np.asarray(f, dtype=float)
    cv = np.asarray(cv, dtype=float)
    infeasible = cv > 0
    if not infeasible.any():
        return f
    out = f.copy()
    out[infeasible] = f.max(axis=0)[None, :] + cv[infeasible, None]
    return out


def nondominated_sort(f: np.ndarray, n_sort: int | None = None) -> np.ndarray:
    """Pareto front numbers (1 = non-dominated), sorting until ``n_sort`` rows are ranked.

    Parameters
    ----------
    f : numpy.ndarray
        Objectives to minimise, shape (n, M).
    n_sort : int, optional
        Stop once at least this many rows have a front number (default: all).

    Returns
    -------
    numpy.ndarray
        Front numbers (float); rows left unsorted get ``inf`` (as PlatEMO).

    Notes
    -----
    a dominates b ⇔ a ≤ b in every objective and a < b in at least one. Equal vectors do not
    dominate each other and share a front. The sorting is pymoo's ``NonDominatedSorting``
    (stopping once ``n_sort`` rows are ranked, as PlatEMO's ``NDSort``).
    """
    f = np.asarray(f, dtype=float)
    n = f.shape[0]
    n_sort = n if n_sort is None else min(int(n_sort), n)
    front_no = np.full(n, np.inf)
    if n == 0:
        return front_no
    fronts = NonDominatedSorting().do(f, n_stop_if_ranked=n_sort)
    for k, members in enumerate(fronts, start=1):
        front_no[members] = k
    return front_no


def crowding_distance(f: np.ndarray, front_no: np.ndarray) -> np.ndarray:
    """Crowding distance per front on the given (raw) objectives.

    Notes
    -----
    Per finite front: boundary points (first and last after a stable sort) get ∞; interior
    points Σ_m (f_m,next − f_m,prev)/(f_m,max − f_m,min), objectives with zero range
    skipped. Rows outside any finite front get 0.
    """
    f = np.asarray(f, dtype=float)
    n, m = f.shape
    cd = np.zeros(n)
    for k in np.unique(front_no[np.isfinite(front_no)]):
        idx = np.flatnonzero(front_no == k)
        fk = f[idx]
        span = fk.max(axis=0) - fk.min(axis=0)
        dist = np.zeros(idx.size)
        for j in range(m):
            order = np.argsort(fk[:, j], kind="stable")
            dist[order[0]] = np.inf
            dist[order[-1]] = np.inf
            if span[j] > 0 and idx.size > 2:
                inner = order[1:-1]
                dist[inner] += (fk[order[2:], j] - fk[order[:-2], j]) / span[j]
        cd[idx] = dist
    return cd


@dataclass(frozen=True)
class Selection:
    """Result of environmental selection.

    Attributes
    ----------
    index : numpy.ndarray
        Rows of the merged set that survive, in ascending order (length N).
    front_no : numpy.ndarray
        Front numbers of the survivors.
    crowding : numpy.ndarray
        Crowding distances of the survivors (computed on the merged fronts).
    """

    index: np.ndarray
    front_no: np.ndarray
    crowding: np.ndarray


def environmental_selection(f: np.ndarray, cv: np.ndarray, n: int) -> Selection:
    """NSGA-II environmental selection with PlatEMO's constraint handling.

    Parameters
    ----------
    f : numpy.ndarray
        Raw objectives of the merged set, shape (n_all, M).
    cv : numpy.ndarray
        Constraint violations, shape (n_all,).
    n : int
        Number of survivors N.

    Notes
    -----
    Sort ``constrained_objectives(f, cv)`` until ≥ N rows are ranked; keep every front below
    the last one; fill from the last front by descending crowding distance (raw objectives,
    stable order). No duplicate elimination (PlatEMO ``EnvironmentalSelection.m``).
    """
    f = np.asarray(f, dtype=float)
    if not 1 <= n <= f.shape[0]:
        raise ValueError(f"n must lie in [1, {f.shape[0]}], got {n}")
    front_no = nondominated_sort(constrained_objectives(f, cv), n)
    max_front = front_no[np.isfinite(front_no)].max()
    crowd = crowding_distance(f, front_no)
    keep = front_no < max_front
    last = np.flatnonzero(front_no == max_front)
    rank = np.argsort(-crowd[last], kind="stable")
    keep[last[rank[: n - int(keep.sum())]]] = True
    index = np.flatnonzero(keep)
    return Selection(index=index, front_no=front_no[index], crowding=crowd[index])


def tournament(rng: np.random.Generator, front_no: np.ndarray, crowding: np.ndarray, n: int) -> np.ndarray:
    """Binary tournaments with replacement on (front ascending, crowding descending).

    Returns
    -------
    numpy.ndarray
        ``n`` indices into the population (the mating pool).

    Notes
    -----
    Ties go to the lower index (PlatEMO ``TournamentSelection(2, N, FrontNo, -CrowdDis)``,
    which ranks by a stable ``sortrows``). Draw: one (2, n) integer array.
    """
    size = len(front_no)
    order = np.lexsort((-np.asarray(crowding, dtype=float), np.asarray(front_no, dtype=float)))
    rank = np.empty(size, dtype=np.int64)
    rank[order] = np.arange(size)
    cand = rng.integers(0, size, size=(2, n))
    return np.where(rank[cand[0]] <= rank[cand[1]], cand[0], cand[1])
