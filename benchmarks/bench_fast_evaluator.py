"""Benchmark: the fast evaluator for one speed triple, 100 (one generation) and 20 000 at once.

Goal: ≤ 0.3 s for 20 000 triples on 2 cores for every closure (P4 was ≤ 0.5 s). The fast pass is
front tracking (MODEL §3.6, :func:`scraperflow.model.evaluate_batch`) for every closure: the
constant ratio (ξ = 1), flight spill with the physical default (the DEM calibration: β = 0.749,
M* = 0, δ = 382.8 kg/m on the case study) and with an onset that starts at a held load (β = 0.8,
M* = 83 kg/m, δ = 100 kg/m).

2026-12-24, ``python benchmarks/bench_fast_evaluator.py --repeat 5``, 2 cores, idle machine (load
average 0.4 before the runs), median wall (best CPU) for 20 000 triples, main at aa0c4db against
this branch:

| transport model | before (numpy assembly) | after (fused totals) |
|---|---|---|
| constant ratio | 0.49 s (0.60 s) | 0.097 s (0.18 s) |
| flight spill | 1.15 s (1.35 s) | 0.182 s (0.35 s) |
| held-load onset (M* 83, δ 100) | 1.39 s (1.59 s) | 0.236 s (0.45 s) |

The pass totals are reduced from the kernel's nodes row by row (coalflow/_ft_assembly.py,
``FrontTracking.piece_totals``) instead of (rows × nodes) histories and numpy resistances, and a
front leaving at the head no longer recomputes every wall (_ft_kernel.py); the results are the
same to round-off (W 3e-15, peak power, tension and peak load 2e-15 relative over these triples).
One thread, flight spill: kernel 0.30 s, totals 0.03 s, Python 0.01 s (before: kernel 0.48 s
with the node arrays' page faults, history padding and weights 0.32 s, assembly 0.75 s).
On a machine shared with other jobs the threads take 64-row blocks in turn, so a busy core does less.

Run:  python benchmarks/bench_fast_evaluator.py [--repeat 5]

The first call compiles the kernel (about 7 s on a new machine; cached afterwards) and is
excluded. Rows are chunked by model.CHUNK (1024) and ordered by v_j/v_q.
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
from scraperflow.model import evaluate_params_batch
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
    evaluate_params_batch(c, p, *v[:2].T)  # compile (or load the cached kernel)
    for name, cut in models.items():
        for n, rep in ((1, 200), (100, 50), (20000, args.repeat)):
            med, best, cpu = _median_time(lambda cut=cut, n=n: evaluate_params_batch(cut, p, *v[:n].T), rep)
            print(f"| {name} | {n} | {med:.4f} | {best:.4f} | {cpu:.4f} | {1e6 * med / n:.1f} |")


if __name__ == "__main__":
    main()
