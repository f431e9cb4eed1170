"""The fused pass totals of front tracking (coalflow/_ft_assembly.py) against the numpy pass assembly.

``FrontTracking.piece_totals`` reduces the kernel's nodes to W, the no-load W, max P_el, max S_max
and max Δ without a history; ``FrontTracking.piece`` builds the history on the same nodes and runs
``passmodel.assemble_direction``. The two must agree to round-off (F_z affine in the node features).
"""

import dataclasses
import itertools

import numpy as np
import pytest

from scraperflow.adapter import cut_params, mech_params
from scraperflow.coalflow import _ft_assembly as asm
from scraperflow.coalflow.front_tracking import FrontTracking
from scraperflow.coalflow.path import pass_pieces
from scraperflow.coalflow.transport import FlightSpill
from scraperflow.mechanics.tension import LoadIntegrals, loop_resistances
from scraperflow.params import BendModel, DriveSplit, LateralHeightMode, TailWheelModel, TransportModel
from scraperflow.scenario import case_study

C = cut_params(case_study())
P = mech_params(case_study())
MODES = list(itertools.product(BendModel, TailWheelModel, DriveSplit, LateralHeightMode, (True, False)))


@pytest.mark.parametrize("bend, tail, split, height, with_coal", MODES)
def test_the_resistance_model_is_affine_in_the_node_features(bend, tail, split, height, with_coal):
    """loop_coefficients reproduces loop_resistances (F_z, S1, S2, S3′, S4′) at random features, uphill."""
    p = dataclasses.replace(P, bend_model=bend, tail_wheel_model=tail, drive_split=split, lateral_height_mode=height,
                            bend_tension_with_coal=with_coal, inclination_rad=0.15)
    a = asm.loop_coefficients(p)
    assert a is not None
    rng = np.random.default_rng(1)
    lo, hi = np.sort(rng.uniform(0, P.length_m, (2, 50)), axis=0)
    m, mb = rng.uniform(0, 2e5, 50), rng.uniform(0, 5e4, 50)
    h2, hb, head, hh = rng.uniform(0, 20, 50), rng.uniform(0, 5, 50), rng.uniform(0, 900, 50), rng.uniform(0, .3, 50)
    res = loop_resistances(p, lo, hi, LoadIntegrals(m, h2, mb, hb, head, hh))
    phi = np.stack([np.ones(50), lo, hi, m, h2, mb, hb, head, hh * hh])
    f_tail = res.tail_drive_force_n
    ref = np.stack([res.total_n, res.s1_n, res.s2_n, res.s3_n - f_tail, res.s4_n - f_tail])
    np.testing.assert_allclose(a @ phi, ref, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("sigma", [-1, 1])
@pytest.mark.parametrize("closure", [FlightSpill.constant_ratio(0.9), FlightSpill(0.749, 0.0, 382.8),
                                     FlightSpill(0.8, 83.0, 100.0)], ids=["constant", "spill", "held"])
@pytest.mark.parametrize("height", list(LateralHeightMode))
def test_fused_totals_equal_the_assembly_of_the_history(sigma, closure, height):
    """Both pieces of a pass with clearance (the second idle, from the first one's end load): the totals,
    the peak load and the end state to round-off (the shift Δ, a difference of tensions, to 1e-6 N)."""
    c = dataclasses.replace(C, transport_model=TransportModel.FLIGHT_SPILL, flight_spill=closure,
                            directions=(sigma,), clearance=True)
    p = dataclasses.replace(P, lateral_height_mode=height)
    v = np.random.default_rng(5).uniform([2, 30, 30], [7, 100, 50], size=(24, 3)) / 60.0
    v = v[closure.surcharge_speed_ratio * v[:, 1] > sigma * v[:, 0]]
    ft = FrontTracking(c, p)
    s_hist = s_fused = ft.empty(len(v))
    for pc in pass_pieces(c, sigma, *v.T):
        a = ft.piece(s_hist, pc)
        b, tot = ft.piece_totals(s_fused, pc)
        ref = a.assembled.totals
        for name in ("energy_j", "no_load_energy_j", "peak_electrical_power_w", "max_chain_tension_n", "end_time_s"):
            np.testing.assert_allclose(getattr(tot, name), getattr(ref, name), rtol=1e-13, err_msg=name)
        np.testing.assert_allclose(tot.max_pretension_shift_n, ref.max_pretension_shift_n, atol=1e-6)
        np.testing.assert_array_equal(b.peak_load_kg_per_m, a.peak_load_kg_per_m)
        np.testing.assert_array_equal(b.end_state.states_kg_per_m, a.end_state.states_kg_per_m)
        np.testing.assert_array_equal(b.end_state.positions_m, a.end_state.positions_m)
        s_hist, s_fused = a.end_state, b.end_state


def test_a_model_that_is_not_affine_falls_back_to_the_numpy_assembly(monkeypatch):
    """loop_coefficients checks its affine form against loop_resistances: a non-affine model gives None;
    without coefficients evaluate_params_batch assembles the histories (the same results)."""
    from scraperflow.mechanics import tension
    from scraperflow.model import evaluate_params_batch

    v = np.random.default_rng(2).uniform([2, 30, 30], [7, 100, 50], size=(8, 3)) / 60.0
    ref = evaluate_params_batch(C, P, *v.T)
    orig = tension.loop_resistances

    def squared(p, lo, hi, loads):
        res = orig(p, lo, hi, loads)
        return dataclasses.replace(res, total_n=res.total_n + 1e-3 * np.asarray(loads.total_mass_kg) ** 2)

    monkeypatch.setattr(asm, "loop_resistances", squared)
    assert asm.loop_coefficients(P) is None
    monkeypatch.setattr(asm, "loop_resistances", orig)
    monkeypatch.setattr(FrontTracking, "loop_coefficients", property(lambda self: None))
    assert FrontTracking(C, P).piece_totals(FrontTracking(C, P).empty(1), pass_pieces(C, -1, *v[:1].T)[0]) is None
    np.testing.assert_allclose(evaluate_params_batch(C, P, *v.T).energy_j, ref.energy_j, rtol=1e-13)
