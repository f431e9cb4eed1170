"""Read the run folders that scraperflow writes and turn each into a report section.

The kind of a folder is detected from its JSON:

* ``simulate``: ``summary.json`` with ``"command": "simulate"``;
* ``optimize``: ``optimize_run.json`` with ``"kind": "scraperflow.optimize"``;
* ``rsm``: ``anova.json`` (and ``coefficients.json``) with ``"ss_type"``;
* ``validate``: ``validation.json`` with ``"comparisons"`` (and ``table4.csv``);
* ``calibrate``: ``calibration.json`` with ``"command": "calibrate"``
  (:mod:`scraperflow.report.calibration`);
* ``cycle``: ``summary.json`` with ``"command": "cycle"`` (:mod:`scraperflow.report.cycle`);
* ``optimize --cycle``: ``optimize_cycle_run.json`` with ``"kind": "scraperflow.optimize.cycle"``;
* ``sweep``: ``sweep_run.json`` with its ``"spec"``, and ``results.parquet``.

Runs that are one operating point (simulate, the points of optimize) give design points to the
summary; cycle, optimize --cycle and sweep runs give their checks (:class:`RunCheck`).

Anything else (e.g. a folder of a kind added later) becomes a one-line "not recognised"
section naming the JSON files found; it never fails the report. A folder that cannot be
read, or a recognised file that is not valid JSON, is an :class:`~scraperflow.errors.InputError`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from scraperflow.errors import InputError
from scraperflow.report.cycle import CYCLE_FIGURE_TITLES, cycle_section
from scraperflow.report.model import Cell, Figure, Section, Table, fmt, pct
from scraperflow.report.summary import (DesignPoint, RunCheck, cycle_checks, evaluate_points, optimize_cycle_checks,
                                        point_from_simulate, sweep_checks)

#: Captions of the figures each command writes (others are shown with their file name).
FIGURE_TITLES = {
    "load_map.png": "Coal load M(x, t) over the pass, with load profiles",
    "load_at_positions.png": "Coal load at fixed positions over the pass",
    "power.png": "Drive power and running resistance over the pass",
    "fig_pareto_front.png": "Pareto front: lump-coal area against energy",
    "fig_normalised_front.png": "Normalised front and the ideal-point compromise B",
    "fig_convergence.png": "Convergence: hypervolume and ps per generation",
    "predicted_vs_actual.png": "Response surface: predicted against actual",
    "pareto.png": "Standardised effects (Pareto chart)",
    "power_fit.png": "Measured vs predicted power over time (all drives)",
    "residuals.png": "Power residuals (measured − predicted) over time, with their histogram",
    "energy_per_pass.png": "Energy per pass, measured vs predicted, with the predicted no-load part",
    "fig_cycle_front.png": "Pareto front of the cycle optimisation",
    "fig_responses.png": "Sweep: responses against inputs",
    "fig_parallel.png": "Sweep: parallel coordinates of inputs and outputs",
    "fig_tornado.png": "Sweep: Sobol indices",
    **CYCLE_FIGURE_TITLES,
}


@dataclass
class LoadedRun:
    """A read run folder: its section, the design points or checks it contributes, and its scenario."""

    section: Section
    points: list[DesignPoint] = field(default_factory=list)
    scenario: object | None = None
    checks: list[RunCheck] = field(default_factory=list)


def _read_json(path: Path) -> dict:
    try:
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise InputError(f"RUN_DIR {path.parent}: cannot read {path.name}: {err}") from None
    if not isinstance(doc, dict):
        raise InputError(f"RUN_DIR {path.parent}: {path.name} is not a JSON object")
    return doc


def _csv(path: Path) -> pd.DataFrame | None:
    if not path.is_file():
        return None
    try:
        return pd.read_csv(path, comment="#")
    except (OSError, ValueError) as err:
        raise InputError(f"RUN_DIR {path.parent}: cannot read {path.name}: {err}") from None


def _versions(doc: dict) -> dict[str, str]:
    out = {k: str(doc[k]) for k in ("package", "package_version", "schema_version") if k in doc}
    for k, v in (doc.get("versions") or {}).items():
        out.setdefault(k, str(v))
    return out


def _figures(folder: Path, names: list[str] | None = None) -> list[Figure]:
    files = [folder / n for n in names] if names else sorted(folder.glob("*.png"))
    out = []
    for f in files:
        if f.is_file():
            title = FIGURE_TITLES.get(f.name) or f.stem.replace("_", " ")
            if f.name.startswith("surface_"):
                title = f"Response surface over factors {f.stem.split('_')[1]}"
            out.append(Figure.from_png(f, title))
    return out


def _scenario(doc: dict, section: Section):
    from scraperflow.scenario import scenario_from_dict

    data = doc.get("scenario")
    if not isinstance(data, dict):
        return None
    try:
        return scenario_from_dict(data)
    except InputError as err:
        section.warnings.append(f"the scenario stored in the run could not be read back ({err}); "
                                "no design summary from this run")
        return None


def detect_kind(folder: Path) -> tuple[str, Path | None]:
    """(kind, main JSON file) of a run folder; kind "unknown" when it is not recognised."""
    probes = (("simulate", "summary.json", lambda d: d.get("command") == "simulate"),
              ("optimize", "optimize_run.json", lambda d: d.get("kind") == "scraperflow.optimize"),
              ("rsm", "anova.json", lambda d: "ss_type" in d and "rows" in d),
              ("validate", "validation.json", lambda d: "comparisons" in d),
              ("calibrate", "calibration.json", lambda d: d.get("command") == "calibrate"),
              ("cycle", "summary.json", lambda d: d.get("command") == "cycle"),
              ("optimize_cycle", "optimize_cycle_run.json", lambda d: d.get("kind") == "scraperflow.optimize.cycle"),
              ("sweep", "sweep_run.json", lambda d: isinstance(d.get("spec"), dict) and "points" in d))
    for kind, name, test in probes:
        path = folder / name
        if path.is_file() and test(_read_json(path)):
            return kind, path
    return "unknown", None


def load_run(folder: Path, index: int) -> LoadedRun:
    """Read one run folder (see the module docstring)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"RUN_DIR {folder}: not a folder")
    try:
        entries = sorted(p.name for p in folder.iterdir())
    except OSError as err:
        raise InputError(f"RUN_DIR {folder}: cannot read the folder: {err.strerror}") from None
    kind, path = detect_kind(folder)
    key = f"run{index + 1}"
    if kind == "unknown":
        jsons = [e for e in entries if e.endswith(".json")]
        hint = ", ".join(jsons) if jsons else "no JSON file"
        labels = []
        for name in jsons:
            try:
                doc = json.loads((folder / name).read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            if isinstance(doc, dict):
                tag = doc.get("kind") or doc.get("command")
                if tag:
                    labels.append(f"{name}: kind “{tag}”")
        sec = Section(key=key, kind="unknown", title=f"Run folder {folder.name}: not recognised", folder=str(folder),
                      recognised=False,
                      intro=f"not recognised: {folder} is not a simulate, optimize, optimize --cycle, rsm, validate, calibrate, cycle or "
                            f"sweep run folder "
                            f"({hint}{'; ' + '; '.join(labels) if labels else ''}); skipped.")
        return LoadedRun(sec)
    doc = _read_json(path)
    return {"simulate": _simulate, "optimize": _optimize, "rsm": _rsm, "validate": _validate,
            "calibrate": _calibrate, "cycle": _cycle, "optimize_cycle": _optimize_cycle,
            "sweep": _sweep}[kind](folder, doc, key)


# ----------------------------------------------------------------------------------------- simulate
_SIM_ROWS = (
    ("pass time", "pass_time_min", "min", dict(fixed=1)),
    ("coal cut", "coal_cut_t", "t", dict(fixed=1)),
    ("mean cutting rate", "mean_inflow_t_per_h", "t/h", dict(fixed=0)),
    ("energy per pass", "energy_kwh", "kWh", dict(fixed=1)),
    ("energy per pass", "energy_j", "J", dict(digits=4, sci=True)),
    ("specific energy", "specific_energy_kwh_per_t", "kWh/t", dict(fixed=4)),
    ("no-load energy", "no_load_energy_j", "J", dict(digits=4, sci=True)),
    ("mean power, total", "mean_power_kw", "kW", dict(fixed=0)),
    ("peak power, total", "peak_power_kw", "kW", dict(fixed=0)),
    ("peak power per drive", "peak_power_per_drive_kw", "kW", dict(fixed=0)),
    ("steady load behind the shearer", "steady_load_kg_per_m", "kg/m", dict(fixed=1)),
    ("peak load (outside the loading zones; g_cap)", "peak_load_kg_per_m", "kg/m", dict(fixed=1)),
    ("trough capacity", "trough_capacity_kg_per_m", "kg/m", dict(fixed=1)),
    ("max chain tension", "max_chain_tension_kn", "kN", dict(fixed=0)),
    ("min chain safety factor", "min_chain_safety_factor", "-", dict(fixed=2)),
    ("required pretension", "required_pretension_kn", "kN", dict(fixed=0)),
    ("drum capacity", "drum_capacity_kg_per_s", "kg/s", dict(fixed=1)),
    ("mass balance residual", "mass_balance_residual_rel", "rel.", dict(digits=2, sci=True)),
)


def _warning_lines(warnings) -> list[str]:
    out = []
    for w in warnings or []:
        if isinstance(w, dict):
            unit = w.get("unit", "")
            extra = ""
            if w.get("value") is not None and w.get("limit") is not None:
                extra = f" (value {fmt(w['value'])} {unit}, limit {fmt(w['limit'])} {unit})"
            out.append(f"{w.get('code', 'warning')}: {w.get('message', '')}{extra}")
        else:
            out.append(str(w))
    return out


def _simulate(folder: Path, doc: dict, key: str) -> LoadedRun:
    res = doc.get("result") or {}
    sc = doc.get("scenario") or {}
    name = sc.get("name", "")
    sec = Section(key=key, kind="simulate", title=f"simulate — {name or folder.name}", folder=str(folder),
                  intro="One shearer pass with the dynamic model (finite-volume coal flow).")
    sec.settings = [("profile", str(doc.get("profile", "—"))), ("scenario", name or "—"),
                    ("haulage speed v_q", f"{fmt(res.get('haulage_speed_m_per_min'))} m/min"),
                    ("chain speed v_j", f"{fmt(res.get('chain_speed_m_per_min'))} m/min"),
                    ("drum speed n", f"{fmt(res.get('drum_speed_r_per_min'))} r/min"),
                    ("shearer direction", str(res.get("shearer_direction", "—")))]
    warn_codes = set(res.get("warnings") or [])
    flag_of = {"peak_load_kg_per_m": "trough_capacity", "peak_power_kw": "installed_power",
               "min_chain_safety_factor": "chain_strength"}
    rows = []
    for label, k, unit, kw in _SIM_ROWS:
        if k in res:
            flag = "over" if flag_of.get(k) in warn_codes else ""
            rows.append([Cell(label), Cell(fmt(res[k], **kw), flag), Cell(unit)])
    sec.tables.append(Table(f"{key}-results", "Results of the pass", ["quantity", "value", "unit"], rows))
    cons = res.get("constraints") or {}
    if cons:
        sec.tables.append(Table(f"{key}-constraints", "Constraint values g (feasible when g ≤ 0)",
                                ["constraint", "g [-]", "status"],
                                [[Cell(k), Cell(fmt(v)), Cell("violated" if v is not None and v > 0 else "within",
                                                              "over" if v is not None and v > 0 else "ok")]
                                 for k, v in cons.items()]))
    sec.warnings = _warning_lines(doc.get("warnings"))
    sec.figures = _figures(folder, ["load_map.png", "load_at_positions.png", "power.png"])
    sec.versions = _versions(doc)
    run = LoadedRun(sec, scenario=_scenario(doc, sec))
    if res:
        run.points = [point_from_simulate(f"simulate {folder.name}", res, name)]
    return run


# ----------------------------------------------------------------------------------------- optimize
def comparison_table(key: str, records: list[dict], title: str) -> Table:
    rows = []
    for r in records:
        feas = r.get("feasible")
        violated = str(r.get("violated") or "").replace(";", ", ")
        rows.append([Cell(str(r.get("point", ""))), Cell(str(r.get("optimization_type", ""))),
                     Cell(fmt(r.get("vq_m_per_min"))), Cell(fmt(r.get("vj_m_per_min"))),
                     Cell(fmt(r.get("n_r_per_min"))), Cell(fmt(r.get("e_1e9_j"))), Cell(pct(r.get("e_change_percent"))),
                     Cell(fmt(r.get("sa_mm2"), fixed=0)), Cell(pct(r.get("sa_change_percent"))),
                     Cell(fmt(r.get("specific_energy_kwh_per_t"), fixed=3)),
                     Cell("yes" if feas else f"no ({violated})", "ok" if feas else "over")])
    return Table(key, title, ["point", "type", "v_q [m/min]", "v_j [m/min]", "n [r/min]", "E [10⁹ J]", "ΔE [%]",
                              "Sa [mm²]", "ΔSa [%]", "specific energy [kWh/t]", "feasible"], rows,
                 note="Changes are relative to the original point.")


def _front_table(key: str, df: pd.DataFrame, max_rows: int = 20) -> Table:
    n = len(df)
    marked = df.index[df.get("point", pd.Series([""] * n)).fillna("").astype(str) != ""].tolist()
    step = max(1, math.ceil(n / max_rows))
    keep = sorted(set(range(0, n, step)) | set(marked) | ({n - 1} if n else set()))
    rows = []
    for i in keep:
        r = df.iloc[i]
        rows.append([Cell(str(r.get("point", "")) if isinstance(r.get("point"), str) else ""),
                     Cell(fmt(r["haulage_speed_m_per_min"])), Cell(fmt(r["chain_speed_m_per_min"])),
                     Cell(fmt(r["drum_speed_r_per_min"])), Cell(fmt(r["sa_mm2"], fixed=0)),
                     Cell(fmt(r["energy_j"] / 1e9)), Cell(fmt(r.get("specific_energy_kwh_per_t"), fixed=3)),
                     Cell(fmt(r.get("distance_to_ideal"), fixed=3))])
    note = f"{len(keep)} of {n} distinct front members (every {step}th and the marked points); all in pareto_front.csv."
    return Table(key, "Pareto front (sorted by lump-coal area)",
                 ["point", "v_q [m/min]", "v_j [m/min]", "n [r/min]", "Sa [mm²]", "E [10⁹ J]",
                  "specific energy [kWh/t]", "distance to ideal [-]"], rows, note=note)


def _optimize(folder: Path, doc: dict, key: str) -> LoadedRun:
    st = doc.get("settings") or {}
    sec = Section(key=key, kind="optimize", title=f"optimize — {(doc.get('scenario') or {}).get('name', folder.name)}",
                  folder=str(folder), intro="Speed optimisation for lump-coal area and energy (NSGA-II-ARSBX or a "
                                            "baseline), with the Table-8 comparison.")
    ps = st.get("parameter_set") or {}
    sec.settings = [("profile", str(doc.get("profile", "—"))), ("scenario source", str(doc.get("scenario_source", "—"))),
                    ("algorithm", f"{st.get('algorithm', '—')} ({ps.get('name', '—')})"),
                    ("population × generations", f"{st.get('population_size', '—')} × {st.get('generations', '—')}"),
                    ("evaluations", str(st.get("evaluations", "—"))), ("seed", str(st.get("seed", "—"))),
                    ("energy model", str(st.get("energy_model", "—"))), ("lump model", str(st.get("lump_model", "—"))),
                    ("constraints", ", ".join(st.get("constraints") or []) or "—"),
                    ("front members (distinct / total)",
                     f"{doc.get('front_members_distinct', '—')} / {doc.get('front_members_total', '—')}"),
                    ("elapsed", f"{fmt(doc.get('elapsed_s'), fixed=2)} s")]
    hv = (doc.get("hypervolume") or {}).get("per_generation") or []
    if hv:
        sec.settings.append(("final hypervolume (normalised)", f"{fmt(hv[-1])} -"))
    records = doc.get("comparison_table8") or []
    if records:
        sec.tables.append(comparison_table(f"{key}-table8", records, "Table-8 comparison"))
    front = _csv(folder / "pareto_front.csv")
    if front is not None and len(front):
        sec.tables.append(_front_table(f"{key}-front", front))
    for r in records:
        if not r.get("feasible"):
            sec.warnings.append(f"point {r.get('point')}: violates {str(r.get('violated')).replace(';', ', ')}")
    sec.figures = _figures(folder, ["fig_pareto_front.png", "fig_normalised_front.png", "fig_convergence.png"])
    sec.versions = _versions(doc)
    run = LoadedRun(sec, scenario=_scenario(doc, sec))
    pts = doc.get("points") or {}
    order = [k for k in ("original", "B", "C", "A") if isinstance(pts.get(k), dict)]
    if run.scenario is not None and order:
        speeds = [[pts[k]["haulage_speed_m_per_min"], pts[k]["chain_speed_m_per_min"], pts[k]["drum_speed_r_per_min"]]
                  for k in order]
        try:
            run.points = evaluate_points(run.scenario, [f"{k} ({folder.name})" for k in order], speeds,
                                         source="optimize point, physical model (fast evaluator)",
                                         sa_mm2=[pts[k].get("sa_mm2") for k in order])
        except (InputError, ValueError) as err:
            sec.warnings.append(f"design summary: the points could not be re-evaluated ({err})")
    return run


# ----------------------------------------------------------------------------------------------- rsm
def _p(v) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    return "< 0.0001" if v < 1e-4 else f"{v:.4f}"


def anova_table(key: str, rows: list[dict], ss_unit: str, title: str) -> Table:
    return Table(key, title, ["source", f"sum of squares [{ss_unit}]", "df [-]", f"mean square [{ss_unit}]",
                              "F [-]", "p [-]", "significance"],
                 [[Cell(str(r.get("source"))), Cell(fmt(r.get("sum_of_squares"))), Cell(str(r.get("df", ""))),
                   Cell(fmt(r.get("mean_square"))), Cell(fmt(r.get("f_value"))), Cell(_p(r.get("p_value"))),
                   Cell(str(r.get("significance") or ""))] for r in rows],
                 note="Type III sums of squares; *** p < 0.001, ** p < 0.01, * p < 0.05, . p < 0.1.")


def ss_unit(unit: str, transform: str) -> str:
    if unit in ("", "-"):
        return "-"
    if transform == "none":
        return f"{unit}²" if len(unit) == 1 else f"({unit})²"
    return unit if transform == "sqrt" else "transformed units"


def scale_unit(unit: str, transform: str) -> str:
    """Unit of the (transformed) response the model is fitted to."""
    if unit in ("", "-"):
        return "-"
    return {"none": unit, "sqrt": f"√{unit}"}.get(transform, "transformed units")


def _rsm(folder: Path, doc: dict, key: str) -> LoadedRun:
    unit = str(doc.get("response_unit", ""))
    sec = Section(key=key, kind="rsm", title=f"rsm — {doc.get('scale', doc.get('response', ''))}", folder=str(folder),
                  intro="Response-surface analysis: design, polynomial fit, Type III ANOVA.")
    sec.settings = [("response", f"{doc.get('response', '—')} [{unit or '-'}]"), ("model", str(doc.get("model", "—"))),
                    ("transform", str(doc.get("transform", "—"))), ("source", str(doc.get("source", "—"))),
                    ("scenario", str(doc.get("scenario", "—")))]
    for f in doc.get("factors") or []:
        sec.settings.append((f"factor {f.get('code')}: {f.get('name')}",
                             f"{fmt(f.get('low'))} … {fmt(f.get('high'))} {f.get('unit', '')} (centre {fmt(f.get('center'))})"))
    su = ss_unit(unit, str(doc.get("transform", "none")))
    sec.tables.append(anova_table(f"{key}-anova", doc.get("rows") or [], su, f"ANOVA of {doc.get('scale', '')}"))
    stats = doc.get("statistics") or {}
    tr = str(doc.get("transform", "none"))
    zu = scale_unit(unit, tr)
    names = (("std_dev", "std. dev.", zu), ("mean", "mean", zu),
             ("cv_percent", "C.V.", "%"), ("r_squared", "R²", "-"), ("adj_r_squared", "adjusted R²", "-"),
             ("pred_r_squared", "predicted R²", "-"), ("press", "PRESS", su), ("adeq_precision", "adeq. precision", "-"))
    sec.tables.append(Table(f"{key}-stats", "Fit statistics", ["statistic", "value", "unit"],
                            [[k2, fmt(stats.get(k)), u] for k, k2, u in names if k in stats]))
    if stats.get("leverage_one_runs"):
        sec.warnings.append("predicted R² and PRESS undefined: run(s) "
                            + ", ".join(map(str, stats["leverage_one_runs"])) + " have leverage 1")
    coef = folder / "coefficients.json"
    if coef.is_file():
        cdoc = _read_json(coef)
        rows = [[Cell(str(r.get("term"))), Cell(fmt(r.get("coefficient"), 6)), Cell(fmt(r.get("std_error"))),
                 Cell(f"{fmt(r.get('ci_low'))} … {fmt(r.get('ci_high'))}"), Cell(_p(r.get("p_value")))]
                for r in cdoc.get("coded") or []]
        sec.tables.append(Table(f"{key}-coefficients", f"Coefficients in coded factors ({doc.get('scale', '')})",
                                ["term", f"coefficient [{zu}]", f"std. error [{zu}]", f"95 % CI [{zu}]", "p [-]"],
                                rows, note="Coded factors: " + str(doc.get("coding_description")
                                                                    or "A, B, C in −1 … +1 over the factor ranges.")))
    sec.figures = _figures(folder, sorted(p.name for p in folder.glob("surface_*.png"))
                           + ["predicted_vs_actual.png", "pareto.png"])
    sec.versions = _versions(doc)
    return LoadedRun(sec)


# ------------------------------------------------------------------------------------------ validate
TABLE4_COLUMNS = ["K-S p [-]", "Spearman R [-]", "MAD", "|ΔQ25|", "|ΔQ50|", "|ΔQ75|"]
QUANTITY = {"total_coal_quantity": "total coal [kg]", "spatial_distribution": "spatial [kg/m]",
            "temporal_variation": "sensors [kg]"}


def _validate(folder: Path, doc: dict, key: str) -> LoadedRun:
    sec = Section(key=key, kind="validate", title=f"validate — {folder.name}", folder=str(folder),
                  intro="The 1-D coal-flow model against DEM runs, in the format of the paper's Table 4 "
                        "(MAD and quantile errors in the unit of each quantity).")
    sec.settings = [("coal velocity ratio ξ", f"{fmt(doc.get('xi'))} -"),
                    ("comparisons", str(len(doc.get("comparisons") or [])))]
    models = doc.get("transport_models") or {}
    if models:
        sec.settings.insert(0, ("scenario's transport model", f"{doc.get('scenario_transport_model', '—')} "
                                                              f"({doc.get('scenario_source', '—')})"))
        for name, params in models.items():
            sec.settings.append((f"{name} parameters", ", ".join(
                f"{k} {fmt((v or {}).get('value'))} ({(v or {}).get('source', '—')})" for k, v in params.items())))
    cal = doc.get("calibration")
    if isinstance(cal, dict) and cal.get("xi") is not None:
        sec.settings.append(("calibrated ξ", f"{fmt(cal.get('xi'))} -"))
    t4 = _csv(folder / "table4.csv")
    if t4 is not None:
        rows = []
        for _, r in t4.iterrows():
            p = r.get("ks_test_p_value")
            low = p is not None and not (isinstance(p, float) and math.isnan(p)) and p < 0.05
            rows.append([Cell(str(r.get("label", ""))), Cell(QUANTITY.get(r.get("quantity"), str(r.get("quantity")))),
                         Cell(fmt(p), "over" if low else ""), Cell(fmt(r.get("spearman_r"))), Cell(fmt(r.get("mad"))),
                         Cell(fmt(r.get("q25_abs_error"))), Cell(fmt(r.get("q50_abs_error"))),
                         Cell(fmt(r.get("q75_abs_error"))), Cell(fmt(r.get("n")))])
        sec.tables.append(Table(f"{key}-table4", "Table-4 statistics, model vs DEM",
                                ["comparison", "quantity [unit]"] + TABLE4_COLUMNS + ["n [-]"], rows,
                                note="✖ marks K-S p < 0.05 (the distributions differ at the 5 % level)."))
    rows = []
    for c in doc.get("comparisons") or []:
        pl, mb = c.get("plateau") or {}, c.get("mass_balance") or {}
        rows.append([str(c.get("label", "")), fmt(pl.get("dem_kg_per_m"), fixed=1), fmt(pl.get("model_kg_per_m"), fixed=1),
                     pct(None if pl.get("relative_error") is None else 100 * pl["relative_error"]),
                     fmt(mb.get("error"), 2, sci=True)])
    if rows:
        sec.tables.append(Table(f"{key}-plateau", "Plateau load and mass balance",
                                ["comparison", "plateau DEM [kg/m]", "plateau model [kg/m]", "error [%]",
                                 "mass balance error [rel.]"], rows))
    sec.figures = _figures(folder)
    sec.versions = _versions(doc)
    return LoadedRun(sec)


# ----------------------------------------------------------------------------------------- calibrate
def _calibrate(folder: Path, doc: dict, key: str) -> LoadedRun:
    from scraperflow.report.calibration import calibrate_section

    return LoadedRun(calibrate_section(folder, doc, key, _figures, _versions))


# ----------------------------------------------------------------------------------------- cycle
def _cycle(folder: Path, doc: dict, key: str) -> LoadedRun:
    sec = cycle_section(folder, doc, key, _figures, _versions)
    run = LoadedRun(sec, scenario=_scenario(doc, sec))
    if run.scenario is not None:
        run.checks = cycle_checks(f"cycle {folder.name}", doc, run.scenario)
    return run


# ---------------------------------------------------------------------------------- optimize --cycle
def _optimize_cycle(folder: Path, doc: dict, key: str) -> LoadedRun:
    st = doc.get("settings") or {}
    name = (doc.get("scenario") or {}).get("name", folder.name)
    sec = Section(key=key, kind="optimize_cycle", title=f"optimize --cycle — {name}", folder=str(folder),
                  intro="Cycle optimisation: speeds per stage type for kWh/t and lump coal at a production goal.")
    sec.settings = [("profile", str(doc.get("profile", "—"))), ("scenario source", str(doc.get("scenario_source", "—"))),
                    ("cycle", str(st.get("cycle", "—"))), ("cycle speeds", str(st.get("cycle_speeds", "—"))),
                    ("algorithm", str(st.get("algorithm", "—"))),
                    ("population × generations", f"{st.get('population_size', '—')} × {st.get('generations', '—')}"),
                    ("seed", str(st.get("seed", "—"))),
                    ("production goal", f"{fmt(st.get('production_goal_t_per_h'), fixed=1)} t/h "
                                        f"({st.get('production_goal_source', '—')})"),
                    ("constraints", ", ".join(st.get("constraints") or []) or "—"),
                    ("front size", str(doc.get("front_size", "—"))), ("elapsed", f"{fmt(doc.get('elapsed_s'), fixed=2)} s")]
    rows = []
    for k, p in (doc.get("points") or {}).items():
        if not isinstance(p, dict):
            continue
        feas = p.get("feasible")
        bad = [c for c, g in (p.get("constraints") or {}).items() if g is not None and g > 0]
        rows.append([Cell(str(k)), Cell(fmt(p.get("specific_energy_kwh_per_t"), fixed=3)),
                     Cell(fmt(p.get("sa_mm2"), fixed=0)), Cell(fmt(p.get("energy_kwh"), fixed=0)),
                     Cell(fmt(p.get("production_t_per_h"), fixed=1)), Cell(fmt(p.get("peak_power_kw"), fixed=0)),
                     Cell(fmt(p.get("peak_load_kg_per_m"), fixed=1)), Cell(fmt(p.get("max_chain_tension_kn"), fixed=0)),
                     Cell("yes" if feas else f"no ({', '.join(bad)})", "ok" if feas else "over")])
    sec.tables.append(Table(f"{key}-points", "Points of the cycle optimisation",
                            ["point", "kWh/t", "Sa [mm²]", "energy [kWh]", "production [t/h]", "peak power [kW]",
                             "peak load [kg/m]", "max tension [kN]", "feasible"], rows))
    sec.figures = _figures(folder, ["fig_cycle_front.png"])
    sec.versions = _versions(doc)
    run = LoadedRun(sec, scenario=_scenario(doc, sec))
    if run.scenario is not None:
        run.checks = optimize_cycle_checks(f"optimize --cycle {folder.name}", doc, run.scenario)
    return run


# ------------------------------------------------------------------------------------------- sweep
def _sweep(folder: Path, doc: dict, key: str) -> LoadedRun:
    spec = doc.get("spec") or {}
    sec = Section(key=key, kind="sweep", title=f"sweep — {doc.get('name', folder.name)}", folder=str(folder),
                  intro="A what-if sweep over scenario inputs (docs/sweeps.md); every point checked against its limits "
                        "in the design summary.")
    design = spec.get("design") or {}
    sec.settings = [("spec", str(doc.get("spec_source", "—"))), ("profile", str(spec.get("profile", "—"))),
                    ("design", f"{design.get('kind', '—')}"), ("run", str((spec.get("run") or {}).get("kind", "—"))),
                    ("points (refused)", f"{doc.get('points', '—')} ({doc.get('errors', 0)})"),
                    ("varied", ", ".join(spec.get("parameters") or {}) or "—")]
    sec.versions = _versions(doc)
    run = LoadedRun(sec)
    path = folder / "results.parquet"
    if not path.is_file():
        sec.warnings.append("results.parquet is missing: the sweep's points cannot be checked")
        return run
    try:
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        meta = json.loads((table.schema.metadata or {}).get(b"scraperflow", b"{}"))
        frame = table.to_pandas()
    except (OSError, ValueError) as err:
        raise InputError(f"RUN_DIR {folder}: cannot read results.parquet: {err}") from None
    from scraperflow.scenario import scenario_from_dict

    try:
        base = scenario_from_dict(meta["base_scenario"])
    except (KeyError, TypeError, InputError) as err:
        sec.warnings.append(f"the base scenario in results.parquet could not be read ({err}); points not checked")
        return run
    run.scenario = base
    outputs = list((spec.get("outputs") or {}).get("keep") or [])
    ok = frame[frame["status"] == "ok"] if "status" in frame.columns else frame
    rows = []
    for name in outputs:
        if name in ok.columns and len(ok):
            v = ok[name].to_numpy(dtype=float)
            rows.append([Cell(name), Cell(fmt(float(v.min()))), Cell(fmt(float(pd.Series(v).median()))),
                         Cell(fmt(float(v.max())))])
    sec.tables.append(Table(f"{key}-outputs", f"Kept outputs over {len(ok)} evaluated points",
                            ["output [unit in the name]", "min", "median", "max"], rows))
    try:
        run.checks = sweep_checks(f"sweep {folder.name}", frame, spec, base)
    except (InputError, ValueError) as err:
        sec.warnings.append(f"design summary: the points could not be checked ({err})")
    sec.figures = _figures(folder, ["fig_responses.png", "fig_parallel.png", "fig_tornado.png"])
    return run
