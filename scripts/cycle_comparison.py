"""The headline comparison: the case-study face run at EQUAL production (docs/operation.md, README).

Rows, all on the bidirectional cycle of the case-study face, periodic state, production held at
the cycle production of the original constant speeds (v_q 6 m/min, v_j 40 m/min, n 35 r/min,
snake at 0.3 v_q, 60 s reversals):

1. original constant speeds;
2. optimised constant speeds: one v_q, v_j, n for every stage (NSGA-II-ARSBX, N = 100, G = 200),
   the point of least kWh/t of the front;
3. optimised per-stage speeds: cut v_q, snake v_q, n, cut v_j, snake v_j, cleanup v_j (same run
   settings), the point of least kWh/t;
4. optimised breakpoints schedule: the per-stage variables plus, within every cut stage, a
   ramp-limited change of the cut v_j (its end speed and the breakpoint as a fraction of the stage
   are variables too; 8 variables; ramps at ``cycle.chain_acceleration_m_per_s2`` = 0.05 m/s²);
5. load-following chain speed (the cycle's ``load-following`` schedule: steady load ≤ 0.9 q_max,
   30–100 m/min, 0.05 m/s² ramps) on the original haulage and drum speeds;
6. load-following chain speed on the haulage and drum speeds of row 3;
7. optimised load-following schedule: cut v_q, snake v_q, n plus the schedule's target fill ψ_t
   and minimum chain speed v_min as variables (5 variables; v_max 100 m/min, 0.05 m/s² ramps), the
   chain speed of every stage from the candidate's load-following schedule (``--lf-pop``,
   ``--lf-gens``: its own budget, default the others').

The optimisations run with production in [goal, 1.001 goal] (so the rows are at equal production
to 0.1 %) and every constraint of the physical profile (h6 on Sa, g_cap on the peak load of every
stage, g_pow, g_ten). Each row is evaluated by the closed form (scraperflow.cycle.fast) and
checked on the dynamic cycle (finite volumes, warm-up to the periodic state): the table prints both
energies. kWh per shift: 8 h of cycles at the row's production (periodic state).

With ``--seeds 0,1,2`` every optimised row runs once per seed: the table gives the median kWh/t
and its spread (min–max over the seeds), the other columns are those of the median seed's point,
and every seed's point is checked on the dynamic cycle (the worst deviation is printed).

Run: ``PYTHONPATH=src .venv/bin/python scripts/cycle_comparison.py [--pop 100 --gens 200 --seeds 0,1,2]
[--transport flight_spill|constant_ratio] [--out FILE.md]``
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from scraperflow.adapter import cut_params, lump_params, mech_params
from scraperflow.cycle.dynamic import run_cycle
from scraperflow.cycle.evaluate import evaluate_schedule
from scraperflow.cycle.fast_builtin import (
    chain_schedule,
    cycle_settings,
    load_following_chain_schedule,
    stages_with_speeds,
    template,
)
from scraperflow.cycle.schedule import (
    ScheduleKind,
    load_following_schedule,
    stage_schedule,
)
from scraperflow.cycle.setup import load_following_settings
from scraperflow.lump import lump_area_m2
from scraperflow.optimize.cycle_problem import (
    production_goal_t_per_h,
    scenario_speeds,
    type_speeds,
)
from scraperflow.optimize.cycle_run import optimize_cycle
from scraperflow.scenario import case_study

SHIFT_H = 8.0
CYCLE = "bidirectional"


def dynamic_cycle(c, p, stages, schedule):
    """The dynamic cycle in its periodic state (warm-up from empty, then until the load repeats)."""
    m0 = run_cycle(stages, schedule, c, p, None, assemble=False).final_kg_per_m
    for _ in range(4):
        run = run_cycle(stages, schedule, c, p, m0)
        scale = max(float(np.max(run.initial_kg_per_m)), 1e-300)
        if float(np.max(np.abs(run.final_kg_per_m - run.initial_kg_per_m))) / scale <= 1e-9:
            break
        m0 = run.final_kg_per_m
    return run


def row(label, sc, stages, schedule, cut_vq, drum_n):
    c, p = cut_params(sc), mech_params(sc)
    fast = evaluate_schedule(c, p, stages, schedule)
    dyn = dynamic_cycle(c, p, stages, schedule)
    e_dyn = sum(s.energy_j for s in dyn.stages)
    coal = float(fast.coal_cut_kg[0])
    sa = float(lump_area_m2(lump_params(sc), np.array([cut_vq]), np.array([drum_n]))[0] * 1e6)
    g = fast.constraints
    viol = [n for n in ("g_cap", "g_pow", "g_ten") if float(np.asarray(getattr(g, n))[0]) > 0]
    if not (sc.limits.sa_min_mm2 <= sa <= sc.limits.sa_max_mm2):
        viol.append("h6")
    vj = schedule.speeds_m_per_s * 60
    return dict(label=label, kwh_t=float(fast.specific_energy_kwh_per_t[0]), kwh_t_dyn=e_dyn / 3.6e6 / (coal / 1e3),
                w_rel=float(fast.energy_j[0]) / e_dyn - 1.0, production=float(fast.production_t_per_h[0]),
                peak_kw=float(fast.peak_electrical_power_w[0]) / 1e3,
                peak_kw_dyn=max(s.peak_electrical_power_w for s in dyn.stages) / 1e3,
                load_cap=float(fast.peak_load_kg_per_m[0]) / p.trough_capacity_kg_per_m,
                load_cap_dyn=max(s.peak_load_kg_per_m for s in dyn.stages) / p.trough_capacity_kg_per_m,
                no_load=float(fast.no_load_energy_j[0] / fast.energy_j[0]), sa=sa, vj=(vj.min(), vj.max()),
                feasible=not viol, violated=viol)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pop", type=int, default=100)
    ap.add_argument("--gens", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--seeds", type=str, default=None, help="comma-separated seeds (overrides --seed)")
    ap.add_argument("--lf-pop", type=int, default=None, help="population of the load-following run (default --pop)")
    ap.add_argument("--lf-gens", type=int, default=None, help="generations of the load-following run (default --gens)")
    ap.add_argument("--out", type=Path, default=None, help="also write the markdown table here")
    ap.add_argument("--transport", choices=["flight_spill", "constant_ratio"], default=None,
                    help="coal.transport_model (default: the scenario's, flight spill)")
    args = ap.parse_args()
    seeds = [int(x) for x in args.seeds.split(",")] if args.seeds else [args.seed]
    lf_pop, lf_gens = args.lf_pop or args.pop, args.lf_gens or args.gens
    t0 = time.perf_counter()
    sc = case_study(args.transport)
    print(f"transport: {sc.coal.transport_model.value}; N = {args.pop}, G = {args.gens}, seeds {seeds}")
    c = cut_params(sc)
    goal = production_goal_t_per_h(sc, CYCLE)
    base, roles = template(CYCLE, c.length_m, cycle_settings(sc))
    s = sc.speeds
    rows = []
    orig = scenario_speeds(sc)
    st0 = stages_with_speeds(base, roles, orig)
    rows.append(row("original constant speeds", sc, st0, stage_schedule(st0, ScheduleKind.CONSTANT),
                    s.haulage_speed_m_per_min, s.drum_speed_r_per_min))
    best = {}
    lf = load_following_settings(sc)
    timings = {}

    def optimised(mode, label, pop, gens):
        runs = [optimised_seed(mode, label, pop, gens, seed) for seed in seeds]
        order = np.argsort([r["kwh_t"] for r in runs])
        med = runs[int(order[len(runs) // 2])]
        med["kwh_t_all"] = [r["kwh_t"] for r in runs]
        med["w_rel_all"] = [r["w_rel"] for r in runs]
        med["feasible_all"] = [r["feasible"] for r in runs]
        best[mode] = med.pop("_state")
        for r in runs:
            r.pop("_state", None)
        return med

    def optimised_seed(mode, label, pop, gens, seed):
        w0, c0 = time.perf_counter(), time.process_time()
        res = optimize_cycle(sc, CYCLE, mode=mode, population_size=pop, generations=gens, seed=seed,
                             production_band=1e-3)
        timings[(mode, seed)] = (time.perf_counter() - w0, time.process_time() - c0, pop, gens)
        p = res.points["C"]
        names = res.front.variable_names
        x = np.array([[p.variables[n] for n in names]])
        sp = type_speeds(x, names, sc)
        st = stages_with_speeds(base, roles, sp)
        sched = (load_following_chain_schedule(st, sp, c, lf) if sp.has_load_following
                 else chain_schedule(st, roles, sp, sc.cycle.chain_acceleration_m_per_s2))
        r = row(label, sc, st, sched, float(sp.cut_haulage_m_per_s[0] * 60), float(sp.drum_speed_r_per_s[0] * 60))
        r["variables"] = p.variables
        r["on_bounds"] = p.on_bounds
        r["seed"] = seed
        r["_state"] = (st, sp)
        return r

    for mode, label in (("constant", "optimised constant speeds"), ("per_stage", "optimised per-stage speeds"),
                        ("breakpoints", "optimised breakpoints schedule (per-stage speeds, cut v_j with a breakpoint)")):
        rows.append(optimised(mode, label, args.pop, args.gens))
    rows.append(row("load-following chain speed (original v_q, n)", sc, st0, load_following_schedule(st0, c, lf),
                    s.haulage_speed_m_per_min, s.drum_speed_r_per_min))
    st, sp = best["per_stage"]
    rows.append(row("load-following chain speed (per-stage optimised v_q, n)", sc, st,
                    load_following_schedule(st, c, lf), float(sp.cut_haulage_m_per_s[0] * 60),
                    float(sp.drum_speed_r_per_s[0] * 60)))
    rows.append(optimised("load_following", "optimised load-following schedule (v_q, n per type, ψ_t, v_min)",
                          lf_pop, lf_gens))
    ref = rows[0]["kwh_t"]
    lines = [
        f"Case-study face, {CYCLE} cycle, periodic state; production held at {goal:.1f} t/h (the original speeds' "
        f"cycle production; optimised rows within +0.1 %); shift = {SHIFT_H:g} h of cycles. kWh/t and peaks from the "
        "closed form, checked on the dynamic cycle (dyn.).",
        "",
        "| operation | kWh/t (median) | spread over seeds | kWh/t dyn. | kWh per shift | saving vs original | "
        "production t/h | peak power kW | peak load / capacity | no-load share | v_j range m/min | Sa mm² | feasible |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        shift = r["kwh_t"] * r["production"] * SHIFT_H
        allk = r.get("kwh_t_all")
        spread = f"{min(allk):.4f}–{max(allk):.4f} ({len(allk)} seeds)" if allk else "—"
        lines.append(
            f"| {r['label']} | {r['kwh_t']:.4f} | {spread} | {r['kwh_t_dyn']:.4f} | {shift:,.0f} | "
            f"{100 * (1 - r['kwh_t'] / ref):+.1f} % | {r['production']:.1f} | {r['peak_kw']:.0f} | "
            f"{r['load_cap']:.2f} (dyn. {r['load_cap_dyn']:.2f}) | {100 * r['no_load']:.0f} % | "
            f"{r['vj'][0]:.1f}–{r['vj'][1]:.1f} | {r['sa']:.0f} | "
            f"{'yes' if r['feasible'] else 'no: ' + ', '.join(r['violated'])} |")
    lines.append("")
    for r in rows:
        if "variables" in r:
            ob = ", ".join(f"{n} ({b})" for n, b in r["on_bounds"]) or "none"
            lines.append(f"- {r['label']} (median seed {r['seed']}): "
                         + ", ".join(f"{k} = {v:.2f}" for k, v in r["variables"].items()) + f"; on a bound: {ob}")
    worst = max(max((abs(w) for w in r.get("w_rel_all", [r["w_rel"]])), default=0.0) for r in rows)
    lines.append(f"- fast cycle vs dynamic cycle, energy per cycle, every seed's point: worst {worst:.1e} relative")
    infeasible = [f"{r['label']}" for r in rows if "feasible_all" in r and not all(r["feasible_all"])]
    lines.append("- seeds with an infeasible best point: " + (", ".join(infeasible) or "none"))
    for (mode, seed), (wall, cpu, pop, gens) in timings.items():
        lines.append(f"- {mode}, seed {seed}: N = {pop}, G = {gens}; {wall:.0f} s wall, {cpu:.0f} s CPU")
    lines.append(f"- run: seeds {seeds}; {time.perf_counter() - t0:.0f} s in all; load average "
                 + " ".join(f"{v:.2f}" for v in os.getloadavg()))
    text = "\n".join(lines)
    print(text)
    if args.out is not None:
        args.out.write_text(text + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
