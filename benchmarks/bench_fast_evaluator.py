"""Benchmark: the fast evaluator for one speed triple, 100 (one generation) and 20 000 at once.

Goal (foundation issue, P4): ≤ 0.5 s for 20 000 triples on the case-study face, for either
transport model: constant ratio (:mod:`scraperflow.coalflow.events`, ξ = 1) and flight spill
(:mod:`scraperflow.coalflow.events_spill`, MODEL §3.5) with the physical default (the DEM
calibration: β = 0.749, M* = 0, δ = 382.8 kg/m on the case study) and with an onset that starts
at a held load (β = 0.8, M* = 83 kg/m, δ = 100 kg/m, M_e = 133 kg/m; the closure benchmarked before
0.2).

Run:  python benchmarks/bench_fast_evaluator.py [--repeat 5]

The evaluator keeps freed heap for reuse during the call (scraperflow.heap.roomy_heap, glibc
M_TOP_PAD; docs/model.md §3.5): without it a third of the flight-spill time was page faults.
Flight spill uses chunks of fast.CHUNK (1024) triples ordered by v_j/v_q.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import time

import numpy as np

from scraperflow.adapter import cut_params, mech_params
from scraperflow.coalflow.transport import FlightSpill
from scraperflow.fast import evaluate_params_batch
from scraperflow.params import TransportModel
from scraperflow.scenario import case_study


def _median_time(fn, repeat):
    """Median and best wall time, and the best CPU time of this process (robust on a shared machine) [s]."""
    times, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(times), min(times), min(cpu)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    s = case_study()  # the physical default: the DEM-calibrated flight spill
    c, p = cut_params(s), mech_params(s)
    models = {
        "constant_ratio": cut_params(case_study("constant_ratio")),
        "flight_spill": c,
        "flight_spill (M* 83, δ 100)": dataclasses.replace(c, transport_model=TransportModel.FLIGHT_SPILL,
                                                           flight_spill=FlightSpill(0.8, 83.0, 100.0)),
    }
    assert c.transport_model is TransportModel.FLIGHT_SPILL
    rng = np.random.default_rng(0)
    v = rng.uniform([2, 30, 30], [7, 100, 50], size=(20000, 3)) / 60.0
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print("| transport model | triples per call | median wall [s] | best wall [s] | best CPU [s] | per triple [µs] |")
    print("|---|---|---|---|---|---|")
    for name, cut in models.items():
        for n, rep in ((1, 200), (100, 50), (20000, args.repeat)):
            med, best, cpu = _median_time(lambda cut=cut, n=n: evaluate_params_batch(cut, p, *v[:n].T), rep)
            print(f"| {name} | {n} | {med:.4f} | {best:.4f} | {cpu:.4f} | {1e6 * med / n:.1f} |")


if __name__ == "__main__":
    main()
