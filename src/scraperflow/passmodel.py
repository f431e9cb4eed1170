"""The one pass assembly: coal-flow solution → resistance → tension → power → energy → checks.

Whatever provides the coal-flow solution, the dynamic finite volumes or the closed-form
events (:class:`~scraperflow.coalflow.history.LoadHistory`), this module turns it into the
running resistance and chain tensions (§4.1–§4.7), power (§4.8), energy (§4.9) and the
physical checks and optimisation constraints (§6.4), in that order, for n candidates at once.
The constraints are built here and nowhere else.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from scraperflow import checks, cutting
from scraperflow.coalflow.history import LoadHistory, steady_load_behind_shearer_kg_per_m
from scraperflow.mechanics import LoadIntegrals, Resistances, electrical_power_w, loop_resistances
from scraperflow.mechanics import resistance as rz
from scraperflow.params import CutParams, MechParams
from scraperflow.units import J_PER_KWH, KG_PER_T


@dataclass(frozen=True)
class DirectionTotals:
    """Per-candidate scalars of one travel direction (arrays of shape (n,)).

    Attributes
    ----------
    energy_j, no_load_energy_j : ndarray
        W = ∫P dt, and the same with an empty conveyor [J].
    peak_electrical_power_w : ndarray
        max_t P_el [W].
    max_chain_tension_n : ndarray
        max_t S_max [N].
    max_pretension_shift_n : ndarray
        max_t Δ, the pretension added to keep every point of the chain ≥ S_pre [N].
    end_time_s : ndarray
        End of the integration window [s].
    """

    energy_j: np.ndarray
    no_load_energy_j: np.ndarray
    peak_electrical_power_w: np.ndarray
    max_chain_tension_n: np.ndarray
    max_pretension_shift_n: np.ndarray
    end_time_s: np.ndarray

    @classmethod
    def concatenate(cls, parts: list["DirectionTotals"], index: list[np.ndarray], n: int) -> "DirectionTotals":
        """Scatter chunk results back to n candidates (NaN where no chunk covered a row)."""
        out = {}
        for f in fields(cls):
            arr = np.full(n, np.nan)
            for part, idx in zip(parts, index):
                arr[idx] = getattr(part, f.name)
            out[f.name] = arr
        return cls(**out)

    @classmethod
    def chain(cls, parts: list["DirectionTotals"], durations_s: list[np.ndarray] | None = None) -> "DirectionTotals":
        """Consecutive pieces of one path: energies add, peaks take the largest, the window ends with the last.

        The one accumulator of a path's totals (a pass, a cycle stage, a finite-volume row). With
        ``durations_s`` (one array per part) a zero-length piece adds nothing to the peaks (its one
        node is the previous piece's end at another chain speed).
        """
        def peak(name):
            vals = [getattr(p, name) for p in parts]
            if durations_s is not None:
                vals = [np.where(np.asarray(d) > 0, v, -np.inf) for v, d in zip(vals, durations_s)]
            return np.max(vals, axis=0)

        return cls(energy_j=sum(p.energy_j for p in parts), no_load_energy_j=sum(p.no_load_energy_j for p in parts),
                   peak_electrical_power_w=peak("peak_electrical_power_w"),
                   max_chain_tension_n=peak("max_chain_tension_n"),
                   max_pretension_shift_n=peak("max_pretension_shift_n"), end_time_s=parts[-1].end_time_s)


@dataclass(frozen=True)
class DirectionPass:
    """One travel direction assembled: series (n, K) and the per-candidate totals.

    Attributes
    ----------
    history : LoadHistory
    resistances : Resistances
    electrical_power_w : ndarray
        P_el = F_z v_j/η, all drives [W].
    power_w : ndarray
        P = k_E P_el, the power integrated for the energy [W].
    totals : DirectionTotals
    """

    history: LoadHistory
    resistances: Resistances
    electrical_power_w: np.ndarray
    power_w: np.ndarray
    totals: DirectionTotals


def assemble_direction(history: LoadHistory, p: MechParams, chain_speed_m_per_s) -> DirectionPass:
    """Resistance, tension, power and energy of one direction from its load history.

    Parameters
    ----------
    history : LoadHistory
        Arrays of shape (n, K).
    p : MechParams
    chain_speed_m_per_s : array_like, shape (n,)
        v_j [m/s].

    Returns
    -------
    DirectionPass

    Notes
    -----
    F_z(t) from §4.1–§4.7 at every node; P_el = F_z v_j/η; W = Σ_k w_k k_E P_el(t_k) with the
    provider's quadrature weights (§4.9); the no-load energy uses the same bend positions with
    every load integral zero.
    """
    v_j = np.asarray(chain_speed_m_per_s, dtype=float).reshape(-1)[:, None]
    lo, hi = history.bend_lo_m, history.bend_hi_m
    res = loop_resistances(p, lo, hi, history.loads)
    p_el = electrical_power_w(res.total_n, v_j, drive_efficiency=p.drive_efficiency)
    power = p.energy_factor * p_el
    zero = np.zeros_like(lo)
    empty = loop_resistances(p, lo, hi, LoadIntegrals(zero, zero, zero, zero, zero, zero))
    p_empty = p.energy_factor * electrical_power_w(empty.total_n, v_j, drive_efficiency=p.drive_efficiency)
    w = history.weights_s
    totals = DirectionTotals(
        energy_j=np.sum(w * power, axis=-1), no_load_energy_j=np.sum(w * p_empty, axis=-1),
        peak_electrical_power_w=p_el.max(axis=-1), max_chain_tension_n=res.s_max_n.max(axis=-1),
        max_pretension_shift_n=np.asarray(res.pretension_shift_n).max(axis=-1),
        end_time_s=np.asarray(history.end_time_s, dtype=float).reshape(-1))
    return DirectionPass(history=history, resistances=res, electrical_power_w=p_el, power_w=power, totals=totals)


@dataclass(frozen=True)
class Constraints:
    """Physical constraints of §6.4, g ≤ 0 satisfied [-] (arrays over candidates, or floats)."""

    g_cap: np.ndarray
    g_pow: np.ndarray
    g_ten: np.ndarray
    g_drum: np.ndarray

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """``("g_cap", "g_pow", "g_ten", "g_drum")``."""
        return tuple(f.name for f in fields(cls))

    def as_dict(self) -> dict[str, float]:
        """Scalar constraints by name (for one candidate)."""
        return {n: float(np.asarray(getattr(self, n)).reshape(-1)[0]) for n in self.names()}


@dataclass(frozen=True)
class PassSummary:
    """Per-candidate results of a pass (float64 arrays of shape (n,)), SI units.

    ``peak_load_kg_per_m`` is the load the capacity check g_cap uses in every command (docs/model.md
    §6.4): the largest load outside the loading zones of the cutting drums, max over t and over x
    outside [x_d − w/2, x_d + w/2] (the face-end transients of parked drums included).
    ``steady_load_kg_per_m`` is the steady load behind the shearer q_σ of the scenario's transport
    model (§3.3c, §3.5), reported beside it (peak ≥ q_σ from an empty conveyor). Entries are NaN (and g_cap = 10)
    where cutting with the chain and the load behind the shearer grows without bound (ξ v_j ≤ v_q;
    flight spill: β v_j ≤ v_q once the flights spill).
    For ``shearer.direction = "both"`` the energies are the mean of the two directions (one pass
    of a shuttle cycle) and every check takes the worse direction.
    """

    haulage_speed_m_per_s: np.ndarray
    chain_speed_m_per_s: np.ndarray
    drum_speed_r_per_s: np.ndarray
    energy_j: np.ndarray
    energy_kwh: np.ndarray
    specific_energy_kwh_per_t: np.ndarray
    no_load_energy_j: np.ndarray
    mean_power_w: np.ndarray
    peak_power_w: np.ndarray
    peak_electrical_power_w: np.ndarray
    pass_time_s: np.ndarray
    duration_s: np.ndarray
    coal_cut_kg: np.ndarray
    mean_inflow_kg_per_s: np.ndarray
    steady_load_kg_per_m: np.ndarray
    peak_load_kg_per_m: np.ndarray
    trough_capacity_kg_per_m: np.ndarray
    max_chain_tension_n: np.ndarray
    min_safety_factor: np.ndarray
    required_pretension_n: np.ndarray
    drum_rate_kg_per_s: np.ndarray
    drum_capacity_kg_per_s: np.ndarray
    constraints: Constraints

    @classmethod
    def response_names(cls) -> tuple[str, ...]:
        """Names of the scalar responses (every array field but the three speeds)."""
        return tuple(f.name for f in fields(cls)
                     if f.name != "constraints" and not f.name.endswith(("_m_per_s", "_r_per_s"))) + Constraints.names()

    def response(self, name: str) -> np.ndarray:
        """A response array by name (a field, or a constraint ``g_*``)."""
        if name in Constraints.names():
            return np.asarray(getattr(self.constraints, name))
        return np.asarray(getattr(self, name))


def constraints_of(p: MechParams, capacity_load_kg_per_m, peak_electrical_power_w, max_chain_tension_n,
                   drum_rate_kg_per_s, drum_capacity_kg_per_s) -> Constraints:
    """The four checks of §6.4 from a run's totals: the one place they are built (pass, stage, cycle, live).

    Parameters
    ----------
    p : MechParams
    capacity_load_kg_per_m : array_like
        The load g_cap checks [kg/m]: the peak load outside the loading zones over the path (a pass,
        a cycle stage with its carried coal: the one definition, docs/model.md §6.4); inf or NaN
        when unbounded.
    peak_electrical_power_w, max_chain_tension_n : array_like
        max P_el [W] and max S_max [N].
    drum_rate_kg_per_s, drum_capacity_kg_per_s : array_like
        The larger drum's rate and ρ_b V_i(n) [kg/s].

    Notes
    -----
    g_cap = q/q_max − 1 (10 when unbounded); g_pow = k max P_el/(N_d P_rated) − 1;
    g_ten = SF_min max S_max/(n_c λ_u F_b) − 1; g_drum = Q_d/(ρ_b V_i(n)) − 1.
    """
    return Constraints(
        g_cap=checks.g_capacity(capacity_load_kg_per_m, p.trough_capacity_kg_per_m),
        g_pow=checks.g_power(peak_electrical_power_w, spare_power_coefficient=p.spare_power_coefficient,
                             drive_count=p.drive_count, drive_rated_power_w=p.drive_rated_power_w),
        g_ten=checks.g_tension(max_chain_tension_n, safety_factor_min=p.chain_safety_factor_min,
                               chain_count=p.chain_count, load_share_factor=p.chain_load_share_factor,
                               breaking_load_n=p.chain_breaking_load_n),
        g_drum=checks.g_drum(drum_rate_kg_per_s, 1.0, drum_capacity_kg_per_s),
    )


@dataclass(frozen=True)
class RunChecks:
    """The checks of one run (a pass, or a cycle stage) and what they compare (arrays of shape (n,))."""

    steady_load_kg_per_m: np.ndarray
    drum_rate_kg_per_s: np.ndarray
    drum_capacity_kg_per_s: np.ndarray
    constraints: Constraints


def run_checks(c: CutParams, p: MechParams, directions, cut_rate_kg_per_s, chain_speed_m_per_s, haulage_speed_m_per_s,
               drum_speed_r_per_s, peak_load_kg_per_m, peak_electrical_power_w, max_chain_tension_n) -> RunChecks:
    """Every check of §6.4 of one run from its peaks: the one aggregate of the checks of a pass and a stage.

    Parameters
    ----------
    c, p : CutParams, MechParams
    directions : sequence of int
        The directions σ the shearer cuts in during the run (a pass: ``c.directions``; a stage: its σ).
    cut_rate_kg_per_s : array_like
        The largest cutting rate Q̄ ω of the run [kg/s] (0: nothing cut).
    chain_speed_m_per_s, haulage_speed_m_per_s, drum_speed_r_per_s : array_like
        The run's slowest chain speed [m/s], its haulage speed [m/s] and drum speed [r/s].
    peak_load_kg_per_m, peak_electrical_power_w, max_chain_tension_n : array_like
        The provider's peak load outside the loading zones [kg/m], max P_el [W], max S_max [N].

    Returns
    -------
    RunChecks
        With the steady load behind the shearer q_σ (the worse direction; inf where it grows
        without bound) reported beside the checked peak; g_cap = 10 where q_σ is unbounded.
    """
    rate = np.asarray(cut_rate_kg_per_s, dtype=float)
    steady = np.max([steady_load_behind_shearer_kg_per_m(c, rate, chain_speed_m_per_s, haulage_speed_m_per_s, s)
                     for s in directions], axis=0)
    n = np.broadcast(rate, np.asarray(peak_load_kg_per_m)).shape
    steady = np.broadcast_to(steady, n).astype(float)
    drum_rate = np.broadcast_to(rate * max(c.front_share, 1.0 - c.front_share), n).astype(float)
    drum_cap = np.broadcast_to(drum_capacity_kg_per_s(c, drum_speed_r_per_s), n).astype(float)
    load = np.where(np.isfinite(steady), np.asarray(peak_load_kg_per_m, dtype=float), np.inf)
    cons = constraints_of(p, load, peak_electrical_power_w, max_chain_tension_n, drum_rate, drum_cap)
    return RunChecks(steady, drum_rate, drum_cap, cons)


def drum_capacity_kg_per_s(c: CutParams, drum_speed_r_per_s):
    """Drum loading capacity ρ_b V_i(n) [kg/s] (§2.3)."""
    return c.bulk_density_kg_per_m3 * cutting.drum_loading_capacity_m3_per_s(
        drum_speed_r_per_s, vane_diameter_m=c.vane_diameter_m, hub_diameter_m=c.hub_diameter_m,
        vane_helix_angle_rad=c.vane_helix_angle_rad, coal_vane_friction_rad=c.coal_vane_friction_rad,
        filled_angle_rad=c.filled_angle_rad)


def summarise(directions: list[DirectionTotals], c: CutParams, p: MechParams, haulage_speed_m_per_s,
              chain_speed_m_per_s, drum_speed_r_per_s, mean_rate_kg_per_s, peak_load_kg_per_m) -> PassSummary:
    """Combine the directions of a pass and build every check (§4.9, §6.4).

    Parameters
    ----------
    directions : list of DirectionTotals
        One per σ of ``c.directions``, each over the same n candidates.
    c, p : CutParams, MechParams
    haulage_speed_m_per_s, chain_speed_m_per_s, drum_speed_r_per_s, mean_rate_kg_per_s : ndarray, shape (n,)
        v_q [m/s], v_j [m/s], n [r/s], Q̄ [kg/s].
    peak_load_kg_per_m : ndarray, shape (n,)
        The largest load outside the loading zones over every direction [kg/m] (the provider's
        ``PieceOutcome.peak_load_kg_per_m``; g_cap checks it).

    Notes
    -----
    g_cap = q_peak/q_max − 1 (10 when unbounded: no steady load behind the shearer); g_pow = k max P_el/(N_d P_rated) − 1;
    g_ten = SF_min max S_max/(n_c λ_u F_b) − 1; g_drum = max_d Q_d/(ρ_b V_i(n)) − 1.
    """
    v_q, v_j, n_d, rate = (np.asarray(a, dtype=float) for a in (haulage_speed_m_per_s, chain_speed_m_per_s,
                                                                  drum_speed_r_per_s, mean_rate_kg_per_s))
    k = len(directions)
    energy = sum(d.energy_j for d in directions) / k
    no_load = sum(d.no_load_energy_j for d in directions) / k
    duration = sum(d.end_time_s for d in directions) / k
    peak_el = np.max([d.peak_electrical_power_w for d in directions], axis=0)
    s_max = np.max([d.max_chain_tension_n for d in directions], axis=0)
    shift = np.max([d.max_pretension_shift_n for d in directions], axis=0)
    chk = run_checks(c, p, c.directions, rate, v_j, v_q, n_d, peak_load_kg_per_m, peak_el, s_max)
    steady, drum_rate, drum_cap, cons = chk.steady_load_kg_per_m, chk.drum_rate_kg_per_s, chk.drum_capacity_kg_per_s, \
        chk.constraints
    peak_load = np.where(np.isfinite(steady), np.asarray(peak_load_kg_per_m, dtype=float), np.nan)
    t_pass = c.length_m / v_q
    coal = rate * t_pass
    tension = dict(chain_count=p.chain_count, load_share_factor=p.chain_load_share_factor,
                   breaking_load_n=p.chain_breaking_load_n)
    return PassSummary(
        haulage_speed_m_per_s=v_q, chain_speed_m_per_s=v_j, drum_speed_r_per_s=n_d,
        energy_j=energy, energy_kwh=energy / J_PER_KWH,
        specific_energy_kwh_per_t=energy / J_PER_KWH / (coal / KG_PER_T),
        no_load_energy_j=no_load, mean_power_w=energy / duration, peak_power_w=p.energy_factor * peak_el,
        peak_electrical_power_w=peak_el, pass_time_s=t_pass, duration_s=duration, coal_cut_kg=coal,
        mean_inflow_kg_per_s=rate, steady_load_kg_per_m=steady, peak_load_kg_per_m=peak_load,
        trough_capacity_kg_per_m=np.full_like(v_q, p.trough_capacity_kg_per_m),
        max_chain_tension_n=s_max, min_safety_factor=checks.chain_safety_factor(s_max, **tension),
        required_pretension_n=p.pretension_n + shift, drum_rate_kg_per_s=np.broadcast_to(drum_rate, v_q.shape),
        drum_capacity_kg_per_s=np.broadcast_to(drum_cap, v_q.shape), constraints=cons)


def warnings_of(summary: PassSummary, p: MechParams, i: int = 0) -> list[checks.CheckWarning]:
    """Named warnings for every exceeded limit of candidate ``i`` (§6.4), and the slack-chain note."""
    def at(a):
        return float(np.asarray(a).reshape(-1)[i])

    g = summary.constraints
    out = checks.check_warnings(
        g_cap=at(g.g_cap), peak_load_kg_per_m=at(summary.peak_load_kg_per_m),
        trough_capacity_kg_per_m=p.trough_capacity_kg_per_m, g_pow=at(g.g_pow),
        peak_power_w=at(summary.peak_electrical_power_w), mean_power_w=at(summary.mean_power_w) / p.energy_factor,
        spare_power_coefficient=p.spare_power_coefficient, installed_power_w=p.drive_count * p.drive_rated_power_w,
        g_ten=at(g.g_ten), max_tension_n=at(summary.max_chain_tension_n), safety_factor=at(summary.min_safety_factor),
        safety_factor_min=p.chain_safety_factor_min, g_drum_value=at(g.g_drum),
        drum_rate_kg_per_s=at(summary.drum_rate_kg_per_s), drum_capacity_kg_per_s=at(summary.drum_capacity_kg_per_s))
    w_e = rz.return_strand_resistance_n_per_m(chain_mass_kg_per_m=p.chain_mass_kg_per_m,
                                              chain_pan_friction=p.chain_pan_friction, inclination_rad=p.inclination_rad)
    if w_e < 0:
        out.append(checks.slack_return_strand_warning(
            inclination_rad=p.inclination_rad, chain_pan_friction=p.chain_pan_friction,
            required_pretension_n=at(summary.required_pretension_n), pretension_n=p.pretension_n))
    return out
