"""The dynamic provider of the pass assembly: one direction of a pass by finite volumes (§3.2).

Sets up the drum sources of a pass from the cutting parameters, runs
:func:`~scraperflow.coalflow.solver.simulate_flow` and, block by block as the solver goes,
computes the load integrals the resistance needs (∫M, ∫h², their partial sums up to the snake
bend, the head cell) as a :class:`~scraperflow.coalflow.history.LoadHistory` and hands it to the
pass assembly (trapezoid rule on the step ends). Energies and peaks accumulate at every step;
the series are kept decimated, so memory does not grow with the pass length. Every setting of
the scenario is honoured here (loss, pulsation, clearance, CFL number, scheme).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from scraperflow import cutting
from scraperflow.coalflow.grid import Grid
from scraperflow.coalflow.history import (LoadHistory, pass_end_time_s, slowest_coal_speed_m_per_s,
                                          steady_load_behind_shearer_kg_per_m, trapezoid_weights_s)
from scraperflow.coalflow.solver import FlowResult, simulate_flow, step_speed_m_per_s
from scraperflow.coalflow.source import pulsation_amplitude, shearer_sources
from scraperflow.errors import InfeasibleSpeedError
from scraperflow.mechanics import resistance as rz
from scraperflow.mechanics.tension import LoadIntegrals, Resistances, lateral_height_m
from scraperflow.params import CutParams, MechParams, TransportModel
from scraperflow.passmodel import DirectionPass, DirectionTotals, assemble_direction


#: At most this many nodes of each direction's time series are kept (uniformly decimated beyond);
#: energy, peaks and checks are accumulated at every step, so memory does not grow with the pass.
MAX_SERIES_NODES = 20000


class _StreamingAssembly:
    """Observer of the solver: assembles each block of steps as it is computed.

    The load integrals of a block go through the pass assembly at once (with the previous
    block's last node prepended, so the trapezoid rule runs on without a gap); the energy, the
    no-load energy and the peaks accumulate, and only every ``keep_every``-th node of the series
    is kept.
    """

    def __init__(self, p: MechParams, grid: Grid, direction: int, chain_speed_m_per_s: float,
                 shearer_x: Callable, bend: Callable, keep_every: int):
        self.p, self.grid, self.direction, self.v_j = p, grid, direction, chain_speed_m_per_s
        self.shearer_x, self.bend, self.keep_every = shearer_x, bend, keep_every
        self.prev: tuple | None = None
        self.seen = 0
        self.energy = self.no_load = 0.0
        self.peak = self.s_max = self.shift = -np.inf
        self.kept: list[tuple[DirectionPass, np.ndarray]] = []
        self.last: DirectionPass | None = None

    def __call__(self, t: np.ndarray, states: np.ndarray) -> None:
        dx = self.grid.dx_m
        h = lateral_height_m(self.p, states)
        h2 = h * h
        below = self.grid.centres_m[None, :] < self.bend(t)[0][:, None]
        cols = (states.sum(axis=1) * dx, h2.sum(axis=1) * dx, np.where(below, states, 0.0).sum(axis=1) * dx,
                np.where(below, h2, 0.0).sum(axis=1) * dx, states[:, -1].copy(), h[:, -1].copy())
        t = np.asarray(t, dtype=float)
        index = self.seen + np.arange(t.size)
        self.seen += t.size
        if self.prev is not None:
            t = np.concatenate([[self.prev[0]], t])
            cols = tuple(np.concatenate([[pv], c]) for pv, c in zip(self.prev[1], cols))
        self.prev = (t[-1], tuple(c[-1] for c in cols))
        tt = t[None, :]
        lo, hi = self.bend(tt)
        history = LoadHistory(direction=self.direction, t_s=tt, weights_s=trapezoid_weights_s(tt),
                              shearer_position_m=self.shearer_x(tt), bend_lo_m=lo, bend_hi_m=hi,
                              loads=LoadIntegrals(*(c[None, :] for c in cols)), end_time_s=np.array([t[-1]]))
        d = assemble_direction(history, self.p, [self.v_j])
        tot = d.totals
        self.energy += float(tot.energy_j[0])
        self.no_load += float(tot.no_load_energy_j[0])
        self.peak = max(self.peak, float(tot.peak_electrical_power_w[0]))
        self.s_max = max(self.s_max, float(tot.max_chain_tension_n[0]))
        self.shift = max(self.shift, float(tot.max_pretension_shift_n[0]))
        own = np.arange(t.size - index.size, t.size)  # the block's own nodes (not the prepended one)
        keep = own[index % self.keep_every == 0]
        self.kept.append((d, keep))
        self.last = d

    def result(self, end_time_s: float) -> DirectionPass:
        """The decimated series (the last node always kept) with the full-resolution totals."""
        parts = [(d, k) for d, k in self.kept if k.size]
        d_last = self.last
        if not parts or parts[-1][0] is not d_last or parts[-1][1][-1] != d_last.history.t_s.shape[1] - 1:
            parts.append((d_last, np.array([d_last.history.t_s.shape[1] - 1])))

        def cat(get):
            return np.concatenate([np.asarray(get(d))[0][k] for d, k in parts])[None, :]

        h = d_last.history
        history = LoadHistory(
            direction=h.direction, t_s=cat(lambda d: d.history.t_s), weights_s=None,
            shearer_position_m=cat(lambda d: d.history.shearer_position_m), bend_lo_m=cat(lambda d: d.history.bend_lo_m),
            bend_hi_m=cat(lambda d: d.history.bend_hi_m),
            loads=LoadIntegrals(*(cat(lambda d, f=f: getattr(d.history.loads, f)) for f in LoadIntegrals.__dataclass_fields__)),
            end_time_s=np.array([end_time_s]))
        res = Resistances(**{f: cat(lambda d, f=f: getattr(d.resistances, f)) for f in Resistances.__dataclass_fields__})
        totals = DirectionTotals(
            energy_j=np.array([self.energy]), no_load_energy_j=np.array([self.no_load]),
            peak_electrical_power_w=np.array([self.peak]), max_chain_tension_n=np.array([self.s_max]),
            max_pretension_shift_n=np.array([self.shift]), end_time_s=np.array([end_time_s]))
        return DirectionPass(history=history, resistances=res, electrical_power_w=cat(lambda d: d.electrical_power_w),
                             power_w=cat(lambda d: d.power_w), totals=totals)


def dynamic_pass(c: CutParams, p: MechParams, direction: int, haulage_speed_m_per_s: float,
                 chain_speed_m_per_s: float, drum_speed_r_per_s: float, mean_rate_kg_per_s: float,
                 progress: Callable[[float], None] | None = None) -> tuple[DirectionPass, FlowResult]:
    """One direction of a pass by finite volumes, assembled block by block as it is solved.

    Parameters
    ----------
    c, p : CutParams, MechParams
    direction : int
        σ = ±1.
    haulage_speed_m_per_s, chain_speed_m_per_s, drum_speed_r_per_s : float
        v_q [m/s], v_j [m/s], n [r/s].
    mean_rate_kg_per_s : float
        Q̄ [kg/s].
    progress : callable, optional
        Called with the completed fraction in [0, 1].

    Returns
    -------
    (DirectionPass, FlowResult)
        The assembled direction: energy, peaks and checks from every step (the trapezoid rule on
        the step ends), series kept at every step up to :data:`MAX_SERIES_NODES` nodes and
        uniformly decimated beyond; and the solver's result (frames, mass balance, transient peak).

    Raises
    ------
    InfeasibleSpeedError
        Cutting with the chain where the load behind the shearer grows without bound (ξ v_j ≤ v_q;
        flight spill: β v_j ≤ v_q once the flights spill), or a pulsation the time step cannot resolve.

    Notes
    -----
    The transport model of ``c`` decides the flux: v_c M with v_c = ξ v_j (constant ratio), or the
    flight-spill flux f(M) = v_j [M − (1 − β) G(M)] (§3.5), time step on v_j. The clearance run-out
    uses the slowest coal speed (ξ v_j or β v_j).
    """
    L = c.length_m
    v_q, v_j = haulage_speed_m_per_s, chain_speed_m_per_s
    spill = c.transport_model is TransportModel.FLIGHT_SPILL
    closure = c.flight_spill if spill else None
    v_slow = float(slowest_coal_speed_m_per_s(c, v_j))
    if direction == 1 and not np.isfinite(steady_load_behind_shearer_kg_per_m(c, mean_rate_kg_per_s, v_j, v_q, 1)):
        what = "β·v_j" if spill else "ξ·v_j"
        raise InfeasibleSpeedError(
            f"cutting with the chain needs coal speed {what} = {v_slow * 60:.2f} m/min > haulage speed "
            f"{v_q * 60:.2f} m/min; the load behind the shearer would grow without bound")
    v_arg = v_j if spill else v_slow  # simulate_flow takes v_j with a closure, v_c without
    v_step = step_speed_m_per_s(v_arg, closure)
    a1 = pulsation_amplitude(c.vane_heads, c.discharge_window_rad) if c.pulsation else 0.0
    f_p = float(cutting.pulsation_frequency_hz(c.vane_heads, drum_speed_r_per_s))
    grid = Grid.uniform(L, c.dx_m)
    if a1 > 0 and c.cfl * grid.dx_m / v_step > 1.0 / (8.0 * f_p):
        raise InfeasibleSpeedError(
            f"vane pulsation at {f_p:.2f} Hz needs a time step ≤ {1 / (8 * f_p):.4f} s; reduce numerics.grid_dx_m [m] "
            f"(now Δt = {c.cfl * grid.dx_m / v_step:.4f} s)")
    sources = shearer_sources(length_m=L, haulage_speed_m_per_s=v_q, direction=direction,
                              drum_spacing_m=c.drum_spacing_m, front_share=c.front_share,
                              rate_kg_per_s=mean_rate_kg_per_s, width_m=c.zone_width_m, pulsation_amplitude=a1,
                              pulsation_frequency_hz=f_p, pulsation_phase_rad=c.pulsation_phase_rad)
    x_s0 = 0.0 if direction == 1 else L

    def shearer_x(t):
        return np.clip(x_s0 + direction * v_q * np.asarray(t), 0.0, L)

    def bend(t):
        return rz.bend_section_m(shearer_x(t), direction=direction, snake_length_m=p.snake_length_m, length_m=L)

    t_end = float(pass_end_time_s(L, v_q, v_slow, grid.dx_m, c.clearance))
    steps = t_end / (c.cfl * grid.dx_m / v_step) + 2
    stream = _StreamingAssembly(p, grid, direction, v_j, shearer_x, bend,
                                keep_every=max(1, int(np.ceil(steps / MAX_SERIES_NODES))))
    flow = simulate_flow(grid, v_arg, sources, t_end, closure=closure, cfl=c.cfl, loss_per_m=c.loss_per_m,
                         scheme=c.scheme, frame_interval_s=c.output_interval_s, observer=stream, progress=progress)
    return stream.result(t_end), flow


@dataclass(frozen=True)
class PieceRun:
    """One finite-volume sub-piece of a row: the path piece, the solver's result and its assembly."""

    piece: object
    flow: FlowResult
    assembled: DirectionPass | None


class FiniteVolumes:
    """The reference :class:`~scraperflow.coalflow.path.LoadProvider`: finite volumes, every setting honoured.

    Each row of a :class:`~scraperflow.coalflow.path.Piece` runs on its own, cut where the shearer
    passes a web knot (ω linear in time within a sub-piece), through
    :func:`~scraperflow.coalflow.path.run_piece` (loss, pulsation, CFL number, scheme of ``cut``), and
    every step is assembled as it is solved (the streaming assembly of the dynamic pass, every node kept).

    Parameters
    ----------
    cut, mech : CutParams, MechParams
    observer : callable, optional
        ``observer(t_s, states)`` on every block of steps, path times (e.g. load-map frames).
    observer_for : callable, optional
        ``observer_for(path_piece)`` returns an observer ``(t_local_s, states)`` of that finite-volume
        sub-piece (or None): what a drive log samples (:func:`scraperflow.calibrate.drive.drive_path`).
    keep_detail : bool
        Return every sub-piece's solver result and series (:class:`PieceRun`) in the outcome's ``detail``.
    """

    name = "finite_volumes"

    def __init__(self, cut: CutParams, mech: MechParams, *, observer: Callable | None = None,
                 observer_for: Callable | None = None, keep_detail: bool = False):
        self.cut, self.mech = cut, mech
        self.grid = Grid.uniform(cut.length_m, cut.dx_m)
        self.observer, self.observer_for, self.keep_detail = observer, observer_for, keep_detail

    def empty(self, n: int) -> np.ndarray:
        return np.zeros((n, self.grid.n_cells))

    def mass_kg(self, state: np.ndarray) -> np.ndarray:
        return np.asarray(state).sum(axis=1) * self.grid.dx_m

    def profile(self, state: np.ndarray) -> np.ndarray:
        """M on the cells [kg/m], shape (n, cells)."""
        return np.asarray(state)

    def mirror(self, state: np.ndarray) -> np.ndarray:
        """M on the mirrored face x′ = L − x: the cells reversed (exact on the uniform grid)."""
        return np.ascontiguousarray(np.asarray(state, dtype=float)[:, ::-1])

    def mirrored(self, mech: MechParams) -> "FiniteVolumes":
        """This provider on the mirrored face (mechanics ``mech``); its observers still see the real face."""
        def flip(h):
            return None if h is None else (lambda t, states: h(t, np.asarray(states)[..., ::-1]))

        obs_for = None if self.observer_for is None else (lambda pc: flip(self.observer_for(pc)))
        return FiniteVolumes(self.cut, mech, observer=flip(self.observer), observer_for=obs_for,
                             keep_detail=self.keep_detail)

    def piece(self, state: np.ndarray, piece, *, assemble: bool = True):
        from scraperflow.coalflow.path import PieceOutcome, row_path_pieces, run_piece
        from scraperflow.coalflow import reversal

        if reversal.is_reversed(piece):  # v_j < 0: the forward piece on the mirrored face
            return reversal.reversed_piece(self, state, piece, assemble=assemble)
        c, p, grid, L = self.cut, self.mech, self.grid, self.cut.length_m
        n = piece.rows
        end = np.empty((n, grid.n_cells))
        cut_kg, out_kg, lost_kg, peak = (np.zeros(n) for _ in range(4))
        totals, detail = [], []
        for r in range(n):
            m = np.asarray(state[r], dtype=float)
            row_totals = []
            travel0 = 0.0 if piece.chain_travel_m is None else float(piece.chain_travel_m[r])
            for pc in row_path_pieces(piece, r):
                if pc.duration_s <= 0:
                    continue
                stream = None
                if assemble:
                    def shearer_x(t, pc=pc):
                        return pc.shearer_position_m(t, L)

                    def bend(t, pc=pc):
                        return rz.bend_section_m(pc.shearer_position_m(t, L), direction=pc.direction,
                                                 snake_length_m=p.snake_length_m, length_m=L)

                    stream = _StreamingAssembly(p, grid, pc.direction, pc.chain_speed_m_per_s, shearer_x, bend,
                                                keep_every=1)
                obs = self._observer(stream, pc.t0_s, None if self.observer_for is None else self.observer_for(pc))
                flow = run_piece(pc, c, grid, m, observer=obs, pulsation=c.pulsation,
                                 chain_travel_m=travel0 + pc.chain_speed_m_per_s * (pc.t0_s - float(piece.t0_s[r])))
                m = np.maximum(flow.final_kg_per_m, 0.0)  # round-off of the deposits can leave -1e-17
                cut_kg[r] += float(flow.inflow_kg[-1])
                out_kg[r] += float(flow.delivered_kg[-1])
                lost_kg[r] += float(flow.lost_kg[-1])
                peak[r] = max(peak[r], float(flow.peak_load_kg_per_m))
                d = stream.result(pc.duration_s) if assemble else None
                if assemble:
                    row_totals.append(d.totals)
                if self.keep_detail:
                    detail.append(PieceRun(pc, flow, d))
            if not row_totals and assemble:  # a zero-length piece: no energy, no peak
                z = np.zeros(1)
                row_totals.append(DirectionTotals(z, z, np.full(1, -np.inf), np.full(1, -np.inf), np.full(1, -np.inf),
                                                  piece.t0_s[r:r + 1] + piece.duration_s[r:r + 1]))
            if assemble:
                totals.append(DirectionTotals.chain(row_totals))
            end[r] = m
        assembled = None
        if assemble:
            tot = DirectionTotals.concatenate(totals, [np.array([r]) for r in range(n)], n)
            assembled = DirectionPass(history=None, resistances=None, electrical_power_w=None, power_w=None,
                                      totals=tot)
        return PieceOutcome(end, cut_kg, out_kg, lost_kg, peak, assembled, detail if self.keep_detail else None)

    def _observer(self, stream, t0_s: float, local=None):
        hooks = [h for h in (stream, local) if h is not None]
        if self.observer is None and len(hooks) <= 1:
            return hooks[0] if hooks else None
        outer = self.observer

        def obs(t, states):
            for h in hooks:
                h(t, states)
            if outer is not None:
                outer(np.asarray(t) + t0_s, states)
        return obs
