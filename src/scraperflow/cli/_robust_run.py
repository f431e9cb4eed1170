"""``scraperflow optimize --robust SPEC.toml``: the robust run behind the option (see optimize/robust.py)."""

from __future__ import annotations

import sys
from contextlib import nullcontext
from pathlib import Path

import click

from scraperflow.cli import _ui
from scraperflow.errors import InputError

DEFAULT_OUT = Path("scraperflow-out") / "optimize-robust"


def robust_command(spec_file: Path, scenario_file, algorithm, population_size, generations, seed, out_dir,
                   default_out: Path) -> None:
    """Load the spec, run the robust and the nominal optimisation, print the comparison, write the outputs."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table

    from scraperflow.optimize.decision import NoFeasibleFrontError
    from scraperflow.optimize.robust import load_robust_spec, optimize_robust, with_overrides, write_robust_outputs

    if scenario_file is not None:
        raise InputError("--robust: the base scenario comes from the spec (base_scenario); drop SCENARIO")
    if algorithm is not None:
        raise InputError("--robust: set the algorithm in the spec ([optimizer] algorithm)")
    spec, base = load_robust_spec(spec_file)
    spec = with_overrides(spec, population_size, generations, seed)
    out_dir = DEFAULT_OUT if Path(out_dir) == Path(default_out) else out_dir
    console = _ui.console(width=None if sys.stdout.isatty() else 150)
    obj = spec.objective
    stat = obj.statistic.value + (f" (q = {obj.q:g})" if obj.q is not None else "")
    console.print(f"[bold]robust[/bold] {spec.name}: {stat} of {obj.response} over {spec.sample.size} samples of "
                  f"{', '.join(spec.uncertain)}; constraints at reliability {spec.constraints.reliability:g}; "
                  f"N={spec.optimizer.population_size} G={spec.optimizer.generations} seed={spec.optimizer.seed}")
    use_dask = spec.sample.size >= spec.execution.dask_min_sample
    if use_dask:
        from scraperflow.sweep.run import open_client

        ctx = open_client(spec.execution.scheduler, spec.execution.workers, option="execution.scheduler")
    else:
        ctx = nullcontext(None)
    with ctx as client, Progress(TextColumn("[bold]robust[/bold]"), BarColumn(), MofNCompleteColumn(),
                                 TimeElapsedColumn(), console=console, transient=True) as progress:
        task = progress.add_task("generations", total=spec.optimizer.generations)
        try:
            result = optimize_robust(spec, base, client=client,
                                     on_generation=lambda g, total: progress.update(task, completed=g))
        except NoFeasibleFrontError as err:
            click.echo(f"error: {err}", err=True)
            sys.exit(1)
    try:
        files = write_robust_outputs(result, out_dir, spec_source=str(spec_file))
    except OSError as err:
        raise InputError(f"--out: cannot write to {out_dir}: {err}") from None
    table = Table(title="nominal vs robust: energy-optimal points C and compromises B")
    stat_col = f"statistic_{obj.response}"
    rel_cols = [c for c in result.comparison.columns if c.startswith("reliability_")]
    for col, just in (("point", "left"), ("v_q m/min", "right"), ("v_j m/min", "right"), ("n r/min", "right"),
                      ("kWh/t at nominal", "right"), (f"{stat} of {obj.response}", "right"),
                      ("min reliability", "right"), ("feasible at nominal", "left")):
        table.add_column(col, justify=just)
    for row in result.comparison.to_dict(orient="records"):
        rel = min((row[c] for c in rel_cols), default=1.0)
        table.add_row(row["point"], f"{row['haulage_speed_m_per_min']:.3f}", f"{row['chain_speed_m_per_min']:.2f}",
                      f"{row['drum_speed_r_per_min']:.2f}", f"{row['specific_energy_at_nominal_kwh_per_t']:.4f}",
                      f"{row[stat_col]:.5g}", f"{rel:.3f}", "yes" if row["feasible_at_nominal"] else "no")
    console.print(table)
    c = result.cost
    console.print(f"robust C vs nominal C: energy at the nominal scenario {c['energy_at_nominal_percent']:+.2f} %; "
                  f"{stat} of {obj.response} {c['statistic_percent']:+.2f} %; robust loop {result.elapsed_s:.2f} s "
                  f"({result.evaluations} candidates x {spec.sample.size} samples"
                  f"{', on Dask' if result.uses_dask else ''})")
    console.print("wrote " + ", ".join(str(f) for f in files))
