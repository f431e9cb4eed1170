"""Live advisory benchmark: write-to-advice latency with 10 subscribers, and RSS drift over a replayed shift.

Starts ``scraperflow serve`` (the case study, 340 m face) as a subprocess on 127.0.0.1 (free port,
Basic256Sha256 SignAndEncrypt, users from a throwaway users file), then:

1. **Latency.** 10 read-only clients subscribe (publishing interval 10 ms) to ModelTime,
   RecommendedChainSpeed, PredictedPower, PassEnergy and the LoadProfile array; a telemetry client
   writes 1 Hz telemetry (1 s of event time per sample) of a pass, paced at ``--rate`` samples per
   wall second (default 10: the server is idle between samples, as at 1 Hz, and the run is 10×
   shorter). Per sample: the write round trip (the server updates the advice before it answers)
   and, per subscriber, the time from the write to the notification of the new ModelTime. p50, p99.
2. **Memory.** A shuttle shift (passes at 6 m/min with 60 s reversals, 1 Hz) replayed at ``--speed``
   (default 100×) for ``--hours`` simulated hours (default 1.0; the issue's 8 h at 100× is 288 s,
   ``--hours 8``); the server's RSS (/proc/PID/status VmRSS) every 10 simulated minutes; drift =
   least-squares slope over the second half [MB per simulated hour].

Run: ``.venv/bin/python benchmarks/bench_live.py [--samples 600] [--rate 10] [--hours 1] [--speed 100]``
"""

from __future__ import annotations

import argparse
import asyncio
import os
import selectors
import signal
import socket
import subprocess
import sys
import tempfile
import time
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np

from scraperflow.live import Sample
from scraperflow.live.replay import LiveClient
from scraperflow.live.users import hash_password

L, VQ, VJ = 340.0, 0.1, 40 / 60  # face [m], haulage 6 m/min, chain 40 m/min [m/s]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return float(line.split()[1]) / 1024.0
    return float("nan")


def shuttle(t: np.ndarray) -> np.ndarray:
    """Shearer position of a shuttle: L→0, 60 s stop, 0→L, 60 s stop, ... [m]."""
    t_pass = L / VQ
    period = 2 * (t_pass + 60.0)
    tau = np.mod(t, period)
    x = np.where(tau < t_pass, L - VQ * tau, 0.0)
    up = tau - (t_pass + 60.0)
    x = np.where((up >= 0) & (up < t_pass), VQ * up, x)
    return np.where(up >= t_pass, L, x)


def start_server(tmp: Path):
    py = [sys.executable, "-m", "scraperflow"]
    subprocess.run(py + ["serve", "--make-cert", str(tmp / "pki")], check=True, capture_output=True, timeout=120)
    users = tmp / "users.toml"
    users.write_text(f'[users.plc]\nrole = "telemetry"\npassword = "{hash_password("plc")}"\n'
                     f'[users.ro]\nrole = "readonly"\npassword = "{hash_password("ro")}"\n')
    ep = f"opc.tcp://127.0.0.1:{free_port()}/scraperflow"
    proc = subprocess.Popen(py + ["serve", "--endpoint", ep, "--users", str(users), "--cert",
                                  str(tmp / "pki" / "server-cert.der"), "--key", str(tmp / "pki" / "server-key.pem"),
                                  "--stale-limit-s", "1e9"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    end = time.monotonic() + 120
    while time.monotonic() < end:
        if sel.select(0.5) and "serving" in proc.stdout.readline():
            return proc, ep
        if proc.poll() is not None:
            break
    proc.kill()
    raise RuntimeError(f"server did not start: {proc.stderr.read()}")


class _Sink:
    """Arrival time of each new ModelTime value (the other subscribed variables are only carried)."""

    def __init__(self, node):
        self.node = node
        self.seen: dict[float, float] = {}

    def datachange_notification(self, node, val, data):
        if node == self.node and isinstance(val, float):
            self.seen.setdefault(round(val, 3), time.perf_counter())


async def latency(ep: str, n: int, rate: float, subscribers: int, epoch: datetime):
    subs = []
    try:
        for _ in range(subscribers):
            c = LiveClient(ep, "ro", "ro")
            await c.__aenter__()
            sink = _Sink(c.nodes["ModelTime"])
            sub = await c.client.create_subscription(10, sink)
            await sub.subscribe_data_change([c.nodes[k] for k in ("ModelTime", "RecommendedChainSpeed",
                                                                  "PredictedPower", "PassEnergy", "LoadProfile")])
            subs.append((c, sink, sub))
        async with LiveClient(ep, "plc", "plc") as w:
            sent, rtt = {}, []
            t0 = time.perf_counter()
            for k in range(n):
                wait = t0 + k / rate - time.perf_counter()
                if wait > 0:
                    await asyncio.sleep(wait)
                s = Sample(float(k), float(L - VQ * k), VJ, 500e3)
                key = round((epoch + timedelta(seconds=float(k))).timestamp(), 3)
                a = time.perf_counter()
                await w.send(s, epoch)
                rtt.append(time.perf_counter() - a)
                sent[key] = a
            await asyncio.sleep(1.0)
        notif = [seen - sent[key] for _, sink, _ in subs for key, seen in sink.seen.items() if key in sent]
        missing = subscribers * n - len(notif)
        return np.array(rtt), np.array(notif), missing
    finally:
        for c, _, sub in subs:
            await sub.delete()
            await c.__aexit__(None, None, None)


async def shift(ep: str, pid: int, hours: float, speed: float, epoch: datetime):
    n = int(hours * 3600)
    x = shuttle(np.arange(n, dtype=float))
    rss_t, rss = [0.0], [rss_mb(pid)]
    async with LiveClient(ep, "plc", "plc") as w:
        t0 = time.perf_counter()
        for k in range(n):
            wait = t0 + k / speed - time.perf_counter()
            if wait > 0:
                await asyncio.sleep(wait)
            await w.send(Sample(float(k), float(x[k]), VJ, 500e3), epoch)
            if (k + 1) % 600 == 0:
                rss_t.append((k + 1) / 3600.0)
                rss.append(rss_mb(pid))
            if k == 1:
                first_ok = await w.nodes["TelemetryStatus"].read_value()
        wall = time.perf_counter() - t0
        adv = await w.advice()
        adv["first_status"] = first_ok
    return np.array(rss_t), np.array(rss), wall, adv


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=600)
    ap.add_argument("--rate", type=float, default=10.0, help="latency run: samples per wall second")
    ap.add_argument("--subscribers", type=int, default=10)
    ap.add_argument("--hours", type=float, default=1.0, help="simulated hours of the shift replay")
    ap.add_argument("--speed", type=float, default=100.0, help="shift replay pace (× real time)")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-live-") as d:
        proc, ep = start_server(Path(d))
        try:
            print(f"server pid {proc.pid} at {ep}; RSS at start {rss_mb(proc.pid):.1f} MB; cores {os.cpu_count()}, "
                  f"load average {os.getloadavg()[0]:.2f}")
            epoch = datetime.now(timezone.utc)
            rtt, notif, missing = asyncio.run(latency(ep, a.samples, a.rate, a.subscribers, epoch))
            ms = lambda v, q: 1e3 * float(np.percentile(v, q))  # noqa: E731
            print(f"latency, {a.samples} samples of 1 Hz telemetry at {a.rate:g}/s wall, {a.subscribers} subscribers "
                  "(SignAndEncrypt):")
            print(f"  write round trip (advice updated before the reply): p50 {ms(rtt, 50):.1f} ms, "
                  f"p99 {ms(rtt, 99):.1f} ms, max {1e3 * rtt.max():.1f} ms")
            print(f"  write -> subscriber notification of the new advice: p50 {ms(notif, 50):.1f} ms, "
                  f"p99 {ms(notif, 99):.1f} ms, max {1e3 * notif.max():.1f} ms "
                  f"({notif.size} notifications, {missing} coalesced or missing)")
            # the shift continues in event time after the latency run (a new shearer position: one jump)
            later = max(datetime.now(timezone.utc), epoch + timedelta(seconds=a.samples + 1))
            t, rss, wall, adv = asyncio.run(shift(ep, proc.pid, a.hours, a.speed, later))
            half = t >= t[-1] / 2
            slope = float(np.polyfit(t[half], rss[half], 1)[0]) if half.sum() >= 2 else float("nan")
            print(f"shift replay: {a.hours:g} simulated h at {a.speed:g}x in {wall:.0f} s wall; RSS "
                  + ", ".join(f"{v:.1f}" for v in rss) + " MB (every 10 simulated min)")
            print(f"  RSS drift over the second half: {slope:+.2f} MB per simulated hour "
                  f"(8 h extrapolated: {8 * slope:+.1f} MB); status after the 2nd sample {adv['first_status']}, final "
                  f"{adv['TelemetryStatus']}, "
                  f"pass energy {adv['PassEnergy']:.1f} kWh")
        finally:
            proc.send_signal(signal.SIGTERM)
            try:
                _, err = proc.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                _, err = proc.communicate()
            print(f"server exit code {proc.returncode}")
            errors = [ln for ln in err.splitlines() if "Error" in ln or "Traceback" in ln]
            if errors:
                print("server stderr:\n  " + "\n  ".join(errors[:20]))


if __name__ == "__main__":
    main()
