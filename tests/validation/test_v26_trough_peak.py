"""V26: the one g_cap load — the peak load outside the loading zones (docs/model.md §6.4, §3.6 "g_cap").

Analytic case (constant ratio, k_d = 0, CFL 1; MODEL §3.1 drum parking): cutting against the chain
(σ = −1) from an empty conveyor, the front drum parks at the tail for the last L_sh/(2 v_q) of the
pass and loads Q_f/v_c, while the rear drum still moves against the coal and adds Q_r/(v_c + v_q)
downstream of it, so outside the loading zones

    q_peak = w_f Q̄/v_c + w_r Q̄/(v_c + v_q)      (> q_σ = Q̄/(v_c + v_q), §3.3c),

and cutting with the chain (σ = +1) the peak is q_σ itself (the parked drums load less than the
moving ones there, or inside a zone at the head). Front tracking has it exact; the finite volumes
converge to it at first order from above (a cell centre just past a zone edge holds part of the
zone's deposit). g_cap = q_peak/q_max − 1 in every command: the pass (fast and dynamic) checks it.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from scraperflow import cutting
from scraperflow.adapter import cut_params, mech_params
from scraperflow.model import OperatingPoint, evaluate_batch, evaluate_params_batch, run_pass
from scraperflow.scenario import case_study, scenario_from_dict

VQ, VJ, ND = 6.0 / 60, 40.0 / 60, 35.0 / 60  # the original point (T5)


def _scenario(transport: str, *, direction: str = "against", dx_m: float | None = None):
    s = case_study() if transport == "flight_spill" else case_study("constant_ratio")
    d = s.model_dump()
    d["shearer"]["direction"] = direction
    if dx_m is not None:
        d["numerics"]["grid_dx_m"] = dx_m
    return scenario_from_dict(d)


def _analytic_against(sc) -> tuple[float, float]:
    """(q_peak, q_σ) of a pass against the chain, constant ratio [kg/m]."""
    c = cut_params(sc)
    assert c.transport_model.value == "constant_ratio" and c.loss_per_m == 0.0
    q = float(cutting.mean_cutting_rate_kg_per_s(VQ, c.web_depth_m, c.mining_height_m, c.density_kg_per_m3,
                                                 c.recovery_rate))
    v_c = c.coal_velocity_ratio * VJ
    w_f = c.front_share
    return w_f * q / v_c + (1.0 - w_f) * q / (v_c + VQ), q / (v_c + VQ)


def test_front_tracking_pass_peak_is_the_parked_drum_load_exactly():
    sc = _scenario("constant_ratio")
    exact, q_sigma = _analytic_against(sc)
    b = evaluate_batch(sc, VQ, VJ, ND)
    assert float(b.steady_load_kg_per_m[0]) == pytest.approx(q_sigma, rel=1e-12)
    assert exact > 1.07 * q_sigma  # the check is not q_σ: 518.76 against 482.57 kg/m
    assert float(b.peak_load_kg_per_m[0]) == pytest.approx(exact, rel=1e-9)


def test_with_the_chain_the_peak_is_the_steady_load():
    sc = _scenario("constant_ratio", direction="with")
    b = evaluate_batch(sc, VQ, VJ, ND)
    assert float(b.peak_load_kg_per_m[0]) == pytest.approx(float(b.steady_load_kg_per_m[0]), rel=1e-9)


def test_finite_volumes_converge_to_the_exact_peak():
    exact, _ = _analytic_against(_scenario("constant_ratio"))
    p = {dx: run_pass(_scenario("constant_ratio", dx_m=dx), OperatingPoint(VQ, VJ, ND)).peak_load_kg_per_m
         for dx in (0.25, 0.125)}
    e = {dx: v / exact - 1.0 for dx, v in p.items()}
    # from above: a one-cell spike the exact shift carries downstream, 0.76 % then 0.46 % (0.23 % at 0.0625 m)
    assert 0.0 < e[0.125] < 0.65 * e[0.25] and e[0.25] < 1e-2


@pytest.mark.parametrize("direction", ["against", "with"])
def test_flight_spill_fast_and_dynamic_pass_peaks_agree(direction):
    sc = _scenario("flight_spill", direction=direction)
    b = evaluate_batch(sc, VQ, VJ, ND)
    r = run_pass(sc, OperatingPoint(VQ, VJ, ND))
    assert float(b.peak_load_kg_per_m[0]) == pytest.approx(r.peak_load_kg_per_m, rel=5e-4)
    assert r.peak_load_kg_per_m >= r.steady_load_kg_per_m * (1 - 1e-3)


@pytest.mark.parametrize("transport", ["constant_ratio", "flight_spill"])
def test_pass_g_cap_checks_the_peak_in_both_providers(transport):
    """g_cap of a pass is q_peak/q_max − 1, never q_σ/q_max − 1 (the two differ by > 3 % here)."""
    sc = _scenario(transport)
    q_max = mech_params(sc).trough_capacity_kg_per_m
    b = evaluate_batch(sc, VQ, VJ, ND)
    r = run_pass(sc, OperatingPoint(VQ, VJ, ND))
    assert float(b.peak_load_kg_per_m[0]) > 1.03 * float(b.steady_load_kg_per_m[0])
    assert float(b.constraints.g_cap[0]) == pytest.approx(float(b.peak_load_kg_per_m[0]) / q_max - 1.0, rel=1e-12)
    assert r.constraints.g_cap == pytest.approx(r.peak_load_kg_per_m / q_max - 1.0, rel=1e-12)
    assert any(w.code == "trough_capacity" and w.value == pytest.approx(r.peak_load_kg_per_m) for w in r.warnings)


def test_the_load_inside_a_zone_is_not_the_check():
    """With unequal drum shares the pass start (rear drum parked at the head, its zone reaching the head)
    makes the larger load, w_r Q̄/v_c + w_f Q̄/(v_c + v_q), but only inside that zone; the check is the
    pass end's w_f Q̄/v_c + w_r Q̄/(v_c + v_q). A definition that forgot the zones would report the first."""
    sc = _scenario("constant_ratio")
    c, p = cut_params(sc), mech_params(sc)
    c = dataclasses.replace(c, front_share=0.2)
    q = float(cutting.mean_cutting_rate_kg_per_s(VQ, c.web_depth_m, c.mining_height_m, c.density_kg_per_m3,
                                                 c.recovery_rate))
    v_c = c.coal_velocity_ratio * VJ
    start_in_zone = 0.8 * q / v_c + 0.2 * q / (v_c + VQ)
    end_outside = 0.2 * q / v_c + 0.8 * q / (v_c + VQ)
    b = evaluate_params_batch(c, p, np.array([VQ]), np.array([VJ]), np.array([ND]))
    assert start_in_zone > 1.05 * end_outside
    assert float(b.peak_load_kg_per_m[0]) == pytest.approx(end_outside, rel=1e-9)


def test_a_shrinking_zone_at_the_tail_and_front_tracking_converging_to_it_in_sub_sources():
    """One drum reaching the tail: its zone [0, h(t)] shrinks at v_q and the coal leaving it carries
    M = ∫ Q̄/h dτ = (Q̄/v_q) ln(1 + v_q/v_c) along a characteristic, whatever h (the zone model exactly).
    Front tracking's n_s point sub-sources converge to it as n_s⁻² (one at the centroid moving at v_q/2
    gives Q̄/(v_c + v_q/2), 0.16 % low)."""
    import math

    sc = _scenario("constant_ratio")
    c = dataclasses.replace(cut_params(sc), drum_spacing_m=0.0)
    p = mech_params(sc)
    from scraperflow.coalflow.front_tracking import Tracking

    q = float(cutting.mean_cutting_rate_kg_per_s(VQ, c.web_depth_m, c.mining_height_m, c.density_kg_per_m3,
                                                 c.recovery_rate))
    v_c = c.coal_velocity_ratio * VJ
    exact = q / VQ * math.log1p(VQ / v_c)
    err = []
    for ns in (1, 2, 4, 8):
        b = evaluate_params_batch(c, p, np.array([VQ]), np.array([VJ]), np.array([ND]), tracking=Tracking(sub_sources=ns))
        err.append(float(b.peak_load_kg_per_m[0]) / exact - 1.0)
    assert err[0] == pytest.approx(q / (v_c + 0.5 * VQ) / exact - 1.0, rel=1e-9)
    assert all(e < 0 for e in err)
    for a, b_ in zip(err, err[1:]):
        assert a / b_ == pytest.approx(4.0, rel=0.05)
    assert abs(err[-1]) < 3e-5
