"""The report section of a ``scraperflow calibrate`` run folder (``calibration.json``).

Fitted parameters with their 95 % intervals and identifiability, the quantities derived from
the fit (no-load share of the energy, head/tail split of the power), the fit statistics
(R², MAE, residual autocorrelation, condition number), the energy of every pass measured vs
predicted, the three figures, settings, versions and the calibration's warnings.
"""

from __future__ import annotations

import math
from pathlib import Path

from scraperflow.report.model import Cell, Section, Table, fmt

#: symbols of the fitted parameters as an engineer reads them
SYMBOLS = {"f": "f (chain–pan friction)", "f1": "f1 (coal–pan friction)", "kappa": "κ = f1·λ (lateral-pressure term)",
           "lambda": "λ (lateral pressure coefficient)", "xi": "ξ (coal/chain velocity ratio)",
           "beta": "β (surcharge speed ratio, flight spill)"}
DERIVED = {"no_load_share": "no-load share of the energy", "head_share": "head drives' share of the power",
           "tail_share": "tail drives' share of the power"}
FIGURES = ["power_fit.png", "residuals.png", "energy_per_pass.png"]


def _num(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _half(p: dict) -> str:
    h = _num(p.get("rel_half_width"))
    if not math.isfinite(h):
        return "—"
    return f"±{100 * h:.2f}" if h < 0.1 else f"±{100 * h:.0f}"


def parameters_table(key: str, params: list[dict]) -> Table:
    rows = []
    for p in params:
        label = p.get("status") or ("identified" if p.get("identifiable") else "prior")  # older folders: no status
        status = label + (f": {p.get('reason')}" if p.get("reason") else "")
        rows.append([Cell(SYMBOLS.get(p.get("name"), str(p.get("name")))), Cell(fmt(p.get("value"))),
                     Cell(f"{fmt(p.get('ci_low'))} … {fmt(p.get('ci_high'))}"), Cell(_half(p)), Cell(status),
                     Cell(fmt(p.get("variance_inflation"), 3)), Cell(fmt(p.get("prior"))),
                     Cell(p.get("key") or "(derived: f1·λ)")])
    # the values first: on a phone the table scrolls, and the scenario key is the least read column
    return Table(key, "Fitted parameters (95 % intervals: AR(1) least squares, prewhitened HAC covariance)",
                 ["parameter", "value [-]", "95 % interval [-]", "± [% of value]", "status",
                  "variance inflation [-]", "prior [-]", "scenario key"], rows,
                 note="Status: identified = the log determines it; combined = fitted with a collinear partner held at "
                      "its prior (the value carries the combination the log fixes; its interval is given that prior); "
                      "prior = not fitted. calibrated_scenario.toml carries exactly these values. "
                      "Variance inflation of a regressor among the others (unit-norm columns): 1 = orthogonal, "
                      "> 1000 = unidentifiable.")


def derived_table(key: str, derived: list[dict]) -> Table:
    rows = []
    for d in derived:
        name = str(d.get("name", ""))
        label = DERIVED.get(name) or (f"drive {name[len('drive_share_'):]}: share of the power"
                                      if name.startswith("drive_share_") else name)
        fitted = bool(d.get("fitted", True))
        interval = (f"{fmt(100 * _num(d.get('ci_low')), fixed=1)} … {fmt(100 * _num(d.get('ci_high')), fixed=1)}"
                    if fitted else "— (not fitted)")
        rows.append([Cell(label), Cell(fmt(100 * _num(d.get("value")), fixed=1)), Cell(interval),
                     Cell(str(d.get("source", "")))])
    return Table(key, "No-load share and drive split, derived from the fit",
                 ["quantity", "value [%]", "95 % interval [%]", "source"], rows)


def fit_table(key: str, doc: dict) -> Table:
    boot = doc.get("bootstrap") or {}
    rows = [["R² of the power fit", fmt(doc.get("r2"), fixed=4), "-"],
            ["power MAE, fitted rows", f"{fmt(doc.get('mae_kw'), fixed=1)} ({fmt(100 * _num(doc.get('mae_fraction')), fixed=2)} %)",
             "kW (% of mean)"]]
    if doc.get("held_out_mae_kw") is not None:
        rows.append(["power MAE, held-out rows",
                     f"{fmt(doc.get('held_out_mae_kw'), fixed=1)} "
                     f"({fmt(100 * _num(doc.get('held_out_mae_fraction')), fixed=2)} %)", "kW (% of mean)"])
    rows += [["residual lag-1 autocorrelation", fmt(doc.get("residual_lag1_autocorrelation"), fixed=3), "-"],
             ["intervals", f"AR(1) ρ {fmt((doc.get('intervals') or {}).get('ar1'), fixed=3)}, "
                           f"{(doc.get('intervals') or {}).get('hac_lags', '—')} HAC lags; drive split: "
                           f"{boot.get('replicates', '—')} moving-block replicates", "-"],
             ["condition number of the regressors (unit-norm columns)", fmt(doc.get("condition_number"), 3), "-"],
             ["singular values", ", ".join(fmt(v, 3) for v in doc.get("singular_values") or []) or "—", "-"],
             ["rows (fitted) / segments", f"{doc.get('rows', '—')} ({doc.get('rows_fitted', '—')}) / "
                                          f"{doc.get('segments', '—')}", "-"],
             ["path pieces (tolerance)", f"{doc.get('path_pieces', '—')} ({fmt(doc.get('path_tolerance_m'))} m)", "-, m"]]
    chk = doc.get("self_check")
    if chk:
        passed = bool(chk.get("passed"))
        rows.append(["self-check: calibrated scenario along the log's path vs the fit",
                     Cell(f"{fmt(chk.get('scenario_kwh'), fixed=2)} vs {fmt(chk.get('fitted_kwh'), fixed=2)} kWh "
                          f"({100 * _num(chk.get('relative_difference')):+.3f} %, limit ±"
                          f"{100 * _num(chk.get('limit')):.1f} %): {'passed' if passed else 'FAILED'}",
                          "ok" if passed else "over"), "kWh"])
    ok = bool(doc.get("fit_ok"))
    rows.append(["confident fit", Cell("yes" if ok else "no (R² below 0.5)", "ok" if ok else "over"), "-"])
    return Table(key, "Fit statistics and identifiability", ["statistic", "value", "unit"], rows)


def passes_table(key: str, passes: list[dict], fit_until_s=None) -> Table:
    rows = []
    for p in passes:
        meas, pred = _num(p.get("measured_kwh")), _num(p.get("predicted_kwh"))
        diff = 100 * (pred / meas - 1) if meas > 0 else math.nan
        sc = _num(p.get("scenario_kwh"))
        sdiff = 100 * (sc / meas - 1) if meas > 0 and math.isfinite(sc) else math.nan
        kind = p.get("kind") or ("TG→MG" if p.get("direction") == 1 else "MG→TG")
        kind += f" {p['pattern']}" if p.get("pattern") else ""
        coal = _num(p.get("coal_t"))
        rows.append([Cell(str(int(p.get("index", 0)) + 1)), Cell(kind),
                     Cell(fmt(_num(p.get("start_s")) / 60, fixed=1)), Cell(fmt(_num(p.get("end_s")) / 60, fixed=1)),
                     Cell(fmt(meas, fixed=1)), Cell(fmt(pred, fixed=1)),
                     Cell("—" if math.isnan(diff) else f"{diff:+.2f}".replace("-", "−")),
                     Cell("—" if math.isnan(sc) else fmt(sc, fixed=1)),
                     Cell("—" if math.isnan(sdiff) else f"{sdiff:+.2f}".replace("-", "−")),
                     Cell("—" if not math.isfinite(coal) else fmt(coal, fixed=0)),
                     Cell("—" if not (coal > 0) else fmt(meas / coal, fixed=3)),
                     Cell("—" if not (coal > 0 and math.isfinite(sc)) else fmt(sc / coal, fixed=3)),
                     Cell(fmt(p.get("no_load_kwh"), fixed=1))])
    return Table(key, "Energy per pass, measured vs predicted",
                 ["stage", "kind", "start [min]", "end [min]", "measured [kWh]", "fit [kWh]",
                  "difference [%]", "calibrated scenario [kWh]", "difference [%]", "coal [t]", "measured [kWh/t]",
                  "predicted [kWh/t]", "no-load part [kWh]"], rows,
                 note="Passes MG→TG (towards the tailgate) and TG→MG, BIDI = the halves of a bidirectional cycle, "
                      "partial = less than 80 % of the face, stop = the shearer standing ≥ 2 min; energies by the trapezoid rule "
                      "within gap-free segments. 'calibrated scenario': calibrated_scenario.toml read back and run "
                      "along the log's path (the self-check)."
                      + ("" if fit_until_s is None else f" Rows after {fmt(fit_until_s)} s are held out: predicted, "
                                                        "not fitted."))


def _ratio_symbol(doc: dict) -> str:
    """ξ or β: the speed ratio of the run's transport model (older folders: ξ, the constant ratio)."""
    return "β" if (doc.get("transport") or {}).get("model") == "flight_spill" or (
        (doc.get("settings") or {}).get("transport_model") == "flight_spill") else "ξ"


def calibrate_section(folder: Path, doc: dict, key: str, figures, versions) -> Section:
    """The section of one calibrate run folder."""
    st = doc.get("settings") or {}
    params = doc.get("parameters") or []
    sec = Section(key=key, kind="calibrate", title=f"calibrate — {doc.get('log', folder.name)}", folder=str(folder),
                  intro="Friction-type resistance coefficients fitted to the drive log by bounded linear least "
                        "squares on the power, the logged shearer path driving the dynamic coal-flow model "
                        "(MODEL.md §15).")
    sec.settings = [("log", str(doc.get("log", "—"))), ("scenario (priors)", str(st.get("scenario", "—"))),
                    ("seed", str(doc.get("seed", "—"))),
                    ("bootstrap replicates", str((doc.get("bootstrap") or {}).get("replicates", "—")))]
    if st:
        sec.settings += [("gap limit", f"{fmt(st.get('gap_limit_s'))} s"),
                         ("rows dropped (missing values)", str(st.get("dropped_rows", "—"))),
                         ("fitted up to", "all rows" if st.get("fit_until_s") is None else f"{fmt(st['fit_until_s'])} s"),
                         ("transport model", str(st.get("transport_model", (doc.get("transport") or {}).get(
                             "model", "constant_ratio")))),
                         (f"{_ratio_symbol(doc)} fitted on the delivered flow",
                          "yes" if st.get("fit_transport", st.get("fit_xi")) else "no")]
    held = (doc.get("transport") or {}).get("held") or {}
    if held:
        sec.settings.append(("flight spill: held at the scenario's values (not fitted)",
                             ", ".join(f"{k} = {fmt(v)} kg/m" for k, v in held.items())))
    sec.tables.append(parameters_table(f"{key}-parameters", params))
    if doc.get("derived"):
        sec.tables.append(derived_table(f"{key}-derived", doc["derived"]))
    sec.tables.append(fit_table(f"{key}-fit", doc))
    if doc.get("passes"):
        sec.tables.append(passes_table(f"{key}-passes", doc["passes"], st.get("fit_until_s")))
    if not doc.get("fit_ok"):
        sec.warnings.append(f"no confident fit (R² = {fmt(doc.get('r2'), fixed=3)}): the calibrated scenario keeps "
                            "the prior values")
    sec.warnings += [str(m) for m in doc.get("messages") or []]
    sec.figures = figures(folder, FIGURES)
    sec.versions = versions(doc)
    return sec
