"""Files and figures of a calibration: parameters JSON + CSV, calibrated scenario TOML, fit series, PNGs.

Everything is staged in an :class:`~scraperflow.io.OutputDir` and published together.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from scraperflow.calibrate.result import CalibrationResult  # noqa: E402
from scraperflow.io import OutputDir, write_csv, write_json, write_text  # noqa: E402
from scraperflow.scenario_toml import scenario_to_toml  # noqa: E402

FILES = ("calibration.json", "parameters.csv", "derived.csv", "energy_per_pass.csv", "calibrated_scenario.toml",
         "fit_series.csv", "power_fit.png", "residuals.png", "energy_per_pass.png")
_MAX_PLOT_POINTS = 20000


def parameters_frame(r: CalibrationResult) -> pd.DataFrame:
    """One row per parameter: value (the one written), 95 % interval, prior, status (identified, combined,
    prior), identifiable, reason."""
    return pd.DataFrame([{"parameter": e.name, "scenario_key": e.key, "value": e.value, "status": e.status,
                          "ci95_low": e.ci_low, "ci95_high": e.ci_high, "rel_half_width": e.rel_half_width,
                          "variance_inflation": e.variance_inflation, "prior": e.prior,
                          "identifiable": e.identifiable, "reason": e.reason} for e in r.parameters])


def passes_frame(r: CalibrationResult) -> pd.DataFrame:
    """One row per stage (pass MG→TG / TG→MG, BIDI or partial; stop): times, coal [t], measured and predicted
    (fit, calibrated scenario) energy [kWh] and kWh/t."""
    rows = []
    for p in r.passes:
        rows.append({"stage": p.index + 1, "kind": p.kind, "pattern": p.pattern, "direction": p.direction,
                     "start_s": p.start_s, "end_s": p.end_s, "duration_s": p.duration_s, "coal_t": p.coal_t,
                     "measured_kwh": p.measured_kwh, "predicted_kwh": p.predicted_kwh,
                     "scenario_kwh": p.scenario_kwh,
                     "difference": p.scenario_kwh / p.measured_kwh - 1 if p.measured_kwh > 0 else np.nan,
                     "measured_kwh_per_t": p.measured_kwh_per_t, "predicted_kwh_per_t": p.predicted_kwh_per_t,
                     "no_load_kwh": p.no_load_kwh})
    return pd.DataFrame(rows)


def toml_header(r: CalibrationResult, log_name: str) -> str:
    """Comment lines of the calibrated scenario: every parameter with its label, the self-check."""
    lines = [f"# calibrated to {log_name} by scraperflow calibrate (R² = {r.r2:.4f})",
             "# parameters: identified = the log determines it; combined = fitted along the combination of "
             "collinear parameters the log fixes, the undetermined direction held at the prior; prior = not fitted, "
             "the prior's value"]
    for e in r.parameters:
        if not e.key:
            continue
        ci = "" if not np.isfinite(e.ci_low) else f", 95 % [{e.ci_low:.4g}, {e.ci_high:.4g}]"
        why = f": {e.reason}" if e.reason else ""
        lines.append(f"#   {e.key} = {e.value:.6g}  {e.status}{ci}{why}")
    if r.self_check is not None:
        lines.append(f"# {r.self_check.describe()}")
    return "\n".join(" ".join(ln.split()) if ln.startswith("#") else ln for ln in lines) + "\n"


def annotate_toml(text: str, r: CalibrationResult) -> str:
    """Append the status of each fitted parameter to its key's line in the TOML text."""
    status = {e.key.split(".")[1]: e.status for e in r.parameters if e.key}
    out = []
    for line in text.splitlines():
        key = line.split("=", 1)[0].strip() if "=" in line and not line.lstrip().startswith("#") else ""
        if key in status:
            line = f"{line}  # {status[key]}" if "#" not in line else f"{line}; calibration: {status[key]}"
        out.append(line)
    return "\n".join(out) + "\n"


def derived_frame(r: CalibrationResult) -> pd.DataFrame:
    """One row per derived quantity: no-load share, head/tail (and per-drive) shares of the power."""
    return pd.DataFrame([{"quantity": d.name, "value": d.value, "ci95_low": d.ci_low, "ci95_high": d.ci_high,
                          "unit": "-", "fitted": d.fitted, "source": d.source} for d in r.derived])


def summary_dict(r: CalibrationResult, log_name: str, seed: int | None, settings: dict | None = None) -> dict:
    """The JSON document of a calibration (without the series).

    ``settings``: what the run was asked for (scenario, gap limit, fit-until, ...), stored as given.
    """
    held = ~np.asarray(r.fitted, bool)
    held_mae = float(np.mean(np.abs(r.measured_power_w[held] - r.predicted_power_w[held]))) if held.any() else None
    return {
        "command": "calibrate", "log": log_name, "seed": seed, "settings": dict(settings or {}),
        "fit_ok": r.fit_ok, "r2": r.r2, "residual_lag1_autocorrelation": r.residual_lag1,
        "intervals": {"method": "feasible GLS with AR(1) errors (Prais-Winsten within segments); prewhitened "
                                "Newey-West (HAC, Bartlett kernel, Andrews AR(1) bandwidth) covariance of theta; "
                                "lambda and derived shares from Gaussian draws of theta",
                      "ar1": r.residual_ar1, "hac_lags": r.hac_lags, "draws": r.n_boot},
        "bootstrap": {"method": "moving-block, within segments (drive split only)", "replicates": r.n_boot},
        "condition_number": r.condition_number, "singular_values": list(r.singular_values),
        "path_tolerance_m": r.path_tolerance_m, "path_pieces": r.path_pieces,
        "mae_kw": r.mae_w / 1e3, "mae_fraction": r.mae_fraction,
        "held_out_mae_kw": None if held_mae is None else held_mae / 1e3,
        "held_out_mae_fraction": None if held_mae is None else held_mae / float(np.mean(r.measured_power_w[held])),
        "rows": int(r.time_s.size), "rows_fitted": int(r.fitted.sum()), "segments": int(r.segment.max()) + 1,
        "parameters": [e.__dict__ for e in r.parameters],
        "derived": [d.__dict__ for d in r.derived],
        "passes": [{**p.__dict__, "duration_s": p.duration_s, "measured_kwh_per_t": p.measured_kwh_per_t,
                    "predicted_kwh_per_t": p.predicted_kwh_per_t} for p in r.passes],
        "held_at_prior": list(r.held),
        "self_check": None if r.self_check is None else {**r.self_check.__dict__,
                                                         "held_out_not_worse_than_prior": r.self_check.held_out_not_worse,
                                                         "description": r.self_check.describe()},
        "transport": dict(r.transport),
        "messages": list(r.messages), "timings_s": r.timings_s,
        "calibrated_scenario": r.scenario.model_dump(mode="json"),
    }


def _decimate(n: int) -> slice:
    return slice(None, None, max(1, -(-n // _MAX_PLOT_POINTS)))


def _by_segment(ax, t, y, seg, **kw):
    """Plot y(t) with a break at every segment boundary (NaN between segments)."""
    cut = np.flatnonzero(np.diff(seg) != 0) + 1
    tt = np.insert(t.astype(float), cut, np.nan)
    yy = np.insert(y.astype(float), cut, np.nan)
    ax.plot(tt / 60.0, yy, **kw)


def plot_power_fit(r: CalibrationResult, path: Path) -> None:
    """Measured and predicted total power over time; held-out rows shaded."""
    s = _decimate(r.time_s.size)
    t, seg = r.time_s[s], r.segment[s]
    fig, ax = plt.subplots(figsize=(10, 4.2), dpi=110)
    _by_segment(ax, t, r.measured_power_w[s] / 1e3, seg, lw=0.6, color="0.45", label="measured")
    _by_segment(ax, t, r.predicted_power_w[s] / 1e3, seg, lw=1.2, color="C0", label="model, fitted")
    if not r.fitted.all():
        t_held = r.time_s[~r.fitted]
        ax.axvspan(t_held.min() / 60, t_held.max() / 60, color="C1", alpha=0.1, label="held out")
    ax.set_xlabel("time [min]")
    ax.set_ylabel("power, all drives [kW]")
    ax.set_title(f"measured vs predicted power (R² = {r.r2:.3f})")
    ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_residuals(r: CalibrationResult, path: Path) -> None:
    """Residuals over time and their histogram."""
    s = _decimate(r.time_s.size)
    res = (r.measured_power_w - r.predicted_power_w) / 1e3
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 3.8), dpi=110, gridspec_kw={"width_ratios": [3, 1]})
    _by_segment(a, r.time_s[s], res[s], r.segment[s], lw=0.6, color="C3")
    a.axhline(0, color="k", lw=0.6)
    a.set_xlabel("time [min]")
    a.set_ylabel("measured − predicted [kW]")
    a.set_title(f"residuals (lag-1 autocorrelation {r.residual_lag1:.2f})")
    b.hist(res[r.fitted], bins=50, color="C3", alpha=0.7, orientation="horizontal")
    b.set_xlabel("rows")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_energy_per_pass(r: CalibrationResult, path: Path) -> None:
    """Energy of every pass, measured against predicted."""
    fig, ax = plt.subplots(figsize=(6, 4), dpi=110)
    idx = np.arange(len(r.passes))
    meas = [p.measured_kwh for p in r.passes]
    pred = [p.predicted_kwh for p in r.passes]
    ax.bar(idx - 0.2, meas, 0.4, label="measured", color="0.55")
    ax.bar(idx + 0.2, pred, 0.4, label="predicted", color="C0")
    empty = [p.no_load_kwh for p in r.passes]
    if np.all(np.isfinite(empty)):
        ax.bar(idx + 0.2, empty, 0.4, label="predicted, no-load part", color="none", edgecolor="k", hatch="//",
               lw=0.6)
    ax.set_xticks(idx, [f"{p.index + 1} {p.kind or ('TG→MG' if p.direction == 1 else 'MG→TG')}" for p in r.passes],
                  rotation=45 if len(r.passes) > 6 else 0, fontsize=8 if len(r.passes) > 6 else None)
    ax.set_xlabel("stage (pass direction, or stop)")
    ax.set_ylabel("energy [kWh]")
    ax.set_title("energy per pass, measured vs predicted")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write_outputs(r: CalibrationResult, out_dir: str | Path, *, log_name: str, seed: int | None,
                  figures: bool = True, settings: dict | None = None) -> list[str]:
    """Write every output of a calibration atomically; returns the file names."""
    names = []
    with OutputDir(out_dir) as out:
        write_json(out.file("calibration.json"), summary_dict(r, log_name, seed, settings))
        write_csv(out.file("parameters.csv"), parameters_frame(r),
                  header_comment=f"scraperflow calibrate: fitted parameters of {log_name}; 95 % intervals "
                                 "(AR(1)-prewhitened HAC covariance); kappa = f1*lambda"
                                 + (f"; {r.transport['description']}" if r.transport else ""))
        passed = r.self_check is None or r.self_check.passed
        if passed:  # a scenario that does not reproduce the fit is not written
            write_text(out.file("calibrated_scenario.toml"),
                       toml_header(r, log_name) + annotate_toml(scenario_to_toml(r.scenario), r))
        write_csv(out.file("energy_per_pass.csv"), passes_frame(r),
                  header_comment=f"scraperflow calibrate: energy per pass of {log_name}: measured, predicted by the fit, "
                                 "and by the calibrated scenario along the log's path (the self-check)")
        write_csv(out.file("fit_series.csv"), pd.DataFrame({
            "time_s": r.time_s, "segment": r.segment, "fitted": r.fitted, "measured_power_kw": r.measured_power_w / 1e3,
            "predicted_power_kw": r.predicted_power_w / 1e3,
            **({} if r.no_load_power_w is None else {"no_load_power_kw": r.no_load_power_w / 1e3})}),
            header_comment="measured and fitted power; no_load_power_kw: the model with the conveyor empty")
        write_csv(out.file("derived.csv"), derived_frame(r),
                  header_comment=f"scraperflow calibrate: no-load share of the energy and drive split of the power "
                                 f"of {log_name}; 95 % intervals (no-load share: from the θ covariance; drive "
                                 "split: moving-block bootstrap)")
        names += ["calibration.json", "parameters.csv", "derived.csv", "energy_per_pass.csv",
                  *(["calibrated_scenario.toml"] if passed else []), "fit_series.csv"]
        if figures:
            plot_power_fit(r, out.file("power_fit.png"))
            plot_residuals(r, out.file("residuals.png"))
            plot_energy_per_pass(r, out.file("energy_per_pass.png"))
            names += ["power_fit.png", "residuals.png", "energy_per_pass.png"]
    return names
