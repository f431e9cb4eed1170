"""The shearer path driver: the finite volumes run piece by piece along a piecewise-linear path.

A path (a logged shearer track, docs/calibration.md, or the stages of a cut cycle, §14) is a
sequence of :class:`PathPiece` s, each with a constant shearer velocity, chain speed and drum
speed, and a web fraction ω linear in time. Each piece runs
:func:`~scraperflow.coalflow.solver.simulate_flow` (unchanged) with the two drums as
:class:`~scraperflow.coalflow.source.DrumSource` s, and the load M(x) at the end of one piece is
the initial load of the next (``m0_kg_per_m``). Callers observe the steps of each piece (the
calibration collects load integrals, the cycle assembles power and energy).

Exactness. The mass loaded per step is exact (``DrumSource.mass_kg`` integrates the linear ω(t)
and the pulsation). The deposit weights inside a step are those of the solver for a rate
constant over the step, as for the vane pulsation: with ω changing by r1 Δt ≈ 2 × 10⁻⁴ per step on
the snake, the coal of a step is placed among its one or two cells to that relative order.
A piece whose duration is a whole number of steps Δt = C Δx/(ξ v_j) is solved exactly at C = 1;
otherwise its last step is shortened (the cell-average deposit of §3.2). The transport model of
``CutParams`` decides the flux (:func:`flow_arguments`); flight spill needs finite volumes that take
a closure and is refused by name otherwise.
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass, replace
from typing import Callable, Protocol, runtime_checkable

import numpy as np

from scraperflow import cutting
from scraperflow.coalflow.grid import Grid
from scraperflow.coalflow.solver import FlowResult, Observer, simulate_flow
from scraperflow.coalflow.source import DrumSource, pulsation_amplitude
from scraperflow.errors import InfeasibleSpeedError, UnsupportedSettingError
from scraperflow.params import CutParams, MechParams, SpillDispersion, TransportModel


@dataclass(frozen=True)
class PathPiece:
    """One piece of the shearer path with constant velocities.

    Attributes
    ----------
    t0_s, t1_s : float
        Start and end time [s].
    x0_m : float
        Shearer position at t0 [m].
    velocity_m_per_s : float
        Signed shearer velocity u [m/s] (> 0 toward the head; 0 stopped).
    chain_speed_m_per_s : float
        v_j [m/s] > 0.
    direction : int
        σ = ±1 for the drum order and the snake bend (the last direction of travel when stopped).
    web_fraction_start, web_fraction_end : float
        ω at t0 and t1 [-] (linear in between; default 1: a full web, the cutting rate of §2.1).
    drum_speed_r_per_s : float
        n [r/s] (used by the vane pulsation only; NaN when unknown).
    """

    t0_s: float
    t1_s: float
    x0_m: float
    velocity_m_per_s: float
    chain_speed_m_per_s: float
    direction: int
    web_fraction_start: float = 1.0
    web_fraction_end: float = 1.0
    drum_speed_r_per_s: float = math.nan

    @property
    def duration_s(self) -> float:
        """t1 − t0 [s]."""
        return self.t1_s - self.t0_s

    def shearer_position_m(self, t_local_s, length_m: float):
        """x_s(t0 + τ) = clip(x0 + u τ, 0, L) [m] at local times τ."""
        return np.clip(self.x0_m + self.velocity_m_per_s * np.asarray(t_local_s, dtype=float), 0.0, length_m)

    def web_fraction_at(self, t_local_s):
        """ω(t0 + τ) [-], linear over the piece."""
        tau = np.asarray(t_local_s, dtype=float)
        d = self.duration_s
        return self.web_fraction_start + (self.web_fraction_end - self.web_fraction_start) * (tau / d if d > 0 else 0.0)


#: Whether the finite volumes take a flux closure (the flight-spill solver, §3.5): then they are
#: called with the chain speed and ``closure=``; without it only the constant ratio can run.
SOLVER_TAKES_CLOSURE = "closure" in inspect.signature(simulate_flow).parameters


def flow_arguments(c: CutParams, chain_speed_m_per_s: float) -> tuple[float, dict, float]:
    """How to call the finite volumes for the transport model of ``c``.

    Returns
    -------
    (speed [m/s], keyword arguments, step speed [m/s])
        Constant ratio: v_c = ξ v_j, no closure, Δt from v_c. Flight spill: v_j with
        ``closure=c.flight_spill``, Δt from v_j (the fastest characteristic, §3.5).

    Raises
    ------
    UnsupportedSettingError
        Flight spill with finite volumes that do not take a closure (refused by name, never run as
        constant ratio).
    """
    v_j = float(chain_speed_m_per_s)
    if c.transport_model is TransportModel.CONSTANT_RATIO:
        v_c = c.coal_velocity_ratio * v_j
        return v_c, {}, v_c
    if not SOLVER_TAKES_CLOSURE:
        raise UnsupportedSettingError(
            "coal.transport_model", f"these finite volumes solve the constant ratio only; {c.transport_model.value!r} "
            f"needs the flight-spill solver (set coal.transport_model = \"constant_ratio\")")
    return v_j, {"closure": c.flight_spill}, v_j


def piece_sources(piece: PathPiece, c: CutParams, *, pulsation: bool = False) -> tuple[DrumSource, DrumSource]:
    """The front and rear drums of a piece, in the piece's local time τ = t − t0.

    Notes
    -----
    x_d = x0 + σ s_d L_sh/2 + u τ (s_front = +1: ahead in the direction of travel), clipped and
    parked at the face ends by the solver; Q_d(τ) = w_d ρ H_w B_h c |u| ω(τ) (§2.1, §14) on
    [0, t1 − t0]. With ``pulsation`` the rate carries the vane pulsation of §2.2 at the piece's
    drum speed, with the phase continued from the path start (φ0 + 2π f_p t0).
    """
    rate = float(cutting.mean_cutting_rate_kg_per_s(abs(piece.velocity_m_per_s), c.web_depth_m, c.mining_height_m,
                                                    c.density_kg_per_m3, c.recovery_rate))
    d = piece.duration_s
    r0 = float(piece.web_fraction_start)
    r1 = (piece.web_fraction_end - piece.web_fraction_start) / d if d > 0 else 0.0
    s = piece.direction
    extra = {}
    if pulsation:
        f_p = float(cutting.pulsation_frequency_hz(c.vane_heads, piece.drum_speed_r_per_s))
        a1 = pulsation_amplitude(c.vane_heads, c.discharge_window_rad)
        extra = dict(pulsation_amplitude=a1, pulsation_frequency_hz=f_p,
                     pulsation_phase_rad=c.pulsation_phase_rad + 2.0 * math.pi * f_p * piece.t0_s)
    common = dict(velocity_m_per_s=piece.velocity_m_per_s, width_m=c.zone_width_m, t_end_s=d,
                  rate_factor_start=r0, rate_factor_slope_per_s=r1, **extra)
    return (DrumSource(start_m=piece.x0_m + s * c.drum_spacing_m / 2, rate_kg_per_s=c.front_share * rate, **common),
            DrumSource(start_m=piece.x0_m - s * c.drum_spacing_m / 2, rate_kg_per_s=(1 - c.front_share) * rate,
                       **common))


def run_piece(piece: PathPiece, c: CutParams, grid: Grid, m0_kg_per_m: np.ndarray, *,
              observer: Observer | None = None, pulsation: bool = False,
              frame_interval_s: float | None = None, chain_travel_m: float = 0.0) -> FlowResult:
    """Run the finite volumes over one piece from the load ``m0_kg_per_m``.

    Parameters
    ----------
    piece : PathPiece
    c : CutParams
    grid : Grid
    m0_kg_per_m : ndarray
        M(x, t0) [kg/m], one value per cell.
    observer : callable, optional
        ``observer(t_local_s, states)`` per block of steps (local times from 0).
    pulsation : bool
        Resolve the vane pulsation (needs Δt ≤ 1/(8 f_p)).
    frame_interval_s : float, optional
        Load-map frames of the solver.
    chain_travel_m : float
        Chain travel since the start of the path [m]: the flight compartments of
        ``coal.spill_dispersion = "compartment"`` continue from where the previous piece left them
        (their origin moves with the chain).

    Returns
    -------
    FlowResult
        In the piece's local time.

    Raises
    ------
    InfeasibleSpeedError
        A chain speed that is not finite and > 0, or a pulsation the step cannot resolve.
    """
    v_j = piece.chain_speed_m_per_s
    if not (math.isfinite(v_j) and v_j > 0):
        raise InfeasibleSpeedError(f"chain_speed_m_per_min [m/min] must be > 0 (at t = {piece.t0_s:.1f} s); a "
                                   f"reversed chain (v_j < 0) runs as a Piece on a LoadProvider (coalflow.reversal)")
    speed, closure, v_step = flow_arguments(c, v_j)
    cl = closure.get("closure")
    if cl is not None and chain_travel_m and getattr(cl, "dispersion", None) is SpillDispersion.COMPARTMENT:
        closure = {"closure": replace(cl, flight_origin_m=(cl.flight_origin_m + chain_travel_m) % cl.flight_pitch_m)}
    sources = piece_sources(piece, c, pulsation=pulsation)
    if pulsation and sources[0].pulsation_amplitude > 0:
        f_p = sources[0].pulsation_frequency_hz
        if c.cfl * grid.dx_m / v_step > 1.0 / (8.0 * f_p):
            raise InfeasibleSpeedError(
                f"vane pulsation at {f_p:.2f} Hz needs a time step ≤ {1 / (8 * f_p):.4f} s; reduce numerics.grid_dx_m "
                f"[m] (now Δt = {c.cfl * grid.dx_m / v_step:.4f} s at v_j = {60 * v_j:.1f} m/min)")
    return simulate_flow(grid, speed, sources, piece.duration_s, cfl=c.cfl, loss_per_m=c.loss_per_m, scheme=c.scheme,
                         m0_kg_per_m=m0_kg_per_m, observer=observer, frame_interval_s=frame_interval_s, **closure)


def drive_pieces(pieces: list[PathPiece], c: CutParams, grid: Grid, m0_kg_per_m: np.ndarray | None = None, *,
                 observer_for: Callable[[int, PathPiece], Observer | None] | None = None,
                 pulsation: bool = False) -> tuple[np.ndarray, list[FlowResult]]:
    """Run consecutive pieces, the final load of each the initial load of the next.

    Parameters
    ----------
    pieces : list of PathPiece
        Consecutive pieces; pieces of zero duration are skipped.
    c, grid : CutParams, Grid
    m0_kg_per_m : ndarray, optional
        M(x) at the start [kg/m] (default empty).
    observer_for : callable, optional
        ``observer_for(k, piece)`` returns the observer of piece k (or None).
    pulsation : bool

    Returns
    -------
    (final load [kg/m], list of FlowResult, one per piece run)
    """
    m = np.zeros(grid.n_cells) if m0_kg_per_m is None else np.asarray(m0_kg_per_m, dtype=float)
    flows = []
    travel = 0.0  # chain travel since the path start [m] (the compartment phase)
    for k, pc in enumerate(pieces):
        if pc.duration_s <= 0:
            continue
        obs = observer_for(k, pc) if observer_for is not None else None
        flow = run_piece(pc, c, grid, m, observer=obs, pulsation=pulsation, chain_travel_m=travel)
        travel += pc.chain_speed_m_per_s * pc.duration_s
        m = np.maximum(flow.final_kg_per_m, 0.0)  # round-off of the deposits can leave -1e-17
        flows.append(flow)
    return m, flows


# ---- the one path model: pieces for n candidates, and the providers that solve them -------------------


@dataclass(frozen=True)
class Piece:
    """One piece of a shearer path for n candidates: constant speeds, ω(x_s) from knots.

    A pass is one piece from an empty conveyor (plus the clearance run-out, :func:`pass_pieces`);
    a cycle is its stages' pieces with the load carried over (:mod:`scraperflow.cycle.evaluate`);
    a drive log is the pieces of the logged path. Every provider (:class:`LoadProvider`) takes it.

    Attributes
    ----------
    direction : int
        σ = ±1, common to the rows: drum order and snake bend (the last direction of travel when idle).
    x_start_m, haulage_speed_m_per_s, chain_speed_m_per_s, duration_s, t0_s : ndarray, shape (n,)
        Shearer position at the start [m], v_q ≥ 0 [m/s] (0 in every row: idle), v_j ≠ 0 [m/s] with one
        sign for all rows (v_j < 0: a reversed chain, the loaded strand running toward the tail, solved
        by the providers as the mirrored forward piece, :mod:`scraperflow.coalflow.reversal`),
        duration [s] and start time [s] (the time origin of the piece's history).
    web_knots : tuple of (x [m], ω [-])
        ω(x_s), linear between knots and constant beyond them (geometry, common to the rows);
        empty: the drums load nothing.
    drum_speed_r_per_s : ndarray, shape (n,)
        n [r/s] (the vane pulsation of the finite volumes; NaN when unknown).
    chain_travel_m : ndarray, shape (n,), optional
        Chain travel since the start of the path, ∫|v_j| dt [m] (increasing through a reversal; the
        flight-compartment phase of the finite volumes with ``coal.spill_dispersion = "compartment"``;
        default 0).
    """

    direction: int
    x_start_m: np.ndarray
    haulage_speed_m_per_s: np.ndarray
    chain_speed_m_per_s: np.ndarray
    duration_s: np.ndarray
    t0_s: np.ndarray
    web_knots: tuple = ()
    drum_speed_r_per_s: np.ndarray | None = None
    chain_travel_m: np.ndarray | None = None

    @classmethod
    def of(cls, direction: int, x_start_m, haulage_speed_m_per_s, chain_speed_m_per_s, duration_s, t0_s=0.0,
           web_knots=(), drum_speed_r_per_s=None) -> "Piece":
        """Broadcast scalars and arrays to a common row count (float64, contiguous)."""
        cols = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, dtype=float)) for a in (
            x_start_m, haulage_speed_m_per_s, chain_speed_m_per_s, duration_s, t0_s,
            np.nan if drum_speed_r_per_s is None else drum_speed_r_per_s)))
        x0, vq, vj, d, t0, nd = (np.ascontiguousarray(a, dtype=float).ravel() for a in cols)
        return cls(int(direction), x0, vq, vj, d, t0, tuple(web_knots), nd)

    @property
    def rows(self) -> int:
        return int(self.chain_speed_m_per_s.size)

    @property
    def idle(self) -> bool:
        """No row moves the shearer."""
        return not bool(np.any(self.haulage_speed_m_per_s > 0))

    def take(self, rows) -> "Piece":
        """The piece for a subset of the rows."""
        return Piece(self.direction, self.x_start_m[rows], self.haulage_speed_m_per_s[rows],
                     self.chain_speed_m_per_s[rows], self.duration_s[rows], self.t0_s[rows], self.web_knots,
                     None if self.drum_speed_r_per_s is None else self.drum_speed_r_per_s[rows],
                     None if self.chain_travel_m is None else self.chain_travel_m[rows])

    def web_fraction(self, shearer_position_m):
        """ω(x_s) [-] from the knots (0 without knots)."""
        if not self.web_knots:
            return np.zeros_like(np.asarray(shearer_position_m, dtype=float))
        k = sorted(self.web_knots)
        return np.interp(shearer_position_m, [a for a, _ in k], [b for _, b in k])


@dataclass(frozen=True)
class PieceOutcome:
    """What a provider returns for one piece and n candidates (SI; arrays of shape (n,)).

    Attributes
    ----------
    end_state : object
        The load at the end, in the provider's own representation (the start of the next piece).
    cut_kg, delivered_kg, lost_kg : ndarray
        Loaded by the drums, delivered at the head, and lost during the piece [kg]. Lost: the k_d loss
        plus the coal carried past the tail by a reversed chain (there is no discharge at the tail;
        never counted as delivered), so cut = delivered + Δ(on conveyor) + lost.
    peak_load_kg_per_m : ndarray
        The largest load outside the loading zones of the drums cutting at the time, max over t of the
        piece (its start load included) and x outside the zones [kg/m]: the load g_cap checks in every
        command (docs/model.md §6.4); 0 when every loaded point lay inside a zone.
    assembled : DirectionPass or None
        The pass assembly of the piece (resistance, tension, power, energy; its ``totals``), or
        None when only the coal flow was asked for.
        A reversed piece: that of the mirrored face (x′ = L − x, σ′ = −σ), whose totals do not depend
        on the frame.
    detail : object, optional
        Provider-specific detail (the finite volumes: the solver results and series of each sub-piece;
        a reversed piece: those of the mirrored face).
    past_tail_kg : ndarray, optional
        The part of ``lost_kg`` a reversed chain carried past the tail [kg] (0 for a forward piece;
        default zeros).
    """

    end_state: object
    cut_kg: np.ndarray
    delivered_kg: np.ndarray
    lost_kg: np.ndarray
    peak_load_kg_per_m: np.ndarray
    assembled: object | None
    detail: object | None = None
    past_tail_kg: np.ndarray | None = None

    def __post_init__(self):
        if self.past_tail_kg is None:
            object.__setattr__(self, "past_tail_kg", np.zeros_like(np.asarray(self.cut_kg, dtype=float)))


@runtime_checkable
class LoadProvider(Protocol):
    """Solves the coal flow of a :class:`Piece` and hands it to the one pass assembly.

    Two implementations: the finite volumes, the reference that honours every setting
    (:class:`scraperflow.coalflow.dynamic.FiniteVolumes`), and front tracking, the fast one
    (:class:`scraperflow.coalflow.front_tracking.FrontTracking`). Both take the transport closure
    of the same ``CutParams``.
    """

    name: str

    def empty(self, n: int) -> object:
        """An empty conveyor for n candidates."""

    def mass_kg(self, state) -> np.ndarray:
        """∫M dx of each row [kg]."""

    def piece(self, state, piece: Piece, *, assemble: bool = True) -> PieceOutcome:
        """Solve one piece from ``state`` (v_j < 0 in every row: the mirror rule of :mod:`.reversal`)."""

    def profile(self, state) -> np.ndarray:
        """M at the cell centres of the scenario's grid [kg/m], shape (n, cells)."""

    def mirror(self, state) -> object:
        """The load on the mirrored face, M′(x′) = M(L − x′), in the provider's own representation."""

    def mirrored(self, mech: MechParams) -> "LoadProvider":
        """The same provider on the mirrored face: mechanics ``mech``, observers seeing the real face."""


def pass_pieces(c: CutParams, direction: int, haulage_speed_m_per_s, chain_speed_m_per_s,
                drum_speed_r_per_s=None) -> list[Piece]:
    """A shearer pass as a path: one piece from the face end, plus the clearance run-out.

    Notes
    -----
    x_s(t) = x_s0 + σ v_q t, x_s0 = 0 (σ = +1) or L (σ = −1), ω = 1 over the face, T_pass = L/v_q
    (§4.9). With ``numerics.clearance`` the chain runs on with the shearer parked at the end and
    nothing loaded until the slowest coal, laid at most L from the head, has left: (L + 2Δx)/v_slow
    (:func:`~scraperflow.coalflow.history.pass_end_time_s`; the margin of two cells is the finite
    volumes' loading kernel, and adds only no-load energy).
    """
    from scraperflow.coalflow.history import slowest_coal_speed_m_per_s

    L = float(c.length_m)
    vq = np.asarray(haulage_speed_m_per_s, dtype=float)
    vj = np.asarray(chain_speed_m_per_s, dtype=float)
    t_pass = L / vq
    x0 = 0.0 if direction == 1 else L
    out = [Piece.of(direction, x0, vq, vj, t_pass, 0.0, ((0.0, 1.0), (L, 1.0)), drum_speed_r_per_s)]
    if c.clearance:
        dx = Grid.uniform(L, c.dx_m).dx_m
        run_out = (L + 2.0 * dx) / slowest_coal_speed_m_per_s(c, vj)
        out.append(replace(Piece.of(direction, L - x0, 0.0 * vq, vj, run_out, t_pass, (), drum_speed_r_per_s),
                           chain_travel_m=np.atleast_1d(vj * t_pass).astype(float)))
    return out


#: Cut times closer than this are merged [s].
_MERGE_S = 1e-9


def row_path_pieces(piece: Piece, row: int) -> list[PathPiece]:
    """One row of a :class:`Piece` as :class:`PathPiece` s with ω linear in time (cut where the shearer
    passes a web knot), what the finite volumes take."""
    t0 = float(piece.t0_s[row])
    d = float(piece.duration_s[row])
    vq = float(piece.haulage_speed_m_per_s[row])
    x0 = float(piece.x_start_m[row])
    vj = float(piece.chain_speed_m_per_s[row])
    nd = math.nan if piece.drum_speed_r_per_s is None else float(piece.drum_speed_r_per_s[row])
    u = piece.direction * vq
    cuts = {0.0, d}
    if vq > 0:
        x1 = x0 + u * d
        lo, hi = sorted((x0, x1))
        cuts |= {abs(x - x0) / vq for x, _ in piece.web_knots if lo < x < hi}
    times = sorted(cuts)
    merged = [times[0]]
    for x in times[1:]:
        if x - merged[-1] > _MERGE_S:
            merged.append(x)
    merged[-1] = d
    out = []
    for a, b in zip(merged[:-1], merged[1:]):
        xa, xb = x0 + u * a, x0 + u * b
        wa, wb = (0.0, 0.0) if vq == 0 else (float(w) for w in piece.web_fraction(np.array([xa, xb])))
        out.append(PathPiece(t0 + a, t0 + b, xa, u, vj, piece.direction, wa, wb, nd))
    return out
