"""Box–Behnken designs, coding, and model responses (scraperflow.rsm.design)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from scraperflow.errors import InfeasibleSpeedError, ScenarioError
from scraperflow.lump import lump_area_table10_m2
from scraperflow.rsm import design as dmod
from scraperflow.rsm.design import (
    SPEED_FACTOR_NAMES,
    Design,
    Factor,
    box_behnken,
    box_behnken_design,
    evaluate_design,
    factors_from_scenario,
    response_names,
    response_unit,
    to_coded,
    to_natural,
)
from scraperflow.scenario import case_study, scenario_from_dict

# Standard order of docs/model.md §9.1 (= the paper's Table 10), written out by hand.
STANDARD_CODED = np.array(
    [
        [-1, -1, 0], [1, -1, 0], [-1, 1, 0], [1, 1, 0],
        [-1, 0, -1], [1, 0, -1], [-1, 0, 1], [1, 0, 1],
        [0, -1, -1], [0, 1, -1], [0, -1, 1], [0, 1, 1],
    ],
    dtype=float,
)
# Natural values of Table 10 (v_q [m/min], v_j [m/min], n [r/min]).
TABLE10_NATURAL = np.array(
    [
        [2, 30, 40], [7, 30, 40], [2, 100, 40], [7, 100, 40],
        [2, 65, 30], [7, 65, 30], [2, 65, 50], [7, 65, 50],
        [4.5, 30, 30], [4.5, 100, 30], [4.5, 30, 50], [4.5, 100, 50],
    ],
    dtype=float,
)


@pytest.mark.parametrize("n0", [1, 3, 5])
def test_three_factor_design_is_standard_order_in_both_units(n0):
    factors = factors_from_scenario(case_study())
    d = box_behnken_design(factors, center_points=n0)
    assert d.n_runs == 12 + n0
    np.testing.assert_array_equal(d.coded[:12], STANDARD_CODED)
    np.testing.assert_array_equal(d.coded[12:], np.zeros((n0, 3)))
    np.testing.assert_allclose(d.natural[:12], TABLE10_NATURAL, rtol=0, atol=1e-12)
    np.testing.assert_allclose(d.natural[12:], np.tile([4.5, 65.0, 40.0], (n0, 1)), atol=1e-12)
    frame = d.to_frame()
    assert list(frame.columns) == ["run", *SPEED_FACTOR_NAMES, "A_coded", "B_coded", "C_coded"]
    assert frame["run"].tolist() == list(range(1, 13 + n0))


def test_box_behnken_structure_four_and_five_factors():
    for k in (4, 5):
        x = box_behnken(k, center_points=2)
        edges = x[:-2]
        assert x.shape == (2 * k * (k - 1) + 2, k)
        assert np.all(np.count_nonzero(edges, axis=1) == 2)  # edge midpoints
        assert len({tuple(r) for r in edges}) == len(edges)  # no repeated edge run
        # each pair block varies the first factor fastest
        blk = edges[:4]
        np.testing.assert_array_equal(blk[:, :2], [[-1, -1], [1, -1], [-1, 1], [1, 1]])
        # every factor is balanced: mean 0, same number of +-1 at each level
        assert np.allclose(edges.mean(axis=0), 0)


def test_box_behnken_invalid():
    with pytest.raises(ValueError, match="n_factors"):
        box_behnken(2)
    with pytest.raises(ValueError, match="center_points"):
        box_behnken(3, center_points=-1)
    with pytest.raises(ValueError, match="center_points"):
        box_behnken(3, center_points=1.5)
    with pytest.raises(ValueError):
        box_behnken_design([], 1)


def test_factors_from_scenario_uses_bounds():
    sc = scenario_from_dict({"optimization": {"haulage_speed_bounds_m_per_min": [3.0, 6.0]}})
    a, b, c = factors_from_scenario(sc)
    assert (a.name, a.low, a.center, a.high, a.unit) == ("haulage_speed_m_per_min", 3.0, 4.5, 6.0, "m/min")
    assert (b.low, b.center, b.high) == (30.0, 65.0, 100.0)
    assert (c.low, c.center, c.high, c.code) == (30.0, 40.0, 50.0, "C")
    assert "[m/min]" in a.axis_label


def test_factors_from_scenario_invalid():
    with pytest.raises(ScenarioError, match="optimization"):
        factors_from_scenario(object())
    with pytest.raises(ValueError, match="low < high"):
        Factor("x_m", "A", "x", "x", "m", 2.0, 1.0)


def test_coding_round_trip_and_values():
    factors = factors_from_scenario(case_study())
    nat = np.array([[2.0, 30.0, 30.0], [7.0, 100.0, 50.0], [6.1, 31.0, 50.0]])
    coded = to_coded(factors, nat)
    np.testing.assert_allclose(coded[:2], [[-1, -1, -1], [1, 1, 1]], atol=1e-15)
    np.testing.assert_allclose(coded[2], [(6.1 - 4.5) / 2.5, (31 - 65) / 35, 1.0])
    np.testing.assert_allclose(to_natural(factors, coded), nat, atol=1e-12)
    np.testing.assert_allclose(to_natural(factors, [0, 0, 0]), [4.5, 65, 40])


def test_coding_invalid_shape():
    factors = factors_from_scenario(case_study())
    with pytest.raises(ValueError, match="3 columns"):
        to_coded(factors, [[1.0, 2.0]])
    with pytest.raises(ValueError, match="3 columns"):
        to_natural(factors, np.zeros((2, 4)))
    with pytest.raises(ValueError, match="shape"):
        Design(factors, np.zeros((0, 3)))


def test_response_unit():
    assert response_unit("energy_j") == "J"
    assert response_unit("sa_mm2") == "mm²"
    assert response_unit("specific_energy_kwh_per_t") == "kWh/t"
    assert response_unit("mean_inflow_kg_per_s") == "kg/s"
    assert response_unit("min_safety_factor") == "-"
    with pytest.raises(ValueError):
        response_unit("")


def test_response_names_lists_lump_and_fast_fields():
    names = response_names()
    assert names[0] == "sa_mm2"
    if dmod._fast_module() is not None:
        assert "energy_j" in names and "max_chain_tension_n" in names
        assert "haulage_speed_m_per_s" not in names


def test_evaluate_design_sa_matches_lump_law():
    sc = case_study()
    d = box_behnken_design(factors_from_scenario(sc), 1)
    sa = evaluate_design(sc, d, ["sa_mm2"])["sa_mm2"]
    nat = d.natural
    expected = lump_area_table10_m2(nat[:, 0] / 60, nat[:, 2] / 60) * 1e6
    np.testing.assert_allclose(sa, expected, rtol=1e-12)
    # Table 10 prints Sa at run 1 (2, 30, 40) = 5700.43 mm² and run 6 (7, 65, 30) = 27460.8 mm²
    assert sa[0] == pytest.approx(5700.43, abs=0.05)
    assert sa[5] == pytest.approx(27460.8, abs=0.05)


def test_evaluate_design_invalid():
    sc = case_study()
    d = box_behnken_design(factors_from_scenario(sc), 1)
    with pytest.raises(ScenarioError, match="--response"):
        evaluate_design(sc, d, ["no_such_response_j"])
    with pytest.raises(ValueError):
        evaluate_design(sc, d, [])
    other = Design((Factor("x_m", "A", "x", "x", "m", 1, 2),), np.zeros((1, 1)))
    with pytest.raises(ValueError, match="design factors"):
        evaluate_design(sc, other, ["sa_mm2"])


def test_evaluate_design_infeasible_response(monkeypatch):
    sc = case_study()
    d = box_behnken_design(factors_from_scenario(sc), 1)
    monkeypatch.setattr(dmod, "lump_area_m2", lambda s, v, n: np.where(v > 0.1, np.inf, 1e-3))
    with pytest.raises(InfeasibleSpeedError, match="run 2"):
        evaluate_design(sc, d, ["sa_mm2"])


def test_evaluate_design_without_fast_module(monkeypatch):
    sc = case_study()
    d = box_behnken_design(factors_from_scenario(sc), 1)
    monkeypatch.setattr(dmod, "_fast_module", lambda: None)
    with pytest.raises(ScenarioError, match="scraperflow.model"):
        evaluate_design(sc, d, ["energy_j"])
    assert response_names() == ("sa_mm2",)


def test_evaluate_design_energy_from_fast_evaluator():
    fast = pytest.importorskip("scraperflow.model")
    sc = case_study()
    d = box_behnken_design(factors_from_scenario(sc), 1)
    out = evaluate_design(sc, d, ["energy_j", "mean_power_w"])
    nat = d.natural
    ref = fast.evaluate_batch(sc, nat[:, 0] / 60, nat[:, 1] / 60, nat[:, 2] / 60)
    np.testing.assert_allclose(out["energy_j"], ref.energy_j, rtol=1e-12)
    np.testing.assert_allclose(out["mean_power_w"], ref.mean_power_w, rtol=1e-12)
    assert np.all(out["energy_j"] > 0)


# ---- factors of any name, coded from the runs' own levels ------------------------------------
def test_factor_unit_from_suffix():
    from scraperflow.rsm.design import factor_unit

    # scenario-key suffixes (scraperflow.scenario.unit_of) first, then the response suffixes
    assert factor_unit("time_min") == "min"
    assert factor_unit("feed_mm") == "mm"
    assert factor_unit("angle_deg") == "deg"
    assert factor_unit("chain_speed_m_per_min") == "m/min"
    assert factor_unit("power_w") == "W"
    assert factor_unit("temperature") == "-"


def test_factors_from_runs_codes_from_min_and_max():
    from scraperflow.rsm.design import factors_from_runs

    nat = np.array([[150.0, 5, 0.5, 30], [200, 10, 1.5, 30.5], [175, 7.5, 1.0, 31]])
    a, b, c, d = factors_from_runs(["temperature", "time_min", "feed_mm", "haulage_speed_m_per_min"], nat)
    assert [f.code for f in (a, b, c, d)] == ["A", "B", "C", "D"]
    assert (a.low, a.center, a.high, a.half_range, a.unit) == (150.0, 175.0, 200.0, 25.0, "-")
    assert (b.center, b.half_range, b.unit, b.symbol, b.label) == (7.5, 2.5, "min", "time", "time")
    assert (c.unit, c.symbol) == ("mm", "feed")
    assert (d.symbol, d.label, d.unit) == ("v_q", "haulage speed", "m/min")  # the speeds keep their symbols
    assert a.coding_text == "A = (temperature − 175)/25"
    # plain labels for factors named after their column, mathtext only for short symbols
    assert a.axis_label == "A: temperature [-]"
    assert b.axis_label == "B: time [min]"
    assert d.axis_label == "D: haulage speed $v_q$ [m/min]"
    design = Design.from_natural((a, b, c, d), nat)
    np.testing.assert_allclose(design.coded[:, 0], [-1, 1, 0])
    np.testing.assert_allclose(design.coded[:, 3], [-1, 0, 1])


def test_factors_from_runs_refuses_a_constant_column():
    from scraperflow.errors import RunsFileError
    from scraperflow.rsm.design import factors_from_runs

    with pytest.raises(RunsFileError, match="factor column 'rate' is constant .*--ignore rate"):
        factors_from_runs(["temperature", "rate"], [[1.0, 2.0], [3.0, 2.0]])
    with pytest.raises(ValueError, match="unique"):
        factors_from_runs(["a", "a"], [[1.0, 2.0], [3.0, 4.0]])
    with pytest.raises(ValueError, match="shape"):
        factors_from_runs(["a", "b"], [[1.0, 2.0, 3.0]])


def test_factors_from_scenario_in_any_speed_order():
    c, a = factors_from_scenario(case_study(), ("drum_speed_r_per_min", "haulage_speed_m_per_min",
                                                "chain_speed_m_per_min"))[:2]
    assert (c.code, c.name, c.symbol, c.low, c.high) == ("A", "drum_speed_r_per_min", "n", 30.0, 50.0)
    assert (a.code, a.symbol) == ("B", "v_q")
    with pytest.raises(ValueError, match="ordering"):
        factors_from_scenario(case_study(), ("haulage_speed_m_per_min", "time_min"))


# ------------------------------------------------------------------------ central composite designs
def _ccd(k, alpha, centre=(10.0, 50.0, 3.0), step=(2.0, 5.0, 0.5), n_center=3, fraction=False):
    import itertools

    pts = [list(p) for p in itertools.product((-1.0, 1.0), repeat=k)]
    if fraction:  # a half fraction (k = 3: C = AB)
        pts = [p for p in pts if p[-1] == p[0] * p[1]]
    for j in range(k):
        for s in (-alpha, alpha):
            p = [0.0] * k
            p[j] = s
            pts.append(p)
    pts += [[0.0] * k] * n_center
    coded = np.array(pts)
    return coded, np.asarray(centre[:k]) + np.asarray(step[:k]) * coded


@pytest.mark.parametrize("k, alpha, fraction", [(2, math.sqrt(2), False), (3, 1.682, False), (3, 1.0, False),
                                                (3, 1.5, True), (2, 2.0, False)])
def test_a_central_composite_design_is_coded_factorial_pm1_axial_pm_alpha(k, alpha, fraction):
    from scraperflow.rsm.design import central_composite, factors_from_runs, to_coded

    coded, natural = _ccd(k, alpha, fraction=fraction)
    ccd = central_composite(natural)
    assert ccd is not None and ccd.alpha == pytest.approx(alpha, rel=1e-9)
    assert (ccd.n_axial, ccd.n_center) == (2 * k, 3)
    fac = factors_from_runs([f"x{j}" for j in range(k)], natural)
    np.testing.assert_allclose(to_coded(fac, natural), coded, atol=1e-12)  # the design's own coding
    ext = factors_from_runs([f"x{j}" for j in range(k)], natural, coding="extremes")
    np.testing.assert_allclose(to_coded(ext, natural), coded / alpha, atol=1e-12)  # axial points at ±1


@pytest.mark.parametrize("case", ["bbd", "factorial_only", "unequal_alpha", "one_sided_axial", "off_grid"])
def test_runs_that_are_not_a_ccd_keep_the_min_max_coding(case):
    from scraperflow.rsm.design import box_behnken, central_composite, factors_from_runs, to_coded

    if case == "bbd":
        natural = 10.0 + 2.0 * box_behnken(3, 3)
    else:
        coded, natural = _ccd(2, 1.5)
        if case == "factorial_only":
            natural = natural[(np.abs(coded) > 0).sum(axis=1) != 1]
        elif case == "unequal_alpha":
            natural = natural.copy()
            natural[(coded[:, 1] != 0) & (coded[:, 0] == 0), 1] = 50.0 + 5.0 * 1.2 * np.sign(
                coded[(coded[:, 1] != 0) & (coded[:, 0] == 0), 1])
        elif case == "one_sided_axial":
            natural = natural[~((coded[:, 0] == -1.5) & (coded[:, 1] == 0))]
        else:
            natural = np.vstack([natural, [10.5, 51.0]])
    assert central_composite(natural) is None
    fac = factors_from_runs(["a", "b", "c"][:natural.shape[1]], natural)
    x = to_coded(fac, natural)
    assert x.min() == pytest.approx(-1.0) and x.max() == pytest.approx(1.0)
