"""``scraperflow rsm``: the click command; the work is in :mod:`scraperflow.cli._rsm_run`.

The implementation (statsmodels, matplotlib) is imported only when the command runs, so the
other commands start fast.
"""

from __future__ import annotations

from pathlib import Path

import click

from scraperflow.cli import main, verbosity_options

DEFAULT_OUT = Path("scraperflow-out") / "rsm"
#: Same choices as :data:`scraperflow.rsm.fit.MODELS` / ``TRANSFORMS`` (checked by a test).
MODELS = ("linear", "2fi", "quadratic")
TRANSFORMS = ("none", "sqrt", "log", "boxcox")
#: Factor codings of ``--coding`` (:data:`scraperflow.cli._rsm_run.CODINGS`).
CODINGS = ("runs", "extremes", "bounds")


@main.command("rsm")
@click.argument("scenario_file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--runs", "runs_file", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="CSV of runs (2–6 factor columns + the response column) instead of evaluating the model.")
@click.option("--response", default="energy_j", show_default=True,
              help="The response: a column of --runs (file or canonical name), or a model output named "
                   "with its unit suffix, e.g. energy_j [J] or sa_mm2 [mm²].")
@click.option("--factors", "factors", default=None, metavar="COL,...",
              help="With --runs: the factor columns, in the order A, B, C, … "
                   "(default: every column that is not the response, run or ignored).")
@click.option("--ignore", "ignore", default=None, metavar="COL,...",
              help="With --runs: columns to leave out. Any other column that is not a factor is an error.")
@click.option("--coding", type=click.Choice(CODINGS), default=None,
              help="Coded ±1 levels: 'runs' = the runs' own levels (default with --runs): for a central "
                   "composite design the factorial points at ±1 and the axial points at ±α (Montgomery, "
                   "Design-Expert), otherwise the runs' min/max; 'extremes' = the runs' min/max always (a CCD's "
                   "axial points at ±1); 'bounds' = the scenario's optimisation bounds (the three speed factors only).")
@click.option("--model", "model", type=click.Choice(MODELS), default="quadratic", show_default=True,
              help="Polynomial model in the coded factors.")
@click.option("--transform", type=click.Choice(TRANSFORMS), default="none", show_default=True,
              help="Response transform (boxcox estimates and reports λ).")
@click.option("--center-points", type=click.IntRange(1, 20), default=None,
              help="Centre runs of the generated design (default: scenario rsm.center_points).")
@click.option("--out", "out_dir", type=click.Path(path_type=Path), default=DEFAULT_OUT,
              show_default=True, help="Output folder (an earlier output folder is replaced as a whole).")
@verbosity_options
def rsm(scenario_file, runs_file, response, factors, ignore, coding, model, transform, center_points,
        out_dir) -> None:
    """Response-surface analysis (Box–Behnken design, OLS fit, Type III ANOVA, figures).

    Without --runs, evaluates RESPONSE with the model at a Box–Behnken design over the
    scenario's speed bounds (v_q, v_j, n). With --runs, reads the runs from a CSV: 2 to 6
    factor columns under any names (units from the name suffixes), the --response column, an
    optional run column, and columns left out with --ignore. The paper's names vq_m_per_min,
    vj_m_per_min, n_r_per_min and e_1e9_j (read as energy_j = value × 10⁹ J) are accepted.
    """
    from scraperflow.cli._rsm_run import run_rsm

    run_rsm(scenario_file, runs_file, response, model, transform, center_points, out_dir,
            factors=factors, ignore=ignore, coding=coding)
