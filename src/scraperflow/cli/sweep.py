"""``scraperflow sweep``: what-if studies over scenario inputs on a Dask cluster (docs/sweeps.md)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import click

from scraperflow.cli import _ui, main

DEFAULT_OUT = Path("scraperflow-out") / "sweep"


def _print_sensitivity(table, console) -> None:
    from rich.table import Table

    t = Table(title="Sobol indices (95 % bootstrap intervals)")
    for col, just in (("output", "left"), ("parameter", "left"), ("S1", "right"), ("± S1", "right"),
                      ("ST", "right"), ("± ST", "right")):
        t.add_column(col, justify=just)
    for row in table.frame().to_dict(orient="records"):
        t.add_row(row["output"], row["parameter"], f"{row['S1']:.3f}", f"{row['S1_conf']:.3f}", f"{row['ST']:.3f}",
                  f"{row['ST_conf']:.3f}")
    console.print(t)
    for name, why in table.skipped.items():
        console.print(f"[yellow]not analysed[/yellow] {name}: {why}")


def _print_summary(result, spec, console) -> None:
    from rich.table import Table

    frame = result.frame
    ok = frame[frame["status"] == "ok"]
    t = Table(title=f"sweep {spec.name}: {result.n_points} points, {len(ok)} evaluated")
    for col, just in (("output", "left"), ("min", "right"), ("median", "right"), ("max", "right")):
        t.add_column(col, justify=just)
    for name in spec.outputs.keep:
        v = ok[name].to_numpy(dtype=float)
        if v.size:
            t.add_row(name, f"{v.min():.5g}", f"{float(__import__('numpy').median(v)):.5g}", f"{v.max():.5g}")
    console.print(t)
    if result.n_errors:
        first = frame.loc[frame["status"] != "ok", "error"].iloc[0]
        console.print(f"[yellow]{result.n_errors} point(s) refused by the model[/yellow], e.g.: {first}")
    console.print(
        f"{result.n_tasks} batch(es) of up to {result.batch_size} point(s), {result.scheduler}; "
        f"{result.n_restored} point(s) restored from checkpoints; evaluation {result.elapsed_s:.2f} s")
    console.print("wrote " + ", ".join(str(f) for f in result.files))


@main.command("sweep")
@click.argument("spec_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Dask scheduler address (tcp://host:port); default: a local cluster of one process per core.")
@click.option("--workers", type=click.IntRange(1, 256), default=None,
              help="Worker processes of the local cluster (default: the machine's cores).")
@click.option("--serial", is_flag=True, default=False, help="Run the batches in this process, without Dask.")
@click.option("--batch-size", type=click.IntRange(1, 1_000_000), default=None,
              help="Points per Dask task (default: execution.batch_size, else chosen from points and workers).")
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path), default=DEFAULT_OUT,
              show_default=True, help="Output folder; a rerun into the same folder skips finished points.")
@click.option("--no-figures", is_flag=True, default=False, help="Skip the figures.")
def sweep(spec_file, scheduler, workers, serial, batch_size, out_dir, no_figures) -> None:
    """Run the points of SPEC_FILE (grid, LHS, Sobol or Saltelli design) and write results.parquet and figures."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from scraperflow.errors import InputError
    from scraperflow.sweep.run import check_scheduler_address, is_small_sweep, open_client, run_sweep
    from scraperflow.sweep.spec import load_sweep_spec

    if scheduler is not None:  # before any work or output
        scheduler = check_scheduler_address(scheduler)
    spec, base = load_sweep_spec(spec_file)
    if serial and scheduler:
        raise InputError("--serial and --scheduler exclude each other")
    console = _ui.console(width=None if sys.stdout.isatty() else 150)
    console.print(f"[bold]sweep[/bold] {spec.name}: {spec.n_points()} points ({spec.design.kind.value}, "
                  f"run {spec.run.kind.value}) over {', '.join(spec.parameters)}")
    small = not serial and not scheduler and not batch_size and is_small_sweep(spec)
    where = "serial" if serial else (f"on {scheduler}" if scheduler else
                                     f"on a local cluster ({workers or os.cpu_count()} workers)")
    if small:
        where = "in this process (too small to pay for a cluster)"

    def _go(client):
        with Progress(TextColumn("[bold]sweep[/bold]"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                      console=console, transient=True) as progress:
            task = progress.add_task("points", total=spec.n_points())
            return run_sweep(spec, base, out_dir, client=client, batch_size=batch_size,
                             on_progress=lambda done, total: progress.update(task, completed=done),
                             figures=not no_figures, spec_source=str(spec_file), scheduler=where)

    if serial or small:
        result = _go(None)  # a small sweep never starts a cluster: it could not pay for one
    else:
        with open_client(scheduler, workers) as client:
            result = _go(client)
    _print_summary(result, spec, console)
    if result.sensitivity is not None:
        _print_sensitivity(result.sensitivity, console)
