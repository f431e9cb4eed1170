"""``scraperflow report --reproduce``: the paper's Tables 4, 8, 10, 11 and 12 beside scraperflow's
numbers, with the differences explained (docs/model.md §13, docs/dem.md).

What runs (a few seconds): the fast evaluator at the Table-8 and Table-10 points, the RSM fits
of Tables 11/12 on the paper's Table 10, and the NSGA-II-ARSBX optimisation on the paper's own
surfaces (V14: energy by ``rsm_table11``, Sa by the Table-10 law, h6 only, N = 100, G = 200,
seed 0). Table 4 needs DEM runs (≈ 40 min); it is shown beside the recorded result of
``benchmarks/bench_dem_validation.py``, and a ``validate`` folder given to the report is shown
in its own section.

The same :class:`Reproduction` renders the HTML part of the report and docs/reproduction.md
(:func:`to_markdown`), which is therefore generated and cannot drift from the code.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from scraperflow.report.model import Cell, Table, fmt, inline_markdown

DATA = Path(__file__).resolve().parent / "data"
SOURCE = ("Lu Q., Chen Y., Cao X., Xie T., Mao Q., Leng J. (2025), *Dynamic Coal Flow-Based Energy "
          "Consumption Optimization of Scraper Conveyor*, Appl. Sci. 15(13) 7366, "
          "https://doi.org/10.3390/app15137366")
#: The Table-8 points of the paper, in its order.
T8_ORDER = ("B", "C", "A", "original")


@dataclass
class Part:
    """One paper table (or group) beside scraperflow's numbers."""

    key: str
    title: str
    lead: str
    tables: list[Table]
    explanations: list[str] = field(default_factory=list)
    tests: list[str] = field(default_factory=list)


@dataclass
class Reproduction:
    title: str
    intro: str
    overview: Table
    parts: list[Part]
    not_reproduced: list[str]


def read_paper(name: str) -> list[dict[str, str]]:
    """Rows of a paper table as printed (CSV shipped in ``scraperflow/report/data``)."""
    with open(DATA / name, encoding="utf-8") as fh:
        return list(csv.DictReader(line for line in fh if not line.startswith("#")))


def _source_key(printed: str) -> str:
    """'A (Vq)' -> 'A', 'A2' -> 'A^2', 'Cor Total' -> 'Cor Total'."""
    s = printed.split("(")[0].strip()
    m = re.fullmatch(r"([A-C])2", s)
    return f"{m.group(1)}^2" if m else s


def _close(a: float, b: float, rel: float, abs_: float = 0.0) -> bool:
    return abs(a - b) <= max(rel * abs(b), abs_)


# ------------------------------------------------------------------------------------ Tables 10-12
def _fit_table10(response: str, model: str):
    from scraperflow.rsm.anova import anova
    from scraperflow.rsm.design import Design, factors_from_scenario
    from scraperflow.rsm.fit import fit_response_surface
    from scraperflow.rsm.runs import read_runs
    from scraperflow.scenario import case_study

    runs = read_runs(DATA / "table10_bbd.csv", [response])
    design = Design.from_natural(factors_from_scenario(case_study()), runs.natural)
    fit = fit_response_surface(design, runs.response(response), model=model, transform="sqrt", response=response,
                               response_unit="J" if response == "energy_j" else "mm²")
    return fit, anova(fit)


def _anova_part_table(key: str, printed: list[dict], table, ss_col: str, unit: str, title: str) -> Table:
    rows = []
    for pr in printed:
        r = table.row(_source_key(pr["source"]))
        ss_p = float(pr[ss_col])
        ok = (abs(r.sum_of_squares) <= 1e-6) if ss_p == 0 else _close(r.sum_of_squares, ss_p, 5e-4)
        f_p = float(pr["f_value"]) if pr["f_value"] else None
        if f_p is not None:
            ok = ok and abs(r.f_value - f_p) <= 0.02 + 5e-4 * abs(f_p)
        p_txt = pr["p_value_printed"]
        if p_txt:
            ok = ok and (r.p_value < 1e-4 if p_txt.startswith("<") else abs(r.p_value - float(p_txt)) <= 1e-4)
        rows.append([pr["source"], fmt(ss_p), fmt(r.sum_of_squares), pr["df"], str(r.df),
                     fmt(f_p) if f_p is not None else "—", fmt(r.f_value) if f_p is not None else "—",
                     p_txt or "—", ("< 0.0001" if r.p_value < 1e-4 else f"{r.p_value:.4f}") if p_txt else "—",
                     "yes" if ok else "no"])
    return Table(key, title, ["source", f"SS paper [{unit}]", f"SS scraperflow [{unit}]", "df paper", "df ours",
                              "F paper [-]", "F ours [-]", "p paper [-]", "p ours [-]", "agrees"], rows,
                 note="“agrees”: SS within 5×10⁻⁴ relative (10⁻⁶ absolute where printed 0), F ±0.02, p ±10⁻⁴ (V6).")


def _tables_10_to_12(scenario) -> tuple[Part, Part, dict]:
    from scraperflow.model import evaluate_batch
    from scraperflow.lump import lump_area_table10_m2

    t10 = read_paper("table10_bbd.csv")
    v = np.array([[float(r["vq_m_per_min"]), float(r["vj_m_per_min"]), float(r["n_r_per_min"])] for r in t10])
    sa = lump_area_table10_m2(v[:, 0] / 60, v[:, 2] / 60) * 1e6
    phys = evaluate_batch(scenario, *(v / 60.0).T).energy_j
    rows, max_dsa = [], 0.0
    for r, s, e in zip(t10, sa, phys):
        d = s - float(r["sa_mm2"])
        max_dsa = max(max_dsa, abs(d))
        e_p = float(r["e_1e9_j"])
        rows.append([r["run"], r["vq_m_per_min"], r["vj_m_per_min"], r["n_r_per_min"], r["sa_mm2"], fmt(s, fixed=2),
                     fmt(d, fixed=3), r["e_1e9_j"], fmt(e / 1e9), fmt(e / 1e9 / e_p, fixed=2)])
    t10_table = Table("repro-table10", "Table 10 — Box–Behnken runs: paper vs scraperflow",
                      ["run", "v_q [m/min]", "v_j [m/min]", "n [r/min]", "Sa paper [mm²]", "Sa law [mm²]",
                       "ΔSa [mm²]", "E paper [10⁹ J]", "E physical model [10⁹ J]", "ratio [-]"], rows,
                      note="Sa law: 5000 + 0.2576287 H²/(1 − 1.609347×10⁻³ H), H = 1000 v_q/n [mm]. E physical "
                           "model: scraperflow's fast evaluator on the case-study face (physical profile).")
    fit11, a11 = _fit_table10("energy_j", "quadratic")
    fit12, a12 = _fit_table10("sa_mm2", "2fi")
    t11 = _anova_part_table("repro-table11", read_paper("table11_anova_energy.csv"), a11, "sum_of_squares_j", "J",
                            "Table 11 — ANOVA of √E (full quadratic, Type III)")
    t12 = _anova_part_table("repro-table12", read_paper("table12_anova_lump.csv"), a12, "sum_of_squares_mm2", "mm²",
                            "Table 12 — ANOVA of √Sa (two-factor interaction, Type III)")
    ratio = phys / 1e9 / np.array([float(r["e_1e9_j"]) for r in t10])
    p10 = Part(
        "repro-t10", "Table 10: the Box–Behnken runs",
        "scraperflow's Table-10 lump law against the printed Sa of every run, and the physical model's energy "
        "at the same speeds against the printed E.",
        [t10_table],
        [f"**Sa reproduces**: all 13 runs within {fmt(max_dsa, 2)} mm² of the law fitted to Table 10 "
         "(docs/model.md §5, V5).",
         f"**E does not, by design**: the physical model gives {fmt(ratio.min(), 3)}–{fmt(ratio.max(), 3)} × the "
         "printed energy. The paper's E comes from its own model with unpublished k, η, q1, f, f1, λ, h and K2 "
         "(docs/model.md §10); its printed unit “×10⁹ KJ” is J (§13.1). The resistance it implies, (k/η)·F_z = "
         "E v_q/(v_j L), decreases with v_q and increases with n, which no term of the resistance model does (§13.13).",
         "The paper prints the n levels of Table 9 as 20/30/50; Table 10 uses 30/40/50, and only these reproduce "
         "Tables 11/12 (§13.8)."],
        ["tests/validation/test_lump_v5.py", "tests/validation/test_v15_flight_spill_anchors.py"],
    )
    n11 = sum(r[-1].text == "yes" for r in t11.rows)
    n12 = sum(r[-1].text == "yes" for r in t12.rows)
    p11 = Part(
        "repro-t11-12", "Tables 11 and 12: the ANOVA of the response surfaces",
        "scraperflow's `rsm` (OLS, Type III sums of squares) on the paper's Table 10.",
        [t11, t12],
        [f"Table 11: {n11} of {len(t11.rows)} rows agree at the printed precision; Table 12: {n12} of "
         f"{len(t12.rows)}. Model F {fmt(a11.row('Model').f_value, 5)} (paper 117.41) and "
         f"{fmt(a12.row('Model').f_value, 4)} (paper 38.30).",
         "The transforms are not stated in the paper: Table 11 is the ANOVA of √E (E in J, so the SS are in J) "
         "with a full quadratic model, Table 12 that of √Sa (SS in mm²) with a two-factor-interaction model "
         "(§13.9).",
         "Table 11 stars C (n) as significant although its p = 0.2268 (§13.9)."],
        ["tests/validation/test_rsm_tables11_12.py"],
    )
    return p10, p11, {"max_dsa": max_dsa, "f11": a11.row("Model").f_value, "p11": a11.row("Model").p_value,
                      "f12": a12.row("Model").f_value, "n11": n11, "n12": n12, "rows11": len(t11.rows),
                      "rows12": len(t12.rows)}


# -------------------------------------------------------------------------------------------- Table 8
def surrogate_scenario(profile: str = "physical"):
    """The paper-surrogate scenario of V14: energy by ``rsm_table11``, h6 only."""
    from scraperflow.scenario import apply_profile, case_study, scenario_from_dict

    d = apply_profile(case_study(), profile).model_dump()
    d["optimization"]["energy_model"] = "rsm_table11"
    for k in ("use_capacity_constraint", "use_power_constraint", "use_tension_constraint", "use_drum_constraint"):
        d["limits"][k] = False
    return scenario_from_dict(d)


def _table8(scenario) -> tuple[Part, dict, object]:
    from scraperflow.model import evaluate_batch
    from scraperflow.lump import lump_area_table10_m2
    from scraperflow.optimize.run import optimize_speeds
    from scraperflow.optimize.surrogate import rsm_table11_energy_j
    from scraperflow.scenario import apply_profile

    paper = {r["point"]: r for r in read_paper("table08_results.csv")}
    run = optimize_speeds(surrogate_scenario(), seed=0)
    ours = {r["point"]: r for r in run.table.to_dict(orient="records")}
    rows = []
    for k in T8_ORDER:
        p, o = paper[k], ours[k]
        rows.append([k, p["optimization_type_printed"], p["vq_m_per_min"], p["vj_m_per_min"], p["n_r_per_min"],
                     p["e_1e9_j"], p["sa_mm2"], fmt(o["vq_m_per_min"]), fmt(o["vj_m_per_min"]), fmt(o["n_r_per_min"]),
                     fmt(o["e_1e9_j"]), fmt(o["sa_mm2"], fixed=0),
                     Cell("yes" if o["feasible"] else f"no ({o['violated']})", "ok" if o["feasible"] else "over")])
    opt_table = Table("repro-table8", "Table 8 — the optimum: paper vs scraperflow on the paper's own surfaces",
                      ["point", "type (paper)", "v_q paper [m/min]", "v_j paper [m/min]", "n paper [r/min]",
                       "E paper [10⁹ J]", "Sa paper [mm²]", "v_q ours [m/min]", "v_j ours [m/min]", "n ours [r/min]",
                       "E ours [10⁹ J]", "Sa ours [mm²]", "feasible (h6)"], rows,
                      note="Ours: NSGA-II-ARSBX, N = 100, G = 200, seed 0; energy by the response surface that "
                           "reproduces Table 11, Sa by the Table-10 law, constraint h6 (2500 ≤ Sa ≤ 10 000 mm²) only.")
    v = np.array([[float(paper[k][c]) for c in ("vq_m_per_min", "vj_m_per_min", "n_r_per_min")] for k in T8_ORDER])
    si = v / 60.0
    sa = lump_area_table10_m2(si[:, 0], si[:, 2]) * 1e6
    e_rsm = np.asarray(rsm_table11_energy_j(si[:, 0], si[:, 1], si[:, 2]), dtype=float)
    phys = evaluate_batch(scenario, *si.T)
    pf = evaluate_batch(apply_profile(scenario, "paper_faithful"), *si.T)
    rows = []
    for i, k in enumerate(T8_ORDER):
        q, cap = phys.peak_load_kg_per_m[i], phys.trough_capacity_kg_per_m[i]
        rows.append([k, v[i, 0], v[i, 1], v[i, 2], paper[k]["sa_mm2"],
                     Cell(fmt(sa[i], fixed=0), "over" if sa[i] > 10000 or sa[i] < 2500 else "ok"),
                     paper[k]["e_1e9_j"], fmt(e_rsm[i] / 1e9), fmt(phys.energy_j[i] / 1e9), fmt(pf.energy_j[i] / 1e9),
                     fmt(phys.specific_energy_kwh_per_t[i], fixed=3),
                     Cell(fmt(q, fixed=0), "over" if q > cap else "ok")])
    q_max = float(phys.trough_capacity_kg_per_m[0])
    at_points = Table("repro-table8-points", "Table 8's own points on scraperflow's models",
                      ["point", "v_q [m/min]", "v_j [m/min]", "n [r/min]", "Sa paper [mm²]", "Sa law [mm²]",
                       "E paper [10⁹ J]", "E surface T11 [10⁹ J]", "E physical [10⁹ J]", "E paper-faithful [10⁹ J]",
                       "physical [kWh/t]", "peak trough load [kg/m]"],
                      [[c if isinstance(c, Cell) else Cell(fmt(c) if isinstance(c, float) else str(c)) for c in r]
                       for r in rows],
                      note=f"Limits: Sa within 2500 … 10 000 mm² (h6); the peak load outside the loading zones ≤ q_max = "
                           f"{fmt(q_max, fixed=1)} kg/m (g_cap).")
    o_e = float(e_rsm[3])
    saving_surface = 1 - float(e_rsm[0]) / o_e
    saving_phys = 1 - float(phys.energy_j[0] / phys.energy_j[3])
    saving_paper = 1 - float(paper["B"]["e_1e9_j"]) / float(paper["original"]["e_1e9_j"])
    b = run.points.b
    facts = {"b_vq": b.haulage_speed_m_per_min, "b_e": b.energy_j, "b_sa": b.sa_mm2,
             "a_e": run.points.a.energy_j, "a_sa": run.points.a.sa_mm2, "c_vq": run.points.c.haulage_speed_m_per_min,
             "c_e": run.points.c.energy_j, "saving_paper": saving_paper, "saving_surface": saving_surface,
             "saving_phys": saving_phys, "phys": {k: float(phys.energy_j[i]) for i, k in enumerate(T8_ORDER)},
             "pf_original": float(pf.energy_j[3]), "kwh_t_original": float(phys.specific_energy_kwh_per_t[3]),
             "q_original": float(phys.peak_load_kg_per_m[3]), "q_b": float(phys.peak_load_kg_per_m[0]),
             "q_max": q_max, "sa_law": {k: float(sa[i]) for i, k in enumerate(T8_ORDER)}}
    part = Part(
        "repro-t8", "Table 8: the optimisation",
        "NSGA-II-ARSBX on the paper's own surfaces (V14), and the paper's four points evaluated with "
        "scraperflow's lump law, the Table-11 surface and the physical model (V15′, flight spill).",
        [opt_table, at_points],
        [f"**The compromise B moves**: on the paper's own surfaces the Pareto front is v_j = 30 m/min, n = 50 r/min, "
         f"v_q from 2 to {fmt(facts['c_vq'], 4)} m/min, and the ideal-point compromise is v_q = {fmt(b.haulage_speed_m_per_min, 3)} m/min "
         f"(Sa {fmt(b.sa_mm2, fixed=0)} mm², E {fmt(b.energy_j / 1e9, 4)}×10⁹ J), not (6.1, 31, 50) (docs/model.md §13.6).",
         f"**The {fmt(100 * saving_paper, 3)} % saving** (Table 8, B vs the original point) compares a measured original with model "
         f"optima: on the Table-11 surface the same two points differ by {fmt(100 * saving_surface, 3)} %, on the "
         f"physical model by {fmt(100 * saving_phys, 3)} % (§13.3). On the paper's surfaces the compromise needs more energy "
         "than the original point, which itself violates h6.",
         f"**Table 8's lump areas** are not those of the Table-10 law that Table 10 obeys exactly: the law gives B "
         f"{fmt(facts['sa_law']['B'], fixed=0)} mm² (printed 4912), C {fmt(facts['sa_law']['C'], fixed=0)} (9989), "
         f"A {fmt(facts['sa_law']['A'], fixed=0)} (2500) and the original {fmt(facts['sa_law']['original'], fixed=0)} "
         "(13 827); Sa = 2500 mm² is unattainable (the law gives Sa ≥ 5000 mm², §13.2).",
         "**The energy unit**: “×10⁹ KJ” in Tables 8 and 10 is J; read as kJ the original point would draw 560 MW "
         "from 3 MW of drives (§13.1).",
         f"**Physical feasibility**: at the original point the peak load on the conveyor ({fmt(facts['q_original'], fixed=0)} kg/m) "
         f"exceeds the trough's carrying capacity ({fmt(q_max, fixed=0)} kg/m); the paper's optimum B needs "
         f"{fmt(facts['q_b'], fixed=0)} kg/m. The paper has no capacity constraint; scraperflow's physical profile does, "
         "and its optimum therefore differs (docs/optimization.md, §13.5)."],
        ["tests/validation/test_v14_paper_surrogate.py", "tests/validation/test_v15_flight_spill_anchors.py"],
    )
    return part, facts, run


# -------------------------------------------------------------------------------------------- Table 4
def _table4() -> Part:
    from scraperflow.report.runs import QUANTITY

    paper = read_paper("table04_model_vs_simulation.csv")
    rec = read_paper("table04_benchmark_r0.05.csv")
    rows = []
    cols = ("ks_test_p_value", "spearman_r", "mad", "q25_abs_error", "q50_abs_error", "q75_abs_error")
    for pr in paper:
        q = pr["quantity"]
        ours = [r for r in rec if r["quantity"] == q]

        def span(c):
            vals = [float(r[c]) for r in ours]
            return f"{fmt(min(vals))} – {fmt(max(vals))}"

        rows.append([Cell(QUANTITY[q]), *(Cell(pr[c]) for c in cols), *(Cell(span(c)) for c in cols[:3])])
    table = Table("repro-table4", "Table 4 — coal-flow model vs DEM: paper (EDEM) vs scraperflow (LIGGGHTS)",
                  ["quantity [unit]", "K-S p paper [-]", "Spearman R paper [-]", "MAD paper", "|ΔQ25| paper",
                   "|ΔQ50| paper", "|ΔQ75| paper", "K-S p ours [-]", "Spearman R ours [-]", "MAD ours"], rows,
                  note="Ours: the recorded result of benchmarks/bench_dem_validation.py, particle radius 0.05 m, "
                       "held-out runs H1–H3 with the calibrated coal velocity ratio ξ = 0.906 (range over the three "
                       "runs; docs/dem.md). The paper prints no units; ours: total coal kg, spatial kg/m, sensors kg. "
                       "Not re-run by --reproduce: the DEM runs take about 40 min.")
    return Part(
        "repro-t4", "Table 4: the coal-flow model against a DEM simulation",
        "LIGGGHTS instead of EDEM; `scraperflow validate CASE_DIR... --calibrate` computes these statistics "
        "for any DEM run (pass its output folder to the report to see it in full).",
        [table],
        ["**Total coal reproduces** with the calibrated ξ (K-S p 0.39–1.0, Spearman 0.96–1.0), and the load level "
         "behind the shearer agrees to 1–2 % on the lighter held-out runs (7 % on the heavy H3).",
         "**The spatial and temporal statistics do not** (K-S p 0.002–0.02, Spearman 0.82–0.96, below the paper's "
         "p ≥ 0.22): in the DEM the leading edge of the load moves at chain speed and the bulk behind it slower, a "
         "one-sided fan that widens in time, which a constant coal velocity ratio ξ cannot represent "
         "([dem.md](dem.md)). The paper's EDEM setup (particle size, flights, the sampling of its Table 4) is not "
         "published in enough detail to say why it scored higher.",
         "Table 4's printed cells run together in the source; the split follows the printed decimals, and its "
         "statistics' definitions are not given ([dem.md](dem.md))."],
        ["tests/dem/", "benchmarks/bench_dem_validation.py"],
    )


# ------------------------------------------------------------------------------------------- overview
def _overview(f: dict) -> Table:
    from scraperflow import cutting
    from scraperflow.scenario import case_study

    sc = case_study()
    rate_per_vq = float(cutting.mean_cutting_rate_kg_per_s(1 / 60, sc.face.web_depth_m, sc.face.mining_height_m,
                                                           sc.coal.density_kg_per_m3, sc.face.recovery_rate)) * 3.6
    n = np.array([30.0, 35.0, 40.0, 50.0])
    s = sc.shearer
    vi = cutting.drum_loading_capacity_m3_per_s(
        n / 60, vane_diameter_m=s.vane_diameter_mm / 1e3, hub_diameter_m=s.hub_diameter_mm / 1e3,
        vane_helix_angle_rad=np.radians(s.vane_helix_angle_deg), coal_vane_friction_rad=np.radians(s.coal_vane_friction_deg),
        filled_angle_rad=np.radians(s.filled_angle_deg))
    p = f["phys"]
    rows = [
        ["Tables 5/6", "cutting rate of the case face",
         f"Q̄ = {rate_per_vq:.2f} · v_q t/h; the rated 2000 t/h at v_q = {2000 / rate_per_vq:.3f} m/min; "
         f"{f['coal_cut_t']:.1f} t per pass", "`tests/validation/test_cutting_v7_v11.py`"],
        ["Table 3", "drum loading capacity (θ_i = π)",
         "V_i = " + ", ".join(f"{x:.4f}" for x in vi) + " m³/s at 30/35/40/50 r/min", "same"],
        ["Table 10, Sa column", "the lump-coal law Sa = 5000 + 0.2576287 H²/(1 − 1.609347e-3 H)",
         f"all 13 runs within {f['max_dsa']:.3f} mm²", "`tests/validation/test_lump_v5.py`"],
        ["Table 11", "ANOVA of √E (E in J), full quadratic, Type III",
         f"{f['n11']} of {f['rows11']} rows at printed precision (model F {f['f11']:.2f}, p {f['p11']:.4f})",
         "`tests/validation/test_rsm_tables11_12.py`, [rsm.md](rsm.md)"],
        ["Table 12", "ANOVA of √Sa, two-factor interaction",
         f"{f['n12']} of {f['rows12']} rows (model F {f['f12']:.2f})", "same"],
        ["Table 8 / Figs. 26–27", "the optimisation on the paper's own surfaces (V14)",
         f"A (2, 30, 50) {f['a_sa']:.1f} mm², {f['a_e'] / 1e9:.3f}e9 J; C ({f['c_vq']:.3f}, 30, 50) "
         f"{f['c_sa']:.0f} mm², {f['c_e'] / 1e9:.3f}e9 J; compromise B at v_q {f['b_vq']:.2f}",
         "`tests/validation/test_v14_paper_surrogate.py`, [optimization.md](optimization.md)"],
        ["Table 8 energies", "the physical model at the Table-8 points (V15′: the physical default, the "
         "DEM-calibrated flight-spill transport; V15 keeps the constant-ratio anchors)",
         f"original {p['original'] / 1e9:.3f}e9 J ({f['kwh_t_original']:.3f} kWh/t), B {p['B'] / 1e9:.3f}e9, "
         f"C {p['C'] / 1e9:.3f}e9, A {p['A'] / 1e9:.3f}e9 J; paper-faithful original {f['pf_original'] / 1e9:.3f}e9 J",
         "`tests/validation/test_v15_flight_spill_anchors.py`, `tests/validation/test_energy_anchors_v15_v16.py`"],
        ["Table 4 / Fig. 13", "the coal-flow model against a DEM simulation (LIGGGHTS instead of EDEM)",
         "held-out runs, calibrated ξ (0.906 at r = 0.05 m): total coal K-S p 0.39–1.0, Spearman 0.96–1.0; "
         "spatial profile and sensor series K-S p 0.001–0.08, Spearman 0.80–0.96 — below the paper's p ≥ 0.22, "
         "see [dem.md](dem.md); the validation protocol that replaces it (flight spill against constant ratio on "
         "held-out runs at r = 0.05 m): [dem.md](dem.md)", "`tests/dem/`, `benchmarks/bench_dem_validation.py`"],
    ]
    return Table("repro-overview", "What scraperflow reproduces", ["paper", "what scraperflow reproduces", "result",
                                                                   "test"], rows)


NOT_REPRODUCED = [
    "**The paper's coal-flow scheme** (its Eq. 29) is forward-time forward-space, downwind for a chain moving "
    "toward the head, and unstable for every time step: a Gaussian pulse grows to 1.1e45 in 200 steps at "
    "C = 0.5 where upwind stays bounded "
    "(`tests/validation/test_coalflow_exact.py::test_v4_paper_scheme_is_unstable_where_upwind_is_bounded`). "
    "scraperflow uses first-order upwind finite volumes, exact at CFL = 1.",
    "**The abstract's 27.7 % lump-area reduction** is point C's (27.76 %); the body and conclusions give 64.5 % "
    "for B (docs/model.md §13.4).",
    "**Text vs data**: §5.3 of the paper states that a higher traction speed raises energy, but all tabulated data "
    "give E ∝ v_q^−1.1; Sa depends on v_q/n only (docs/model.md §13.14).",
]


def build_reproduction() -> Reproduction:
    """Run what is needed (a few seconds) and assemble the comparison."""
    from scraperflow.model import evaluate_batch
    from scraperflow.scenario import case_study

    scenario = case_study()
    p10, p11, f10 = _tables_10_to_12(scenario)
    p8, f8, run = _table8(scenario)
    facts = {**f10, **f8, "c_sa": run.points.c.sa_mm2,
             "coal_cut_t": float(evaluate_batch(scenario, 0.1, 40 / 60, 35 / 60).coal_cut_kg[0] / 1e3)}
    return Reproduction(
        title="Reproducing the paper's tables",
        intro=f"Source: {SOURCE}. Each row names the test that checks it, so every number here is re-measured by "
              "`bash scripts/test.sh`; the tables below are recomputed by `scraperflow report --reproduce`.",
        overview=_overview(facts),
        parts=[_table4(), p8, p10, p11],
        not_reproduced=NOT_REPRODUCED,
    )


# ------------------------------------------------------------------------------------------- markdown
MARKDOWN_HEADER = ("<!-- Generated by `scraperflow report --reproduce --markdown docs/reproduction.md` "
                   "(src/scraperflow/report/reproduce.py); do not edit by hand. -->")


def to_markdown(rep: Reproduction) -> str:
    """docs/reproduction.md: the same tables and explanations as the HTML report (no versions or timings)."""
    out = [MARKDOWN_HEADER, "", f"# {rep.title}", "", rep.intro, "", rep.overview.to_markdown(), ""]
    for part in rep.parts:
        out += [f"## {part.title}", "", part.lead, ""]
        for t in part.tables:
            out += [f"**{t.title}**", "", t.to_markdown(), ""]
            if t.note:
                out += [t.note, ""]
        if part.explanations:
            out += ["Differences explained:", ""] + [f"- {e}" for e in part.explanations] + [""]
        if part.tests:
            out += ["Checked by " + ", ".join(f"`{t}`" for t in part.tests) + ".", ""]
    out += ["## Also not reproduced", ""] + [f"- {e}" for e in rep.not_reproduced] + [""]
    return "\n".join(out)


def html_view(rep: Reproduction) -> dict:
    """The reproduction as the template expects it (explanations rendered from their Markdown)."""
    return {
        "title": rep.title,
        "intro": inline_markdown(rep.intro),
        "parts": [{"key": "repro-overview-part", "title": "Overview", "lead": "", "tables": [_html_cells(rep.overview)],
                   "explanations": [], "tests": []}]
        + [{"key": p.key, "title": p.title, "lead": inline_markdown(p.lead), "tables": [_html_cells(t) for t in p.tables],
            "explanations": [inline_markdown(e) for e in p.explanations], "tests": p.tests} for p in rep.parts]
        + [{"key": "repro-other", "title": "Also not reproduced", "lead": "", "tables": [],
            "explanations": [inline_markdown(e) for e in rep.not_reproduced], "tests": []}],
    }


def _html_cells(t: Table) -> Table:
    """Strip the Markdown of the overview's cells (backticks and links) for the HTML table."""
    def plain(s: str) -> str:
        s = re.sub(r"\[([^\]]+)\]\(([^)]+)\)", r"\1", s)
        return s.replace("`", "")

    return Table(t.key, t.title, t.columns, [[Cell(plain(c.text), c.flag) for c in row] for row in t.rows], t.note)
