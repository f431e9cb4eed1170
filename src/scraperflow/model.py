"""The orchestrator: one shearer pass, coal flow → resistance → power → energy → checks.

:func:`run_pass` wires the models in the order of docs/model.md: cutting (§2), the dynamic
coal flow by finite volumes (§3), the running resistance and chain tension (§4.1–§4.7),
power and energy (§4.8–§4.9) and the physical checks (§6.4). It is the reference the fast
evaluator (:mod:`scraperflow.fast`) is verified against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from scraperflow import checks, cutting
from scraperflow.coalflow import Grid, simulate_flow
from scraperflow.coalflow.solver import FlowResult
from scraperflow.coalflow.source import pulsation_amplitude, shearer_sources
from scraperflow.errors import InfeasibleSpeedError
from scraperflow.mechanics import LoadIntegrals, Resistances, electrical_power_w, energy_j, loop_resistances
from scraperflow.mechanics import resistance as rz
from scraperflow.params import CutParams, MechParams, cut_params, mech_params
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
    mass_balance_residual_rel: float
    constraints: dict[str, float]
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
            "mass_balance_residual_rel": self.mass_balance_residual_rel,
            "constraints": dict(self.constraints),
            "warnings": [w.code for w in self.warnings],
        }


# ------------------------------------------------------------------------------------------
# load integrals from the finite-volume field
# ------------------------------------------------------------------------------------------
def lateral_height_m(p: MechParams, load_kg_per_m):
    """Lateral-pressure height h(M) of the chosen mode [m]."""
    if p.lateral_height_mode == "bed":
        return rz.bed_height_m(load_kg_per_m, bulk_density_kg_per_m3=p.bulk_density_kg_per_m3,
                               pan_inner_width_m=p.pan_inner_width_m, cap_height_m=p.pan_height_m)
    return rz.plate_height_m(load_kg_per_m, plate_height_m=p.pan_height_m)


class _IntegralCollector:
    """Observer of the solver: accumulates the load integrals block by block."""

    def __init__(self, p: MechParams, grid: Grid, bend_lo: Callable[[np.ndarray], np.ndarray]):
        self.p, self.grid, self.bend_lo = p, grid, bend_lo
        self.parts: list[tuple[np.ndarray, ...]] = []

    def __call__(self, t: np.ndarray, states: np.ndarray) -> None:
        dx = self.grid.dx_m
        h = lateral_height_m(self.p, states)
        h2 = h * h
        below = self.grid.centres_m[None, :] < self.bend_lo(t)[:, None]
        self.parts.append((
            states.sum(axis=1) * dx,
            h2.sum(axis=1) * dx,
            np.where(below, states, 0.0).sum(axis=1) * dx,
            np.where(below, h2, 0.0).sum(axis=1) * dx,
            states[:, -1].copy(),
            h[:, -1].copy(),
        ))

    def result(self) -> LoadIntegrals:
        cols = [np.concatenate(c) for c in zip(*self.parts)]
        return LoadIntegrals(*cols)


def _drum_capacity_kg_per_s(c: CutParams, n_r_per_s: float) -> float:
    vol = cutting.drum_loading_capacity_m3_per_s(
        n_r_per_s, vane_diameter_m=c.vane_diameter_m, hub_diameter_m=c.hub_diameter_m,
        vane_helix_angle_rad=c.vane_helix_angle_rad, coal_vane_friction_rad=c.coal_vane_friction_rad,
        filled_angle_rad=c.filled_angle_rad)
    return float(c.bulk_density_kg_per_m3 * vol)


def _one_direction(c: CutParams, p: MechParams, op: OperatingPoint, direction: int, rate: float,
                   progress: Callable[[float], None] | None) -> PassSeries:
    L = c.length_m
    v_q, v_j = op.haulage_speed_m_per_s, op.chain_speed_m_per_s
    v_c = c.coal_velocity_ratio * v_j
    if direction == 1 and v_c <= v_q:
        raise InfeasibleSpeedError(
            f"cutting with the chain needs coal speed ξ·v_j = {v_c * 60:.2f} m/min > haulage speed "
            f"{v_q * 60:.2f} m/min; the load behind the shearer would grow without bound")
    t_pass = L / v_q
    a1 = pulsation_amplitude(c.vane_heads, c.discharge_window_rad) if c.pulsation else 0.0
    f_p = cutting.pulsation_frequency_hz(c.vane_heads, op.drum_speed_r_per_s)
    grid = Grid.uniform(L, c.dx_m)
    if a1 > 0 and c.cfl * grid.dx_m / v_c > 1.0 / (8.0 * f_p):
        raise InfeasibleSpeedError(
            f"vane pulsation at {f_p:.2f} Hz needs a time step ≤ {1 / (8 * f_p):.4f} s; reduce numerics.grid_dx_m [m] "
            f"(now Δt = {c.cfl * grid.dx_m / v_c:.4f} s)")
    sources = shearer_sources(length_m=L, haulage_speed_m_per_s=v_q, direction=direction,
                              drum_spacing_m=c.drum_spacing_m, front_share=c.front_share, rate_kg_per_s=rate,
                              width_m=c.zone_width_m, pulsation_amplitude=a1, pulsation_frequency_hz=float(f_p),
                              pulsation_phase_rad=c.pulsation_phase_rad)
    x_s0 = 0.0 if direction == 1 else L

    def shearer_x(t):
        return np.clip(x_s0 + direction * v_q * np.asarray(t), 0.0, L)

    def bend(t):
        return rz.bend_section_m(shearer_x(t), direction=direction, snake_length_m=p.snake_length_m, length_m=L)

    t_end = t_pass + (L / v_c + 2 * grid.dx_m / v_c if c.clearance else 0.0)
    collector = _IntegralCollector(p, grid, lambda t: bend(t)[0])
    flow = simulate_flow(grid, v_c, sources, t_end, cfl=c.cfl, loss_per_m=c.loss_per_m, scheme=c.scheme,
                         frame_interval_s=c.output_interval_s, observer=collector, progress=progress)
    loads = collector.result()
    t = flow.t_s
    lo, hi = bend(t)
    res = loop_resistances(p, lo, hi, loads)
    p_el = electrical_power_w(res.total_n, v_j, drive_efficiency=p.drive_efficiency)
    power = p.energy_factor * p_el
    zero = np.zeros_like(t)
    empty = loop_resistances(p, lo, hi, LoadIntegrals(zero, zero, zero, zero, zero, zero))
    p_empty = p.energy_factor * electrical_power_w(empty.total_n, v_j, drive_efficiency=p.drive_efficiency)
    return PassSeries(
        direction=direction, flow=flow, t_s=t, shearer_position_m=shearer_x(t), bend_lo_m=lo, bend_hi_m=hi,
        loads=loads, resistances=res, electrical_power_w=p_el, power_w=power,
        power_per_drive_w=power / p.drive_count, energy_j=float(energy_j(power, t)),
        no_load_energy_j=float(energy_j(p_empty, t)))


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
    Order: Q̄ = v_q H_w B_h ρ c (§2.1) → drum sources (§3.1) → M(x, t) by upwind finite
    volumes (§3.2) → load integrals → resistances and tensions (§4.1–§4.7) → P = k_E F_z v_j/η
    (§4.8) → W = ∫P dt (§4.9) → checks g_cap, g_pow, g_ten, g_drum (§6.4).
    """
    op = speeds or OperatingPoint.from_scenario(scenario)
    c = cut_params(scenario)
    p = mech_params(scenario)
    rate = float(cutting.mean_cutting_rate_kg_per_s(op.haulage_speed_m_per_s, c.web_depth_m, c.mining_height_m,
                                                    c.density_kg_per_m3, c.recovery_rate))
    n_dir = len(c.directions)
    passes = []
    for k, sigma in enumerate(c.directions):
        sub = None if progress is None else (lambda f, k=k: progress((k + f) / n_dir))
        passes.append(_one_direction(c, p, op, sigma, rate, sub))

    t_pass = c.length_m / op.haulage_speed_m_per_s
    energy = float(np.mean([ps.energy_j for ps in passes]))
    no_load = float(np.mean([ps.no_load_energy_j for ps in passes]))
    duration = np.mean([ps.t_s[-1] for ps in passes])
    mean_power = energy / duration
    peak_el = max(float(ps.electrical_power_w.max()) for ps in passes)
    peak_power = max(float(ps.power_w.max()) for ps in passes)
    v_c = c.coal_velocity_ratio * op.chain_speed_m_per_s
    steady = max(float(checks.steady_load_kg_per_m(rate, v_c, op.haulage_speed_m_per_s, s)) for s in c.directions)
    peak_load = max(ps.flow.peak_load_kg_per_m for ps in passes)
    s_max = max(float(ps.resistances.s_max_n.max()) for ps in passes)
    sf = float(checks.chain_safety_factor(s_max, chain_count=p.chain_count, load_share_factor=p.chain_load_share_factor,
                                          breaking_load_n=p.chain_breaking_load_n))
    drum_cap = _drum_capacity_kg_per_s(c, op.drum_speed_r_per_s)
    drum_rate = rate * max(c.front_share, 1.0 - c.front_share)
    installed = p.drive_count * p.drive_rated_power_w
    g = {
        "g_cap": float(checks.g_capacity(steady, p.trough_capacity_kg_per_m)),
        "g_pow": float(checks.g_power(peak_el, spare_power_coefficient=p.spare_power_coefficient,
                                      drive_count=p.drive_count, drive_rated_power_w=p.drive_rated_power_w)),
        "g_ten": float(checks.g_tension(s_max, safety_factor_min=p.chain_safety_factor_min, chain_count=p.chain_count,
                                        load_share_factor=p.chain_load_share_factor,
                                        breaking_load_n=p.chain_breaking_load_n)),
        "g_drum": float(drum_rate / drum_cap - 1.0),
    }
    warns = checks.check_warnings(
        g_cap=g["g_cap"], steady_load_kg_per_m=steady, trough_capacity_kg_per_m=p.trough_capacity_kg_per_m,
        g_pow=g["g_pow"], peak_power_w=peak_el, mean_power_w=mean_power / p.energy_factor,
        spare_power_coefficient=p.spare_power_coefficient, installed_power_w=installed, g_ten=g["g_ten"],
        max_tension_n=s_max, safety_factor=sf, safety_factor_min=p.chain_safety_factor_min,
        g_drum_value=g["g_drum"], drum_rate_kg_per_s=drum_rate, drum_capacity_kg_per_s=drum_cap)
    resid = max(float(np.max(np.abs(ps.flow.mass_balance_residual_kg))) / max(float(ps.flow.inflow_kg[-1]), 1e-300)
                for ps in passes)
    return PassResult(
        scenario=scenario, speeds=op, passes=tuple(passes), pass_time_s=t_pass, mean_inflow_kg_per_s=rate,
        coal_cut_kg=rate * t_pass, energy_j=energy, no_load_energy_j=no_load, mean_power_w=mean_power,
        peak_power_w=peak_power, mean_power_per_drive_w=mean_power / p.drive_count,
        peak_power_per_drive_w=peak_power / p.drive_count, peak_load_kg_per_m=peak_load,
        steady_load_kg_per_m=steady, trough_capacity_kg_per_m=p.trough_capacity_kg_per_m, max_chain_tension_n=s_max,
        min_safety_factor=sf, drum_capacity_kg_per_s=drum_cap, mass_balance_residual_rel=resid, constraints=g,
        warnings=tuple(warns))
