"""A cut cycle on the finite volumes with its series: the reference run of ``scraperflow cycle`` (§14).

The cycle is evaluated by the one cycle evaluator (:func:`scraperflow.cycle.evaluate.evaluate_stages`)
with the reference provider, the finite volumes (:class:`scraperflow.coalflow.dynamic.FiniteVolumes`:
every setting honoured: loss, pulsation, CFL number, scheme), and the one periodic loop. This module
only collects what a single candidate's run shows on top of the totals: the time series at every
solver step end (pieces concatenated), the load map every ``frame_interval_s``, and the per-stage
results as scalars (:class:`StageResult`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, fields

import numpy as np

from scraperflow.coalflow.dynamic import FiniteVolumes
from scraperflow.cycle.evaluate import CycleSummary, evaluate_stages, schedule_speeds
from scraperflow.cycle.schedule import ChainSchedule
from scraperflow.cycle.stages import Stage, stage_start_times_s
from scraperflow.params import CutParams, MechParams
from scraperflow.passmodel import Constraints
from scraperflow.units import J_PER_KWH, KG_PER_T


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
        Largest M over the stage's steps and the cells outside the loading zones (carry-over included)
        [kg/m]: the load g_cap checks (docs/model.md §6.4).
    steady_load_kg_per_m : float
        Steady load behind the shearer at the stage's largest ω and smallest v_j [kg/m] (reported).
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
    """One cycle run by :func:`run_cycle` (the measured cycle).

    Attributes
    ----------
    stages : tuple of StageResult
    series : CycleSeries or None
        None when run without assembly.
    initial_kg_per_m, final_kg_per_m : ndarray
        M on the cells at the start and the end of the measured cycle [kg/m].
    pieces, steps : int
        Finite-volume sub-pieces and solver steps of the measured cycle.
    warmup_cycles : int
        Cycles run before the measured one.
    periodic_residual_rel : float
        max |M_end − M_start| / max M_start of the measured cycle (NaN without warm-up).
    runtime_s, warmup_runtime_s : float
        Wall time of the measured cycle and of everything before it [s].
    summary : CycleSummary
        The evaluator's totals (one row).
    """

    stages: tuple[StageResult, ...]
    series: CycleSeries | None
    initial_kg_per_m: np.ndarray
    final_kg_per_m: np.ndarray
    pieces: int
    steps: int
    warmup_cycles: int
    periodic_residual_rel: float
    runtime_s: float
    warmup_runtime_s: float
    summary: CycleSummary


class _Collector:
    """Sees every piece of one measured run: the series at every solver step end and the load-map frames."""

    def __init__(self, start_state, interval_s: float, assemble: bool):
        self.initial = np.asarray(start_state)[0].copy()
        self.interval, self.assemble = interval_s, assemble
        self.cols: dict[str, list[np.ndarray]] = {f.name: [] for f in fields(CycleSeries)
                                                  if not f.name.startswith("frames") and f.name != "x_m"}
        self.frames_t: list[float] = []
        self.frames_m: list[np.ndarray] = []
        self.next_frame = 0.0
        self.cum_in = self.cum_out = 0.0
        self.pieces = self.steps = 0
        self.final = self.initial
        self.t_started = time.perf_counter()

    def frame(self, t_s, states) -> None:
        """The load every ``interval`` of cycle time (the first state of the cycle included)."""
        for k in range(np.size(t_s)):
            t = float(np.asarray(t_s)[k])
            if t >= self.next_frame - 1e-9:
                self.frames_t.append(t)
                self.frames_m.append(states[k].copy())
                self.next_frame = (math.floor(t / self.interval + 1e-9) + 1) * self.interval

    def __call__(self, k: int, piece, outcome) -> None:
        self.final = np.asarray(outcome.end_state)[0].copy()
        for run in outcome.detail:
            pc, flow, d = run.piece, run.flow, run.assembled
            self.pieces += 1
            self.steps += flow.t_s.size - 1
            if self.assemble:
                tl = d.history.t_s[0]
                n = tl.size
                c = self.cols
                c["t_s"].append(tl + pc.t0_s)
                c["stage_index"].append(np.full(n, k))
                c["shearer_position_m"].append(d.history.shearer_position_m[0])
                c["chain_speed_m_per_s"].append(np.full(n, pc.chain_speed_m_per_s))
                c["haulage_velocity_m_per_s"].append(np.full(n, pc.velocity_m_per_s))
                c["web_fraction"].append(pc.web_fraction_at(tl))
                c["mass_on_conveyor_kg"].append(flow.mass_on_conveyor_kg)
                c["delivered_flow_kg_per_s"].append(flow.outflow_kg_per_s)
                c["inflow_cum_kg"].append(self.cum_in + flow.inflow_kg)
                c["delivered_cum_kg"].append(self.cum_out + flow.delivered_kg)
                c["electrical_power_w"].append(d.electrical_power_w[0])
                c["power_w"].append(d.power_w[0])
                c["s_max_n"].append(np.asarray(d.resistances.s_max_n)[0])
                c["pretension_shift_n"].append(np.broadcast_to(np.asarray(d.resistances.pretension_shift_n),
                                                               (1, n))[0])
                c["total_resistance_n"].append(np.asarray(d.resistances.total_n)[0])
            self.cum_in += float(flow.inflow_kg[-1])
            self.cum_out += float(flow.delivered_kg[-1])


def run_cycle(stages: list[Stage], schedule: ChainSchedule, c: CutParams, p: MechParams,
              m0_kg_per_m: np.ndarray | None = None, *, assemble: bool = True, warmup: bool = False,
              periodic_tol: float = 1e-9, max_warmups: int = 5, frame_interval_s: float | None = None,
              progress=None) -> CycleRun:
    """Run one cycle on the finite volumes (one candidate), with its series.

    Parameters
    ----------
    stages : list of Stage
    schedule : ChainSchedule
    c, p : CutParams, MechParams
    m0_kg_per_m : ndarray, optional
        M(x) at the cycle start [kg/m] (default: empty); without ``warmup``.
    assemble : bool
        Build power, energy, checks and the series (False: the coal flow only).
    warmup : bool
        Measure the cycle in its periodic state (the evaluator's one periodic loop: a warm-up from
        empty, then repeated while max |M_end − M_start|/max M_start > ``periodic_tol``, at most
        ``max_warmups`` cycles before the measured one).
    frame_interval_s : float, optional
        Load-map sampling interval (default ``c.output_interval_s``).
    progress : callable, optional
        Called with the completed fraction of the measured cycle's time.

    Returns
    -------
    CycleRun
    """
    if warmup and m0_kg_per_m is not None:
        raise ValueError("a cycle with warm-up starts from empty; pass m0_kg_per_m only without warmup")
    T = float(stage_start_times_s(stages)[-1])
    interval = frame_interval_s or c.output_interval_s
    runs: list[_Collector] = []
    t_begin = time.perf_counter()

    def frames(t_s, states):
        if runs:
            runs[-1].frame(t_s, states)

    fv = FiniteVolumes(c, p, observer=frames if assemble else None, keep_detail=True)

    def on_run(start_state):
        runs.append(_Collector(start_state, interval, assemble))
        col = runs[-1]

        def see(k, piece, outcome):
            col(k, piece, outcome)
            if progress is not None:
                progress(min(1.0, float(piece.t0_s[0] + piece.duration_s[0]) / T))
        return see

    initial = None if m0_kg_per_m is None else np.asarray(m0_kg_per_m, dtype=float)[None, :].copy()
    summary = evaluate_stages(c, p, stages, schedule_speeds(stages, schedule), provider=fv, warmup=warmup,
                              initial=initial, periodic_tol=periodic_tol, max_warmups=max_warmups,
                              assemble=assemble, on_run=on_run)
    col = runs[-1]
    runtime = time.perf_counter() - col.t_started
    series = None
    if assemble:
        if not col.frames_t or col.frames_t[-1] < T - 1e-9:
            col.frames_t.append(T)
            col.frames_m.append(col.final.copy())
        series = CycleSeries(**{n: np.concatenate(v) for n, v in col.cols.items()},
                             frames_t_s=np.array(col.frames_t), frames_kg_per_m=np.array(col.frames_m),
                             x_m=fv.grid.centres_m)
    t_st = stage_start_times_s(stages)
    results = tuple(_stage_result(k, s, summary.stages[k], float(t_st[k]), float(t_st[k + 1]))
                    for k, s in enumerate(stages))
    resid = float(summary.periodic_residual_rel[0])
    return CycleRun(stages=results, series=series, initial_kg_per_m=col.initial, final_kg_per_m=col.final,
                    pieces=col.pieces, steps=col.steps, warmup_cycles=int(summary.warmup_cycles[0]),
                    periodic_residual_rel=resid, runtime_s=runtime,
                    warmup_runtime_s=time.perf_counter() - t_begin - runtime, summary=summary)


def _stage_result(k: int, stage: Stage, t, t0_s: float, t1_s: float) -> StageResult:
    """Row 0 of the evaluator's stage totals as scalars."""
    def one(a):
        return float(np.asarray(a).reshape(-1)[0])

    return StageResult(
        index=k, stage=stage, t0_s=t0_s, t1_s=t1_s, coal_cut_kg=one(t.coal_cut_kg), delivered_kg=one(t.delivered_kg),
        lost_kg=one(t.lost_kg), stored_start_kg=one(t.stored_start_kg), stored_end_kg=one(t.stored_end_kg),
        energy_j=one(t.energy_j), no_load_energy_j=one(t.no_load_energy_j),
        peak_electrical_power_w=one(t.peak_electrical_power_w), max_chain_tension_n=one(t.max_chain_tension_n),
        max_pretension_shift_n=one(t.max_pretension_shift_n), peak_load_kg_per_m=one(t.peak_load_kg_per_m),
        steady_load_kg_per_m=one(t.steady_load_kg_per_m), chain_speed_min_m_per_s=one(t.chain_speed_min_m_per_s),
        chain_speed_max_m_per_s=one(t.chain_speed_max_m_per_s), max_drum_rate_kg_per_s=one(t.max_drum_rate_kg_per_s),
        drum_capacity_kg_per_s=one(t.drum_capacity_kg_per_s),
        constraints=Constraints(*(one(getattr(t.constraints, g)) for g in Constraints.names())))
