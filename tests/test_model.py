"""run_pass: the orchestrator on the case study (nominal, variants, invalid input)."""

import numpy as np
import pytest

from scraperflow.errors import InfeasibleSpeedError
from scraperflow.model import OperatingPoint, run_pass
from scraperflow.scenario import apply_profile, case_study, scenario_from_dict


def _scenario(**sections):
    d = case_study().model_dump()
    for sec, vals in sections.items():
        d[sec].update(vals)
    return scenario_from_dict(d)


@pytest.fixture(scope="module")
def original():
    return run_pass(case_study())


def test_energy_at_least_no_load_energy(original):
    assert original.energy_j > original.no_load_energy_j > 0
    ps = original.passes[0]
    assert np.all(ps.resistances.total_n >= ps.resistances.total_n[0] - 1e-6)  # conveyor starts empty


def test_summary_keys_carry_units(original):
    s = original.summary()
    for key in ("energy_j", "energy_kwh", "specific_energy_kwh_per_t", "peak_load_kg_per_m", "max_chain_tension_kn",
                "pass_time_s", "coal_cut_t", "mean_power_per_drive_kw", "peak_power_per_drive_kw"):
        assert key in s
    assert s["energy_kwh"] == pytest.approx(s["energy_j"] / 3.6e6)
    assert s["coal_cut_t"] == pytest.approx(1257.9, rel=1e-4)
    assert original.mass_balance_residual_rel < 1e-12


def test_original_point_violates_trough_capacity(original):
    codes = [w.code for w in original.warnings]
    assert codes == ["trough_capacity"]
    # flight spill (the physical default, §3.5): q = (Q̄ − (1 − β) v_j M_e)/(β v_j + v_q) on the linear branch,
    # Q̄ = 369.97 kg/s, v_j = 40/60 m/s, v_q = 0.1 m/s, β = 0.749, M_e = δ/2 = 339.6 × 133/118 / 2 kg/m
    m_e = 0.5 * 339.6 * (950 * 1.0 * 0.14) / 118.0
    q = (369.97 - (1 - 0.749) * (40 / 60) * m_e) / (0.749 * 40 / 60 + 0.1)
    assert q == pytest.approx(563.87, abs=0.01)
    assert original.steady_load_kg_per_m == pytest.approx(q, rel=2e-5)
    # g_cap checks the peak load outside the loading zones (docs/model.md §6.4): higher than q, where the front
    # drum parks at the tail beside the rear drum's coal (615.4 kg/m)
    assert original.peak_load_kg_per_m == pytest.approx(615.4, abs=0.2)
    assert original.constraints.g_cap == pytest.approx(original.peak_load_kg_per_m / 394.149 - 1, rel=1e-4)
    # the constant ratio, ξ = 1: q = Q̄/(v_j + v_q) (§3.3c)
    cr = run_pass(case_study("constant_ratio"))
    assert cr.steady_load_kg_per_m == pytest.approx(482.57, abs=0.01)
    assert cr.constraints.g_cap == pytest.approx(cr.peak_load_kg_per_m / 394.149 - 1, rel=1e-4)
    assert cr.peak_load_kg_per_m > 518.76  # exactly 518.76 (tests/validation/test_v26_trough_peak.py); the grid above


def test_energy_rises_with_chain_speed_and_falls_with_haulage_speed():
    s = case_study()
    e = [run_pass(s, OperatingPoint.from_input_units(6, vj, 35)).energy_j for vj in (30, 40, 60)]
    assert e[0] < e[1] < e[2]
    e = [run_pass(s, OperatingPoint.from_input_units(vq, 40, 35)).energy_j for vq in (3, 6)]
    assert e[0] > e[1]


def test_downhill_conveying_needs_less_energy():
    up = run_pass(case_study()).energy_j
    down = run_pass(_scenario(face={"inclination_deg": -6.0})).energy_j
    flat = run_pass(_scenario(face={"inclination_deg": 0.0})).energy_j
    assert down < flat < up


def test_both_directions_average():
    both = run_pass(_scenario(shearer={"direction": "both"}))
    w = run_pass(_scenario(shearer={"direction": "with"}))
    a = run_pass(_scenario(shearer={"direction": "against"}))
    assert both.energy_j == pytest.approx(0.5 * (w.energy_j + a.energy_j), rel=1e-12)
    assert both.steady_load_kg_per_m == pytest.approx(max(w.steady_load_kg_per_m, a.steady_load_kg_per_m))
    assert len(both.passes) == 2


def test_paper_faithful_profile_applies_spare_power_to_energy():
    pf = apply_profile(case_study(), "paper_faithful")
    r = run_pass(pf)
    ps = r.passes[0]
    np.testing.assert_allclose(ps.power_w, 1.2 * ps.electrical_power_w)
    assert r.energy_j > run_pass(case_study()).energy_j


def test_clearance_extends_the_run_until_the_conveyor_is_empty():
    r = run_pass(_scenario(numerics={"clearance": True}))
    flow = r.passes[0].flow
    assert flow.mass_on_conveyor_kg[-1] <= 1e-6 * r.coal_cut_kg
    assert flow.delivered_kg[-1] == pytest.approx(r.coal_cut_kg, rel=1e-9)


def test_pulsation_changes_energy_negligibly():
    short = {"length_m": 60.0, "snake_length_m": 20.0}
    base = run_pass(_scenario(face=short, numerics={"grid_dx_m": 0.04}))
    puls = run_pass(_scenario(face=short, numerics={"grid_dx_m": 0.04}, shearer={"pulsation": True}))
    assert puls.energy_j == pytest.approx(base.energy_j, rel=1e-4)
    assert puls.mass_balance_residual_rel < 1e-12


def test_pulsation_needs_a_short_enough_time_step():
    with pytest.raises(InfeasibleSpeedError, match="grid_dx_m"):
        run_pass(_scenario(shearer={"pulsation": True}))


def test_cutting_with_chain_slower_than_shearer_is_rejected():
    s = _scenario(shearer={"direction": "with"})
    with pytest.raises(InfeasibleSpeedError, match="haulage speed"):
        run_pass(s, OperatingPoint.from_input_units(7.0, 6.0, 35.0))


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan")])
def test_operating_point_invalid(bad):
    with pytest.raises(InfeasibleSpeedError):
        OperatingPoint(bad, 0.5, 0.5)
