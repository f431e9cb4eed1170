"""Live servers for the tests: real asyncua servers on 127.0.0.1, free ports, in a background thread."""

from __future__ import annotations

import asyncio
import socket
import threading

import pytest

pytest.importorskip("asyncua")

from scraperflow.live import advisor_for  # noqa: E402
from scraperflow.live.server import LiveServer, ServeConfig, make_certificate  # noqa: E402
from scraperflow.live.users import Role, UserRecord, hash_password  # noqa: E402
from scraperflow.scenario import case_study  # noqa: E402

PASSWORDS = {"plc": "plc-secret", "eng": "eng-secret", "ro": "ro-secret"}
ROLES = {"plc": Role.TELEMETRY, "eng": Role.ENGINEER, "ro": Role.READONLY}


async def serve_and(scenario, drives, body):
    """Run ``await body(endpoint, server)`` against a LiveServer (insecure; users plc/ro, password NAME-pw)
    in the caller's event loop; stopped when ``body`` returns."""
    from scraperflow.live.server import LiveServer, ServeConfig

    ep = f"opc.tcp://127.0.0.1:{free_port()}/scraperflow"
    users = {n: UserRecord(n, r, hash_password(n + "-pw")) for n, r in (("plc", Role.TELEMETRY), ("ro", Role.READONLY))}
    srv = LiveServer(advisor_for(scenario), ServeConfig(endpoint=ep, users=users, insecure=True), drives=drives)
    async with srv:
        return await body(ep, srv)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ServerThread:
    """LiveServers run by one event loop in a daemon thread; stopped at teardown (bounded waits)."""

    def __init__(self, configs: dict[str, ServeConfig]):
        self.configs = configs
        self.servers: dict[str, LiveServer] = {}
        self.loop = asyncio.new_event_loop()
        self._ready = threading.Event()
        self._stop: asyncio.Event | None = None
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        asyncio.set_event_loop(self.loop)
        self.loop.run_until_complete(self._main())

    async def _main(self):
        self._stop = asyncio.Event()
        try:
            for name, cfg in self.configs.items():
                srv = LiveServer(advisor_for(case_study()), cfg)
                await srv.start()
                self.servers[name] = srv
        except BaseException as err:  # noqa: BLE001 - reported to the test
            self.error = err
            self._ready.set()
            return
        self._ready.set()
        await self._stop.wait()
        for srv in self.servers.values():
            await asyncio.wait_for(srv.stop(), 10)

    def __enter__(self):
        self.thread.start()
        assert self._ready.wait(60), "servers did not start within 60 s"
        if self.error is not None:
            raise self.error
        return self

    def __exit__(self, *exc):
        self.loop.call_soon_threadsafe(self._stop.set)
        self.thread.join(20)


@pytest.fixture(scope="session")
def certs(tmp_path_factory):
    return make_certificate(tmp_path_factory.mktemp("pki"))


@pytest.fixture(scope="session")
def users():
    return {n: UserRecord(n, ROLES[n], hash_password(pw)) for n, pw in PASSWORDS.items()}


@pytest.fixture(scope="module")
def servers(certs, users):
    cert, key = certs
    eps = {k: f"opc.tcp://127.0.0.1:{free_port()}/scraperflow" for k in ("strict", "anon", "insecure")}
    cfgs = {"strict": ServeConfig(endpoint=eps["strict"], users=users, cert=cert, key=key),
            "anon": ServeConfig(endpoint=eps["anon"], users=users, cert=cert, key=key, anonymous=True),
            "insecure": ServeConfig(endpoint=eps["insecure"], users=users, cert=cert, key=key, insecure=True)}
    with ServerThread(cfgs) as th:
        yield {k: (cfgs[k].endpoint, th.servers[k]) for k in cfgs}
