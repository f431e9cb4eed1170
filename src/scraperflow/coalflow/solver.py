"""Finite-volume solver of the dynamic coal-flow equation (docs/model.md §3.2, §3.5).

    ∂M/∂t + ∂(v_c M)/∂x = q_s(x, t) − k_d |v_c| M,      0 < x < L,  v_c > 0     (constant ratio)
    ∂M/∂t + ∂f(M)/∂x   = q_s(x, t) − k_d |f(M)|,                                 (flight spill)
    f(M) = v_j [M − (1 − β) G(M)]

First-order upwind fluxes, the loss term by its exact decay factor, sources by operator
splitting with exact-mass deposit weights. M = 0 at the tail (inflow end); nothing is imposed
at the head, where the delivered flow Q_out = v_c M(L, t) is an output. At CFL = 1 the upwind
step is an exact shift, performed blockwise in a Lagrangian frame (cumulative sums along
characteristics) instead of a Python loop over steps; other CFL numbers and the paper's
forward-time forward-space scheme (``scheme="paper_ftfs"``, unstable, for demonstration only)
run step by step.

The flight-spill flux (``closure=FlightSpill(...)``, the speed argument then being the chain
speed v_j) is concave and increasing, so Godunov's flux is plain upwind, F_{i+1/2} = f(M_i); the
time step comes from the fastest characteristic, Δt = C Δx/v_j. At C = 1 a step is the exact
one-cell shift plus the explicit spill correction (1 − β)[G(M_i) − G(M_{i−1})]. A linear closure
(β = 1, or M* = δ = 0) is the constant-ratio model with v_c = β v_j and runs through the same
code as ``closure=None`` (V20, identical by construction).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from scraperflow.coalflow.compartments import Compartments
from scraperflow.coalflow.deposit import deposit_weights
from scraperflow.coalflow.grid import Grid
from scraperflow.coalflow.recorder import Observer, Recorder
from scraperflow.coalflow.source import DrumSource
from scraperflow.coalflow.transport import FlightSpill
from scraperflow.errors import CflError, InfeasibleSpeedError, UnsupportedSettingError
from scraperflow.params import Scheme, SpillDispersion

SCHEMES = tuple(Scheme)


@dataclass
class FlowResult:
    """Output of :func:`simulate_flow`. Arrays indexed by step end n = 0..S (t_s[0] = 0).

    Attributes
    ----------
    grid : Grid
    coal_speed_m_per_s : float
        The speed the time step is built on [m/s]: v_c for the constant ratio; for the
        flight-spill closure the fastest characteristic v_j (the speed of an unspilled load).
    dt_s : float
        Full time step Δt = C Δx / v_c (flight spill: C Δx / v_j) [s] (the last step may be shorter).
    cfl : float
        Courant number C [-].
    scheme : str
    t_s : ndarray
        Step-end times [s].
    inflow_kg, delivered_kg, lost_kg : ndarray
        Cumulative mass loaded by the drums, delivered at the head, and lost (k_d) [kg].
    mass_on_conveyor_kg : ndarray
        ∫ M dx = Σ M_i Δx [kg].
    outflow_kg_per_s : ndarray
        Q_out = v_c M_{N−1} (flight spill: f(M_{N−1})) at each step end [kg/s].
    frames_t_s : ndarray
        Times of the stored load-map frames [s].
    frames_kg_per_m : ndarray, shape (n_frames, N)
        M(x, t) at the frame times [kg/m].
    final_kg_per_m : ndarray
        M at the last step [kg/m].
    peak_load_kg_per_m : float
        max over the steps and the cells outside the loading zones of the drums loading on that step
        of M [kg/m] (the load g_cap checks, docs/model.md §6.4); with its position and time. 0
        when every loaded cell lies in a zone at every step.
    closure : FlightSpill or None
        The nonlinear flight-spill closure the run used (None: the linear flux v_c M).
    """

    grid: Grid
    coal_speed_m_per_s: float
    dt_s: float
    cfl: float
    scheme: str
    t_s: np.ndarray
    inflow_kg: np.ndarray
    delivered_kg: np.ndarray
    lost_kg: np.ndarray
    mass_on_conveyor_kg: np.ndarray
    outflow_kg_per_s: np.ndarray
    frames_t_s: np.ndarray
    frames_kg_per_m: np.ndarray
    final_kg_per_m: np.ndarray
    peak_load_kg_per_m: float
    peak_load_x_m: float
    peak_load_t_s: float
    cell_updates: int = field(default=0)
    closure: FlightSpill | None = None

    @property
    def mass_balance_residual_kg(self) -> np.ndarray:
        """m_in − m_out − m_lost − ∫M dx at every step end [kg] (0 to round-off)."""
        return self.inflow_kg - self.delivered_kg - self.lost_kg - self.mass_on_conveyor_kg


def _deposits(grid: Grid, v_c: float, sources: Sequence[DrumSource], t0: np.ndarray, dt: np.ndarray,
              characteristic: bool):
    """Deposit rows for steps starting at ``t0`` with lengths ``dt``.

    Returns (step_row, idx, mass) with idx, mass of shape (R, K); step_row (R,) indexes t0.
    """
    rows, idxs, masses = [], [], []
    L = grid.length_m
    for src in sources:
        m = src.mass_kg(t0, t0 + dt)
        live = np.nonzero(m > 0)[0]
        if live.size == 0:
            continue
        tl = t0[live]
        x = src.position_m(tl, L)
        lo = np.maximum(x - 0.5 * src.width_m, 0.0)
        hi = np.minimum(x + 0.5 * src.width_m, L)
        u_d = src.velocity_at_m_per_s(tl, L)
        if characteristic:
            shift = v_c * dt[live]
            rel = v_c - u_d
        else:
            shift = np.zeros_like(tl)
            rel = -u_d
        idx, w = deposit_weights(dx_m=grid.dx_m, zone_lo_m=lo, zone_hi_m=hi, shift_m=shift,
                                 rel_speed_m_per_s=rel, dt_s=dt[live])
        if np.any(w < 0):  # round-off of the overlap differences (~1e-17): keep M ≥ 0 exactly, mass exact
            w = np.maximum(w, 0.0)
            w /= w.sum(axis=1, keepdims=True)
        rows.append(np.repeat(live[:, None], idx.shape[1], axis=1))
        idxs.append(idx)
        masses.append(w * m[live][:, None])
    if not rows:
        z = np.zeros((0,), dtype=np.int64)
        return z, z, np.zeros((0,))
    return (np.concatenate([r.ravel() for r in rows]), np.concatenate([i.ravel() for i in idxs]),
            np.concatenate([mm.ravel() for mm in masses]))


def _shift_block(grid: Grid, m: np.ndarray, r: float, dep_rows, dep_idx, dep_mass, n_steps: int):
    """B exact-shift (CFL = 1) steps at once.

    Returns the states after each step (B, N) and per-step inflow, delivered and lost mass.

    Notes
    -----
    M^{n+1}_i = r M^n_{i−1} + D^n_i (M_{−1} = 0). In the Lagrangian index ξ = i − k after k
    steps, Ψ_k = E_0 + Σ_{j<k} r^{−(j+1)} D̃_j and M^{n0+k}_i = r^k Ψ_k[i − k]. The E_0 part is a
    sliding window of the block's initial state; the deposit part is a cumulative sum over the
    few Lagrangian columns the drums visit during the block, scattered back onto the diagonals.
    """
    n = grid.n_cells
    b = n_steps
    dx = grid.dx_m
    inside = dep_idx < n
    d_in = np.bincount(dep_rows, weights=dep_mass, minlength=b).astype(float, copy=False)
    ghost = np.bincount(dep_rows[~inside], weights=dep_mass[~inside], minlength=b).astype(float, copy=False)
    # initial state carried along the characteristics: row k (k = 1..B) is padded[B−k : B−k+N]
    padded = np.concatenate([np.zeros(b), m])
    windows = np.lib.stride_tricks.sliding_window_view(padded, n)
    states = windows[b - 1::-1].copy() if b > 0 else np.zeros((0, n))
    rows = dep_rows[inside]
    if rows.size:
        lag = dep_idx[inside] - (rows + 1)  # Lagrangian column ξ of each deposit
        vals = dep_mass[inside] / dx
        if r != 1.0:
            vals = vals * r ** (-(rows + 1.0))
        c0 = int(lag.min())
        span = int(lag.max()) - c0 + 1
        inc = np.bincount(rows * span + (lag - c0), weights=vals, minlength=b * span).reshape(b, span)
        cum = np.cumsum(inc, axis=0)  # row k−1 holds Σ_{j<k} for state k
        k = np.arange(1, b + 1)[:, None]
        cells = c0 + np.arange(span)[None, :] + k  # i = ξ + k
        valid = (cells >= 0) & (cells < n) & (cum != 0.0)
        flat = ((k - 1) * n + cells)[valid]
        states.ravel()[flat] += cum[valid]
    if r != 1.0:
        states *= (r ** np.arange(1, b + 1))[:, None]
    prev_last = np.concatenate([m[-1:], states[:-1, -1]])
    prev_sum = np.concatenate([[m.sum()], states[:-1].sum(axis=1)])
    out_cell = prev_last * dx
    d_out = out_cell + ghost
    d_lost = (1.0 - r) * (prev_sum * dx - out_cell)
    return states, d_in, d_out, d_lost


def _general_step(grid: Grid, m: np.ndarray, courant: float, r: float, scheme: str, dep_idx, dep_mass):
    """One step of upwind (any C ≤ 1) or the paper's FTFS, with decay and deposit."""
    dx = grid.dx_m
    n = grid.n_cells
    if scheme is Scheme.UPWIND:
        upstream = np.empty_like(m)
        upstream[0] = 0.0
        upstream[1:] = m[:-1]
        out = courant * m[-1] * dx
        m_star = m - courant * (m - upstream)
    else:  # paper_ftfs: M_i − C (M_{i+1} − M_i), ghost M_N = 0; net boundary flux out
        downstream = np.empty_like(m)
        downstream[-1] = 0.0
        downstream[:-1] = m[1:]
        out = -courant * m[0] * dx
        m_star = m - courant * (downstream - m)
    lost = (1.0 - r) * m_star.sum() * dx
    m_new = r * m_star
    inside = dep_idx < n
    if dep_idx.size:
        m_new += np.bincount(dep_idx[inside], weights=dep_mass[inside], minlength=n) / dx
    d_in = dep_mass.sum()
    out += dep_mass[~inside].sum()
    return m_new, d_in, out, lost


class _Spill:
    """The spill G(M) of a nonlinear closure on full-length arrays, with reused work arrays.

    Notes
    -----
    G = z²/(2δ) + y − z with y = max(M − M*, 0), z = min(y, δ): the three branches of §3.5 in one
    expression without branches (δ = 0: G = y).
    """

    def __init__(self, closure, n: int):
        self.generic = not isinstance(closure, FlightSpill)
        if self.generic:  # any other closure object: its back-spill M − φ(M) per unit chain travel (§3.6)
            self.closure = closure
            self.c1 = 1.0
            return
        self.ms = closure.flight_held_load_kg_per_m
        self.d = closure.spill_transition_kg_per_m
        self.c1 = 1.0 - closure.surcharge_speed_ratio  # spill Courant number at C = 1
        self.y = np.empty(n)
        self.z = np.empty(n)

    def __call__(self, m: np.ndarray, out: np.ndarray) -> np.ndarray:
        if self.generic:
            out[:] = self.closure.back_spill_shape(m)
            return out
        y = np.subtract(m, self.ms, out=self.y)
        np.maximum(y, 0.0, out=y)
        if self.d == 0.0:
            out[:] = y
            return out
        z = np.minimum(y, self.d, out=self.z)
        np.multiply(z, z, out=out)
        out *= 0.5 / self.d
        out += y
        out -= z
        return out


def _spill_loss(spill: _Spill, m_star: np.ndarray, k_dt_vj: float, work: np.ndarray) -> np.ndarray:
    """Retained fraction e^{−k_d Δt v_c(M*)} per cell, v_c(M) = f(M)/M = v_j (1 − (1 − β) G(M)/M)."""
    g = spill(m_star, work)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(m_star > 0, g / np.where(m_star > 0, m_star, 1.0), 0.0)
    return np.exp(-k_dt_vj * (1.0 - spill.c1 * ratio))


def _spill_block(grid: Grid, m: np.ndarray, spill: _Spill, courant: float, k_dt_vj: float, dep_rows, dep_idx,
                 dep_mass, n_steps: int, compartments: Compartments | None = None, step0: int = 0):
    """B steps of the flight-spill upwind scheme (§3.5), each vectorised over the cells.

    Returns the states after each step (B, N) and per-step inflow, delivered and lost mass.

    Notes
    -----
    Upwind (Godunov) flux F_{i+1/2} = f(M_i) = v_j φ_i, φ = M − (1 − β) G(M), ghost M_{−1} = 0:
    C = 1: M*_i = M_{i−1} + (1 − β)[G(M_i) − G(M_{i−1})] (exact shift plus spill correction);
    C < 1: M*_i = M_i − C (φ_i − φ_{i−1}). Loss M** = M* e^{−k_d Δt v_c(M*)}, then the deposits.
    Per step Σ M^{n+1} Δx = Σ M^n Δx − C Δx φ_{N−1} − lost + Σ_d m_d^n (mass identity §3.3a).

    With ``compartments`` (``coal.spill_dispersion = "compartment"``) the spill moves between
    flight compartments instead of cells (:mod:`scraperflow.coalflow.compartments`), then the
    chain transport: C = 1 the exact shift, C < 1 (the shortened last step only) upwind at C;
    ``step0`` is the number of full steps before the block (the compartment phase).
    """
    n = grid.n_cells
    dx = grid.dx_m
    b = n_steps
    inside = dep_idx < n
    d_in = np.bincount(dep_rows, weights=dep_mass, minlength=b).astype(float, copy=False)
    ghost = np.bincount(dep_rows[~inside], weights=dep_mass[~inside], minlength=b).astype(float, copy=False)
    dep = np.bincount(dep_rows[inside] * n + dep_idx[inside], weights=dep_mass[inside] / dx,
                      minlength=b * n).reshape(b, n) if np.any(inside) else None
    states = np.empty((b, n))
    d_out = np.empty(b)
    d_lost = np.zeros(b)
    g = np.empty(n)
    work = np.empty(n)
    c1 = spill.c1
    shift = courant == 1.0
    for j in range(b):
        new = states[j]
        if compartments is not None:
            ms = compartments.transfer(m, step0 + j, courant)
            if shift:
                out_cell = ms[-1]
                new[1:] = ms[:-1]
                new[0] = 0.0
            else:
                out_cell = courant * ms[-1]
                new[1:] = ms[1:] - courant * (ms[1:] - ms[:-1])
                new[0] = (1.0 - courant) * ms[0]
        elif shift:
            spill(m, g)
            out_cell = m[-1] - c1 * g[-1]
            np.subtract(g[1:], g[:-1], out=new[1:])
            new[1:] *= c1
            new[1:] += m[:-1]
            new[0] = c1 * g[0]
        else:
            spill(m, g)
            phi = np.multiply(g, -c1, out=g)
            phi += m  # φ = M − (1 − β) G
            out_cell = courant * phi[-1]
            new[1:] = phi[1:] - phi[:-1]
            new[0] = phi[0]
            new *= -courant
            new += m
        if k_dt_vj > 0.0:
            kept = _spill_loss(spill, new, k_dt_vj, work)
            before = new.sum()
            new *= kept
            d_lost[j] = (before - new.sum()) * dx
        if dep is not None:
            new += dep[j]
        d_out[j] = out_cell * dx + ghost[j]
        m = new
    return states, d_in, d_out, d_lost


def step_speed_m_per_s(speed_m_per_s: float, closure: FlightSpill | None) -> float:
    """The speed the time step Δt = C Δx/v is built on [m/s] (§3.2, §3.5).

    ``closure=None``: the coal speed v_c itself. With a closure the argument is v_j: a linear
    closure runs as the constant ratio at β v_j, a nonlinear one on the fastest characteristic v_j.
    """
    v = float(speed_m_per_s)
    if (closure is not None and closure.is_linear
            and getattr(closure, "dispersion", SpillDispersion.NONE) is SpillDispersion.NONE):
        return closure.surcharge_speed_ratio * v
    return v


def simulate_flow(
    grid: Grid,
    coal_speed_m_per_s: float,
    sources: Sequence[DrumSource],
    t_end_s: float,
    *,
    closure: FlightSpill | None = None,
    cfl: float = 1.0,
    loss_per_m: float = 0.0,
    scheme: Scheme | str = Scheme.UPWIND,
    m0_kg_per_m: np.ndarray | None = None,
    frame_interval_s: float | None = None,
    observer: Observer | None = None,
    block_steps: int = 128,
    progress: Callable[[float], None] | None = None,
) -> FlowResult:
    """Solve the coal-flow equation on ``grid`` from t = 0 to ``t_end_s``.

    Parameters
    ----------
    grid : Grid
    coal_speed_m_per_s : float
        Without ``closure``: the coal transport speed v_c = ξ v_j [m/s] (> 0). **With a closure:
        the chain speed v_j** [m/s] (> 0); the coal then moves at f(M)/M ∈ [β v_j, v_j].
    sources : sequence of DrumSource
        Loading zones (e.g. the two drums of :func:`~scraperflow.coalflow.source.shearer_sources`).
    t_end_s : float
        End time [s]; the last step is shortened to end exactly there.
    closure : FlightSpill, optional
        The flight-spill flux f(M) = v_j [M − (1 − β) G(M)] (§3.5). A linear closure (β = 1, or
        M* = δ = 0) runs as the constant ratio with v_c = β v_j, through the same code as
        ``closure=None``, so the two agree bit for bit (V20). With ``closure.dispersion =
        "compartment"`` the spill moves between flight compartments of ``closure.flight_pitch_m``
        (a whole number of cells) in the chain frame, one-sided (:mod:`scraperflow.coalflow.compartments`);
        CFL 1 only, and a linear closure then keeps the chain-speed step. Each call starts with a
        flight at ``closure.flight_origin_m``.
    cfl : float
        Courant number C = v Δt/Δx in (0, 1] [-], v = v_c (constant ratio) or v_j (flight spill,
        the fastest characteristic); 1 gives the exact shift (plus the spill correction).
    loss_per_m : float
        Loss coefficient k_d [1/m].
    scheme : {"upwind", "paper_ftfs"}
        ``paper_ftfs`` is the paper's (29): downwind and unconditionally unstable (constant
        ratio only; refused with a nonlinear closure).
    m0_kg_per_m : ndarray, optional
        Initial load M(x, 0) [kg/m] (default 0).
    frame_interval_s : float, optional
        Store M every ≈ this interval (rounded to whole steps) and at the end [s].
    observer : callable, optional
        Called as ``observer(t_s, states)`` with consecutive blocks of step-end times and
        loads (rows), starting with the initial state; used to evaluate resistances.
    block_steps : int
        Steps per vectorised block (memory ~ block_steps × (N + block_steps) floats).
    progress : callable, optional
        Called with the completed fraction in [0, 1].

    Returns
    -------
    FlowResult

    Notes
    -----
    Δt = C Δx / v_c. Step: M* = M − (Δt/Δx)(F_{i+1/2} − F_{i−1/2}) with F_{i+1/2} = v_c M_i,
    M** = M* e^{−k_d v_c Δt}, M^{n+1} = M** + Σ_d m_d^n ω_{d,i}/Δx (docs/model.md §3.2).
    Mass identity per step (§3.3a): Σ M^{n+1}Δx = e^{−k_d v_cΔt}[Σ M^nΔx − Δt F_out] + Σ_d m_d^n.

    Flight spill (§3.5): Δt = C Δx/v_j; F_{i+1/2} = f(M_i); at C = 1
    M_i^{n+1} = M_{i−1}^n + (Δt/Δx)[g(M_i^n) − g(M_{i−1}^n)] + deposits, g = v_j (1 − β) G the
    back-spill flux; the loss M** = M* e^{−k_d Δt f(M*)/M*} (the rate k_d |f(M)|); deposit weights
    on the v_j characteristic (u = v_j − u_d) at C = 1, cell averages for C < 1 and the shortened
    last step. Delivered mass Σ Δt f(M_{N−1}^n).
    """
    v = float(coal_speed_m_per_s)
    if not math.isfinite(v) or v <= 0:
        raise InfeasibleSpeedError(f"coal speed v_c [m/s] must be finite and > 0, got {v}")
    if not (0.0 < cfl <= 1.0) or not math.isfinite(cfl):
        raise CflError(f"cfl_number [-] must lie in (0, 1] for the upwind scheme, got {cfl}")
    try:
        scheme = Scheme(scheme)
    except ValueError:
        raise ValueError(f"scheme must be one of {[m.value for m in Scheme]}, got {scheme!r}") from None
    if not (math.isfinite(t_end_s) and t_end_s > 0):
        raise ValueError(f"t_end_s [s] must be finite and > 0, got {t_end_s}")
    if loss_per_m < 0:
        raise ValueError("loss_per_m [1/m] must be >= 0")
    compartments = None
    if closure is not None and getattr(closure, "dispersion", SpillDispersion.NONE) is SpillDispersion.COMPARTMENT:
        if cfl != 1.0:
            raise UnsupportedSettingError(
                "numerics.cfl_number", f"[-]: coal.spill_dispersion = \"compartment\" runs at CFL 1 (the cells move "
                f"with the chain, the compartments are whole cells), got {cfl}")
        if scheme is not Scheme.UPWIND:
            raise UnsupportedSettingError("numerics.scheme", "coal.spill_dispersion = \"compartment\" runs the "
                                                             "upwind scheme")
        compartments = Compartments(grid, closure)
    elif closure is not None:
        if closure.is_linear:  # the constant-ratio model at v_c = β v_j: the same code path (V20)
            v = step_speed_m_per_s(v, closure)
            closure = None
        elif scheme is not Scheme.UPWIND:
            raise UnsupportedSettingError(
                "numerics.scheme", f"scheme {scheme.value!r} exists for the constant-ratio flux only (the paper's "
                "(29), a demonstration of instability); the flight-spill model runs the upwind scheme")

    n = grid.n_cells
    dx = grid.dx_m
    dt = cfl * dx / v
    n_full = int(math.floor(t_end_s / dt * (1.0 + 1e-12)))
    rem = t_end_s - n_full * dt
    has_tail = rem > 1e-9 * dt
    n_steps = n_full + (1 if has_tail else 0)
    r = math.exp(-loss_per_m * v * dt)
    frame_every = max(1, int(round(frame_interval_s / dt))) if frame_interval_s else None

    m = np.zeros(n) if m0_kg_per_m is None else np.array(m0_kg_per_m, dtype=float)
    if m.shape != (n,) or not np.all(np.isfinite(m)) or np.any(m < 0):
        raise ValueError("m0_kg_per_m [kg/m] must be a finite, non-negative array of one value per cell")

    if closure is None:
        def flux(mm):
            return v * mm
    else:
        def flux(mm):
            return closure.flux(mm, v)
        spill = _Spill(closure, n)
    rec = Recorder(grid, n_steps, flux, frame_every, observer, sources, dt)
    rec.record_initial(m)
    exact_shift = scheme is Scheme.UPWIND and cfl == 1.0
    block = max(1, int(block_steps))
    n0 = 0
    while n0 < n_full:
        b = min(block, n_full - n0)
        t0 = (n0 + np.arange(b)) * dt
        dts = np.full(b, dt)
        rows, idx, mass = _deposits(grid, v, sources, t0, dts, characteristic=exact_shift)
        t_end_block = (n0 + 1 + np.arange(b)) * dt
        if closure is not None:
            states, d_in, d_out, d_lost = _spill_block(grid, m, spill, cfl, loss_per_m * v * dt, rows, idx, mass, b,
                                                       compartments, n0)
        elif exact_shift:
            states, d_in, d_out, d_lost = _shift_block(grid, m, r, rows, idx, mass, b)
        else:
            states = np.empty((b, n))
            d_in, d_out, d_lost = np.zeros(b), np.zeros(b), np.zeros(b)
            order = np.argsort(rows, kind="stable")
            rows_s, idx_s, mass_s = rows[order], idx[order], mass[order]
            bounds = np.searchsorted(rows_s, np.arange(b + 1))
            for j in range(b):
                s0, s1 = bounds[j], bounds[j + 1]
                m, d_in[j], d_out[j], d_lost[j] = _general_step(grid, m, cfl, r, scheme, idx_s[s0:s1], mass_s[s0:s1])
                states[j] = m
        m = states[-1].copy()
        rec.record(n0, t_end_block, states, d_in, d_out, d_lost)
        n0 += b
        if progress is not None:
            progress(n0 / n_steps)
    if has_tail:
        t0 = np.array([n_full * dt])
        dts = np.array([rem])
        rows, idx, mass = _deposits(grid, v, sources, t0, dts, characteristic=False)
        if closure is not None:
            st, d_in, d_out, d_lost = _spill_block(grid, m, spill, v * rem / dx, loss_per_m * v * rem,
                                                   rows, idx, mass, 1, compartments, n_full)
            m, d_in, d_out, d_lost = st[0], d_in[0], d_out[0], d_lost[0]
        else:
            r_tail = math.exp(-loss_per_m * v * rem)
            m, d_in, d_out, d_lost = _general_step(grid, m, v * rem / dx, r_tail, scheme, idx, mass)
        rec.record(n_full, np.array([t_end_s]), m[None, :], np.array([d_in]), np.array([d_out]), np.array([d_lost]))
        if progress is not None:
            progress(1.0)
    if frame_every and (not rec.frames_t or rec.frames_t[-1] != rec.t[-1]):
        rec.frames_t.append(float(rec.t[-1]))
        rec.frames.append(m.copy())
    frames = np.array(rec.frames) if rec.frames else np.zeros((0, n))
    return FlowResult(
        grid=grid,
        coal_speed_m_per_s=v,
        dt_s=dt,
        cfl=cfl,
        scheme=scheme,
        t_s=rec.t,
        inflow_kg=rec.inflow,
        delivered_kg=rec.delivered,
        lost_kg=rec.lost,
        mass_on_conveyor_kg=rec.stored,
        outflow_kg_per_s=rec.outflow,
        frames_t_s=np.array(rec.frames_t),
        frames_kg_per_m=frames,
        final_kg_per_m=m,
        peak_load_kg_per_m=rec.peak[0],
        peak_load_x_m=rec.peak[1],
        peak_load_t_s=rec.peak[2],
        cell_updates=n * n_steps,
        closure=closure,
    )
