"""``coal.spill_dispersion = "compartment"``: the flight spill between flight compartments (issue 22).

MODEL.md §3.5, "Not in the model (decision rule)": applied between compartments of one flight
pitch in the chain frame, the spill law is a one-sided dispersion D ≈ p_f (1 − β) v_j / 2 with
no new parameter. Checked here: mass balance to round-off, the plateau unchanged, the 90 %
point of the front slower than the continuum closure, nothing ahead of the continuum's leading
front, the measured dispersion against the formula, "none" bit-identical to the solver before
the option existed, and the refusals (scenario, the fast evaluator, CFL < 1).
"""

from __future__ import annotations

import dataclasses
import hashlib

import numpy as np
import pytest

from scraperflow import model
from scraperflow.adapter import cut_params, mech_params
from scraperflow.coalflow import front_tracking
from scraperflow.coalflow.compartments import Compartments
from scraperflow.coalflow.grid import Grid
from scraperflow.coalflow.solver import simulate_flow
from scraperflow.coalflow.source import DrumSource
from scraperflow.coalflow.transport import FlightSpill
from scraperflow.errors import UnsupportedSettingError
from scraperflow.params import SpillDispersion
from scraperflow.scenario import Scenario

#: the r = 0.05 m calibration of docs/dem.md (β, M*, δ on the deck's flights)
LAW = FlightSpill(0.749, 0.0, 339.6)
COMPARTMENT = dataclasses.replace(LAW, dispersion=SpillDispersion.COMPARTMENT, flight_origin_m=0.5)


def _front_run(closure, t_end_s=40.0, rate=300.0, v_j=1.0, length_m=60.0):
    grid = Grid.uniform(length_m, 0.25)
    src = [DrumSource(start_m=3.0, velocity_m_per_s=0.1, rate_kg_per_s=rate, width_m=1.8, t_end_s=1e9)]
    return grid, simulate_flow(grid, v_j, src, t_end_s, closure=closure, frame_interval_s=1.0)


def _last_above(x, m, level):
    return float(x[m > level].max())


@pytest.mark.parametrize("t_end_s", [40.0, 33.37])  # a whole number of steps, and a shortened last step
def test_mass_balance_to_round_off(t_end_s):
    grid = Grid.uniform(25.0, 0.25)
    src = [DrumSource(start_m=2.0, velocity_m_per_s=0.1, rate_kg_per_s=360.0, width_m=1.8, t_end_s=20.0),
           DrumSource(start_m=4.0, velocity_m_per_s=0.1, rate_kg_per_s=150.0, width_m=1.8, t_end_s=1e9)]
    r = simulate_flow(grid, 1.3, src, t_end_s, closure=COMPARTMENT, frame_interval_s=1.0)
    assert r.delivered_kg[-1] > 0  # coal reached the head: the outflow is in the balance
    assert np.max(np.abs(r.mass_balance_residual_kg)) <= 1e-12 * r.inflow_kg[-1]
    assert r.frames_kg_per_m.min() >= 0.0


def test_compartment_transfer_conserves_and_only_moves_back():
    grid = Grid.uniform(10.0, 0.25)
    comp = Compartments(grid, COMPARTMENT)
    rng = np.random.default_rng(7)
    m = rng.uniform(0, 800, grid.n_cells)
    for shift in range(8):
        out = comp.transfer(m, shift)
        assert out.sum() == pytest.approx(m.sum(), rel=1e-14)
        # the first moment falls: coal moves back (toward the tail), never forward
        assert np.dot(out, grid.centres_m) < np.dot(m, grid.centres_m)
        k = comp.index(shift)
        lead = k == k[-1]  # the leading compartment only loses
        assert np.all(out[lead] <= m[lead] + 1e-12)


def test_plateau_unchanged():
    grid, cont = _front_run(LAW)
    _, comp = _front_run(COMPARTMENT)
    x = grid.centres_m
    steady = LAW.steady_load(300.0, 1.0, 0.1, 1)
    behind = (x > 8.0) & (x < 20.0)  # behind the 90 % point, ahead of the loading zone
    for r in (cont, comp):
        assert r.final_kg_per_m[behind].mean() == pytest.approx(steady, rel=2e-3)
    assert comp.final_kg_per_m[behind].mean() == pytest.approx(cont.final_kg_per_m[behind].mean(), rel=2e-3)


def test_front_90_percent_point_slower_and_nothing_ahead():
    grid, cont = _front_run(LAW)
    _, comp = _front_run(COMPARTMENT)
    x = grid.centres_m
    q = LAW.steady_load(300.0, 1.0, 0.1, 1)
    x90_cont, x90_comp, x10_cont, x10_comp = [], [], [], []
    for k, t in enumerate(cont.frames_t_s):
        mc, mk = cont.frames_kg_per_m[k], comp.frames_kg_per_m[k]
        if mc.max() <= 0:
            continue
        # nothing ahead of the continuum's leading front (at CFL 1 its support ends on x0 + v_j t)
        assert _last_above(x, mk, 0.0) <= _last_above(x, mc, 0.0)
        if t >= 20.0:
            x90_cont.append(_last_above(x, mc, 0.9 * q))
            x90_comp.append(_last_above(x, mk, 0.9 * q))
            x10_cont.append(_last_above(x, mc, 0.1 * q))
            x10_comp.append(_last_above(x, mk, 0.1 * q))
    t = cont.frames_t_s[cont.frames_t_s >= 20.0]
    s90_cont, s90_comp = np.polyfit(t, x90_cont, 1)[0], np.polyfit(t, x90_comp, 1)[0]
    assert s90_comp < s90_cont - 0.02  # the 90 % point is slower by more than 0.02 v_j
    assert np.polyfit(t, x10_comp, 1)[0] > np.polyfit(t, x10_cont, 1)[0]  # and the 10 % point leads: a wider fan


def test_one_sided_dispersion_matches_the_formula():
    """Linear branch (M* = δ = 0): a pulse drifts at β v_j and spreads with D = p(1 − β)v_j/2 (1 − ν)."""
    beta, v_j, pitch, dx = 0.75, 1.0, 1.0, 0.25
    lin = FlightSpill(beta, 0.0, 0.0, dispersion="compartment", flight_pitch_m=pitch)
    grid = Grid.uniform(120.0, dx)
    x = grid.centres_m
    m0 = 200.0 * np.exp(-0.5 * ((x - 30.0) / 2.0) ** 2)
    t_end = 60.0
    r = simulate_flow(grid, v_j, [], t_end, closure=lin, m0_kg_per_m=m0, frame_interval_s=t_end)

    def var(m):
        mu = np.dot(m, x) / m.sum()
        return np.dot(m, (x - mu) ** 2) / m.sum(), mu

    v0, mu0 = var(m0)
    v1, mu1 = var(r.final_kg_per_m)
    assert (mu1 - mu0) / t_end == pytest.approx(beta * v_j, rel=2e-3)
    c = (1 - beta) * v_j
    nu = c * (dx / v_j) / pitch  # Courant number of the compartment scheme
    d_expected = 0.5 * pitch * c * (1 - nu)  # first-order upwind at cell size p in the chain frame
    d_measured = (v1 - v0) / (2 * t_end)
    assert d_measured == pytest.approx(d_expected, rel=0.05)
    # the continuum closure on the same grid spreads by its cell size only (≈ 5× less here)
    r0 = simulate_flow(grid, v_j, [], t_end, closure=dataclasses.replace(lin, dispersion="none"),
                       m0_kg_per_m=m0, frame_interval_s=t_end)
    assert (var(r0.final_kg_per_m)[0] - v0) / (2 * t_end) < 0.3 * d_measured


def test_none_is_bit_identical_to_the_solver_before_the_option():
    """Recorded from commit 5760fad (before ``spill_dispersion`` existed), same case, same numpy."""
    g = Grid.uniform(30.0, 0.25)
    src = [DrumSource(start_m=3.0, velocity_m_per_s=0.1, rate_kg_per_s=300.0, width_m=1.8, t_end_s=20.0),
           DrumSource(start_m=5.0, velocity_m_per_s=0.1, rate_kg_per_s=120.0, width_m=1.8, t_end_s=1e9)]
    for closure in (FlightSpill(0.749, 20.0, 339.6), FlightSpill(0.749, 20.0, 339.6, dispersion="none")):
        r = simulate_flow(g, 1.1, src, 33.3, closure=closure, frame_interval_s=1.0)
        assert float(r.final_kg_per_m.sum()) == 30419.988605461036
        assert float(r.delivered_kg[-1]) == 2391.0028486347246
        digest = hashlib.sha256(np.ascontiguousarray(r.frames_kg_per_m).tobytes() + r.delivered_kg.tobytes())
        assert digest.hexdigest() == "1bc7155696b9cf71b91fd0e602de5f4ff445e2ac4c54f983eaa6e108b3b0aa30"


def test_refusals():
    with pytest.raises(UnsupportedSettingError, match="numerics.cfl_number"):
        _front_run_cfl = Grid.uniform(10.0, 0.25)
        simulate_flow(_front_run_cfl, 1.0, [], 5.0, closure=COMPARTMENT, cfl=0.8)
    with pytest.raises(UnsupportedSettingError, match="numerics.grid_dx_m"):
        simulate_flow(Grid.uniform(10.0, 0.3), 1.0, [], 5.0, closure=COMPARTMENT)
    s = Scenario(coal={"spill_dispersion": "compartment"})
    c = cut_params(s)
    assert c.flight_spill.dispersion is SpillDispersion.COMPARTMENT
    with pytest.raises(UnsupportedSettingError, match="coal.spill_dispersion"):
        model.check_supported(c, mech_params(s))
    with pytest.raises(UnsupportedSettingError, match="coal.spill_dispersion"):
        model.evaluate_batch(s, 0.1, 0.6, 0.6)
    with pytest.raises(UnsupportedSettingError, match="coal.spill_dispersion"):
        front_tracking.check_supported(c, mech_params(s))
    with pytest.raises(ValueError, match="coal.spill_dispersion"):
        Scenario(coal={"spill_dispersion": "compartment", "transport_model": "constant_ratio"})
    with pytest.raises(ValueError, match="spill_dispersion"):
        Scenario(coal={"spill_dispersion": "gaussian"})
    assert Scenario().coal.spill_dispersion is SpillDispersion.NONE
    assert cut_params(Scenario()).flight_spill.dispersion is SpillDispersion.NONE


def test_the_pass_and_cycle_models_honour_the_option():
    """The scenario key reaches the finite volumes of a pass and of a cut cycle (through the closure)."""
    from scraperflow.cycle.run import simulate_cycle
    from scraperflow.model import run_pass

    base = {"face": {"length_m": 60.0}, "shearer": {"drum_spacing_m": 12.0}}
    w = {}
    for disp in ("none", "compartment"):
        s = Scenario(**base, coal={"spill_dispersion": disp})
        r = run_pass(s)
        assert r.passes[0].flow.closure.dispersion == disp
        assert np.max(np.abs(r.passes[0].flow.mass_balance_residual_kg)) <= 1e-9 * r.passes[0].flow.inflow_kg[-1]
        w[disp] = (r.energy_j, simulate_cycle(s, from_empty=True).energy_j)
    assert w["compartment"][0] != pytest.approx(w["none"][0], rel=1e-6)
    assert w["compartment"][1] != pytest.approx(w["none"][1], rel=1e-6)


def test_compartments_continue_across_pieces_of_a_path():
    """A path split into pieces keeps the flights where the chain took them: a piece cut after a chain
    travel that is not a whole pitch gives the single piece's load (to round-off); restarting the
    compartment phase at the cut (the chain travel ignored) does not."""
    from dataclasses import replace as _replace

    from scraperflow.coalflow.dynamic import FiniteVolumes
    from scraperflow.coalflow.path import pass_pieces

    s = Scenario(coal={"spill_dispersion": "compartment"})
    c, p = cut_params(s), mech_params(s)
    fv = FiniteVolumes(c, p)
    vq, vj = np.array([0.1]), np.array([1.0])
    (whole,) = pass_pieces(c, -1, vq, vj)
    dt = fv.grid.dx_m / vj[0]  # one step at CFL 1
    t1 = 1402 * dt  # 350.5 m of chain travel: half a pitch past a flight
    a = _replace(whole, duration_s=np.array([t1]))
    b = _replace(whole, x_start_m=whole.x_start_m - vq * t1, duration_s=whole.duration_s - t1, t0_s=np.array([t1]),
                 chain_travel_m=vj * t1)
    one = fv.piece(fv.empty(1), _replace(whole, duration_s=np.array([t1 + 400 * dt])), assemble=False)
    b = _replace(b, duration_s=np.array([400 * dt]))
    two = fv.piece(fv.piece(fv.empty(1), a, assemble=False).end_state, b, assemble=False)
    m1, m2 = one.end_state[0], two.end_state[0]
    assert np.max(np.abs(m2 - m1)) <= 1e-9 * m1.max()
    restarted = fv.piece(fv.piece(fv.empty(1), a, assemble=False).end_state, _replace(b, chain_travel_m=None),
                         assemble=False)
    assert np.max(np.abs(restarted.end_state[0] - m1)) > 1e-3 * m1.max()
