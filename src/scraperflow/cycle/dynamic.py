"""A cut cycle on the dynamic model: stages × schedule → path pieces → finite volumes → assembly (§14).

The stages (:mod:`scraperflow.cycle.stages`) and the chain-speed schedule
(:mod:`scraperflow.cycle.schedule`) are cut into :class:`~scraperflow.coalflow.path.PathPiece` s at
every stage boundary, every ω knot and every schedule breakpoint, so that within a piece the
shearer velocity, the chain speed and the drum speed are constant and ω is linear in time. The
shared path driver runs the finite volumes piece by piece with the load carried over, and every
piece goes through the one pass assembly (:func:`~scraperflow.passmodel.assemble_direction`, via
the dynamic provider's streaming observer) with its own v_j: resistance, tension, power, energy,
no-load energy, peaks. Idle pieces keep the shearer still and load nothing while the chain runs;
the snake bend follows the shearer with its last direction of travel. The checks of §6.4 are
built per stage from the same :mod:`scraperflow.checks` functions the pass uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from scraperflow import checks, cutting
from scraperflow.coalflow.dynamic import _StreamingAssembly
from scraperflow.coalflow.grid import Grid
from scraperflow.coalflow.path import PathPiece, run_piece
from scraperflow.cycle.schedule import ChainSchedule
from scraperflow.cycle.stages import Stage, StageKind, stage_start_times_s
from scraperflow.mechanics import resistance as rz
from scraperflow.params import CutParams, MechParams
from scraperflow.passmodel import Constraints, drum_capacity_kg_per_s
from scraperflow.units import J_PER_KWH, KG_PER_T

#: Breakpoints closer than this are merged [s].
_MERGE_S = 1e-9


@dataclass(frozen=True)
class CyclePiece:
    """A path piece of a cycle and the stage it belongs to."""

    stage_index: int
    piece: PathPiece


def cycle_pieces(stages: list[Stage], schedule: ChainSchedule, c: CutParams) -> list[CyclePiece]:
    """Cut a cycle into pieces of constant velocities with ω linear in time.

    Parameters
    ----------
    stages : list of Stage
    schedule : ChainSchedule
        Must span [0, T_cycle].
    c : CutParams

    Returns
    -------
    list of CyclePiece

    Notes
    -----
    Breakpoints: stage starts, the times the shearer passes a web knot, schedule breakpoints
    (merged within 1e-9 s). Idle pieces take σ of the last moving stage (of the first moving stage
    before any motion), so the snake bend stays behind the shearer as it was.
    """
    t_st = stage_start_times_s(stages)
    T = float(t_st[-1])
    sb = schedule.breakpoints_s
    if abs(sb[0]) > 1e-6 or abs(sb[-1] - T) > 1e-6 * max(T, 1.0):
        raise ValueError(f"schedule spans [{sb[0]:g}, {sb[-1]:g}] s, the cycle [0, {T:g}] s")
    moving = [s.direction for s in stages if s.kind is not StageKind.IDLE]
    sigma = moving[0] if moving else -1
    out: list[CyclePiece] = []
    for k, s in enumerate(stages):
        t0, t1 = float(t_st[k]), float(t_st[k + 1])
        if t1 - t0 <= 0:
            continue
        cuts = {t0, t1, *(float(x) for x in sb if t0 < x < t1)}
        if s.kind is not StageKind.IDLE:
            sigma = s.direction
            lo, hi = sorted((s.start_m, s.end_m))
            for x, _ in s.web_knots:
                if lo < x < hi:
                    cuts.add(t0 + abs(x - s.start_m) / s.haulage_speed_m_per_s)
        times = sorted(cuts)
        merged = [times[0]]
        for x in times[1:]:
            if x - merged[-1] > _MERGE_S:
                merged.append(x)
        merged[-1] = t1
        u = s.direction * s.haulage_speed_m_per_s if s.kind is not StageKind.IDLE else 0.0
        for a, b in zip(merged[:-1], merged[1:]):
            xa = s.start_m + u * (a - t0)
            xb = s.start_m + u * (b - t0)
            if s.kind is StageKind.IDLE:
                wa = wb = 0.0
            else:
                wa, wb = (float(w) for w in s.web_fraction(np.array([xa, xb])))
            v_j = float(schedule.speed_at(0.5 * (a + b)))
            out.append(CyclePiece(k, PathPiece(a, b, xa, u, v_j, sigma, wa, wb, s.drum_speed_r_per_s)))
    return out


@dataclass(frozen=True)
class StageResult:
    """One stage of a cycle (SI).

    Attributes
    ----------
    index : int
    stage : Stage
    t0_s, t1_s : float
        Start and end in the cycle [s].
    coal_cut_kg, delivered_kg, lost_kg : float
        Loaded by the drums, delivered at the head, lost (k_d) during the stage [kg].
    stored_start_kg, stored_end_kg : float
        ∫M dx at the start and end [kg].
    energy_j, no_load_energy_j : float
        W = ∫P dt over the stage, and the same with an empty conveyor [J].
    peak_electrical_power_w, max_chain_tension_n, max_pretension_shift_n : float
    peak_load_kg_per_m : float
        Largest M over the stage's cells and steps (the dynamic load, carry-over included) [kg/m].
    steady_load_kg_per_m : float
        Steady load behind the shearer at the stage's largest ω and smallest v_j [kg/m] (reported; g_cap
        uses the peak load, max over x and t of M in the stage, carried coal included).
    chain_speed_min_m_per_s, chain_speed_max_m_per_s : float
    max_drum_rate_kg_per_s, drum_capacity_kg_per_s : float
    constraints : Constraints
        g_cap, g_pow, g_ten, g_drum of §6.4 for the stage [-].
    """

    index: int
    stage: Stage
    t0_s: float
    t1_s: float
    coal_cut_kg: float
    delivered_kg: float
    lost_kg: float
    stored_start_kg: float
    stored_end_kg: float
    energy_j: float
    no_load_energy_j: float
    peak_electrical_power_w: float
    max_chain_tension_n: float
    max_pretension_shift_n: float
    peak_load_kg_per_m: float
    steady_load_kg_per_m: float
    chain_speed_min_m_per_s: float
    chain_speed_max_m_per_s: float
    max_drum_rate_kg_per_s: float
    drum_capacity_kg_per_s: float
    constraints: Constraints

    @property
    def duration_s(self) -> float:
        return self.t1_s - self.t0_s

    @property
    def energy_kwh(self) -> float:
        return self.energy_j / J_PER_KWH

    @property
    def specific_energy_kwh_per_t(self) -> float:
        """Stage energy per tonne cut in the stage [kWh/t] (NaN when nothing is cut)."""
        return self.energy_kwh / (self.coal_cut_kg / KG_PER_T) if self.coal_cut_kg > 0 else math.nan


@dataclass(frozen=True)
class CycleSeries:
    """Time series of one cycle at every solver step end (pieces concatenated; a time repeats
    where a piece ends and the next begins, so jumps of v_j show as steps).

    Attributes
    ----------
    t_s, stage_index, shearer_position_m, chain_speed_m_per_s, haulage_velocity_m_per_s, web_fraction
        [s], [-], [m], [m/s], signed u [m/s], ω [-].
    mass_on_conveyor_kg, delivered_flow_kg_per_s, inflow_cum_kg, delivered_cum_kg
        ∫M dx [kg], Q_out [kg/s], cumulative cut and delivered mass since the cycle start [kg].
    electrical_power_w, power_w, s_max_n, pretension_shift_n, total_resistance_n
    frames_t_s, frames_kg_per_m, x_m
        Load map M(x, t) sampled every ``frame_interval_s`` (and at the end) [s], [kg/m], cell centres [m].
    """

    t_s: np.ndarray
    stage_index: np.ndarray
    shearer_position_m: np.ndarray
    chain_speed_m_per_s: np.ndarray
    haulage_velocity_m_per_s: np.ndarray
    web_fraction: np.ndarray
    mass_on_conveyor_kg: np.ndarray
    delivered_flow_kg_per_s: np.ndarray
    inflow_cum_kg: np.ndarray
    delivered_cum_kg: np.ndarray
    electrical_power_w: np.ndarray
    power_w: np.ndarray
    s_max_n: np.ndarray
    pretension_shift_n: np.ndarray
    total_resistance_n: np.ndarray
    frames_t_s: np.ndarray
    frames_kg_per_m: np.ndarray
    x_m: np.ndarray


@dataclass(frozen=True)
class CycleRun:
    """One cycle run by :func:`run_cycle`."""

    stages: tuple[StageResult, ...]
    series: CycleSeries | None
    initial_kg_per_m: np.ndarray
    final_kg_per_m: np.ndarray
    pieces: int
    steps: int


class _Frames:
    """Observer: the load every ``interval`` of cycle time (the first state of the cycle included)."""

    def __init__(self, interval_s: float):
        self.interval = interval_s
        self.next = 0.0
        self.t: list[float] = []
        self.m: list[np.ndarray] = []
        self.t0 = 0.0

    def __call__(self, t_local, states):
        tg = np.asarray(t_local) + self.t0
        for k in range(tg.size):
            if tg[k] >= self.next - 1e-9:
                self.t.append(float(tg[k]))
                self.m.append(states[k].copy())
                self.next = (math.floor(tg[k] / self.interval + 1e-9) + 1) * self.interval


def _steady_and_drum(stage: Stage, piece: PathPiece, c: CutParams):
    """Steady load behind the shearer and the larger drum's rate for a piece [kg/m], [kg/s]."""
    if stage.kind is StageKind.IDLE or piece.velocity_m_per_s == 0.0:
        return 0.0, 0.0
    w = max(piece.web_fraction_start, piece.web_fraction_end)
    if w <= 0:
        return 0.0, 0.0
    rate = w * float(cutting.mean_cutting_rate_kg_per_s(abs(piece.velocity_m_per_s), c.web_depth_m, c.mining_height_m,
                                                        c.density_kg_per_m3, c.recovery_rate))
    q = float(c.closure.steady_load(rate, piece.chain_speed_m_per_s, abs(piece.velocity_m_per_s), piece.direction))
    return q, rate * max(c.front_share, 1.0 - c.front_share)


def run_cycle(stages: list[Stage], schedule: ChainSchedule, c: CutParams, p: MechParams,
              m0_kg_per_m: np.ndarray | None = None, *, assemble: bool = True,
              frame_interval_s: float | None = None, progress=None) -> CycleRun:
    """Run one cycle on the dynamic model from the load ``m0_kg_per_m``.

    Parameters
    ----------
    stages : list of Stage
    schedule : ChainSchedule
    c, p : CutParams, MechParams
    m0_kg_per_m : ndarray, optional
        M(x) at the cycle start [kg/m] (default: empty).
    assemble : bool
        Build power, energy and checks (False: the coal flow only, e.g. for a warm-up cycle).
    frame_interval_s : float, optional
        Load-map sampling interval (default ``c.output_interval_s``).
    progress : callable, optional
        Called with the completed fraction of the cycle time.

    Returns
    -------
    CycleRun
    """
    L = c.length_m
    grid = Grid.uniform(L, c.dx_m)
    pcs = cycle_pieces(stages, schedule, c)
    T = float(stage_start_times_s(stages)[-1])
    m = np.zeros(grid.n_cells) if m0_kg_per_m is None else np.asarray(m0_kg_per_m, dtype=float).copy()
    m_init = m.copy()
    frames = _Frames(frame_interval_s or c.output_interval_s) if assemble else None
    acc = {k: dict(cut=0.0, out=0.0, lost=0.0, e=0.0, e0=0.0, pk=-np.inf, smax=-np.inf, shift=-np.inf, load=0.0,
                   steady=0.0, vmin=np.inf, vmax=-np.inf, drum=0.0, start=None, end=None)
           for k in range(len(stages))}
    cols: dict[str, list[np.ndarray]] = {n: [] for n in CycleSeries.__dataclass_fields__
                                          if not n.startswith("frames") and n != "x_m"}
    cum_in = cum_out = 0.0
    steps = 0
    for cp in pcs:
        pc, k = cp.piece, cp.stage_index
        a = acc[k]
        if a["start"] is None:
            a["start"] = float(m.sum() * grid.dx_m)
        stream = None
        obs = None
        if assemble:
            def shearer_x(t, pc=pc):
                return pc.shearer_position_m(t, L)

            def bend(t, pc=pc):
                return rz.bend_section_m(pc.shearer_position_m(t, L), direction=pc.direction,
                                         snake_length_m=p.snake_length_m, length_m=L)

            stream = _StreamingAssembly(p, grid, pc.direction, pc.chain_speed_m_per_s, shearer_x, bend, keep_every=1)
            frames.t0 = pc.t0_s

            def obs(t, states, stream=stream):
                stream(t, states)
                frames(t, states)
        flow = run_piece(pc, c, grid, m, observer=obs, pulsation=c.pulsation)
        m = np.maximum(flow.final_kg_per_m, 0.0)
        steps += flow.t_s.size - 1
        a["cut"] += float(flow.inflow_kg[-1])
        a["out"] += float(flow.delivered_kg[-1])
        a["lost"] += float(flow.lost_kg[-1])
        a["load"] = max(a["load"], float(flow.peak_load_kg_per_m))
        q, drum = _steady_and_drum(stages[k], pc, c)
        a["steady"] = max(a["steady"], q)
        a["drum"] = max(a["drum"], drum)
        a["vmin"] = min(a["vmin"], pc.chain_speed_m_per_s)
        a["vmax"] = max(a["vmax"], pc.chain_speed_m_per_s)
        a["end"] = float(flow.mass_on_conveyor_kg[-1])
        if assemble:
            d = stream.result(pc.duration_s)
            a["e"] += stream.energy
            a["e0"] += stream.no_load
            a["pk"] = max(a["pk"], stream.peak)
            a["smax"] = max(a["smax"], stream.s_max)
            a["shift"] = max(a["shift"], stream.shift)
            tl = d.history.t_s[0]
            n = tl.size
            cols["t_s"].append(tl + pc.t0_s)
            cols["stage_index"].append(np.full(n, k))
            cols["shearer_position_m"].append(d.history.shearer_position_m[0])
            cols["chain_speed_m_per_s"].append(np.full(n, pc.chain_speed_m_per_s))
            cols["haulage_velocity_m_per_s"].append(np.full(n, pc.velocity_m_per_s))
            cols["web_fraction"].append(pc.web_fraction_at(tl))
            cols["mass_on_conveyor_kg"].append(flow.mass_on_conveyor_kg)
            cols["delivered_flow_kg_per_s"].append(flow.outflow_kg_per_s)
            cols["inflow_cum_kg"].append(cum_in + flow.inflow_kg)
            cols["delivered_cum_kg"].append(cum_out + flow.delivered_kg)
            cols["electrical_power_w"].append(d.electrical_power_w[0])
            cols["power_w"].append(d.power_w[0])
            cols["s_max_n"].append(np.asarray(d.resistances.s_max_n)[0])
            cols["pretension_shift_n"].append(np.broadcast_to(np.asarray(d.resistances.pretension_shift_n), (1, n))[0])
            cols["total_resistance_n"].append(np.asarray(d.resistances.total_n)[0])
        cum_in += float(flow.inflow_kg[-1])
        cum_out += float(flow.delivered_kg[-1])
        if progress is not None:
            progress(min(1.0, pc.t1_s / T))
    t_st = stage_start_times_s(stages)
    tension = dict(chain_count=p.chain_count, load_share_factor=p.chain_load_share_factor,
                   breaking_load_n=p.chain_breaking_load_n)
    results = []
    prev_end = float(m_init.sum() * grid.dx_m)
    for k, s in enumerate(stages):
        a = acc[k]
        if a["start"] is None:  # a stage of zero duration: the load passes through unchanged
            a["start"] = a["end"] = prev_end
            a["vmin"] = a["vmax"] = s.chain_speed_m_per_s
        prev_end = a["end"]
        drum_cap = float(drum_capacity_kg_per_s(c, s.drum_speed_r_per_s))
        cons = Constraints(
            # the peak load over the stage (carried coal included), as the fast cycle: one definition of g_cap
            g_cap=float(checks.g_capacity(a["load"], p.trough_capacity_kg_per_m)),
            g_pow=float(checks.g_power(a["pk"], spare_power_coefficient=p.spare_power_coefficient,
                                       drive_count=p.drive_count, drive_rated_power_w=p.drive_rated_power_w))
            if assemble else math.nan,
            g_ten=float(checks.g_tension(a["smax"], safety_factor_min=p.chain_safety_factor_min, **tension))
            if assemble else math.nan,
            g_drum=float(checks.g_drum(a["drum"], 1.0, drum_cap)))
        results.append(StageResult(
            index=k, stage=s, t0_s=float(t_st[k]), t1_s=float(t_st[k + 1]), coal_cut_kg=a["cut"],
            delivered_kg=a["out"], lost_kg=a["lost"], stored_start_kg=a["start"], stored_end_kg=a["end"],
            energy_j=a["e"], no_load_energy_j=a["e0"], peak_electrical_power_w=a["pk"] if assemble else math.nan,
            max_chain_tension_n=a["smax"] if assemble else math.nan,
            max_pretension_shift_n=a["shift"] if assemble else math.nan, peak_load_kg_per_m=a["load"],
            steady_load_kg_per_m=a["steady"], chain_speed_min_m_per_s=a["vmin"], chain_speed_max_m_per_s=a["vmax"],
            max_drum_rate_kg_per_s=a["drum"], drum_capacity_kg_per_s=drum_cap, constraints=cons))
    series = None
    if assemble:
        if not frames.t or frames.t[-1] < T - 1e-9:
            frames.t.append(T)
            frames.m.append(m.copy())
        series = CycleSeries(**{n: np.concatenate(v) for n, v in cols.items()},
                             frames_t_s=np.array(frames.t), frames_kg_per_m=np.array(frames.m), x_m=grid.centres_m)
    return CycleRun(stages=tuple(results), series=series, initial_kg_per_m=m_init, final_kg_per_m=m,
                    pieces=len(pcs), steps=steps)
