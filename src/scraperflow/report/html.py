"""Build the self-contained HTML report from run folders (and, optionally, the reproduction).

Templates ship in ``scraperflow/report/templates`` (Jinja2, autoescaped); figures are embedded
as base64 data URIs, so the report is one file that opens anywhere, offline, on a phone and in
print. The page carries a small script that records script errors and, on load, the natural
size of every image and the id of every table in ``<pre id="report-checks">`` (JSON), which
the browser test reads from the DOM.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, field
from pathlib import Path

import jinja2

from scraperflow import SCHEMA_VERSION, __version__
from scraperflow.errors import InputError
from scraperflow.io import write_text
from scraperflow.report.model import Section
from scraperflow.report.runs import LoadedRun, load_run
from scraperflow.report.summary import empty_summary, evaluate_points, summary_section

TEMPLATES = Path(__file__).resolve().parent / "templates"


@dataclass
class Report:
    """Everything the template renders."""

    title: str
    summary: Section
    sections: list[Section]
    reproduction: object | None = None  # scraperflow.report.reproduce.Reproduction
    generated: str = ""
    runs: list[LoadedRun] = field(default_factory=list)

    @property
    def table_keys(self) -> list[str]:
        """Ids of every table in the report (what the browser test expects to find)."""
        keys = [t.key for t in self.summary.tables]
        if self.reproduction is not None:
            keys += [self.reproduction.overview.key] + [t.key for p in self.reproduction.parts for t in p.tables]
        return keys + [t.key for s in self.sections for t in s.tables]

    @property
    def figure_count(self) -> int:
        return sum(len(s.figures) for s in self.sections)


def environment() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATES)), autoescape=True,
                              undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
                              keep_trailing_newline=True)


def _design_summary(runs: list[LoadedRun], reproduction) -> Section:
    """Summary of the first scenario's operating points, and the checks of every cycle, optimize --cycle and sweep run."""
    checks = [c for r in runs for c in r.checks]
    base = next((r for r in runs if r.scenario is not None and r.points), None)
    if base is not None:
        name = base.scenario.name
        points = [p for r in runs for p in r.points if p.scenario_name in ("", name) or p.scenario_name == name]
        others = sorted({r.scenario.name for r in runs if r.scenario is not None and r.points
                         and r.scenario.name != name})
        origin = (f"Operating points of the run folders for scenario “{name}”; simulate points from the dynamic "
                  "model, optimize points re-evaluated with the physical model (fast evaluator).")
        if others:
            origin += " Operating points of other scenarios (" + ", ".join(others) + ") are summarised in their own sections."
        if checks:
            origin += " Cycle, optimize --cycle and sweep runs are checked in the last table, each against its own scenario."
        return summary_section(base.scenario, points, origin=origin, run_checks=checks)
    if reproduction is not None:
        from scraperflow.report.reproduce import T8_ORDER, read_paper
        from scraperflow.scenario import case_study

        sc = case_study()
        rows = {r["point"]: r for r in read_paper("table08_results.csv")}
        speeds = [[float(rows[k][c]) for c in ("vq_m_per_min", "vj_m_per_min", "n_r_per_min")] for k in T8_ORDER]
        labels = [f"paper {k}" for k in T8_ORDER]
        from scraperflow.lump import lump_area_table10_m2

        sa = [float(lump_area_table10_m2(s[0] / 60, s[2] / 60)) * 1e6 for s in speeds]
        pts = evaluate_points(sc, labels, speeds, source="Table-8 point, physical model (fast evaluator)", sa_mm2=sa)
        return summary_section(sc, pts, origin="No simulate or optimize run folder given: the embedded case study at "
                                                "the paper's Table-8 points, physical model (fast evaluator).",
                               run_checks=checks)
    with_checks = next((r for r in runs if r.scenario is not None and r.checks), None)
    if with_checks is not None:
        return summary_section(with_checks.scenario, [], run_checks=checks,
                               origin=f"No simulate or optimize run folder given: the checks of the cycle, optimize "
                                      f"--cycle and sweep runs; equipment of scenario “{with_checks.scenario.name}”.")
    kinds = ", ".join(sorted({r.section.kind for r in runs})) or "none"
    return empty_summary(f"No operating point to summarise: the run folders ({kinds}) carry no scenario with "
                         "operating points or checks (simulate, optimize, cycle and sweep runs do).")


def build_report(run_dirs: list[Path], *, reproduce: bool = False, reproduction=None, title: str | None = None,
                 timestamp: bool = True) -> Report:
    """Read the run folders (and run the reproduction) into a :class:`Report`."""
    runs = [load_run(Path(d), i) for i, d in enumerate(run_dirs)]
    if reproduce and reproduction is None:
        from scraperflow.report.reproduce import build_reproduction

        reproduction = build_reproduction()
    summary = _design_summary(runs, reproduction)
    generated = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC") if timestamp else ""
    return Report(title=title or "scraperflow report", summary=summary, sections=[r.section for r in runs],
                  reproduction=reproduction, generated=generated, runs=runs)


def render_html(report: Report) -> str:
    from scraperflow.report.reproduce import html_view

    tpl = environment().get_template("report.html.j2")
    return tpl.render(title=report.title, version=__version__, schema_version=SCHEMA_VERSION,
                      generated=report.generated, summary=report.summary, sections=report.sections,
                      reproduction=None if report.reproduction is None else html_view(report.reproduction))


def check_output_path(out: Path, option: str = "--out") -> None:
    """Refuse an output path whose parent is a file, or that is a folder (exit 2 through InputError)."""
    out = Path(out)
    if out.is_dir():
        raise InputError(f"{option} {out}: is a folder; give a file name")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InputError(f"{option} {out}: {parent} is a file, not a folder")
            break


def write_report(report: Report, out: Path) -> Path:
    """Render and write the report atomically."""
    check_output_path(out)
    try:
        return write_text(out, render_html(report))
    except OSError as err:
        raise InputError(f"--out {out}: cannot write: {err.strerror or err}") from None
