"""Flight spill in the fast cut-cycle evaluator: the dynamic solver on a coarse grid, many candidates at once (§3.5).

The closed-form pieces of :mod:`scraperflow.coalflow.events_cycle` follow a constant coal speed;
the flight-spill flux f(M) = v_j [M − (1 − β) G(M)] is nonlinear and concave, and MODEL §3.5
("Fast evaluator") names the fallback used here: the finite volumes of
:func:`scraperflow.coalflow.solver.simulate_flow` on a coarse uniform grid, Δx_c =
:data:`GRID_DX_M`, at C = 1, for n candidates in lock-step (rows = candidates).

* State: :class:`GridLoad`, the load M on the coarse cells, shape (n, N), with the interface the
  cycle code needs from :class:`~scraperflow.coalflow.events_cycle.Bands` (``empty(n)``,
  ``mass_kg()``).
* Stepping (:func:`grid_piece`): one C = 1 step is one cell of chain travel, Δt_i = Δx_c/v_j,i per
  candidate. A piece is cut, per candidate, at the times the shearer passes a web knot (as
  :func:`scraperflow.cycle.dynamic.cycle_pieces` cuts the dynamic cycle); each sub-piece whose
  duration is not a whole number of steps ends with one shortened step (Courant C < 1, plain
  upwind), and a candidate that has finished its steps takes steps of zero length (C = 0: its load
  is left as it is). The update is the flux form of the upwind (Godunov) scheme,
  M_i ← M_i − C (φ_i − φ_{i−1}), φ = M − (1 − β) G(M), ghost φ_{−1} = 0, which at C = 1 is
  M_i^{n+1} = M_{i−1}^n + (Δt/Δx)[g(M_i^n) − g(M_{i−1}^n)], g = v_j (1 − β) G (§3.5), and delivers
  C Δx φ_{N−1} at the head. G is that of :class:`~scraperflow.coalflow.transport.FlightSpill`
  (the solver's branch-free form, :class:`scraperflow.coalflow.solver._Spill`, vectorised here
  over the rows).
* Sources: each drum's mass per step is the exact integral of its rate w_d (Q̄/v_q) v_q ω(x_s)
  (ω linear within a sub-piece), laid on the cells with the exact-mass deposit weights of the
  solver (:func:`scraperflow.coalflow.deposit.deposit_weights`, batched over the candidates and a
  block of steps): the characteristic pre-image at v_j for full steps (u = v_j − u_d), the cell
  average for the shortened step (u = −u_d); drum positions clipped at the face ends, where the
  drums park (u_d = 0) and keep loading. Coal laid beyond the head within a step is delivered.
* Outputs: :class:`~scraperflow.coalflow.events_cycle.PieceResult`, its history at every step end
  (the initial state included): ∫M dx, ∫h² dx, their sums over the cells whose centre lies below
  the snake-bend start x_b0, the head cell's load and height, the trapezoid rule on the step ends
  (as the dynamic provider, :class:`scraperflow.coalflow.dynamic._StreamingAssembly`).

The grid is the fallback's own (Δx_c, C = 1): ``numerics.grid_dx_m`` and ``numerics.cfl_number``,
settings of the dynamic model, are not read here (as the closed form does not read them); at the
scenario's Δx (``dx_m``) the provider takes the dynamic cycle's own steps and reproduces it.

Accuracy against the dynamic cycle at Δx = 0.25 m (tests/coalflow/test_grid_cycle.py; 2 closures ×
bidirectional/unidirectional × constant/per-stage/load-following, periodic start): cycle energy and
kWh/t −3e-5 … −6e-5, production ≤ 3e-13, peak load ≤ 5e-4, peak power ≤ 1.3e-3, maximum tension
≤ 2e-5. The mass balance (cut = delivered + change of the stored load) holds to round-off (≤ 3e-14).
Cost: a bidirectional cycle ≈ 0.5 s CPU for one candidate, ≈ 19 s for 100 in lock-step (the batch
takes as many steps as its slowest candidate).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scraperflow.coalflow.deposit import deposit_weights
from scraperflow.coalflow.events_cycle import PieceResult
from scraperflow.coalflow.grid import Grid
from scraperflow.coalflow.history import LoadHistory, trapezoid_weights_s
from scraperflow.coalflow.solver import _Spill
from scraperflow.mechanics import resistance as rz
from scraperflow.mechanics.tension import LoadIntegrals, lateral_height_m
from scraperflow.params import CutParams, MechParams, TransportModel

#: Cell width of the coarse grid of the flight-spill fallback [m] (MODEL §3.5 "Fast evaluator":
#: the dynamic solver on a coarse grid, Δx = 1 m, C = 1; the grid has N = round(L/Δx) cells, Δx
#: adjusted so that N Δx = L: 340 cells on the 340 m case-study face).
GRID_DX_M = 1.0

#: Steps per block whose deposit weights are computed at once (memory ≈ 2 n × block × K floats).
_DEPOSIT_BLOCK_STEPS = 256


@dataclass(frozen=True)
class GridLoad:
    """Load on the coarse grid, one row per candidate.

    Attributes
    ----------
    load_kg_per_m : ndarray, shape (n, N), or None
        M on the cells [kg/m]; None: empty (the grid is sized by the first piece).
    dx_m : float
        Cell width [m].
    rows : int
        n.
    """

    load_kg_per_m: np.ndarray | None
    dx_m: float
    rows: int

    @classmethod
    def empty(cls, n: int) -> GridLoad:
        """An empty conveyor for n candidates."""
        return cls(None, GRID_DX_M, int(n))

    def mass_kg(self) -> np.ndarray:
        """∫M dx of each row [kg]."""
        if self.load_kg_per_m is None:
            return np.zeros(self.rows)
        return self.load_kg_per_m.sum(axis=1) * self.dx_m

    def on(self, grid: Grid) -> np.ndarray:
        """The load as an (n, N) array on ``grid`` (zeros when empty) [kg/m]."""
        if self.load_kg_per_m is None:
            return np.zeros((self.rows, grid.n_cells))
        if self.load_kg_per_m.shape != (self.rows, grid.n_cells):
            raise ValueError(f"the carried load has shape {self.load_kg_per_m.shape}, the grid "
                             f"{(self.rows, grid.n_cells)}")
        return self.load_kg_per_m


def coarse_grid(cut: CutParams, dx_m: float = GRID_DX_M) -> Grid:
    """The coarse grid of the face: N = round(L/Δx_c) cells."""
    return Grid.uniform(cut.length_m, dx_m)


def _step_plan(T, v_j, v_q, x_start, direction: int, web_knots, dx: float):
    """The steps of every row: start time τ0 [s], length [s], Courant number C [-] and the full-step flag,
    arrays (S, n) (rows padded with zero-length steps at τ = T, C = 0).

    Notes
    -----
    The piece is cut at the knot times τ_k = σ (x_k − x_start)/v_q inside (0, T); sub-piece j of
    duration D_j takes n_j = ⌊D_j/Δt (1 + 10⁻¹²)⌋ full steps Δt = Δx/v_j and, when the remainder
    D_j − n_j Δt exceeds 10⁻⁹ Δt, one shortened step with C = v_j rem/Δx (as ``simulate_flow``).
    """
    n = T.size
    cols = [np.zeros(n), T]
    if web_knots and np.all(v_q > 0):
        for xk, _ in web_knots:
            cols.append(np.minimum(np.maximum(direction * (xk - x_start) / v_q, 0.0), T))
    bounds = np.sort(np.column_stack(cols), axis=1)
    dur = np.diff(bounds, axis=1)  # (n, J)
    dt = dx / v_j
    nf = np.floor(dur / dt[:, None] * (1.0 + 1e-12))
    rem = dur - nf * dt[:, None]
    tail = rem > 1e-9 * dt[:, None]
    cnt = (nf + tail).astype(np.int64)
    off = np.cumsum(cnt, axis=1)
    S = int(off[:, -1].max()) if n else 0
    J = dur.shape[1]
    s = np.arange(S)[:, None]  # (S, 1)
    j = np.zeros((S, n), dtype=np.int64)
    for jj in range(J):
        j += s >= off[:, jj][None, :]
    pad = j >= J
    jc = np.minimum(j, J - 1)
    rows = np.arange(n)[None, :]
    start_off = (off - cnt)[rows, jc]
    k = s - start_off
    is_tail = ~pad & tail[rows, jc] & (k == nf[rows, jc])
    tau0 = np.where(pad, T[None, :], bounds[rows, jc] + k * dt[None, :])
    length = np.where(pad, 0.0, np.where(is_tail, rem[rows, jc], dt[None, :]))
    courant = np.where(pad, 0.0, np.where(is_tail, v_j[None, :] * rem[rows, jc] / dx, 1.0))
    full = ~pad & ~is_tail
    return tau0, length, courant, full


def _omega(web_knots, x):
    """ω(x_s) [-], linear between the knots."""
    k = sorted(web_knots)
    return np.interp(x, [a for a, _ in k], [b for _, b in k])


def grid_piece(cut: CutParams, p: MechParams, state: GridLoad, *, direction: int, x_start_m, haulage_speed_m_per_s,
               chain_speed_m_per_s, duration_s, rate_per_speed_kg_per_m, web_knots=(), t0_s=0.0,
               with_history: bool = True, dx_m: float = GRID_DX_M) -> PieceResult:
    """Flight-spill load of one piece with constant speeds on the coarse grid, starting from ``state``.

    Parameters
    ----------
    cut, p : CutParams, MechParams
        ``cut.flight_spill`` is the closure (β, M*, δ).
    state : GridLoad
        Load at the start of the piece, rows = candidates [kg/m].
    direction : int
        σ = ±1: drum order and snake bend (the last direction of travel when idle).
    x_start_m, haulage_speed_m_per_s, chain_speed_m_per_s, duration_s : ndarray, shape (n,)
        Shearer position at the start [m], v_q ≥ 0 (0 for all rows: idle) [m/s], v_j > 0 [m/s],
        duration [s].
    rate_per_speed_kg_per_m : float
        Q̄/v_q = H_w B_h ρ c [kg/m].
    web_knots : tuple of (x [m], ω [-])
        ω(x_s) (empty: no new coal).
    t0_s : ndarray or float
        Start time of the piece in the cycle [s].
    with_history : bool
        False: only the end state and the masses.
    dx_m : float
        Coarse cell width [m] (default :data:`GRID_DX_M`; the scenario's Δx reproduces the dynamic cycle).

    Returns
    -------
    PieceResult
        ``end_state`` a :class:`GridLoad`; ``peak_load_kg_per_m`` the largest cell load over the
        piece's step ends (the initial state included).

    Notes
    -----
    Per step, with C = 1 (full step), C = v_j rem/Δx (shortened) or 0 (finished):
    φ = M − (1 − β) G(M);  M_i ← M_i − C (φ_i − φ_{i−1}) + Σ_d m_d ω_{d,i}/Δx;  delivered C Δx φ_{N−1}
    plus the deposits beyond the head. m_d = w_d (Q̄/v_q) v_q Δt ω̄ (ω̄ the mean of ω over the step,
    exact for ω linear in time).
    """
    if cut.transport_model is not TransportModel.FLIGHT_SPILL:
        raise ValueError("grid_piece solves the flight-spill closure (coal.transport_model = \"flight_spill\")")
    clo = cut.flight_spill
    L = cut.length_m
    grid = coarse_grid(cut, dx_m)
    N, dx = grid.n_cells, grid.dx_m
    m = np.array(state.on(grid), dtype=float)  # working copy, (n, N)
    n = m.shape[0]
    x_start = np.broadcast_to(np.asarray(x_start_m, dtype=float), (n,)).astype(float)
    v_q = np.broadcast_to(np.asarray(haulage_speed_m_per_s, dtype=float), (n,)).astype(float)
    v_j = np.broadcast_to(np.asarray(chain_speed_m_per_s, dtype=float), (n,)).astype(float)
    T = np.broadcast_to(np.asarray(duration_s, dtype=float), (n,)).astype(float)
    idle = not bool(np.all(v_q > 0))
    if idle and np.any(v_q > 0):
        raise ValueError("a piece is idle (v_q = 0) for all candidates or for none")
    moving = not idle and bool(web_knots) and any(w > 0 for _, w in web_knots)

    tau0, length, courant, full = _step_plan(T, v_j, v_q, x_start, direction, web_knots if moving else (), dx)
    S = tau0.shape[0]
    sig_vq = direction * v_q
    half = 0.5 * cut.drum_spacing_m
    drums = ((+1, cut.front_share), (-1, 1.0 - cut.front_share)) if moving else ()

    area, cap = p.bulk_density_kg_per_m3 * p.pan_inner_width_m, p.pan_height_m
    m_cap = area * cap  # the load at which the bed reaches the wall height [kg/m]
    h2_scale = 1.0 / (area * area)

    # the stepping runs on the transposed load, cells × candidates, so that the shift, the cumulative sums and
    # the reductions along the cells run over contiguous rows of candidates
    # history: nodes at τ = 0 and every step end; bend index per node (cells whose centre lies below x_b0)
    tau_end = np.vstack([np.zeros((1, n)), tau0 + length])  # (S+1, n)
    if with_history:
        x_nodes = np.clip(x_start[None, :] + sig_vq[None, :] * tau_end, 0.0, L)
        b_lo, b_hi = rz.bend_section_m(x_nodes, direction=direction, snake_length_m=p.snake_length_m, length_m=L)
        below = np.searchsorted(grid.centres_m, b_lo.ravel(), side="left").reshape(b_lo.shape)
        m_all, h_all, m_bel, h_bel, head = (np.empty((S + 1, n)) for _ in range(5))
        h = np.empty((N, n))
        cell_no = np.arange(N)[:, None]
        mask = np.less(cell_no, below[0][None, :])  # cells below x_b0, kept up to date as the bend moves
        cur = below[0].copy()

        def record(k, mm):
            bk = below[k]
            d = bk - cur
            if np.any(d):
                if np.all(np.abs(d) <= 1):  # the bend moves by at most one cell per step: flip those cells
                    up, dn = np.nonzero(d > 0)[0], np.nonzero(d < 0)[0]
                    mask[cur[up], up] = True
                    mask[bk[dn], dn] = False
                else:
                    np.less(cell_no, bk[None, :], out=mask)
                cur[:] = bk
            np.minimum(mm, m_cap, out=h)  # h = min(M, ρ_b b_p h_cap)/(ρ_b b_p); the 1/(ρ_b b_p)² at the end
            np.multiply(h, h, out=h)
            np.sum(mm, axis=0, out=m_all[k])
            np.sum(h, axis=0, out=h_all[k])
            m_bel[k] = np.einsum("ij,ij->j", mm, mask)
            h_bel[k] = np.einsum("ij,ij->j", h, mask)
            head[k] = mm[N - 1]
    else:
        def record(k, mm):
            pass

    cut_kg = np.zeros(n)
    delivered = np.zeros(n)
    # the state lives in rows lp … lp+N−1 of a padded buffer; deposits beyond the head land in the pad below
    pad = int(np.ceil((cut.zone_width_m + 2.0 * dx + float(np.max(v_q * np.max(length, axis=0, initial=0.0)))
                       ) / dx)) + 8 if moving else 0
    lp = pad  # pad above the tail: the deposit cells before the tail (zero weight) stay distinct
    buf = np.zeros((lp + N + pad, n))
    buf[lp:lp + N] = m.T
    new = np.zeros_like(buf)
    cells = slice(lp, lp + N)
    M = buf[cells]
    record(0, M)
    peak_cells = M.copy()  # the running maximum of every cell; its maximum over the cells at the end
    spill = _Spill(clo, (N, n))  # the solver's G(M), with its work arrays (cells × candidates)
    phi = np.empty((N, n))
    col_idx = np.arange(n)[:, None]
    all_full = np.all(courant == 1.0, axis=1)
    dep = None
    for s0 in range(0, S, _DEPOSIT_BLOCK_STEPS):
        s1 = min(S, s0 + _DEPOSIT_BLOCK_STEPS)
        if moving:
            dep = _block_deposits(cut, direction, x_start, sig_vq, v_j, half, drums, web_knots, rate_per_speed_kg_per_m,
                                  tau0[s0:s1], length[s0:s1], full[s0:s1], dx, L, lp, lp + N + pad)
            for _, _, mass in dep:
                cut_kg += mass.sum(axis=0)
        for s in range(s0, s1):
            # G(M) and φ = M − (1 − β) G
            spill(M, phi)
            phi *= -spill.c1
            phi += M
            # flux C φ through the right edge of each cell; new = M − F_i + F_{i−1}
            if not all_full[s]:
                phi *= courant[s][None, :]
            out_new = new[cells]
            np.subtract(M, phi, out=out_new)
            out_new[1:] += phi[:-1]
            delivered += phi[N - 1] * dx
            if dep is not None:
                b = s - s0
                for idx, w, mass in dep:
                    new[idx[b], col_idx] += w[b]
                beyond = new[lp + N:]
                delivered += beyond.sum(axis=0) * dx
                beyond[:] = 0.0
            buf, new = new, buf
            M = buf[cells]
            np.maximum(peak_cells, M, out=peak_cells)
            record(s + 1, M)
    peak = peak_cells.max(axis=0)
    end = np.maximum(M.T, 0.0)  # round-off of the deposits can leave −1e-17 (as the dynamic cycle)
    end_state = GridLoad(end, dx, n)
    if not with_history:
        return PieceResult(None, end_state, cut_kg, delivered, peak)
    t0 = np.broadcast_to(np.asarray(t0_s, dtype=float), (n,))
    tt = np.ascontiguousarray((tau_end + t0[None, :]).T)

    def col(a, scale=1.0):
        return np.ascontiguousarray(a.T) * scale

    hd = col(head)
    loads = LoadIntegrals(col(m_all, dx), col(h_all, dx * h2_scale), col(m_bel, dx), col(h_bel, dx * h2_scale), hd,
                          lateral_height_m(p, hd))
    hist = LoadHistory(direction=direction, t_s=tt, weights_s=trapezoid_weights_s(tt), shearer_position_m=col(x_nodes),
                       bend_lo_m=col(b_lo), bend_hi_m=col(b_hi), loads=loads, end_time_s=t0 + T)
    return PieceResult(hist, end_state, cut_kg, delivered, peak)


def _block_deposits(cut: CutParams, direction: int, x_start, sig_vq, v_j, half: float, drums, web_knots, per_m: float,
                    tau0, length, full, dx: float, L: float, left: int, width: int):
    """Deposit cells, weighted masses and masses of a block of B steps for each drum.

    Returns a list over drums of (column in the padded buffer (B, n, K), mass per cell [kg/m] (B, n, K),
    step mass [kg] (B, n)); cell i is column ``left + i`` of a buffer ``width`` columns wide.

    Notes
    -----
    As ``solver._deposits``: the zone [x_d − w/2, x_d + w/2] ∩ [0, L] at the step start; full steps
    the characteristic pre-image at v_j (shift v_j Δt, u = v_j − u_d), the shortened step the cell
    average (shift 0, u = −u_d); u_d = σ v_q while the unclipped drum lies inside (0, L), else 0.
    """
    B, n = tau0.shape
    xs0 = x_start[None, :] + sig_vq[None, :] * tau0
    xs1 = xs0 + sig_vq[None, :] * length
    omega = 0.5 * (_omega(web_knots, np.clip(xs0, 0.0, L)) + _omega(web_knots, np.clip(xs1, 0.0, L)))
    vq = np.abs(sig_vq)[None, :]
    out = []
    for s_d, share in drums:
        mass = share * per_m * vq * length * omega  # (B, n)
        xd = xs0 + direction * s_d * half
        x = np.clip(xd, 0.0, L)
        lo = np.maximum(x - 0.5 * cut.zone_width_m, 0.0)
        hi = np.minimum(x + 0.5 * cut.zone_width_m, L)
        u_d = np.where((xd > 0.0) & (xd < L), sig_vq[None, :], 0.0)
        vjb = np.broadcast_to(v_j[None, :], (B, n))
        shift = np.where(full, vjb * length, 0.0)
        rel = np.where(full, vjb - u_d, -u_d)
        idx, w = deposit_weights(dx_m=dx, zone_lo_m=lo.ravel(), zone_hi_m=hi.ravel(), shift_m=shift.ravel(),
                                 rel_speed_m_per_s=rel.ravel(), dt_s=length.ravel())
        if np.any(w < 0):  # round-off of the overlap differences (~1e-17): keep M ≥ 0 exactly, mass exact
            w = np.maximum(w, 0.0)
            w /= w.sum(axis=1, keepdims=True)
        K = idx.shape[1]
        # deposit_weights clips the cells before the tail (weight 0) to 0; restore them, so a row's cells are
        # distinct (a fancy-index += with repeated indices would drop all but one)
        idx = idx[:, -1:] - (K - 1) + np.arange(K)[None, :] + left
        if idx.min(initial=0) < 0 or idx.max(initial=0) >= width:
            raise RuntimeError("a deposit lands beyond the padded grid (internal sizing error)")
        out.append((idx.reshape(B, n, K), (w * (mass.ravel() / dx)[:, None]).reshape(B, n, K), mass))
    return out
