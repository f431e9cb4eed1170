"""Calibration benchmark: a one-pass log of 1 Hz × 1 h on the case-study face (340 m).

Synthesises the log (one pass at 5.4–6 m/min, chain 34–56 m/min, AR(1) noise 10 kW, 2 gaps) on the
default case study (flight-spill transport; ``--constant-ratio`` for the constant ratio ξ = 1),
writes it as CSV, then times ``scraperflow calibrate`` stage by stage: read, model (finite
volumes along the logged path), fit (feasible GLS and the prewhitened HAC intervals, 400 draws of θ),
shares (no-load share and drive split with their intervals), figures and files. Target: ≤ 10 s in total on the project machine (2 cores).

Run: ``.venv/bin/python benchmarks/bench_calibrate.py [--bootstrap 400] [--delivered] [--constant-ratio] [--shift]``

With ``--shift`` the log is an 8-hour shift at 1 Hz instead, as a historian exports it: 13 passes of
3–5 haulage pieces (3–10 m/min) on ``examples/logs/shift_face.toml``, motor currents, the VFD
frequency and the shield number in the long format with a tag map (what ``calibrate --synthesize
--long-format --passes 13 --dt-s 1 --per-drive`` writes); the issue's target is ≤ 10 s.

With ``--delivered`` the speed ratio of the transport model is fitted on the delivered flow too: β
(true 0.8; M* and δ held) with flight spill, ξ (true 0.9) with the constant ratio. Wall times are
printed with the process CPU time and the load average (the machine is shared).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--bootstrap", type=int, default=400)
    ap.add_argument("--delivered", action="store_true", help="also fit ξ or β on a logged delivered flow")
    ap.add_argument("--constant-ratio", action="store_true", help="the case study with the constant ratio ξ = 1")
    ap.add_argument("--shift", action="store_true", help="an 8-hour shift at 1 Hz in the historian's long format")
    args = ap.parse_args()
    import os

    from scraperflow.calibrate.log import read_log
    from scraperflow.calibrate.outputs import write_outputs
    from scraperflow.calibrate.run import calibrate
    from scraperflow.calibrate.synth import SynthSettings, synthesize
    from scraperflow.scenario import case_study

    from scraperflow.adapter import drive_train
    from scraperflow.calibrate.synth import long_format
    from scraperflow.scenario import load_scenario

    if args.shift:
        scenario = load_scenario(Path(__file__).resolve().parents[1] / "examples" / "logs" / "shift_face.toml")
        settings = SynthSettings(passes=13, dt_s=1.0, per_drive=True, pieces_per_pass=(3, 5),
                                 haulage_m_per_min=(3.0, 10.0), delivered=args.delivered)
    else:
        scenario = case_study("constant_ratio" if args.constant_ratio else None)
        settings = SynthSettings(passes=1, haulage_m_per_min=(5.4, 6.0), reversal_s=120.0, delivered=args.delivered)
    ratio = {("xi_true" if args.constant_ratio else "beta_true"): (0.9 if args.constant_ratio else 0.8)} \
        if args.delivered else {}
    frame, truth = synthesize(scenario, settings, np.random.default_rng(1), theta_true=[0.3, 0.5, 0.2], **ratio)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / ("shift_long.csv" if args.shift else "one_pass.csv")
        tags = None
        if args.shift:
            long, tag_map = long_format(frame, scenario, np.random.default_rng(2))
            long.to_csv(path, index=False)
            tags = Path(tmp) / "shift_long.tags.toml"
            tags.write_text(tag_map)
        else:
            frame.to_csv(path, index=False)
        size_kb = path.stat().st_size / 1024
        t_all = time.perf_counter()
        cpu_all = time.process_time()
        t0 = time.perf_counter()
        log = read_log(path, tag_map=tags, drive_train=drive_train(scenario)) if args.shift else read_log(path)
        t_read = time.perf_counter() - t0
        result = calibrate(log, scenario, rng=np.random.default_rng(0), n_boot=args.bootstrap)
        t0 = time.perf_counter()
        write_outputs(result, Path(tmp) / "out", log_name=path.name, seed=0)
        t_out = time.perf_counter() - t0
        total = time.perf_counter() - t_all
        cpu = time.process_time() - cpu_all
    duration_h = (log.time_s[-1] - log.time_s[0]) / 3600
    print(result.transport["description"])
    print(f"log: {log.time_s.size} rows, {duration_h:.2f} h, {log.n_segments} segments, {size_kb:.0f} kB CSV")
    print("| stage | time [s] |\n|---|---|")
    stages = {"read": t_read, **result.timings_s, "figures + files": t_out}
    for k, v in stages.items():
        print(f"| {k} | {v:.3f} |")
    print(f"| **total** | **{total:.3f}** |")
    print(f"CPU time {cpu:.3f} s; load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print("target ≤ 10 s:", "met" if total <= 10 else "MISSED")
    print(f"fit: R² = {result.r2:.4f}, condition number {result.condition_number:.3g}; " + ", ".join(
        f"{e.name} {e.value:.4f} [{e.ci_low:.4f}, {e.ci_high:.4f}] (true {truth[e.name]:.4f}"
        f"; {e.status})" for e in result.parameters))
    print("derived: " + ", ".join(f"{d.name} {d.value:.4f} [{d.ci_low:.4f}, {d.ci_high:.4f}]" for d in result.derived))


if __name__ == "__main__":
    main()
