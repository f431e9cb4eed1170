"""A telemetry client for the live server: connect securely, write samples, read the advice; replay a log.

``scraperflow replay LOG --to ENDPOINT`` plays a drive log (any format ``calibrate`` reads) into
the server as live telemetry: one write request per row, the row's time as the values' source
timestamp (``epoch`` + time_s), paced at ``speed`` × real time (0: as fast as the server answers).
The numbers do not depend on the pace: the server advances in event time.
"""

from __future__ import annotations

import asyncio
import math
import tempfile
import time
from dataclasses import dataclass
from datetime import datetime, timedelta, timezone
from pathlib import Path

from asyncua import Client, ua
from asyncua.crypto.security_policies import SecurityPolicyBasic256Sha256

from scraperflow.live.advisor import Sample
from scraperflow.live.server import NAMESPACE

CLIENT_URI = "urn:scraperflow:client"
#: the inputs a sample writes (browse name under its object, unit conversion from SI)
_INPUTS = (("Shearer", "Position"), ("AFC", "ChainSpeed"), ("AFC", "DrivePower"))
ADVICE = ("RecommendedChainSpeed", "PredictedPower", "PassEnergy", "PassCoal", "SpecificEnergy", "CoalOnConveyor",
          "TroughUtilisation", "PowerResidual", "PowerResidualMean", "ResidualAlarm", "TelemetryStatus", "ModelTime")


class Mode:
    SIGN_AND_ENCRYPT = ua.MessageSecurityMode.SignAndEncrypt
    SIGN = ua.MessageSecurityMode.Sign
    NONE = ua.MessageSecurityMode.None_


@dataclass(frozen=True)
class ReplayResult:
    """What a replay sent. ``bad``: samples the server marked Bad; ``wall_s``: wall-clock time [s]."""

    sent: int
    bad: int
    wall_s: float


class LiveClient:
    """A connected asyncua client with the server's nodes resolved.

    Parameters
    ----------
    endpoint : str
    user, password : str, optional
        None: anonymous.
    mode : ua.MessageSecurityMode
        SignAndEncrypt (default), Sign, or None_ (policy None: only an ``--insecure`` server takes it).
    cert, key : Path, optional
        The client's application certificate and key; default a fresh self-signed pair.
    """

    def __init__(self, endpoint: str, user: str | None = None, password: str | None = None, *,
                 mode=Mode.SIGN_AND_ENCRYPT, cert: Path | None = None, key: Path | None = None, timeout_s: float = 10.0):
        self.endpoint, self.user, self.password, self.mode = endpoint, user, password, mode
        self.cert, self.key = cert, key
        self.client = Client(endpoint, timeout=timeout_s)
        self.client.application_uri = CLIENT_URI
        self.client.session_timeout = 600_000  # what asyncua servers grant at most [ms] (no warning on connect)
        self._tmp: tempfile.TemporaryDirectory | None = None
        self.nodes: dict[str, object] = {}

    async def __aenter__(self):
        c = self.client
        if self.user is not None:
            c.set_user(self.user)
            c.set_password(self.password or "")
        if self.mode != Mode.NONE:
            cert, key = self.cert, self.key
            if cert is None:
                self._tmp = tempfile.TemporaryDirectory(prefix="scraperflow-client-")
                cert, key = await c.setup_self_signed_certificate(Path(self._tmp.name) / "client-key.pem",
                                                                  Path(self._tmp.name) / "client-cert.der")
            await c.set_security(SecurityPolicyBasic256Sha256, certificate=str(cert), private_key=str(key),
                                 mode=self.mode)
        try:
            await c.connect()
        except BaseException:
            self._cleanup()
            raise
        idx = await c.get_namespace_index(NAMESPACE)
        objects = c.nodes.objects
        for obj, name in _INPUTS + (("Shearer", "DrivingDirection"), ("Shearer", "HaulageSpeed"),
                                    ("Shearer", "DrumSpeed"), ("AFC", "DeliveredFlow"), ("AFC", "AFCState"),
                                    ("AFC", "Load")):
            self.nodes[name] = await objects.get_child([f"{idx}:{obj}", f"{idx}:{name}"])
        for name in ADVICE + ("LoadProfile", "LoadProfileGrid", "Warnings"):
            self.nodes[name] = await objects.get_child([f"{idx}:AFC", f"{idx}:Advice", f"{idx}:{name}"])
        self.nodes["ResidualBand"] = await objects.get_child([f"{idx}:AFC", f"{idx}:Settings", f"{idx}:ResidualBand"])
        return self

    async def __aexit__(self, *exc):
        try:
            await self.client.disconnect()
        finally:
            self._cleanup()

    def _cleanup(self):
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    async def send(self, sample: Sample, epoch: datetime) -> list[ua.StatusCode]:
        """Write one sample (one request; source timestamp ``epoch`` + time_s)."""
        ts = epoch + timedelta(seconds=float(sample.time_s))
        values = [sample.shearer_position_m, sample.chain_speed_m_per_s]
        nodes = [self.nodes["Position"], self.nodes["ChainSpeed"]]
        if sample.power_w is not None:
            values.append(sample.power_w / 1e3)
            nodes.append(self.nodes["DrivePower"])
        dvs = [ua.DataValue(ua.Variant(float(v), ua.VariantType.Double), SourceTimestamp=ts) for v in values]
        return await self.client.write_values(nodes, dvs)

    async def advice(self) -> dict:
        """The scalar advice by name (SI-edge units of the address space)."""
        names = list(ADVICE)
        vals = await self.client.read_values([self.nodes[n] for n in names])
        return dict(zip(names, vals))

    async def input_status(self, name: str = "Position") -> ua.StatusCode:
        """The status code of a telemetry input (Bad after a refused sample)."""
        dv = await self.nodes[name].read_data_value(raise_on_bad_status=False)
        return dv.StatusCode


async def replay(samples: list[Sample], client: LiveClient, *, speed: float = 0.0,
                 epoch: datetime | None = None, progress=None) -> ReplayResult:
    """Play ``samples`` through a connected client.

    Parameters
    ----------
    speed : float
        Pace as a multiple of real time (100: a 1-h log in 36 s); 0 or inf: as fast as possible.
    epoch : datetime, optional
        Source time of the log's t = 0 (default: now − the log's first time, so the first
        timestamps are current and not stale).
    """
    if not samples:
        return ReplayResult(0, 0, 0.0)
    t_first = float(samples[0].time_s)
    if epoch is None:
        epoch = datetime.now(timezone.utc) - timedelta(seconds=t_first)
    start = time.monotonic()
    bad = 0
    fast = not (speed > 0 and math.isfinite(speed))
    for k, s in enumerate(samples):
        if not fast:
            wait = (float(s.time_s) - t_first) / speed - (time.monotonic() - start)
            if wait > 0:
                await asyncio.sleep(wait)
        await client.send(s, epoch)
        status = await client.nodes["TelemetryStatus"].read_value()
        if status not in ("good", "waiting"):
            bad += 1
        if progress is not None:
            progress(k + 1, len(samples))
    return ReplayResult(len(samples), bad, time.monotonic() - start)
