"""The report section of a ``scraperflow cycle`` run folder (``summary.json`` with ``"command": "cycle"``).

Cycle totals checked against their limits, one row per stage (what the shearer does, speeds,
coal, energy, kWh/t, peaks and the worst check), the checks of the cycle, the chain-speed
pieces of a schedule, the three cycle figures, settings, versions and warnings.
"""

from __future__ import annotations

from pathlib import Path

from scraperflow.report.model import Cell, Section, Table, fmt

#: Captions of the figures ``scraperflow cycle`` writes.
CYCLE_FIGURE_TITLES = {
    "cycle_load_map.png": "Coal load M(x, t) over the cycle, with the shearer path",
    "cycle_power.png": "Drive power over the cycle, by stage",
    "cycle_chain_speed.png": "Chain speed over the cycle, with the coal on the conveyor",
}

_TOTALS = (
    ("cycle time", "cycle_time_min", "min", dict(fixed=1), None),
    ("coal cut", "coal_cut_t", "t", dict(fixed=1), None),
    ("coal delivered", "delivered_t", "t", dict(fixed=1), None),
    ("cycle production", "production_t_per_h", "t/h", dict(fixed=1), None),
    ("energy per cycle", "energy_kwh", "kWh", dict(fixed=1), None),
    ("energy per cycle", "energy_j", "J", dict(digits=4, sci=True), None),
    ("specific energy", "specific_energy_kwh_per_t", "kWh/t", dict(fixed=4), None),
    ("no-load energy", "no_load_energy_kwh", "kWh", dict(fixed=1), None),
    ("no-load share", "no_load_share", "-", dict(fixed=3), None),
    ("mean chain speed", "mean_chain_speed_m_per_min", "m/min", dict(fixed=1), None),
    ("peak load (dynamic; the trough check g_cap)", "peak_load_kg_per_m", "kg/m", dict(fixed=1),
     "trough_capacity_kg_per_m"),
    ("steady load behind the shearer, max over stages", "steady_load_max_kg_per_m", "kg/m", dict(fixed=1), None),
    ("peak power, total", "peak_power_kw", "kW", dict(fixed=0), "installed_power_kw"),
    ("peak power per drive", "peak_power_per_drive_kw", "kW", dict(fixed=0), None),
    ("max chain tension", "max_chain_tension_kn", "kN", dict(fixed=0), "chain_tension_limit_kn"),
    ("min chain safety factor", "min_chain_safety_factor", "-", dict(fixed=2), None),
    ("mass balance residual", "mass_balance_residual_rel", "rel.", dict(digits=2, sci=True), None),
)


def _limit_cell(value, limit, kw) -> Cell:
    """The value, flagged when above its limit, with the limit on a second line."""
    if value is None:
        return Cell("—")
    if limit is None:
        return Cell(fmt(value, **kw))
    over = float(value) > float(limit)
    return Cell(fmt(value, **kw), "over" if over else "ok", sub=f"limit {fmt(limit, **kw)}")


def cycle_section(folder: Path, doc: dict, key: str, figures, versions) -> Section:
    """The section of one cycle run folder.

    Parameters
    ----------
    folder : Path
    doc : dict
        ``summary.json``.
    key : str
        Section key (``run<N>``).
    figures, versions : callable
        The report's figure loader ``(folder, names) -> list[Figure]`` and version reader.
    """
    cyc = doc.get("cycle") or {}
    stages = doc.get("stages") or []
    name = (doc.get("scenario") or {}).get("name", "")
    sec = Section(key=key, kind="cycle", title=f"cycle — {cyc.get('cycle', '')} {name}".rstrip(), folder=str(folder),
                  intro="A cut cycle on the dynamic model (MODEL.md §14): stages with the load carried over "
                        "between them, reversals and idle time as no-load running, in the periodic state of a "
                        "running face unless started empty.")
    warm = cyc.get("warmup_cycles")
    sec.settings = [("profile", str(doc.get("profile", "—"))), ("scenario", name or "—"),
                    ("cycle", str(cyc.get("cycle", "—"))),
                    ("chain-speed schedule", str(cyc.get("chain_speed_schedule", "—"))),
                    ("initial load", "empty conveyor" if cyc.get("from_empty") else
                     f"periodic, after {warm} warm-up cycle(s) (residual {fmt(cyc.get('periodic_residual_rel'), 2, sci=True)})"),
                    ("coal on the conveyor at the start", f"{fmt(cyc.get('on_conveyor_start_t'), fixed=1)} t"),
                    ("stages / solver pieces", f"{len(stages)} / {cyc.get('pieces', '—')}"),
                    ("runtime", f"{fmt(cyc.get('runtime_s'), fixed=2)} s")]
    rows = []
    spare = ((doc.get("scenario") or {}).get("drives") or {}).get("spare_power_coefficient")
    for label, k, unit, kw, lim in _TOTALS:
        if k in cyc:
            limit = cyc.get(lim) if lim else None
            cell = _limit_cell(cyc.get(k), limit, kw)
            if lim == "installed_power_kw" and limit is not None and spare:  # the check g_pow: k P_peak <= N_d P_r
                cell = _limit_cell(cyc.get(k), float(limit) / float(spare), kw)
                cell = Cell(cell.text, cell.flag, sub=f"{cell.sub} = {fmt(limit, **kw)} installed ÷ k {fmt(spare)}")
            rows.append([Cell(label), cell, Cell(unit)])
    sec.tables.append(Table(f"{key}-totals", "Cycle totals (flagged where over the limit)", ["quantity", "value", "unit"],
                            rows))
    srows = []
    cap = cyc.get("trough_capacity_kg_per_m")
    for s in stages:
        cons = s.get("constraints") or {}
        worst = max(cons.items(), key=lambda kv: kv[1]) if cons else None
        vj_lo, vj_hi = s.get("chain_speed_min_m_per_min"), s.get("chain_speed_max_m_per_min")
        vj = fmt(vj_lo, fixed=1) if vj_lo == vj_hi else f"{fmt(vj_lo, fixed=1)}–{fmt(vj_hi, fixed=1)}"
        srows.append([
            Cell(str(s.get("index", "") + 1 if isinstance(s.get("index"), int) else "")),
            Cell(str(s.get("name", ""))), Cell(str(s.get("kind", ""))),
            Cell(f"{fmt(s.get('from_m'), fixed=0)} → {fmt(s.get('to_m'), fixed=0)}"),
            Cell(fmt(s.get("haulage_speed_m_per_min"), fixed=2)), Cell(vj),
            Cell(fmt((s.get("duration_s") or 0) / 60.0, fixed=1)), Cell(fmt(s.get("coal_cut_t"), fixed=1)),
            Cell(fmt(s.get("energy_kwh"), fixed=1)),
            Cell(fmt(s.get("specific_energy_kwh_per_t"), fixed=3) if (s.get("coal_cut_t") or 0) > 0 else "—"),
            _limit_cell(s.get("peak_load_kg_per_m"), cap, dict(fixed=0)),
            Cell(fmt(s.get("peak_power_kw"), fixed=0)), Cell(fmt(s.get("max_chain_tension_kn"), fixed=0)),
            Cell(f"{worst[0]} {fmt(worst[1], fixed=3)}" if worst else "—",
                 ("over" if worst[1] > 0 else "ok") if worst else ""),
        ])
    sec.tables.append(Table(
        f"{key}-stages", "Stages", ["#", "stage", "kind", "shearer x [m]", "v_q [m/min]", "v_j [m/min]",
                                    "duration [min]", "coal [t]", "energy [kWh]", "kWh/t", "peak load [kg/m]",
                                    "peak power [kW]", "max tension [kN]", "worst check g [-]"], srows))
    cons = cyc.get("constraints") or {}
    if cons:
        sec.tables.append(Table(f"{key}-constraints", "Checks over the cycle, worst stage (feasible when g ≤ 0)",
                                ["constraint", "g [-]", "status"],
                                [[Cell(k), Cell(fmt(v)), Cell("violated" if v > 0 else "within",
                                                              "over" if v > 0 else "ok")] for k, v in cons.items()]))
    pieces = doc.get("chain_speed_pieces") or []
    if 1 < len(pieces) <= 60 and len({p.get("chain_speed_m_per_min") for p in pieces}) > 1:
        sec.tables.append(Table(f"{key}-schedule", "Chain-speed schedule (pieces)", ["from [min]", "to [min]", "v_j [m/min]"],
                                [[Cell(fmt(p.get("t0_s", 0) / 60.0, fixed=2)), Cell(fmt(p.get("t1_s", 0) / 60.0, fixed=2)),
                                  Cell(fmt(p.get("chain_speed_m_per_min"), fixed=1))] for p in pieces]))
    binding = cyc.get("binding_constraint")
    warnings = []
    for w in doc.get("warnings") or []:
        warnings.append(w.get("message", str(w)) if isinstance(w, dict) else str(w))
    if binding and (cyc.get("binding_value") or 0) > 0:
        warnings.append(f"{binding} exceeded (g = {fmt(cyc.get('binding_value'), fixed=3)}) in stage "
                        f"'{cyc.get('binding_stage', '')}'")
    sec.warnings = warnings
    sec.figures = figures(folder, list(CYCLE_FIGURE_TITLES))
    sec.versions = versions(doc)
    return sec
