"""The orchestrator: one shearer pass, coal flow → resistance → power → energy → checks.

A pass is a one-piece path from an empty conveyor, plus the clearance run-out
(:func:`~scraperflow.coalflow.path.pass_pieces`). Two entry points wire the models in the order
of docs/model.md: the scenario adapter (SI parameters), cutting (§2), the coal flow (§3) by a
load provider, then the one pass assembly (:mod:`scraperflow.passmodel`: resistance and tension
§4.1–§4.7, power and energy §4.8–§4.9, checks §6.4):

* :func:`run_pass`: one operating point on the finite volumes (the reference, every setting,
  with the series, frames and mass balance);
* :func:`evaluate_batch`: many operating points at once by front tracking (MODEL §3.6), what
  ``optimize``, ``rsm``, ``sweep`` and ``optimize --robust`` call. The two agree to ≤ 0.1 % (V8, V22, V25).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from scraperflow import checks, cutting
from scraperflow.adapter import cut_params, mech_params
from scraperflow.coalflow.dynamic import dynamic_pass
from scraperflow.coalflow.front_tracking import FrontTracking, Tracking
from scraperflow.coalflow.front_tracking import check_supported as _ft_supported
from scraperflow.coalflow.history import slowest_coal_speed_m_per_s
from scraperflow.coalflow.path import pass_pieces
from scraperflow.coalflow.solver import FlowResult
from scraperflow.errors import InfeasibleSpeedError
from scraperflow.heap import roomy_heap
from scraperflow.mechanics import LoadIntegrals, Resistances
from scraperflow.params import CutParams, MechParams
from scraperflow.passmodel import (Constraints, DirectionPass, DirectionTotals, PassSummary, summarise,
                                   warnings_of)
from scraperflow.scenario import Scenario
from scraperflow.units import J_PER_KWH, KG_PER_T


@dataclass(frozen=True)
class OperatingPoint:
    """Shearer haulage speed, chain speed and drum speed in SI.

    Parameters
    ----------
    haulage_speed_m_per_s : float
        v_q [m/s].
    chain_speed_m_per_s : float
        v_j [m/s].
    drum_speed_r_per_s : float
        n [r/s].
    """

    haulage_speed_m_per_s: float
    chain_speed_m_per_s: float
    drum_speed_r_per_s: float

    def __post_init__(self):
        for name in ("haulage_speed_m_per_s", "chain_speed_m_per_s", "drum_speed_r_per_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InfeasibleSpeedError(f"{name} [{name.split('_', 2)[-1].replace('_per_', '/')}] must be > 0, got {v}")

    @classmethod
    def from_input_units(cls, haulage_speed_m_per_min: float, chain_speed_m_per_min: float,
                         drum_speed_r_per_min: float) -> "OperatingPoint":
        """From m/min, m/min and r/min."""
        return cls(haulage_speed_m_per_min / 60.0, chain_speed_m_per_min / 60.0, drum_speed_r_per_min / 60.0)

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> "OperatingPoint":
        """The operating point of ``scenario.speeds``."""
        s = scenario.speeds
        return cls.from_input_units(s.haulage_speed_m_per_min, s.chain_speed_m_per_min, s.drum_speed_r_per_min)

    def as_input_units(self) -> dict[str, float]:
        """{haulage_speed_m_per_min, chain_speed_m_per_min, drum_speed_r_per_min}."""
        return {
            "haulage_speed_m_per_min": self.haulage_speed_m_per_s * 60.0,
            "chain_speed_m_per_min": self.chain_speed_m_per_s * 60.0,
            "drum_speed_r_per_min": self.drum_speed_r_per_s * 60.0,
        }


@dataclass(frozen=True)
class PassSeries:
    """Time series of one shearer pass in one direction (arrays over the step ends t_s).

    Attributes
    ----------
    direction : int
        σ = +1 (with the chain) or −1 (against it).
    flow : FlowResult
        The coal-flow solution (mass balance, frames of M(x, t), outflow).
    t_s, shearer_position_m : ndarray
        Time [s] and shearer position x_s [m].
    bend_lo_m, bend_hi_m : ndarray
        Snake-bend section [m].
    loads : LoadIntegrals
    resistances : Resistances
    electrical_power_w : ndarray
        P_el = F_z v_j/η, all drives [W].
    power_w : ndarray
        P = k_E P_el, the power integrated for the energy [W].
    power_per_drive_w : ndarray
        P/N_d (equal load sharing) [W].
    energy_j, no_load_energy_j : float
        W = ∫P dt, and the same with an empty conveyor [J].
    """

    direction: int
    flow: FlowResult
    t_s: np.ndarray
    shearer_position_m: np.ndarray
    bend_lo_m: np.ndarray
    bend_hi_m: np.ndarray
    loads: LoadIntegrals
    resistances: Resistances
    electrical_power_w: np.ndarray
    power_w: np.ndarray
    power_per_drive_w: np.ndarray
    energy_j: float
    no_load_energy_j: float


@dataclass(frozen=True)
class PassResult:
    """Result of :func:`run_pass`: summary scalars (SI), per-direction series, checks.

    For ``shearer.direction = "both"`` the energy is the mean of the two directions (one pass
    of a shuttle cycle) and every check takes the worse direction.
    """

    scenario: Scenario
    speeds: OperatingPoint
    passes: tuple[PassSeries, ...]
    pass_time_s: float
    mean_inflow_kg_per_s: float
    coal_cut_kg: float
    energy_j: float
    no_load_energy_j: float
    mean_power_w: float
    peak_power_w: float
    mean_power_per_drive_w: float
    peak_power_per_drive_w: float
    peak_load_kg_per_m: float
    steady_load_kg_per_m: float
    trough_capacity_kg_per_m: float
    max_chain_tension_n: float
    min_safety_factor: float
    drum_capacity_kg_per_s: float
    required_pretension_n: float
    duration_s: float
    mass_balance_residual_rel: float
    constraints: Constraints
    summary_arrays: PassSummary
    warnings: tuple[checks.CheckWarning, ...] = field(default=())

    @property
    def energy_kwh(self) -> float:
        """W [kWh]."""
        return self.energy_j / J_PER_KWH

    @property
    def specific_energy_kwh_per_t(self) -> float:
        """W per tonne cut [kWh/t]."""
        return self.energy_kwh / (self.coal_cut_kg / KG_PER_T)

    def summary(self) -> dict[str, float | str | list]:
        """Unit-suffixed scalar summary (the JSON ``result`` block)."""
        return {
            **self.speeds.as_input_units(),
            "shearer_direction": self.scenario.shearer.direction,
            "pass_time_s": self.pass_time_s,
            "pass_time_min": self.pass_time_s / 60.0,
            "mean_inflow_kg_per_s": self.mean_inflow_kg_per_s,
            "mean_inflow_t_per_h": self.mean_inflow_kg_per_s * 3.6,
            "coal_cut_t": self.coal_cut_kg / KG_PER_T,
            "energy_j": self.energy_j,
            "energy_kwh": self.energy_kwh,
            "specific_energy_kwh_per_t": self.specific_energy_kwh_per_t,
            "no_load_energy_j": self.no_load_energy_j,
            "mean_power_kw": self.mean_power_w / 1e3,
            "peak_power_kw": self.peak_power_w / 1e3,
            "mean_power_per_drive_kw": self.mean_power_per_drive_w / 1e3,
            "peak_power_per_drive_kw": self.peak_power_per_drive_w / 1e3,
            "peak_load_kg_per_m": self.peak_load_kg_per_m,
            "steady_load_kg_per_m": self.steady_load_kg_per_m,
            "trough_capacity_kg_per_m": self.trough_capacity_kg_per_m,
            "max_chain_tension_kn": self.max_chain_tension_n / 1e3,
            "min_chain_safety_factor": self.min_safety_factor,
            "drum_capacity_kg_per_s": self.drum_capacity_kg_per_s,
            "required_pretension_kn": self.required_pretension_n / 1e3,
            "duration_s": self.duration_s,
            "mass_balance_residual_rel": self.mass_balance_residual_rel,
            "constraints": self.constraints.as_dict(),
            "warnings": [w.code for w in self.warnings],
        }


def _series(direction_pass: DirectionPass, flow: FlowResult, p) -> PassSeries:
    """One row of an assembled direction as 1-D series."""
    h = direction_pass.history
    row = {f: np.asarray(getattr(direction_pass.resistances, f))[0] for f in Resistances.__dataclass_fields__}
    power = direction_pass.power_w[0]
    tot = direction_pass.totals
    return PassSeries(
        direction=h.direction, flow=flow, t_s=h.t_s[0], shearer_position_m=h.shearer_position_m[0],
        bend_lo_m=h.bend_lo_m[0], bend_hi_m=h.bend_hi_m[0],
        loads=LoadIntegrals(*(np.asarray(getattr(h.loads, f))[0] for f in LoadIntegrals.__dataclass_fields__)),
        resistances=Resistances(**row), electrical_power_w=direction_pass.electrical_power_w[0], power_w=power,
        power_per_drive_w=power / p.drive_count, energy_j=float(tot.energy_j[0]),
        no_load_energy_j=float(tot.no_load_energy_j[0]))


def run_pass(scenario: Scenario, speeds: OperatingPoint | None = None, *,
             progress: Callable[[float], None] | None = None) -> PassResult:
    """Simulate one shearer pass with the dynamic (finite-volume) coal-flow model.

    Parameters
    ----------
    scenario : Scenario
    speeds : OperatingPoint, optional
        Default: ``scenario.speeds``.
    progress : callable, optional
        Called with the completed fraction in [0, 1].

    Returns
    -------
    PassResult

    Notes
    -----
    Order: adapter → Q̄ = v_q H_w B_h ρ c (§2.1) → per direction, M(x, t) by upwind finite
    volumes with the moving drum sources (§3.1–§3.2) → load integrals → the pass assembly, block
    by block (series kept decimated beyond 20 000 nodes; energy and peaks from every step):
    resistances and tensions (§4.1–§4.7) → P = k_E F_z v_j/η (§4.8) → W = ∫P dt (§4.9) →
    checks g_cap, g_pow, g_ten, g_drum (§6.4).
    """
    op = speeds or OperatingPoint.from_scenario(scenario)
    c = cut_params(scenario)
    p = mech_params(scenario)
    v_q, v_j, n_d = op.haulage_speed_m_per_s, op.chain_speed_m_per_s, op.drum_speed_r_per_s
    rate = float(cutting.mean_cutting_rate_kg_per_s(v_q, c.web_depth_m, c.mining_height_m, c.density_kg_per_m3,
                                                    c.recovery_rate))
    n_dir = len(c.directions)
    passes, assembled = [], []
    for k, sigma in enumerate(c.directions):
        sub = None if progress is None else (lambda f, k=k: progress((k + f) / n_dir))
        d, flow = dynamic_pass(c, p, sigma, v_q, v_j, n_d, rate, sub)
        assembled.append(d)
        passes.append(_series(d, flow, p))
    summary = summarise([d.totals for d in assembled], c, p, np.array([v_q]), np.array([v_j]), np.array([n_d]),
                        np.array([rate]), np.array([max(ps.flow.peak_load_kg_per_m for ps in passes)]))

    def one(a):
        return float(np.asarray(a).reshape(-1)[0])

    resid = max(float(np.max(np.abs(ps.flow.mass_balance_residual_kg))) / max(float(ps.flow.inflow_kg[-1]), 1e-300)
                for ps in passes)
    cons = Constraints(*(one(getattr(summary.constraints, n)) for n in Constraints.names()))
    return PassResult(
        scenario=scenario, speeds=op, passes=tuple(passes), pass_time_s=one(summary.pass_time_s),
        mean_inflow_kg_per_s=rate, coal_cut_kg=one(summary.coal_cut_kg), energy_j=one(summary.energy_j),
        no_load_energy_j=one(summary.no_load_energy_j), mean_power_w=one(summary.mean_power_w),
        peak_power_w=one(summary.peak_power_w), mean_power_per_drive_w=one(summary.mean_power_w) / p.drive_count,
        peak_power_per_drive_w=one(summary.peak_power_w) / p.drive_count,
        peak_load_kg_per_m=one(summary.peak_load_kg_per_m),
        steady_load_kg_per_m=one(summary.steady_load_kg_per_m), trough_capacity_kg_per_m=p.trough_capacity_kg_per_m,
        max_chain_tension_n=one(summary.max_chain_tension_n), min_safety_factor=one(summary.min_safety_factor),
        drum_capacity_kg_per_s=one(summary.drum_capacity_kg_per_s),
        required_pretension_n=one(summary.required_pretension_n), duration_s=one(summary.duration_s),
        mass_balance_residual_rel=resid, constraints=cons, summary_arrays=summary,
        warnings=tuple(warnings_of(summary, p)))


#: The batch result is the pass summary of :mod:`scraperflow.passmodel` (one row per triple).
BatchResult = PassSummary

#: Triples per front-tracking call: the work arrays are (rows × nodes); rows are ordered by v_j/v_q
#: so a chunk's rows have similar event counts (benchmarks/bench_fast_evaluator.py).
CHUNK = 1024


def evaluate_batch(scenario: Scenario, haulage_speed_m_per_s, chain_speed_m_per_s, drum_speed_r_per_s, *,
                   chunk: int | None = None, tracking: Tracking = Tracking()) -> PassSummary:
    """Evaluate many operating points at once: the pass by front tracking (MODEL §3.6).

    Parameters
    ----------
    scenario : Scenario
    haulage_speed_m_per_s, chain_speed_m_per_s, drum_speed_r_per_s : array_like
        v_q [m/s], v_j [m/s], n [r/s]; broadcast to a common shape (n,).
    chunk : int, optional
        Triples per front-tracking call (default :data:`CHUNK`).
    tracking : Tracking
        Breakpoints of φ_K, sub-sources, the node spacing.

    Returns
    -------
    PassSummary
        One row per triple; NaN (and g_cap = 10) where cutting with the chain and the slowest coal
        speed (ξ v_j, β v_j) does not exceed v_q.

    Raises
    ------
    UnsupportedSettingError
        What front tracking cannot honour, by name: ``coal.loss_coefficient_per_m`` > 0,
        ``resistance.lateral_height_mode = "plate"``, ``shearer.pulsation``, ``numerics.scheme = "paper_ftfs"``
        (:func:`check_supported`); :func:`run_pass` honours them.
    ValueError
        Non-finite or non-positive speeds.
    """
    return evaluate_params_batch(cut_params(scenario), mech_params(scenario), haulage_speed_m_per_s,
                                 chain_speed_m_per_s, drum_speed_r_per_s, chunk=chunk, tracking=tracking)


def check_supported(c: CutParams, p: MechParams) -> None:
    """Refuse, by name, what the fast pass (front tracking) cannot honour."""
    _ft_supported(c, p)


def evaluate_params_batch(c: CutParams, p: MechParams, haulage_speed_m_per_s, chain_speed_m_per_s,
                          drum_speed_r_per_s, *, chunk: int | None = None,
                          tracking: Tracking = Tracking()) -> PassSummary:
    """:func:`evaluate_batch` on SI parameter sets.

    Notes
    -----
    Per direction σ: the pass path (:func:`~scraperflow.coalflow.path.pass_pieces`) of the feasible
    rows (v_slow − σ v_q > 0) from an empty conveyor through :class:`FrontTracking`, each piece
    assembled with its own v_j, the pieces' totals chained; then :func:`~scraperflow.passmodel.summarise`.
    Only the totals are kept (:meth:`FrontTracking.piece_totals`, fused with the kernel's nodes,
    :mod:`scraperflow.coalflow._ft_assembly`). The load integrals are exact at the nodes and linear
    between them; F_z is affine in them and in the snake-bend section, which has a kink where it meets
    a face end (σ = −1: x_s = L − L_b), so the trapezoid rule on nodes at most 5 m of shearer travel
    apart carries W to < 1e-6 (5e-7 measured; tests/coalflow/test_fast_pass.py).
    """
    vq, vj, nd = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, dtype=float))
                                       for a in (haulage_speed_m_per_s, chain_speed_m_per_s, drum_speed_r_per_s)))
    vq, vj, nd = (np.ascontiguousarray(a, dtype=float).ravel() for a in (vq, vj, nd))
    for name, arr in (("haulage_speed_m_per_s", vq), ("chain_speed_m_per_s", vj), ("drum_speed_r_per_s", nd)):
        if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
            raise ValueError(f"{name} must be finite and > 0")
    provider = FrontTracking(c, p, tracking)  # refuses what it cannot honour, by name
    chunk = CHUNK if chunk is None else int(chunk)
    if chunk < 1:
        raise ValueError(f"chunk [-] must be >= 1, got {chunk}")
    rate = cutting.mean_cutting_rate_kg_per_s(vq, c.web_depth_m, c.mining_height_m, c.density_kg_per_m3,
                                              c.recovery_rate)
    v_slow = slowest_coal_speed_m_per_s(c, vj)
    totals, peaks = [], []
    with roomy_heap():  # many (rows × nodes) temporaries: keep the freed heap (scraperflow.heap)
        for sigma in c.directions:
            tot, peak = _direction_totals(provider, c, sigma, vq, vj, nd, v_slow, chunk)
            totals.append(tot)
            peaks.append(peak)
    return summarise(totals, c, p, vq, vj, nd, rate, np.max(peaks, axis=0))


def _direction_totals(provider: FrontTracking, c: CutParams, sigma: int, vq, vj, nd, v_slow, chunk: int):
    """The pass path of one direction for every feasible row, chunked; NaN rows where v_slow ≤ σ v_q."""
    idx = np.nonzero(v_slow - sigma * vq > 0)[0]
    # events scale with v_j/v_q: chunks of similar ratios pad fewer nodes; rows are independent
    idx = idx[np.argsort(vj[idx] / vq[idx], kind="stable")]
    parts, where = [], []
    peak = np.full(vq.size, np.nan)
    for s0 in range(0, idx.size, chunk):
        sel = idx[s0:s0 + chunk]
        state, pieces = provider.empty(sel.size), []
        peak[sel] = 0.0
        for pc in pass_pieces(c, sigma, vq[sel], vj[sel], nd[sel]):
            fused = provider.piece_totals(state, pc)  # the totals without (rows × nodes) histories
            out, tot = fused if fused is not None else (lambda o: (o, o.assembled.totals))(provider.piece(state, pc))
            state = out.end_state
            pieces.append(tot)
            peak[sel] = np.maximum(peak[sel], out.peak_load_kg_per_m)
        parts.append(DirectionTotals.chain(pieces))
        where.append(sel)
    return DirectionTotals.concatenate(parts, where, vq.size), peak
