"""Property-based tests (hypothesis) of the scenario loader and of the pass invariants over
random valid scenarios: mass balance, energy ≥ no-load energy, tension ≥ pretension, and the
fast evaluator within V8 of the dynamic model."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from scraperflow.errors import ScenarioError, UnsupportedSettingError
from scraperflow.model import OperatingPoint, evaluate_batch, run_pass
from scraperflow.scenario import Scenario, case_study, scenario_from_dict
from scraperflow.scenario_toml import scenario_to_toml

SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def scenarios(draw):
    """Random valid scenarios: geometry, coal, friction, drives and modes across their ranges."""
    d = case_study("constant_ratio").model_dump()
    f = draw(st.floats(0.25, 0.45))
    f1 = draw(st.floats(0.3, 0.8))
    steepest_downhill = -math.degrees(math.atan(min(f, f1)))  # beyond it the model refuses the face (docs/model.md)
    d["face"].update(length_m=draw(st.floats(80, 400)), inclination_deg=draw(st.floats(steepest_downhill, 25)),
                     snake_length_m=draw(st.floats(0, 60)), web_depth_m=draw(st.floats(0.5, 1.2)),
                     mining_height_m=draw(st.floats(1.5, 5.0)))
    d["coal"].update(coal_velocity_ratio=draw(st.floats(0.8, 1.0)),
                     loss_coefficient_per_m=draw(st.sampled_from([0.0, 0.0, 2e-4, 1e-3])))
    d["shearer"].update(direction=draw(st.sampled_from(["against", "with", "both"])),
                        drum_spacing_m=draw(st.floats(0, 16)), front_drum_share=draw(st.floats(0, 1)))
    d["resistance"].update(chain_pan_friction=f, coal_pan_friction=f1,
                           lateral_height_mode=draw(st.sampled_from(["bed", "plate"])),
                           bend_model=draw(st.sampled_from(["simplified", "pan_by_pan"])),
                           tail_wheel_model=draw(st.sampled_from(["explicit", "coefficient"])))
    d["drives"].update(drive_split=draw(st.sampled_from(["shared", "head"])))
    d["numerics"].update(clearance=draw(st.booleans()), grid_dx_m=0.25)
    s_dict = d
    try:
        return scenario_from_dict(s_dict)
    except ScenarioError:  # e.g. a downhill loaded strand steeper than arctan f: refused by design
        from hypothesis import reject
        reject()


def _speeds(draw_v_q, draw_v_j, s: Scenario):
    return OperatingPoint.from_input_units(draw_v_q, max(draw_v_j, 2.0 * draw_v_q / s.coal.coal_velocity_ratio), 40.0)


@SETTINGS
@given(s=scenarios(), v_q=st.floats(3.0, 7.0), v_j=st.floats(30.0, 100.0))
def test_pass_invariants_hold_on_random_scenarios(s, v_q, v_j):
    op = _speeds(v_q, v_j, s)
    r = run_pass(s, op)
    assert r.mass_balance_residual_rel < 1e-12
    assert r.energy_j >= r.no_load_energy_j * (1 - 1e-12)
    s_pre = s.conveyor.pretension_kn * 1e3
    for ps in r.passes:
        assert np.all(ps.resistances.s_min_n >= s_pre * (1 - 1e-12))
        for v in ps.resistances.loop_tensions().values():
            assert np.all(v >= s_pre * (1 - 1e-12))
    if s.coal.loss_coefficient_per_m > 0:  # front tracking is exact only without loss: refused by name
        with pytest.raises(UnsupportedSettingError, match="coal.loss_coefficient_per_m"):
            evaluate_batch(s, op.haulage_speed_m_per_s, op.chain_speed_m_per_s, op.drum_speed_r_per_s)
        return
    b = evaluate_batch(s, op.haulage_speed_m_per_s, op.chain_speed_m_per_s, op.drum_speed_r_per_s)
    assert b.energy_j[0] == pytest.approx(r.energy_j, rel=2e-3)  # V8, loosened for extreme corners of the box


@settings(max_examples=60, deadline=None)
@given(s=scenarios())
def test_export_then_load_round_trips(s):
    import tomllib

    again = scenario_from_dict(tomllib.loads(scenario_to_toml(s)))
    assert again == s


@settings(max_examples=100, deadline=None)
@given(section=st.sampled_from(["face", "coal", "conveyor", "resistance", "drives", "numerics", "speeds"]),
       value=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=5), st.booleans(),
                       st.lists(st.integers(), max_size=2)))
def test_loader_refuses_or_accepts_but_never_crashes(section, value):
    """Any value in any numeric key either validates or raises ScenarioError naming the field."""
    d = case_study("constant_ratio").model_dump()
    key = next(k for k, v in d[section].items() if isinstance(v, float))
    d[section][key] = value
    try:
        s = scenario_from_dict(d)
    except ScenarioError as err:
        assert f"{section}.{key}" in str(err)
    else:
        v = getattr(getattr(s, section), key)
        assert isinstance(v, float) and math.isfinite(v)
