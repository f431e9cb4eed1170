"""End to end: ``scraperflow serve`` as a process, ``scraperflow replay`` into it, a clean stop on SIGTERM."""

from __future__ import annotations

import os
import selectors
import signal
import subprocess
import sys
import time

import pytest

from scraperflow.live.telemetry import pass_log
from scraperflow.model import run_pass
from scraperflow.scenario import case_study

from .conftest import free_port  # noqa: TID252

CLI = [sys.executable, "-m", "scraperflow"]


def _wait_for_line(proc, text: str, timeout_s: float) -> str:
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    seen = ""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if sel.select(timeout=0.5):
            line = proc.stdout.readline()
            if not line:
                break
            seen += line
            if text in line:
                return seen
    raise AssertionError(f"no {text!r} within {timeout_s} s; output so far: {seen!r}")


def test_serve_replay_sigterm(tmp_path):
    pki = tmp_path / "pki"
    r = subprocess.run(CLI + ["-q", "serve", "--make-cert", str(pki)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout == "" and r.stderr == ""  # -q
    cert, key = pki / "server-cert.der", pki / "server-key.pem"
    assert cert.is_file() and key.is_file()
    h = subprocess.run(CLI + ["serve", "--hash-password"], input="face-plc-pw\n", capture_output=True, text=True,
                       timeout=60)
    assert h.returncode == 0 and h.stdout.startswith("scrypt$")
    users = tmp_path / "users.toml"
    users.write_text(f'[users.plc]\nrole = "telemetry"\npassword = "{h.stdout.strip()}"\n')
    log = tmp_path / "pass.csv"
    sc = case_study()
    pass_log(sc, dt_s=20.0).to_csv(log, index=False)
    ep = f"opc.tcp://127.0.0.1:{free_port()}/scraperflow"
    srv = subprocess.Popen(CLI + ["serve", "--endpoint", ep, "--users", str(users), "--cert", str(cert), "--key",
                                  str(key)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for_line(srv, "serving", 60)
        env = dict(os.environ, SCRAPERFLOW_PASSWORD="wrong")
        bad = subprocess.run(CLI + ["replay", str(log), "--to", ep, "--user", "plc", "--speed", "0"],
                             capture_output=True, text=True, timeout=60, env=env)
        assert bad.returncode == 2 and "BadUserAccessDenied" in bad.stderr
        env["SCRAPERFLOW_PASSWORD"] = "face-plc-pw"
        rep = subprocess.run(CLI + ["replay", str(log), "--to", ep, "--user", "plc", "--speed", "0"],
                             capture_output=True, text=True, timeout=60, env=env)
        assert rep.returncode == 0, rep.stderr
        assert "(0 marked Bad)" in rep.stdout
        kwh = float(rep.stdout.split("pass energy ")[1].split(" kWh")[0])
        assert kwh == pytest.approx(run_pass(sc).energy_j / 3.6e6, rel=5e-3)
        # -q: nothing printed (the samples, now older than the state, are marked Bad and the replay still exits 0)
        quiet = subprocess.run(CLI + ["-q", "replay", str(log), "--to", ep, "--user", "plc", "--speed", "0"],
                               capture_output=True, text=True, timeout=60, env=env)
        assert quiet.returncode == 0 and quiet.stdout == "" and quiet.stderr == "", (quiet.stdout, quiet.stderr)
        srv.send_signal(signal.SIGTERM)
        out, err = srv.communicate(timeout=20)
    finally:
        if srv.poll() is None:
            srv.kill()
            srv.communicate(timeout=10)
    assert srv.returncode == 0, err
    assert "stopping after" in out and "Traceback" not in err
