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
