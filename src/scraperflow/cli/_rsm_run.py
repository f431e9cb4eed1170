"""Implementation of ``scraperflow rsm``, imported when the command runs (docs/rsm.md, §9).

Reads the runs (a CSV, ``--runs``, 2–6 factors under any names, every column accounted for)
or evaluates the model at a Box–Behnken design of the scenario's speed ranges, codes the
factors (from the runs' own levels, or from the scenario's bounds with ``--coding bounds``),
fits the chosen model to the (transformed) response, prints the coding, the ANOVA table and
fit statistics, and writes into ``--out``:

* ``design.csv``: runs (natural and coded factors), response, transformed response, fit,
  residual, leverage;
* ``anova.csv``, ``anova.json``: ANOVA rows (Type III SS) and fit statistics;
* ``coefficients.csv``, ``coefficients.json``: coefficients in coded and natural units;
* ``surface_AB.png`` … (every factor pair up to four factors, the six strongest pairs for five
  or six), ``predicted_vs_actual.png``, ``pareto.png``.

Every input is checked before anything is written; all files are staged and published
together by :class:`scraperflow.io.OutputDir`, so a failed run leaves no output behind.
"""

from __future__ import annotations

import math
from pathlib import Path

import click
import numpy as np
import pandas as pd
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from scraperflow.cli import _ui
from scraperflow.errors import RunsFileError, ScenarioError
from scraperflow.io import OutputDir, check_out_dir, write_csv, write_json
from scraperflow.rsm.anova import AnovaTable, anova, coded_coefficients, natural_coefficients
from scraperflow.rsm.design import (
    SPEED_FACTOR_NAMES,
    Design,
    box_behnken_design,
    central_composite,
    evaluate_design,
    factors_from_runs,
    factors_from_scenario,
    response_unit,
)
from scraperflow.rsm.figures import surface_pairs, write_figures
from scraperflow.rsm.fit import (
    MODELS,
    TRANSFORMS,
    RsmFit,
    fit_response_surface,
    inverse_transform,
)
from scraperflow.rsm.runs import read_experiment
from scraperflow.scenario import load_scenario

DEFAULT_OUT = Path("scraperflow-out") / "rsm"
_MODEL_TEXT = {"linear": "linear", "2fi": "2FI", "quadratic": "full quadratic"}
#: Factor codings (``--coding``).
CODINGS = ("runs", "extremes", "bounds")
_CODING_TEXT = {
    "runs": "the runs' own levels (centre = (max + min)/2, half-range = (max − min)/2)",
    "extremes": "the runs' extreme levels at ±1 (centre = (max + min)/2, half-range = (max − min)/2)",
    "bounds": "the scenario's optimisation bounds",
}


def _num(v: float, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    if v == 0:
        return "0"
    return f"{v:.{digits}g}"


def _p(v: float) -> str:
    if v is None or math.isnan(v):
        return ""
    return "< 0.0001" if v < 1e-4 else f"{v:.4f}"


def _ss_unit(fit: RsmFit) -> str:
    """Unit of the sums of squares: u² (none), u (sqrt), transformed units otherwise."""
    u = fit.response_unit
    if u in ("", "-"):
        return "-"
    if fit.transform == "none":
        return f"{u}²" if len(u) == 1 else f"({u})²"
    if fit.transform == "sqrt":
        return u
    return "transformed units"


def _print_results(console: Console, fit: RsmFit, table: AnovaTable, source: str) -> None:
    title = (
        f"ANOVA of {fit.scale_label} — {_MODEL_TEXT[fit.model]} model, Type III (partial) sums of squares "
        f"[{_ss_unit(fit)}], {fit.n_runs} runs ({source})"
    )
    t = Table(title=escape(title), title_justify="left")
    for col in ("Source", "Sum of squares", "df", "Mean square", "F value", "p-value", ""):
        t.add_column(col, justify="left" if col in ("Source", "") else "right")
    for r in table.rows:
        t.add_row(r.source, _num(r.sum_of_squares), str(r.df), _num(r.mean_square), _num(r.f_value),
                  _p(r.p_value), r.significance)
    console.print(t)
    console.print("significance: *** p < 0.001, ** p < 0.01, * p < 0.05, . p < 0.1")

    s = Table(title="Fit statistics", title_justify="left", show_header=False)
    s.add_column("statistic")
    s.add_column("value", justify="right")
    s.add_row("Std. dev.", _num(table.std_dev))
    s.add_row("Mean", _num(table.mean))
    s.add_row("C.V. %", _num(table.cv_percent))
    s.add_row("R²", f"{table.r_squared:.4f}")
    s.add_row("Adjusted R²", f"{table.adj_r_squared:.4f}")
    pred = "n/a (run(s) " + ", ".join(map(str, table.leverage_one_runs)) + " with leverage 1)" \
        if table.leverage_one_runs else f"{table.pred_r_squared:.4f}"
    s.add_row("Predicted R²", pred)
    s.add_row("PRESS", _num(table.press) or "n/a")
    s.add_row("Adeq. precision", _num(table.adeq_precision))
    if fit.transform == "boxcox":
        ci = fit.boxcox_lambda_ci
        s.add_row("Box–Cox λ", f"{fit.boxcox_lambda:.4g}" + (f" (95 % CI {ci[0]:.3g} … {ci[1]:.3g})" if ci else ""))
    console.print(s)

    c = Table(title=escape(f"Coefficients in coded factors ({fit.scale_label})"), title_justify="left")
    for col in ("Term", "Coefficient", "Std. error", "95 % CI", "t", "p-value", "VIF"):
        c.add_column(col, justify="left" if col == "Term" else "right", no_wrap=True)
    coefs = coded_coefficients(fit)
    # round-off of exactly-zero effects (e.g. B of sqrt(Sa)) is printed as 0; the files keep it
    zero = 1e-10 * float(np.max(np.abs(coefs.coefficient)))
    for _, row in coefs.iterrows():
        b, tv = (0.0, 0.0) if abs(row.coefficient) < zero else (row.coefficient, row.t_value)
        c.add_row(row.term, _num(b, 6), _num(row.std_error), f"{_num(row.ci_low)} … {_num(row.ci_high)}",
                  _num(tv), _p(row.p_value), _num(row.vif, 3))
    console.print(c)


def _design_frame(fit: RsmFit, runs: np.ndarray) -> pd.DataFrame:
    frame = fit.design.to_frame()
    frame["run"] = runs
    frame[fit.response] = fit.y
    frame["transformed_response"] = fit.z
    frame["fitted_transformed"] = fit.fitted
    frame["residual_transformed"] = fit.z - fit.fitted
    frame[f"predicted_{fit.response}"] = inverse_transform(fit.fitted, fit.transform, fit.boxcox_lambda)
    frame["leverage"] = np.asarray(fit.results.get_influence().hat_matrix_diag, dtype=float)
    return frame


def _split(option: str, text: str | None) -> list[str] | None:
    if text is None:
        return None
    items = [t.strip() for t in text.split(",")]
    if not text.strip() or any(not t for t in items):
        raise RunsFileError(f"{option}: empty column name in {text!r} (give column names separated by commas)")
    return items


def _coding_text(coding: str, ccd) -> str:
    if ccd is None:
        return _CODING_TEXT[coding]
    runs = f"{ccd.n_factorial} factorial, {ccd.n_axial} axial, {ccd.n_center} centre runs, α = {ccd.alpha:.6g}"
    if coding == "runs":
        return (f"the runs' own levels, a central composite design ({runs}): factorial points at ±1, axial points "
                "at ±α (Montgomery, Design-Expert)")
    return (f"{_CODING_TEXT[coding]}; the runs form a central composite design ({runs}), so its axial points are at "
            f"±1 and its factorial points at ±{1 / ccd.alpha:.6g}")


def _coding_line(coding: str, factors, ccd=None) -> str:
    return (f"Coding ({coding}): factors coded from {_coding_text(coding, ccd)}: "
            + "; ".join(f.coding_text for f in factors))


def run_rsm(scenario_file, runs_file, response, model, transform, center_points, out_dir, *,
            factors=None, ignore=None, coding=None) -> None:
    """Run ``scraperflow rsm`` with the parsed options (see :func:`scraperflow.cli.rsm.rsm`)."""
    if coding is not None and coding not in CODINGS:
        raise ValueError(f"coding must be one of {CODINGS}, got {coding!r}")
    inputs = [scenario_file, runs_file]
    check_out_dir(out_dir, inputs=inputs)
    scenario = load_scenario(scenario_file)
    factor_names = _split("--factors", factors)
    ignore_names = _split("--ignore", ignore)
    ignored: tuple[str, ...] = ()
    if runs_file is not None:
        if center_points is not None:
            _ui.info("note: --center-points is ignored with --runs (the runs file fixes the design)")
        table = read_experiment(runs_file, response, factors=factor_names, ignore=ignore_names or ())
        response = table.response_columns[0]  # canonical (e_1e9_j -> energy_j)
        ignored = table.ignored_columns
        names = table.factor_columns
        coding = coding or "runs"
        if coding == "bounds":
            if sorted(names) != sorted(SPEED_FACTOR_NAMES):
                raise RunsFileError(
                    f"--coding bounds: the scenario's bounds code only the three speed factors "
                    f"({', '.join(SPEED_FACTOR_NAMES)}); the factors are {', '.join(names)}; use --coding runs"
                )
            fac = factors_from_scenario(scenario, names)
            for j, f in enumerate(fac):
                lo, hi = float(table.natural[:, j].min()), float(table.natural[:, j].max())
                if not (math.isclose(lo, f.low) and math.isclose(hi, f.high)):
                    _ui.info(
                        f"note: runs span {f.name} = {lo:g}…{hi:g} {f.unit}; --coding bounds codes it with "
                        f"the scenario range {f.low:g}…{f.high:g} {f.unit}")
        else:
            fac = factors_from_runs(names, table.natural, coding=coding)
        ccd = central_composite(table.natural) if coding in ("runs", "extremes") else None
        design = Design.from_natural(fac, table.natural)
        y = table.response(response)
        runs = table.frame["run"].to_numpy()
        source = f"runs file {runs_file}"
    else:
        for option, given in (("--factors", factor_names), ("--ignore", ignore_names)):
            if given is not None:
                raise ScenarioError(option, "only with --runs FILE (the generated design's factors are the three speeds)")
        # the generated design spans the bounds, so the codings are the same
        if coding == "extremes":
            raise ScenarioError("--coding", "extremes: only with --runs FILE (the generated Box–Behnken design "
                                            "spans the bounds; use runs or bounds)")
        coding = coding or "bounds"
        ccd = None
        fac = factors_from_scenario(scenario)
        n0 = center_points if center_points is not None else scenario.rsm.center_points
        design = box_behnken_design(fac, n0)
        # one vectorised batch over all runs (no per-run hook in rsm.design): progress per step
        with _ui.Progress(f"rsm: model at {design.n_runs} runs", 1.0) as bar:
            y = evaluate_design(scenario, design, [response])[response]
            bar.update(1.0)
        runs = np.arange(1, design.n_runs + 1)
        source = f"model, Box–Behnken design with {n0} centre point(s)"

    fit = fit_response_surface(design, y, model=model, transform=transform, response=response,
                               response_unit=response_unit(response))
    result = anova(fit)
    coded = coded_coefficients(fit)
    natural = natural_coefficients(fit)
    pairs = surface_pairs(fit)
    console = _ui.console()
    if not console.is_terminal:
        console = _ui.console(width=120)
    coding_line = _coding_line(coding, fac, ccd)
    console.print(escape(f"Coding ({coding}): factors coded from {_coding_text(coding, ccd)}:"))
    for f in fac:
        console.print(escape(f"  {f.coding_text} [{f.unit}]"))
    if ignored:
        console.print(escape(f"Ignored columns (--ignore): {', '.join(ignored)}"))
    _print_results(console, fit, result, source)
    k = len(fac)
    if len(pairs) < k * (k - 1) // 2:
        console.print(escape(
            f"Surface figures: the {len(pairs)} strongest of {k * (k - 1) // 2} factor pairs (Σ t² of their terms): "
            + ", ".join(fac[i].code + fac[j].code for i, j in pairs)))

    meta = {
        "response": response,
        "response_unit": fit.response_unit,
        "model": model,
        "transform": transform,
        "scale": fit.scale_label,
        "boxcox_lambda": fit.boxcox_lambda,
        "boxcox_lambda_ci95": list(fit.boxcox_lambda_ci) if fit.boxcox_lambda_ci else None,
        "source": source,
        "scenario": scenario.name,
        "coding": coding,
        "coding_description": coding_line,
        "central_composite": None if ccd is None else {"alpha": ccd.alpha, "n_factorial": ccd.n_factorial,
                                                       "n_axial": ccd.n_axial, "n_center": ccd.n_center},
        "factors": [
            {"code": f.code, "name": f.name, "symbol": f.symbol, "unit": f.unit, "low": f.low, "center": f.center,
             "high": f.high, "half_range": f.half_range}
            for f in fac
        ],
        "ignored_columns": list(ignored),
        "surface_pairs": [fac[i].code + fac[j].code for i, j in pairs],
    }
    coef_frame = pd.concat(
        [coded.assign(units="coded", factor_units="-"), natural.assign(units="natural")], ignore_index=True
    )[["units", "term", "coefficient", "std_error", "ci_low", "ci_high", "t_value", "p_value", "vif", "factor_units"]]
    comment = (f"scraperflow rsm: {fit.model} model of {fit.scale_label}; response unit {fit.response_unit}; "
               f"{coding_line}")
    with OutputDir(out_dir, inputs=inputs) as out:
        write_csv(out.file("design.csv"), _design_frame(fit, runs), header_comment=comment)
        write_csv(out.file("anova.csv"), result.to_frame(), header_comment=comment + "; Type III sums of squares")
        write_json(out.file("anova.json"), {**meta, "ss_type": "III", "rows": result.to_frame().to_dict("records"),
                                            "statistics": result.statistics()})
        write_csv(out.file("coefficients.csv"), coef_frame, header_comment=comment)
        write_json(out.file("coefficients.json"), {**meta, "coded": coded.to_dict("records"),
                                                   "natural": natural.to_dict("records")})
        with _ui.Progress("rsm: figures", 1.0) as bar:  # one call in rsm.figures: progress per step
            write_figures(fit, out.path, pairs=pairs)
            bar.update(1.0)
    _ui.echo(f"wrote {out_dir}/ (design.csv, anova.csv/json, coefficients.csv/json, figures, scraperflow.log)")
