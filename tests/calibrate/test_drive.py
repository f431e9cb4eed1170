"""Driving the finite volumes with a piecewise-linear shearer path."""

from __future__ import annotations

import numpy as np
import pytest

from scraperflow.adapter import cut_params, mech_params
from scraperflow.calibrate import fit as F
from scraperflow.calibrate.drive import PathPiece, drive_path, pieces_from_samples
from scraperflow.errors import UnsupportedSettingError
from scraperflow.model import run_pass
from scraperflow.scenario import scenario_from_dict

from .conftest import short_face


def _one_pass(scenario, **transport):
    c, p = cut_params(scenario), mech_params(scenario)
    v_q = scenario.speeds.haulage_speed_m_per_min / 60
    v_j = scenario.speeds.chain_speed_m_per_min / 60
    T = c.length_m / v_q
    t = np.linspace(0, T, 3001)
    d = drive_path([PathPiece(0.0, T, c.length_m, -v_q, v_j, -1)], c, p, t, **transport)
    return t, d, np.trapezoid(F.predicted_power_w(p, F.theta_of(p), d), t)


def test_one_piece_reproduces_the_dynamic_pass_energy(scenario):
    """Default scenario: flight spill (β 0.749, M* 0, δ 382.8 kg/m); the path driver runs it, not ξ v_j."""
    assert scenario.coal.transport_model.value == "flight_spill"
    _, _, energy = _one_pass(scenario)
    assert energy == pytest.approx(run_pass(scenario).energy_j, rel=1e-5)


def test_one_piece_reproduces_the_dynamic_pass_energy_with_the_constant_ratio():
    s = short_face(transport_model="constant_ratio", coal_velocity_ratio=0.9)
    _, _, energy = _one_pass(s)
    assert energy == pytest.approx(run_pass(s).energy_j, rel=1e-5)


def test_delivered_flow_is_the_closure_flux_at_the_head(scenario):
    """Flight spill: Q_out = f(M_head) = v_j [M − (1 − β) G(M)]; ∫Q_out dt = the delivered mass."""
    c, p = cut_params(scenario), mech_params(scenario)
    v_j = scenario.speeds.chain_speed_m_per_min / 60
    t, d, _ = _one_pass(scenario)
    m = d.loads.head_load_kg_per_m
    late = t > 0.5 * t[-1]  # the head is loaded (σ = −1 starts at the head)
    assert np.max(m[late]) > c.flight_spill.spill_transition_kg_per_m  # both branches of G are met
    assert np.allclose(d.delivered_kg_per_s[late], c.flight_spill.flux(m[late], v_j), rtol=1e-6)
    assert not np.allclose(d.delivered_kg_per_s[late], c.flight_spill.surcharge_speed_ratio * v_j * m[late],
                           rtol=1e-3)
    # mass balance over the second half (no drum parked at the head, whose coal would leave in its own step):
    # loaded − delivered = the change of the load on the conveyor
    rate = d.inflow_kg / t[-1]  # constant: the parked drum at the tail still loads
    out = np.trapezoid(d.delivered_kg_per_s[late], t[late])
    gained = d.loads.total_mass_kg[late][-1] - d.loads.total_mass_kg[late][0]
    assert rate * (t[late][-1] - t[late][0]) - out == pytest.approx(gained, rel=1e-3)
    # β is the closure's unless given; a different β changes the flow
    _, d8, _ = _one_pass(scenario, surcharge_speed_ratio=0.9)
    assert np.max(np.abs(d8.loads.total_mass_kg - d.loads.total_mass_kg)) > 1e-2 * d.loads.total_mass_kg.max()


def test_transport_parameters_of_the_other_model_are_refused_by_name(scenario):
    with pytest.raises(UnsupportedSettingError, match="coal.coal_velocity_ratio"):
        _one_pass(scenario, coal_velocity_ratio=0.9)
    with pytest.raises(UnsupportedSettingError, match="coal.surcharge_speed_ratio"):
        _one_pass(short_face(transport_model="constant_ratio"), surcharge_speed_ratio=0.9)


def test_pieces_carry_the_load_over_and_conserve_mass(scenario):
    c, p = cut_params(scenario), mech_params(scenario)
    L, v_j = c.length_m, 0.7
    pieces = [PathPiece(0, 600, L, -0.1, v_j, -1), PathPiece(600, 700, L - 60, 0.0, v_j, -1),
              PathPiece(700, 1000, L - 60, 0.1, 0.6, 1)]
    t = np.linspace(0, 1000, 2001)
    d = drive_path(pieces, c, p, t)
    rate_per_m = c.web_depth_m * c.mining_height_m * c.density_kg_per_m3 * c.recovery_rate
    assert d.inflow_kg == pytest.approx(rate_per_m * 90.0, rel=1e-9)  # 60 m cut, stop (no coal), 30 m back
    on = d.loads.total_mass_kg[-1]
    assert d.inflow_kg - d.delivered_kg - on == pytest.approx(0.0, abs=1e-6 * d.inflow_kg)
    # while stopped, nothing is cut: the load on the conveyor only falls
    stop = (t > 600) & (t < 700)
    assert np.all(np.diff(d.loads.total_mass_kg[stop]) <= 1e-9)


def test_split_pieces_match_one_piece(scenario):
    c, p = cut_params(scenario), mech_params(scenario)
    L, v = c.length_m, 0.1
    t = np.linspace(0, 1200, 1201)
    one = drive_path([PathPiece(0, 1200, L, -v, 0.7, -1)], c, p, t)
    three = drive_path([PathPiece(a, a + 400, L - v * a, -v, 0.7, -1) for a in (0, 400, 800)], c, p, t)
    m1, m3 = one.loads.total_mass_kg, three.loads.total_mass_kg
    assert np.max(np.abs(m1 - m3)) < 1e-4 * m1.max()


def test_pieces_from_samples_finds_breakpoints_stops_and_reversals():
    t = np.arange(0.0, 400.0, 1.0)
    x = np.interp(t, [0, 100, 150, 300, 399], [100, 90, 90, 120, 120 + 99 * 0.0])
    pcs = pieces_from_samples(t, x, np.full(t.size, 0.7), tolerance_m=1e-6)
    assert [round(p.velocity_m_per_s, 6) for p in pcs] == [-0.1, 0.0, 0.2, 0.0]
    assert [p.direction for p in pcs] == [-1, -1, 1, 1]
    # a chain-speed change between two samples makes that interval a piece of its own
    vj = np.where(t < 50, 0.7, 0.8)
    pcs = pieces_from_samples(t, x, vj, tolerance_m=1e-6)
    assert [(p.t0_s, p.t1_s) for p in pcs[:3]] == [(0, 49), (49, 50), (50, 100)]
    assert pcs[1].chain_speed_m_per_s == pytest.approx(0.75)


def test_pulsation_is_refused_by_name(scenario):
    data = scenario.model_dump()
    data["shearer"]["pulsation"] = True
    s = scenario_from_dict(data)
    with pytest.raises(UnsupportedSettingError, match="shearer.pulsation"):
        drive_path([PathPiece(0, 10, 100, -0.1, 0.7, -1)], cut_params(s), mech_params(s), [0.0, 5.0])
