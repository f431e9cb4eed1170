"""Reproduction of the paper's ANOVA Tables 11 and 12 from its Table 10 (docs/model.md §9, V6).

Source: Lu Q., Chen Y., Cao X., Xie T., Mao Q., Leng J. (2025). Dynamic Coal Flow-Based
Energy Consumption Optimization of Scraper Conveyor. *Appl. Sci.* 15(13), 7366,
https://doi.org/10.3390/app15137366, Tables 10–12 (CSV copies in tests/data/paper/, as
printed). The transforms (not stated in the paper) are those of docs/model.md §9.4:

* Table 11: √E with E in J (E = e_1e9_j × 10⁹), full quadratic; SS in J.
* Table 12: √Sa with Sa in mm², two-factor-interaction model; SS in mm².

Tolerances (docs/model.md §12 V6): SS and MS 5×10⁻⁴ relative (10⁻⁶ absolute where printed 0);
F ±0.02; p ±10⁻⁴ ("<0.0001" means p < 10⁻⁴); coefficients ±0.1 (√E), ±10⁻³ (√Sa).
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np
import pytest

from scraperflow.rsm.anova import anova, coded_coefficients
from scraperflow.rsm.design import Design, factors_from_scenario
from scraperflow.rsm.fit import fit_response_surface, predict
from scraperflow.rsm.runs import read_runs
from scraperflow.scenario import case_study

PAPER = Path(__file__).resolve().parents[1] / "data" / "paper"

# docs/model.md §9.4, coded coefficients
COEF_SQRT_E = {"Intercept": 58485.3, "A": -22823.7, "B": 16915.6, "C": 1384.0, "AB": -6358.0, "AC": -1019.3,
               "BC": 69.7, "A^2": 10729.8, "B^2": -2219.9, "C^2": 189.2}
COEF_SQRT_SA = {"Intercept": 101.697, "A": 27.7323, "B": 0.0, "C": -14.5309, "AB": 0.0, "AC": -13.2220, "BC": 0.0}


def _source(printed: str) -> str:
    """'A (Vq)' -> 'A', 'A2' -> 'A^2', 'Cor Total' -> 'Cor Total'."""
    s = printed.split("(")[0].strip()
    m = re.fullmatch(r"([A-C])2", s)
    return f"{m.group(1)}^2" if m else s


def _printed(name: str) -> list[dict[str, str]]:
    with open(PAPER / name, encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _fit(response: str, model: str):
    runs = read_runs(PAPER / "table10_bbd.csv", [response])
    design = Design.from_natural(factors_from_scenario(case_study()), runs.natural)
    return fit_response_surface(design, runs.response(response), model=model, transform="sqrt",
                                response=response, response_unit="J" if response == "energy_j" else "mm²")


@pytest.fixture(scope="module")
def t11():
    fit = _fit("energy_j", "quadratic")
    return fit, anova(fit)


@pytest.fixture(scope="module")
def t12():
    fit = _fit("sa_mm2", "2fi")
    return fit, anova(fit)


def _check_rows(table, printed_rows, ss_key, ms_key):
    assert [_source(r["source"]) for r in printed_rows] == [r.source for r in table.rows]
    for pr in printed_rows:
        row = table.row(_source(pr["source"]))
        where = pr["source"]
        assert row.df == int(pr["df"]), where
        ss = float(pr[ss_key])
        if ss == 0.0:
            assert abs(row.sum_of_squares) <= 1e-6, where
        else:
            assert row.sum_of_squares == pytest.approx(ss, rel=5e-4), where
        if pr[ms_key]:
            ms = float(pr[ms_key])
            if ms == 0.0:
                assert abs(row.mean_square) <= 1e-6, where
            else:
                assert row.mean_square == pytest.approx(ms, rel=5e-4), where
        if pr["f_value"]:
            assert row.f_value == pytest.approx(float(pr["f_value"]), abs=0.02), where
        p = pr["p_value_printed"]
        if p.startswith("<"):
            assert row.p_value < float(p[1:]), where
        elif p:
            assert row.p_value == pytest.approx(float(p), abs=1e-4), where
        else:
            assert np.isnan(row.p_value), where


def test_table11_anova_energy(t11):
    _, table = t11
    _check_rows(table, _printed("table11_anova_energy.csv"), "sum_of_squares_j", "mean_square_j")
    # docs/model.md §9.4 checks at higher precision than printed
    assert table.row("Cor Total").sum_of_squares == pytest.approx(7.0682e9, rel=1e-4)
    assert table.row("Model").f_value == pytest.approx(117.4, abs=0.05)
    assert table.row("Model").p_value == pytest.approx(0.00116, abs=1e-5)
    assert table.ss_type == "III"


def test_table12_anova_lump(t12):
    _, table = t12
    _check_rows(table, _printed("table12_anova_lump.csv"), "sum_of_squares_mm2", "mean_square_mm2")
    assert table.row("Cor Total").sum_of_squares == pytest.approx(8764.1, rel=1e-5)
    assert table.row("Model").f_value == pytest.approx(38.30, abs=0.005)
    assert table.row("Model").p_value == pytest.approx(1.6e-4, abs=1e-5)


def test_coded_coefficients_sqrt_e(t11):
    fit, _ = t11
    got = dict(zip(coded_coefficients(fit).term, coded_coefficients(fit).coefficient))
    assert got.keys() == COEF_SQRT_E.keys()
    for term, value in COEF_SQRT_E.items():
        assert got[term] == pytest.approx(value, abs=0.1), term


def test_coded_coefficients_sqrt_sa(t12):
    fit, _ = t12
    got = dict(zip(coded_coefficients(fit).term, coded_coefficients(fit).coefficient))
    assert got.keys() == COEF_SQRT_SA.keys()
    for term, value in COEF_SQRT_SA.items():
        assert got[term] == pytest.approx(value, abs=1e-3), term


def test_back_transformed_energy_at_table8_points(t11):
    # docs/model.md §9.4: Ê/1e9 at the T8 points B 1.1938, C 1.1334, A 1.7671, original 1.4326
    fit, _ = t11
    pts = [[6.1, 31, 50], [7, 30, 41.6], [4.5, 32, 49.8], [6, 40, 35]]
    np.testing.assert_allclose(predict(fit, pts).mean / 1e9, [1.1938, 1.1334, 1.7671, 1.4326], atol=1e-4)


def test_raw_energy_and_type1_do_not_reproduce_table11():
    # §9.4: untransformed E gives F_model 23.58 (printed 117.41); §9.3: Type I A² 3.956e8 (printed 2.632e8)
    runs = read_runs(PAPER / "table10_bbd.csv", ["energy_j"])
    design = Design.from_natural(factors_from_scenario(case_study()), runs.natural)
    raw = anova(fit_response_surface(design, runs.response("energy_j"), model="quadratic"))
    assert raw.row("Model").f_value == pytest.approx(23.58, abs=0.01)
    fit = fit_response_surface(design, runs.response("energy_j"), model="quadratic", transform="sqrt")
    x, z = fit.X, fit.z

    def sse(cols):
        b, *_ = np.linalg.lstsq(x[:, cols], z, rcond=None)
        r = z - x[:, cols] @ b
        return float(r @ r)

    type1_a2 = sse(list(range(7))) - sse(list(range(8)))
    assert type1_a2 == pytest.approx(3.956e8, rel=5e-4)
    assert anova(fit).row("A^2").sum_of_squares == pytest.approx(2.632e8, rel=5e-4)
