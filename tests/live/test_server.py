"""The live OPC UA server with a real asyncua client: a secure replay, refusals with their status codes, bad telemetry."""

from __future__ import annotations

import asyncio
import math
from datetime import datetime, timedelta, timezone

import numpy as np
import pytest
from asyncua import Client, ua

from scraperflow.adapter import cut_params
from scraperflow.cycle.schedule import load_following_schedule
from scraperflow.cycle.setup import load_following_settings
from scraperflow.cycle.stages import Stage
from scraperflow.params import StageKind

from scraperflow.calibrate.log import read_log
from scraperflow.live import Sample
from scraperflow.live.replay import LiveClient, Mode
from scraperflow.live.server import UNITS
from scraperflow.live.telemetry import pass_log, samples_from_log
from scraperflow.model import run_pass
from scraperflow.scenario import case_study

from .conftest import PASSWORDS  # noqa: TID252

T = 30  # every client call is bounded


def run(coro):
    return asyncio.run(asyncio.wait_for(coro, T))


def test_secure_replay_of_a_pass_matches_simulate(servers, tmp_path):
    """SignAndEncrypt, telemetry user: a whole pass from a drive log; the advice read back equals simulate."""
    ep, _ = servers["strict"]
    sc = case_study()
    path = tmp_path / "pass.csv"
    pass_log(sc, dt_s=10.0).to_csv(path, index=False)
    samples = samples_from_log(read_log(path), sc.speeds.chain_speed_m_per_min / 60)

    epoch = datetime.now(timezone.utc) - timedelta(seconds=samples[0].time_s)
    rec, statuses = [], []

    async def go():
        async with LiveClient(ep, "plc", PASSWORDS["plc"], mode=Mode.SIGN_AND_ENCRYPT) as c:
            assert c.client.security_policy.Mode == ua.MessageSecurityMode.SignAndEncrypt
            for s in samples:  # reading the recommendation after every sample
                await c.send(s, epoch)
                rec.append(await c.nodes["RecommendedChainSpeed"].read_value())
                statuses.append(await c.nodes["TelemetryStatus"].read_value())
            return await c.advice(), await c.nodes["LoadProfile"].read_value(), \
                await c.nodes["LoadProfileGrid"].read_value()

    adv, prof, grid = run(go())
    ref = run_pass(sc)
    # the recommendation is the load-following schedule of the same cut (§14) at the same moments, within 1 %;
    # the offline schedule repeats the cycle, so its first L/(β v) seconds hold the previous cycle's coal:
    # compare after that, once the conveyor has been swept by this pass's own load
    lf = load_following_settings(sc)
    c = cut_params(sc)
    L = c.length_m
    stage = Stage("cut to tail", StageKind.CUT, L, 0.0, sc.speeds.haulage_speed_m_per_min / 60,
                  sc.speeds.drum_speed_r_per_min / 60, sc.speeds.chain_speed_m_per_min / 60, ((0.0, 1.0), (L, 1.0)))
    sched = load_following_schedule([stage], c, lf)
    t = np.array([s.time_s for s in samples[1:]])
    got = np.array(rec[1:])
    need = sched.speed_at(t - 1e-6)
    late = t > L / (c.closure.surcharge_speed_ratio * lf.chain_speed_min_m_per_s)
    assert late.sum() > 0.5 * t.size
    assert np.max(np.abs(got[late] / need[late] - 1)) < 0.01
    assert need[late].min() > 1.5 * lf.chain_speed_min_m_per_s  # the need binds: not the trivial v_min
    assert set(statuses) == {"good"}
    assert adv["TelemetryStatus"] == "good"
    assert adv["PassEnergy"] == pytest.approx(ref.energy_j / 3.6e6, rel=5e-3)
    assert adv["PassCoal"] == pytest.approx(ref.coal_cut_kg / 1e3, rel=1e-6)
    assert len(prof) == len(grid) == 340
    # event time: the state is at the last sample's source timestamp
    assert adv["ModelTime"] == pytest.approx(epoch.timestamp() + samples[-1].time_s, abs=1e-3)


def test_sign_only_reads(servers):
    ep, _ = servers["strict"]

    async def go():
        async with LiveClient(ep, "ro", PASSWORDS["ro"], mode=Mode.SIGN) as c:
            return c.client.security_policy.Mode, await c.nodes["RecommendedChainSpeed"].read_value()

    mode, v = run(go())
    assert mode == ua.MessageSecurityMode.Sign and v > 0


def _write_position(ep, user, password, mode=Mode.SIGN_AND_ENCRYPT):
    async def go():
        async with LiveClient(ep, user, password, mode=mode) as c:
            await c.send(Sample(1.0, 300.0, 0.6), datetime.now(timezone.utc))
    run(go())


def test_anonymous_is_off_by_default(servers):
    with pytest.raises(ua.uaerrors.BadIdentityTokenRejected):
        _write_position(servers["strict"][0], None, None)


def test_anonymous_reads_but_cannot_write(servers):
    ep, _ = servers["anon"]

    async def read():
        async with LiveClient(ep) as c:
            return await c.nodes["PassEnergy"].read_value()

    assert run(read()) == 0.0
    with pytest.raises(ua.uaerrors.BadUserAccessDenied):
        _write_position(ep, None, None)


def test_wrong_password_is_refused(servers):
    with pytest.raises(ua.uaerrors.BadUserAccessDenied):
        _write_position(servers["strict"][0], "plc", "not-the-password")
    with pytest.raises(ua.uaerrors.BadUserAccessDenied):
        _write_position(servers["strict"][0], "nobody", "x")


def test_readonly_and_engineer_cannot_write_telemetry(servers):
    for user in ("ro", "eng"):
        with pytest.raises(ua.uaerrors.BadUserAccessDenied):
            _write_position(servers["anon"][0], user, PASSWORDS[user])


def test_advice_is_not_writable_and_settings_belong_to_the_engineer(servers):
    ep, srv = servers["anon"]

    async def as_user(user, node, value):
        async with LiveClient(ep, user, PASSWORDS[user]) as c:
            await c.nodes[node].write_value(ua.Variant(value, ua.VariantType.Double))

    with pytest.raises(ua.uaerrors.BadNotWritable):
        run(as_user("plc", "PassEnergy", 1.0))
    with pytest.raises(ua.uaerrors.BadUserAccessDenied):
        run(as_user("plc", "ResidualBand", 50.0))
    run(as_user("eng", "ResidualBand", 50.0))
    assert srv.advisor.s.residual_band_w == pytest.approx(50e3)


def test_policy_none_is_refused_without_insecure(servers, monkeypatch):
    """No endpoint offers policy None; a client that opens a None channel anyway gets BadSecurityPolicyRejected."""
    ep, _ = servers["strict"]
    # a conforming client finds no None endpoint
    with pytest.raises(ua.UaError, match="No matching endpoints"):
        _write_position(ep, "plc", PASSWORDS["plc"], mode=Mode.NONE)
    # a non-conforming one that takes any endpoint: the session is refused by the server
    monkeypatch.setattr(Client, "find_endpoint", staticmethod(lambda eps, mode, uri: eps[0]))
    with pytest.raises(ua.uaerrors.BadSecurityPolicyRejected):
        _write_position(ep, "plc", PASSWORDS["plc"], mode=Mode.NONE)


def test_policy_none_with_insecure(servers):
    _write_position(servers["insecure"][0], "plc", PASSWORDS["plc"], mode=Mode.NONE)


def test_bad_telemetry_sets_bad_status_and_keeps_serving(servers):
    ep, srv = servers["anon"]
    epoch = datetime.now(timezone.utc)

    async def go():
        out = {}
        async with LiveClient(ep, "plc", PASSWORDS["plc"]) as c:
            for k in range(5):
                await c.send(Sample(float(k), 340.0 - 0.1 * k, 0.6, 300e3), epoch)
            good = await c.advice()
            for label, s in (("nan", Sample(5.0, math.nan, 0.6, 300e3)), ("backwards", Sample(2.0, 339.0, 0.6, 300e3)),
                             ("off_face", Sample(6.0, 400.0, 0.6, 300e3)),
                             ("jump", Sample(6.0, 300.0, 0.6, 300e3))):
                await c.send(s, epoch)
                out[label] = (await c.input_status("Position"), await c.advice())
            await c.send(Sample(7.0, 299.9, 0.6, 300e3), epoch)  # continues from the jump
            out["after"] = (await c.input_status("Position"), await c.advice())
        return good, out

    good, out = run(go())
    expect = {"nan": ("BadOutOfRange", "non_finite"), "backwards": ("BadInvalidTimestamp", "out_of_order"),
              "off_face": ("BadOutOfRange", "off_face"), "jump": ("BadOutOfRange", "implausible")}
    for label, (code, text) in expect.items():
        status, adv = out[label]
        assert status.is_bad() and status.name == code, label
        assert adv["TelemetryStatus"] == text
        assert adv["PassEnergy"] == good["PassEnergy"] and adv["ModelTime"] == good["ModelTime"]  # state held
    status, adv = out["after"]
    assert status.is_good() and adv["TelemetryStatus"] == "good" and adv["PassEnergy"] > good["PassEnergy"]


def test_engineering_units_on_every_variable(servers):
    ep, _ = servers["strict"]
    codes = {c for c, _, _ in UNITS.values()}

    async def go():
        missing, seen = [], 0
        async with LiveClient(ep, "ro", PASSWORDS["ro"]) as c:
            idx = await c.client.get_namespace_index("urn:scraperflow:live")
            stack = [await c.client.nodes.objects.get_child([f"{idx}:{o}"]) for o in ("Shearer", "AFC")]
            while stack:
                node = stack.pop()
                for ch in await node.get_children(refs=ua.ObjectIds.HierarchicalReferences):
                    cls = await ch.read_node_class()
                    name = (await ch.read_browse_name()).Name
                    if cls == ua.NodeClass.Object:
                        stack.append(ch)
                    elif cls == ua.NodeClass.Variable and name != "EngineeringUnits":
                        seen += 1
                        try:
                            eu = await (await ch.get_child("0:EngineeringUnits")).read_value()
                        except ua.UaError:
                            missing.append(name)
                            continue
                        if eu.NamespaceUri != "http://www.opcfoundation.org/UA/units/un/cefact" or not eu.UnitId:
                            missing.append(name)
        return missing, seen

    missing, seen = run(go())
    assert seen >= 25 and not missing
    assert {"MTR", "KWT", "P1"} <= codes
