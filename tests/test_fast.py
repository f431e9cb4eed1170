"""Fast evaluator: nominal, array and invalid-input cases."""

import numpy as np
import pytest

from scraperflow.fast import BatchResult, evaluate_batch
from scraperflow.scenario import case_study, scenario_from_dict


def test_scalar_and_array_inputs_broadcast():
    s = case_study("constant_ratio")
    one = evaluate_batch(s, 0.1, 40 / 60, 35 / 60)
    many = evaluate_batch(s, np.full(5, 0.1), 40 / 60, np.linspace(0.5, 0.8, 5))
    assert one.energy_j.shape == (1,) and many.energy_j.shape == (5,)
    np.testing.assert_allclose(many.energy_j, one.energy_j[0], rtol=1e-12)  # n does not enter the energy
    assert np.all(np.diff(many.constraints.g_drum) < 0)  # faster drums load more


def test_chunking_does_not_change_results():
    s = case_study("constant_ratio")
    rng = np.random.default_rng(2)
    v = rng.uniform([2, 30, 30], [7, 100, 50], size=(300, 3)) / 60
    a = evaluate_batch(s, *v.T, chunk=300)
    b = evaluate_batch(s, *v.T, chunk=17)
    np.testing.assert_allclose(a.energy_j, b.energy_j, rtol=1e-13)


def test_outrunning_shearer_is_flagged():
    d = case_study("constant_ratio").model_dump()
    d["shearer"]["direction"] = "with"
    b = evaluate_batch(scenario_from_dict(d), np.array([0.1, 0.1]), np.array([0.05, 0.6]), 0.6)
    assert np.isnan(b.energy_j[0]) and b.constraints.g_cap[0] == 10.0
    assert np.isfinite(b.energy_j[1])


def test_response_names():
    names = BatchResult.response_names()
    assert "energy_j" in names and "g_cap" in names and "haulage_speed_m_per_s" not in names


@pytest.mark.parametrize("bad", [0.0, -0.1, np.nan, np.inf])
def test_invalid_speeds(bad):
    with pytest.raises(ValueError):
        evaluate_batch(case_study("constant_ratio"), bad, 0.5, 0.5)


def _fine_grid_energy(s, v, n_nodes=20001):
    """The same assembly on a fine uniform time grid (trapezoid), per direction of the scenario."""
    from scraperflow.adapter import cut_params, mech_params
    from scraperflow.coalflow.events import event_history
    from scraperflow.coalflow.grid import Grid
    from scraperflow.coalflow.history import pass_end_time_s
    from scraperflow.cutting import mean_cutting_rate_kg_per_s
    from scraperflow.passmodel import assemble_direction

    c, p = cut_params(s), mech_params(s)
    vq, vj = v[:, 0], v[:, 1]
    rate = mean_cutting_rate_kg_per_s(vq, c.web_depth_m, c.mining_height_m, c.density_kg_per_m3, c.recovery_rate)
    dx = Grid.uniform(c.length_m, c.dx_m).dx_m
    t_end = pass_end_time_s(c.length_m, vq, c.coal_velocity_ratio * vj, dx, c.clearance)
    t = t_end[:, None] * np.linspace(0.0, 1.0, n_nodes)[None, :]
    (sigma,) = c.directions
    h = event_history(c, p, sigma, vq, c.coal_velocity_ratio * vj, rate, dx, times_s=t)
    return assemble_direction(h, p, vj).totals


@pytest.mark.parametrize("direction", ["against", "with"])
@pytest.mark.parametrize("loss", [0.0, 5e-4])
def test_event_grid_is_exact_against_a_fine_uniform_grid(direction, loss):
    """Between events F_z is linear (Simpson-smooth with loss): the event quadrature matches 20001
    uniform samples, and its peaks are the true maxima."""
    d = case_study("constant_ratio").model_dump()
    d["shearer"]["direction"] = direction
    d["coal"]["loss_coefficient_per_m"] = loss
    s = scenario_from_dict(d)
    rng = np.random.default_rng(11)
    v = rng.uniform([2, 30, 30], [7, 100, 50], size=(40, 3)) / 60
    ev = evaluate_batch(s, *v.T)
    un = _fine_grid_energy(s, v)
    np.testing.assert_allclose(ev.energy_j, un.energy_j, rtol=2e-6)
    np.testing.assert_allclose(ev.no_load_energy_j, un.no_load_energy_j, rtol=1e-9)
    assert np.all(ev.peak_electrical_power_w >= un.peak_electrical_power_w * (1 - 1e-7))
    assert np.all(ev.max_chain_tension_n >= un.max_chain_tension_n * (1 - 1e-7))
    np.testing.assert_allclose(ev.peak_electrical_power_w, un.peak_electrical_power_w, rtol=5e-4)


def test_pulsation_and_paper_scheme_are_refused_by_name():
    from scraperflow.errors import UnsupportedSettingError

    for section, key, value in (("shearer", "pulsation", True), ("numerics", "scheme", "paper_ftfs")):
        d = case_study("constant_ratio").model_dump()
        d[section][key] = value
        with pytest.raises(UnsupportedSettingError, match=f"{section}.{key}"):
            evaluate_batch(scenario_from_dict(d), 0.1, 0.6, 0.6)
