"""Benchmark: the fast evaluator for one speed triple, 100 (one generation) and 20 000 at once.

Goal (foundation issue): ≤ 0.5 s for 20 000 triples on the case-study face (K = 201 samples).

Run:  python benchmarks/bench_fast_evaluator.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from scraperflow.fast import evaluate_batch
from scraperflow.scenario import case_study


def _median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    s = case_study()
    rng = np.random.default_rng(0)
    v = rng.uniform([2, 30, 30], [7, 100, 50], size=(20000, 3)) / 60.0
    print("| triples per call | median wall [s] | best [s] | per triple [µs] |")
    print("|---|---|---|---|")
    for n, rep in ((1, 200), (100, 50), (20000, args.repeat)):
        med, best = _median_time(lambda: evaluate_batch(s, *v[:n].T), rep)
        print(f"| {n} | {med:.4f} | {best:.4f} | {1e6 * med / n:.1f} |")


if __name__ == "__main__":
    main()
