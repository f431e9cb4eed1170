"""`scraperflow rsm` against two published response-surface analyses with printed ANOVA tables.

(a) Box–Behnken design, 3 factors, 15 runs:
    Myers R.H., Montgomery D.C. (2002), *Response Surface Methodology: Process and Product
    Optimization Using Designed Experiments*, 2nd ed., Wiley, Example 7.5, p. 347: viscosity
    against temperature (A), agitation (B) and rate (C); full quadratic model, partial
    (Type III) sums of squares; actual-factor equation. Data: tests/data/rsm/myers_montgomery_ex7_5_bbd.csv.

    The example with the SS 8 / 55.12 / 45.13 of A / B / C is this 3-factor, 15-run design,
    not a 4-factor, 29-run one. The 4-factor case is checked in tests/rsm/test_rsm_anova.py
    (against statsmodels' anova_lm) and tests/cli/test_cli_rsm.py.

(b) Central composite design, 2 factors, 13 runs:
    Montgomery D.C. (2001), *Design and Analysis of Experiments*, 5th ed., Wiley, Example 11-1,
    p. 431, the chemical-process yield CCD (Example 11.2 in later editions): yield against
    time (A) [min] and temperature (B) [°F], α = √2, 5 centre runs; full quadratic model,
    Design-Expert ANOVA with lack of fit and pure error; actual-factor equation; maximum.
    Data: tests/data/rsm/montgomery_dae_ex11_ccd.csv.

Both printed tables were read from the books as reprinted by ReliaSoft's reference examples
("Box Behnken RSM" and "Central Composite Response Surface Method", reliawiki.org). Every
printed number is checked to its printed precision (half a unit in the last printed digit;
"<0.0001" means p < 10⁻⁴), with two documented exceptions:

* (a) F of BC is printed as 1.22, but its printed SS 12.25 and the printed residual MS 10.25
  give 12.25/10.25 = 1.195, and the printed p 0.3241 is that of F = 1.195 on (1, 5) df
  (F = 1.22 would give p = 0.3197). The F of 1.22 is a misprint, in the book or in the reprint;
  we reproduce 1.195 and p 0.3241.
* (b) The book lists the axial levels rounded (92.07, 77.93, 182.07, 167.93), but its analysis
  used α = √2 exactly. With the rounded levels the SS of A² is 13.174 (printed 13.18) and the
  intercept of the actual equation is −1430.688 (printed −1430.52285). With α = √2 every printed
  number is reproduced. The CSV therefore holds 85 ± 5√2 and 175 ± 5√2 to 9 decimals.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from scipy import stats

from scraperflow.cli import main
from scraperflow.rsm.anova import anova, coded_coefficients, natural_coefficients
from scraperflow.rsm.design import Design, Factor, factors_from_runs
from scraperflow.rsm.fit import fit_response_surface
from scraperflow.rsm.runs import read_experiment

DATA = Path(__file__).resolve().parents[1] / "data" / "rsm"
BBD = DATA / "myers_montgomery_ex7_5_bbd.csv"
CCD = DATA / "montgomery_dae_ex11_ccd.csv"

# printed: source -> (SS, df, MS, F, p), as strings with the printed digits ("" = not printed)
MYERS_7_5 = {
    "Model": ("882.48", 9, "98.05", "9.57", "0.0114"),
    "A": ("8", 1, "8.00", "0.78", "0.4174"),
    "B": ("55.12", 1, "55.12", "5.38", "0.0681"),
    "C": ("45.13", 1, "45.13", "4.40", "0.09"),
    "A^2": ("200.83", 1, "200.83", "19.59", "0.0069"),
    "B^2": ("12.98", 1, "12.98", "1.27", "0.3115"),
    "C^2": ("48.52", 1, "48.52", "4.73", "0.0816"),
    "AB": ("16.00", 1, "16.00", "1.56", "0.2668"),
    "AC": ("484.00", 1, "484.00", "47.22", "0.001"),
    "BC": ("12.25", 1, "12.25", "1.22", "0.3241"),
    "Residual": ("51.25", 5, "10.25", "", ""),
    "Lack of Fit": ("33.25", 3, "11.08", "1.23", "0.4774"),
    "Pure Error": ("18", 2, "9.00", "", ""),
    "Cor Total": ("933.73", 14, "", "", ""),
}
#: printed numbers that disagree with the rest of the printed table (see the module docstring)
MYERS_7_5_MISPRINTS = {("BC", "F")}
# Viscosity = −58.875 + 2.65 T − 0.65 Ag − 11.125 R − 0.0118 T² + 0.3 Ag² − 0.145 R²
#             − 0.032 T·Ag + 0.088 T·R + 0.14 Ag·R   (printed actual-factor equation)
MYERS_7_5_ACTUAL = {
    "Intercept": "-58.875", "temperature": "2.65", "agitation": "-0.65", "rate": "-11.125",
    "temperature*agitation": "-0.032", "temperature*rate": "0.088", "agitation*rate": "0.14",
    "temperature^2": "-0.0118", "agitation^2": "0.3", "rate^2": "-0.145",
}

MONTGOMERY_CCD = {
    "Model": ("28.25", 5, "5.65", "79.85", "<0.0001"),
    "A": ("7.92", 1, "7.92", "111.93", "<0.0001"),
    "B": ("2.12", 1, "2.12", "30.01", "0.0009"),
    "A^2": ("13.18", 1, "13.18", "186.22", "<0.0001"),
    "B^2": ("6.97", 1, "6.97", "98.56", "<0.0001"),
    "AB": ("0.25", 1, "0.25", "3.53", "0.1022"),
    "Residual": ("0.5", 7, "0.071", "", ""),
    "Lack of Fit": ("0.28", 3, "0.094", "1.78", "0.2897"),
    "Pure Error": ("0.21", 4, "0.053", "", ""),
    "Cor Total": ("28.74", 12, "", "", ""),
}
# Yield = −1430.52285 + 7.80749 time + 13.27053 temp − 0.05505 time² − 0.04005 temp² + 0.01 time·temp
MONTGOMERY_CCD_ACTUAL = {
    "Intercept": "-1430.52285", "time": "7.80749", "temperature": "13.27053", "time*temperature": "0.01",
    "time^2": "-0.05505", "temperature^2": "-0.04005",
}


def _tol(printed: str) -> float:
    """Half a unit in the last printed digit (a hair wider so that printed ties pass)."""
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    return 0.5 * 10.0 ** (-decimals) * 1.001


def _agrees(value: float, printed: str) -> bool:
    if printed.startswith("<"):
        return value < float(printed[1:])
    return abs(value - float(printed)) <= _tol(printed)


def _fit(path: Path, response: str, factors=None):
    runs = read_experiment(path, response)
    factors = factors or factors_from_runs(runs.factor_columns, runs.natural)
    return fit_response_surface(Design.from_natural(factors, runs.natural), runs.response(response),
                                model="quadratic", response=response)


def _check_table(table, printed, misprints=()):
    assert [r.source for r in table.rows if r.source in printed] == [r.source for r in table.rows]
    for source, (ss, df, ms, f, p) in printed.items():
        row = table.row(source)
        assert row.df == df, source
        assert _agrees(row.sum_of_squares, ss), (source, "SS", row.sum_of_squares, ss)
        if ms:
            assert _agrees(row.mean_square, ms), (source, "MS", row.mean_square, ms)
        for what, value, text in (("F", row.f_value, f), ("p", row.p_value, p)):
            if not text:
                assert math.isnan(value), (source, what)
            elif (source, what) in misprints:
                assert not _agrees(value, text), (source, what, "documented misprint now agrees?")
            else:
                assert _agrees(value, text), (source, what, value, text)


def _check_actual(fit, printed):
    got = dict(zip(natural_coefficients(fit).term, natural_coefficients(fit).coefficient))
    assert got.keys() == printed.keys()
    for term, text in printed.items():
        assert _agrees(got[term], text), (term, got[term], text)


# --------------------------------------------------------------------------------------------
# (a) Myers & Montgomery (2002), Example 7.5: Box–Behnken, 3 factors
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def bbd():
    fit = _fit(BBD, "viscosity")
    return fit, anova(fit)


def test_myers_montgomery_7_5_anova(bbd):
    fit, table = bbd
    assert [f.coding_text for f in fit.design.factors] == [
        "A = (temperature − 175)/25", "B = (agitation − 7.5)/2.5", "C = (rate − 20)/5"]
    _check_table(table, MYERS_7_5, MYERS_7_5_MISPRINTS)
    # exact values behind the print (the design is orthogonal for A, B, C and the interactions)
    for source, ss in {"A": 8.0, "B": 55.125, "C": 45.125, "AB": 16.0, "AC": 484.0, "BC": 12.25,
                       "Residual": 51.25, "Pure Error": 18.0, "Lack of Fit": 33.25}.items():
        assert table.row(source).sum_of_squares == pytest.approx(ss, rel=1e-12), source


def test_myers_montgomery_7_5_bc_misprint(bbd):
    _, table = bbd
    bc = table.row("BC")
    assert bc.f_value == pytest.approx(12.25 / 10.25, rel=1e-12)  # 1.195, printed 1.22
    assert float(stats.f.sf(12.25 / 10.25, 1, 5)) == pytest.approx(0.3241, abs=5e-5)  # the printed p
    assert float(stats.f.sf(1.22, 1, 5)) == pytest.approx(0.3197, abs=5e-5)  # not the printed p


def test_myers_montgomery_7_5_coefficients(bbd):
    fit, _ = bbd
    _check_actual(fit, MYERS_7_5_ACTUAL)
    coded = dict(zip(coded_coefficients(fit).term, coded_coefficients(fit).coefficient))
    expected = {"Intercept": 62.0, "A": 1.0, "B": 2.625, "C": -2.375, "AB": -2.0, "AC": 11.0, "BC": 1.75,
                "A^2": -7.375, "B^2": 1.875, "C^2": -3.625}
    for term, value in expected.items():
        assert coded[term] == pytest.approx(value, abs=1e-9), term


# --------------------------------------------------------------------------------------------
# (b) Montgomery (2001), Example 11-1: central composite design, 2 factors
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def ccd():
    fit = _fit(CCD, "yield")
    return fit, anova(fit)


def test_montgomery_ccd_anova(ccd):
    fit, table = ccd
    # the runs form a CCD: coded as the book, factorial points ±1 (5 min, 5 °F per unit), axial points ±√2
    assert [f.coding_text for f in fit.design.factors] == ["A = (time_min − 85)/5", "B = (temperature − 175)/5"]
    assert [f.half_range for f in fit.design.factors] == pytest.approx([5.0, 5.0], rel=1e-9)
    assert np.abs(fit.design.coded).max() == pytest.approx(math.sqrt(2), rel=1e-9)
    _check_table(table, MONTGOMERY_CCD)


def test_montgomery_ccd_actual_equation_and_maximum(ccd):
    fit, _ = ccd
    _check_actual(fit, MONTGOMERY_CCD_ACTUAL)
    # printed maximum: yield 80.21 at time 87 min, temperature 176.5 °F (stationary point)
    b = dict(zip(natural_coefficients(fit).term, natural_coefficients(fit).coefficient))
    hess = np.array([[2 * b["time^2"], b["time*temperature"]], [b["time*temperature"], 2 * b["temperature^2"]]])
    xs = np.linalg.solve(hess, -np.array([b["time"], b["temperature"]]))
    ys = (b["Intercept"] + b["time"] * xs[0] + b["temperature"] * xs[1] + b["time^2"] * xs[0] ** 2
          + b["temperature^2"] * xs[1] ** 2 + b["time*temperature"] * xs[0] * xs[1])
    assert np.all(np.linalg.eigvalsh(hess) < 0)  # a maximum
    assert _agrees(xs[0], "87") and _agrees(xs[1], "176.5") and _agrees(ys, "80.21")


def test_montgomery_ccd_anova_does_not_depend_on_the_coding_scale(ccd):
    """The book codes the factorial points ±1 (5 min, 5 °F per unit), as the runs' coding of a CCD
    does; the extremes coding puts the axial points at ±1. Same centre, so same ANOVA and actual
    equation; coded coefficients scale by √2 per degree."""
    fit_book, _ = ccd
    runs = read_experiment(CCD, "yield")
    book = (Factor("time_min", "A", "time", "time", "min", 80.0, 90.0),
            Factor("temperature", "B", "temperature", "temperature", "-", 170.0, 180.0))
    assert [v for f in fit_book.design.factors for v in (f.low, f.high)] == pytest.approx([80.0, 90.0, 170.0, 180.0])
    fit = _fit(CCD, "yield", factors_from_runs(runs.factor_columns, runs.natural, coding="extremes"))
    assert [f.half_range for f in fit.design.factors] == pytest.approx([5 * math.sqrt(2)] * 2, rel=1e-9)
    table = anova(fit)
    fit_b = _fit(CCD, "yield", book)
    table_b = anova(fit_b)
    for r, rb in zip(table.rows, table_b.rows):
        assert (r.source, r.df) == (rb.source, rb.df)
        assert rb.sum_of_squares == pytest.approx(r.sum_of_squares, rel=1e-9, abs=1e-12), r.source
    _check_actual(fit_b, MONTGOMERY_CCD_ACTUAL)
    coded_b = dict(zip(coded_coefficients(fit_b).term, coded_coefficients(fit_b).coefficient))
    coded_r = dict(zip(coded_coefficients(fit).term, coded_coefficients(fit).coefficient))
    for term, power in {"Intercept": 0, "A": 1, "B": 1, "AB": 2, "A^2": 2, "B^2": 2}.items():
        assert coded_r[term] == pytest.approx(coded_b[term] * math.sqrt(2) ** power, rel=1e-9), term
    # the book's coding rounds to 79.94, 0.99, 0.52, 0.25, −1.38, −1.00
    np.testing.assert_allclose([coded_b[t] for t in ("Intercept", "A", "B", "AB", "A^2", "B^2")],
                               [79.94, 0.99497, 0.51517, 0.25, -1.37625, -1.00125], atol=5e-6)
    # the default coding of these runs gives the book's coded coefficients, the ones users compare with
    coded_d = dict(zip(coded_coefficients(fit_book).term, coded_coefficients(fit_book).coefficient))
    for term in coded_b:
        assert coded_d[term] == pytest.approx(coded_b[term], rel=1e-9, abs=1e-12), term
    assert runs.natural.shape == (13, 2)


def test_montgomery_ccd_rounded_axial_levels_miss_the_print(tmp_path):
    """Why the CSV holds 85 ± 5√2: the printed 92.07 etc. do not reproduce the printed analysis."""
    text = CCD.read_text(encoding="utf-8")
    for exact, printed in (("92.071067812", "92.07"), ("77.928932188", "77.93"),
                           ("182.071067812", "182.07"), ("167.928932188", "167.93")):
        assert exact in text
        text = text.replace(exact, printed)
    rounded = tmp_path / "rounded.csv"
    rounded.write_text(text, encoding="utf-8")
    fit = _fit(rounded, "yield")
    a2 = anova(fit).row("A^2").sum_of_squares
    assert a2 == pytest.approx(13.1742, abs=1e-4) and not _agrees(a2, "13.18")
    b0 = natural_coefficients(fit).coefficient.iloc[0]
    assert b0 == pytest.approx(-1430.688, abs=1e-3) and not _agrees(b0, "-1430.52285")


# --------------------------------------------------------------------------------------------
# both through the command line
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("path, response, printed", [(BBD, "viscosity", MYERS_7_5), (CCD, "yield", MONTGOMERY_CCD)])
def test_cli_reproduces_the_printed_tables(tmp_path, path, response, printed):
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["rsm", "--runs", str(path), "--response", response, "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "Coding (runs)" in res.output
    with open(out / "anova.csv", encoding="utf-8") as fh:
        rows = {r["source"]: r for r in csv.DictReader(line for line in fh if not line.startswith("#"))}
    assert set(rows) == set(printed)
    for source, (ss, df, *_rest) in printed.items():
        assert int(rows[source]["df"]) == df and _agrees(float(rows[source]["sum_of_squares"]), ss), source
    doc = json.loads((out / "anova.json").read_text())
    assert doc["coding"] == "runs" and doc["response"] == response
    if path == CCD:
        assert doc["central_composite"]["alpha"] == pytest.approx(math.sqrt(2), rel=1e-9)
        assert [f["half_range"] for f in doc["factors"]] == pytest.approx([5.0, 5.0])
        assert "axial points at ±α" in res.output and "A = (time_min − 85)/5" in res.output
    else:
        assert doc["central_composite"] is None
