"""The fast pass evaluator (scraperflow.model.evaluate_batch, front tracking): nominal, array and invalid-input cases."""

import numpy as np
import pytest

from scraperflow.model import BatchResult, evaluate_batch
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


@pytest.mark.parametrize("direction", ["against", "with"])
def test_nodes_carry_the_peaks(direction):
    """Nodes every 0.25 m of shearer travel instead of 5 m move W by < 1e-6 (F_z is affine in the load
    integrals and the snake-bend section, linear between events but for the kink where the bend section
    meets a face end) and the peaks by < 1e-4."""
    from scraperflow.coalflow.front_tracking import Tracking

    d = case_study("constant_ratio").model_dump()
    d["shearer"]["direction"] = direction
    s = scenario_from_dict(d)
    rng = np.random.default_rng(11)
    v = rng.uniform([2, 30, 30], [7, 100, 50], size=(40, 3)) / 60
    ev = evaluate_batch(s, *v.T)
    fine = evaluate_batch(s, *v.T, tracking=Tracking(max_node_dx_m=0.25))
    np.testing.assert_allclose(ev.energy_j, fine.energy_j, rtol=1e-6)
    np.testing.assert_allclose(ev.no_load_energy_j, fine.no_load_energy_j, rtol=1e-6)
    np.testing.assert_allclose(ev.peak_electrical_power_w, fine.peak_electrical_power_w, rtol=1e-4)
    np.testing.assert_allclose(ev.max_chain_tension_n, fine.max_chain_tension_n, rtol=1e-4)


def test_pulsation_and_paper_scheme_are_refused_by_name():
    from scraperflow.errors import UnsupportedSettingError

    for section, key, value in (("shearer", "pulsation", True), ("numerics", "scheme", "paper_ftfs"),
                                ("coal", "loss_coefficient_per_m", 5e-4)):
        d = case_study("constant_ratio").model_dump()
        d[section][key] = value
        with pytest.raises(UnsupportedSettingError, match=f"{section}.{key}"):
            evaluate_batch(scenario_from_dict(d), 0.1, 0.6, 0.6)


def test_plate_height_is_honoured_with_the_zone_support():
    """The paper's plate height runs on front tracking: h = h_plate where M > 0, the loaded support widened
    by the loading zone (w/2 beyond the point source at both ends). On an 80 m face with one drum the zone is
    2e-3 of the energy: with the widening the pass meets the finite volumes within 5e-4, without it it did not."""
    from scraperflow.model import OperatingPoint, run_pass

    d = case_study("constant_ratio").model_dump()
    d["face"].update(length_m=80.0, snake_length_m=0.0, web_depth_m=0.5, mining_height_m=2.0)
    d["shearer"].update(drum_spacing_m=0.0, front_drum_share=0.0)
    d["resistance"].update(lateral_height_mode="plate", coal_pan_friction=0.5)
    s = scenario_from_dict(d)
    op = OperatingPoint.from_input_units(3.0, 30.0, 40.0)
    fast = evaluate_batch(s, op.haulage_speed_m_per_s, op.chain_speed_m_per_s, op.drum_speed_r_per_s)
    ref = run_pass(s, op)
    assert fast.energy_j[0] == pytest.approx(ref.energy_j, rel=5e-4)
    d["resistance"]["lateral_height_mode"] = "bed"
    bed = evaluate_batch(scenario_from_dict(d), op.haulage_speed_m_per_s, op.chain_speed_m_per_s, op.drum_speed_r_per_s)
    assert abs(bed.energy_j[0] / fast.energy_j[0] - 1) > 1e-2  # the mode matters, so the check can fail
