"""``scraperflow serve`` (the live advisory as an OPC UA server) and ``scraperflow replay`` (a drive log into it).

Both need the optional ``live`` extra (asyncua): ``pip install 'scraperflow[live]'``. docs/live.md.
"""

from __future__ import annotations

import asyncio
import math
import os
import signal
import sys
from pathlib import Path

import click

from scraperflow.cli import _ui, main
from scraperflow.errors import InputError

_ENDPOINT = "opc.tcp://127.0.0.1:4840/scraperflow"


def _need_asyncua():
    try:
        import asyncua  # noqa: F401
    except ModuleNotFoundError:
        raise InputError("the live commands need asyncua: pip install 'scraperflow[live]'") from None


def _check_endpoint(endpoint: str) -> None:
    from urllib.parse import urlparse

    u = urlparse(endpoint)
    if u.scheme != "opc.tcp" or not u.hostname or not u.port:
        raise InputError(f"--endpoint: expected opc.tcp://HOST:PORT/PATH, got {endpoint!r}")


@main.command()
@click.argument("scenario_file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--endpoint", default=_ENDPOINT, show_default=True, help="Endpoint URL to serve.")
@click.option("--users", "users_file", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Users file (TOML: [users.NAME] role, password hash; see --hash-password).")
@click.option("--cert", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Application certificate (DER) for Basic256Sha256.")
@click.option("--key", type=click.Path(dir_okay=False, path_type=Path), default=None, help="Its private key (PEM).")
@click.option("--make-cert", "make_cert", type=click.Path(file_okay=False, path_type=Path), default=None,
              metavar="DIR", help="Write a self-signed certificate and key into DIR and exit.")
@click.option("--insecure", is_flag=True, default=False, help="Also offer security policy None (tests, demos).")
@click.option("--anonymous", is_flag=True, default=False, help="Allow anonymous sessions (read-only).")
@click.option("--stale-limit-s", type=float, default=30.0, show_default=True,
              help="A sample older than this against the server clock is stale [s].")
@click.option("--residual-band-kw", type=float, default=100.0, show_default=True,
              help="Alarm band of the power residual's moving mean [kW] (the calibration's).")
@click.option("--residual-window-s", type=float, default=60.0, show_default=True,
              help="Length of the residual's moving mean [s].")
@click.option("--hash-password", is_flag=True, default=False,
              help="Read a password on stdin, print its hash for the users file, and exit.")
@click.option("--source", "source", default=None, metavar="ENDPOINT",
              help="Pull telemetry as a client from this OPC UA server (the mine's), with --node-map.")
@click.option("--node-map", "node_map_file", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="TOML: which node of --source is which input, its unit, and [source] security (docs/live.md).")
def serve(scenario_file, endpoint, users_file, cert, key, make_cert, insecure, anonymous, stale_limit_s,
          residual_band_kw, residual_window_s, hash_password, source, node_map_file):
    """Serve the live advisory of SCENARIO (default: the embedded case study) over OPC UA.

    Telemetry (shearer position, chain speed or VFD frequency, drive power or motor currents) is
    written by a client with the telemetry role, or pulled from the mine's server with --source
    and --node-map; the advice (load profile, recommended chain speed, power, energy) is
    read-only. Runs until SIGTERM or Ctrl-C, then stops cleanly (exit 0).
    """
    if hash_password:
        from scraperflow.live.users import hash_password as _hash

        pw = sys.stdin.readline().rstrip("\n")
        try:
            click.echo(_hash(pw))  # product: the hash is the output, printed under -q too
        except ValueError as err:
            raise InputError(f"--hash-password: {err}") from None
        return 0
    _need_asyncua()
    from scraperflow.live.server import make_certificate

    _check_endpoint(endpoint)
    if make_cert is not None:
        from urllib.parse import urlparse

        c, k = make_certificate(make_cert, host=urlparse(endpoint).hostname)
        _ui.echo(f"wrote {c} and {k}")
        return 0
    if (cert is None) != (key is None):
        raise InputError("--cert and --key go together")
    if cert is None and not insecure:
        raise InputError("--cert/--key: Basic256Sha256 needs a certificate (make one with --make-cert DIR); "
                         "policy None only with --insecure")
    if (source is None) != (node_map_file is None):
        raise InputError("--source and --node-map go together")
    if source is not None:
        _check_endpoint(source)
    for name, p in (("--cert", cert), ("--key", key), ("--users", users_file), ("--node-map", node_map_file)):
        if p is not None and not p.is_file():
            raise InputError(f"{name}: file not found: {p}")
    for name, v in (("--stale-limit-s [s]", stale_limit_s), ("--residual-band-kw [kW]", residual_band_kw),
                    ("--residual-window-s [s]", residual_window_s)):
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"{name} must be finite and > 0, got {v}")
    from scraperflow.live import advisor_for
    from scraperflow.live.inputs import DriveInputs
    from scraperflow.live.server import LiveServer, ServeConfig
    from scraperflow.live.users import load_users
    from scraperflow.scenario import load_scenario

    node_map = None
    if node_map_file is not None:
        from scraperflow.live.source import load_node_map

        node_map = load_node_map(node_map_file, insecure=insecure)
    users = load_users(users_file) if users_file is not None else {}
    if not users and not anonymous:
        raise InputError("--users: no users, and anonymous access is off: nobody could connect")
    scenario = load_scenario(scenario_file)
    advisor = advisor_for(scenario, stale_limit_s=stale_limit_s,
                          residual_band_w=residual_band_kw * 1e3, residual_window_s=residual_window_s)
    server = LiveServer(advisor, ServeConfig(endpoint=endpoint, users=users, cert=cert, key=key, insecure=insecure,
                                             anonymous=anonymous), drives=DriveInputs.of(scenario))

    async def run():
        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for s in (signal.SIGTERM, signal.SIGINT):
            loop.add_signal_handler(s, stop.set)
        feed = None
        if node_map is not None:
            from scraperflow.live.source import SourceFeed

            feed = SourceFeed(server, source, node_map)
            try:
                await feed.connect()  # every mapped node resolved before serving (NodeMapError names a missing one)
            except (OSError, asyncio.TimeoutError, ua.UaError) as err:
                raise InputError(f"--source {source}: cannot connect: {type(err).__name__}: {err}") from None
        async with server:
            if feed is not None:
                await feed.start()
            _ui.echo(f"serving {endpoint}" + (f" (telemetry from {source})" if feed else ""), err=False)
            sys.stdout.flush()
            await stop.wait()
            if feed is not None:
                await feed.stop()
            _ui.echo(f"stopping after {server.steps} telemetry steps")

    from asyncua import ua

    try:
        asyncio.run(run())
    except OSError as err:  # the port is taken, the address is not local, ...
        raise InputError(f"--endpoint {endpoint}: cannot serve: {err}") from None
    return 0


@main.command()
@click.argument("log_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--to", "endpoint", required=True, help="Endpoint of a scraperflow serve.")
@click.option("--speed", type=float, default=1.0, show_default=True,
              help="Pace as a multiple of real time (0: as fast as the server answers).")
@click.option("--user", default=None, help="User with the telemetry role (password from SCRAPERFLOW_PASSWORD, "
                                           "else prompted).")
@click.option("--mode", type=click.Choice(["sign-and-encrypt", "sign", "none"]), default="sign-and-encrypt",
              show_default=True, help="Message security (none: only an --insecure server takes it).")
@click.option("--cert", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Client certificate (DER); default a fresh self-signed one.")
@click.option("--key", type=click.Path(dir_okay=False, path_type=Path), default=None, help="Its private key (PEM).")
@click.option("--chain-speed-m-per-min", type=float, default=None,
              help="Chain speed where the log has none [m/min] (default the case study's).")
def replay(log_file, endpoint, speed, user, mode, cert, key, chain_speed_m_per_min):
    """Play the drive log LOG_FILE (any format calibrate reads) into a live server as telemetry."""
    _need_asyncua()
    _check_endpoint(endpoint)
    if not (speed >= 0 and not math.isnan(speed)):
        raise InputError(f"--speed [-] must be >= 0, got {speed}")
    from scraperflow.calibrate.log import read_log
    from scraperflow.live.replay import LiveClient, Mode, replay as _replay
    from scraperflow.live.telemetry import samples_from_log
    from scraperflow.scenario import case_study

    log = read_log(log_file)
    vj = (chain_speed_m_per_min if chain_speed_m_per_min is not None
          else case_study().speeds.chain_speed_m_per_min) / 60.0
    samples = samples_from_log(log, vj)
    password = None
    if user is not None:
        password = os.environ.get("SCRAPERFLOW_PASSWORD")
        if password is None:
            password = click.prompt(f"password of {user}", hide_input=True, err=True)
    m = {"sign-and-encrypt": Mode.SIGN_AND_ENCRYPT, "sign": Mode.SIGN, "none": Mode.NONE}[mode]

    async def run():
        async with LiveClient(endpoint, user, password, mode=m, cert=cert, key=key) as c:
            res = await _replay(samples, c, speed=speed)
            return res, await c.advice()

    from asyncua import ua

    try:
        res, adv = asyncio.run(run())
    except ua.uaerrors.UaStatusCodeError as err:
        raise InputError(f"--to {endpoint}: refused: {type(err).__name__}: {err}") from None
    except (OSError, asyncio.TimeoutError, ua.UaError) as err:
        raise InputError(f"--to {endpoint}: cannot replay: {type(err).__name__}: {err}") from None
    _ui.echo(f"sent {res.sent} samples ({res.bad} marked Bad) in {res.wall_s:.1f} s")
    _ui.echo(f"pass energy {adv['PassEnergy']:.2f} kWh, {adv['SpecificEnergy']:.4f} kWh/t; recommended chain speed "
             f"{adv['RecommendedChainSpeed'] * 60:.1f} m/min; predicted power {adv['PredictedPower']:.0f} kW")
    return 0
