"""V23: cycle mass balance and carry-over; a one-stage cycle equals ``run_pass`` (docs/model.md §12, §14).

Source: MODEL §14 ("Mass balance over a cycle: cut = delivered + on the conveyor + lost, to
10⁻¹² relative") and §12 V23 (10⁻¹² rel; a one-stage cycle's W equal to the pass's). The coal cut is
checked against the independent geometric value ρ H_w B_h c ∫ω dx of the stage list (§2.1).
"""

import numpy as np
import pytest

from scraperflow.adapter import mech_params

from scraperflow.cycle.run import simulate_cycle
from scraperflow.model import run_pass
from scraperflow.scenario import case_study, scenario_from_dict


def _scenario(**over):
    d = case_study("constant_ratio").model_dump()
    for sec, vals in over.items():
        d[sec].update(vals)
    return scenario_from_dict(d)


def _geometric_cut_kg(s, stages):
    f = s.face
    per_m = f.web_depth_m * f.mining_height_m * s.coal.density_kg_per_m3 * f.recovery_rate
    return per_m * sum(st.stage.web_length_m() for st in stages)


@pytest.mark.parametrize("cycle", ["bidirectional", "unidirectional"])
@pytest.mark.parametrize("numerics,coal", [({}, {}), ({}, {"loss_coefficient_per_m": 1e-3}),
                                           ({"cfl_number": 0.8}, {"loss_coefficient_per_m": 1e-3})],
                         ids=["C1", "C1-loss", "C0.8-loss"])
@pytest.mark.parametrize("schedule", ["constant", "load-following"])
def test_v23_cycle_mass_balance(cycle, numerics, coal, schedule):
    s = _scenario(numerics=numerics, coal=coal)
    r = simulate_cycle(s, cycle, schedule, from_empty=True)
    cut = r.coal_cut_kg
    assert cut == pytest.approx(_geometric_cut_kg(s, r.stages), rel=1e-12)
    stored = r.stages[-1].stored_end_kg
    assert abs(cut - r.delivered_kg - stored - r.lost_kg) <= 1e-12 * cut
    if coal:
        assert r.lost_kg > 1e-3 * cut  # the loss is really there
    # carry-over: each stage starts with the load the previous one left
    for a, b in zip(r.stages[:-1], r.stages[1:]):
        assert b.stored_start_kg == pytest.approx(a.stored_end_kg, abs=1e-13 * cut)
        # and per stage: cut = delivered + Δstored + lost
        assert abs(b.coal_cut_kg - b.delivered_kg - b.lost_kg - (b.stored_end_kg - b.stored_start_kg)) <= 1e-12 * cut


def test_v23_periodic_cycle_balance_counts_the_initial_load():
    # a one-stage "cycle" that cuts to the tail and starts again at the head carries 164 t over
    s = _scenario(cycle={"kind": "custom", "stages": [{"kind": "cut", "from_m": 340.0, "to_m": 0.0}]})
    r = simulate_cycle(s)
    assert r.warmup_cycles == 1 and r.periodic_residual_rel <= 1e-12
    m0 = r.stages[0].stored_start_kg
    assert m0 == pytest.approx(164.07e3, rel=1e-4)  # the 164 t of issue 11
    assert abs(r.mass_balance_residual_rel) <= 1e-12
    assert r.delivered_kg == pytest.approx(r.coal_cut_kg, rel=1e-12)  # periodic: what comes in goes out


@pytest.mark.parametrize("coal", [{}, {"loss_coefficient_per_m": 1e-3}], ids=["no-loss", "loss"])
@pytest.mark.parametrize("direction", ["against", "with"])
def test_v23_one_stage_cycle_equals_run_pass(coal, direction):
    a, b = (340.0, 0.0) if direction == "against" else (0.0, 340.0)
    s = _scenario(coal=coal, cycle={"kind": "custom", "stages": [{"kind": "cut", "from_m": a, "to_m": b}]},
                  shearer={"direction": direction})
    p = run_pass(s)
    s_cycle = _scenario(coal=coal, cycle={"kind": "custom", "stages": [{"kind": "cut", "from_m": a, "to_m": b}]})
    r = simulate_cycle(s_cycle, from_empty=True)
    assert r.energy_j == pytest.approx(p.energy_j, rel=1e-12)
    assert r.no_load_energy_j == pytest.approx(p.no_load_energy_j, rel=1e-12)
    assert r.coal_cut_kg == pytest.approx(p.coal_cut_kg, rel=1e-12)
    st = r.stages[0]
    assert st.peak_electrical_power_w == pytest.approx(p.summary_arrays.peak_electrical_power_w[0], rel=1e-12)
    assert st.max_chain_tension_n == pytest.approx(p.max_chain_tension_n, rel=1e-12)
    # one g_cap (docs/model.md §6.4): the peak load outside the loading zones, in the pass and the cycle stage
    q_max = mech_params(s).trough_capacity_kg_per_m
    assert p.constraints.g_cap == pytest.approx(p.peak_load_kg_per_m / q_max - 1, rel=1e-12)
    assert st.peak_load_kg_per_m == pytest.approx(p.peak_load_kg_per_m, rel=1e-12)
    for name, value in p.constraints.as_dict().items():
        assert getattr(st.constraints, name) == pytest.approx(value, rel=1e-12, abs=1e-12), name
    assert r.cycle_time_s == pytest.approx(p.pass_time_s, rel=1e-15)
    np.testing.assert_allclose(r.series.power_w, p.passes[0].power_w, rtol=1e-12)
