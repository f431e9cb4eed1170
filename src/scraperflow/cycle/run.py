"""One cut cycle of a scenario on the dynamic model, in its periodic state (docs/model.md §14).

:func:`simulate_cycle` builds the stages and the chain-speed schedule from the scenario
(:mod:`scraperflow.cycle.setup`), and runs them with :func:`~scraperflow.cycle.dynamic.run_cycle`:
the one cycle evaluator on the finite volumes. A running face never starts empty: by default a
warm-up cycle runs from an empty conveyor (coal flow only), and the measured cycle starts from
the load it leaves; while its final load differs from its initial load by more than
``periodic_tol`` (relative to the largest load) it is repeated from its own final load (the
evaluator's one periodic loop, the same as ``optimize --cycle``), and the number of warm-up
cycles is reported. ``from_empty=True`` measures a cycle from an empty conveyor instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scraperflow import checks
from scraperflow.adapter import cut_params, mech_params
from scraperflow.cycle.dynamic import CycleRun, CycleSeries, StageResult, run_cycle
from scraperflow.cycle.schedule import ChainSchedule, ScheduleKind
from scraperflow.cycle.setup import cycle_schedule, cycle_stages
from scraperflow.cycle.stages import CycleKind
from scraperflow.errors import UnsupportedSettingError
from scraperflow.params import ShearerDirection
from scraperflow.passmodel import Constraints
from scraperflow.units import J_PER_KWH, KG_PER_T

#: Constraint switches of the scenario (``limits.use_*_constraint``) by constraint name.
_USE = {"g_cap": "use_capacity_constraint", "g_pow": "use_power_constraint", "g_ten": "use_tension_constraint",
        "g_drum": "use_drum_constraint"}


@dataclass(frozen=True)
class CycleResult:
    """A cycle in SI: per-stage results, the series of the measured cycle and its totals.

    Attributes
    ----------
    scenario : Scenario
    kind : CycleKind
    schedule : ChainSchedule
    stages : tuple of StageResult
    series : CycleSeries
    from_empty : bool
    warmup_cycles : int
        Cycles run before the measured one (0 with ``from_empty``).
    periodic_residual_rel : float
        max |M_end − M_start| / max M_start of the measured cycle (NaN from empty).
    initial_kg_per_m, final_kg_per_m : ndarray
    pieces, steps : int
        Path pieces and solver steps of the measured cycle.
    runtime_s : float
        Wall time of the measured cycle (assembly included) [s].
    warmup_runtime_s : float
        Wall time of the warm-up cycles [s].
    """

    scenario: object
    kind: CycleKind
    schedule: ChainSchedule
    stages: tuple[StageResult, ...]
    series: CycleSeries
    from_empty: bool
    warmup_cycles: int
    periodic_residual_rel: float
    initial_kg_per_m: np.ndarray
    final_kg_per_m: np.ndarray
    pieces: int
    steps: int
    runtime_s: float
    warmup_runtime_s: float

    # ---- totals -------------------------------------------------------------------------
    @property
    def cycle_time_s(self) -> float:
        return self.stages[-1].t1_s - self.stages[0].t0_s

    def _sum(self, name: str) -> float:
        return float(sum(getattr(s, name) for s in self.stages))

    @property
    def coal_cut_kg(self) -> float:
        return self._sum("coal_cut_kg")

    @property
    def delivered_kg(self) -> float:
        return self._sum("delivered_kg")

    @property
    def lost_kg(self) -> float:
        return self._sum("lost_kg")

    @property
    def energy_j(self) -> float:
        return self._sum("energy_j")

    @property
    def no_load_energy_j(self) -> float:
        return self._sum("no_load_energy_j")

    @property
    def specific_energy_kwh_per_t(self) -> float:
        """Cycle energy per tonne cut [kWh/t]."""
        return self.energy_j / J_PER_KWH / (self.coal_cut_kg / KG_PER_T)

    @property
    def production_t_per_h(self) -> float:
        """Coal cut per cycle over the cycle time [t/h]."""
        return self.coal_cut_kg / KG_PER_T / (self.cycle_time_s / 3600.0)

    @property
    def mass_balance_residual_rel(self) -> float:
        """(cut − delivered − lost − (stored_end − stored_start))/cut [-] (0 to round-off)."""
        stored0 = self.stages[0].stored_start_kg
        stored1 = self.stages[-1].stored_end_kg
        return (self.coal_cut_kg - self.delivered_kg - self.lost_kg - (stored1 - stored0)) / self.coal_cut_kg

    @property
    def constraints(self) -> Constraints:
        """Each check of §6.4 at its worst stage [-]."""
        return Constraints(*(max(getattr(s.constraints, n) for s in self.stages) for n in Constraints.names()))

    def binding(self) -> tuple[str, str, float]:
        """(constraint, stage name, g) of the largest g among the constraints the scenario uses."""
        lim = self.scenario.limits
        names = [n for n in Constraints.names() if getattr(lim, _USE[n])] or list(Constraints.names())
        best = max(((n, s) for n in names for s in self.stages), key=lambda ns: getattr(ns[1].constraints, ns[0]))
        return best[0], best[1].stage.name, float(getattr(best[1].constraints, best[0]))

    def summary(self) -> dict:
        """Unit-suffixed per-cycle totals (the JSON ``cycle`` block)."""
        p = mech_params(self.scenario)
        peak_el = max(s.peak_electrical_power_w for s in self.stages)
        s_max = max(s.max_chain_tension_n for s in self.stages)
        tension = dict(chain_count=p.chain_count, load_share_factor=p.chain_load_share_factor,
                       breaking_load_n=p.chain_breaking_load_n)
        g_name, g_stage, g_val = self.binding()
        e = self.energy_j
        return {
            "cycle": self.kind.value,
            "chain_speed_schedule": self.schedule.kind.value,
            "from_empty": self.from_empty,
            "warmup_cycles": self.warmup_cycles,
            "periodic_residual_rel": self.periodic_residual_rel,
            "cycle_time_s": self.cycle_time_s,
            "cycle_time_min": self.cycle_time_s / 60.0,
            "coal_cut_t": self.coal_cut_kg / KG_PER_T,
            "delivered_t": self.delivered_kg / KG_PER_T,
            "lost_t": self.lost_kg / KG_PER_T,
            "on_conveyor_start_t": self.stages[0].stored_start_kg / KG_PER_T,
            "on_conveyor_end_t": self.stages[-1].stored_end_kg / KG_PER_T,
            "mass_balance_residual_rel": self.mass_balance_residual_rel,
            "energy_j": e,
            "energy_kwh": e / J_PER_KWH,
            "no_load_energy_j": self.no_load_energy_j,
            "no_load_energy_kwh": self.no_load_energy_j / J_PER_KWH,
            "no_load_share": self.no_load_energy_j / e,
            "specific_energy_kwh_per_t": self.specific_energy_kwh_per_t,
            "production_t_per_h": self.production_t_per_h,
            "mean_power_kw": e / self.cycle_time_s / 1e3,
            "mean_chain_speed_m_per_min": 60.0 * self.schedule.mean_speed_m_per_s(),
            "peak_load_kg_per_m": max(s.peak_load_kg_per_m for s in self.stages),
            "steady_load_max_kg_per_m": max(s.steady_load_kg_per_m for s in self.stages),
            "trough_capacity_kg_per_m": p.trough_capacity_kg_per_m,
            "peak_power_kw": p.energy_factor * peak_el / 1e3,
            "peak_electrical_power_kw": peak_el / 1e3,
            "peak_power_per_drive_kw": peak_el / p.drive_count / 1e3,
            "installed_power_kw": p.drive_count * p.drive_rated_power_w / 1e3,
            "max_chain_tension_kn": s_max / 1e3,
            "chain_tension_limit_kn": p.chain_count * p.chain_load_share_factor * p.chain_breaking_load_n
            / p.chain_safety_factor_min / 1e3,
            "min_chain_safety_factor": float(checks.chain_safety_factor(s_max, **tension)),
            "constraints": self.constraints.as_dict(),
            "binding_constraint": g_name,
            "binding_stage": g_stage,
            "binding_value": g_val,
            "pieces": self.pieces,
            "steps": self.steps,
            "runtime_s": self.runtime_s,
            "warmup_runtime_s": self.warmup_runtime_s,
        }

    def stage_rows(self) -> list[dict]:
        """Per-stage results in output units (the JSON ``stages`` list)."""
        p = mech_params(self.scenario)
        rows = []
        for s in self.stages:
            st = s.stage
            rows.append({
                "index": s.index, "name": st.name, "kind": st.kind.value, "from_m": st.start_m, "to_m": st.end_m,
                "haulage_speed_m_per_min": 60.0 * st.haulage_speed_m_per_s,
                "drum_speed_r_per_min": 60.0 * st.drum_speed_r_per_s,
                "chain_speed_min_m_per_min": 60.0 * s.chain_speed_min_m_per_s,
                "chain_speed_max_m_per_min": 60.0 * s.chain_speed_max_m_per_s,
                "web_length_m": st.web_length_m(), "t0_s": s.t0_s, "duration_s": s.duration_s,
                "coal_cut_t": s.coal_cut_kg / KG_PER_T, "delivered_t": s.delivered_kg / KG_PER_T,
                "lost_t": s.lost_kg / KG_PER_T, "on_conveyor_end_t": s.stored_end_kg / KG_PER_T,
                "energy_j": s.energy_j, "energy_kwh": s.energy_kwh, "no_load_energy_j": s.no_load_energy_j,
                "specific_energy_kwh_per_t": s.specific_energy_kwh_per_t,
                "peak_load_kg_per_m": s.peak_load_kg_per_m, "steady_load_kg_per_m": s.steady_load_kg_per_m,
                "peak_power_kw": p.energy_factor * s.peak_electrical_power_w / 1e3,
                "max_chain_tension_kn": s.max_chain_tension_n / 1e3,
                "max_drum_rate_kg_per_s": s.max_drum_rate_kg_per_s, "drum_capacity_kg_per_s": s.drum_capacity_kg_per_s,
                "constraints": s.constraints.as_dict(),
            })
        return rows


def check_cycle_settings(scenario) -> None:
    """Refuse, by name, settings a cycle cannot honour.

    Raises
    ------
    UnsupportedSettingError
        ``numerics.clearance`` (a cycle keeps the conveyor running and is periodic; the clearance
        run-out belongs to a single pass) and ``shearer.direction`` other than the default (the
        stages set the direction of travel).
    """
    if scenario.numerics.clearance:
        raise UnsupportedSettingError("numerics.clearance", "a cycle runs the conveyor throughout and repeats; the "
                                      "clearance run-out applies to a single pass (set numerics.clearance = false)")
    if scenario.shearer.direction is not ShearerDirection.AGAINST:
        raise UnsupportedSettingError("shearer.direction", f"a cycle's stages set the direction of travel; "
                                      f"{scenario.shearer.direction.value!r} is not used (leave the default "
                                      f"\"against\" or delete the key)")


def simulate_cycle(scenario, cycle: CycleKind | str | None = None, schedule: ScheduleKind | str | None = None, *,
                   from_empty: bool = False, periodic_tol: float = 1e-9, max_warmups: int = 5,
                   progress=None) -> CycleResult:
    """Run the scenario's cut cycle on the dynamic model.

    Parameters
    ----------
    scenario : Scenario
    cycle : {"bidirectional", "unidirectional", "custom"}, optional
        Default ``scenario.cycle.kind``.
    schedule : {"constant", "per-stage", "load-following"}, optional
        Default ``scenario.cycle.chain_speed_schedule``.
    from_empty : bool
        Measure the cycle from an empty conveyor (no warm-up).
    periodic_tol : float
        Largest max |M_end − M_start| / max M_start accepted as periodic [-].
    max_warmups : int
        Give up (and report the residual) after this many warm-up cycles.
    progress : callable, optional
        Completed fraction in [0, 1].

    Returns
    -------
    CycleResult
    """
    check_cycle_settings(scenario)
    kind = CycleKind(cycle or scenario.cycle.kind)
    stages = cycle_stages(scenario, kind, schedule)
    sched = cycle_schedule(scenario, stages, schedule)
    c, p = cut_params(scenario), mech_params(scenario)
    run: CycleRun = run_cycle(stages, sched, c, p, warmup=not from_empty, periodic_tol=periodic_tol,
                              max_warmups=max_warmups, progress=progress)
    warm, resid, runtime, t_w = run.warmup_cycles, run.periodic_residual_rel, run.runtime_s, run.warmup_runtime_s
    return CycleResult(scenario=scenario, kind=kind, schedule=sched, stages=run.stages, series=run.series,
                       from_empty=from_empty, warmup_cycles=warm, periodic_residual_rel=resid,
                       initial_kg_per_m=run.initial_kg_per_m, final_kg_per_m=run.final_kg_per_m, pieces=run.pieces,
                       steps=run.steps, runtime_s=runtime, warmup_runtime_s=t_w)
