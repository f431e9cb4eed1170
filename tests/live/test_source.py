"""``serve --source``: telemetry pulled from a second local asyncua server playing the mine's server."""

from __future__ import annotations

import asyncio
import signal
import subprocess
import sys
import threading
import time
from datetime import datetime, timedelta, timezone

import numpy as np
import pytest
from asyncua import Server, ua

from scraperflow.live import Sample, advisor_for
from scraperflow.live.replay import LiveClient, Mode
from scraperflow.live.server import LiveServer, ServeConfig
from scraperflow.live.source import NodeMapError, SourceFeed, load_node_map
from scraperflow.live.telemetry import pass_log
from scraperflow.live.users import Role, UserRecord, hash_password
from scraperflow.scenario import case_study

from .conftest import free_port  # noqa: TID252

MINE_NS = "urn:mine:face"


async def _mine_server(ep: str):
    """The 'mine' server: plain variables with the mine's own names and units (chain speed in m/min)."""
    srv = Server()
    await srv.init()
    srv.set_endpoint(ep)
    srv.set_security_policy([ua.SecurityPolicyType.NoSecurity])
    idx = await srv.register_namespace(MINE_NS)
    face = await srv.nodes.objects.add_object(idx, "Face")
    nodes = {"pos": await face.add_variable(ua.NodeId("Face.ShearerPos", idx), f"{idx}:ShearerPos", 0.0),
             "chain": await face.add_variable(idx, "ChainSpeed_m_min", 0.0),
             "power": await face.add_variable(idx, "DrivePower_kW", 0.0)}
    await srv.start()
    return srv, idx, nodes


def _node_map(tmp_path, idx: int, chain_node: str | None = None) -> "Path":  # noqa: F821
    chain_node = chain_node or f"{idx}:Face/{idx}:ChainSpeed_m_min"
    p = tmp_path / "nodes.toml"
    p.write_text(f"""
[source]
policy = "None"

[inputs.shearer_position]
node = "ns={idx};s=Face.ShearerPos"
unit = "m"

[inputs.chain_speed]
node = "{chain_node}"
unit = "m/min"

[inputs.power]
node = "{idx}:Face/{idx}:DrivePower_kW"
unit = "kW"
""")
    return p


def test_source_pull_gives_the_advice_of_the_write_path(tmp_path):
    sc = case_study()
    log = pass_log(sc, dt_s=60.0)
    rows = list(zip(log.time_s, log.shearer_position_m, log.chain_speed_m_per_min, log.power_kw))
    epoch = datetime.now(timezone.utc) - timedelta(seconds=float(log.time_s[0]))
    users = {"plc": UserRecord("plc", Role.TELEMETRY, hash_password("plc-pw"))}

    async def go():
        mine_ep = f"opc.tcp://127.0.0.1:{free_port()}/mine"
        mine, idx, mnodes = await _mine_server(mine_ep)
        pulled = LiveServer(advisor_for(sc), ServeConfig(endpoint=f"opc.tcp://127.0.0.1:{free_port()}/a", users=users,
                                                         insecure=True))
        written = LiveServer(advisor_for(sc), ServeConfig(endpoint=f"opc.tcp://127.0.0.1:{free_port()}/b",
                                                          users=users, insecure=True))
        try:
            async with pulled, written:
                nm = load_node_map(_node_map(tmp_path, idx), insecure=True)
                async with SourceFeed(pulled, mine_ep, nm, publishing_interval_ms=20, settle_s=0.05):
                    async with LiveClient(written.config.endpoint, "plc", "plc-pw", mode=Mode.NONE) as c:
                        # a subscription first reports the current values (here 0 m/min: refused, Bad)
                        base, end = -1, time.monotonic() + 10
                        while base != pulled.steps and time.monotonic() < end:
                            base = pulled.steps
                            await asyncio.sleep(0.3)
                        for k, (t, x, v, p) in enumerate(rows):
                            ts = epoch + timedelta(seconds=float(t))
                            for key, val in (("pos", x), ("chain", v), ("power", p)):
                                await mine.write_attribute_value(mnodes[key].nodeid, ua.DataValue(
                                    ua.Variant(float(val), ua.VariantType.Double), SourceTimestamp=ts))
                            await c.send(Sample(float(t), float(x), float(v) / 60, float(p) * 1e3), epoch)
                            end = time.monotonic() + 10
                            while pulled.steps < base + k + 1 and time.monotonic() < end:
                                await asyncio.sleep(0.005)
                            assert pulled.steps == base + k + 1, f"sample {k} not pulled within 10 s"
                        mirrored = await (await c.client.nodes.objects.get_child(
                            [f"{await c.client.get_namespace_index('urn:scraperflow:live')}:AFC",
                             f"{await c.client.get_namespace_index('urn:scraperflow:live')}:ChainSpeed"])).read_value()
        finally:
            await mine.stop()
        return pulled.advisor.last_advice, written.advisor.last_advice, mirrored

    a, b, mirrored = asyncio.run(asyncio.wait_for(go(), 120))
    assert a.status.value == "good" and b.status.value == "good"
    assert a.time_s == b.time_s
    for name in ("pass_energy_kwh", "pass_coal_t", "predicted_power_w", "recommended_chain_speed_m_per_s",
                 "coal_on_conveyor_t", "residual_w", "residual_mean_w", "trough_utilisation_pct"):
        assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-9, abs=1e-9), name
    np.testing.assert_allclose(a.load_kg_per_m, b.load_kg_per_m, rtol=1e-9, atol=1e-9)
    assert a.pass_energy_kwh > 10  # a whole pass went through
    assert mirrored == pytest.approx(rows[-1][2] / 60, rel=1e-12)  # the pulled m/min shown as m/s


def test_node_map_refusals(tmp_path):
    p = _node_map(tmp_path, 2)
    with pytest.raises(NodeMapError, match=r'policy = "None" only with --insecure'):
        load_node_map(p)
    bad = tmp_path / "bad.toml"
    bad.write_text(p.read_text().replace('unit = "m/min"', 'unit = "ft/s"'))
    with pytest.raises(NodeMapError, match=r"inputs\.chain_speed\.unit: 'ft/s'"):
        load_node_map(bad, insecure=True)
    no_cert = tmp_path / "nocert.toml"
    no_cert.write_text(p.read_text().replace('policy = "None"', 'policy = "Basic256Sha256"'))
    with pytest.raises(NodeMapError, match=r"source\.certificate"):
        load_node_map(no_cert)
    shield = tmp_path / "shield.toml"
    shield.write_text(p.read_text().replace('unit = "m"\n', 'unit = "shield"\nshield_width_m = 1.75\n'))
    spec = load_node_map(shield, insecure=True).inputs[0]
    assert spec.convert(11) == pytest.approx(10 * 1.75)


class _MineThread:
    """The 'mine' server in a daemon thread with its own loop; ``call(coro)`` runs a coroutine there."""

    def __init__(self, ep: str):
        self.ep, self.ready, self.stop = ep, threading.Event(), None
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=lambda: self.loop.run_until_complete(self._main()), daemon=True)

    async def _main(self):
        self.stop = asyncio.Event()
        self.srv, self.idx, self.nodes = await _mine_server(self.ep)
        self.ready.set()
        try:
            await asyncio.wait_for(self.stop.wait(), 120)
        except asyncio.TimeoutError:
            pass
        await self.srv.stop()

    def call(self, coro, timeout_s: float = 10):
        return asyncio.run_coroutine_threadsafe(coro, self.loop).result(timeout_s)

    def __enter__(self):
        self.thread.start()
        assert self.ready.wait(30), "mine server did not start"
        return self

    def __exit__(self, *exc):
        self.loop.call_soon_threadsafe(self.stop.set)
        self.thread.join(20)


CLI = [sys.executable, "-m", "scraperflow"]


def test_a_missing_node_is_refused_at_start(tmp_path):
    """``serve --source`` with a node the mine's server lacks: one line naming it, exit 2."""
    with _MineThread(f"opc.tcp://127.0.0.1:{free_port()}/mine") as mine:
        idx = mine.idx
        nm = _node_map(tmp_path, idx, chain_node=f"{idx}:Face/{idx}:NoSuchChainSpeed")
        proc = subprocess.run(CLI + ["serve", "--insecure", "--anonymous",
                                     "--endpoint", f"opc.tcp://127.0.0.1:{free_port()}/scraperflow",
                                     "--source", mine.ep, "--node-map", str(nm)],
                              capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip() and "WARNING" not in ln]
    assert len(lines) == 1, proc.stderr
    assert "inputs.chain_speed" in lines[0] and "NoSuchChainSpeed" in lines[0]


def test_serve_source_as_a_process(tmp_path):
    """``scraperflow serve --source`` pulls samples the mine's server publishes; SIGTERM stops it cleanly."""
    from .test_cli_live import _wait_for_line  # noqa: TID252

    with _MineThread(f"opc.tcp://127.0.0.1:{free_port()}/mine") as mine:
        nm = _node_map(tmp_path, mine.idx)
        ep = f"opc.tcp://127.0.0.1:{free_port()}/scraperflow"
        srv = subprocess.Popen(CLI + ["serve", "--insecure", "--anonymous", "--endpoint", ep, "--source", mine.ep,
                                      "--node-map", str(nm)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
        try:
            banner = _wait_for_line(srv, "serving", 60)
            epoch = datetime.now(timezone.utc) - timedelta(seconds=10)

            async def publish(k):
                ts = epoch + timedelta(seconds=k)
                for key, val in (("pos", 340.0 - 0.1 * k), ("chain", 36.0), ("power", 400.0)):
                    await mine.srv.write_attribute_value(mine.nodes[key].nodeid, ua.DataValue(
                        ua.Variant(val, ua.VariantType.Double), SourceTimestamp=ts))

            for k in range(5):
                mine.call(publish(k))
                time.sleep(0.3)

            last = (epoch + timedelta(seconds=4)).timestamp()

            async def read():
                # the server pulls the source asynchronously: wait (a loaded machine) until the last sample is in
                async with LiveClient(ep, mode=Mode.NONE) as c:
                    for _ in range(100):
                        adv = await c.advice()
                        if adv["ModelTime"] >= last - 1e-6:
                            break
                        await asyncio.sleep(0.1)
                    return adv

            adv = asyncio.run(asyncio.wait_for(read(), 30))
            srv.send_signal(signal.SIGTERM)
            out, err = srv.communicate(timeout=20)
        finally:
            if srv.poll() is None:
                srv.kill()
                srv.communicate(timeout=10)
    assert srv.returncode == 0, err
    assert adv["TelemetryStatus"] == "good"
    assert adv["ModelTime"] == pytest.approx((epoch + timedelta(seconds=4)).timestamp(), abs=1e-6)
    assert adv["PassCoal"] > 0
    assert f"telemetry from {mine.ep}" in banner and "stopping after" in out and "Traceback" not in err


def test_source_over_sign_and_encrypt_with_a_user(tmp_path, certs):
    """The [source] table: Basic256Sha256 SignAndEncrypt, a client certificate, user and password file."""
    from asyncua import Client
    from asyncua.crypto.permission_rules import User, UserRole
    from asyncua.server.user_managers import UserManager

    seen = {}

    class _OnlyScraperflow(UserManager):
        def get_user(self, iserver, username=None, password=None, certificate=None):
            seen["login"] = (username, password, certificate is not None)
            return User(role=UserRole.User, name=username) if (username, password) == ("sf", "mine-pw") else None

    cert, key = certs

    async def go():
        ccert, ckey = await Client("opc.tcp://127.0.0.1:1").setup_self_signed_certificate(
            tmp_path / "client-key.pem", tmp_path / "client-cert.der")
        (tmp_path / "pw").write_text("mine-pw\n")
        ep = f"opc.tcp://127.0.0.1:{free_port()}/mine"
        mine = Server(user_manager=_OnlyScraperflow())
        await mine.init()
        mine.set_endpoint(ep)
        await mine.load_certificate(str(cert))
        await mine.load_private_key(str(key))
        mine.set_security_policy([ua.SecurityPolicyType.Basic256Sha256_SignAndEncrypt])
        mine.set_identity_tokens([ua.UserNameIdentityToken])
        idx = await mine.register_namespace(MINE_NS)
        face = await mine.nodes.objects.add_object(idx, "Face")
        await face.add_variable(ua.NodeId("Face.ShearerPos", idx), f"{idx}:ShearerPos", 0.0)
        await face.add_variable(idx, "ChainSpeed_m_min", 0.0)
        await face.add_variable(idx, "DrivePower_kW", 0.0)
        await mine.start()
        nm_path = _node_map(tmp_path, idx)
        nm_path.write_text(nm_path.read_text().replace('policy = "None"', f'''policy = "Basic256Sha256"
mode = "SignAndEncrypt"
certificate = "{ccert.name}"
private_key = "{ckey.name}"
user = "sf"
password_file = "pw"'''))
        live = LiveServer(advisor_for(case_study()), ServeConfig(endpoint=f"opc.tcp://127.0.0.1:{free_port()}/a",
                                                                 insecure=True))
        try:
            async with live:
                feed = SourceFeed(live, ep, load_node_map(nm_path))
                await feed.connect()
                mode = feed.client.security_policy.Mode
                await feed.stop()
                # a wrong password is refused by the mine's server
                (tmp_path / "pw").write_text("wrong\n")
                with pytest.raises(ua.UaError):
                    await SourceFeed(live, ep, load_node_map(nm_path)).connect()
        finally:
            await mine.stop()
        return mode

    mode = asyncio.run(asyncio.wait_for(go(), 60))
    assert mode == ua.MessageSecurityMode.SignAndEncrypt
    assert seen["login"][0] == "sf"
