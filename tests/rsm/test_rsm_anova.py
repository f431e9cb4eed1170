"""ANOVA (Type III), lack of fit and fit statistics against an independent numpy computation."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import stats

from scraperflow.rsm.anova import anova, replicate_groups, significance_mark
from scraperflow.rsm.design import Design, box_behnken_design, factors_from_scenario
from scraperflow.rsm.fit import fit_response_surface
from scraperflow.scenario import case_study

FACTORS = factors_from_scenario(case_study())
TRUE = np.array([50.0, -8.0, 6.0, 1.5, -2.0, 0.7, 0.3, 3.0, -1.0, 0.4])
NAMES = ["Intercept", "A", "B", "C", "AB", "AC", "BC", "A^2", "B^2", "C^2"]


def _matrix(coded):
    a, b, c = coded.T
    return np.column_stack([np.ones_like(a), a, b, c, a * b, a * c, b * c, a * a, b * b, c * c])


def _sse(x, y):
    b, *_ = np.linalg.lstsq(x, y, rcond=None)
    r = y - x @ b
    return float(r @ r)


@pytest.fixture(scope="module")
def synthetic():
    d = box_behnken_design(FACTORS, 5)  # 17 runs, 5 replicated centres
    rng = np.random.default_rng(20250713)
    y = _matrix(d.coded) @ TRUE + rng.normal(0.0, 0.8, d.n_runs)
    return d, y


def test_type3_anova_matches_drop_one_lstsq(synthetic):
    d, y = synthetic
    table = anova(fit_response_surface(d, y, model="quadratic"))
    x = _matrix(d.coded)
    n, p = x.shape
    sse = _sse(x, y)
    mse = sse / (n - p)
    sst = float(np.sum((y - y.mean()) ** 2))
    for j in range(1, p):
        ss = _sse(np.delete(x, j, axis=1), y) - sse
        row = table.row(NAMES[j])
        assert row.df == 1
        assert row.sum_of_squares == pytest.approx(ss, rel=1e-9, abs=1e-9)
        assert row.f_value == pytest.approx(ss / mse, rel=1e-9, abs=1e-9)
        assert row.p_value == pytest.approx(stats.f.sf(ss / mse, 1, n - p), rel=1e-7, abs=1e-12)
    model = table.row("Model")
    assert (model.df, table.row("Residual").df, table.row("Cor Total").df) == (9, 7, 16)
    assert model.sum_of_squares == pytest.approx(sst - sse, rel=1e-10)
    assert model.f_value == pytest.approx((sst - sse) / 9 / mse, rel=1e-10)
    assert table.row("Residual").sum_of_squares == pytest.approx(sse, rel=1e-10)
    assert table.row("Cor Total").sum_of_squares == pytest.approx(sst, rel=1e-12)
    assert table.r_squared == pytest.approx(1 - sse / sst, rel=1e-12)
    assert table.adj_r_squared == pytest.approx(1 - mse / (sst / (n - 1)), rel=1e-12)
    # the strong terms are found, the weakest truly-zero-ish ones need not be
    assert table.row("A").p_value < 1e-6 and table.row("B").p_value < 1e-6
    assert table.ss_type == "III"


def test_lack_of_fit_and_pure_error(synthetic):
    d, y = synthetic
    table = anova(fit_response_surface(d, y, model="quadratic"))
    centre = np.all(d.coded == 0, axis=1)
    ss_pe = float(np.sum((y[centre] - y[centre].mean()) ** 2))
    sse = _sse(_matrix(d.coded), y)
    lof, pe = table.row("Lack of Fit"), table.row("Pure Error")
    assert (lof.df, pe.df) == (3, 4)
    assert pe.sum_of_squares == pytest.approx(ss_pe, rel=1e-10)
    assert lof.sum_of_squares == pytest.approx(sse - ss_pe, rel=1e-9)
    f = ((sse - ss_pe) / 3) / (ss_pe / 4)
    assert lof.f_value == pytest.approx(f, rel=1e-9)
    assert lof.p_value == pytest.approx(stats.f.sf(f, 3, 4), rel=1e-7)
    # row order as Design-Expert
    assert [r.source for r in table.rows][-4:] == ["Residual", "Lack of Fit", "Pure Error", "Cor Total"]


def test_lack_of_fit_detects_missing_curvature(synthetic):
    d, y = synthetic
    table = anova(fit_response_surface(d, y, model="2fi"))  # drops A² = 3: real lack of fit
    assert table.row("Lack of Fit").df == 17 - 7 - 4
    assert table.row("Lack of Fit").p_value < 0.01


def test_press_and_predicted_r2(synthetic):
    d, y = synthetic
    fit = fit_response_surface(d, y)
    table = anova(fit)
    x = _matrix(d.coded)
    h = np.diag(x @ np.linalg.inv(x.T @ x) @ x.T)
    b, *_ = np.linalg.lstsq(x, y, rcond=None)
    e = y - x @ b
    press = float(np.sum((e / (1 - h)) ** 2))
    # leave-one-out by brute force agrees with the hat-matrix shortcut
    loo = sum((y[i] - x[i] @ np.linalg.lstsq(np.delete(x, i, 0), np.delete(y, i), rcond=None)[0]) ** 2
              for i in range(len(y)))
    assert press == pytest.approx(loo, rel=1e-8)
    assert table.press == pytest.approx(press, rel=1e-8)
    sst = float(np.sum((y - y.mean()) ** 2))
    assert table.pred_r_squared == pytest.approx(1 - press / sst, rel=1e-8)
    assert table.std_dev == pytest.approx(np.sqrt(e @ e / 7), rel=1e-10)
    assert table.cv_percent == pytest.approx(100 * table.std_dev / y.mean(), rel=1e-10)
    assert table.leverage_one_runs == ()


def test_single_centre_point_has_leverage_one_and_no_lack_of_fit():
    d = box_behnken_design(FACTORS, 1)
    y = _matrix(d.coded) @ TRUE + np.random.default_rng(1).normal(0, 0.5, 13)
    table = anova(fit_response_surface(d, y))
    assert table.leverage_one_runs == (13,)
    assert np.isnan(table.press) and np.isnan(table.pred_r_squared)
    assert "Lack of Fit" not in [r.source for r in table.rows]
    frame = table.to_frame()
    assert list(frame.columns) == ["source", "sum_of_squares", "df", "mean_square", "f_value", "p_value",
                                   "significance"]
    assert table.statistics()["leverage_one_runs"] == [13]


def test_type1_differs_from_type3_for_squares(synthetic):
    # Why Type III: sequential SS of the squares depend on the order (correlated columns).
    d, y = synthetic
    x = _matrix(d.coded)
    seq = {NAMES[j]: _sse(x[:, :j], y) - _sse(x[:, : j + 1], y) for j in range(1, 10)}
    table = anova(fit_response_surface(d, y))
    for name in ("A", "B", "C", "AB", "AC", "BC"):  # orthogonal columns: types agree
        assert seq[name] == pytest.approx(table.row(name).sum_of_squares, rel=1e-8)
    assert abs(seq["A^2"] - table.row("A^2").sum_of_squares) > 1e-3 * table.row("A^2").sum_of_squares


def test_anova_invalid():
    with pytest.raises(ValueError, match="RsmFit"):
        anova(None)
    d = box_behnken_design(FACTORS, 1)
    table = anova(fit_response_surface(d, d.coded[:, 0] + np.arange(13) * 0.01, model="linear"))
    with pytest.raises(KeyError, match="A\\^2"):
        table.row("A^2")


def test_replicate_groups():
    x = np.array([[0, 0], [1, 0], [0, 0], [1, 0], [0, 1]], dtype=float)
    groups = replicate_groups(x)
    assert [g.tolist() for g in groups] == [[0, 2], [1, 3], [4]]
    with pytest.raises(ValueError):
        replicate_groups(np.zeros((0, 2)))


def test_significance_mark():
    assert [significance_mark(p) for p in (0.0001, 0.005, 0.03, 0.07, 0.5, float("nan"))] == \
        ["***", "**", "*", ".", "", ""]
    with pytest.raises(ValueError):
        significance_mark(1.5)


def test_pure_error_from_any_replicated_point():
    # replicates away from the centre also contribute pure error
    d = box_behnken_design(FACTORS, 2)
    coded = np.vstack([d.coded, d.coded[:2]])
    rng = np.random.default_rng(5)
    y = _matrix(coded) @ TRUE + rng.normal(0, 0.3, len(coded))
    table = anova(fit_response_surface(Design(FACTORS, coded), y))
    groups = [list(g) for _, g in itertools.groupby(sorted(range(len(coded)), key=lambda i: tuple(coded[i])),
                                                   key=lambda i: tuple(coded[i]))]
    ss_pe = sum(float(np.sum((y[g] - y[g].mean()) ** 2)) for g in groups)
    assert table.row("Pure Error").df == 3
    assert table.row("Pure Error").sum_of_squares == pytest.approx(ss_pe, rel=1e-10)
