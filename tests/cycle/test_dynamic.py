"""The dynamic cycle driver: pieces, carry-over, idle stages, periodic state, refusals (docs/model.md §14)."""

from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import quad

from scraperflow.adapter import cut_params, mech_params
from scraperflow.coalflow.grid import Grid
from scraperflow.coalflow.path import PathPiece, drive_pieces, run_piece
from scraperflow.coalflow.source import DrumSource
from scraperflow.coalflow.transport import FlightSpill
from scraperflow.coalflow.path import row_path_pieces
from scraperflow.cycle.dynamic import run_cycle
from scraperflow.cycle.evaluate import _last_direction, schedule_speeds, stage_pieces
from scraperflow.cycle.stages import stage_start_times_s
from scraperflow.cycle.run import simulate_cycle
from scraperflow.cycle.setup import cycle_schedule, cycle_stages
from scraperflow.cycle.stages import StageKind
from scraperflow.errors import UnsupportedSettingError
from scraperflow.params import TransportModel
from scraperflow.scenario import case_study, scenario_from_dict


def short(**over):
    """A 120 m face (fast) with the case-study defaults otherwise."""
    d = case_study().model_dump()
    d["face"].update(length_m=120.0, snake_length_m=20.0)
    for sec, vals in over.items():
        d[sec].update(vals)
    return scenario_from_dict(d)


# ---------------------------------------------------------------------------- source and path
def test_linear_rate_factor_mass_is_exact():
    src = DrumSource(start_m=50, velocity_m_per_s=-0.1, rate_kg_per_s=100.0, width_m=1.8, t_end_s=500.0,
                     rate_factor_start=0.2, rate_factor_slope_per_s=0.0016)
    t0, t1 = np.array([0.0, 13.7, 499.0]), np.array([3.2, 250.0, 600.0])
    want = [quad(lambda t: float(src.rate_kg_per_s_at(t)), a, min(b, 500.0))[0] for a, b in zip(t0, t1)]
    np.testing.assert_allclose(src.mass_kg(t0, t1), want, rtol=1e-12)
    pul = replace(src, pulsation_amplitude=0.6, pulsation_frequency_hz=1.75, pulsation_phase_rad=0.3)
    want = [quad(lambda t: float(pul.rate_kg_per_s_at(t)), a, min(b, 500.0), limit=400)[0] for a, b in zip(t0, t1)]
    np.testing.assert_allclose(pul.mass_kg(t0, t1), want, rtol=1e-9)
    with pytest.raises(ValueError, match="rate factor"):
        DrumSource(start_m=0, velocity_m_per_s=0.1, rate_kg_per_s=1.0, width_m=1.8, t_end_s=10.0,
                   rate_factor_start=0.5, rate_factor_slope_per_s=-0.1)


def test_default_source_is_unchanged():
    a = DrumSource(start_m=0, velocity_m_per_s=0.1, rate_kg_per_s=7.0, width_m=1.8, t_end_s=10.0)
    assert float(a.mass_kg(1.0, 4.0)) == 21.0


def test_split_pieces_equal_one_piece_when_split_on_steps():
    s = short()
    c = cut_params(s)
    grid = Grid.uniform(c.length_m, c.dx_m)
    v_j = 0.7
    dt = c.dx_m / v_j
    whole = PathPiece(0.0, 400 * dt, 110.0, -0.1, v_j, -1)
    parts = [PathPiece(a * dt, b * dt, 110.0 - 0.1 * a * dt, -0.1, v_j, -1) for a, b in ((0, 123), (123, 400))]
    m1, _ = drive_pieces([whole], c, grid)
    m2, _ = drive_pieces(parts, c, grid)
    np.testing.assert_allclose(m2, m1, rtol=0, atol=1e-10 * m1.max())


def test_flight_spill_runs_where_the_solver_takes_a_closure_and_is_refused_by_name_otherwise():
    from scraperflow.coalflow.path import SOLVER_TAKES_CLOSURE

    c = replace(cut_params(short()), transport_model=TransportModel.FLIGHT_SPILL,
                flight_spill=FlightSpill(0.8, 100.0, 40.0))
    grid = Grid.uniform(c.length_m, c.dx_m)
    piece = PathPiece(0, 300, 100, -0.1, 0.7, -1)
    if not SOLVER_TAKES_CLOSURE:
        with pytest.raises(UnsupportedSettingError, match="coal.transport_model"):
            run_piece(piece, c, grid, np.zeros(grid.n_cells))
        return
    spill = run_piece(piece, c, grid, np.zeros(grid.n_cells))
    ratio = run_piece(piece, replace(c, transport_model=TransportModel.CONSTANT_RATIO, flight_spill=None), grid,
                      np.zeros(grid.n_cells))
    assert spill.inflow_kg[-1] == pytest.approx(ratio.inflow_kg[-1], rel=1e-12)
    assert np.max(np.abs(spill.mass_balance_residual_kg)) <= 1e-12 * spill.inflow_kg[-1]
    assert spill.peak_load_kg_per_m > ratio.peak_load_kg_per_m  # the surcharge slides back: more load


# ---------------------------------------------------------------------------- pieces of a cycle
def _cycle_pieces(st, sc):
    """The one cutter: stage pieces of constant v_j, then the finite volumes' cut at the web knots."""
    t_st = stage_start_times_s(st)
    out = []
    for k, (stage, sp, sig) in enumerate(zip(st, schedule_speeds(st, sc), _last_direction(st))):
        for pc in stage_pieces(stage, sp, sig, np.full(1, t_st[k]), 1):
            out += [(k, q) for q in row_path_pieces(pc, 0)]
    return out


def test_cycle_pieces_split_at_stages_knots_and_schedule():
    s = short()
    st = cycle_stages(s, "bidirectional")
    sc = cycle_schedule(s, st, "load-following")
    pcs = _cycle_pieces(st, sc)
    for (_, a), (_, b) in zip(pcs[:-1], pcs[1:]):
        assert b.t0_s == pytest.approx(a.t1_s, abs=1e-9)
    # the chain speed is constant on each piece: every schedule breakpoint is a piece boundary
    starts = {round(p.t0_s, 6) for _, p in pcs} | {round(pcs[-1][1].t1_s, 6)}
    assert all(round(x, 6) in starts for x in sc.breakpoints_s)
    # every web knot the shearer passes is a piece boundary: ω is linear within a piece
    for k, p in pcs:
        stage = st[k]
        if stage.kind is not StageKind.IDLE:
            lo, hi = sorted((p.x0_m, p.x0_m + p.velocity_m_per_s * p.duration_s))
            assert not any(lo + 1e-6 < x < hi - 1e-6 for x, _ in stage.web_knots)
    # idle pieces keep σ of the last motion, so the snake bend stays where it was
    for k, p in pcs:
        stage = st[k]
        if stage.kind is StageKind.IDLE:
            prev = [x for x in st[:k] if x.kind is not StageKind.IDLE]
            assert p.velocity_m_per_s == 0.0 and p.web_fraction_start == 0.0
            assert p.direction == prev[-1].direction


def test_idle_stage_loads_nothing_and_costs_running_energy():
    s = short(cycle={"reversal_time_s": 300.0})
    r = simulate_cycle(s, "unidirectional", from_empty=True)
    for x in r.stages:
        if x.stage.kind is StageKind.IDLE:
            assert x.coal_cut_kg == 0.0
            assert x.energy_j > 0 and x.no_load_energy_j > 0
            assert x.energy_j >= x.no_load_energy_j * (1 - 1e-12)  # carried coal on top of the empty chain
            assert x.stored_end_kg <= x.stored_start_kg + 1e-9  # only delivering


def test_periodic_state_after_one_warm_up():
    s = short(cycle={"kind": "custom", "stages": [{"kind": "cut", "from_m": 120.0, "to_m": 0.0},
                                                   {"kind": "idle", "duration_s": 30.0},
                                                   {"kind": "cleanup", "from_m": 0.0, "to_m": 120.0}]})
    empty = simulate_cycle(s, from_empty=True)
    per = simulate_cycle(s)
    assert empty.warmup_cycles == 0 and np.isnan(empty.periodic_residual_rel)
    assert empty.stages[0].stored_start_kg == 0.0
    assert per.warmup_cycles == 1 and per.periodic_residual_rel <= 1e-12
    np.testing.assert_array_equal(per.initial_kg_per_m, empty.final_kg_per_m)
    assert per.stages[0].stored_start_kg == 0.0  # the return run empties this conveyor: periodic = from empty
    assert per.energy_j == pytest.approx(empty.energy_j, rel=1e-12)


def test_periodic_state_with_coal_carried_over_costs_more():
    s = short(cycle={"kind": "custom", "stages": [{"kind": "cut", "from_m": 120.0, "to_m": 0.0}]})
    empty = simulate_cycle(s, from_empty=True)
    per = simulate_cycle(s)
    assert per.stages[0].stored_start_kg > 10e3
    assert per.energy_j > empty.energy_j * 1.01
    assert abs(per.mass_balance_residual_rel) < 1e-12


@pytest.mark.parametrize("key,value,field", [("numerics", {"clearance": True}, "numerics.clearance"),
                                              ("shearer", {"direction": "both"}, "shearer.direction")])
def test_settings_a_cycle_cannot_honour_are_refused(key, value, field):
    with pytest.raises(UnsupportedSettingError, match=field):
        simulate_cycle(short(**{key: value}), "unidirectional")


def test_stage_results_carry_every_check():
    r = simulate_cycle(short(), "bidirectional", from_empty=True)
    names = {"g_cap", "g_pow", "g_ten", "g_drum"}
    for x in r.stages:
        assert set(x.constraints.as_dict()) == names
    g, stage, value = r.binding()
    assert g == "g_cap" and stage == "cut to head"  # cutting with the chain at 40 m/min
    assert value == pytest.approx(max(x.constraints.g_cap for x in r.stages))
    summary = r.summary()
    assert summary["production_t_per_h"] == pytest.approx(summary["coal_cut_t"] / (summary["cycle_time_s"] / 3600))
    assert 0 < summary["no_load_share"] < 1


def test_run_cycle_without_assembly_gives_the_same_coal():
    s = short()
    st = cycle_stages(s, "bidirectional")
    sc = cycle_schedule(s, st)
    a = run_cycle(st, sc, cut_params(s), mech_params(s), assemble=False)
    b = run_cycle(st, sc, cut_params(s), mech_params(s))
    np.testing.assert_array_equal(a.final_kg_per_m, b.final_kg_per_m)
    assert a.series is None and b.series is not None


def test_zero_reversal_time_leaves_the_idle_stages_out():
    st = cycle_stages(short(cycle={"reversal_time_s": 0.0}), "bidirectional")
    assert all(x.kind is not StageKind.IDLE for x in st)
    assert all(x.duration_s > 0 for x in st)


def test_pulsation_phase_runs_on_across_pieces_and_the_cycle_conserves_mass():
    s = short(shearer={"pulsation": True}, numerics={"grid_dx_m": 0.04})
    c = cut_params(s)
    assert c.pulsation
    grid = Grid.uniform(c.length_m, c.dx_m)
    v_j = 0.7
    dt = c.dx_m / v_j
    n = 35 / 60
    whole = PathPiece(0.0, 900 * dt, 110.0, -0.1, v_j, -1, drum_speed_r_per_s=n)
    parts = [PathPiece(a * dt, b * dt, 110.0 - 0.1 * a * dt, -0.1, v_j, -1, drum_speed_r_per_s=n)
             for a, b in ((0, 377), (377, 900))]
    m1, f1 = drive_pieces([whole], c, grid, pulsation=True)
    m2, f2 = drive_pieces(parts, c, grid, pulsation=True)
    m_flat, _ = drive_pieces([whole], c, grid)
    assert np.max(np.abs(m1 - m_flat)) > 1e-3 * m1.max()  # the pulsation is really on
    np.testing.assert_allclose(m2, m1, rtol=0, atol=1e-9 * m1.max())
    r = simulate_cycle(replace_face(s, 60.0), "unidirectional", from_empty=True)
    assert abs(r.mass_balance_residual_rel) <= 1e-12


def replace_face(s, length_m):
    d = s.model_dump()
    d["face"].update(length_m=length_m, snake_length_m=10.0)
    return scenario_from_dict(d)


def test_a_cycle_shorter_than_the_clearing_time_needs_several_warm_ups():
    # 60 s of cutting at the tail, then the shearer is back: coal stays on the 120 m conveyor ~180 s,
    # so the state repeats only after a few cycles
    s = short(cycle={"kind": "custom", "stages": [{"kind": "cut", "from_m": 0.0, "to_m": 6.0},
                                                   {"kind": "cleanup", "from_m": 6.0, "to_m": 0.0,
                                                    "haulage_speed_m_per_min": 30.0}]})
    r = simulate_cycle(s)
    assert r.warmup_cycles >= 3
    assert r.periodic_residual_rel <= 1e-9
    assert r.delivered_kg == pytest.approx(r.coal_cut_kg, rel=1e-9)  # periodic: what comes in goes out
    one = simulate_cycle(s, max_warmups=1)
    assert one.warmup_cycles == 1 and one.periodic_residual_rel > 1e-3  # reported, not hidden
