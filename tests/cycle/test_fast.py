"""Fast cycle evaluator (cycle/fast.py, front tracking: coalflow/front_tracking.py) against the single pass and the finite volumes."""

from __future__ import annotations

import numpy as np
import pytest

from scraperflow.adapter import cut_params, mech_params
from scraperflow.coalflow.front_tracking import FrontLoad
from scraperflow.cycle.evaluate import StageSpeeds, evaluate_stages
from scraperflow.cycle.fast_builtin import (
    TypeSpeeds,
    cycle_settings,
    evaluate_cycle_batch,
    stage_speeds,
    template,
)
from scraperflow.cycle.stages import Stage, StageKind
from scraperflow.errors import UnsupportedSettingError
from scraperflow.model import evaluate_batch
from scraperflow.scenario import case_study, scenario_from_dict

L = 340.0


def _scenario(**sections):
    d = case_study("constant_ratio").model_dump()
    for sec, kv in sections.items():
        d[sec].update(kv)
    return scenario_from_dict(d)


def _cp(sc):
    return cut_params(sc), mech_params(sc)


def _speeds(vq, n, vj, pieces=None):
    a = lambda v: np.atleast_1d(np.asarray(v, dtype=float))
    return StageSpeeds(a(vq), a(n), a(vj), pieces)


FULL = ((0.0, 1.0), (L, 1.0))


@pytest.mark.parametrize("direction", ["against", "with"])
@pytest.mark.parametrize("spacing", [0.0, 12.0])
def test_one_stage_cycle_equals_single_pass(direction, spacing):
    """V23 (fast part): a one-stage cycle from empty is the single pass of evaluate_batch.

    One path model: the pass is a one-piece path from an empty conveyor on the same provider, so
    the two agree to round-off (1e-10) in energy, peak power and tension."""
    sc = _scenario(shearer={"direction": direction, "drum_spacing_m": spacing})
    c, p = _cp(sc)
    rng = np.random.default_rng(3)
    vq = rng.uniform(2, 7, 6) / 60
    vj = rng.uniform(30, 100, 6) / 60
    nd = rng.uniform(30, 50, 6) / 60
    a, b = (L, 0.0) if direction == "against" else (0.0, L)
    st = [Stage("cut", StageKind.CUT, a, b, 0.1, 0.5, 0.5, FULL)]
    cyc = evaluate_stages(c, p, st, [_speeds(vq, nd, vj)], warmup=False)
    ref = evaluate_batch(sc, vq, vj, nd)
    np.testing.assert_allclose(cyc.energy_j, ref.energy_j, rtol=1e-10)
    np.testing.assert_allclose(cyc.peak_electrical_power_w, ref.peak_electrical_power_w, rtol=1e-10)
    np.testing.assert_allclose(cyc.max_chain_tension_n, ref.max_chain_tension_n, rtol=1e-10)
    np.testing.assert_allclose(cyc.coal_cut_kg, ref.coal_cut_kg, rtol=1e-12)


def _path_case():
    """Stages with carried load, reversals, idle and a chain-speed change, ending mid-face."""
    stages = [
        Stage("cut to 150", StageKind.CUT, L, 150.0, 0.1, 0.5, 0.7, FULL),
        Stage("reverse", StageKind.IDLE, 150.0, 150.0, 0.0, 0.5, 0.9, (), 90.0),
        Stage("cut to 300", StageKind.CUT, 150.0, 300.0, 0.08, 0.5, 1.3, FULL),
        Stage("cleanup to 200", StageKind.CLEANUP, 300.0, 200.0, 0.15, 0.5, 0.6, ()),
        Stage("cut to 60", StageKind.CUT, 200.0, 60.0, 0.07, 0.5, 0.55, FULL),
    ]
    speeds = [_speeds(s.haulage_speed_m_per_s or 1.0, 0.5, s.chain_speed_m_per_s) for s in stages]
    pieces = [(s.start_m, (s.end_m - s.start_m) / s.duration_s if s.kind is not StageKind.IDLE else 0.0,
               s.chain_speed_m_per_s, s.duration_s, d, (lambda x: 1.0) if s.web_knots and s.kind is StageKind.CUT else None)
              for s, d in zip(stages, (-1, -1, 1, -1, -1))]
    return stages, speeds, pieces


def test_against_finite_volumes_with_carry_over(reference):
    """V24 (fast part): constant-speed pieces with the load carried over, against the finite volumes."""
    sc = case_study("constant_ratio")
    c, p = _cp(sc)
    stages, speeds, pieces = _path_case()
    fast = evaluate_stages(c, p, stages, speeds, warmup=False)
    ref = reference(c, p, pieces)
    for st, e_ref in zip(fast.stages, ref.piece_energy_j):
        assert st.energy_j[0] == pytest.approx(e_ref, rel=1e-3)
    assert fast.energy_j[0] == pytest.approx(ref.energy_j, rel=1e-3)
    # the finite volumes' shortened last steps (C < 1) diffuse the load a little at every piece end
    assert fast.stored_end_kg[0] == pytest.approx(ref.final_kg, rel=1e-4)
    assert fast.delivered_kg[0] == pytest.approx(ref.delivered_kg, rel=1e-4)
    assert fast.coal_cut_kg[0] == pytest.approx(ref.cut_kg, rel=1e-12)


def test_snake_wedge_against_finite_volumes(reference):
    """The web wedge (ω ramping 0 → 1 over the snake) and its triangle, sloped levels carried over."""
    sc = case_study("constant_ratio")
    c, p = _cp(sc)
    b = 50.0
    stages = [Stage("snake", StageKind.SNAKE, L, L - b, 0.03, 0.5, 0.7, ((L, 0.0), (L - b, 1.0))),
              Stage("reverse", StageKind.IDLE, L - b, L - b, 0.0, 0.5, 0.7, (), 60.0),
              Stage("wedge", StageKind.CLEANUP, L - b, L, 0.03, 0.5, 0.7, ((L, 1.0), (L - b, 0.0)))]
    speeds = [_speeds(0.03, 0.5, 0.7), _speeds(1.0, 0.5, 0.7), _speeds(0.03, 0.5, 0.7)]
    fast = evaluate_stages(c, p, stages, speeds, warmup=False)
    om1 = lambda x: (L - x) / b
    om2 = lambda x: 1.0 - (L - x) / b
    ref = reference(c, p, [(L, -0.03, 0.7, b / 0.03, -1, om1), (L - b, 0.0, 0.7, 60.0, -1, None),
                           (L - b, 0.03, 0.7, b / 0.03, 1, om2)], omega_step_m=0.25)
    assert fast.energy_j[0] == pytest.approx(ref.energy_j, rel=1e-3)
    # the stepped ω of the reference cuts the same coal to O(step²)
    assert fast.coal_cut_kg[0] == pytest.approx(ref.cut_kg, rel=1e-4)


def test_mass_balance_over_a_cycle():
    """V23 (fast): cut + stored at the start = delivered + stored at the end, to round-off."""
    c, p = _cp(case_study("constant_ratio"))
    stages, speeds, _ = _path_case()
    init = FrontLoad(np.array([[20.0, 60.0, 100.0, 180.0]]), np.array([[0.0, 400.0, 0.0, 250.0, 0.0]]),
                     np.array([4]), c.length_m)
    out = evaluate_stages(c, p, stages, speeds, warmup=False, initial=init)
    lhs = out.coal_cut_kg + out.stored_start_kg
    rhs = out.delivered_kg + out.stored_end_kg
    assert out.stored_start_kg[0] == pytest.approx(400 * 40 + 250 * 80)
    np.testing.assert_allclose(lhs, rhs, rtol=1e-12)
    assert out.stored_end_kg[0] > 1e4  # the case ends with coal on the conveyor


def test_periodic_start_is_the_cycle_end():
    """The measured cycle starts from the load the previous identical cycle left."""
    c, p = _cp(case_study("constant_ratio"))
    stages, speeds, _ = _path_case()
    per = evaluate_stages(c, p, stages, speeds, warmup=True)
    assert per.stored_start_kg[0] > 1e4
    assert per.stored_end_kg[0] == pytest.approx(per.stored_start_kg[0], rel=1e-9)
    np.testing.assert_allclose(per.delivered_kg, per.coal_cut_kg, rtol=1e-12)
    cold = evaluate_stages(c, p, stages, speeds, warmup=False)
    assert abs(per.energy_j[0] / cold.energy_j[0] - 1) > 1e-4  # the start load matters


def test_piecewise_constant_chain_speed_is_exact():
    """Splitting a stage into chain-speed pieces of equal speed changes nothing (exact carry-over):
    the load to round-off; the energy to the quadrature of the resistance between nodes (nodes at
    every event and every 5 m of shearer travel, restarted at each piece: 2e-7 measured)."""
    c, p = _cp(case_study("constant_ratio"))
    st = [Stage("cut", StageKind.CUT, L, 0.0, 0.1, 0.5, 0.7, FULL)]
    T = L / 0.1
    one = evaluate_stages(c, p, st, [_speeds(0.1, 0.5, 0.7)], warmup=False)
    cuts = (0.0, 317.3, 1200.0, 2500.5, T)
    split = evaluate_stages(c, p, st, [_speeds(0.1, 0.5, 0.7, tuple((a, b, 0.7) for a, b in zip(cuts[:-1], cuts[1:])))],
                            warmup=False)
    assert split.energy_j[0] == pytest.approx(one.energy_j[0], rel=1e-6)
    assert split.stored_end_kg[0] == pytest.approx(one.stored_end_kg[0], rel=1e-12)
    assert split.delivered_kg[0] == pytest.approx(one.delivered_kg[0], rel=1e-12)
    assert split.peak_load_kg_per_m[0] == pytest.approx(one.peak_load_kg_per_m[0], rel=1e-12)


def test_chain_speed_schedule_against_finite_volumes(reference):
    """V24: a piecewise-constant v_j(t) within a stage (a step up, then a short ramp of pieces)."""
    c, p = _cp(case_study("constant_ratio"))
    st = [Stage("cut", StageKind.CUT, L, 0.0, 0.1, 0.5, 0.7, FULL)]
    sched = [(0.0, 1000.0, 0.6)] + [(1000.0 + 20 * i, 1020.0 + 20 * i, 0.6 + 0.05 * (i + 1)) for i in range(8)] + \
            [(1160.0, 3400.0, 1.0)]
    fast = evaluate_stages(c, p, st, [_speeds(0.1, 0.5, 0.6, tuple(sched))], warmup=False)
    ref = reference(c, p, [(L - 0.1 * a, -0.1, v, b - a, -1, lambda x: 1.0) for a, b, v in sched])
    assert fast.energy_j[0] == pytest.approx(ref.energy_j, rel=1e-3)
    assert fast.stored_end_kg[0] == pytest.approx(ref.final_kg, rel=1e-4)


def test_builtin_cycles_balance_and_production():
    sc = case_study("constant_ratio")
    sp = TypeSpeeds.constant(0.1, 40 / 60, 35 / 60, cycle_settings(sc))
    bi, stages, roles = evaluate_cycle_batch(sc, "bidirectional", sp)
    uni, _, _ = evaluate_cycle_batch(sc, "unidirectional", sp)
    m_web = 1257896.64  # kg per web (V7)
    assert bi.coal_cut_kg[0] == pytest.approx(2 * m_web, rel=1e-9)
    assert uni.coal_cut_kg[0] == pytest.approx(m_web, rel=1e-9)
    for cyc in (bi, uni):
        np.testing.assert_allclose(cyc.coal_cut_kg + cyc.stored_start_kg, cyc.delivered_kg + cyc.stored_end_kg,
                                   rtol=1e-12)
        assert cyc.production_t_per_h[0] == pytest.approx(cyc.coal_cut_kg[0] / 1e3 / (cyc.cycle_time_s[0] / 3600))
    assert roles.count("cut") == 2 and roles.count("snake") == 4
    assert 0.3 < bi.specific_energy_kwh_per_t[0] < 1.5


@pytest.mark.parametrize("section,key,value", [("coal", "loss_coefficient_per_m", 1e-4),
                                                ("shearer", "pulsation", True)])
def test_refuses_by_name(section, key, value):
    sc = _scenario(**{section: {key: value}})
    sp = TypeSpeeds.constant(0.1, 40 / 60, 35 / 60, cycle_settings(sc))
    with pytest.raises(UnsupportedSettingError, match=key):
        evaluate_cycle_batch(sc, "bidirectional", sp)


def test_plate_height_is_honoured_and_matches_the_finite_volumes():
    """The paper's plate height (h = h_plate where M > 0) runs on front tracking: it changes the cycle
    energy by far more than V24's 0.1 %, and the finite-volume provider agrees within it."""
    from scraperflow.coalflow.dynamic import FiniteVolumes

    sc = _scenario(resistance={"lateral_height_mode": "plate"})
    bed = _scenario()
    sp = TypeSpeeds.constant(0.1, 40 / 60, 35 / 60, cycle_settings(sc))
    plate, stages, roles = evaluate_cycle_batch(sc, "bidirectional", sp)
    base, _, _ = evaluate_cycle_batch(bed, "bidirectional", sp)
    assert abs(plate.energy_j[0] / base.energy_j[0] - 1) > 1e-2
    c, p = cut_params(sc), mech_params(sc)
    fv = evaluate_stages(c, p, stages, stage_speeds(roles, sp), provider=FiniteVolumes(c, p))
    assert fv.energy_j[0] == pytest.approx(plate.energy_j[0], rel=1e-3)
    assert fv.max_chain_tension_n[0] == pytest.approx(plate.max_chain_tension_n[0], rel=1e-3)


def test_linear_flight_spill_is_the_constant_ratio():
    """Flight spill is let through (it used to be refused): a linear closure (M* = δ = 0, β = ξ) runs the
    closed form with ξ = β and gives the constant-ratio cycle exactly; the nonlinear closure runs on the
    coarse grid (tests/coalflow/test_grid_cycle.py)."""
    from dataclasses import replace

    from scraperflow.coalflow.transport import FlightSpill
    from scraperflow.params import TransportModel

    sc = case_study("constant_ratio")
    c, p = _cp(sc)
    c9 = replace(c, coal_velocity_ratio=0.9)
    cs = replace(c, transport_model=TransportModel.FLIGHT_SPILL, flight_spill=FlightSpill.constant_ratio(0.9))
    stages, _ = template("bidirectional", L, cycle_settings(sc))
    a = evaluate_stages(c9, p, stages[:1], [_speeds(0.1, 0.5, 0.7)])
    b = evaluate_stages(cs, p, stages[:1], [_speeds(0.1, 0.5, 0.7)])
    for name in ("energy_j", "peak_electrical_power_w", "max_chain_tension_n", "peak_load_kg_per_m", "delivered_kg"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.mark.parametrize("cycle", ["bidirectional", "unidirectional"])
def test_breakpoint_schedule_batch_equals_one_candidate_schedule(cycle):
    """The per-candidate chain steps of the batch equal evaluate_schedule on schedule.breakpoint_schedule."""
    from scraperflow.cycle.evaluate import evaluate_schedule
    from scraperflow.cycle.fast_builtin import chain_schedule, stages_with_speeds

    sc = case_study("constant_ratio")
    c, p = _cp(sc)
    rng = np.random.default_rng(11)
    n = 5
    vq = rng.uniform(3, 7, n) / 60
    vj0, vj1 = rng.uniform(40, 100, n) / 60, rng.uniform(40, 100, n) / 60
    vj1[0] = vj0[0]  # no change: zero-length ramp pieces
    f = rng.uniform(0, 1, n)
    f[1] = 0.0
    f[2], vj0[2], vj1[2] = 0.9995, 40 / 60, 100 / 60  # the stage ends before the ramp does: a zero-length last step
    settings = cycle_settings(sc)
    sp = TypeSpeeds(vq, 0.3 * vq, settings.cleanup_speed(vq), np.full(n, 35 / 60), vj0, rng.uniform(40, 100, n) / 60,
                    rng.uniform(40, 100, n) / 60, vj1, f)
    batch, stages, roles = evaluate_cycle_batch(sc, cycle, sp)
    a_max = sc.cycle.chain_acceleration_m_per_s2
    for i in range(n):
        st = stages_with_speeds(stages, roles, sp, i)
        one = evaluate_schedule(c, p, st, chain_schedule(st, roles, sp, a_max, i))
        for name in ("energy_j", "no_load_energy_j", "peak_electrical_power_w", "peak_load_kg_per_m",
                     "max_chain_tension_n", "production_t_per_h", "delivered_kg"):
            np.testing.assert_allclose(getattr(batch, name)[i], getattr(one, name)[0], rtol=1e-12, err_msg=name)
    # equal speeds before and after the breakpoint: the per-stage cycle
    same = TypeSpeeds(*(getattr(sp, k) for k in ("cut_haulage_m_per_s", "snake_haulage_m_per_s",
                                                 "cleanup_haulage_m_per_s", "drum_speed_r_per_s", "cut_chain_m_per_s",
                                                 "snake_chain_m_per_s", "cleanup_chain_m_per_s")), vj0, f)
    plain = TypeSpeeds(*(getattr(sp, k) for k in ("cut_haulage_m_per_s", "snake_haulage_m_per_s",
                                                  "cleanup_haulage_m_per_s", "drum_speed_r_per_s", "cut_chain_m_per_s",
                                                  "snake_chain_m_per_s", "cleanup_chain_m_per_s")))
    a, b = evaluate_cycle_batch(sc, cycle, same)[0], evaluate_cycle_batch(sc, cycle, plain)[0]
    # 1e-9, not 1e-12: a piece switches to composite Simpson when any row has sloped levels, so rows of
    # differently split batches may be integrated by different (both exact-to-the-cap) rules; 4e-10 measured
    np.testing.assert_allclose(a.energy_j, b.energy_j, rtol=1e-9)
    np.testing.assert_allclose(a.peak_load_kg_per_m, b.peak_load_kg_per_m, rtol=1e-14)


def test_breakpoint_schedule_fast_against_dynamic_cycle():
    """V24 for the breakpoint schedule: closed form against the finite volumes, one candidate, to 1e-4."""
    from scraperflow.cycle.dynamic import run_cycle
    from scraperflow.cycle.evaluate import evaluate_schedule
    from scraperflow.cycle.fast_builtin import chain_schedule, stages_with_speeds

    sc = case_study("constant_ratio")
    c, p = _cp(sc)
    settings = cycle_settings(sc)
    vq = np.array([5.0 / 60])
    sp = TypeSpeeds(vq, 0.3 * vq, settings.cleanup_speed(vq), np.array([35 / 60]), np.array([90 / 60]),
                    np.array([40 / 60]), np.array([50 / 60]), np.array([60 / 60]), np.array([0.4]))
    stages, roles = template("bidirectional", c.length_m, settings)
    st = stages_with_speeds(stages, roles, sp, 0)
    sch = chain_schedule(st, roles, sp, sc.cycle.chain_acceleration_m_per_s2, 0)
    fast = evaluate_schedule(c, p, st, sch, warmup=False)
    dyn = run_cycle(st, sch, c, p, None)
    e_dyn = sum(s.energy_j for s in dyn.stages)
    assert abs(float(fast.energy_j[0]) / e_dyn - 1.0) <= 1e-4


def test_g_cap_is_the_peak_load_in_both_cycle_evaluators():
    """One g_cap: the stage's peak load (max over x and t of M, carried coal included) over q_max, in the fast
    cycle and in the dynamic cycle (``scraperflow cycle``). Pinned where carried-over coal lifts the peak above
    the stage's steady load: the reversal after the cut still carries it; the snake back into the face
    meets the load the cut left."""
    from scraperflow.cycle import fast_builtin as fb
    from scraperflow.cycle.dynamic import run_cycle

    sc = case_study()
    c, p = _cp(sc)
    settings = fb.cycle_settings(sc)
    sp = fb.TypeSpeeds.constant(np.array([6.0 / 60]), np.array([40.0 / 60]), np.array([35.0 / 60]), settings)
    stages, roles = fb.template("bidirectional", c.length_m, settings)
    fast = evaluate_stages(c, p, stages, fb.stage_speeds(roles, sp, stages))
    q_max = p.trough_capacity_kg_per_m
    lifted = [s for s in fast.stages if float(s.peak_load_kg_per_m[0]) > 1.05 * float(s.steady_load_kg_per_m[0])]
    assert lifted, "no stage where carried-over coal lifts the peak above the steady load"
    for s in fast.stages:
        assert float(s.constraints.g_cap[0]) == pytest.approx(float(s.peak_load_kg_per_m[0]) / q_max - 1.0, rel=1e-12)
    st = fb.stages_with_speeds(stages, roles, sp, 0)
    sch = fb.chain_schedule(st, roles, sp, sc.cycle.chain_acceleration_m_per_s2, 0)
    m0 = run_cycle(st, sch, c, p, None, assemble=False).final_kg_per_m
    dyn = run_cycle(st, sch, c, p, m0)
    for s_d in dyn.stages:
        assert s_d.constraints.g_cap == pytest.approx(s_d.peak_load_kg_per_m / q_max - 1.0, rel=1e-12)
    # the cycle's check (the worst stage, here the cut toward the head): the two evaluators agree
    g_dyn = max(s.constraints.g_cap for s in dyn.stages)
    assert float(fast.constraints.g_cap[0]) == pytest.approx(g_dyn, abs=2e-3)


def test_a_zero_length_chain_step_adds_nothing_to_the_peaks():
    """DirectionTotals.chain with durations: a zero-length step (the padding of per-candidate schedules) has one
    node, the previous step's end at another chain speed; it adds no energy and must not set a peak."""
    sc = _scenario()
    c, p = _cp(sc)
    st = [Stage("cut", StageKind.CUT, L, 0.0, 0.1, 0.5, 0.5, FULL)]
    T = L / 0.1
    base = StageSpeeds(np.array([0.1]), np.array([0.5]), np.array([0.6]),
                       chain_steps=(np.array([[T / 2, T / 2]]), np.array([[0.6, 0.6]])))
    padded = StageSpeeds(np.array([0.1]), np.array([0.5]), np.array([0.6]),
                         chain_steps=(np.array([[T / 2, 0.0, T / 2]]), np.array([[0.6, 1.6, 0.6]])))
    a = evaluate_stages(c, p, st, [base], warmup=False)
    b = evaluate_stages(c, p, st, [padded], warmup=False)
    for name in ("energy_j", "peak_electrical_power_w", "max_chain_tension_n"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=1e-12, err_msg=name)
