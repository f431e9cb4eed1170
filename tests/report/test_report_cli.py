"""``scraperflow report``: kinds detected, sections and summary rendered, bad input exits 2."""

import json
import re

import pytest
from click.testing import CliRunner

from scraperflow import __version__
from scraperflow.cli import main
from scraperflow.report.html import build_report
from scraperflow.report.runs import detect_kind
from scraperflow.report.summary import evaluate_points, summary_section
from scraperflow.scenario import case_study


def _report(args):
    return CliRunner().invoke(main, ["report", *args])


def test_detect_kinds(run_dirs):
    for kind in ("simulate", "optimize", "rsm", "validate", "calibrate", "cycle"):
        assert detect_kind(run_dirs[kind])[0] == kind
    assert detect_kind(run_dirs["unknown"]) == ("unknown", None)


def test_report_of_every_kind_is_self_contained(run_dirs, tmp_path):
    out = tmp_path / "r.html"
    r = _report([str(run_dirs[k]) for k in ("simulate", "optimize", "rsm", "validate", "calibrate", "cycle", "unknown")]
                + ["--out", str(out)])
    assert r.exit_code == 0, r.output
    html = out.read_text(encoding="utf-8")
    # one file: no external resources; every figure is a data URI
    assert not re.search(r'(src|href)="(?!data:|#|https://doi)', html)
    assert "<link" not in html
    assert html.count('src="data:image/png;base64,') == 3 + 3 + 5 + 2 * 4 + 3 + 3  # validate: 4 per transport model
    for key in ("summary-equipment", "summary-points", "summary-checks", "run1-results", "run2-table8", "run2-front",
                "run3-anova", "run3-coefficients", "run4-table4", "run5-parameters", "run5-derived", "run5-fit",
                "run5-passes", "run6-totals", "run6-stages", "run6-constraints"):
        assert f'id="{key}"' in html
    assert "not recognised" in html and "scraperflow.sweep" in html
    # flags are text, not colour only; units in the headers
    assert "✖ over limit" in html and "peak load outside the loading zones" in html
    assert "v_q [m/min]" in html and "energy per tonne [kWh/t]" in html
    # versions and settings of the runs
    assert f"package_version {__version__}" in html and "population × generations" in html
    # phone and print CSS
    assert "@media (max-width: 600px)" in html and "@media print" in html
    assert "nav.toc { display: none; }" in html[html.index("@media print"):]
    assert "break-before: page" in html
    assert "wrote" in r.output and "outside their limits" in r.output


def test_summary_flags_only_values_over_their_limit():
    sc = case_study()
    pts = evaluate_points(sc, ["original", "slow"], [[6, 40, 35], [2.8, 30, 50]], source="test")
    sec = summary_section(sc, pts, origin="")
    checks = {row[0].text: row[1:] for row in sec.tables[2].rows}
    trough = checks["peak load outside the loading zones [kg/m] (g_cap)"]
    assert trough[0].flag == "over" and trough[0].text == "615.4"  # 615.4 kg/m > 394.1 kg/m (flight spill)
    assert checks["steady load behind the shearer q_σ [kg/m], for information"][0].text == "563.9"
    assert trough[1].flag == "ok"
    assert all(c.flag == "ok" for c in checks["power at the worst moment (peak) [kW]"])
    assert all(c.flag == "ok" for c in checks["max chain tension S_max [kN]"])
    # the original speeds: the trough (615.4 > 394.1 kg/m) and the lump window (Sa 15456 > 10000 mm²)
    assert len(sec.warnings) == 2 and all(w.startswith("original") for w in sec.warnings)
    assert "394.1" in sec.warnings[0] and "15456" in sec.warnings[1]


def test_summary_from_optimize_alone_and_unknown_alone(run_dirs, tmp_path):
    rep = build_report([run_dirs["optimize"]], timestamp=False)
    labels = [row[0].text for row in rep.summary.tables[1].rows]
    assert labels[0].startswith("original") and len(labels) == 4
    rep = build_report([run_dirs["unknown"]], timestamp=False)
    assert not rep.summary.tables and "No operating point" in rep.summary.intro
    assert not rep.sections[0].recognised


def test_rsm_section_reproduces_table11_f(run_dirs):
    rep = build_report([run_dirs["rsm"]], timestamp=False)
    anova = rep.sections[0].tables[0]
    model = anova.rows[0]
    assert model[0].text == "Model" and model[4].text == "117.4"


@pytest.mark.parametrize("args, needle", [
    ([], "RUN_DIR"),
    (["/nonexistent/run"], "RUN_DIR /nonexistent/run"),
    (["--reproduce", "--markdown", "x.md", "--out", "{file}/r.html"], "--out"),
    (["{sim}", "--out", "{file}/r.html"], "--out"),
    (["{sim}", "--out", "{tmp}"], "--out"),
    (["{sim}", "--markdown", "m.md"], "--markdown"),
    (["{file}"], "RUN_DIR"),
    (["{bad}"], "RUN_DIR"),
])
def test_bad_input_exits_2_naming_the_argument(run_dirs, tmp_path, args, needle):
    f = tmp_path / "afile"
    f.write_text("x")
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "summary.json").write_text("{not json")
    subs = {"file": str(f), "sim": str(run_dirs["simulate"]), "tmp": str(tmp_path), "bad": str(bad)}
    args = [a.format(**subs) for a in args]
    r = CliRunner().invoke(main, ["report", *args])
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], r.output
    assert not list(tmp_path.glob("*.html")) and not list(f.parent.glob("r.html"))


def test_report_json_checks_block_present(run_dirs, tmp_path):
    out = tmp_path / "r.html"
    assert _report([str(run_dirs["simulate"]), "--out", str(out)]).exit_code == 0
    html = out.read_text(encoding="utf-8")
    assert '<pre id="report-checks" hidden></pre>' in html and "naturalWidth" in html
    json.dumps(html[:10])  # the file is text


def test_unreadable_folder_exits_2(run_dirs, tmp_path, monkeypatch):
    import pathlib

    target = tmp_path / "locked"
    target.mkdir()
    real = pathlib.Path.iterdir

    def iterdir(self):
        if self == target:
            raise PermissionError(13, "Permission denied")
        return real(self)

    monkeypatch.setattr(pathlib.Path, "iterdir", iterdir)
    r = CliRunner().invoke(main, ["report", str(target), "--out", str(tmp_path / "r.html")])
    assert r.exit_code == 2
    assert r.output.strip() == f"error: RUN_DIR {target}: cannot read the folder: Permission denied"
    assert not (tmp_path / "r.html").exists()


def test_validate_section_lists_the_three_table4_quantities(run_dirs):
    rep = build_report([run_dirs["validate"]], timestamp=False)
    t4 = rep.sections[0].tables[0]
    # both transport models, the scenario's own (flight spill) first, each with the three quantities
    assert t4.key == "run1-table4" and [r[1].text for r in t4.rows] == ["total coal [kg]", "spatial [kg/m]",
                                                                        "sensors [kg]"] * 2
    assert "flight_spill" in t4.rows[0][0].text and "xi=" in t4.rows[3][0].text
    settings = dict(rep.sections[0].settings)
    assert settings["scenario's transport model"].startswith("flight_spill")
    assert "surcharge_speed_ratio 0.749" in settings["flight_spill parameters"]


def test_calibrate_section(run_dirs):
    """Parameters with intervals and identifiability, no-load share and head/tail split, fit statistics,
    energy per pass, the three figures, settings, versions; a calibrate run alone gives no design summary."""
    rep = build_report([run_dirs["calibrate"]], timestamp=False)
    sec = rep.sections[0]
    assert sec.kind == "calibrate" and sec.recognised and "shuttle_2passes.csv" in sec.title
    tables = {t.key: t for t in sec.tables}
    params = {row[0].text: row for row in tables["run1-parameters"].rows}
    f = params["f (chain–pan friction)"]
    assert f[7].text == "resistance.chain_pan_friction" and f[4].text == "identified" and 1 <= float(f[5].text) < 1000
    lo, hi = (float(v) for v in f[2].text.split(" … "))
    assert lo < float(f[1].text) < hi and abs(float(f[1].text) / 0.32 - 1) < 0.02  # the log's true f = 0.32
    derived = {row[0].text: row for row in tables["run1-derived"].rows}
    s0 = derived["no-load share of the energy"]
    assert 20 < float(s0[1].text) < 80 and " … " in s0[2].text
    head = derived["head drives' share of the power"]
    assert head[1].text == "66.7" and head[2].text == "— (not fitted)" and "equal load sharing" in head[3].text
    stats = {row[0].text: row[1].text for row in tables["run1-fit"].rows}
    assert float(stats["R² of the power fit"]) > 0.99 and "power MAE, held-out rows" in stats
    assert "condition number of the regressors (unit-norm columns)" in stats
    assert len(tables["run1-passes"].rows) == 2
    assert [f.source for f in sec.figures] == ["power_fit.png", "residuals.png", "energy_per_pass.png"]
    settings = dict(sec.settings)
    assert settings["fitted up to"] == "4000 s" and settings["bootstrap replicates"] == "100"
    assert "package_version" in sec.versions
    assert not rep.summary.tables and "calibrate" in rep.summary.intro


def test_calibrate_section_of_a_failed_fit_warns(run_dirs, tmp_path):
    import shutil

    bad = tmp_path / "cal"
    shutil.copytree(run_dirs["calibrate"], bad)
    doc = json.loads((bad / "calibration.json").read_text())
    doc.update(fit_ok=False, r2=0.12)
    for p in doc["parameters"]:
        p.update(identifiable=False, status="prior", reason="power fit failed (R² too low)")
    (bad / "calibration.json").write_text(json.dumps(doc))
    sec = build_report([bad], timestamp=False).sections[0]
    assert sec.warnings[0].startswith("no confident fit (R² = 0.120)")
    fit = {row[0].text: row[1] for row in sec.tables[2].rows}
    assert fit["confident fit"].flag == "over"
    assert all(row[4].text.startswith("prior: power fit failed") for row in sec.tables[0].rows)


def test_cycle_section(run_dirs):
    """Cycle totals against their limits, one row per stage with the worst check, the checks, three figures."""
    rep = build_report([run_dirs["cycle"]], timestamp=False)
    sec = rep.sections[0]
    assert sec.kind == "cycle" and sec.recognised and "bidirectional" in sec.title
    tables = {t.key: t for t in sec.tables}
    totals = {row[0].text: row for row in tables["run1-totals"].rows}
    assert totals["specific energy"][2].text == "kWh/t" and 0.5 < float(totals["specific energy"][1].text) < 1.5
    assert totals["cycle production"][2].text == "t/h"
    # the original speeds overfill the trough in the cuts: flagged; the power is within the installed 3000 kW
    assert totals["peak load (dynamic; the trough check g_cap)"][1].flag == "over"
    assert totals["steady load behind the shearer, max over stages"][1].flag == ""  # reported, not the check
    # against the limit of the check g_pow and of the design summary: N_d P_rated / k = 3000 kW / 1.2
    assert totals["peak power, total"][1].flag == "ok"
    assert totals["peak power, total"][1].sub == "limit 2500 = 3000 installed ÷ k 1.2"
    stages = tables["run1-stages"].rows
    assert len(stages) == 14 and [r[2].text for r in stages].count("cut") == 2
    cuts = [r for r in stages if r[2].text == "cut"]
    assert all(r[-1].text.startswith("g_cap") and r[-1].flag == "over" for r in cuts)
    assert sum(float(r[7].text) for r in stages) == pytest.approx(float(totals["coal cut"][1].text), abs=0.5)
    assert {"g_cap", "g_pow", "g_ten", "g_drum"} <= {r[0].text for r in tables["run1-constraints"].rows}
    assert len(sec.figures) == 3 and any("g_cap exceeded" in w for w in sec.warnings)
    assert sec.versions
