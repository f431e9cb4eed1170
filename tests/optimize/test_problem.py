"""The optimisation problem (docs/model.md §6) and the paper's response surface (§9.4)."""

import numpy as np
import pandas as pd
import pytest

from scraperflow.errors import InputError
from scraperflow.lump import lump_area_table10_m2
from scraperflow.optimize.problem import (
    ENERGY_SOURCES,
    SpeedProblem,
    constraint_names,
    evaluate_speeds,
    variable_bounds,
)
from scraperflow.optimize.surrogate import coded_factors, rsm_table11_energy_j
from scraperflow.scenario import apply_profile, case_study, scenario_from_dict

from pathlib import Path

TABLES = Path(__file__).resolve().parents[1] / "data" / "paper"  # copies of the paper's tables, inside the repository


def _scenario(**sections):
    d = case_study().model_dump()
    for sec, upd in sections.items():
        d[sec].update(upd)
    return scenario_from_dict(d)


NO_PHYSICAL = {k: False for k in ("use_capacity_constraint", "use_power_constraint", "use_tension_constraint",
                                  "use_drum_constraint")}
SURROGATE = dict(optimization={"energy_model": "rsm_table11"}, limits=NO_PHYSICAL)


# ------------------------------------------------------------------------------- surrogate
@pytest.mark.parametrize(
    "point, expected_1e9_j",
    [((6.1, 31, 50), 1.1938), ((7, 30, 41.6), 1.1334), ((4.5, 32, 49.8), 1.7671), ((6, 40, 35), 1.4326)],
)
def test_rsm_table11_at_table8_points(point, expected_1e9_j):
    """docs/model.md §9.4: Ê/10⁹ J at the Table-8 points (Lu et al. 2025)."""
    e = rsm_table11_energy_j(*(np.array(point) / 60.0))
    assert e / 1e9 == pytest.approx(expected_1e9_j, abs=1e-4)


def test_rsm_table11_tracks_table10_and_is_exact_at_the_centre():
    t = pd.read_csv(f"{TABLES}/table10_bbd.csv")
    e = rsm_table11_energy_j(t.vq_m_per_min / 60, t.vj_m_per_min / 60, t.n_r_per_min / 60) / 1e9
    rel = np.abs(e - t.e_1e9_j) / t.e_1e9_j
    assert rel.iloc[12] < 1e-6  # centre run: the only run with a single observation at its location
    assert rel.max() < 0.1  # residuals of a 10-term fit to 13 runs
    a, b, c = coded_factors(2.0, 100.0, 50.0)
    assert (a, b, c) == (-1.0, 1.0, 1.0)


# ------------------------------------------------------------------------------- problem
def test_constraint_names_follow_the_switches():
    assert constraint_names(case_study()) == ("h6_sa_min", "h6_sa_max", "g_cap", "g_pow", "g_ten")
    pf = apply_profile(case_study(), "paper_faithful")
    assert constraint_names(pf) == ("h6_sa_min", "h6_sa_max")
    sc = _scenario(limits={"pass_time_goal_min": 60.0, "production_goal_t_per_h": 1000.0, "use_drum_constraint": True})
    assert constraint_names(sc) == ("h1_pass_time", "h5_production", "h6_sa_min", "h6_sa_max", "g_cap", "g_pow",
                                    "g_ten", "g_drum")


def test_objectives_and_paper_constraints_on_the_surrogate():
    sc = _scenario(optimization={"energy_model": "rsm_table11"},
                   limits={**NO_PHYSICAL, "pass_time_goal_min": 60.0, "production_goal_t_per_h": 1000.0})
    x = np.array([[6.0, 40.0, 35.0], [2.0, 30.0, 50.0], [6.2, 30.0, 50.0]])
    ev = evaluate_speeds(sc, x)
    sa = lump_area_table10_m2(x[:, 0] / 60, x[:, 2] / 60) * 1e6
    np.testing.assert_allclose(ev.sa_mm2, sa, rtol=1e-14)
    np.testing.assert_allclose(ev.f[:, 0], (sa - 2500.0) ** 2, rtol=1e-14)
    np.testing.assert_allclose(ev.f[:, 1], rsm_table11_energy_j(*(x.T / 60)), rtol=1e-14)
    g = dict(zip(ev.constraint_names, ev.g.T))
    np.testing.assert_allclose(g["h1_pass_time"], (340.0 / (x[:, 0] / 60)) / 3600.0 - 1.0, rtol=1e-12)
    np.testing.assert_allclose(g["h5_production"], 1.0 - 221.98 * x[:, 0] / 1000.0, rtol=1e-4)
    np.testing.assert_allclose(g["h6_sa_min"], 1.0 - sa / 2500.0)
    np.testing.assert_allclose(g["h6_sa_max"], sa / 10000.0 - 1.0)
    # original: 56.7 min, 1332 t/h, Sa 15456 mm²; (2, 30, 50): 170 min, 444 t/h; (6.2, 30, 50): H = 124 mm
    assert ev.violated(0) == ["h6_sa_max"]
    assert ev.violated(1) == ["h1_pass_time", "h5_production"]
    np.testing.assert_allclose(ev.cv, np.maximum(ev.g, 0).sum(axis=1))
    assert ev.feasible.tolist() == [False, False, True]


def test_pymoo_problem_is_vectorised_and_consistent():
    sc = _scenario(**SURROGATE)
    prob = SpeedProblem(sc)
    lo, hi = variable_bounds(sc)
    np.testing.assert_array_equal(prob.xl, lo)
    np.testing.assert_array_equal(prob.xu, hi)
    x = lo + (hi - lo) * np.random.default_rng(0).random((50, 3))
    out = prob.evaluate(x, return_as_dictionary=True)
    ev = evaluate_speeds(sc, x)
    np.testing.assert_array_equal(out["F"], ev.f)
    np.testing.assert_array_equal(out["G"], ev.g)
    assert prob.n_ieq_constr == 2


def test_invalid_inputs_and_bounds():
    sc = _scenario(**SURROGATE)
    with pytest.raises(InputError):
        evaluate_speeds(sc, [[6.0, 40.0]])
    with pytest.raises(InputError):
        evaluate_speeds(sc, [[6.0, -40.0, 35.0]])
    with pytest.raises(InputError, match="pole"):
        SpeedProblem(_scenario(optimization={"energy_model": "rsm_table11", "haulage_speed_bounds_m_per_min": [2, 30],
                                             "drum_speed_bounds_r_per_min": [20, 50]}, limits=NO_PHYSICAL))
    with pytest.raises(InputError, match="faster than the shearer"):
        SpeedProblem(_scenario(shearer={"direction": "with"}, optimization={"chain_speed_bounds_m_per_min": [5, 100]}))
    assert set(ENERGY_SOURCES) == {"quasi_steady", "dynamic", "rsm_table11"}


# ------------------------------------------------------------------------------- physical model wiring
fast = pytest.importorskip("scraperflow.model")


def test_quasi_steady_source_is_the_fast_evaluator():
    sc = case_study()
    x = np.array([[6.0, 40.0, 35.0], [6.1, 31.0, 50.0], [3.0, 80.0, 45.0]])
    ev = evaluate_speeds(sc, x)
    ref = fast.evaluate_batch(sc, *(x.T / 60.0))
    np.testing.assert_array_equal(ev.energy_j, ref.energy_j)
    for name in ("g_cap", "g_pow", "g_ten"):
        np.testing.assert_array_equal(ev.g[:, ev.constraint_names.index(name)], ref.response(name))
    np.testing.assert_array_equal(ev.extras["specific_energy_kwh_per_t"], ref.specific_energy_kwh_per_t)
    np.testing.assert_allclose(ev.extras["pass_time_s"], ref.pass_time_s, rtol=1e-12)
    assert "g_cap" in ev.violated(0)  # 483 kg/m at the original point > 394 kg/m trough capacity


def test_surrogate_with_physical_constraints_takes_them_from_the_fast_model():
    sc = _scenario(optimization={"energy_model": "rsm_table11"})
    x = np.array([[6.0, 40.0, 35.0], [2.0, 90.0, 48.0]])
    ev = evaluate_speeds(sc, x)
    ref = fast.evaluate_batch(sc, *(x.T / 60.0))
    np.testing.assert_allclose(ev.energy_j, rsm_table11_energy_j(*(x.T / 60)))
    np.testing.assert_array_equal(ev.g[:, ev.constraint_names.index("g_cap")], ref.constraints.g_cap)


def test_dynamic_source_matches_run_pass_on_one_point():
    model = pytest.importorskip("scraperflow.model")
    sc = _scenario(optimization={"energy_model": "dynamic"})
    ev = evaluate_speeds(sc, [[6.0, 40.0, 35.0]])
    res = model.run_pass(sc, model.OperatingPoint.from_input_units(6.0, 40.0, 35.0))
    assert ev.energy_j[0] == pytest.approx(res.energy_j, rel=1e-12)
    assert ev.g[0, ev.constraint_names.index("g_ten")] == pytest.approx(res.constraints.g_ten, rel=1e-12)
    q = evaluate_speeds(_scenario(), [[6.0, 40.0, 35.0]])
    assert ev.energy_j[0] == pytest.approx(q.energy_j[0], rel=1e-3)  # V8: fast vs dynamic ≤ 0.1 %
