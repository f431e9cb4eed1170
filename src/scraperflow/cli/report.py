"""``scraperflow report``: one self-contained HTML report of run folders, optionally with the
paper reproduction (docs/report.md)."""

from __future__ import annotations

from pathlib import Path

import click

from scraperflow.cli import _ui, main
from scraperflow.errors import InputError


@main.command("report")
@click.argument("run_dirs", nargs=-1, metavar="[RUN_DIR]...", type=click.Path(path_type=Path))
@click.option("--reproduce", is_flag=True,
              help="Also run the paper reproduction (fast evaluator, rsm on Table 10, the paper-surrogate "
                   "optimisation; a few seconds) and lay out Tables 4, 8, 10, 11, 12 beside scraperflow's numbers.")
@click.option("--out", "out_file", type=click.Path(path_type=Path), default=None,
              help="HTML file to write [default: report.html; with --markdown only: no HTML].")
@click.option("--markdown", "markdown_file", type=click.Path(path_type=Path), default=None,
              help="With --reproduce: also write the reproduction as Markdown (how docs/reproduction.md is made).")
@click.option("--title", default=None, help="Title of the report.")
def report(run_dirs, reproduce, out_file, markdown_file, title) -> None:
    """Build an HTML report from RUN_DIR folders of simulate, optimize, optimize --cycle, cycle, sweep, rsm, validate, calibrate.

    Each folder's kind is detected from its JSON; a folder of another kind gets a "not
    recognised" line. The report opens with a design summary (power, chain tension, trough
    load, drum loading, lump coal, production and energy against their limits, for every run)
    and embeds every figure, so the file is self-contained.
    """
    from scraperflow.report.html import build_report, check_output_path, write_report

    if not run_dirs and not reproduce:
        raise InputError("RUN_DIR: give at least one run folder, or --reproduce")
    if markdown_file is not None and not reproduce:
        raise InputError("--markdown: needs --reproduce (it writes the reproduction tables)")
    for d in run_dirs:
        if not d.exists():
            raise InputError(f"RUN_DIR {d}: does not exist")
        if not d.is_dir():
            raise InputError(f"RUN_DIR {d}: not a folder")
    if out_file is None and markdown_file is None:
        out_file = Path("report.html")
    if out_file is not None:
        check_output_path(out_file, "--out")
    if markdown_file is not None:
        check_output_path(markdown_file, "--markdown")
    rep = build_report(list(run_dirs), reproduce=reproduce, title=title)
    if run_dirs and not reproduce and not any(sec.recognised for sec in rep.sections):  # an empty report is no report
        names = ", ".join(str(d) for d in run_dirs)
        what = "not a" if len(run_dirs) == 1 else "none is a"
        raise InputError(f"RUN_DIR {names}: nothing to report: {what} simulate, optimize, optimize --cycle, "
                         "cycle, sweep, rsm, validate or calibrate run folder (no summary.json, optimize_run.json, "
                         "optimize_cycle_run.json, sweep_run.json, anova.json, validation.json or calibration.json "
                         "of those commands)")
    if markdown_file is not None:
        from scraperflow.io import write_text
        from scraperflow.report.reproduce import to_markdown

        try:
            write_text(markdown_file, to_markdown(rep.reproduction))
        except OSError as err:
            raise InputError(f"--markdown {markdown_file}: cannot write: {err.strerror or err}") from None
        _ui.echo(f"wrote {markdown_file}")
    if out_file is not None:
        write_report(rep, out_file)
        n_flag = len(rep.summary.warnings)
        unknown = [s.folder for s in rep.sections if not s.recognised]
        for folder in unknown:
            _ui.info(f"note: {folder}: not recognised (no JSON of a scraperflow command it reads); "
                     "listed as such")
        _ui.echo(f"wrote {out_file}: {len(rep.sections)} run section(s), {len(rep.table_keys)} tables, "
                   f"{rep.figure_count} figures" + (", reproduction" if reproduce else "")
                   + (f"; {n_flag} value(s) outside their limits" if n_flag else ""))
