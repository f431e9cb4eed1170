"""Chain-speed schedules: constant, per-stage, load-following with the ramp limit (docs/model.md §14)."""

from dataclasses import replace

import numpy as np
import pytest

from scraperflow.adapter import cut_params, mech_params
from scraperflow.coalflow.transport import FlightSpill
from scraperflow.cutting import mean_cutting_rate_kg_per_s
from scraperflow.cycle.schedule import (
    ChainSchedule,
    ChainSpeedPiece,
    LoadFollowing,
    ScheduleKind,
    lipschitz_envelope_pieces,
    load_following_schedule,
    load_following_schedules,
    required_chain_speed_m_per_s,
    stage_schedule,
)
from scraperflow.cycle.setup import (
    cycle_schedule,
    cycle_stages,
    load_following_settings,
)
from scraperflow.cycle.stages import StageKind, stage_start_times_s
from scraperflow.scenario import case_study, scenario_from_dict

S = case_study("constant_ratio")
C = cut_params(S)
Q_T = 0.9 * mech_params(S).trough_capacity_kg_per_m


@pytest.mark.parametrize("sigma", [-1, 1])
@pytest.mark.parametrize("xi", [1.0, 0.85])
def test_required_speed_inverts_the_steady_load_for_constant_ratio(sigma, xi):
    rate = np.array([50.0, 200.0, 369.97, 500.0])
    v_q = np.array([0.03, 0.1, 0.1, 0.12])
    v = required_chain_speed_m_per_s(FlightSpill.constant_ratio(xi), rate, v_q, sigma, Q_T, v_low=1e-3, v_high=10.0)
    exact = (rate / Q_T + sigma * v_q) / xi  # q = Q/(ξ v_j − σ v_q) = q_t
    np.testing.assert_allclose(v, exact, rtol=1e-12)


def test_required_speed_for_flight_spill_meets_the_target_and_the_bounds():
    fs = FlightSpill(0.8, 100.0, 40.0)
    rate, v_q = np.array([100.0, 300.0, 369.97, 900.0]), np.full(4, 0.1)
    v = required_chain_speed_m_per_s(fs, rate, v_q, -1, Q_T, v_low=0.5, v_high=100 / 60)
    q = fs.steady_load(rate, v, v_q, -1)
    inside = (v > 0.5) & (v < 100 / 60)
    np.testing.assert_allclose(q[inside], Q_T, rtol=1e-9)  # smallest speed: exactly on target
    assert v[0] == 0.5 and q[0] <= Q_T  # v_min already enough
    assert v[-1] == 100 / 60 and q[-1] > Q_T  # v_max does not suffice: stays at v_max


def test_constant_and_per_stage_schedules_follow_the_stages():
    st = cycle_stages(S, "bidirectional", "constant")
    sc = stage_schedule(st)
    t = stage_start_times_s(st)
    assert sc.breakpoints_s[0] == 0.0 and sc.breakpoints_s[-1] == t[-1]
    assert np.all(sc.speeds_m_per_s == pytest.approx(40 / 60))
    d = S.model_dump()
    d["cycle"].update(chain_speed_schedule="per-stage", cut_chain_speed_m_per_min=70.0)
    s2 = scenario_from_dict(d)
    st2 = cycle_stages(s2, "bidirectional")
    sc2 = cycle_schedule(s2, st2)
    for s, mid in zip(st2, 0.5 * (t[1:] + t[:-1])):
        assert float(sc2.speed_at(mid)) * 60 == pytest.approx(70.0 if s.kind is StageKind.CUT else 40.0)


def _lf(cycle="bidirectional", **over):
    d = S.model_dump()
    d["cycle"].update(over)
    s = scenario_from_dict(d)
    st = cycle_stages(s, cycle, "load-following")
    return s, st, cycle_schedule(s, st, "load-following")


def _ramp_ok(sched: ChainSchedule, a: float) -> bool:
    p = sched.pieces
    mids = np.array([0.5 * (x.t0_s + x.t1_s) for x in p])
    v = sched.speeds_m_per_s
    slope = np.abs(np.diff(v)) / np.diff(mids)
    # periodic: the last piece runs into the first of the next cycle
    T = p[-1].t1_s - p[0].t0_s
    wrap = abs(v[0] - v[-1]) / (mids[0] + T - mids[-1])
    return bool(np.all(slope <= a * (1 + 1e-9)) and wrap <= a * (1 + 1e-9))


@pytest.mark.parametrize("cycle", ["bidirectional", "unidirectional"])
@pytest.mark.parametrize("accel", [0.05, 0.01])
def test_load_following_meets_the_target_fill_and_obeys_the_ramp_limit(cycle, accel):
    s, st, sc = _lf(cycle, chain_acceleration_m_per_s2=accel)
    assert sc.kind is ScheduleKind.LOAD_FOLLOWING
    b = sc.breakpoints_s
    assert b[0] == 0.0 and b[-1] == pytest.approx(stage_start_times_s(st)[-1], rel=1e-15)
    assert np.all(np.diff(b) > 0)
    assert _ramp_ok(sc, accel)
    v_min, v_max = 30 / 60, 100 / 60
    assert np.all(sc.speeds_m_per_s >= v_min - 1e-15) and np.all(sc.speeds_m_per_s <= v_max + 1e-15)
    t = stage_start_times_s(st)
    for k, x in enumerate(st):
        if x.kind is StageKind.IDLE or not any(w > 0 for _, w in x.web_knots):
            continue
        ts = np.linspace(t[k], t[k + 1], 400)
        xs = x.start_m + x.direction * x.haulage_speed_m_per_s * (ts - t[k])
        rate = x.web_fraction(xs) * float(mean_cutting_rate_kg_per_s(x.haulage_speed_m_per_s, C.web_depth_m,
                                                                       C.mining_height_m, C.density_kg_per_m3,
                                                                       C.recovery_rate))
        q = C.closure.steady_load(rate, sc.speed_at(ts), x.haulage_speed_m_per_s, x.direction)
        assert np.all((q <= Q_T * (1 + 1e-9)) | (sc.speed_at(ts) >= v_max)), x.name
    # the cuts need more than v_min here, so the target is really binding in them
    cut = [k for k, x in enumerate(st) if x.kind is StageKind.CUT]
    for k in cut:
        v = sc.speed_at(0.5 * (t[k] + t[k + 1]))
        rate = float(mean_cutting_rate_kg_per_s(st[k].haulage_speed_m_per_s, C.web_depth_m, C.mining_height_m,
                                                C.density_kg_per_m3, C.recovery_rate))
        assert C.closure.steady_load(rate, v, st[k].haulage_speed_m_per_s, st[k].direction) == pytest.approx(Q_T,
                                                                                                          rel=1e-9)


def test_load_following_v_max_caps_the_speed():
    s, st, sc = _lf("bidirectional", chain_speed_max_m_per_min=60.0)
    assert np.max(sc.speeds_m_per_s) * 60 == pytest.approx(60.0)


def test_load_following_holds_until_the_conveyor_has_cleared_then_drops_to_v_min():
    s, st, sc = _lf("unidirectional")
    t = stage_start_times_s(st)
    k_cut = next(k for k, x in enumerate(st) if x.kind is StageKind.CUT)
    k_clean = next(k for k, x in enumerate(st) if x.name == "clean up to head")
    v_cut = float(sc.speed_at(0.5 * (t[k_cut] + t[k_cut + 1])))
    clear = C.length_m / (C.coal_velocity_ratio * v_cut)  # the last coal is laid at the tail
    assert clear < t[k_clean + 1] - t[k_clean]  # the conveyor empties during the return run
    t_stop = t[k_cut + 1]
    assert float(sc.speed_at(t_stop + 0.5 * clear)) == pytest.approx(v_cut)  # still carrying the cut coal
    assert float(sc.speed_at(t_stop + clear + 10.0)) * 60 == pytest.approx(30.0)  # empty: v_min
    assert float(sc.speed_at(t[k_clean + 1] - 1.0)) * 60 == pytest.approx(30.0)


def test_envelope_is_the_smallest_ramp_limited_speed_above_the_target():
    t = np.array([0.0, 100.0, 130.0, 131.0, 300.0, 400.0])
    v = np.array([0.5, 1.0, 0.6, 1.2, 0.5])
    a = 0.01
    pcs = lipschitz_envelope_pieces(t, v, a, 0.5, periodic=False)
    sc = ChainSchedule(ScheduleKind.LOAD_FOLLOWING, tuple(pcs))
    ts = np.linspace(0, 400, 40001)
    target = v[np.clip(np.searchsorted(t, ts, side="right") - 1, 0, v.size - 1)]
    exact = np.max(v[None, :] - a * np.maximum(0.0, np.maximum(t[:-1][None, :] - ts[:, None],
                                                                 ts[:, None] - t[1:][None, :])), axis=1)
    got = sc.speed_at(ts)
    assert np.all(got >= target - 1e-12)  # never below the need (ramp pieces take midpoint values)
    assert np.max(np.abs(got - exact)) <= a * 0.5 / 2 + 1e-12  # within half a ramp piece of the envelope
    mids = np.array([0.5 * (p.t0_s + p.t1_s) for p in pcs])
    assert np.all(np.abs(np.diff(sc.speeds_m_per_s)) / np.diff(mids) <= a * (1 + 1e-9))
    ramp = [p for p in pcs if np.min(np.abs(p.chain_speed_m_per_s - v)) > 1e-9]  # not on a plateau
    assert ramp and all(p.t1_s - p.t0_s <= 0.5 + 1e-9 for p in ramp)


def test_ramp_pieces_keep_the_mean_speed_of_the_ramp_whatever_their_length():
    # midpoint values on a linear ramp: the time integral of v_j (chain travel) is exact
    _, st, sc1 = _lf("bidirectional", ramp_piece_s=1.0)
    _, _, sc2 = _lf("bidirectional", ramp_piece_s=0.5)
    assert len(sc2.pieces) > len(sc1.pieces)
    assert sc2.mean_speed_m_per_s() == pytest.approx(sc1.mean_speed_m_per_s(), rel=1e-12)


def test_settings_are_validated():
    with pytest.raises(ValueError, match="target_fill"):
        LoadFollowing(1.2, 394.0, 0.05, 0.5, 1.0)
    with pytest.raises(ValueError, match="v_min <= v_max"):
        LoadFollowing(0.9, 394.0, 0.05, 1.0, 0.5)
    st = cycle_stages(S, "unidirectional")
    with pytest.raises(ValueError):
        stage_schedule(st, "load-following")
    lf = load_following_settings(S)
    assert lf.target_load_kg_per_m == pytest.approx(Q_T)
    sched = load_following_schedule(st, replace(C, coal_velocity_ratio=1.0), lf)
    assert isinstance(sched.pieces[0], ChainSpeedPiece)


# ---------------------------------------------------------------------------------------------
# optimised breakpoints
# ---------------------------------------------------------------------------------------------
def test_breakpoint_steps_cover_the_stage_and_obey_the_ramp_limit():
    from scraperflow.cycle.schedule import BREAKPOINT_RAMP_PIECES, breakpoint_steps

    rng = np.random.default_rng(5)
    n, a = 40, 0.05
    T = rng.uniform(20, 600, n)
    v0, v1 = rng.uniform(0.5, 1.7, n), rng.uniform(0.5, 1.7, n)
    f = rng.uniform(0, 1, n)
    f[:3] = (0.0, 1.0, 0.999)
    v1[3] = v0[3]
    dur, vel = breakpoint_steps(T, v0, v1, f, a)
    assert dur.shape == vel.shape == (n, BREAKPOINT_RAMP_PIECES + 2)
    assert np.all(dur >= 0)
    np.testing.assert_allclose(dur.sum(axis=1), T, rtol=1e-13)
    np.testing.assert_allclose(dur[:, 0], f * T, rtol=1e-13)
    # the ramp: speed changes by at most a_max × time between piece midpoints, towards v_end, never past it
    d = dur[:, 1:-1].sum(axis=1)
    full = np.abs(v1 - v0) / a <= T - f * T
    np.testing.assert_allclose(vel[full, -1], v1[full], rtol=1e-13)
    assert np.all(np.abs(vel[:, -1] - v0) <= np.abs(v1 - v0) * (1 + 1e-13))
    # the chain travel over the ramp equals that of the linear ramp at a_max
    travel = np.sum(dur[:, 1:-1] * vel[:, 1:-1], axis=1)
    np.testing.assert_allclose(travel, v0 * d + 0.5 * np.sign(v1 - v0) * a * d**2, rtol=1e-12)
    np.testing.assert_array_equal(vel[3], np.full(vel.shape[1], v0[3]))
    with pytest.raises(ValueError, match="fraction"):
        breakpoint_steps([10.0], [1.0], [1.2], [1.5], a)


def test_breakpoint_schedule_is_built_from_the_same_steps():
    """The one-candidate schedule (dynamic cycle, evaluate_schedule) is the vectorised steps, piece for piece."""
    from scraperflow.cycle.schedule import (
        OptimisedScheduleKind,
        breakpoint_schedule,
        breakpoint_steps,
    )

    st = cycle_stages(S, "bidirectional", ScheduleKind.CONSTANT)
    t = stage_start_times_s(st)
    cuts = [k for k, s in enumerate(st) if s.kind is StageKind.CUT]
    bps = {cuts[0]: (1.2, 0.8, 0.3), cuts[1]: (0.7, 1.5, 0.95)}
    sch = breakpoint_schedule(st, bps, 0.05)
    assert sch.kind is OptimisedScheduleKind.BREAKPOINTS
    b = sch.breakpoints_s
    assert b[0] == 0.0 and b[-1] == pytest.approx(t[-1], rel=1e-15)
    np.testing.assert_array_less(0.0, np.diff(b))  # consecutive, no gaps, zero-length pieces dropped
    for k, (v0, v1, f) in bps.items():
        dur, vel = breakpoint_steps([t[k + 1] - t[k]], [v0], [v1], [f], 0.05)
        inside = [p for p in sch.pieces if t[k] <= p.t0_s < t[k + 1]]
        keep = dur[0] > 0
        np.testing.assert_array_equal([p.chain_speed_m_per_s for p in inside], vel[0][keep])
        np.testing.assert_allclose([p.t1_s - p.t0_s for p in inside], dur[0][keep], rtol=1e-12, atol=1e-9)
    for k, s in enumerate(st):  # every other stage at its own speed
        if k not in bps:
            assert sch.speed_at(0.5 * (t[k] + t[k + 1])) == s.chain_speed_m_per_s


def test_equal_speed_limits_give_a_constant_chain():
    # v_min = v_max (the cycle optimiser's v_min on the upper chain bound): clip to one speed
    st = cycle_stages(S, "bidirectional")
    lf = replace(load_following_settings(S), chain_speed_min_m_per_s=1.0, chain_speed_max_m_per_s=1.0)
    sched = load_following_schedule(st, C, lf)
    assert np.all(sched.speeds_m_per_s == 1.0)


def test_batch_schedules_equal_one_candidate_schedules():
    # one bisection for all candidates gives the schedules of the one-candidate function, exactly
    lf = load_following_settings(S)
    lists, sets = [], []
    for k, (psi, vmin) in enumerate([(0.9, 0.5), (0.6, 0.55), (1.0, 0.8)]):
        lists.append([replace(s, haulage_speed_m_per_s=s.haulage_speed_m_per_s * (0.8 + 0.1 * k))
                      for s in cycle_stages(S, "bidirectional")])
        sets.append(replace(lf, target_fill=psi, chain_speed_min_m_per_s=vmin))
    batch = load_following_schedules(lists, C, sets)
    for st, s, b in zip(lists, sets, batch):
        assert b == load_following_schedule(st, C, s)
    assert len({b.pieces for b in batch}) == 3


@pytest.mark.parametrize("cycle", ["bidirectional", "unidirectional"])
@pytest.mark.parametrize("accel", [0.05, 0.01])
def test_load_following_ramp_limit_on_a_fine_time_grid(cycle, accel):
    """|v(t₂) − v(t₁)| ≤ a_max (|t₂ − t₁| + Δ_p) at every pair of a fine time grid (Δ_p: the length of the
    pieces that represent a ramp, each at its midpoint value), across the cycle boundary too. A check on the
    piece midpoints alone lets a dropped ramp limit through where pieces are long."""
    s, st, sc = _lf(cycle, chain_acceleration_m_per_s2=accel)
    T = sc.breakpoints_s[-1]
    piece = s.cycle.ramp_piece_s if hasattr(s.cycle, "ramp_piece_s") else 1.0
    t = np.arange(0.0, T, 0.05)
    v = sc.speed_at(t)
    for lag_s in (0.05, 1.0, 10.0, 60.0):
        k = int(round(lag_s / 0.05))
        dv = np.abs(np.roll(v, -k) - v)  # the roll wraps: the cycle repeats
        assert np.max(dv) <= accel * (lag_s + piece) * (1 + 1e-9) + 1e-12, (lag_s, np.max(dv))
