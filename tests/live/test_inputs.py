"""Chain speed as VFD frequency, drive power per drive and as motor currents: through a real server and client."""

from __future__ import annotations

import asyncio
import math
from datetime import datetime, timedelta, timezone

import pytest
from asyncua import ua

from scraperflow.drivetrain import MissingDriveKeyError
from scraperflow.live import Sample, advisor_for
from scraperflow.live.inputs import DriveInputs, sample_from_inputs
from scraperflow.live.replay import LiveClient, Mode
from scraperflow.live.telemetry import pass_log
from scraperflow.scenario import case_study

from .conftest import serve_and  # noqa: TID252

P, I_GEAR, R, U, COS = 2, 40.0, 0.35, 3300.0, 0.86


def _scenario(**drives):
    sc = case_study()
    keys = dict(motor_pole_pairs=P, gear_ratio=I_GEAR, sprocket_radius_m=R, motor_voltage_v=U, motor_power_factor=COS)
    keys.update(drives)
    return sc.model_copy(update={"drives": sc.drives.model_copy(update=keys)})


def _hz(v_m_per_s):  # the hand inverse of v_j = f/p 2πr/i
    return v_m_per_s * P * I_GEAR / (2 * math.pi * R)


def test_sample_from_inputs_converts_each_form():
    dr = DriveInputs.of(_scenario())
    assert (dr.head_motors, dr.tail_motors) == (2, 1)
    s = sample_from_inputs({"Position": 10.0, "VFDFrequency": _hz(0.7), "MotorCurrentHead": 100.0,
                            "MotorCurrentTail": 50.0}, 5.0, dr)
    assert s.chain_speed_m_per_s == pytest.approx(0.7, rel=1e-12)
    assert s.power_w == pytest.approx(math.sqrt(3) * U * COS * (2 * 100.0 + 1 * 50.0), rel=1e-12)
    s = sample_from_inputs({"Position": 10.0, "ChainSpeed": 0.7, "DrivePowerHead": 600.0, "DrivePowerTail": 300.0},
                           5.0, dr)
    assert s.power_w == pytest.approx(900e3)
    s = sample_from_inputs({"Position": 1.0, "ChainSpeed": 0.7, "MotorCurrentHead": 10.0, "MotorVoltage": 1000.0,
                            "MotorPowerFactor": 0.5}, 0.0, dr)
    assert s.power_w == pytest.approx(2 * math.sqrt(3) * 1000 * 10 * 0.5)
    with pytest.raises(MissingDriveKeyError, match="drives.motor_pole_pairs"):
        sample_from_inputs({"Position": 1.0, "VFDFrequency": 50.0}, 0.0, DriveInputs.of(case_study()))


def test_vfd_and_currents_give_the_advice_of_chain_speed_and_power():
    """A pass written as VFD Hz and per-drive motor currents: the advice equals the advisor fed m/s and W."""
    sc = _scenario()
    log = pass_log(sc, dt_s=60.0)
    samples = [Sample(float(t), float(x), float(v) / 60, float(p) * 1e3) for t, x, v, p in
               zip(log.time_s, log.shearer_position_m, log.chain_speed_m_per_min, log.power_kw)]
    ref = advisor_for(sc)
    for s in samples:
        want = ref.step(s)
    epoch = datetime.now(timezone.utc) - timedelta(seconds=samples[0].time_s)

    async def body(ep, srv):
        async with LiveClient(ep, "plc", "plc-pw", mode=Mode.NONE) as c:
            names = ["Position", "VFDFrequency", "MotorCurrentHead", "MotorCurrentTail"]
            nodes = {"Position": c.nodes["Position"]}
            idx = await c.client.get_namespace_index("urn:scraperflow:live")
            for n in names[1:]:
                nodes[n] = await c.client.nodes.objects.get_child([f"{idx}:AFC", f"{idx}:{n}"])
            for s in samples:
                p_head, p_tail = s.power_w * 2 / 3, s.power_w / 3
                vals = [s.shearer_position_m, _hz(s.chain_speed_m_per_s), p_head / (2 * math.sqrt(3) * U * COS),
                        p_tail / (1 * math.sqrt(3) * U * COS)]
                ts = epoch + timedelta(seconds=s.time_s)
                res = await c.client.write_values([nodes[n] for n in names],
                                                  [ua.DataValue(ua.Variant(v, ua.VariantType.Double),
                                                                SourceTimestamp=ts) for v in vals])
                assert all(r.is_good() for r in res)
            adv = await c.advice()
            # the read-only user may not write the new inputs
            async with LiveClient(ep, "ro", "ro-pw", mode=Mode.NONE) as r:
                node = await r.client.nodes.objects.get_child([f"{idx}:AFC", f"{idx}:MotorCurrentHead"])
                with pytest.raises(ua.uaerrors.BadUserAccessDenied):
                    await r.client.write_values([node], [ua.DataValue(ua.Variant(1.0, ua.VariantType.Double),
                                                                      SourceTimestamp=ts)])
                eu = await (await node.get_child("0:EngineeringUnits")).read_value()
            assert eu.DisplayName.Text == "A"
            return adv, srv.advisor.last_advice

    adv, got = asyncio.run(asyncio.wait_for(serve_and(sc, DriveInputs.of(sc), body), 60))
    assert adv["TelemetryStatus"] == "good"
    assert got.pass_energy_kwh == pytest.approx(want.pass_energy_kwh, rel=1e-9)
    assert got.residual_w == pytest.approx(want.residual_w, rel=1e-6, abs=1e-3)  # measured − predicted [W]
    assert got.recommended_chain_speed_m_per_s == pytest.approx(want.recommended_chain_speed_m_per_s, rel=1e-9)
    assert got.predicted_power_w == pytest.approx(want.predicted_power_w, rel=1e-9)


def test_a_conversion_without_its_scenario_key_is_bad_and_names_it():
    sc = case_study()  # no drives.motor_pole_pairs, gear_ratio, voltage, power factor

    async def body(ep, srv):
        async with LiveClient(ep, "plc", "plc-pw", mode=Mode.NONE) as c:
            idx = await c.client.get_namespace_index("urn:scraperflow:live")
            hz = await c.client.nodes.objects.get_child([f"{idx}:AFC", f"{idx}:VFDFrequency"])
            ts = datetime.now(timezone.utc)
            await c.client.write_values([c.nodes["Position"], hz],
                                        [ua.DataValue(ua.Variant(v, ua.VariantType.Double), SourceTimestamp=ts)
                                         for v in (100.0, 40.0)])
            status = await c.nodes["TelemetryStatus"].read_value()
            dv = await hz.read_data_value(raise_on_bad_status=False)
            # still serving: a good sample in m/s is taken
            await c.send(Sample(1.0, 101.0, 0.7), ts)
            return status, dv.StatusCode, await c.nodes["TelemetryStatus"].read_value()

    status, code, after = asyncio.run(asyncio.wait_for(serve_and(sc, DriveInputs.of(sc), body), 60))
    assert status == "missing_scenario_key: drives.motor_pole_pairs, drives.gear_ratio"
    assert code.value == ua.StatusCodes.BadConfigurationError
    assert after == "good"
