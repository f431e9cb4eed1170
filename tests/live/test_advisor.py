"""The live advisory model (MODEL §16): event time, energy against simulate, the load-following speed, bad samples."""

from __future__ import annotations

import math

import numpy as np
import pytest

from scraperflow.adapter import cut_params
from scraperflow.cycle.schedule import load_following_schedule
from scraperflow.cycle.setup import load_following_settings
from scraperflow.cycle.stages import Stage
from scraperflow.live import InputStatus, Sample, advisor_for
from scraperflow.live.telemetry import pass_log
from scraperflow.model import run_pass
from scraperflow.params import StageKind
from scraperflow.scenario import case_study


@pytest.fixture(scope="module")
def scenario():
    return case_study()


@pytest.fixture(scope="module")
def replayed(scenario):
    log = pass_log(scenario, dt_s=1.0)
    adv = advisor_for(scenario)
    out = [adv.step(Sample(t, x, v / 60.0, p * 1e3))
           for t, x, v, p in log[["time_s", "shearer_position_m", "chain_speed_m_per_min", "power_kw"]].itertuples(
               index=False)]
    return log, adv, out


def test_pass_energy_equals_simulate(scenario, replayed):
    """The energy of a pass replayed sample by sample equals scraperflow simulate's within 0.5 % (issue 21)."""
    _, _, out = replayed
    ref = run_pass(scenario)
    last = out[-1]
    assert last.status is InputStatus.GOOD
    assert last.pass_energy_kwh == pytest.approx(ref.energy_j / 3.6e6, rel=5e-3)
    assert last.pass_coal_t == pytest.approx(ref.coal_cut_kg / 1e3, rel=1e-6)
    assert last.specific_energy_kwh_per_t == pytest.approx(ref.energy_j / 3.6e6 / (ref.coal_cut_kg / 1e3), rel=5e-3)


def test_power_and_residual(scenario, replayed):
    """Predicted power follows the simulated power; the residual of a replay of the model is small, no alarm."""
    log, _, out = replayed
    pred = np.array([a.predicted_power_w for a in out[10:]]) / 1e3
    meas = log["power_kw"].to_numpy()[10:]
    assert np.max(np.abs(pred - meas)) < 0.02 * np.max(meas)
    assert not any(a.residual_alarm for a in out)
    assert abs(out[-1].residual_mean_w) < 10e3


def test_load_state(scenario, replayed):
    """Coal on the conveyor is ∫M dx of the reported profile; utilisation is max M / q_max."""
    _, adv, out = replayed
    mid = out[len(out) // 2]
    dx = mid.grid_m[1] - mid.grid_m[0]
    assert mid.coal_on_conveyor_t == pytest.approx(float(np.sum(mid.load_kg_per_m) * dx) / 1e3, rel=0.02)
    assert mid.trough_utilisation_pct == pytest.approx(100 * mid.load_kg_per_m.max() / adv.p.trough_capacity_kg_per_m)
    assert mid.trough_utilisation_pct > 0
    # the case study overfills its trough (the paper's speeds): the one g_cap (the peak load outside the loading
    # zones, docs/model.md §6.4) of the last step, mid-pass the steady load behind the shearer, and its warning;
    # the pass's own peak comes at its end, where the front drum parks at the tail
    ref = run_pass(scenario)
    q_max = adv.p.trough_capacity_kg_per_m
    assert mid.constraints["g_cap"] == pytest.approx(ref.steady_load_kg_per_m / q_max - 1, rel=1e-3)
    assert mid.constraints["g_cap"] < ref.constraints.g_cap
    assert any("trough capacity" in w for w in mid.warnings)
    assert mid.grid_m.size == 340 and mid.load_kg_per_m.shape == mid.grid_m.shape


def test_event_time_not_call_time(scenario):
    """The same samples give the same advice whatever the clock passed as now_s (within the stale limit)."""
    a, b = advisor_for(scenario), advisor_for(scenario)
    L = 340.0
    for k in range(60):
        s = Sample(1000.0 + k, L - 0.1 * k, 40 / 60, 300e3)
        ra = a.step(s)
        rb = b.step(s, now_s=1000.0 + k + 5.0)
    assert ra.pass_energy_kwh == rb.pass_energy_kwh
    assert np.array_equal(ra.load_kg_per_m, rb.load_kg_per_m)


def _cycle(scenario):
    L = 340.0
    c = cut_params(scenario)
    v1, v2 = 10.0 / 60, 6.0 / 60
    nd = 35 / 60
    st = [Stage("cut to tail", StageKind.CUT, L, 0.0, v1, nd, 0.5, ((0.0, 1.0), (L, 1.0))),
          Stage("wait", StageKind.IDLE, 0.0, 0.0, 0.0, nd, 0.5, (), 900.0),
          Stage("cut to head", StageKind.CUT, 0.0, L, v2, nd, 0.5, ((0.0, 1.0), (L, 1.0))),
          Stage("wait", StageKind.IDLE, L, L, 0.0, nd, 0.5, (), 900.0)]
    return st, c


def test_recommended_speed_is_the_load_following_schedule(scenario):
    """At every sample the recommendation equals the §14 schedule within 1 %, except in the schedule's
    anticipatory ramp before a cut starts (a live advisor cannot know that the shearer will start)."""
    st, c = _cycle(scenario)
    lf = load_following_settings(scenario)
    sched = load_following_schedule(st, c, lf)
    t_b = np.cumsum([0.0] + [s.duration_s for s in st])
    t = np.unique(np.concatenate([np.arange(0.0, t_b[-1], 1.0), t_b]))
    x = np.interp(t, t_b, [340.0, 0.0, 0.0, 340.0, 340.0])
    adv = advisor_for(scenario)
    rec = []
    for tk, xk in zip(t, x):
        rec.append(adv.step(Sample(float(tk), float(xk), float(sched.speed_at(tk)))).recommended_chain_speed_m_per_s)
    rec = np.array(rec[1:])
    # the schedule's ramps are 1-s constant pieces at their midpoint values: the ramp they stand for is the
    # line through the midpoints (a flat piece is flat from its start to its end)
    knots = []
    for pc in sched.pieces:
        if pc.t1_s - pc.t0_s > lf.ramp_piece_s + 1e-9:
            knots += [(pc.t0_s, pc.chain_speed_m_per_s), (pc.t1_s, pc.chain_speed_m_per_s)]
        else:
            knots.append((0.5 * (pc.t0_s + pc.t1_s), pc.chain_speed_m_per_s))
    kt, kv = np.array(knots).T
    ref = np.interp(t[1:], kt, kv)
    ramp_s = (lf.chain_speed_max_m_per_s - lf.chain_speed_min_m_per_s) / lf.chain_acceleration_m_per_s2
    ahead = np.zeros(t.size - 1, dtype=bool)
    for t_start in (t_b[0], t_b[2]):
        ahead |= (t[1:] > t_start - ramp_s) & (t[1:] <= t_start)
    ahead |= t[1:] > t_b[-1] - ramp_s  # the wrap to the next cycle's first cut
    assert (~ahead).sum() > 0.9 * ahead.size
    assert np.max(np.abs(rec[~ahead] / ref[~ahead] - 1)) < 0.01
    # the schedule does vary: two cutting speeds, a hold and a ramp down to v_min
    assert ref[~ahead].max() > 1.3 * lf.chain_speed_min_m_per_s
    assert np.any(np.isclose(rec, lf.chain_speed_min_m_per_s)) and len(np.unique(np.round(rec, 4))) > 5


def test_recommendation_ramps_down_at_most_a_max(scenario):
    st, _ = _cycle(scenario)
    lf = load_following_settings(scenario)
    adv = advisor_for(scenario)
    L = 340.0
    prev = None
    for k in range(0, 3000):
        x = max(L - 10 / 60 * k, 0.0)
        r = adv.step(Sample(float(k), x, 0.6)).recommended_chain_speed_m_per_s
        if prev is not None:
            assert r - prev >= -lf.chain_acceleration_m_per_s2 * 1.0 - 1e-12
        prev = r


@pytest.mark.parametrize("bad, status", [
    (Sample(10.0, 330.0, math.nan), InputStatus.NON_FINITE),
    (Sample(10.0, math.inf, 0.6), InputStatus.NON_FINITE),
    (Sample(10.0, 330.0, 0.6, math.nan), InputStatus.NON_FINITE),
    (Sample(10.0, 341.0, 0.6), InputStatus.OFF_FACE),
    (Sample(10.0, -2.0, 0.6), InputStatus.OFF_FACE),
    (Sample(4.0, 330.0, 0.6), InputStatus.OUT_OF_ORDER),
    (Sample(5.0, 330.0, 0.6), InputStatus.OUT_OF_ORDER),
])
def test_bad_sample_holds_the_state(scenario, bad, status):
    adv = advisor_for(scenario)
    for k in range(6):
        good = adv.step(Sample(float(k), 340.0 - 0.1 * k, 0.6, 300e3))
    r = adv.step(bad)
    assert r.status is status and r.status.is_bad
    assert r.time_s == good.time_s and r.pass_energy_kwh == good.pass_energy_kwh
    assert np.array_equal(r.load_kg_per_m, good.load_kg_per_m)
    # the next good sample continues from the last good one
    nxt = adv.step(Sample(7.0, 340.0 - 0.7, 0.6, 300e3))
    assert nxt.status is InputStatus.GOOD and nxt.pass_energy_kwh > good.pass_energy_kwh


def test_position_jump_and_infeasible_piece(scenario):
    """A jump faster than the machine hauls is refused (state held) and re-anchors; so is cutting with a chain too
    slow to carry the coal (the model's InfeasibleSpeedError never escapes)."""
    adv = advisor_for(scenario)
    for k in range(5):
        good = adv.step(Sample(float(k), 340.0 - 0.1 * k, 0.6))
    r = adv.step(Sample(5.0, 300.0, 0.6))  # 39.6 m in 1 s
    assert r.status is InputStatus.IMPLAUSIBLE and r.pass_energy_kwh == good.pass_energy_kwh
    assert np.array_equal(r.load_kg_per_m, good.load_kg_per_m)
    nxt = adv.step(Sample(6.0, 299.9, 0.6))
    assert nxt.status is InputStatus.GOOD and nxt.pass_energy_kwh > good.pass_energy_kwh
    slow = advisor_for(scenario)
    slow.step(Sample(0.0, 0.0, 0.05))
    r = slow.step(Sample(1.0, 0.45, 0.05))  # towards the head at 27 m/min, chain 3 m/min
    assert r.status is InputStatus.IMPLAUSIBLE and r.pass_energy_kwh == 0.0 and r.pass_direction == 0


def test_stale_sample(scenario):
    adv = advisor_for(scenario, stale_limit_s=30.0)
    assert adv.step(Sample(0.0, 340.0, 0.6), now_s=10.0).status is InputStatus.GOOD
    assert adv.step(Sample(1.0, 339.9, 0.6), now_s=100.0).status is InputStatus.STALE


def test_residual_alarm(scenario):
    """A drive that draws 200 kW more than the model leaves the band: the alarm and its warning."""
    adv = advisor_for(scenario, residual_band_w=100e3, residual_window_s=30.0)
    r = None
    for k in range(120):
        p_meas = 300e3 if r is None or not np.isfinite(r.predicted_power_w) else r.predicted_power_w + 200e3
        r = adv.step(Sample(float(k), 340.0 - 0.1 * k, 0.6, p_meas))
    assert r.residual_alarm and r.residual_mean_w == pytest.approx(200e3, rel=1e-2)
    assert any("residual" in w for w in r.warnings)


def test_capacity_warning(scenario):
    """A slow chain under a fast shearer overfills the trough: g_cap > 0 and its warning."""
    adv = advisor_for(scenario)
    r = None
    for k in range(200):
        r = adv.step(Sample(float(k), 340.0 - 0.2 * k, 0.25))
    assert r.constraints["g_cap"] > 0 and any("trough capacity" in w for w in r.warnings)
    assert r.recommended_chain_speed_m_per_s > 0.25


def test_invalid_settings(scenario):
    with pytest.raises(ValueError, match="stale_limit_s"):
        advisor_for(scenario, stale_limit_s=0.0)
