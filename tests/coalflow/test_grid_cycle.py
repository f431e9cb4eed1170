"""Flight spill in the fast cycle evaluator: the coarse grid (coalflow/grid_cycle.py) against the dynamic cycle.

The reference is the dynamic cycle (:func:`scraperflow.cycle.dynamic.run_cycle`: finite volumes at the
scenario's Δx = 0.25 m, one candidate, the solver's own flight-spill steps), started from the load its
own warm-up cycle left, as the fast evaluator's periodic start. Closures: the DEM-calibrated values
(β 0.75, M* 0, δ 340 kg/m, set in CutParams) and the geometric closure with flights that carry coal
unspilled (β 0.80, M* 46.6, δ 172.9 kg/m: the former §3.5 derived defaults, M* + δ/2 = ρ_b b_p h_f,
δ = ρ_b b_p² tan θ_s/2); the scenario's own default (β 0.749, M* 0, δ 382.8 kg/m) in the single-pass test.

Measured (coarse grid, Δx_c = 1 m, against the dynamic cycle; 2 closures × 2 cycles × 3 schedules):
energy and kWh/t −3.1e-5 … −5.5e-5, production ≤ 3e-13, peak load ≤ 5.0e-4, peak power ≤ 1.3e-3
(load-following bidirectional; ≤ 1.8e-5 otherwise), maximum chain tension ≤ 2.0e-5 (a single pass at
σ = +1 from empty: 4.5e-4 at 5 m/min, 90 m/min; 1.6e-3 at 7 m/min, 60 m/min: the instantaneous peaks are
sampled on the coarse steps).
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from scraperflow.adapter import cut_params, mech_params
from scraperflow.coalflow.events_cycle import Bands
from scraperflow.coalflow.grid_cycle import GRID_DX_M, GridLoad, coarse_grid, grid_piece
from scraperflow.coalflow.transport import FlightSpill
from scraperflow.cycle import fast_builtin as fb
from scraperflow.cycle.dynamic import run_cycle
from scraperflow.cycle.fast import StageSpeeds, evaluate_stages
from scraperflow.cycle.setup import load_following_settings
from scraperflow.cycle.stages import Stage, StageKind
from scraperflow.errors import UnsupportedSettingError
from scraperflow.fast import evaluate_batch
from scraperflow.params import TransportModel
from scraperflow.scenario import case_study, scenario_from_dict

SC = case_study("flight_spill")
P = mech_params(SC)
SETTINGS = fb.cycle_settings(SC)
A_MAX = SC.cycle.chain_acceleration_m_per_s2

#: Tolerances of the coarse grid against the dynamic cycle, relative (measured maxima in the module docstring).
TOL = {"energy_j": 2e-4, "specific_energy_kwh_per_t": 2e-4, "production_t_per_h": 1e-9, "peak_load_kg_per_m": 2e-3,
       "peak_power_w": 3e-3, "max_chain_tension_n": 3e-3}


def _flight_spill_scenario(**coal):
    d = SC.model_dump()
    d["coal"].update(transport_model="flight_spill", **coal)
    return scenario_from_dict(d)


def _closure(name: str):
    if name == "calibrated":
        return replace(cut_params(SC), transport_model=TransportModel.FLIGHT_SPILL,
                       flight_spill=FlightSpill(0.75, 0.0, 340.0))
    return cut_params(_flight_spill_scenario(surcharge_speed_ratio=0.80, flight_held_load_kg_per_m=46.557,
                                             spill_transition_kg_per_m=172.886))  # M* > 0: the geometric closure


def _speeds(mode: str, vq=(5.0 / 60,)):
    vq = np.asarray(vq, dtype=float)
    one = np.ones_like(vq)
    if mode == "constant":
        return fb.TypeSpeeds.constant(vq, 60 / 60 * one, 35 / 60 * one, SETTINGS)
    if mode == "per_stage":
        return fb.TypeSpeeds(vq, 0.3 * vq, SETTINGS.cleanup_speed(vq), 35 / 60 * one, 70 / 60 * one, 45 / 60 * one,
                             50 / 60 * one)
    return fb.TypeSpeeds.load_following(vq, 0.3 * vq, SETTINGS.cleanup_speed(vq), 35 / 60 * one, 0.9 * one,
                                        35 / 60 * one)


def _fast(c, cycle: str, mode: str, sp=None, **kw):
    sp = _speeds(mode) if sp is None else sp
    stages, roles = fb.template(cycle, c.length_m, SETTINGS)
    steps = fb.load_following_steps(stages, roles, sp, c, load_following_settings(SC)) if mode == "load_following" \
        else None
    return evaluate_stages(c, P, stages, fb.stage_speeds(roles, sp, stages, A_MAX, steps), **kw)


@cache
def _dynamic(closure: str, cycle: str, mode: str, warm: bool = True):
    """The dynamic cycle of candidate 0, from the load its warm-up cycle left (``warm``) or from empty."""
    c = _closure(closure)
    sp = _speeds(mode)
    stages, roles = fb.template(cycle, c.length_m, SETTINGS)
    st = fb.stages_with_speeds(stages, roles, sp, 0)
    if mode == "load_following":
        sch = fb.load_following_chain_schedule(st, sp, c, load_following_settings(SC), 0)
    else:
        sch = fb.chain_schedule(st, roles, sp, A_MAX, 0)
    m0 = run_cycle(st, sch, c, P, None, assemble=False).final_kg_per_m if warm else None
    return run_cycle(st, sch, c, P, m0)


def _dynamic_totals(run):
    e = sum(s.energy_j for s in run.stages)
    cut = sum(s.coal_cut_kg for s in run.stages)
    t = run.stages[-1].t1_s
    return {"energy_j": e, "specific_energy_kwh_per_t": e / 3.6e6 / (cut / 1000.0),
            "production_t_per_h": cut / 1000 / (t / 3600),
            "peak_load_kg_per_m": max(s.peak_load_kg_per_m for s in run.stages),
            "peak_power_w": P.energy_factor * max(s.peak_electrical_power_w for s in run.stages),
            "max_chain_tension_n": max(s.max_chain_tension_n for s in run.stages)}


def _check_against_dynamic(closure, cycle, mode):
    fast = _fast(_closure(closure), cycle, mode)
    ref = _dynamic_totals(_dynamic(closure, cycle, mode))
    for name, tol in TOL.items():
        got = float(getattr(fast, name)[0])
        assert abs(got / ref[name] - 1.0) <= tol, f"{name}: {got:.9g} against {ref[name]:.9g}"


FAST_CASES = [("calibrated", "bidirectional", "per_stage"), ("geometric", "unidirectional", "constant"),
              ("calibrated", "unidirectional", "load_following")]
ALL_CASES = [(a, b, m) for a in ("calibrated", "geometric") for b in ("bidirectional", "unidirectional")
             for m in ("constant", "per_stage", "load_following")]


@pytest.mark.parametrize("closure,cycle,mode", FAST_CASES)
def test_coarse_grid_against_dynamic_cycle(closure, cycle, mode):
    """The coarse grid (Δx_c = 1 m) against the dynamic cycle at Δx = 0.25 m: energy, kWh/t, production,
    peak load, peak power, maximum tension."""
    _check_against_dynamic(closure, cycle, mode)


@pytest.mark.slow
@pytest.mark.parametrize("closure,cycle,mode", [c for c in ALL_CASES if c not in FAST_CASES])
def test_coarse_grid_against_dynamic_cycle_matrix(closure, cycle, mode):
    _check_against_dynamic(closure, cycle, mode)


def test_scenario_grid_is_the_dynamic_cycle():
    """At the scenario's Δx = 0.25 m the grid provider runs the dynamic cycle's own steps (knot cuts, shortened
    steps, deposit weights): stage by stage equal to round-off (measured 5e-8 in energy, 1e-13 in the peaks)."""
    c = _closure("calibrated")
    fast = _fast(c, "unidirectional", "per_stage", warmup=False, grid_dx_m=c.dx_m)
    dyn = _dynamic("calibrated", "unidirectional", "per_stage", warm=False)
    for st_f, st_d in zip(fast.stages, dyn.stages):
        assert float(st_f.energy_j[0]) == pytest.approx(st_d.energy_j, rel=1e-6), st_d.stage.name
        assert float(st_f.coal_cut_kg[0]) == pytest.approx(st_d.coal_cut_kg, rel=1e-12, abs=1e-6)
        assert float(st_f.delivered_kg[0]) == pytest.approx(st_d.delivered_kg, rel=1e-9, abs=1e-6)
        assert float(st_f.peak_load_kg_per_m[0]) == pytest.approx(st_d.peak_load_kg_per_m, rel=1e-9)
        assert float(st_f.peak_electrical_power_w[0]) == pytest.approx(st_d.peak_electrical_power_w, rel=1e-9)
        assert float(st_f.max_chain_tension_n[0]) == pytest.approx(st_d.max_chain_tension_n, rel=1e-9)


def _random_speeds(n, seed):
    rng = np.random.default_rng(seed)
    vq = rng.uniform(3, 7, n) / 60
    return fb.TypeSpeeds(vq, 0.3 * vq, SETTINGS.cleanup_speed(vq), rng.uniform(30, 50, n) / 60,
                         rng.uniform(40, 100, n) / 60, rng.uniform(40, 100, n) / 60, rng.uniform(40, 100, n) / 60)


def test_mass_balance_and_periodic_start():
    """cut = delivered + change of the stored load to 1e-12 over a cycle, per candidate; the periodic start is the
    load the cycle leaves."""
    sp = _random_speeds(5, 2)
    for cycle in ("bidirectional", "unidirectional"):
        s = _fast(_closure("calibrated"), cycle, "per_stage", sp=sp)
        resid = s.coal_cut_kg - s.delivered_kg - (s.stored_end_kg - s.stored_start_kg)
        assert np.all(np.abs(resid) <= 1e-12 * s.coal_cut_kg), resid / s.coal_cut_kg
        np.testing.assert_allclose(s.stored_end_kg, s.stored_start_kg, rtol=1e-9, atol=1e-6)
        m_web = SC.face.length_m * SC.face.web_depth_m * SC.face.mining_height_m * SC.coal.density_kg_per_m3 \
            * SC.face.recovery_rate
        np.testing.assert_allclose(s.coal_cut_kg, (2 if cycle == "bidirectional" else 1) * m_web, rtol=1e-9)


def test_batch_equals_one_candidate_at_a_time():
    """Lock-step with per-candidate Δt and durations, finished rows masked: each row is its own evaluation."""
    n = 4
    sp = _random_speeds(n, 5)
    c = _closure("geometric")
    batch = _fast(c, "unidirectional", "per_stage", sp=sp)
    for i in range(n):
        one = fb.TypeSpeeds(*(np.asarray(getattr(sp, k))[i:i + 1] for k in (
            "cut_haulage_m_per_s", "snake_haulage_m_per_s", "cleanup_haulage_m_per_s", "drum_speed_r_per_s",
            "cut_chain_m_per_s", "snake_chain_m_per_s", "cleanup_chain_m_per_s")))
        s = _fast(c, "unidirectional", "per_stage", sp=one)
        for name in ("energy_j", "peak_load_kg_per_m", "peak_power_w", "max_chain_tension_n", "delivered_kg"):
            np.testing.assert_allclose(getattr(batch, name)[i], getattr(s, name)[0], rtol=1e-12, err_msg=name)


@pytest.mark.parametrize("direction", ["against", "with"])
def test_one_stage_cycle_equals_single_pass(direction):
    """A one-stage cycle from empty is the flight-spill single pass: at the scenario's Δx the grid provider is
    the dynamic pass (:func:`scraperflow.coalflow.dynamic.dynamic_pass`) to 1e-6; the coarse grid is within
    the cycle tolerances of it, and within V8's 1e-3 in energy of the single-pass closed form
    (:func:`scraperflow.fast.evaluate_batch`, coalflow/events_spill.py; that one is itself 6.2e-4 from the
    dynamic pass at σ = +1, 7 m/min, 60 m/min)."""
    from scraperflow import cutting
    from scraperflow.coalflow.dynamic import dynamic_pass

    d = SC.model_dump()  # the scenario's own flight-spill closure
    d["shearer"]["direction"] = direction
    sc = scenario_from_dict(d)
    c, p = cut_params(sc), mech_params(sc)
    vq = np.array([5.0, 7.0]) / 60
    vj = np.array([90.0, 60.0]) / 60
    nd = np.array([40.0, 30.0]) / 60
    sigma = -1 if direction == "against" else 1
    a, b = (c.length_m, 0.0) if direction == "against" else (0.0, c.length_m)
    st = [Stage("cut", StageKind.CUT, a, b, 0.1, 0.5, 0.5, ((0.0, 1.0), (c.length_m, 1.0)))]
    coarse = evaluate_stages(c, p, st, [StageSpeeds(vq, nd, vj)], warmup=False)
    fine = evaluate_stages(c, p, st, [StageSpeeds(vq, nd, vj)], warmup=False, grid_dx_m=c.dx_m)
    for i in range(vq.size):
        rate = float(cutting.mean_cutting_rate_kg_per_s(vq[i], c.web_depth_m, c.mining_height_m, c.density_kg_per_m3,
                                                        c.recovery_rate))
        dp = dynamic_pass(c, p, sigma, vq[i], vj[i], nd[i], rate)[0].totals
        for name, tol in (("energy_j", TOL["energy_j"]), ("max_chain_tension_n", TOL["max_chain_tension_n"]),
                          ("peak_electrical_power_w", TOL["peak_power_w"])):
            ref = float(getattr(dp, name)[0])
            # 1e-14 measured at σ = +1, 4e-7 in energy at σ = −1 (not traced further)
            assert float(getattr(fine, name)[i]) == pytest.approx(ref, rel=1e-6), name
            assert abs(float(getattr(coarse, name)[i]) / ref - 1.0) <= tol, name
    ref = evaluate_batch(sc, vq, vj, nd)
    np.testing.assert_allclose(coarse.energy_j, ref.energy_j, rtol=1e-3)
    np.testing.assert_allclose(coarse.coal_cut_kg, ref.coal_cut_kg, rtol=1e-12)


def test_no_spill_is_the_exact_shift():
    """Below M* nothing spills: a C = 1 step is one cell of chain travel, the load arrives unchanged."""
    c = _closure("geometric")
    grid = coarse_grid(c)
    n, N = 2, grid.n_cells
    m0 = np.zeros((n, N))
    m0[0, 10:20] = 30.0  # < M* = 46.6 kg/m
    m0[1, 100:103] = [5.0, 40.0, 12.0]
    v_j = np.array([1.0, 0.5])
    k = 37
    res = grid_piece(c, P, GridLoad(m0, grid.dx_m, n), direction=-1, x_start_m=np.zeros(n),
                     haulage_speed_m_per_s=np.zeros(n), chain_speed_m_per_s=v_j, duration_s=k * grid.dx_m / v_j,
                     rate_per_speed_kg_per_m=0.0)
    np.testing.assert_array_equal(res.end_state.load_kg_per_m, np.roll(m0, k, axis=1))
    assert res.history.t_s.shape == (n, k + 1)
    np.testing.assert_allclose(res.history.loads.total_mass_kg[:, -1], m0.sum(axis=1) * grid.dx_m, rtol=1e-14)


def test_spill_moves_coal_back_at_the_rankine_hugoniot_speed():
    """A block above M* + δ empties from behind at the shock speed f(M_p)/M_p (§3.5 tail of a block, within 2 Δx)."""
    c = _closure("calibrated")  # β 0.75, M* 0, δ 340
    grid = coarse_grid(c)
    N = grid.n_cells
    m0 = np.zeros((1, N))
    m0[0, 20:120] = 600.0
    clo = c.flight_spill
    t = 150.0
    res = grid_piece(c, P, GridLoad(m0, grid.dx_m, 1), direction=-1, x_start_m=np.zeros(1),
                     haulage_speed_m_per_s=np.zeros(1), chain_speed_m_per_s=np.ones(1), duration_s=np.array([t]),
                     rate_per_speed_kg_per_m=0.0)
    m = res.end_state.load_kg_per_m[0]
    x = grid.centres_m
    s_shock = float(clo.flux(600.0, 1.0)) / 600.0  # 0.75 + 0.25·170/600 = 0.821 m/s
    x_shock = 20.0 + s_shock * t
    half = x[(m > 300.0)][0]  # first cell above half the plateau
    assert abs(half - x_shock) <= 2.0 * grid.dx_m, (half, x_shock)
    assert np.all(m >= 0.0)


def test_refused_and_checked_by_name():
    c = _closure("calibrated")
    stages, roles = fb.template("unidirectional", c.length_m, SETTINGS)
    sps = fb.stage_speeds(roles, _speeds("per_stage"))
    with pytest.raises(UnsupportedSettingError, match="loss_coefficient_per_m"):
        evaluate_stages(replace(c, loss_per_m=1e-4), P, stages, sps)
    with pytest.raises(UnsupportedSettingError, match="shearer.pulsation"):
        evaluate_stages(replace(c, pulsation=True), P, stages, sps)
    with pytest.raises(ValueError, match="grid_dx_m"):
        evaluate_stages(cut_params(case_study("constant_ratio")), P, stages, sps, grid_dx_m=1.0)
    with pytest.raises(TypeError, match="GridLoad"):
        evaluate_stages(c, P, stages, sps, warmup=False, initial=Bands.empty(1))
    assert GRID_DX_M == 1.0 and coarse_grid(c).n_cells == 340
