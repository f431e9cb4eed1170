"""AFCState from the reported chain speed: STOPPED at 0, RUNNING, REVERSE (the load providers' mirror rule)."""

from __future__ import annotations

import asyncio
from datetime import datetime, timezone

import numpy as np
import pytest
from asyncua import ua

from scraperflow.live import InputStatus, Sample, advisor_for
from scraperflow.live.inputs import DriveInputs
from scraperflow.live.replay import LiveClient, Mode
from scraperflow.live.server import AFC_STATES
from scraperflow.scenario import case_study

from .conftest import serve_and  # noqa: TID252


def _cutting(adv, n=30):
    for k in range(n):
        a = adv.step(Sample(float(k), 340.0 - 0.1 * k, 0.6, 300e3))
    assert a.status is InputStatus.GOOD and a.coal_on_conveyor_t > 0
    return a


def test_a_stopped_chain_holds_the_load_and_draws_no_power():
    adv = advisor_for(case_study())
    before = _cutting(adv)
    t0 = before.time_s
    stop = adv.step(Sample(t0 + 1, 340.0 - 0.1 * (t0 + 1), 0.0))  # the chain stops (the piece before ran at 0.6)
    assert stop.status is InputStatus.GOOD
    held = adv.step(Sample(t0 + 61, 340.0 - 0.1 * (t0 + 1), 0.0))  # a minute stood: nothing moved
    assert held.status is InputStatus.GOOD
    assert held.predicted_power_w == 0.0
    assert held.pass_energy_kwh == stop.pass_energy_kwh
    np.testing.assert_array_equal(held.load_kg_per_m, stop.load_kg_per_m)
    assert held.time_s == t0 + 61
    # the coal is still on the conveyor after a long stop: the load-following target still holds for it
    long = adv.step(Sample(t0 + 3001, 340.0 - 0.1 * (t0 + 1), 0.6))
    again = adv.step(Sample(t0 + 3002, 340.0 - 0.1 * (t0 + 1), 0.6))
    assert long.status is again.status is InputStatus.GOOD
    assert again.target_chain_speed_m_per_s == pytest.approx(before.target_chain_speed_m_per_s)
    assert before.target_chain_speed_m_per_s > adv.s.load_following.chain_speed_min_m_per_s
    # cutting while the chain stands cannot be: refused, state held
    adv.step(Sample(t0 + 3003, 340.0 - 0.1 * (t0 + 1), 0.0))
    held = adv.step(Sample(t0 + 3004, 340.0 - 0.1 * (t0 + 1), 0.0))
    cut = adv.step(Sample(t0 + 3014, 340.0 - 0.1 * (t0 + 11), 0.0))
    assert cut.status is InputStatus.IMPLAUSIBLE
    np.testing.assert_array_equal(cut.load_kg_per_m, held.load_kg_per_m)


def _centre_m(a):
    return float(np.sum(a.grid_m * a.load_kg_per_m) / np.sum(a.load_kg_per_m))


def test_a_reversing_chain_runs_the_load_back_past_the_tail():
    """AFCState REVERSE: the chain runs the load toward the tail (zero-order hold: the piece after a
    negative report runs reversed), the coal carried past the tail leaves the conveyor and is counted,
    never delivered; the drives still draw power; then forward again."""
    adv = advisor_for(case_study())
    before = _cutting(adv)
    t0, x = before.time_s, 340.0 - 0.1 * before.time_s
    rev = adv.step(Sample(t0 + 1, x, -0.6))  # the shearer stops; this piece still ran forward at 0.6
    assert rev.status is InputStatus.GOOD and rev.past_tail_t == 0.0
    back = adv.step(Sample(t0 + 61, x, -0.6))  # a minute in reverse: 36 m of chain toward the tail
    assert back.status is InputStatus.GOOD and back.predicted_power_w > 0
    assert back.pass_energy_kwh > rev.pass_energy_kwh and back.pass_coal_t == rev.pass_coal_t
    assert back.coal_on_conveyor_t == pytest.approx(rev.coal_on_conveyor_t, rel=1e-12)  # nothing reached the tail
    shift = _centre_m(rev) - _centre_m(back)
    assert 0.749 * 36.0 - 1.0 <= shift <= 36.0 + 1.0  # the coal runs back at β v_j … v_j (flight spill)
    gone = adv.step(Sample(t0 + 1000, x, 0.6))  # 939 s more in reverse: β v_j t > 340 m, all past the tail
    assert gone.status is InputStatus.GOOD
    assert gone.coal_on_conveyor_t == pytest.approx(0.0, abs=1e-12)
    assert gone.past_tail_t == pytest.approx(rev.coal_on_conveyor_t, rel=1e-12)  # mass: all of it, counted once
    fwd = adv.step(Sample(t0 + 1010, x - 1.0, 0.6))  # forward again, cutting
    assert fwd.status is InputStatus.GOOD and fwd.coal_on_conveyor_t > 0 and fwd.past_tail_t == gone.past_tail_t


def test_afc_state_over_opc_ua():
    sc = case_study()
    t0 = datetime.now(timezone.utc).timestamp() - 5

    async def body(ep, srv):
        out = []
        async with LiveClient(ep, "plc", "plc-pw", mode=Mode.NONE) as c:
            epoch = datetime.fromtimestamp(t0, timezone.utc)
            for k, v in enumerate([0.6, 0.6, 0.0, 0.0, -0.6, 0.6]):
                await c.send(Sample(float(k), 340.0 if k == 0 else 339.9, v), epoch)  # the shearer stands from k = 1
                dv = await c.nodes["ChainSpeed"].read_data_value(raise_on_bad_status=False)
                out.append((await c.nodes["AFCState"].read_value(), await c.nodes["TelemetryStatus"].read_value(),
                            dv.StatusCode.value))
        return out

    out = asyncio.run(asyncio.wait_for(serve_and(sc, DriveInputs.of(sc), body), 60))
    states = [s for s, _, _ in out]
    assert states == [AFC_STATES[n] for n in ("RUNNING", "RUNNING", "STOPPED", "STOPPED", "REVERSE", "RUNNING")]
    assert out[3][1] == "good"
    assert out[4][1] == "good" and out[4][2] == ua.StatusCodes.Good  # honoured: the mirror rule
    assert out[5][1] == "good"
