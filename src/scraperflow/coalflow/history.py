"""The coal-flow solution as the pass assembly needs it (docs/model.md §3–§4).

A :class:`LoadHistory` is what a coal-flow provider hands to the single pass assembly
(:mod:`scraperflow.passmodel`): the load integrals the resistance needs, the shearer and
snake-bend positions, at the provider's time nodes, with the quadrature weights that integrate
a function of time over the pass. Two providers exist (:class:`~scraperflow.coalflow.path.LoadProvider`):
the finite volumes (:mod:`scraperflow.coalflow.dynamic`, one row) and front tracking
(:mod:`scraperflow.coalflow.front_tracking`, one row per candidate). Rows are candidates, columns
time nodes; every array has shape (n, K).

This module also holds the two definitions both providers share: the steady load behind the
shearer and the end time of a pass (with or without the clearance run-out).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scraperflow.mechanics.tension import LoadIntegrals
from scraperflow.params import CutParams, TransportModel


@dataclass(frozen=True)
class LoadHistory:
    """Load integrals of one travel direction at the provider's time nodes.

    Attributes
    ----------
    direction : int
        σ = +1 (with the chain) or −1 (against it).
    t_s : ndarray, shape (n, K)
        Time nodes [s], non-decreasing along each row.
    weights_s : ndarray, shape (n, K)
        Quadrature weights: ∫ y dt ≈ Σ_k w_k y(t_k) [s]. Exact for the functions the
        provider resolves (piecewise linear between events, or the trapezoid rule on step ends).
    shearer_position_m, bend_lo_m, bend_hi_m : ndarray, shape (n, K)
        Shearer position x_s and the snake-bend section [x_b0, x_b1] [m].
    loads : LoadIntegrals
        ∫M dx, ∫h² dx, their partial sums up to x_b0, and the head load, shape (n, K) each.
    end_time_s : ndarray, shape (n,)
        End of the integration window: T_pass, or T_pass plus the clearance run-out [s].
    """

    direction: int
    t_s: np.ndarray
    weights_s: np.ndarray
    shearer_position_m: np.ndarray
    bend_lo_m: np.ndarray
    bend_hi_m: np.ndarray
    loads: LoadIntegrals
    end_time_s: np.ndarray


def trapezoid_weights_s(t_s: np.ndarray) -> np.ndarray:
    """Weights of the trapezoid rule on the nodes of each row [s].

    Notes
    -----
    w_0 = Δ_0/2, w_k = (Δ_{k−1} + Δ_k)/2, w_{K−1} = Δ_{K−2}/2 with Δ_k = t_{k+1} − t_k.
    """
    t = np.atleast_2d(np.asarray(t_s, dtype=float))
    d = np.diff(t, axis=-1)
    w = np.zeros_like(t)
    w[..., :-1] += 0.5 * d
    w[..., 1:] += 0.5 * d
    return w


def simpson_nodes_and_weights(t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nodes with the midpoint of every interval inserted, and composite Simpson weights [s].

    Notes
    -----
    On [t_k, t_{k+1}] with midpoint m: ∫ y dt ≈ Δ/6 (y_k + 4 y_m + y_{k+1}); exact for cubics,
    so exact for piecewise-linear integrands too.
    """
    t = np.atleast_2d(np.asarray(t_s, dtype=float))
    mid = 0.5 * (t[:, 1:] + t[:, :-1])
    n, k = t.shape
    nodes = np.empty((n, 2 * k - 1))
    nodes[:, 0::2] = t
    nodes[:, 1::2] = mid
    d = np.diff(t, axis=-1)
    w = np.zeros_like(nodes)
    w[:, 0:-1:2] += d / 6.0
    w[:, 2::2] += d / 6.0
    w[:, 1::2] = 4.0 * d / 6.0
    return nodes, w


def steady_load_kg_per_m(mean_rate_kg_per_s, coal_speed_m_per_s, haulage_speed_m_per_s, direction: int):
    """Steady load behind the shearer q_σ = Q̄/(v_c − σ v_q) [kg/m] (docs/model.md §3.3c).

    Parameters
    ----------
    mean_rate_kg_per_s : array_like
        Q̄ [kg/s].
    coal_speed_m_per_s : array_like
        v_c = ξ v_j [m/s].
    haulage_speed_m_per_s : array_like
        v_q [m/s].
    direction : int
        σ.

    Returns
    -------
    ndarray
        q_σ [kg/m]; ``inf`` where σ = +1 and v_c ≤ v_q (the load grows without bound).

    Notes
    -----
    With loss (k_d > 0) the load decays downstream of the drums, so q_σ, the load right behind
    them, is its maximum; it is the value the capacity check uses (§6.4).
    """
    rel = np.asarray(coal_speed_m_per_s, dtype=float) - direction * np.asarray(haulage_speed_m_per_s, dtype=float)
    with np.errstate(divide="ignore"):
        return np.where(rel > 0, np.asarray(mean_rate_kg_per_s, dtype=float) / np.where(rel > 0, rel, 1.0), np.inf)


def steady_load_behind_shearer_kg_per_m(cut: CutParams, mean_rate_kg_per_s, chain_speed_m_per_s,
                                       haulage_speed_m_per_s, direction: int):
    """Steady load behind the shearer of either transport model [kg/m] (§3.3c, §3.5).

    Parameters
    ----------
    cut : CutParams
        Its transport model and closure select the formula.
    mean_rate_kg_per_s, chain_speed_m_per_s, haulage_speed_m_per_s : array_like
        Q̄ [kg/s], v_j [m/s], v_q [m/s].
    direction : int
        σ.

    Returns
    -------
    ndarray
        q [kg/m]; ``inf`` where the load behind the shearer grows without bound.

    Notes
    -----
    Constant ratio, or a linear closure: q_σ = Q̄/(v_c − σ v_q) with v_c = ξ v_j (resp. β v_j), by
    :func:`steady_load_kg_per_m`. Flight spill: the root of f(q) − σ v_q q = Q̄
    (:meth:`~scraperflow.coalflow.transport.FlightSpill.steady_load`). The one definition used by
    the capacity check g_cap and the infeasibility check of cutting with the chain.
    """
    v_j = np.asarray(chain_speed_m_per_s, dtype=float)
    if cut.transport_model is TransportModel.FLIGHT_SPILL and not cut.flight_spill.is_linear:
        return cut.flight_spill.steady_load(mean_rate_kg_per_s, v_j, haulage_speed_m_per_s, direction)
    return steady_load_kg_per_m(mean_rate_kg_per_s, slowest_coal_speed_m_per_s(cut, v_j), haulage_speed_m_per_s,
                                direction)


def slowest_coal_speed_m_per_s(cut: CutParams, chain_speed_m_per_s):
    """The slowest speed coal can move at [m/s]: ξ v_j (constant ratio), β v_j (flight spill).

    Notes
    -----
    With flight spill the coal speed f(M)/M and every characteristic speed f′(M) lie in
    [β v_j, v_j] (§3.5), so coal anywhere on the face has left within L/(β v_j).
    """
    ratio = (cut.flight_spill.surcharge_speed_ratio if cut.transport_model is TransportModel.FLIGHT_SPILL
             else cut.coal_velocity_ratio)
    return ratio * np.asarray(chain_speed_m_per_s, dtype=float)


def pass_end_time_s(length_m: float, haulage_speed_m_per_s, coal_speed_m_per_s, dx_m: float, clearance: bool):
    """End of the integration window of a pass [s].

    Notes
    -----
    T_pass = L/v_q (§4.9). With clearance the conveyor runs on with q_s = 0 until the last coal,
    laid at most L from the head, has left: T_pass + (L + 2Δx)/v_c (two cells of margin for the
    loading-zone kernel of the finite volumes; the conveyor is empty over the margin, which adds
    only no-load energy, the same in both providers). With flight spill pass the slowest coal
    speed β v_j (:func:`slowest_coal_speed_m_per_s`), so the run-out empties the face.
    """
    t_pass = length_m / np.asarray(haulage_speed_m_per_s, dtype=float)
    if not clearance:
        return t_pass
    return t_pass + (length_m + 2.0 * dx_m) / np.asarray(coal_speed_m_per_s, dtype=float)
