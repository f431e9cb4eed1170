"""Front tracking: the fast load provider for every transport closure (MODEL §3.6).

With f(M) = v_j φ(M) the balance law ∂M/∂t + ∂f(M)/∂x = q_s is autonomous in chain travel;
with φ replaced by its piecewise-linear interpolant φ_K (the closure's own breakpoints,
:meth:`~scraperflow.coalflow.transport.FlightSpill.breakpoints`) the load stays piecewise
constant in x and every front moves on a straight line at its Rankine–Hugoniot speed (Dafermos
1972; Holden & Risebro, *Front Tracking for Hyperbolic Conservation Laws*, 2nd ed. 2015, ch. 2):

* the front of a load (M_l > M_r) is a fan of contacts, one per breakpoint between the states;
  its tail, or a load meeting a heavier one (M_l < M_r), one shock;
* two fronts that meet are replaced by the Riemann solution of their outer states;
* each drum is n_s equal point sub-sources over its loading zone [x_d − w/2, x_d + w/2] ∩ [0, L]
  (the zone clipped at the face ends, the drum parked there: MODEL §3.1), and across a source
  moving at u, v_j φ(M_+) − u M_+ = v_j φ(M_−) − u M_− + Q_d/n_s;
* the cut rate follows the web fraction ω(x_s) (a snake), held piecewise constant over steps
  of at most Δω = ``d_omega_max`` with the exact mass of each step (ω linear in x_s, so the mean
  over a step is ω at its midpoint): source-emitted states are kept exact, off the breakpoints.
  The peak load (the g_cap load: the largest state outside the loading zones of the cutting
  drums, docs/model.md §6.4) is checked at every node and event; it takes the state a downstream
  sub-source emits at the largest rate of its step (the exact solution's state right at the
  source then), so a ramp's peak is not cut by Δω/2.

The constant ratio (K = 1) is exact, flight spill exact outside its onset; mass is conserved to
round-off (fronts conserve it exactly). ∫M dx, ∫h² dx (h = min(M/(ρ_b b_p), h_cap)), their
partial sums up to the snake-bend start x_b0, and the head load are recorded at every event:
the integrals are linear in time between events and the head load constant, so the nodes carry
them exactly (two nodes at the time a front leaves the head).

Loss (k_d > 0) is not exact in front tracking (states decay between fronts) and is refused by
name, as are the vane pulsation and the paper's scheme
(:func:`check_supported`): the finite volumes honour every setting.

The kernel is an event loop compiled with numba (:mod:`scraperflow.coalflow._ft_kernel`); the
candidates run on threads over disjoint row ranges (the kernel releases the GIL).
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from scraperflow.coalflow import _ft_assembly as _asm
from scraperflow.coalflow import _ft_kernel as _k
from scraperflow.coalflow.history import LoadHistory, trapezoid_weights_s
from scraperflow.coalflow.transport import DEFAULT_ONSET_SEGMENTS, FlightSpill
from scraperflow.errors import InfeasibleSpeedError, UnsupportedSettingError
from scraperflow.mechanics import resistance as rz
from scraperflow.mechanics.tension import LoadIntegrals, lateral_height_m
from scraperflow.params import CutParams, LateralHeightMode, MechParams, Scheme, TransportModel
from scraperflow.passmodel import DirectionTotals, assemble_direction

#: Point sub-sources per drum over its loading zone (1: the zone's centroid).
DEFAULT_SUB_SOURCES = 1
#: Largest change of the web fraction ω within one constant-rate step of a snake [-].
DEFAULT_D_OMEGA = 0.05
#: Largest shearer travel between two history nodes [m]: the load integrals are linear between
#: events, the resistance also depends on the shearer and bend positions (the snake-bend tension).
DEFAULT_NODE_DX_M = 5.0
#: Threads over the candidates (the kernel releases the GIL): ``SCRAPERFLOW_THREADS`` or the cores.
#: Plain threads, not numba's parallel loops: those compile 5 s longer on first use, and the
#: OpenMP layer spins idle threads (3.5x slower on a busy 2-core machine).
_THREADS = max(1, int(os.environ.get("SCRAPERFLOW_THREADS", os.cpu_count() or 1)))
_MIN_ROWS_PER_THREAD = 16
_POOL: ThreadPoolExecutor | None = None
_WALLS = 1024
_NODES = 4096


def _run_threads(fn, n: int) -> None:
    """fn(a, b) over rows 0 … n − 1, split into contiguous ranges over the threads."""
    global _POOL
    k = min(_THREADS, max(1, n // _MIN_ROWS_PER_THREAD))
    if k == 1:
        fn(0, n)
        return
    if _POOL is None:
        _POOL = ThreadPoolExecutor(max_workers=_THREADS, thread_name_prefix="scraperflow-ft")
    edges = np.linspace(0, n, k + 1).astype(int)
    list(_POOL.map(lambda ab: fn(int(ab[0]), int(ab[1])), zip(edges[:-1], edges[1:])))


def _run_batch(args, n: int) -> None:
    """The kernel over rows 0 … n − 1, split into contiguous ranges over the threads."""
    _run_threads(lambda a, b: _k.batch(*args, a, b), n)


def closure(cut: CutParams) -> FlightSpill:
    """The transport closure of ``cut`` as one object: φ, φ′, breakpoints, steady load.

    The constant ratio ξ is the flight-spill closure β = ξ, M* = δ = 0 (V20).
    """
    if cut.transport_model is TransportModel.FLIGHT_SPILL:
        return cut.flight_spill
    if cut.transport_model is TransportModel.CONSTANT_RATIO:
        return FlightSpill.constant_ratio(cut.coal_velocity_ratio)
    raise UnsupportedSettingError("coal.transport_model", f"front tracking has no closure for {cut.transport_model!r}")


def check_supported(cut: CutParams, p: MechParams) -> None:
    """Refuse, by name, the settings front tracking cannot honour (the finite volumes do)."""
    if cut.flight_spill is not None and cut.flight_spill.dispersion != "none":  # issue 22
        raise UnsupportedSettingError("coal.spill_dispersion", "front tracking is non-dispersive; use the finite volumes")
    if cut.loss_per_m > 0:
        raise UnsupportedSettingError(
            "coal.loss_coefficient_per_m", "front tracking is exact only without loss (states decay between fronts); "
            "use the dynamic model (scraperflow simulate / cycle) or set it to 0")
    if cut.pulsation:
        raise UnsupportedSettingError("shearer.pulsation", "front tracking uses the mean cutting rate; the "
                                      "pulsation needs the dynamic model")
    if cut.scheme is not Scheme.UPWIND:
        raise UnsupportedSettingError("numerics.scheme", "front tracking solves the conservation law itself; the "
                                      "paper's scheme exists only on the dynamic model")


@dataclass(frozen=True)
class FrontLoad:
    """Piecewise-constant load of n candidates: fronts and the states between them.

    Attributes
    ----------
    positions_m : ndarray, shape (n, F)
        Front positions [m], ascending within a row (the first ``count`` entries).
    states_kg_per_m : ndarray, shape (n, F + 1)
        M between fronts [kg/m]: entry 0 from the tail to front 0, entry ``count`` to the head.
    count : ndarray of int, shape (n,)
    length_m : float
    """

    positions_m: np.ndarray
    states_kg_per_m: np.ndarray
    count: np.ndarray
    length_m: float

    @property
    def rows(self) -> int:
        return int(self.count.size)

    @classmethod
    def empty(cls, n: int, length_m: float = np.nan) -> FrontLoad:
        """An empty conveyor for n candidates."""
        return cls(np.zeros((n, 1)), np.zeros((n, 2)), np.zeros(n, dtype=np.int64), float(length_m))

    def mass_kg(self) -> np.ndarray:
        """∫M dx of each row [kg]."""
        n, f = self.positions_m.shape
        idx = np.arange(f)[None, :]
        live = idx < self.count[:, None]
        right = np.where(live, self.positions_m, np.nan)
        edges_l = np.concatenate([np.zeros((n, 1)), right], axis=1)  # (n, F+1) left edge of each region
        edges_r = np.concatenate([right, np.full((n, 1), np.nan)], axis=1)
        k = self.count
        edges_r[np.arange(n), k] = self.length_m if np.isfinite(self.length_m) else 0.0
        w = np.nan_to_num(edges_r - edges_l, nan=0.0)
        w = np.where(np.arange(f + 1)[None, :] <= k[:, None], w, 0.0)
        return np.sum(w * self.states_kg_per_m, axis=1)

    def on_cells(self, centres_m: np.ndarray) -> np.ndarray:
        """M at the given points [kg/m], shape (n, len(centres))."""
        out = np.empty((self.rows, centres_m.size))
        for r in range(self.rows):
            k = int(self.count[r])
            j = np.searchsorted(self.positions_m[r, :k], centres_m, side="right")
            out[r] = self.states_kg_per_m[r, j]
        return out


@dataclass(frozen=True)
class PieceResult:
    """Front-tracking solution of one piece for n candidates.

    Attributes
    ----------
    history : LoadHistory or None
        Load integrals at the event nodes (None when only the state was asked for).
    end_state : FrontLoad
        The load at the end of the piece [kg/m].
    cut_kg, delivered_kg : ndarray, shape (n,)
        Coal loaded by the drums and coal that left at the head during the piece [kg].
    peak_load_kg_per_m : ndarray, shape (n,)
        max over x and τ of M(x, τ) during the piece (the initial load included) [kg/m].
    """

    history: LoadHistory | None
    end_state: FrontLoad
    cut_kg: np.ndarray
    delivered_kg: np.ndarray
    peak_load_kg_per_m: np.ndarray


@dataclass(frozen=True)
class Tracking:
    """Settings of front tracking: K onset segments of φ_K, sub-sources per drum, the ω step, the node spacing."""

    onset_segments: int = DEFAULT_ONSET_SEGMENTS
    sub_sources: int = DEFAULT_SUB_SOURCES
    d_omega_max: float = DEFAULT_D_OMEGA
    max_node_dx_m: float = DEFAULT_NODE_DX_M


def _kernel_inputs(cut: CutParams, p: MechParams, state: FrontLoad, direction: int, x_start_m, haulage_speed_m_per_s,
                   chain_speed_m_per_s, duration_s, rate_per_speed_kg_per_m, web_knots, tracking: Tracking,
                   closure_override):
    """The kernel's arguments common to the rows, and the per-row x_s0 [m], v_q [m/s], v_j [m/s], T [s], moving."""
    check_supported(cut, p)
    clo = closure(cut) if closure_override is None else closure_override
    bm, bp, sl = clo.breakpoints(tracking.onset_segments)
    n = state.rows
    L = float(cut.length_m)
    x0 = np.ascontiguousarray(np.broadcast_to(np.asarray(x_start_m, dtype=float), (n,)))
    vq = np.ascontiguousarray(np.broadcast_to(np.asarray(haulage_speed_m_per_s, dtype=float), (n,)))
    vj = np.ascontiguousarray(np.broadcast_to(np.asarray(chain_speed_m_per_s, dtype=float), (n,)))
    T = np.ascontiguousarray(np.broadcast_to(np.asarray(duration_s, dtype=float), (n,)))
    if not (np.all(np.isfinite(vj)) and np.all(vj > 0)):
        raise InfeasibleSpeedError("chain_speed_m_per_min [m/min] must be finite and > 0")
    idle = not bool(np.all(vq > 0))
    if idle and np.any(vq > 0):
        raise ValueError("a piece is idle (v_q = 0) for all candidates or for none")
    moving = (not idle) and bool(web_knots) and any(w > 0 for _, w in web_knots)
    k = sorted(web_knots)
    web_x = np.array([a for a, _ in k], dtype=float)
    web_w = np.array([b for _, b in k], dtype=float)
    if cut.drum_spacing_m > 0:
        shares = np.array([cut.front_share, 1.0 - cut.front_share])
    else:
        shares = np.array([1.0])
    bend_offset = 0.0 if direction == -1 else -float(p.snake_length_m)
    # h = min(M/(ρ_b b_p), h_cap) ("bed"); area 0 tells the kernel the paper's "plate", h = h_cap·1[M > 0]
    area = p.bulk_density_kg_per_m3 * p.pan_inner_width_m if p.lateral_height_mode is LateralHeightMode.BED else 0.0
    cap = p.pan_height_m

    head = (bm, bp, sl, L, 0.5 * float(cut.drum_spacing_m), float(cut.zone_width_m), shares, int(tracking.sub_sources),
            int(direction), bend_offset, area, cap, float(rate_per_speed_kg_per_m), web_x, web_w,
            float(tracking.d_omega_max), float(tracking.max_node_dx_m))
    return head, x0, vq, vj, T, moving


def _start_load(state: FrontLoad, walls: int):
    """The start load as the kernel takes it, and the end-load arrays for ``walls`` walls a row."""
    n, f_in = state.rows, state.positions_m.shape[1]
    in_pos = np.zeros((n, max(f_in, 1)))
    in_pos[:, :f_in] = state.positions_m
    in_val = np.zeros((n, max(f_in, 1) + 1))
    in_val[:, :f_in + 1] = state.states_kg_per_m
    return in_pos, in_val, state.count.astype(np.int64), np.empty((n, walls)), np.empty((n, walls + 1))


def _raise_no_root(status) -> None:
    if np.any(status == _k.NO_ROOT):
        raise InfeasibleSpeedError("no steady load behind the shearer: the slowest coal speed does not exceed the "
                                   "haulage speed (cutting with the chain)")


def _end_load(out_pos, out_val, n_out, L: float) -> FrontLoad:
    """The kernel's end load, cut to the widest row and zero beyond each row's walls."""
    f = max(int(n_out.max(initial=0)), 1)
    live = np.arange(f)[None, :] < n_out[:, None]
    pos = np.where(live, out_pos[:, :f], 0.0)
    val = np.where(np.arange(f + 1)[None, :] <= n_out[:, None], out_val[:, :f + 1], 0.0)
    return FrontLoad(np.ascontiguousarray(pos), np.ascontiguousarray(val), n_out, L)


def front_piece(cut: CutParams, p: MechParams, state: FrontLoad, *, direction: int, x_start_m, haulage_speed_m_per_s,
                chain_speed_m_per_s, duration_s, rate_per_speed_kg_per_m, web_knots=(), t0_s=0.0,
                with_history: bool = True, tracking: Tracking = Tracking(), closure_override=None):
    """Load of one piece with constant speeds for n candidates by front tracking, from ``state``.

    Parameters
    ----------
    cut, p : CutParams, MechParams
    state : FrontLoad
        Load at the start of the piece (rows = candidates).
    direction : int
        σ = ±1: drum order and snake bend (the last direction of travel when idle).
    x_start_m, haulage_speed_m_per_s, chain_speed_m_per_s, duration_s : array_like, shape (n,)
        Shearer position at the start [m], v_q ≥ 0 (0 for all rows: idle) [m/s], v_j > 0 [m/s],
        duration [s].
    rate_per_speed_kg_per_m : float
        Q̄/v_q = H_w B_h ρ c [kg/m].
    web_knots : tuple of (x [m], ω [-])
        ω(x_s), linear between knots (empty: no new coal).
    t0_s : array_like
        Start time of the piece [s] (the history's time origin).
    with_history : bool
        False: only the end state and the masses.
    tracking : Tracking
    closure_override : object, optional
        Any closure with ``breakpoints()`` (e.g. :class:`~scraperflow.coalflow.transport.TabulatedRatio`);
        default the transport model of ``cut`` (:func:`closure`).

    Returns
    -------
    PieceResult

    Raises
    ------
    InfeasibleSpeedError
        No steady load behind a source (β v_j ≤ σ v_q: the load grows without bound).
    """
    head, x0, vq, vj, T, moving = _kernel_inputs(cut, p, state, direction, x_start_m, haulage_speed_m_per_s,
                                                 chain_speed_m_per_s, duration_s, rate_per_speed_kg_per_m, web_knots,
                                                 tracking, closure_override)
    n, L = state.rows, float(cut.length_m)
    walls, nodes = _WALLS, _NODES
    while True:
        in_pos, in_val, n_in, out_pos, out_val = _start_load(state, walls)
        n_out = np.zeros(n, dtype=np.int64)
        nt, nm, nh, nmb, nhb, nhead = (np.empty((n, nodes)) for _ in range(6))
        n_nodes = np.zeros(n, dtype=np.int64)
        cut_kg, delivered, peak = np.zeros(n), np.zeros(n), np.zeros(n)
        status = np.zeros(n, dtype=np.int64)
        _run_batch((*head, x0, vq, vj, T, moving, in_pos, in_val, n_in, out_pos, out_val, n_out, nt, nm, nh, nmb,
                    nhb, nhead, n_nodes, cut_kg, delivered, peak, status, walls), n)
        _raise_no_root(status)
        if np.any(status == _k.FULL_WALLS):
            walls *= 4
            continue
        if np.any(status == _k.FULL_NODES):
            nodes *= 4
            continue
        break
    end = _end_load(out_pos, out_val, n_out, L)
    if not with_history:
        return PieceResult(None, end, cut_kg, delivered, peak)
    # pad every row to the longest with its last node (zero-length intervals weigh nothing)
    kmax = int(n_nodes.max())
    idx = np.minimum(np.arange(kmax)[None, :], (n_nodes - 1)[:, None])
    take = lambda a: np.take_along_axis(a, idx, axis=1)  # noqa: E731
    tau, m_all, h_all, m_b, h_b, head = (take(a) for a in (nt, nm, nh, nmb, nhb, nhead))
    t0 = np.broadcast_to(np.asarray(t0_s, dtype=float), (n,))
    tt = tau + t0[:, None]
    w = trapezoid_weights_s(tt)  # exact for the integrals: linear between nodes
    x_nodes = np.clip(x0[:, None] + direction * vq[:, None] * tau, 0.0, L)
    b_lo, b_hi = rz.bend_section_m(x_nodes, direction=direction, snake_length_m=p.snake_length_m, length_m=L)
    loads = LoadIntegrals(m_all, h_all, m_b, h_b, head, lateral_height_m(p, head))
    hist = LoadHistory(direction=direction, t_s=tt, weights_s=w, shearer_position_m=x_nodes, bend_lo_m=b_lo,
                       bend_hi_m=b_hi, loads=loads, end_time_s=t0 + T)
    return PieceResult(hist, end, cut_kg, delivered, peak)


def front_piece_totals(cut: CutParams, p: MechParams, state: FrontLoad, coef: np.ndarray, *, direction: int,
                       x_start_m, haulage_speed_m_per_s, chain_speed_m_per_s, duration_s, rate_per_speed_kg_per_m,
                       web_knots=(), t0_s=0.0, tracking: Tracking = Tracking(), closure_override=None):
    """:func:`front_piece` and the pass assembly's totals of each row, without the (rows × nodes) history.

    Parameters
    ----------
    coef : ndarray, shape (5, 9)
        The affine resistance model (:func:`~scraperflow.coalflow._ft_assembly.loop_coefficients`).
    Other parameters as :func:`front_piece`.

    Returns
    -------
    (PieceResult, DirectionTotals)
        The piece without history, and W, the no-load W, max P_el, max S_max, max Δ and the window
        end of each row: :func:`~scraperflow.passmodel.assemble_direction` of its history to round-off.

    Notes
    -----
    The threads take blocks of :data:`_BLOCK` rows in turn: the kernel writes a block's nodes into the
    thread's own buffers (reused, grown when a row needs more), then
    :func:`~scraperflow.coalflow._ft_assembly.block_totals` reduces them, on the history's own nodes
    (every event and every ``tracking.max_node_dx_m`` of shearer travel), so a pass and a one-stage
    cycle (which assembles the history) stay equal to round-off.
    """
    head, x0, vq, vj, T, moving = _kernel_inputs(cut, p, state, direction, x_start_m, haulage_speed_m_per_s,
                                                 chain_speed_m_per_s, duration_s, rate_per_speed_kg_per_m, web_knots,
                                                 tracking, closure_override)
    n, L = state.rows, float(cut.length_m)
    t0 = np.ascontiguousarray(np.broadcast_to(np.asarray(t0_s, dtype=float), (n,)))
    tot = tuple(np.empty(n) for _ in range(5))  # energy, no-load energy, max P_el, max S_max, max Δ
    asm = (t0, x0, vq, vj, int(direction), L, float(p.snake_length_m), _asm.height_area_m2(p), float(p.pan_height_m),
           coef, float(p.drive_efficiency), float(p.energy_factor), float(p.pretension_n), *tot)
    walls = _TOTALS_WALLS
    while True:
        in_pos, in_val, n_in, out_pos, out_val = _start_load(state, walls)
        n_out = np.zeros(n, dtype=np.int64)
        cut_kg, delivered, peak = np.zeros(n), np.zeros(n), np.zeros(n)
        status = np.zeros(n, dtype=np.int64)
        rows = (x0, vq, vj, T, in_pos, in_val, n_in, out_pos, out_val, n_out, cut_kg, delivered, peak, status)
        _run_blocks(lambda a, b: _block_totals(head, moving, rows, walls, asm, a, b), n)
        _raise_no_root(status)
        if np.any(status == _k.FULL_WALLS):
            walls *= 4
            continue
        break
    res = PieceResult(None, _end_load(out_pos, out_val, n_out, L), cut_kg, delivered, peak)
    return res, DirectionTotals(*tot, end_time_s=t0 + T)


#: Rows per kernel call of :func:`front_piece_totals`, and the walls and nodes its buffers start with.
_BLOCK = 64
_TOTALS_WALLS = 64
_TOTALS_NODES = 512
_LOCAL = threading.local()


def _node_buffers(nodes: int):
    """This thread's node buffers (τ, ∫M, ∫h², ∫_b M, ∫_b h², M_L; counts) for ≥ ``nodes`` nodes a row."""
    buf = getattr(_LOCAL, "nodes", None)
    if buf is None or buf[0].shape[1] < nodes:
        buf = tuple(np.empty((_BLOCK, nodes)) for _ in range(6)) + (np.zeros(_BLOCK, dtype=np.int64),)
        _LOCAL.nodes = buf
    return buf


def _block_totals(head, moving, rows, walls: int, asm, s0: int, s1: int) -> None:
    """Rows s0 … s1 − 1 of :func:`front_piece_totals`; leaves a row the caller must handle (status) as it is."""
    x0, vq, vj, T, in_pos, in_val, n_in, out_pos, out_val, n_out, cut_kg, delivered, peak, status = rows
    nodes = _TOTALS_NODES
    sl = slice(s0, s1)
    while True:
        buf = _node_buffers(nodes)
        _k.batch(*head, x0[sl], vq[sl], vj[sl], T[sl], moving, in_pos[sl], in_val[sl], n_in[sl], out_pos[sl],
                 out_val[sl], n_out[sl], *buf, cut_kg[sl], delivered[sl], peak[sl], status[sl], walls, 0, s1 - s0)
        st = status[sl]
        if np.any((st == _k.FULL_WALLS) | (st == _k.NO_ROOT)):
            return  # the caller raises, or grows the walls and runs again
        if not np.any(st == _k.FULL_NODES):
            break
        nodes = 4 * max(nodes, buf[0].shape[1])
    _asm.block_totals(*buf, s1 - s0, *asm, s0)


def _run_blocks(fn, n: int) -> None:
    """fn(a, b) on blocks of :data:`_BLOCK` rows of 0 … n − 1, each thread taking the next free block.

    Unlike fixed ranges per thread, a thread on a busy core (another process) takes fewer blocks.
    """
    global _POOL
    blocks = [(a, min(a + _BLOCK, n)) for a in range(0, n, _BLOCK)]
    k = min(_THREADS, len(blocks))
    if k <= 1:
        for a, b in blocks:
            fn(a, b)
        return
    if _POOL is None:
        _POOL = ThreadPoolExecutor(max_workers=_THREADS, thread_name_prefix="scraperflow-ft")
    queue, lock = iter(blocks), threading.Lock()

    def worker():
        while True:
            with lock:
                ab = next(queue, None)
            if ab is None:
                return
            fn(*ab)

    for fut in [_POOL.submit(worker) for _ in range(k)]:
        fut.result()


@dataclass(frozen=True)
class FrontTracking:
    """The fast :class:`~scraperflow.coalflow.path.LoadProvider`: exact fronts in chain travel, batched over rows.

    Refuses at construction what it cannot honour (:func:`check_supported`); ``closure_override``
    takes any closure with ``breakpoints()`` (default: the transport model of ``cut``).
    """

    cut: CutParams
    mech: MechParams
    tracking: Tracking = Tracking()
    closure_override: object | None = None
    name: str = "front_tracking"

    def __post_init__(self):
        check_supported(self.cut, self.mech)

    def empty(self, n: int) -> FrontLoad:
        return FrontLoad.empty(n, self.cut.length_m)

    def mass_kg(self, state: FrontLoad) -> np.ndarray:
        return _front_load(state).mass_kg()

    def profile(self, state: FrontLoad) -> np.ndarray:
        """M at the cell centres of the scenario's grid [kg/m], shape (n, cells) (the periodic-state check)."""
        from scraperflow.coalflow.grid import Grid

        return _front_load(state).on_cells(Grid.uniform(self.cut.length_m, self.cut.dx_m).centres_m)

    def piece(self, state: FrontLoad, piece, *, assemble: bool = True):
        """:func:`front_piece` on a :class:`~scraperflow.coalflow.path.Piece`, then the pass assembly."""
        from scraperflow.coalflow.path import PieceOutcome
        from scraperflow.coalflow import reversal

        if reversal.is_reversed(piece):  # v_j < 0: the forward piece on the mirrored face
            return reversal.reversed_piece(self, state, piece, assemble=assemble)
        c = self.cut
        state = _front_load(state)
        per_m = c.web_depth_m * c.mining_height_m * c.density_kg_per_m3 * c.recovery_rate  # Q̄/v_q [kg/m]
        res = front_piece(c, self.mech, state, direction=piece.direction, x_start_m=piece.x_start_m,
                          haulage_speed_m_per_s=piece.haulage_speed_m_per_s,
                          chain_speed_m_per_s=piece.chain_speed_m_per_s, duration_s=piece.duration_s,
                          rate_per_speed_kg_per_m=per_m, web_knots=() if piece.idle else piece.web_knots,
                          t0_s=piece.t0_s, with_history=assemble, tracking=self.tracking,
                          closure_override=self.closure_override)
        d = assemble_direction(res.history, self.mech, piece.chain_speed_m_per_s) if assemble else None
        return PieceOutcome(res.end_state, res.cut_kg, res.delivered_kg, np.zeros_like(res.cut_kg),
                            res.peak_load_kg_per_m, d)

    def mirror(self, state: FrontLoad) -> FrontLoad:
        """The load on the mirrored face x′ = L − x: front positions L − x and the states between them reversed.

        Notes
        -----
        Coal up to the head (M(L) > 0) becomes coal from the tail, where the kernel takes the state left of
        the first front as the tail state: a front at x′ = 0 with M = 0 on its left is put there (the
        inflow boundary condition of §3.1, M = 0 upstream of the tail), so the load recedes from the tail.
        """
        s = _front_load(state)
        L = float(self.cut.length_m)
        n, f = s.positions_m.shape
        k = s.count.astype(np.int64)[:, None]
        j = np.arange(f)[None, :]
        pos = np.take_along_axis(s.positions_m, np.clip(k - 1 - j, 0, max(f - 1, 0)), axis=1)
        pos = np.where(j < k, L - pos, 0.0)
        j2 = np.arange(f + 1)[None, :]
        val = np.take_along_axis(s.states_kg_per_m, np.clip(k - j2, 0, f), axis=1)
        val = np.where(j2 <= k, val, 0.0)
        count = s.count.astype(np.int64).copy()
        opened = val[:, 0] != 0.0  # coal at the inflow end: a front at 0 from the empty tail
        if opened.any():
            pos = np.concatenate([pos, np.zeros((n, 1))], axis=1)
            val = np.concatenate([val, np.zeros((n, 1))], axis=1)
            pos[opened] = np.concatenate([np.zeros((int(opened.sum()), 1)), pos[opened, :-1]], axis=1)
            val[opened] = np.concatenate([np.zeros((int(opened.sum()), 1)), val[opened, :-1]], axis=1)
            count[opened] += 1
        return FrontLoad(np.ascontiguousarray(pos), np.ascontiguousarray(val), count, L)

    def mirrored(self, mech: MechParams) -> "FrontTracking":
        """This provider on the mirrored face (mechanics ``mech``)."""
        return replace(self, mech=mech)

    @cached_property
    def loop_coefficients(self) -> np.ndarray | None:
        """The affine resistance model of ``mech`` (:func:`~scraperflow.coalflow._ft_assembly.loop_coefficients`)."""
        try:
            return _asm.cached_loop_coefficients(self.mech)
        except TypeError:  # a parameter set that does not hash
            return _asm.loop_coefficients(self.mech)

    def piece_totals(self, state: FrontLoad, piece):
        """:meth:`piece` with only the totals of the pass assembly (:func:`front_piece_totals`).

        Returns
        -------
        (PieceOutcome, DirectionTotals) or None
            The outcome without ``assembled``, and the totals; None when the resistance model is
            not affine (:attr:`loop_coefficients`) or the chain runs reversed (v_j < 0, the mirrored
            face): then :meth:`piece` assembles by numpy.
        """
        from scraperflow.coalflow import reversal
        from scraperflow.coalflow.path import PieceOutcome

        coef = self.loop_coefficients
        if coef is None or reversal.is_reversed(piece):
            return None
        c = self.cut
        per_m = c.web_depth_m * c.mining_height_m * c.density_kg_per_m3 * c.recovery_rate  # Q̄/v_q [kg/m]
        res, tot = front_piece_totals(c, self.mech, _front_load(state), coef, direction=piece.direction,
                                      x_start_m=piece.x_start_m, haulage_speed_m_per_s=piece.haulage_speed_m_per_s,
                                      chain_speed_m_per_s=piece.chain_speed_m_per_s, duration_s=piece.duration_s,
                                      rate_per_speed_kg_per_m=per_m, web_knots=() if piece.idle else piece.web_knots,
                                      t0_s=piece.t0_s, tracking=self.tracking, closure_override=self.closure_override)
        return PieceOutcome(res.end_state, res.cut_kg, res.delivered_kg, np.zeros_like(res.cut_kg),
                            res.peak_load_kg_per_m, None), tot


def _front_load(state) -> FrontLoad:
    if not isinstance(state, FrontLoad):
        raise TypeError(f"front tracking takes its load as a FrontLoad, got {type(state).__name__}")
    return state
