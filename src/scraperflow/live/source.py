"""Telemetry pulled from the mine's OPC UA server (``scraperflow serve --source ENDPOINT --node-map FILE``).

The node map (TOML) names which node of the mine's server is which telemetry input, and its unit::

    [source]                       # security of the connection to the mine's server
    policy = "Basic256Sha256"      # or "None" (only with serve --insecure)
    mode = "SignAndEncrypt"        # or "Sign"
    certificate = "pki/client-cert.der"
    private_key = "pki/client-key.pem"
    user = "scraperflow"           # optional; the password is the first line of password_file
    password_file = "secrets/mine.pw"

    [inputs.shearer_position]
    node = "ns=2;s=Shearer.ShieldNumber"   # a NodeId, or a browse path from Objects: "2:Shearer/2:Position"
    unit = "shield"                        # m, or shield (x = (n - shield_at_tail) * shield_width_m)
    shield_width_m = 1.75
    shield_at_tail = 1

    [inputs.chain_speed]
    node = "2:AFC/2:VFD1Frequency"
    unit = "Hz"                            # m/s, m/min or Hz (v_j = f/p 2 pi r / i)

    [inputs.current_head]                  # or power [kW | W | MW], power_head, power_tail
    node = "ns=2;s=AFC.HeadMotor1.Current"
    unit = "A"

Quantities and units: see :data:`QUANTITIES`; paths are relative to the node map's folder.
Each data change (with its SourceTimestamp) is fed into the server as a write of that input
would be (:meth:`scraperflow.live.server.LiveServer.feed`); data changes of one publish that carry
the same SourceTimestamp are one sample, as one write request carrying them would be.
"""

from __future__ import annotations

import asyncio
import logging
import math
import tomllib
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from asyncua import Client, ua
from asyncua.crypto.security_policies import SecurityPolicyBasic256Sha256

from scraperflow.calibrate.historian import UNITS as HISTORIAN_UNITS
from scraperflow.errors import InputError

log = logging.getLogger("scraperflow.live.source")

#: node-map quantity -> (historian quantity for the unit factors, address-space input, its unit)
QUANTITIES = {
    "shearer_position": ("shearer_position", "Position", "m"),
    "chain_speed": ("chain_speed", "ChainSpeed", "m/s"),
    "haulage_speed": ("haulage_speed", "HaulageSpeed", "m/min"),
    "drum_speed": (None, "DrumSpeed", "r/min"),
    "power": ("power", "DrivePower", "kW"),
    "power_head": ("power", "DrivePowerHead", "kW"),
    "power_tail": ("power", "DrivePowerTail", "kW"),
    "current_head": ("current", "MotorCurrentHead", "A"),
    "current_tail": ("current", "MotorCurrentTail", "A"),
    "voltage": ("voltage", "MotorVoltage", "V"),
    "power_factor": ("power_factor", "MotorPowerFactor", "-"),
    "delivered": ("delivered", "DeliveredFlow", "t/h"),
}
_DRUM_UNITS = {"r/min": 1.0, "r/s": 60.0}
_POLICIES = ("Basic256Sha256", "None")
_MODES = {"SignAndEncrypt": ua.MessageSecurityMode.SignAndEncrypt, "Sign": ua.MessageSecurityMode.Sign}


class NodeMapError(InputError):
    """An unusable node map, or a node it names that the source server does not have (exit code 2)."""


@dataclass(frozen=True)
class NodeSpec:
    """One mapped node: ``value_in_address_space = factor · (value − offset)``.

    Attributes
    ----------
    quantity : str
        Node-map key (``chain_speed``, ``current_head``, …).
    node : str
        NodeId string (``ns=2;s=…``) or browse path from Objects (``2:AFC/2:ChainSpeed``).
    unit : str
        Unit of the source node.
    input_name : str
        The address-space input it feeds (``ChainSpeed``, ``VFDFrequency``, …).
    factor, offset : float
        Linear conversion to the input's unit.
    """

    quantity: str
    node: str
    unit: str
    input_name: str
    factor: float = 1.0
    offset: float = 0.0

    def convert(self, value) -> float:
        try:
            v = float(value)
        except (TypeError, ValueError):
            return math.nan
        return self.factor * (v - self.offset)


@dataclass(frozen=True)
class SourceSecurity:
    """Security of the connection to the mine's server (the node map's ``[source]`` table)."""

    policy: str = "Basic256Sha256"
    mode: str = "SignAndEncrypt"
    user: str | None = None
    password_file: Path | None = None
    certificate: Path | None = None
    private_key: Path | None = None
    server_certificate: Path | None = None


@dataclass(frozen=True)
class NodeMap:
    """A loaded node map: the mapped nodes and the source security."""

    inputs: tuple[NodeSpec, ...]
    security: SourceSecurity
    path: Path | None = None


def _spec(quantity: str, entry, where: str) -> NodeSpec:
    if quantity not in QUANTITIES:
        raise NodeMapError(f"{where}: unknown quantity {quantity!r} (expected one of {', '.join(QUANTITIES)})")
    if not isinstance(entry, dict) or not isinstance(entry.get("node"), str) or not entry["node"].strip():
        raise NodeMapError(f"{where}.node: a NodeId string (ns=2;s=...) or a browse path (2:AFC/2:ChainSpeed)")
    unknown = set(entry) - {"node", "unit", "shield_width_m", "shield_at_tail"}
    if unknown:
        raise NodeMapError(f"{where}: unknown key {sorted(unknown)[0]!r}")
    hq, name, addr_unit = QUANTITIES[quantity]
    units = _DRUM_UNITS if hq is None else HISTORIAN_UNITS[hq]
    unit = str(entry.get("unit", addr_unit))
    if unit not in units:
        raise NodeMapError(f"{where}.unit: {unit!r} is not a unit of {quantity} (expected {', '.join(units)})")
    node = entry["node"].strip()
    if quantity == "shearer_position" and unit == "shield":
        try:
            width, n0 = float(entry["shield_width_m"]), float(entry.get("shield_at_tail", 1))
        except (KeyError, TypeError, ValueError):
            raise NodeMapError(f"{where}.shield_width_m: a shield number needs the shield width [m]") from None
        if not (math.isfinite(width) and width > 0):
            raise NodeMapError(f"{where}.shield_width_m [m] must be > 0, got {width}")
        return NodeSpec(quantity, node, unit, name, width, n0)
    if quantity == "chain_speed" and unit == "Hz":
        return NodeSpec(quantity, node, unit, "VFDFrequency")
    return NodeSpec(quantity, node, unit, name, units[unit] / units[addr_unit])


def load_node_map(path: str | Path, *, insecure: bool = False) -> NodeMap:
    """Read a node map (TOML); relative paths of ``[source]`` are taken from its folder.

    Raises
    ------
    NodeMapError
        Unknown quantity, key or unit; no inputs; no shearer position or chain speed; policy
        None without ``insecure``; Basic256Sha256 without a client certificate and key.
    """
    p = Path(path)
    try:
        doc = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as err:
        raise NodeMapError(f"--node-map {p}: {err}") from None
    unknown = set(doc) - {"source", "inputs"}
    if unknown:
        raise NodeMapError(f"--node-map {p}: unknown table {sorted(unknown)[0]!r} (expected [source], [inputs.*])")
    inputs = doc.get("inputs", {})
    specs = tuple(_spec(q, e, f"--node-map {p}: inputs.{q}") for q, e in inputs.items())
    have = {s.quantity for s in specs}
    for need in ("shearer_position", "chain_speed"):
        if need not in have:
            raise NodeMapError(f"--node-map {p}: inputs.{need} is required")
    src = dict(doc.get("source", {}))
    keys = {"policy", "mode", "user", "password_file", "certificate", "private_key", "server_certificate"}
    if set(src) - keys:
        raise NodeMapError(f"--node-map {p}: source.{sorted(set(src) - keys)[0]}: unknown key")
    base = p.parent

    def path_of(k):
        return None if src.get(k) is None else (base / str(src[k]))

    sec = SourceSecurity(policy=str(src.get("policy", "Basic256Sha256")), mode=str(src.get("mode", "SignAndEncrypt")),
                         user=src.get("user"), password_file=path_of("password_file"),
                         certificate=path_of("certificate"), private_key=path_of("private_key"),
                         server_certificate=path_of("server_certificate"))
    if sec.policy not in _POLICIES:
        raise NodeMapError(f"--node-map {p}: source.policy: {sec.policy!r} (expected {' or '.join(_POLICIES)})")
    if sec.policy == "None":
        if not insecure:
            raise NodeMapError(f"--node-map {p}: source.policy = \"None\" only with --insecure")
    else:
        if sec.mode not in _MODES:
            raise NodeMapError(f"--node-map {p}: source.mode: {sec.mode!r} (expected {' or '.join(_MODES)})")
        if sec.certificate is None or sec.private_key is None:
            raise NodeMapError(f"--node-map {p}: source.certificate and source.private_key are needed for "
                               "Basic256Sha256 (the mine's server must trust this certificate)")
    for k in ("password_file", "certificate", "private_key", "server_certificate"):
        f = getattr(sec, k)
        if f is not None and not f.is_file():
            raise NodeMapError(f"--node-map {p}: source.{k}: file not found: {f}")
    if sec.password_file is not None and sec.user is None:
        raise NodeMapError(f"--node-map {p}: source.password_file without source.user")
    return NodeMap(specs, sec, p)


class SourceFeed:
    """A client of the mine's server that feeds the mapped nodes' data changes into a live server.

    Parameters
    ----------
    server : LiveServer
        Started; its :meth:`~scraperflow.live.server.LiveServer.feed` takes the samples.
    endpoint : str
        The mine's server.
    node_map : NodeMap
    publishing_interval_ms : float
        Requested publishing interval [ms].
    settle_s : float
        Data changes of one timestamp are one sample; a pending sample is fed when a later
        timestamp arrives or after this quiet time [s].
    """

    def __init__(self, server, endpoint: str, node_map: NodeMap, *, publishing_interval_ms: float = 100.0,
                 settle_s: float = 0.05, timeout_s: float = 10.0):
        self.server, self.endpoint, self.map = server, endpoint, node_map
        self.interval_ms, self.settle_s = publishing_interval_ms, settle_s
        self.client = Client(endpoint, timeout=timeout_s)
        self.client.application_uri = "urn:scraperflow:source-client"
        self.client.session_timeout = 600_000  # what asyncua servers grant at most [ms] (no warning on connect)
        self._queue: asyncio.Queue = asyncio.Queue()
        self._task: asyncio.Task | None = None
        self._by_handle: dict[int, NodeSpec] = {}
        self.fed = 0

    async def connect(self) -> None:
        """Connect and resolve every mapped node; a node the server lacks raises NodeMapError naming it."""
        sec, c = self.map.security, self.client
        if sec.user is not None:
            c.set_user(sec.user)
            pw = sec.password_file.read_text(encoding="utf-8").splitlines()[0] if sec.password_file else ""
            c.set_password(pw)
        if sec.policy != "None":
            await c.set_security(SecurityPolicyBasic256Sha256, certificate=str(sec.certificate),
                                 private_key=str(sec.private_key), mode=_MODES[sec.mode],
                                 server_certificate=None if sec.server_certificate is None
                                 else str(sec.server_certificate))
        await c.connect()
        try:
            self.nodes = [await self._resolve(s) for s in self.map.inputs]
        except BaseException:
            await c.disconnect()
            raise

    async def _resolve(self, spec: NodeSpec):
        where = f"--node-map {self.map.path}: inputs.{spec.quantity}"
        try:
            if spec.node.split("=", 1)[0] in ("ns", "i", "s", "g", "b", "nsu"):
                node = self.client.get_node(ua.NodeId.from_string(spec.node))
                await node.read_browse_name()
            else:
                node = await self.client.nodes.objects.get_child(spec.node.split("/"))
        except (ua.UaError, ValueError) as err:
            raise NodeMapError(f"{where}: node {spec.node!r} not found on {self.endpoint} "
                               f"({type(err).__name__})") from None
        return node

    async def start(self) -> None:
        """Connect (if not yet), subscribe to the mapped nodes and start feeding."""
        if not hasattr(self, "nodes"):
            await self.connect()
        self._task = asyncio.create_task(self._consume())
        sub = await self.client.create_subscription(self.interval_ms, self)
        reqs = []
        flt = ua.DataChangeFilter(Trigger=ua.DataChangeTrigger.StatusValueTimestamp)  # a new sample of the same
        for k, (spec, node) in enumerate(zip(self.map.inputs, self.nodes)):  # value is a new sample
            handle = 1_000_000 + k
            self._by_handle[handle] = spec
            reqs.append(ua.MonitoredItemCreateRequest(
                ItemToMonitor=ua.ReadValueId(NodeId=node.nodeid, AttributeId=ua.AttributeIds.Value),
                MonitoringMode=ua.MonitoringMode.Reporting,
                RequestedParameters=ua.MonitoringParameters(ClientHandle=handle, SamplingInterval=0.0, Filter=flt,
                                                            QueueSize=1000, DiscardOldest=True)))
        for spec, res in zip(self.map.inputs, await sub.create_monitored_items(reqs)):
            if isinstance(res, ua.StatusCode):
                raise NodeMapError(f"--node-map {self.map.path}: inputs.{spec.quantity}: cannot subscribe to "
                                   f"{spec.node!r}: {res.name}")
        self.subscription = sub

    async def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            try:
                await self._task
            except asyncio.CancelledError:
                pass
        await self.client.disconnect()

    async def __aenter__(self):
        await self.start()
        return self

    async def __aexit__(self, *exc):
        await self.stop()

    # subscription handler ------------------------------------------------------------------------
    def datachange_notification(self, node, val, data) -> None:
        spec = self._by_handle.get(data.monitored_item.ClientHandle)
        if spec is None:
            return
        dv = data.monitored_item.Value
        good = dv.StatusCode is None or dv.StatusCode.is_good()
        self._queue.put_nowait((dv.SourceTimestamp, spec.input_name, spec.convert(val) if good else math.nan))

    def status_change_notification(self, status) -> None:
        log.warning("source subscription status: %s", status)

    async def _consume(self) -> None:
        stamp: datetime | None = None
        pending: dict[str, float] = {}
        while True:
            try:
                item = await (asyncio.wait_for(self._queue.get(), self.settle_s) if pending else self._queue.get())
            except asyncio.TimeoutError:
                await self._feed(stamp, pending)
                pending = {}
                continue
            ts, name, value = item
            if pending and (ts != stamp or ts is None):
                await self._feed(stamp, pending)
                pending = {}
            stamp = ts
            pending[name] = value

    async def _feed(self, stamp, values) -> None:
        try:
            await self.server.feed(dict(values), stamp)
        except Exception:  # noqa: BLE001 - bad telemetry never stops the server
            log.exception("feeding a source sample failed")
        self.fed += 1
