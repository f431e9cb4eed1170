"""The report in a real browser: headless Chromium (Debian package ``chromium``).

Checks, from the DOM after the page's load event (the page writes them into
``<pre id="report-checks">``): every image decoded (naturalWidth > 0), no script error, every
expected table present; and from Chromium's log: no console message and no uncaught error.
Writes a desktop and a phone screenshot (PNG) into the test's tmp dir. Skipped, with the
reason, only when no Chromium is installed (``scripts/test.sh`` installs it when root).
"""

import json
import re
import shutil
import struct
import subprocess

import pytest

from scraperflow.report.html import build_report, write_report

CHROMIUM = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None)
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no Chromium installed (apt-get install chromium; "
                                                          "scripts/test.sh does it when root)")


def _chromium(profile, *args, timeout=120):
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run", "--hide-scrollbars",
           f"--user-data-dir={profile}", "--enable-logging=stderr", "--v=0", "--virtual-time-budget=10000", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def _png_size(path):
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


@pytest.fixture(scope="module")
def rendered(run_dirs, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("browser")
    rep = build_report([run_dirs[k] for k in ("simulate", "optimize", "rsm", "validate", "calibrate", "cycle", "unknown")],
                       reproduce=True)
    html = write_report(rep, tmp / "report.html")
    return rep, html, tmp


def test_report_loads_in_chromium(rendered):
    rep, html, tmp = rendered
    r = _chromium(tmp / "profile", "--dump-dom", html.as_uri())
    assert r.returncode == 0, r.stderr[-2000:]
    m = re.search(r'<pre id="report-checks"[^>]*>(.*?)</pre>', r.stdout, re.S)
    assert m and m.group(1), "the page's load-event checks did not run"
    checks = json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    assert checks["ready"] is True
    assert checks["errors"] == []
    assert len(checks["images"]) == rep.figure_count == 25  # validate: 4 figures per transport model
    bad = [im["src"] for im in checks["images"] if not (im["complete"] and im["w"] > 0 and im["h"] > 0)]
    assert not bad, f"images not decoded: {bad}"
    assert checks["tables"] == rep.table_keys
    for key in ("summary-checks", "repro-table4", "repro-table8", "repro-table10", "repro-table11", "repro-table12",
                "run1-results", "run2-table8", "run3-anova", "run4-table4", "run5-parameters", "run5-derived",
                "run5-fit", "run5-passes"):
        assert key in checks["tables"]
    console = [ln for ln in r.stderr.splitlines() if ":CONSOLE" in ln or "Uncaught" in ln]
    assert not console, console


@pytest.mark.parametrize("name, size", [("desktop", (1280, 2000)), ("phone", (390, 2000))])
def test_screenshots(rendered, name, size):
    rep, html, tmp = rendered
    png = tmp / f"report_{name}.png"
    r = _chromium(tmp / f"profile-{name}", f"--window-size={size[0]},{size[1]}", f"--screenshot={png}", html.as_uri())
    assert r.returncode == 0 and png.is_file(), r.stderr[-2000:]
    assert _png_size(png) == size
    assert png.stat().st_size > 20_000  # a rendered page, not a blank one


def test_print_layout_starts_each_section_on_a_new_page(rendered):
    """Print CSS: page breaks before the reproduction and every run section (PDF page count)."""
    rep, html, tmp = rendered
    pdf = tmp / "report.pdf"
    r = _chromium(tmp / "profile-print", "--no-pdf-header-footer", f"--print-to-pdf={pdf}", html.as_uri())
    assert r.returncode == 0 and pdf.is_file(), r.stderr[-2000:]
    pages = len(re.findall(rb"/Type\s*/Page[^s]", pdf.read_bytes()))
    assert pages >= 1 + 1 + len(rep.sections)


def test_design_summary_prints_on_one_a4_page(run_dirs, tmp_path):
    from scraperflow.report.html import render_html

    rep = build_report([run_dirs["simulate"], run_dirs["optimize"]])
    rep.sections = []  # the summary alone
    html = tmp_path / "summary.html"
    html.write_text(render_html(rep), encoding="utf-8")
    pdf = tmp_path / "summary.pdf"
    r = _chromium(tmp_path / "profile", "--no-pdf-header-footer", f"--print-to-pdf={pdf}", html.as_uri())
    assert r.returncode == 0 and pdf.is_file(), r.stderr[-2000:]
    assert len(re.findall(rb"/Type\s*/Page[^s]", pdf.read_bytes())) == 1


@pytest.fixture(scope="module")
def rendered_calibrate(run_dirs, tmp_path_factory):
    """A report of one calibrate run: its section sits in the first screen, so the screenshots show it."""
    tmp = tmp_path_factory.mktemp("browser-calibrate")
    rep = build_report([run_dirs["calibrate"]])
    return rep, write_report(rep, tmp / "report_calibrate.html"), tmp


def test_calibrate_report_loads_in_chromium(rendered_calibrate):
    rep, html, tmp = rendered_calibrate
    r = _chromium(tmp / "profile", "--dump-dom", html.as_uri())
    assert r.returncode == 0, r.stderr[-2000:]
    m = re.search(r'<pre id="report-checks"[^>]*>(.*?)</pre>', r.stdout, re.S)
    checks = json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    assert checks["ready"] is True and checks["errors"] == []
    assert [im["src"] for im in checks["images"]] == ["power_fit.png", "residuals.png", "energy_per_pass.png"]
    assert all(im["complete"] and im["w"] > 0 and im["h"] > 0 for im in checks["images"]), checks["images"]
    assert checks["tables"] == rep.table_keys == ["run1-parameters", "run1-derived", "run1-fit", "run1-passes"]
    console = [ln for ln in r.stderr.splitlines() if ":CONSOLE" in ln or "Uncaught" in ln]
    assert not console, console


@pytest.mark.parametrize("name, size", [("desktop", (1280, 2600)), ("phone", (390, 2600))])
def test_calibrate_screenshots(rendered_calibrate, name, size):
    rep, html, tmp = rendered_calibrate
    png = tmp / f"report_calibrate_{name}.png"
    r = _chromium(tmp / f"profile-{name}", f"--window-size={size[0]},{size[1]}", f"--screenshot={png}", html.as_uri())
    assert r.returncode == 0 and png.is_file(), r.stderr[-2000:]
    assert _png_size(png) == size
    assert png.stat().st_size > 20_000
