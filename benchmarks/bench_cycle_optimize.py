"""Loop time and hypervolume of the production-aware cycle optimisation: NSGA-II-ARSBX vs pymoo's NSGA-II.

Case: the case-study face, ``optimize --cycle bidirectional`` (6 variables: cut v_q, snake v_q,
n, cut v_j, snake v_j, cleanup v_j; ``--mode breakpoints``: 8, with the cut v_j after the breakpoint
and the breakpoint fraction; production ≥ the cycle production at the scenario's own
speeds; h6 + g_cap + g_pow + g_ten), N = 100, G = 200 (maxFE = 20 100), evaluated by the
cycle evaluator (scraperflow.cycle.fast, front tracking for every closure). ``--cycle unidirectional`` has 7.

For each seed both algorithms run on the same problem and budget. The loop time is
``CycleOptimizationResult.elapsed_s`` (evaluations plus the algorithm's own work, no output
files), wall clock and CPU time of this process (the machine is shared: wall time includes
waiting for a core). The hypervolume is that of the feasible final population in objectives
normalised by the ARSBX run's initial population (ideal and nadir of its feasible members,
reference 1.1 in every normalised objective; moocore), applied to both algorithms.

``--transport`` sets ``coal.transport_model`` of the case study (``case_study(transport)``; default the
scenario's own, the DEM-calibrated flight spill). ``--algorithms``
picks which of the two algorithms run (default both).

Run: ``PYTHONPATH=src .venv/bin/python benchmarks/bench_cycle_optimize.py [--seeds 3] [--cycle bidirectional]
[--mode per_stage|constant|breakpoints] [--transport constant_ratio|flight_spill] [--algorithms arsbx,nsga2]``
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from scraperflow.optimize.cycle_run import optimize_cycle
from scraperflow.optimize.decision import NoFeasibleFrontError
from scraperflow.scenario import case_study


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--pop", type=int, default=100)
    ap.add_argument("--gens", type=int, default=200)
    ap.add_argument("--cycle", default="bidirectional", choices=["bidirectional", "unidirectional"])
    ap.add_argument("--mode", default="per_stage", choices=["per_stage", "constant", "breakpoints"])
    ap.add_argument("--transport", default=None, choices=["constant_ratio", "flight_spill"],
                    help="coal.transport_model of the case study (default: the scenario's; flight_spill: the "
                         "coarse-grid fallback)")
    ap.add_argument("--algorithms", default="arsbx,nsga2", help="comma-separated subset of arsbx,nsga2")
    args = ap.parse_args()
    algorithms = tuple(a.strip() for a in args.algorithms.split(",") if a.strip())
    if not algorithms or any(a not in ("arsbx", "nsga2") for a in algorithms):
        ap.error("--algorithms: a comma-separated subset of arsbx,nsga2")
    sc = case_study(args.transport)
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}; "
          f"{args.cycle} cycle, {args.mode} speeds, transport {sc.coal.transport_model.value}; N = {args.pop}, "
          f"G = {args.gens} (maxFE = {args.pop * (args.gens + 1)})\n")
    for a in algorithms:  # warm-up: imports, first calls (a tiny run may well find nothing feasible)
        try:
            optimize_cycle(sc, args.cycle, mode=args.mode, algorithm=a, population_size=8, generations=2, seed=0)
        except NoFeasibleFrontError:
            pass
    print("| seed | algorithm | variables | loop wall [s] | loop CPU [s] | evaluations | final HV (arsbx norm.) "
          "| best kWh/t (feasible) | front |")
    print("|---|---|---|---|---|---|---|---|---|")
    rows = {a: [] for a in algorithms}
    for seed in range(args.seeds):
        runs = {}
        for a in algorithms:
            c0 = time.process_time()
            r = optimize_cycle(sc, args.cycle, mode=args.mode, algorithm=a, population_size=args.pop,
                               generations=args.gens, seed=seed)
            runs[a] = (r, time.process_time() - c0)
        norm = runs[algorithms[0]][0].hv_normalisation
        for a, (r, cpu) in runs.items():
            f, cv = r.front.f, r.front.cv
            hv = norm.hypervolume(f, cv)
            rows[a].append((r.elapsed_s, cpu, hv))
            print(f"| {seed} | {a} | {len(r.front.variable_names)} | {r.elapsed_s:.2f} | {cpu:.2f} | {r.evaluations} "
                  f"| {hv:.5f} | {np.nanmin(r.front.specific_energy_kwh_per_t):.4f} | {len(r.front.x)} |")
    print("\n| algorithm | median loop wall [s] | median loop CPU [s] | median final HV |")
    print("|---|---|---|---|")
    for a, v in rows.items():
        v = np.array(v)
        print(f"| {a} | {np.median(v[:, 0]):.2f} | {np.median(v[:, 1]):.2f} | {np.median(v[:, 2]):.5f} |")
    print(f"\nload average {os.getloadavg()[0]:.2f} at the end")
    if len(algorithms) < 2:
        return
    hv_ratio = np.array([b[2] / a[2] for a, b in zip(rows["arsbx"], rows["nsga2"])])
    print(f"\nnsga2/arsbx hypervolume ratio: median {np.median(hv_ratio):.4f} (per seed {hv_ratio.min():.4f}–"
          f"{hv_ratio.max():.4f}); goal: loop ≤ 10 s")


if __name__ == "__main__":
    main()
