"""The OPC UA server of the live advisory (asyncua): address space, security, telemetry in, advice out.

Address space (namespace ``urn:scraperflow:live``; docs/live.md lists the browse paths):

* ``Objects/Shearer`` (``ScraperflowShearerType``): ``Position`` [m], ``DrivingDirection``,
  ``HaulageSpeed`` [m/min], ``DrumSpeed`` [r/min] (names of OPC 40561-2 ShearerLoaderType where
  it has them);
* ``Objects/AFC`` (``ScraperflowAFCType``): ``AFCState``, ``Load`` [%] (OPC 40563-2 AFCType),
  ``ChainSpeed`` [m/s] or ``VFDFrequency`` [Hz], ``DrivePower`` [kW] or ``DrivePowerHead`` and
  ``DrivePowerTail`` [kW] or ``MotorCurrentHead`` and ``MotorCurrentTail`` [A] (with
  ``MotorVoltage`` [V], ``MotorPowerFactor`` [-]; :mod:`scraperflow.live.inputs`),
  ``DeliveredFlow`` [t/h] and the ``Advice`` and ``Settings`` folders.

Every variable carries an ``EngineeringUnits`` property (EUInformation, UNECE codes). The telemetry
inputs are writable by the telemetry role only, the settings by the engineer role only, the advice
by nobody. Each write request that carries telemetry is one sample at the source timestamp of its
values (event time); the advice is updated before the write returns. Telemetry pulled from the
mine's server (:mod:`scraperflow.live.source`) takes the same path, :meth:`LiveServer.feed`.
"""

from __future__ import annotations

import asyncio
import logging
import math
import socket
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from asyncua import Server, ua
from asyncua.crypto.permission_rules import USER_TYPES, PermissionRuleset, User, UserRole
from asyncua.common.utils import ServiceError
from asyncua.server.user_managers import UserManager

from scraperflow.drivetrain import MissingDriveKeyError
from scraperflow.live.advisor import Advice, Advisor, InputStatus, replace_status
from scraperflow.live.inputs import ALTERNATIVES, DriveInputs, sample_from_inputs
from scraperflow.live.users import Role, UserRecord, verify_password

log = logging.getLogger("scraperflow.live")

NAMESPACE = "urn:scraperflow:live"
APPLICATION_URI = "urn:scraperflow:server"
_UNECE = "http://www.opcfoundation.org/UA/units/un/cefact"

#: (UNECE common code, display name, description) of the units used
UNITS = {
    "m": ("MTR", "m", "metre"), "m/s": ("MTS", "m/s", "metre per second"),
    "m/min": ("2X", "m/min", "metre per minute"), "r/min": ("RPM", "r/min", "revolutions per minute"),
    "kW": ("KWT", "kW", "kilowatt"), "kWh": ("KWH", "kWh", "kilowatt hour"), "t": ("TNE", "t", "tonne"),
    "t/h": ("E18", "t/h", "tonne per hour"), "kg/m": ("KL", "kg/m", "kilogram per metre"),
    "kWh/t": ("KWH", "kWh/t", "kilowatt hour per tonne (no UNECE code: kWh shown per tonne)"),
    "%": ("P1", "%", "percent"), "-": ("C62", "-", "one (dimensionless, enumeration or text)"),
    "s": ("SEC", "s", "second"), "Hz": ("HTZ", "Hz", "hertz"), "A": ("AMP", "A", "ampere"),
    "V": ("VLT", "V", "volt"),
}

#: AFCState values (OPC 40563-2 names)
AFC_STATES = {"STOPPED": 0, "RUNNING": 1, "REVERSE": 2}

_BAD = {InputStatus.NON_FINITE: ua.StatusCodes.BadOutOfRange, InputStatus.OFF_FACE: ua.StatusCodes.BadOutOfRange,
        InputStatus.OUT_OF_ORDER: ua.StatusCodes.BadInvalidTimestamp,
        InputStatus.STALE: ua.StatusCodes.BadInvalidTimestamp, InputStatus.IMPLAUSIBLE: ua.StatusCodes.BadOutOfRange,
        InputStatus.MODEL_ERROR: ua.StatusCodes.BadInternalError,
        InputStatus.MISSING_SCENARIO_KEY: ua.StatusCodes.BadConfigurationError}


def afc_state(chain_speed_m_per_s: float) -> int:
    """AFCState of a reported chain speed: STOPPED at 0, REVERSE below, RUNNING above."""
    if chain_speed_m_per_s > 0:
        return AFC_STATES["RUNNING"]
    return AFC_STATES["REVERSE"] if chain_speed_m_per_s < 0 else AFC_STATES["STOPPED"]


def eu_information(unit: str) -> ua.EUInformation:
    """EUInformation of a unit (UnitId from the UNECE common code, OPC UA Part 8 §5.6.3)."""
    code, name, desc = UNITS[unit]
    unit_id = 0
    for ch in code.ljust(3)[:3].encode("ascii"):
        unit_id = (unit_id << 8) | (ch if ch != 0x20 else 0)
    if len(code) == 2:
        unit_id >>= 8
    return ua.EUInformation(NamespaceUri=_UNECE, UnitId=unit_id, DisplayName=ua.LocalizedText(name),
                            Description=ua.LocalizedText(desc))


@dataclass(frozen=True)
class Var:
    """One variable of the address space."""

    parent: str  # "Shearer", "AFC", "Advice", "Settings"
    name: str
    unit: str
    vtype: ua.VariantType
    initial: object
    kind: str  # "input", "setting", "advice"
    array: bool = False
    description: str = ""


VARIABLES = (
    Var("Shearer", "Position", "m", ua.VariantType.Double, math.nan, "input", description="shearer position x_s from the tail (OPC 40561-2 Position)"),
    Var("Shearer", "DrivingDirection", "-", ua.VariantType.Int32, 0, "input", description="-1 towards the tail, +1 towards the head, 0 stopped (OPC 40561-2 DrivingDirection; informational: the model takes the direction from the positions)"),
    Var("Shearer", "HaulageSpeed", "m/min", ua.VariantType.Double, math.nan, "input", description="haulage speed (informational: the model takes v_q from the positions)"),
    Var("Shearer", "DrumSpeed", "r/min", ua.VariantType.Double, math.nan, "input", description="drum speed (for the drum-loading check)"),
    Var("AFC", "ChainSpeed", "m/s", ua.VariantType.Double, math.nan, "input", description="chain speed v_j"),
    Var("AFC", "VFDFrequency", "Hz", ua.VariantType.Double, math.nan, "input", description="VFD output frequency f, instead of ChainSpeed: v_j = f/p * 2 pi r / i (drives.motor_pole_pairs, drives.gear_ratio, drives.sprocket_radius_m)"),
    Var("AFC", "DrivePower", "kW", ua.VariantType.Double, math.nan, "input", description="electrical input power of all drives"),
    Var("AFC", "DrivePowerHead", "kW", ua.VariantType.Double, math.nan, "input", description="electrical input power of the head drive (with DrivePowerTail, instead of DrivePower: summed)"),
    Var("AFC", "DrivePowerTail", "kW", ua.VariantType.Double, math.nan, "input", description="electrical input power of the tail drive"),
    Var("AFC", "MotorCurrentHead", "A", ua.VariantType.Double, math.nan, "input", description="current of one head-drive motor, instead of the powers: P = n sqrt(3) U I cos phi, n the head motors"),
    Var("AFC", "MotorCurrentTail", "A", ua.VariantType.Double, math.nan, "input", description="current of one tail-drive motor"),
    Var("AFC", "MotorVoltage", "V", ua.VariantType.Double, math.nan, "input", description="line-to-line voltage U of the motors (unset: drives.motor_voltage_v)"),
    Var("AFC", "MotorPowerFactor", "-", ua.VariantType.Double, math.nan, "input", description="cos phi of the motors (unset: drives.motor_power_factor)"),
    Var("AFC", "DeliveredFlow", "t/h", ua.VariantType.Double, math.nan, "input", description="belt scale at the head (stored, not used by the model)"),
    Var("AFC", "AFCState", "-", ua.VariantType.Int32, 0, "advice", description="0 STOPPED, 1 RUNNING, 2 REVERSE (OPC 40563-2 AFCState)"),
    Var("AFC", "Load", "%", ua.VariantType.Double, 0.0, "advice", description="trough utilisation max M / q_max (OPC 40563-2 Load)"),
    Var("Advice", "LoadProfile", "kg/m", ua.VariantType.Double, [0.0], "advice", array=True, description="estimated load M(x)"),
    Var("Advice", "LoadProfileGrid", "m", ua.VariantType.Double, [0.0], "advice", array=True, description="positions of LoadProfile"),
    Var("Advice", "CoalOnConveyor", "t", ua.VariantType.Double, 0.0, "advice"),
    Var("Advice", "CoalPastTail", "t", ua.VariantType.Double, 0.0, "advice",
        description="coal a reversed chain carried past the tail since the start (it leaves the conveyor there)"),
    Var("Advice", "TroughUtilisation", "%", ua.VariantType.Double, 0.0, "advice"),
    Var("Advice", "RecommendedChainSpeed", "m/s", ua.VariantType.Double, math.nan, "advice", description="load-following chain speed (MODEL §14)"),
    Var("Advice", "PredictedPower", "kW", ua.VariantType.Double, math.nan, "advice"),
    Var("Advice", "PassEnergy", "kWh", ua.VariantType.Double, 0.0, "advice"),
    Var("Advice", "PassCoal", "t", ua.VariantType.Double, 0.0, "advice"),
    Var("Advice", "SpecificEnergy", "kWh/t", ua.VariantType.Double, math.nan, "advice"),
    Var("Advice", "PowerResidual", "kW", ua.VariantType.Double, math.nan, "advice", description="measured - predicted power"),
    Var("Advice", "PowerResidualMean", "kW", ua.VariantType.Double, math.nan, "advice"),
    Var("Advice", "ResidualAlarm", "-", ua.VariantType.Boolean, False, "advice"),
    Var("Advice", "Warnings", "-", ua.VariantType.String, [""], "advice", array=True, description="exceeded checks (MODEL §6.4)"),
    Var("Advice", "TelemetryStatus", "-", ua.VariantType.String, "waiting", "advice", description="quality of the last sample"),
    Var("Advice", "ModelTime", "s", ua.VariantType.Double, math.nan, "advice", description="event time of the state (source timestamp, s since 1970)"),
    Var("Settings", "ResidualBand", "kW", ua.VariantType.Double, math.nan, "setting", description="alarm band of the residual's moving mean"),
)
_EU = ua.QualifiedName("EngineeringUnits", 0)
WRITERS = {"input": Role.TELEMETRY, "setting": Role.ENGINEER}


class _Users(UserManager):
    """Logins against the users file. Without ``insecure``, a session on a channel without a client
    certificate (security policy None, which no endpoint offers but a client may still open for
    discovery) is refused with BadSecurityPolicyRejected."""

    def __init__(self, users: dict[str, UserRecord], insecure: bool):
        self.users, self.insecure = users, insecure

    def get_user(self, iserver, username=None, password=None, certificate=None):
        if not certificate and not self.insecure:  # None: no client certificate on the channel
            log.warning("refused a session on security policy None (serve --insecure allows it)")
            raise ServiceError(ua.StatusCodes.BadSecurityPolicyRejected)
        if username is None:  # anonymous (only offered when enabled)
            return User(role=UserRole.Anonymous)
        rec = self.users.get(username)
        if rec is None or password is None or not verify_password(password, rec.password_hash):
            log.warning("refused login of user %r", username)
            return None
        return User(role=UserRole.User, name=username)


class _Rules(PermissionRuleset):
    """Every authenticated session and anonymous (when enabled) may use the user services; nobody
    changes the address space. Which nodes a user may write is decided per node by the server."""

    def __init__(self):
        self._ok = set(map(ua.NodeId, USER_TYPES))

    def check_validity(self, user, action_type_id, body):
        return action_type_id in self._ok


@dataclass
class ServeConfig:
    """How to serve (see ``scraperflow serve --help``)."""

    endpoint: str = "opc.tcp://127.0.0.1:4840/scraperflow"
    users: dict[str, UserRecord] = field(default_factory=dict)
    cert: Path | None = None
    key: Path | None = None
    insecure: bool = False
    anonymous: bool = False


class SecurityConfigError(ValueError):
    """The security settings cannot be served (e.g. no certificate and no --insecure)."""


class LiveServer:
    """The advisor behind an OPC UA server. ``async with LiveServer(advisor, config) as srv: ...``."""

    def __init__(self, advisor: Advisor, config: ServeConfig, drives: DriveInputs | None = None):
        if not config.insecure and (config.cert is None or config.key is None):
            raise SecurityConfigError("Basic256Sha256 needs --cert and --key (make them with --make-cert DIR); "
                                      "policy None only with --insecure")
        self.advisor, self.config = advisor, config
        self.server = Server(user_manager=_Users(config.users, config.insecure))
        self.nodes: dict[str, object] = {}
        self._kind: dict[ua.NodeId, Var] = {}
        self._last_good: dict[str, float] = {}
        self.drives = drives if drives is not None else DriveInputs.unknown()
        self._afc_state = AFC_STATES["STOPPED"]
        self.steps = 0
        self.last_step_s = math.nan

    # ------------------------------------------------------------------------------------------
    async def start(self) -> None:
        srv, cfg = self.server, self.config
        await srv.init()
        srv.set_endpoint(cfg.endpoint)
        srv.set_server_name("scraperflow live advisory")
        await srv.set_application_uri(APPLICATION_URI)
        policies = [ua.SecurityPolicyType.Basic256Sha256_SignAndEncrypt, ua.SecurityPolicyType.Basic256Sha256_Sign]
        if cfg.insecure:
            policies.append(ua.SecurityPolicyType.NoSecurity)
        if cfg.cert is not None:
            await srv.load_certificate(str(cfg.cert))
            await srv.load_private_key(str(cfg.key))
        elif not cfg.insecure:
            raise SecurityConfigError("no certificate")
        if cfg.cert is None:
            policies = [ua.SecurityPolicyType.NoSecurity]
        srv.set_security_policy(policies, permission_ruleset=_Rules())
        tokens = [ua.UserNameIdentityToken] + ([ua.AnonymousIdentityToken] if cfg.anonymous else [])
        srv.set_identity_tokens(tokens)
        await self._build()
        srv.iserver.attribute_service.write = self._guarded_write(srv.iserver.attribute_service.write)
        await srv.start()
        log.info("serving %s (policies %s; anonymous %s)", cfg.endpoint, [p.name for p in policies],
                 "read-only" if cfg.anonymous else "off")

    async def stop(self) -> None:
        await self.server.stop()

    async def __aenter__(self):
        await self.start()
        return self

    async def __aexit__(self, *exc):
        await self.stop()

    # ------------------------------------------------------------------------------------------
    async def _build(self) -> None:
        srv = self.server
        idx = await srv.register_namespace(NAMESPACE)
        base = srv.nodes.base_object_type
        types = {"Shearer": await base.add_object_type(idx, "ScraperflowShearerType"),
                 "AFC": await base.add_object_type(idx, "ScraperflowAFCType")}
        objs = {k: await srv.nodes.objects.add_object(idx, k, objecttype=t.nodeid) for k, t in types.items()}
        objs["Advice"] = await objs["AFC"].add_folder(idx, "Advice")
        objs["Settings"] = await objs["AFC"].add_folder(idx, "Settings")
        type_parent = {"Shearer": "Shearer", "AFC": "AFC", "Advice": "AFC", "Settings": "AFC"}
        band = self.advisor.s.residual_band_w / 1e3
        for v in VARIABLES:
            init = band if v.name == "ResidualBand" else v.initial
            variant = ua.Variant(init, v.vtype, is_array=v.array) if v.array else ua.Variant(init, v.vtype)
            node = await objs[v.parent].add_variable(idx, v.name, variant)
            if v.kind in WRITERS:
                await node.set_writable(True)
            await node.add_property(ua.NodeId(f"{v.parent}.{v.name}.EngineeringUnits", idx), _EU, ua.Variant(eu_information(v.unit)),
                                    datatype=ua.NodeId(ua.ObjectIds.EUInformation))
            if v.description:
                await node.write_attribute(ua.AttributeIds.Description,
                                           ua.DataValue(ua.Variant(ua.LocalizedText(v.description))))
            self.nodes[v.name] = node
            self._kind[node.nodeid] = v
            # the type declares what its instances carry (the same name, unit and data type)
            if v.parent in ("Shearer", "AFC"):
                decl = await types[type_parent[v.parent]].add_variable(idx, v.name, ua.Variant(init, v.vtype))
                await decl.add_property(ua.NodeId(f"{type_parent[v.parent]}Type.{v.name}.EngineeringUnits", idx), _EU, ua.Variant(eu_information(v.unit)),
                                        datatype=ua.NodeId(ua.ObjectIds.EUInformation))

    def _role(self, user: User) -> Role | None:
        if user is None or user.role is not UserRole.User or user.name not in self.config.users:
            return None  # anonymous: read-only
        return self.config.users[user.name].role

    def _guarded_write(self, write):
        async def guarded(params: ua.WriteParameters, user: User = User(role=UserRole.Admin)):
            if user.role is UserRole.Admin:  # the server's own writes (no remote user is ever Admin here)
                return await write(params, user=user)
            role = self._role(user)
            results: list[ua.StatusCode | None] = []
            allowed = []
            for wv in params.NodesToWrite:
                v = self._kind.get(wv.NodeId)
                if v is None or v.kind == "advice" or wv.AttributeId != ua.AttributeIds.Value:
                    results.append(ua.StatusCode(ua.StatusCodes.BadNotWritable) if v is not None
                                   else ua.StatusCode(ua.StatusCodes.BadUserAccessDenied))
                elif role is not WRITERS[v.kind]:
                    results.append(ua.StatusCode(ua.StatusCodes.BadUserAccessDenied))
                else:
                    results.append(None)
                    allowed.append(wv)
            if allowed:
                done = await write(ua.WriteParameters(NodesToWrite=allowed), user=User(role=UserRole.Admin))
                it = iter(done)
                results = [r if r is not None else next(it) for r in results]
                good = [wv for wv, r in zip(allowed, done) if r.is_good()]
                if any(self._kind[wv.NodeId].kind == "input" for wv in good):
                    await self._on_telemetry(good)
                for wv in good:
                    if self._kind[wv.NodeId].name == "ResidualBand":
                        self._set_band(wv.Value.Value.Value)
            return results
        return guarded

    def _set_band(self, kw) -> None:
        from dataclasses import replace

        if isinstance(kw, float) and math.isfinite(kw) and kw > 0:
            self.advisor.s = replace(self.advisor.s, residual_band_w=kw * 1e3)

    # ------------------------------------------------------------------------------------------
    async def _on_telemetry(self, writes: list[ua.WriteValue]) -> None:
        values, stamps = {}, []
        for wv in writes:
            v = self._kind[wv.NodeId]
            if v.kind != "input":
                continue
            raw = wv.Value.Value.Value if wv.Value.Value is not None else None
            values[v.name] = float(raw) if isinstance(raw, (int, float)) else math.nan
            if wv.Value.SourceTimestamp is not None:
                stamps.append(wv.Value.SourceTimestamp)
        await self.feed(values, max(stamps) if stamps else None, mirror=False)

    async def feed(self, values: dict[str, float], stamp: datetime | None, *, mirror: bool = True) -> InputStatus:
        """One telemetry sample: the input values by name (address-space units) at source time ``stamp``.

        A write request and a data change pulled from the mine's server (``--source``) both end
        here. ``mirror``: also write the values into the input nodes (a write request has done so).
        Returns the sample's status; the advice is published before this returns.
        """
        t0 = time.perf_counter()
        vals = dict(self._last_good)
        for name, value in values.items():
            for alt in ALTERNATIVES.get(name, ()):
                vals.pop(alt, None)
            vals[name] = value
        if mirror:
            for name, value in values.items():
                await self._write(name, float(value), stamp)
        detail = ""
        chain = math.nan
        if stamp is None:  # event time needs the source's timestamp; the server clock is never used
            status = InputStatus.OUT_OF_ORDER
            detail = "no_source_timestamp"
            advice = self.advisor.last_advice
        else:
            t = stamp.replace(tzinfo=stamp.tzinfo or timezone.utc).timestamp()
            try:
                sample = sample_from_inputs(vals, t, self.drives)
            except MissingDriveKeyError as err:
                status, advice = InputStatus.MISSING_SCENARIO_KEY, self.advisor.last_advice
                detail = f"{status.value}: {', '.join(err.keys)}"
                self.advisor.last_advice = replace_status(advice, status)
            else:
                chain = sample.chain_speed_m_per_s
                try:
                    advice = self.advisor.step(sample, now_s=time.time())
                    status = advice.status
                except Exception:  # noqa: BLE001 - bad telemetry never stops the server
                    log.exception("the model failed on a sample; state held")
                    status, advice = InputStatus.MODEL_ERROR, self.advisor.last_advice
        if math.isfinite(chain):
            self._afc_state = afc_state(chain)
        if status.is_bad or stamp is None:
            code = _BAD.get(status, ua.StatusCodes.BadInvalidTimestamp)
            for name in values:
                await self.server.write_attribute_value(self.nodes[name].nodeid, ua.DataValue(
                    StatusCode=ua.StatusCode(code), SourceTimestamp=stamp))
            await self._write("TelemetryStatus", detail or status.value)
            await self._write("AFCState", self._afc_state, stamp)
        else:
            for name in values:
                for alt in ALTERNATIVES.get(name, ()):
                    self._last_good.pop(alt, None)
                self._last_good[name] = vals[name]
            await self._publish(advice, stamp)
        self.steps += 1
        self.last_step_s = time.perf_counter() - t0
        return status

    async def _write(self, name: str, value, stamp: datetime | None = None) -> None:
        v = next(x for x in VARIABLES if x.name == name)
        variant = ua.Variant(value, v.vtype, is_array=v.array) if v.array else ua.Variant(value, v.vtype)
        await self.server.write_attribute_value(self.nodes[name].nodeid,
                                                ua.DataValue(variant, SourceTimestamp=stamp,
                                                             ServerTimestamp=datetime.now(timezone.utc)))

    async def _publish(self, a: Advice, stamp: datetime) -> None:
        state = self._afc_state
        kw = lambda w: float(w) / 1e3  # noqa: E731
        for name, value in (
                ("AFCState", state), ("Load", a.trough_utilisation_pct),
                ("LoadProfile", [float(m) for m in a.load_kg_per_m]), ("LoadProfileGrid", [float(x) for x in a.grid_m]),
                ("CoalOnConveyor", a.coal_on_conveyor_t), ("CoalPastTail", a.past_tail_t),
                ("TroughUtilisation", a.trough_utilisation_pct),
                ("RecommendedChainSpeed", a.recommended_chain_speed_m_per_s), ("PredictedPower", kw(a.predicted_power_w)),
                ("PassEnergy", a.pass_energy_kwh), ("PassCoal", a.pass_coal_t),
                ("SpecificEnergy", a.specific_energy_kwh_per_t), ("PowerResidual", kw(a.residual_w)),
                ("PowerResidualMean", kw(a.residual_mean_w)), ("ResidualAlarm", bool(a.residual_alarm)),
                ("Warnings", list(a.warnings) or [""]), ("TelemetryStatus", a.status.value),
                ("ModelTime", a.time_s)):
            await self._write(name, value, stamp)


def make_certificate(directory: str | Path, host: str = "127.0.0.1") -> tuple[Path, Path]:
    """Write a self-signed application certificate (DER) and its private key (PEM) into ``directory``.

    Returns (certificate, key). The certificate names :data:`APPLICATION_URI`, the host and this
    machine's name; valid for one year (asyncua's helper, the ``cryptography`` package).
    """
    from cryptography import x509
    from cryptography.x509.oid import ExtendedKeyUsageOID

    from asyncua.crypto.cert_gen import (dump_private_key_as_pem, generate_private_key,
                                         generate_self_signed_app_certificate)
    from cryptography.hazmat.primitives import serialization
    import ipaddress

    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    key = generate_private_key()
    sans: list[x509.GeneralName] = [x509.UniformResourceIdentifier(APPLICATION_URI),
                                    x509.DNSName(socket.gethostname())]
    try:
        sans.append(x509.IPAddress(ipaddress.ip_address(host)))
    except ValueError:
        sans.append(x509.DNSName(host))
    cert = generate_self_signed_app_certificate(key, "scraperflow live advisory", {}, sans,
                                                extended=[ExtendedKeyUsageOID.SERVER_AUTH])
    cert_path, key_path = d / "server-cert.der", d / "server-key.pem"
    key_path.write_bytes(dump_private_key_as_pem(key))
    key_path.chmod(0o600)
    cert_path.write_bytes(cert.public_bytes(serialization.Encoding.DER))
    return cert_path, key_path


async def serve_until(server: LiveServer, stop: asyncio.Event) -> None:
    """Run ``server`` until ``stop`` is set, then stop it."""
    async with server:
        await stop.wait()
