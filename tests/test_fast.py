"""Fast evaluator: nominal, array and invalid-input cases."""

import numpy as np
import pytest

from scraperflow.fast import BatchResult, evaluate_batch
from scraperflow.scenario import case_study, scenario_from_dict


def test_scalar_and_array_inputs_broadcast():
    s = case_study()
    one = evaluate_batch(s, 0.1, 40 / 60, 35 / 60)
    many = evaluate_batch(s, np.full(5, 0.1), 40 / 60, np.linspace(0.5, 0.8, 5))
    assert one.energy_j.shape == (1,) and many.energy_j.shape == (5,)
    np.testing.assert_allclose(many.energy_j, one.energy_j[0], rtol=1e-12)  # n does not enter the energy
    assert np.all(np.diff(many.g_drum) < 0)  # faster drums load more


def test_chunking_does_not_change_results():
    s = case_study()
    rng = np.random.default_rng(2)
    v = rng.uniform([2, 30, 30], [7, 100, 50], size=(300, 3)) / 60
    a = evaluate_batch(s, *v.T, chunk=300)
    b = evaluate_batch(s, *v.T, chunk=17)
    np.testing.assert_allclose(a.energy_j, b.energy_j, rtol=1e-13)


def test_outrunning_shearer_is_flagged():
    d = case_study().model_dump()
    d["shearer"]["direction"] = "with"
    b = evaluate_batch(scenario_from_dict(d), np.array([0.1, 0.1]), np.array([0.05, 0.6]), 0.6)
    assert np.isnan(b.energy_j[0]) and b.g_cap[0] == 10.0
    assert np.isfinite(b.energy_j[1])


def test_response_names():
    names = BatchResult.response_names()
    assert "energy_j" in names and "haulage_speed_m_per_s" not in names


@pytest.mark.parametrize("bad", [0.0, -0.1, np.nan, np.inf])
def test_invalid_speeds(bad):
    with pytest.raises(ValueError):
        evaluate_batch(case_study(), bad, 0.5, 0.5)


@pytest.mark.parametrize("variant", [{}, {"tail_wheel_model": "coefficient", "bend_tension_with_coal": False},
                                     {"bend_model": "pan_by_pan", "lateral_height_mode": "plate"}])
def test_affine_loop_equals_the_resistance_model(variant):
    """The evaluator's affine form of F_z and the tensions is exact (the loop is linear)."""
    import dataclasses

    from scraperflow.fast import _affine_loop
    from scraperflow.mechanics import LoadIntegrals, loop_resistances
    from scraperflow.params import mech_params

    p = dataclasses.replace(mech_params(case_study()), **variant)
    rng = np.random.default_rng(5)
    n = 50
    lo = rng.uniform(0, 300, n)
    hi = np.minimum(lo + 50, 340)
    loads = LoadIntegrals(rng.uniform(0, 2e5, n), rng.uniform(0, 50, n), rng.uniform(0, 2e4, n),
                          rng.uniform(0, 5, n), rng.uniform(0, 600, n), rng.uniform(0, 0.37, n))
    ref = loop_resistances(p, lo, hi, loads)
    got = _affine_loop(p, lo, hi, loads)
    for name, value in zip(("total_n", "s1_n", "s2_n", "s3_n", "s4_n"), got):
        np.testing.assert_allclose(value, getattr(ref, name), rtol=1e-11)


@pytest.mark.parametrize("direction", ["against", "with"])
def test_event_grid_is_exact_against_a_fine_uniform_grid(direction):
    """Between events F_z is linear: the event grid matches 5001 uniform samples, and its peaks are the true maxima."""
    d = case_study().model_dump()
    d["shearer"]["direction"] = direction
    d["numerics"]["quasi_steady_samples"] = 5001
    s = scenario_from_dict(d)
    rng = np.random.default_rng(11)
    v = rng.uniform([2, 30, 30], [7, 100, 50], size=(300, 3)) / 60
    ev = evaluate_batch(s, *v.T)
    un = evaluate_batch(s, *v.T, time_grid="uniform")
    np.testing.assert_allclose(ev.energy_j, un.energy_j, rtol=2e-6)
    np.testing.assert_allclose(ev.no_load_energy_j, un.no_load_energy_j, rtol=1e-9)
    assert np.all(ev.peak_power_w >= un.peak_power_w * (1 - 1e-12))
    assert np.all(ev.max_chain_tension_n >= un.max_chain_tension_n * (1 - 1e-12))
    np.testing.assert_allclose(ev.peak_power_w, un.peak_power_w, rtol=5e-4)
    with pytest.raises(ValueError):
        evaluate_batch(s, *v[:1].T, time_grid="adaptive")
