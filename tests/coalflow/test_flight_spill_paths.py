"""The flight-spill closure through the solver, the dynamic pass and the refusals (docs/model.md §3.5)."""

import dataclasses

import numpy as np
import pytest

from scraperflow.adapter import cut_params, mech_params
from scraperflow.coalflow import DrumSource, Grid, shearer_sources, simulate_flow
from scraperflow.coalflow.dynamic import dynamic_pass
from scraperflow.coalflow.history import pass_end_time_s, slowest_coal_speed_m_per_s, steady_load_behind_shearer_kg_per_m
from scraperflow.coalflow.solver import step_speed_m_per_s
from scraperflow.coalflow.transport import FlightSpill
from scraperflow.errors import InfeasibleSpeedError, UnsupportedSettingError
from scraperflow.model import evaluate_batch
from scraperflow.scenario import case_study, scenario_from_dict

CL = FlightSpill(0.8, 100.0, 100.0)


def _constant_scenario():
    data = case_study().model_dump()
    data["coal"].update(transport_model="constant_ratio", surcharge_speed_ratio=None, flight_held_load_kg_per_m=None,
                        spill_transition_kg_per_m=None)
    return scenario_from_dict(data)


def _spill_scenario(**coal):
    data = case_study().model_dump()
    data["coal"].update(transport_model="flight_spill", **coal)
    return scenario_from_dict(data)


def test_one_step_by_hand_at_cfl_one_and_below():
    """M_i^{n+1} = M_{i−1} + (1 − β)[G(M_i) − G(M_{i−1})] at C = 1; M_i − C(φ_i − φ_{i−1}) below."""
    grid = Grid.uniform(10.0, 1.0)
    m0 = np.array([0, 50, 150, 300, 300, 120, 0, 0, 400, 10.0])
    res = simulate_flow(grid, 2.0, [], 0.5, closure=CL, m0_kg_per_m=m0)  # Δt = Δx/v_j = 0.5 s: one step
    g = CL.spill(m0)
    expect = np.concatenate([[0.0], m0[:-1]]) + 0.2 * (g - np.concatenate([[0.0], g[:-1]]))
    np.testing.assert_allclose(res.final_kg_per_m, expect, rtol=1e-15)
    assert res.dt_s == 0.5 and res.coal_speed_m_per_s == 2.0 and res.closure == CL
    assert res.delivered_kg[-1] == pytest.approx(0.5 * float(CL.flux(10.0, 2.0)), rel=1e-15)
    half = simulate_flow(grid, 2.0, [], 0.25, closure=CL, m0_kg_per_m=m0, cfl=0.5)
    phi = m0 - 0.2 * g
    np.testing.assert_allclose(half.final_kg_per_m, m0 - 0.5 * (phi - np.concatenate([[0.0], phi[:-1]])), rtol=1e-15)
    assert half.outflow_kg_per_s[0] == pytest.approx(float(CL.flux(10.0, 2.0)))


def test_time_step_on_the_chain_speed_and_shortened_last_step():
    grid = Grid.uniform(100.0, 0.5)
    res = simulate_flow(grid, 1.25, [], 10.1, closure=CL, cfl=0.8)
    assert res.dt_s == pytest.approx(0.8 * 0.5 / 1.25) and res.t_s[-1] == pytest.approx(10.1)
    assert step_speed_m_per_s(1.25, CL) == 1.25 and step_speed_m_per_s(1.25, FlightSpill.constant_ratio(0.8)) == 1.0
    assert step_speed_m_per_s(1.25, None) == 1.25


def test_block_size_does_not_change_the_spill_result():
    grid = Grid.uniform(340.0, 0.25)
    srcs = shearer_sources(length_m=340.0, haulage_speed_m_per_s=0.1, direction=-1, drum_spacing_m=12.0,
                           front_share=0.5, rate_kg_per_s=370.0, width_m=1.8)
    a = simulate_flow(grid, 0.6, srcs, 500.0, closure=CL, block_steps=256, loss_per_m=1e-3)
    b = simulate_flow(grid, 0.6, srcs, 500.0, closure=CL, block_steps=7, loss_per_m=1e-3)
    np.testing.assert_array_equal(a.final_kg_per_m, b.final_kg_per_m)
    np.testing.assert_allclose(a.delivered_kg, b.delivered_kg, rtol=1e-13)


def test_steady_outflow_of_a_parked_source_is_its_rate():
    grid = Grid.uniform(20.0, 0.25)
    res = simulate_flow(grid, 1.0, [DrumSource(10.0, 0.0, 250.0, 1.0)], 120.0, closure=CL)
    x = grid.centres_m
    q = float(CL.steady_load(250.0, 1.0, 0.0, 1))  # f(q) = Q
    assert res.outflow_kg_per_s[-1] == pytest.approx(250.0, rel=1e-9)
    np.testing.assert_allclose(res.final_kg_per_m[x > 12.0], q, rtol=1e-9)
    assert np.all(res.final_kg_per_m[x < 9.0] == 0.0)


def test_ftfs_refused_with_a_nonlinear_closure():
    with pytest.raises(UnsupportedSettingError, match="numerics.scheme"):
        simulate_flow(Grid.uniform(10.0, 1.0), 1.0, [], 5.0, closure=CL, scheme="paper_ftfs")


def test_the_fast_path_runs_the_scenario_closure():
    """evaluate_batch runs the flight-spill closure of the scenario: more energy than ξ = 1 (the surcharge lags)."""
    spill = evaluate_batch(_spill_scenario(), [0.1], [0.6], [0.6]).energy_j[0]
    const = evaluate_batch(_constant_scenario(), [0.1], [0.6], [0.6]).energy_j[0]
    assert spill > 1.02 * const


def test_cutting_with_the_chain_needs_beta_v_j_above_v_q():
    s = _spill_scenario(surcharge_speed_ratio=0.5)
    c, p = cut_params(s), mech_params(s)
    c = dataclasses.replace(c, directions=(1,))
    v_j = 0.19  # β v_j = 0.095 < v_q = 0.1 < v_j: the spilled surcharge cannot keep up with the shearer
    assert steady_load_behind_shearer_kg_per_m(c, 370.0, v_j, 0.1, 1) == np.inf
    with pytest.raises(InfeasibleSpeedError, match="β·v_j"):
        dynamic_pass(c, p, 1, 0.1, v_j, 0.6, 370.0)
    # a light load that the flights hold (below M*) is carried even so
    assert np.isfinite(steady_load_behind_shearer_kg_per_m(c, 2.0, v_j, 0.1, 1))


def test_run_out_uses_the_slowest_coal_speed():
    s = dataclasses.replace(cut_params(_spill_scenario(surcharge_speed_ratio=0.8)), clearance=True)
    assert slowest_coal_speed_m_per_s(s, 0.5) == pytest.approx(0.4)
    assert slowest_coal_speed_m_per_s(cut_params(_constant_scenario()), 0.5) == 0.5
    t_end = pass_end_time_s(340.0, 0.1, slowest_coal_speed_m_per_s(s, 0.6), 0.25, True)
    assert t_end == pytest.approx(3400.0 + 340.5 / 0.48)
    # the run-out empties the face: the stored coal at the end is below 1e-6 of the cut
    _, flow = dynamic_pass(s, mech_params(_spill_scenario()), -1, 0.1, 0.6, 0.6, 370.0)
    assert flow.mass_on_conveyor_kg[-1] <= 1e-6 * flow.inflow_kg[-1]
    assert flow.t_s[-1] == pytest.approx(t_end)


def test_loss_rate_is_k_d_times_the_flux():
    """Loss k_d |f(M)| (§3.5): M** = M* e^{−k_d Δt f(M*)/M*}; to first order lost/Δt = k_d ∫ f(M) dx."""
    grid = Grid.uniform(50.0, 0.5)
    m0 = np.full(grid.n_cells, 300.0)
    k_d, v_j = 1e-3, 1.0
    res = simulate_flow(grid, v_j, [], 0.5, closure=CL, m0_kg_per_m=m0, loss_per_m=k_d)  # one step
    g = CL.spill(m0)
    m_star = np.concatenate([[0.0], m0[:-1]]) + 0.2 * (g - np.concatenate([[0.0], g[:-1]]))
    kept = np.exp(-k_d * 0.5 * np.asarray(CL.flux(m_star, v_j)) / np.where(m_star > 0, m_star, 1.0))
    np.testing.assert_allclose(res.final_kg_per_m, m_star * kept, rtol=1e-14)
    assert res.lost_kg[-1] == pytest.approx(np.sum(m_star * (1 - kept)) * 0.5, rel=1e-10)
    assert res.lost_kg[-1] == pytest.approx(k_d * 0.5 * np.sum(CL.flux(m_star, v_j)) * 0.5, rel=1e-3)
    assert res.lost_kg[-1] < k_d * 0.5 * v_j * np.sum(m_star) * 0.5  # less than k_d v_j M: spilled coal is slower
