"""Benchmark: finite-volume coal-flow solver throughput and peak memory (issue: foundation).

Case: the 340 m case-study face, Δx = 0.25 m (1360 cells), CFL = 1, a full shearer pass at
the original point (6 m/min, 40 m/min) in both directions. Goal: ≥ 1e8 cell updates per second.

Run:  python benchmarks/bench_coalflow.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
import tracemalloc

import numpy as np

from scraperflow.coalflow import Grid, shearer_sources, simulate_flow
from scraperflow.model import OperatingPoint, run_pass
from scraperflow.scenario import case_study


def _solver(direction: int, cfl: float = 1.0):
    grid = Grid.uniform(340.0, 0.25)
    srcs = shearer_sources(length_m=340.0, haulage_speed_m_per_s=0.1, direction=direction, drum_spacing_m=12.0,
                           front_share=0.5, rate_kg_per_s=369.97, width_m=1.8)
    return simulate_flow(grid, 40.0 / 60.0, srcs, 3400.0, cfl=cfl, frame_interval_s=5.0)


def _time(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times), out


def _peak_mib(fn):
    tracemalloc.start()
    fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2**20


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print(f"# coal-flow solver benchmark — {platform.processor() or platform.machine()}, numpy {np.__version__}")
    print("| case | cells | steps | median wall [s] | best [s] | cell updates/s (median) | peak traced memory [MiB] |")
    print("|---|---|---|---|---|---|---|")
    cases = [
        ("solver, against chain, C = 1", lambda: _solver(-1)),
        ("solver, with chain, C = 1", lambda: _solver(1)),
        ("solver, against chain, C = 0.8 (step loop)", lambda: _solver(-1, 0.8)),
    ]
    for name, fn in cases:
        med, best, res = _time(fn, args.repeat)
        steps = res.t_s.size - 1
        print(f"| {name} | {res.grid.n_cells} | {steps} | {med:.3f} | {best:.3f} | {res.cell_updates / med:.3g} | "
              f"{_peak_mib(fn):.1f} |")
    s = case_study()
    op = OperatingPoint.from_input_units(6, 40, 35)
    med, best, r = _time(lambda: run_pass(s, op), args.repeat)
    cu = sum(ps.flow.cell_updates for ps in r.passes)
    print(f"| run_pass (solver + load integrals + mechanics), against | 1360 | {cu // 1360} | {med:.3f} | {best:.3f} | "
          f"{cu / med:.3g} | {_peak_mib(lambda: run_pass(s, op)):.1f} |")


if __name__ == "__main__":
    main()
