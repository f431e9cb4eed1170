"""Driving the dynamic coal-flow model with a logged shearer path (docs/calibration.md).

A logged shearer path is piecewise linear between samples: it may stop and reverse. It is
cut into pieces of constant shearer velocity and chain speed (full web, ω = 1): a drive log is the
pieces of the logged path (:class:`~scraperflow.coalflow.path.Piece`), run on the reference load
provider (:class:`~scraperflow.coalflow.dynamic.FiniteVolumes`, the one the cut cycles use) with the
scenario's transport model (constant ratio or flight spill), the load at the end of one piece being
the initial load of the next. The load integrals the resistance needs, and the delivered flow at the head, are kept
at every step end and interpolated to the log times.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from scraperflow.coalflow.dynamic import FiniteVolumes
from scraperflow.coalflow.grid import Grid
from scraperflow.coalflow.path import PathPiece, Piece
from scraperflow.coalflow.transport import FlightSpill
from scraperflow.errors import UnsupportedSettingError
from scraperflow.mechanics import resistance as rz
from scraperflow.mechanics.tension import LoadIntegrals, lateral_height_m
from scraperflow.params import CutParams, MechParams, TransportModel


@dataclass(frozen=True)
class DrivenLoads:
    """The load integrals and kinematics at the asked times (1-D arrays).

    Attributes
    ----------
    t_s : ndarray
        Times [s].
    shearer_position_m, bend_lo_m, bend_hi_m : ndarray
        x_s and the snake-bend section [m].
    chain_speed_m_per_s : ndarray
        v_j [m/s].
    loads : LoadIntegrals
    delivered_kg_per_s : ndarray
        Q_out = f(M(L)) [kg/s]: ξ v_j M(L) with the constant ratio, the closure's flux
        v_j [M(L) − (1 − β) G(M(L))] with flight spill.
    inflow_kg, delivered_kg : float
        Coal loaded and delivered over the whole path [kg].
    """

    t_s: np.ndarray
    shearer_position_m: np.ndarray
    bend_lo_m: np.ndarray
    bend_hi_m: np.ndarray
    chain_speed_m_per_s: np.ndarray
    loads: LoadIntegrals
    delivered_kg_per_s: np.ndarray
    inflow_kg: float
    delivered_kg: float


def pieces_from_samples(t_s, x_m, chain_speed_m_per_s, *, tolerance_m: float = 0.01,
                        chain_tolerance: float = 0.01, stop_speed_m_per_s: float = 1e-3) -> list[PathPiece]:
    """Cut a sampled shearer path into pieces of constant velocity (greedy, within a tolerance).

    Parameters
    ----------
    t_s, x_m, chain_speed_m_per_s : array_like
        Strictly increasing times [s], shearer positions [m], chain speeds [m/s].
    tolerance_m : float
        Largest distance of a sample from the straight piece through its ends [m].
    chain_tolerance : float
        Largest relative deviation of the chain speed from the piece mean [-].
    stop_speed_m_per_s : float
        Pieces slower than this are taken as stopped [m/s].

    Notes
    -----
    A piece from sample i to j is the straight line through (t_i, x_i) and (t_j, x_j); it is
    extended while every sample in between lies within ``tolerance_m`` of it. Within a piece the
    chain speed is the mean of its samples.
    """
    t = np.asarray(t_s, dtype=float)
    x = np.asarray(x_m, dtype=float)
    vj = np.asarray(chain_speed_m_per_s, dtype=float)
    n = t.size
    ends = [0]
    i = 0
    while i < n - 1:
        j = i + 1
        step = 1
        good = j
        # exponential then binary search for the longest admissible piece starting at i
        while True:
            cand = min(n - 1, i + step)
            if _fits(t, x, vj, i, cand, tolerance_m, chain_tolerance):
                good = cand
                if cand == n - 1:
                    break
                step *= 2
            else:
                lo, hi = good, cand
                while hi - lo > 1:
                    mid = (lo + hi) // 2
                    if _fits(t, x, vj, i, mid, tolerance_m, chain_tolerance):
                        lo = mid
                    else:
                        hi = mid
                good = lo
                break
        ends.append(good)
        i = good
    pieces = []
    sigma = -1
    for a, b in zip(ends[:-1], ends[1:]):
        u = (x[b] - x[a]) / (t[b] - t[a])
        if abs(u) < stop_speed_m_per_s:
            u = 0.0
        else:
            sigma = 1 if u > 0 else -1
        pieces.append(PathPiece(float(t[a]), float(t[b]), float(x[a]), float(u), float(vj[a:b + 1].mean()), sigma))
    # a path that starts stopped takes the direction of its first motion
    first = next((p.direction for p in pieces if p.velocity_m_per_s != 0.0), -1)
    out, seen_motion = [], False
    for p in pieces:
        seen_motion = seen_motion or p.velocity_m_per_s != 0.0
        out.append(p if seen_motion else PathPiece(p.t0_s, p.t1_s, p.x0_m, 0.0, p.chain_speed_m_per_s, first))
    return out


def _fits(t, x, vj, i, j, tol, ctol) -> bool:
    seg_t, seg_x = t[i:j + 1], x[i:j + 1]
    line = x[i] + (x[j] - x[i]) * (seg_t - t[i]) / (t[j] - t[i])
    if np.max(np.abs(seg_x - line)) > tol:
        return False
    v = vj[i:j + 1]
    m = v.mean()
    return bool(np.max(np.abs(v - m)) <= ctol * m)


class _Collector:
    """Observer of the solver: the load integrals at every step end of one piece."""

    def __init__(self, p: MechParams, grid: Grid, piece: PathPiece, length_m: float, snake_m: float,
                 closure: FlightSpill | None = None):
        self.p, self.grid, self.piece, self.L, self.snake = p, grid, piece, length_m, snake_m
        self.closure = closure  # flight spill: the head flux f(M_head) is collected too
        self.rows: list[np.ndarray] = []

    def shearer_x(self, t_local):
        return np.clip(self.piece.x0_m + self.piece.velocity_m_per_s * t_local, 0.0, self.L)

    def __call__(self, t: np.ndarray, states: np.ndarray) -> None:
        dx = self.grid.dx_m
        h = lateral_height_m(self.p, states)
        h2 = h * h
        xs = self.shearer_x(t)
        lo, hi = rz.bend_section_m(xs, direction=self.piece.direction, snake_length_m=self.snake, length_m=self.L)
        below = self.grid.centres_m[None, :] < lo[:, None]
        cols = [t + self.piece.t0_s, xs, lo, hi, states.sum(axis=1) * dx, h2.sum(axis=1) * dx,
                np.where(below, states, 0.0).sum(axis=1) * dx, np.where(below, h2, 0.0).sum(axis=1) * dx,
                states[:, -1], h[:, -1]]
        if self.closure is not None:
            cols.append(self.closure.flux(states[:, -1], self.piece.chain_speed_m_per_s))
        self.rows.append(np.column_stack(cols))


def drive_path(pieces: list[PathPiece], c: CutParams, p: MechParams, at_t_s,
               coal_velocity_ratio: float | None = None, surcharge_speed_ratio: float | None = None) -> DrivenLoads:
    """Run the finite volumes along a piecewise-linear shearer path; load integrals at ``at_t_s``.

    Parameters
    ----------
    pieces : list of PathPiece
        Consecutive pieces (each t0 = previous t1).
    c, p : CutParams, MechParams
        ``c.transport_model`` decides the flux (:func:`scraperflow.coalflow.path.flow_arguments`).
    at_t_s : array_like
        Times within [pieces[0].t0, pieces[-1].t1] at which to return the integrals [s].
    coal_velocity_ratio : float, optional
        ξ [-] of the constant-ratio model; default ``c.coal_velocity_ratio``. Refused with flight spill.
    surcharge_speed_ratio : float, optional
        β [-] of the flight-spill closure (M* and δ kept); default the closure's. Refused with the
        constant ratio.

    Returns
    -------
    DrivenLoads

    Raises
    ------
    UnsupportedSettingError
        The vane pulsation, or a transport parameter the scenario's transport model does not have.

    Notes
    -----
    Drums at x_s ± σ L_sh/2 (front ahead in the direction of travel), loading Q_d = w_d ρ H_w
    B_h c |u| (the cutting rate of §2.1 at the piece's speed, 0 when stopped); M(x, t0) = 0 at the
    start of the path. The coal moves with the scenario's transport model: the constant ratio
    (flux ξ v_j M, §3.1) or flight spill (flux f(M) = v_j [M − (1 − β) G(M)], §3.5); the delivered
    flow is the flux at the head cell, ξ v_j M(L) or f(M(L)) (for flight spill f is taken at
    every step end and interpolated, not f of the interpolated load). The vane pulsation cannot
    be resolved by a logged path and is refused.
    """
    if c.pulsation:
        raise UnsupportedSettingError("shearer.pulsation", "calibration to logs runs without the vane pulsation "
                                      "(a logged path does not resolve it); set shearer.pulsation = false")
    spill = c.transport_model is TransportModel.FLIGHT_SPILL
    if spill and coal_velocity_ratio is not None:
        raise UnsupportedSettingError("coal.coal_velocity_ratio", "ξ is the constant-ratio parameter; with "
                                      "coal.transport_model = \"flight_spill\" the speed ratio is "
                                      "coal.surcharge_speed_ratio (β)")
    if not spill and surcharge_speed_ratio is not None:
        raise UnsupportedSettingError("coal.surcharge_speed_ratio", "β belongs to the flight-spill closure; with "
                                      "coal.transport_model = \"constant_ratio\" the speed ratio is "
                                      "coal.coal_velocity_ratio (ξ)")
    closure = None
    if spill:
        closure = c.flight_spill
        if surcharge_speed_ratio is not None:
            closure = replace(closure, surcharge_speed_ratio=float(surcharge_speed_ratio))
        c = replace(c, flight_spill=closure)
    else:
        xi = c.coal_velocity_ratio if coal_velocity_ratio is None else float(coal_velocity_ratio)
        c = replace(c, coal_velocity_ratio=xi)
    L = c.length_m
    collectors: list[_Collector] = []

    def observer_for(pc):
        collectors.append(_Collector(p, fv.grid, pc, L, p.snake_length_m, closure))
        return collectors[-1]

    # the log is a path: its pieces on the reference provider, the load carried from piece to piece
    fv = FiniteVolumes(c, p, observer_for=observer_for)
    state, inflow, delivered, travel = fv.empty(1), 0.0, 0.0, 0.0
    full_web = ((0.0, 1.0), (L, 1.0))
    for pp in pieces:
        if pp.duration_s <= 0:
            continue
        moving = pp.velocity_m_per_s != 0.0
        piece = Piece.of(pp.direction, pp.x0_m, abs(pp.velocity_m_per_s), pp.chain_speed_m_per_s, pp.duration_s,
                         pp.t0_s, full_web if moving else (), pp.drum_speed_r_per_s)
        out = fv.piece(state, replace(piece, chain_travel_m=np.array([travel])), assemble=False)
        state = out.end_state
        inflow += float(out.cut_kg[0])
        delivered += float(out.delivered_kg[0])
        travel += pp.chain_speed_m_per_s * pp.duration_s
    blocks = []
    for j, col in enumerate(collectors):
        rows = np.concatenate(col.rows)
        vj_col = np.full((rows.shape[0], 1), col.piece.chain_speed_m_per_s)
        blocks.append(np.hstack([rows, vj_col]) if j == 0 else np.hstack([rows, vj_col])[1:])
    data = np.concatenate(blocks)
    t_nodes = data[:, 0]
    at = np.asarray(at_t_s, dtype=float)

    def interp(j):
        return np.interp(at, t_nodes, data[:, j])

    vj = interp(-1)
    loads = LoadIntegrals(*(interp(j) for j in range(4, 10)))
    q_out = interp(10) if spill else xi * vj * loads.head_load_kg_per_m
    return DrivenLoads(t_s=at, shearer_position_m=interp(1), bend_lo_m=interp(2), bend_hi_m=interp(3),
                       chain_speed_m_per_s=vj, loads=loads, delivered_kg_per_s=q_out,
                       inflow_kg=inflow, delivered_kg=delivered)
