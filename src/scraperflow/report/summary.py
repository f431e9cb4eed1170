"""The report's one-page design summary, in the manner of belt-conveyor design tools.

Face, conveyor and drives; the operating points; power with the conveyor empty, loaded and at
the worst moment; chain tension against its limit and the safety factor; trough load against
capacity; drum loading; lump area; energy per pass and per tonne. Every value that has a limit
is checked against it and flagged "✖ over limit" (text, not colour alone).

Limits are those of the model's checks (docs/model.md §6.4, :mod:`scraperflow.checks`):

* installed power: k · max P ≤ N_d · P_rated, i.e. P_peak ≤ N_d P_rated / k;
* chain: S_max ≤ n_c λ_u F_b / SF_min, i.e. SF = n_c λ_u F_b / S_max ≥ SF_min;
* trough: steady load behind the shearer q_σ ≤ q_max;
* drum loading: max_d Q_d ≤ ρ_b V_i(n);
* lump area (h6): sa_min ≤ Sa ≤ sa_max;
* production (h5, when ``limits.production_goal_t_per_h`` is set): coal cut ÷ time ≥ the goal.

Runs whose operating point is not one speed triple (``cycle``, ``optimize --cycle``, ``sweep``)
give :class:`RunCheck` rows instead, one per run (or point) and kind of limit, in their own
table of the summary. Every value outside its limit is one flagged cell and one line of the
summary's warning list, so the list's count and the tables' badges agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

from scraperflow.report.model import Cell, Section, Table, fmt
from scraperflow.units import J_PER_KWH


@dataclass
class DesignPoint:
    """One operating point with the quantities of the summary (input units: m/min, r/min, kW, kN)."""

    label: str
    source: str
    haulage_speed_m_per_min: float
    chain_speed_m_per_min: float
    drum_speed_r_per_min: float
    pass_time_min: float | None = None
    coal_cut_t: float | None = None
    empty_power_kw: float | None = None
    mean_power_kw: float | None = None
    peak_power_kw: float | None = None
    energy_j: float | None = None
    specific_energy_kwh_per_t: float | None = None
    steady_load_kg_per_m: float | None = None
    peak_load_kg_per_m: float | None = None
    max_chain_tension_kn: float | None = None
    drum_rate_kg_per_s: float | None = None
    drum_capacity_kg_per_s: float | None = None
    trough_capacity_kg_per_m: float | None = None
    sa_mm2: float | None = None
    scenario_name: str = ""

    @property
    def energy_kwh(self) -> float | None:
        return None if self.energy_j is None else self.energy_j / J_PER_KWH

    @property
    def production_t_per_h(self) -> float | None:
        """Pass production: coal cut ÷ pass time [t/h] (h5 for a single pass)."""
        if self.coal_cut_t is None or not self.pass_time_min:
            return None
        return self.coal_cut_t / (self.pass_time_min / 60.0)


class LimitKind(StrEnum):
    """The kinds of limit the summary checks (docs/model.md §6.4)."""

    TROUGH = "trough"
    POWER = "installed power"
    CHAIN = "chain strength"
    DRUM = "drum loading"
    LUMP = "lump window"
    PRODUCTION = "production"


@dataclass(frozen=True)
class RunCheck:
    """One checked value of a run that is not a single operating point (cycle, optimize --cycle, sweep).

    Attributes
    ----------
    run : str
        The run (and point) the value belongs to.
    kind : LimitKind
    quantity : str
        What is checked, with its unit in brackets, e.g. ``"steady load behind the shearer [kg/m]"``.
    text : str
        The value as shown.
    limit_text : str
        The limit as shown (``"≤ 394.1 kg/m"``).
    over : bool or None
        Outside the limit; ``None``: not checked (``text`` says why).
    where : str
        Where in the run (a stage, a count of sweep points).
    """

    run: str
    kind: LimitKind
    quantity: str
    text: str
    limit_text: str
    over: bool | None
    where: str = ""


@dataclass(frozen=True)
class DesignLimits:
    """The limits of the checks, from the scenario."""

    drive_count: int
    head_drive_count: int
    rated_power_per_drive_kw: float
    spare_power_coefficient: float
    tension_capacity_kn: float  # n_c λ_u F_b
    safety_factor_min: float
    sa_min_mm2: float
    sa_max_mm2: float
    constraints_on: dict = field(default_factory=dict)
    production_goal_t_per_h: float | None = None

    @property
    def installed_kw(self) -> float:
        return self.drive_count * self.rated_power_per_drive_kw

    @property
    def peak_power_limit_kw(self) -> float:
        return self.installed_kw / self.spare_power_coefficient

    @property
    def tension_limit_kn(self) -> float:
        return self.tension_capacity_kn / self.safety_factor_min


def limits_from_scenario(scenario) -> DesignLimits:
    d, c, lim = scenario.drives, scenario.conveyor, scenario.limits
    return DesignLimits(
        drive_count=d.drive_count, head_drive_count=d.head_drive_count,
        rated_power_per_drive_kw=d.drive_rated_power_kw, spare_power_coefficient=d.spare_power_coefficient,
        tension_capacity_kn=c.chain_count * c.chain_load_share_factor * c.chain_breaking_load_kn,
        safety_factor_min=lim.chain_safety_factor_min, sa_min_mm2=lim.sa_min_mm2, sa_max_mm2=lim.sa_max_mm2,
        constraints_on={"capacity": lim.use_capacity_constraint, "power": lim.use_power_constraint,
                        "tension": lim.use_tension_constraint, "drum": lim.use_drum_constraint},
        production_goal_t_per_h=lim.production_goal_t_per_h,
    )


def _f(v) -> float | None:
    if v is None:
        return None
    v = float(v)
    return None if math.isnan(v) else v


def point_from_simulate(label: str, result: dict, scenario_name: str = "") -> DesignPoint:
    """A point from ``summary.json``'s ``result`` block (the dynamic model)."""
    g = result.get("constraints", {})
    cap = _f(result.get("drum_capacity_kg_per_s"))
    rate = None if cap is None or g.get("g_drum") is None else (1.0 + g["g_drum"]) * cap
    dur = _f(result.get("duration_s")) or _f(result.get("pass_time_s"))
    empty = _f(result.get("no_load_energy_j"))
    return DesignPoint(
        label=label, source="simulate (dynamic model)", scenario_name=scenario_name,
        haulage_speed_m_per_min=result["haulage_speed_m_per_min"], chain_speed_m_per_min=result["chain_speed_m_per_min"],
        drum_speed_r_per_min=result["drum_speed_r_per_min"], pass_time_min=_f(result.get("pass_time_min")),
        coal_cut_t=_f(result.get("coal_cut_t")),
        empty_power_kw=None if empty is None or not dur else empty / dur / 1e3,
        mean_power_kw=_f(result.get("mean_power_kw")), peak_power_kw=_f(result.get("peak_power_kw")),
        energy_j=_f(result.get("energy_j")), specific_energy_kwh_per_t=_f(result.get("specific_energy_kwh_per_t")),
        steady_load_kg_per_m=_f(result.get("steady_load_kg_per_m")),
        peak_load_kg_per_m=_f(result.get("peak_load_kg_per_m")),
        max_chain_tension_kn=_f(result.get("max_chain_tension_kn")), drum_rate_kg_per_s=rate, drum_capacity_kg_per_s=cap,
        trough_capacity_kg_per_m=_f(result.get("trough_capacity_kg_per_m")),
    )


def evaluate_points(scenario, labels: list[str], speeds_m_per_min_r_per_min, *, source: str,
                    sa_mm2: list[float | None] | None = None) -> list[DesignPoint]:
    """Points evaluated with the fast evaluator (the physical model, closed-form coal flow).

    ``speeds_m_per_min_r_per_min``: rows of (v_q [m/min], v_j [m/min], n [r/min]).
    """
    import numpy as np

    from scraperflow.model import evaluate_batch

    v = np.asarray(speeds_m_per_min_r_per_min, dtype=float).reshape(-1, 3)
    b = evaluate_batch(scenario, v[:, 0] / 60.0, v[:, 1] / 60.0, v[:, 2] / 60.0)
    out = []
    for i, label in enumerate(labels):
        dur = float(b.duration_s[i])
        out.append(DesignPoint(
            label=label, source=source, scenario_name=scenario.name,
            haulage_speed_m_per_min=float(v[i, 0]), chain_speed_m_per_min=float(v[i, 1]),
            drum_speed_r_per_min=float(v[i, 2]), pass_time_min=_f(b.pass_time_s[i] / 60.0),
            coal_cut_t=_f(b.coal_cut_kg[i] / 1e3),
            empty_power_kw=_f(b.no_load_energy_j[i] / dur / 1e3) if dur > 0 else None,
            mean_power_kw=_f(b.mean_power_w[i] / 1e3), peak_power_kw=_f(b.peak_power_w[i] / 1e3),
            energy_j=_f(b.energy_j[i]), specific_energy_kwh_per_t=_f(b.specific_energy_kwh_per_t[i]),
            steady_load_kg_per_m=_f(b.steady_load_kg_per_m[i]), peak_load_kg_per_m=_f(b.peak_load_kg_per_m[i]),
            max_chain_tension_kn=_f(b.max_chain_tension_n[i] / 1e3),
            drum_rate_kg_per_s=_f(b.drum_rate_kg_per_s[i]), drum_capacity_kg_per_s=_f(b.drum_capacity_kg_per_s[i]),
            trough_capacity_kg_per_m=_f(b.trough_capacity_kg_per_m[i]),
            sa_mm2=None if sa_mm2 is None else _f(sa_mm2[i]),
        ))
    return out


def _equipment(scenario, limits: DesignLimits, q_max) -> Table:
    f, c, d, co = scenario.face, scenario.conveyor, scenario.drives, scenario.coal
    direction = "uphill" if f.inclination_deg > 0 else ("downhill" if f.inclination_deg < 0 else "level")
    rows = [
        ("face", "length", fmt(f.length_m), "m"),
        ("face", "inclination (conveying)", f"{fmt(f.inclination_deg)} deg ({direction})", ""),
        ("face", "web depth × mining height", f"{fmt(f.web_depth_m)} × {fmt(f.mining_height_m)}", "m"),
        ("face", "coal density, bulk density", f"{fmt(co.density_kg_per_m3)}, {fmt(co.bulk_density_kg_per_m3)}", "kg/m³"),
        ("conveyor", "pan inner width × height × length",
         f"{fmt(c.pan_inner_width_m)} × {fmt(c.pan_height_m)} × {fmt(c.pan_length_m)}", "m"),
        ("conveyor", "chain", f"{c.chain_count} × {fmt(c.chain_wire_diameter_mm)} × {fmt(c.chain_pitch_mm)}", "mm"),
        ("conveyor", "chain mass (with flights)", fmt(c.chain_mass_kg_per_m), "kg/m"),
        ("conveyor", "breaking load per chain F_b", fmt(c.chain_breaking_load_kn), "kN"),
        ("conveyor", "usable strength n_c λ_u F_b", fmt(limits.tension_capacity_kn, fixed=0), "kN"),
        ("conveyor", "trough carrying capacity q_max", fmt(q_max), "kg/m"),
        ("drives", "drives (head + tail) × rated power",
         f"{d.drive_count} ({d.head_drive_count} + {d.drive_count - d.head_drive_count}) × "
         f"{fmt(d.drive_rated_power_kw)}", "kW"),
        ("drives", "installed power", fmt(limits.installed_kw), "kW"),
        ("drives", "spare-power coefficient k", fmt(d.spare_power_coefficient), "-"),
        ("drives", "drive efficiency η", fmt(d.drive_efficiency), "-"),
    ]
    return Table("summary-equipment", f"Face, conveyor and drives — scenario “{scenario.name}”",
                 ["item", "value"], [[Cell(f"{group}: {item}"), Cell(f"{value} {unit}")] for group, item, value, unit in rows])


def _points_table(points: list[DesignPoint]) -> Table:
    rows = [[Cell(p.label, sub=p.source), fmt(p.haulage_speed_m_per_min), fmt(p.chain_speed_m_per_min),
             fmt(p.drum_speed_r_per_min), fmt(p.pass_time_min, fixed=1), fmt(p.coal_cut_t, fixed=0)] for p in points]
    return Table("summary-points", "Operating points",
                 ["point and source", "v_q [m/min]", "v_j [m/min]", "n [r/min]", "pass time [min]", "coal cut [t]"],
                 rows)


def _checks_table(points: list[DesignPoint], lim: DesignLimits, q_max) -> Table:
    """One row per quantity, one column per point; a value with a limit is flagged, its use of the limit below it."""

    def row(name, limit_text, values, limits=None, upper=True, use=False):
        cells = [Cell(name, sub="" if limit_text == "—" else f"limit {limit_text}")]
        for p, (v, text) in zip(points, values):
            lo_hi = limits(p) if callable(limits) else limits
            if lo_hi is None or v is None:
                cells.append(Cell(text))
                continue
            lo, hi = lo_hi if isinstance(lo_hi, tuple) else ((None, lo_hi) if upper else (lo_hi, None))
            over = (hi is not None and v > hi * (1 + 1e-12)) or (lo is not None and v < lo * (1 - 1e-12))
            sub = f"{fmt(100.0 * v / hi, fixed=1)} % of the limit" if use and hi else ""
            cells.append(Cell(text, "over" if over else "ok", sub=sub))
        return cells

    def vals(attr, **kw):
        return [(getattr(p, attr), fmt(getattr(p, attr), **kw)) for p in points]

    def safety(p):
        s = p.max_chain_tension_kn
        return None if not s else lim.tension_capacity_kn / s

    on = lim.constraints_on
    off = {k: "" if v else " (constraint off)" for k, v in on.items()}
    goal = lim.production_goal_t_per_h
    rows = [
        row("power, conveyor empty (mean) [kW]", "—", vals("empty_power_kw", fixed=0)),
        row("power, loaded (mean over the pass) [kW]", "—", vals("mean_power_kw", fixed=0)),
        row("power at the worst moment (peak) [kW]",
            f"≤ {fmt(lim.peak_power_limit_kw, fixed=0)} kW = {lim.drive_count} × {fmt(lim.rated_power_per_drive_kw)} kW"
            f" ÷ k {fmt(lim.spare_power_coefficient)}{off['power']}",
            vals("peak_power_kw", fixed=0), lim.peak_power_limit_kw, use=True),
        row("max chain tension S_max [kN]",
            f"≤ {fmt(lim.tension_limit_kn, fixed=0)} kN = {fmt(lim.tension_capacity_kn, fixed=0)} kN ÷ SF_min "
            f"{fmt(lim.safety_factor_min)}{off['tension']}",
            vals("max_chain_tension_kn", fixed=0), lim.tension_limit_kn, use=True),
        row("chain safety factor SF [-], the same check", f"≥ {fmt(lim.safety_factor_min)}{off['tension']}",
            [(s, fmt(s, fixed=2)) for s in (safety(p) for p in points)]),
        row("peak load outside the loading zones [kg/m] (g_cap)", f"≤ q_max {fmt(q_max, fixed=1)} kg/m{off['capacity']}",
            vals("peak_load_kg_per_m", fixed=1), lambda p: p.trough_capacity_kg_per_m or q_max, use=True),
        row("steady load behind the shearer q_σ [kg/m], for information", "—",
            [(p.steady_load_kg_per_m, fmt(p.steady_load_kg_per_m, fixed=1)) for p in points]),
        row("drum loading max Q_d [kg/s]", f"≤ drum capacity ρ_b V_i(n){off['drum']}",
            vals("drum_rate_kg_per_s", fixed=1), lambda p: p.drum_capacity_kg_per_s, use=True),
        row("drum capacity ρ_b V_i(n) [kg/s]", "—", vals("drum_capacity_kg_per_s", fixed=1)),
        row("lump-coal area Sa [mm²]", f"{fmt(lim.sa_min_mm2, fixed=0)} … {fmt(lim.sa_max_mm2, fixed=0)} mm² (h6)",
            vals("sa_mm2", fixed=0), (lim.sa_min_mm2, lim.sa_max_mm2)),
        row("production, coal cut ÷ pass time [t/h]", f"≥ {fmt(goal, fixed=1)} t/h (h5)" if goal else "—",
            vals("production_t_per_h", fixed=1), goal, upper=False),
        row("energy per pass [kWh]", "—", vals("energy_kwh", fixed=1)),
        row("energy per pass [10⁹ J]", "—", [(p.energy_j, fmt(None if p.energy_j is None else p.energy_j / 1e9))
                                             for p in points]),
        row("energy per tonne [kWh/t]", "—", vals("specific_energy_kwh_per_t", fixed=3)),
    ]
    return Table("summary-checks", "Power, chain, trough, drums, lump coal and energy against their limits",
                 ["quantity [unit] and limit"] + [p.label for p in points], rows,
                 note="✖ over limit = outside the limit; ✔ = checked and within; below a value, its use of the "
                      "limit. The safety factor restates the chain-tension check and is not flagged twice. "
                      "Empty-conveyor power is the mean power of the same pass without coal.")


def _runs_table(checks: list[RunCheck]) -> Table:
    rows = [[Cell(c.run, sub=c.kind.value), Cell(c.quantity, sub=f"limit {c.limit_text}"),
             Cell(c.text, "" if c.over is None else ("over" if c.over else "ok")), Cell(c.where)] for c in checks]
    return Table("summary-runs", "Cycle, optimize --cycle and sweep runs against their limits",
                 ["run and kind of limit", "quantity [unit] and limit", "value", "where"], rows,
                 note="Every checked value of every cycle, optimize --cycle and sweep run; a sweep row gives the "
                      "worst of its points and how many points are outside the limit.")


def _fill_lump_area(scenario, points: list[DesignPoint]) -> None:
    """Sa of points that do not carry it (simulate), from the scenario's lump model at their speeds."""
    from scraperflow.adapter import lump_params
    from scraperflow.lump import lump_area_m2

    lp = lump_params(scenario)
    for p in points:
        if p.sa_mm2 is None:
            p.sa_mm2 = _f(lump_area_m2(lp, p.haulage_speed_m_per_min / 60.0, p.drum_speed_r_per_min / 60.0) * 1e6)


def summary_section(scenario, points: list[DesignPoint], *, origin: str,
                    run_checks: list[RunCheck] | None = None) -> Section:
    """The design summary of ``points`` (all of ``scenario``) and of the checks of the other runs.

    Every flagged cell of the summary's tables gives one line of ``warnings``, so the count of
    the warning list equals the sum of the tables' badges.
    """
    lim = limits_from_scenario(scenario)
    q_max = next((p.trough_capacity_kg_per_m for p in points if p.trough_capacity_kg_per_m), None)
    if q_max is None:
        from scraperflow.adapter import mech_params

        q_max = mech_params(scenario).trough_capacity_kg_per_m
    _fill_lump_area(scenario, points)
    sec = Section(key="summary", kind="summary", title="Design summary", intro=origin)
    sec.tables = [_equipment(scenario, lim, q_max)]
    if points:
        sec.tables += [_points_table(points), _checks_table(points, lim, q_max)]
        for row in sec.tables[2].rows:
            name = row[0].text
            for p, c in zip(points, row[1:]):
                if c.flag == "over":
                    sec.warnings.append(f"{p.label}: {name.split(' [')[0]} = {c.text} "
                                        f"{name.split('[')[-1].split(']')[0]} — {row[0].sub}")
    if run_checks:
        sec.tables.append(_runs_table(run_checks))
        for c in run_checks:
            if c.over:
                where = f" ({c.where})" if c.where else ""
                sec.warnings.append(f"{c.run}: {c.quantity} = {c.text}{where} — limit {c.limit_text}")
    return sec


def _over(value, limit, *, upper: bool = True) -> bool | None:
    if value is None or limit is None:
        return None
    return value > limit * (1 + 1e-12) if upper else value < limit * (1 - 1e-12)


def _off(lim: DesignLimits, name: str) -> str:
    return "" if lim.constraints_on.get(name, True) else " (constraint off)"


def cycle_checks(label: str, doc: dict, scenario) -> list[RunCheck]:
    """The checks of a ``scraperflow cycle`` run (``summary.json``) against the scenario's limits.

    Trough: the peak load over the stages (outside the loading zones, carried coal included) against
    q_max, the cycle's own check g_cap; power: the cycle's peak against N_d P_rated / k; chain: the largest
    tension against n_c λ_u F_b / SF_min; drum loading: the stage with the largest Q_d / ρ_b V_i(n);
    production: cycle production against ``limits.production_goal_t_per_h`` when set.
    """
    cyc = doc.get("cycle") or {}
    stages = doc.get("stages") or []
    lim = limits_from_scenario(scenario)
    out = []

    def stage_of(key):
        vals = [(s.get(key), s.get("name", "")) for s in stages if s.get(key) is not None]
        return max(vals)[1] if vals else ""

    q = _f(cyc.get("peak_load_kg_per_m"))
    cap = _f(cyc.get("trough_capacity_kg_per_m"))
    if q is not None and cap:
        out.append(RunCheck(label, LimitKind.TROUGH, "peak load, max over stages [kg/m]",
                            f"{fmt(q, fixed=1)} ({fmt(q / cap, fixed=2)}× q_max)",
                            f"≤ q_max {fmt(cap, fixed=1)} kg/m{_off(lim, 'capacity')}", _over(q, cap),
                            f"stage '{stage_of('peak_load_kg_per_m')}'"))
    pk = _f(cyc.get("peak_power_kw"))
    if pk is not None:
        out.append(RunCheck(label, LimitKind.POWER, "peak power, total [kW]", fmt(pk, fixed=0),
                            f"≤ {fmt(lim.peak_power_limit_kw, fixed=0)} kW = {lim.drive_count} × "
                            f"{fmt(lim.rated_power_per_drive_kw)} kW ÷ k {fmt(lim.spare_power_coefficient)}"
                            f"{_off(lim, 'power')}", _over(pk, lim.peak_power_limit_kw),
                            f"stage '{stage_of('peak_power_kw')}'"))
    t = _f(cyc.get("max_chain_tension_kn"))
    if t is not None:
        out.append(RunCheck(label, LimitKind.CHAIN, "max chain tension S_max [kN]",
                            f"{fmt(t, fixed=0)} (SF {fmt(lim.tension_capacity_kn / t, fixed=2) if t else '—'})",
                            f"≤ {fmt(lim.tension_limit_kn, fixed=0)} kN (SF ≥ {fmt(lim.safety_factor_min)})"
                            f"{_off(lim, 'tension')}", _over(t, lim.tension_limit_kn),
                            f"stage '{stage_of('max_chain_tension_kn')}'"))
    drum = [(s["max_drum_rate_kg_per_s"] / s["drum_capacity_kg_per_s"], s) for s in stages
            if s.get("max_drum_rate_kg_per_s") is not None and s.get("drum_capacity_kg_per_s")]
    if drum:
        ratio, st = max(drum, key=lambda rs: rs[0])
        out.append(RunCheck(label, LimitKind.DRUM, "drum loading max Q_d [kg/s]",
                            fmt(st["max_drum_rate_kg_per_s"], fixed=1),
                            f"≤ drum capacity {fmt(st['drum_capacity_kg_per_s'], fixed=1)} kg/s{_off(lim, 'drum')}",
                            _over(ratio, 1.0), f"stage '{st.get('name', '')}'"))
    prod = _f(cyc.get("production_t_per_h"))
    goal = lim.production_goal_t_per_h
    if prod is not None and goal:
        out.append(RunCheck(label, LimitKind.PRODUCTION, "cycle production [t/h]", fmt(prod, fixed=1),
                            f"≥ {fmt(goal, fixed=1)} t/h (h5)", _over(prod, goal, upper=False), "whole cycle"))
    return out


def optimize_cycle_checks(label: str, doc: dict, scenario) -> list[RunCheck]:
    """The checks of the points of an ``optimize --cycle`` run (``optimize_cycle_run.json``).

    Each point (original, A, B, C) is checked as the optimisation constrains it: the peak load
    against q_max (g_cap), the peak power, the chain tension, Sa at the cutting stage against the
    h6 window and the cycle production against the run's production goal (h5).
    """
    lim = limits_from_scenario(scenario)
    st = doc.get("settings") or {}
    goal = _f(st.get("production_goal_t_per_h")) or lim.production_goal_t_per_h
    pts = doc.get("points") or {}
    out = []
    for key in [k for k in ("original", "A", "B", "C") if k in pts] + [k for k in pts if k not in ("original", "A", "B", "C")]:
        p = pts[key]
        if not isinstance(p, dict):
            continue
        who = f"{label}, point {key}"
        load, cap = _f(p.get("peak_load_kg_per_m")), _f(p.get("trough_capacity_kg_per_m"))
        if load is not None and cap:
            out.append(RunCheck(who, LimitKind.TROUGH, "peak load outside the loading zones [kg/m]",
                                f"{fmt(load, fixed=1)} ({fmt(load / cap, fixed=2)}× q_max)",
                                f"≤ q_max {fmt(cap, fixed=1)} kg/m (g_cap of optimize --cycle)", _over(load, cap)))
        pk = _f(p.get("peak_power_kw"))
        if pk is not None:
            out.append(RunCheck(who, LimitKind.POWER, "peak power, total [kW]", fmt(pk, fixed=0),
                                f"≤ {fmt(lim.peak_power_limit_kw, fixed=0)} kW = N_d P_rated ÷ k",
                                _over(pk, lim.peak_power_limit_kw)))
        t = _f(p.get("max_chain_tension_kn"))
        if t is not None:
            out.append(RunCheck(who, LimitKind.CHAIN, "max chain tension S_max [kN]", fmt(t, fixed=0),
                                f"≤ {fmt(lim.tension_limit_kn, fixed=0)} kN (SF ≥ {fmt(lim.safety_factor_min)})",
                                _over(t, lim.tension_limit_kn)))
        sa = _f(p.get("sa_mm2"))
        if sa is not None:
            out.append(RunCheck(who, LimitKind.LUMP, "lump-coal area Sa at the cutting stage [mm²]", fmt(sa, fixed=0),
                                f"{fmt(lim.sa_min_mm2, fixed=0)} … {fmt(lim.sa_max_mm2, fixed=0)} mm² (h6)",
                                _over(sa, lim.sa_max_mm2) or _over(sa, lim.sa_min_mm2, upper=False)))
        prod = _f(p.get("production_t_per_h"))
        if prod is not None and goal:
            out.append(RunCheck(who, LimitKind.PRODUCTION, "cycle production [t/h]", fmt(prod, fixed=1),
                                f"≥ {fmt(goal, fixed=1)} t/h (h5)", _over(prod, goal, upper=False)))
    return out


#: Sweep responses each kind of limit is checked with: (value column, limit column or None, its g column).
_SWEEP_CHECKS = (
    (LimitKind.TROUGH, "peak load outside the loading zones [kg/m]", "peak_load_kg_per_m", "g_cap"),
    (LimitKind.POWER, "peak power, total [kW]", "peak_power_kw", "g_pow"),
    (LimitKind.CHAIN, "max chain tension S_max [kN]", "max_chain_tension_kn", "g_ten"),
    (LimitKind.DRUM, "drum loading max Q_d [kg/s]", "drum_rate_kg_per_s", "g_drum"),
)


def sweep_checks(label: str, frame, spec: dict, base) -> list[RunCheck]:
    """The checks of a ``sweep`` folder's points (``results.parquet``) against their limits.

    Each point's limits come from its own scenario (the base scenario with the point's varied
    inputs), so a sweep over the drives or the chain is checked against the right limit. A kind of
    limit is checked when its response is kept (or its ``g_*`` constraint); otherwise the row
    says which output to keep. The row gives the worst point and the count outside the limit.
    Sa is not a sweep response: the lump window is not checked for sweeps.
    """
    import numpy as np

    from scraperflow.adapter import mech_params
    from scraperflow.scenario import scenario_from_dict

    ok = frame[frame["status"] == "ok"] if "status" in frame.columns else frame
    n = len(ok)
    keys = [k for k in (spec.get("parameters") or {}) if "." in k and not k.startswith("speeds.")]
    base_dump = base.model_dump()
    limits = {}

    def limits_of(row_values: tuple):
        if row_values not in limits:
            data = {sec: dict(v) if isinstance(v, dict) else v for sec, v in base_dump.items()}
            for k, v in zip(keys, row_values):
                sec, name = k.split(".")
                data[sec][name] = float(v)
            sc = scenario_from_dict(data)
            lim = limits_from_scenario(sc)
            limits[row_values] = {"peak_load_kg_per_m": mech_params(sc).trough_capacity_kg_per_m,
                                  "peak_power_kw": lim.peak_power_limit_kw,
                                  "max_chain_tension_kn": lim.tension_limit_kn,
                                  "production_t_per_h": lim.production_goal_t_per_h}
        return limits[row_values]

    per_point = [limits_of(tuple(float(r[k]) for k in keys)) for _, r in ok.iterrows()] if keys else \
        [limits_of(())] * n
    out = []
    for kind, quantity, col, gcol in _SWEEP_CHECKS:
        if n == 0:
            break
        if col in ok.columns and (col in per_point[0] or col == "drum_rate_kg_per_s"):
            v = ok[col].to_numpy(dtype=float)
            if col == "drum_rate_kg_per_s":
                if "drum_capacity_kg_per_s" not in ok.columns:
                    if gcol not in ok.columns:
                        out.append(RunCheck(label, kind, quantity, "not checked", "keep drum_capacity_kg_per_s or g_drum",
                                            None))
                        continue
                    lim_v = v / (1.0 + ok[gcol].to_numpy(dtype=float))
                else:
                    lim_v = ok["drum_capacity_kg_per_s"].to_numpy(dtype=float)
            else:
                lim_v = np.array([pp[col] for pp in per_point], dtype=float)
            ratio = v / lim_v
            i = int(np.nanargmax(ratio))
            n_over = int(np.sum(ratio > 1 + 1e-12))
            same = np.allclose(lim_v, lim_v[0])
            unit = quantity.split("[")[-1].rstrip("]")
            out.append(RunCheck(label, kind, quantity, f"{fmt(v[i], fixed=1)} (worst point, {fmt(ratio[i], fixed=2)}× "
                                                       "its limit)",
                                f"≤ {fmt(lim_v[i], fixed=1)} {unit}" + ("" if same else " at that point (varies with the inputs)"),
                                n_over > 0, f"{n_over} of {n} points over, worst {ok['point_id'].iloc[i]}"
                                if "point_id" in ok.columns else f"{n_over} of {n} points over"))
        elif gcol in ok.columns:
            g = ok[gcol].to_numpy(dtype=float)
            i = int(np.nanargmax(g))
            n_over = int(np.sum(g > 0))
            out.append(RunCheck(label, kind, f"{gcol}, {quantity.split(' [')[0]} [-]", f"{fmt(g[i], fixed=3)} (worst point)",
                                "g ≤ 0", n_over > 0, f"{n_over} of {n} points over"))
        else:
            out.append(RunCheck(label, kind, quantity, "not checked", f"keep {col} or {gcol} in outputs.keep", None))
    goal = per_point[0]["production_t_per_h"] if n else None
    if goal and {"coal_cut_kg", "pass_time_s"} <= set(ok.columns):
        prod = ok["coal_cut_kg"].to_numpy(dtype=float) / 1e3 / (ok["pass_time_s"].to_numpy(dtype=float) / 3600.0)
        i = int(np.nanargmin(prod))
        n_over = int(np.sum(prod < goal * (1 - 1e-12)))
        out.append(RunCheck(label, LimitKind.PRODUCTION, "pass production [t/h]", f"{fmt(prod[i], fixed=1)} (worst point)",
                            f"≥ {fmt(goal, fixed=1)} t/h (h5)", n_over > 0, f"{n_over} of {n} points under"))
    return out


def empty_summary(reason: str) -> Section:
    return Section(key="summary", kind="summary", title="Design summary", intro=reason)
