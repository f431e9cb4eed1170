"""V25 (MODEL §3.6): front tracking against the exact Riemann solutions of §3.5 and the finite volumes.

Sources: the exact solutions of MODEL §3.5 ("Exact Riemann solutions": the front of a block is a
linear fan M = M* + δ(1 − s/v_j)/(1 − β) between f′(M_p) and v_j; the tail of a block a shock at
f(M_p)/M_p; two states both ≥ M* + δ a contact at β v_j); front tracking with a piecewise-linear
flux (Holden & Risebro, Front Tracking for Hyperbolic Conservation Laws, 2nd ed. 2015, ch. 2):
the solution of the interpolated problem is exact, its L1 distance from the true one falls as K⁻².
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from scraperflow.adapter import cut_params, mech_params
from scraperflow.coalflow.front_tracking import FrontLoad, Tracking, front_piece
from scraperflow.coalflow.grid import Grid
from scraperflow.coalflow.solver import simulate_flow
from scraperflow.coalflow.transport import FlightSpill
from scraperflow.errors import UnsupportedSettingError
from scraperflow.scenario import case_study

SC = case_study()
P = mech_params(SC)
#: the §3.5 reference case: v_j 1 m/s, β 0.8, M* 100, δ 100, M_p 300, t = 50 s
CLO = FlightSpill(0.8, 100.0, 100.0)
C = replace(cut_params(SC), flight_spill=CLO)
L = C.length_m


def _idle(state: FrontLoad, t: float, c=C, segments: int = 16):
    return front_piece(c, P, state, direction=-1, x_start_m=[0.0], haulage_speed_m_per_s=[0.0],
                       chain_speed_m_per_s=[1.0], duration_s=[t], rate_per_speed_kg_per_m=0.0,
                       tracking=Tracking(onset_segments=segments))


def _block(x0, x1, m):
    return FrontLoad(np.array([[x0, x1]]), np.array([[0.0, m, 0.0]]), np.array([2]), L)


def _exact_front(x, x0, t, m_p=300.0):
    """The exact front of a block of M_p ≥ M* + δ starting at x0 (§3.5)."""
    s = (x - x0) / t
    b, ms, d = CLO.surcharge_speed_ratio, CLO.flight_held_load_kg_per_m, CLO.spill_transition_kg_per_m
    fan = ms + d * (1.0 - s) / (1.0 - b)
    return np.where(s < b, m_p, np.where(s < 1.0, np.minimum(fan, m_p), 0.0))


def test_block_front_fan_converges_in_k():
    """The fan of a block's front against the exact linear fan, K = 2 … 32 onset segments.

    The solution of φ_K is a staircase of K contacts centred on the exact fan (each contact at the
    chord slope of its segment): its pointwise L1 error falls as K⁻¹ (measured 0.93 % of the fan's mass
    at K = 2, halving with K), and its Wasserstein-1 distance, the displacement of mass that the load
    integrals and the energy feel, falls as K⁻² (MODEL §3.6)."""
    t, x0 = 50.0, 100.0
    x = np.linspace(x0, x0 + 60.0, 60001)
    dx = x[1] - x[0]
    exact = _exact_front(x, x0, t)
    mass = np.sum(exact) * dx
    l1, w1 = [], []
    for k in (2, 4, 8, 16, 32):
        m = _idle(_block(20.0, x0, 300.0), t, segments=k).end_state.on_cells(x)[0]
        l1.append(np.sum(np.abs(m - exact)) * dx / mass)
        w1.append(np.sum(np.abs(np.cumsum(m - exact) * dx)) * dx / mass)
    order_l1 = np.log2(np.array(l1[:-1]) / np.array(l1[1:]))
    order_w1 = np.log2(np.array(w1[:-1]) / np.array(w1[1:]))
    assert np.all(np.abs(order_l1 - 1.0) < 0.1), (l1, order_l1)
    assert np.all(order_w1 > 1.8), (w1, order_w1)
    assert l1[3] < 1.5e-3  # K = 16


def test_tail_shock_moves_at_the_rankine_hugoniot_speed():
    """Tail of a block: a shock at f(M_p)/M_p exactly (the first front of the end state)."""
    t = 50.0
    end = _idle(_block(20.0, 200.0, 300.0), t).end_state
    s = float(CLO.flux(300.0, 1.0)) / 300.0  # 0.8 + 0.2·150/300 = 0.9
    assert end.positions_m[0, 0] == pytest.approx(20.0 + s * t, abs=1e-9)
    assert end.states_kg_per_m[0, 1] == pytest.approx(300.0, abs=1e-12)


def test_contact_between_heavy_states_moves_at_beta_v_j():
    """Two states ≥ M* + δ: a contact at β v_j."""
    st = FrontLoad(np.array([[50.0, 150.0, 250.0]]), np.array([[0.0, 400.0, 250.0, 0.0]]), np.array([3]), L)
    end = _idle(st, 40.0).end_state
    k = int(end.count[0])
    j = np.nonzero(np.isclose(end.states_kg_per_m[0, :k + 1], 250.0))[0][0]  # the region right of the contact
    assert end.positions_m[0, j - 1] == pytest.approx(150.0 + 0.8 * 40.0, abs=1e-9)


def test_interacting_fronts_against_finite_volumes():
    """A block's tail shock (0.86 v_j) catches its own contact at β v_j (t ≈ 166 s) and its fan runs into a
    second block's tail (t ≈ 222 s): front interactions. The finite volumes converge to front tracking:
    their L1 distance falls by 1.8 from Δx = 0.1 to 0.025 m (2.0 % → 1.1 %; the grid's order ≈ 0.5, MODEL
    §3.5) and the centres of mass agree to 2.7 cm; front tracking conserves the mass exactly and keeps its
    fronts ordered."""
    st = FrontLoad(np.array([[10.0, 20.0, 40.0, 70.0]]), np.array([[0.0, 500.0, 0.0, 300.0, 0.0]]), np.array([4]), L)
    t = 250.0
    end = _idle(st, t, segments=32).end_state
    k = int(end.count[0])
    assert np.all(np.diff(end.positions_m[0, :k]) >= -1e-12)
    assert float(end.mass_kg()[0]) == pytest.approx(500 * 10 + 300 * 30, rel=1e-12)
    dist = []
    for dx in (0.1, 0.025):
        grid = Grid.uniform(L, dx)
        x = grid.centres_m
        fv = simulate_flow(grid, 1.0, (), t, closure=CLO, m0_kg_per_m=st.on_cells(x)[0]).final_kg_per_m
        ft = end.on_cells(x)[0]
        dist.append(np.sum(np.abs(ft - fv)) / np.sum(fv))
        com_fv, com_ft = np.sum(x * fv) / np.sum(fv), np.sum(x * ft) / np.sum(ft)
    assert dist[0] / dist[1] > 1.6, dist
    assert dist[1] < 0.015, dist
    assert abs(com_fv - com_ft) < 0.04, (com_fv, com_ft)


def test_mass_balance_of_a_piece_with_sources():
    """V23: cut = delivered + stored, to 1e-12, flight spill, two drums, a snake's web ramp."""
    c = cut_params(SC)
    per_m = c.web_depth_m * c.mining_height_m * c.density_kg_per_m3 * c.recovery_rate
    st0 = FrontLoad.empty(3, c.length_m)
    res = front_piece(c, P, st0, direction=-1, x_start_m=[340.0, 300.0, 200.0], haulage_speed_m_per_s=[0.05, 0.1, 0.08],
                      chain_speed_m_per_s=[0.6, 1.2, 1.0], duration_s=[2000.0, 1500.0, 2500.0],
                      rate_per_speed_kg_per_m=per_m, web_knots=((0.0, 1.0), (250.0, 1.0), (300.0, 0.0)))
    resid = res.cut_kg - res.delivered_kg - res.end_state.mass_kg()
    np.testing.assert_array_less(np.abs(resid), 1e-12 * res.cut_kg)
    assert np.all(res.cut_kg > 0)


def test_steady_load_behind_a_point_source_is_exact():
    """Constant ratio, one drum: the load behind the shearer is Q̄/(ξ v_j − σ v_q) to round-off (§3.3c)."""
    c = replace(cut_params(case_study("constant_ratio")), drum_spacing_m=0.0)
    per_m = c.web_depth_m * c.mining_height_m * c.density_kg_per_m3 * c.recovery_rate
    for sig, x0 in ((-1, 300.0), (1, 20.0)):
        res = front_piece(c, P, FrontLoad.empty(1, L), direction=sig, x_start_m=[x0], haulage_speed_m_per_s=[0.1],
                          chain_speed_m_per_s=[1.0], duration_s=[100.0], rate_per_speed_kg_per_m=per_m,
                          web_knots=((0.0, 1.0), (L, 1.0)), tracking=Tracking(sub_sources=1))
        q = per_m * 0.1 / (1.0 - sig * 0.1)
        assert res.peak_load_kg_per_m[0] == pytest.approx(q, rel=1e-13)


@pytest.mark.parametrize("field,change", [("loss_per_m", 1e-4), ("pulsation", True)])
def test_refused_by_name(field, change):
    """A setting front tracking cannot honour is refused by name (the finite volumes honour it)."""
    with pytest.raises(UnsupportedSettingError, match="loss_coefficient_per_m|pulsation"):
        _idle(_block(20.0, 100.0, 300.0), 1.0, c=replace(C, **{field: change}))


def _tabulated():
    from scraperflow.coalflow.transport import TabulatedRatio

    # ξ measured at three loads (a made-up table with the shape of the DEM plateaus): 0.95 at 100 kg/m, 0.85 at 300,
    # 0.80 at 600; φ = ξ M through them
    return TabulatedRatio((100.0, 300.0, 600.0), (0.95, 0.85, 0.80))


def test_a_tabulated_closure_is_one_object_for_both_providers():
    """A third closure (ξ tabulated at loads, coalflow/transport.py only) runs on front tracking and on the finite
    volumes unchanged: a block's front and tail, and a drum loading the face, against the finite volumes at
    Δx = 0.05 m (L1 within 2 % of the mass, converging; mass exact), and the steady load behind the drum is the
    closure's own root."""
    tab = _tabulated()
    with pytest.raises(ValueError, match="concave"):
        type(tab)((100.0, 300.0), (0.8, 0.9))  # φ slope rising: not a closure the providers can take
    st = _block(20.0, 80.0, 400.0)
    t = 60.0
    res = front_piece(C, P, st, direction=-1, x_start_m=[0.0], haulage_speed_m_per_s=[0.0],
                      chain_speed_m_per_s=[1.0], duration_s=[t], rate_per_speed_kg_per_m=0.0, closure_override=tab)
    end = res.end_state
    assert float(end.mass_kg()[0]) == pytest.approx(400.0 * 60.0, rel=1e-12)
    # the tail shock at φ(400)/400, the head of the fan at the first segment's slope 0.95
    assert end.positions_m[0, 0] == pytest.approx(20.0 + float(tab.flux_shape(400.0)) / 400.0 * t, abs=1e-9)
    assert end.positions_m[0, int(end.count[0]) - 1] == pytest.approx(80.0 + 0.95 * t, abs=1e-9)
    dist = []
    for dx in (0.2, 0.05):
        grid = Grid.uniform(L, dx)
        fv = simulate_flow(grid, 1.0, (), t, closure=tab, m0_kg_per_m=st.on_cells(grid.centres_m)[0]).final_kg_per_m
        dist.append(np.sum(np.abs(end.on_cells(grid.centres_m)[0] - fv)) / np.sum(fv))
    assert dist[1] < dist[0] and dist[1] < 0.02, dist
    # a drum (one point source) loading an empty face: the plateau is the closure's steady load
    c = replace(C, drum_spacing_m=0.0)
    per_m = c.web_depth_m * c.mining_height_m * c.density_kg_per_m3 * c.recovery_rate
    res = front_piece(c, P, FrontLoad.empty(1, L), direction=-1, x_start_m=[300.0], haulage_speed_m_per_s=[0.1],
                      chain_speed_m_per_s=[1.0], duration_s=[200.0], rate_per_speed_kg_per_m=per_m,
                      web_knots=((0.0, 1.0), (L, 1.0)), tracking=Tracking(sub_sources=1), closure_override=tab)
    q = float(tab.steady_load(per_m * 0.1, 1.0, 0.1, -1))
    assert res.peak_load_kg_per_m[0] == pytest.approx(q, rel=1e-12)
    assert res.cut_kg[0] == pytest.approx(res.delivered_kg[0] + res.end_state.mass_kg()[0], rel=1e-12)
