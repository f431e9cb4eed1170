"""Wall time and hypervolume of ``scraperflow optimize``: arsbx vs sbx_only vs stock pymoo NSGA-II.

1. In process (the main table): for each seed 0…``--seeds``−1 and each algorithm, the
   optimisation loop alone (``OptimizationResult.elapsed_s``: N(G + 1) evaluations plus the
   algorithm's own work) and the final normalised hypervolume. The three algorithms are
   interleaved per seed, after one untimed warm-up run each.
2. End to end (``--repeat`` > 0): the installed console script in a subprocess (interpreter
   start, imports, optimisation, CSV/JSON, three PNGs), median of ``--repeat`` runs per
   algorithm, seed 0.

Hypervolume normalisation: per seed, the one of the **arsbx run** (ideal and nadir of the
feasible members of its initial population, reference 1.1 in every normalised objective),
applied to the final population of every algorithm. The three algorithms draw their N × D
initial uniforms first from the same seeded Generator, so their own normalisations are in
fact identical; the script checks and prints this.

Case: the physical model (default scenario, energy model ``quasi_steady``, needs
``scraperflow.model.evaluate_batch``, front tracking), N = 100, G = 200; ``--surrogate`` adds the paper surrogate
(``rsm_table11``, h6 only).

Run: ``.venv/bin/python benchmarks/bench_optimize.py [--seeds 5] [--repeat 0] [--surrogate]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from scraperflow.optimize.run import optimize_speeds
from scraperflow.scenario import case_study, scenario_from_dict

ALGORITHMS = ("arsbx", "sbx_only", "nsga2")
SURROGATE_TOML = """schema_version = 1
name = "paper-surrogate"
[optimization]
energy_model = "rsm_table11"
[limits]
use_capacity_constraint = false
use_power_constraint = false
use_tension_constraint = false
"""


def _cli() -> list[str]:
    exe = Path(sys.executable).with_name("scraperflow")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "scraperflow.cli"]


def end_to_end(args: list[str], repeat: int) -> float:
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeat):
            t0 = time.perf_counter()
            subprocess.run(_cli() + ["optimize", *args, "--out", os.path.join(tmp, f"o{i}")], check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            times.append(time.perf_counter() - t0)
    return statistics.median(times)


def surrogate_scenario():
    d = case_study().model_dump()
    d["optimization"]["energy_model"] = "rsm_table11"
    for k in ("use_capacity_constraint", "use_power_constraint", "use_tension_constraint"):
        d["limits"][k] = False
    return scenario_from_dict(d)


def in_process(name: str, sc, seeds: int, pop: int, gens: int) -> None:
    for a in ALGORITHMS:  # warm-up: imports, first-call overheads
        optimize_speeds(sc, algorithm=a, population_size=pop, generations=5, seed=0)
    loop = {a: [] for a in ALGORITHMS}
    hv = {a: [] for a in ALGORITHMS}
    print(f"### {name}: per seed (N = {pop}, G = {gens})\n")
    print("| seed | algorithm | loop [s] | evaluations | final HV (arsbx normalisation) | own normalisation equal "
          "| front distinct / total |")
    print("|---|---|---|---|---|---|---|")
    for seed in range(seeds):
        runs = {a: optimize_speeds(sc, algorithm=a, population_size=pop, generations=gens, seed=seed)
                for a in ALGORITHMS}
        norm = runs["arsbx"].hv_normalisation
        for a, r in runs.items():
            value = norm.hypervolume(r.population["f"], r.population["cv"])
            same = bool(np.array_equal(r.hv_normalisation.ideal, norm.ideal)
                        and np.array_equal(r.hv_normalisation.nadir, norm.nadir))
            loop[a].append(r.elapsed_s)
            hv[a].append(value)
            print(f"| {seed} | {a} | {r.elapsed_s:.3f} | {r.evaluations} | {value:.5f} | {'yes' if same else 'NO'} "
                  f"| {r.front_members_distinct} / {r.front_members_total} |")
    t = {a: np.array(v) for a, v in loop.items()}
    h = {a: np.array(v) for a, v in hv.items()}
    print(f"\n### {name}: medians over seeds 0..{seeds - 1}\n")
    print("| algorithm | loop [s] | final HV | loop time ratio vs arsbx (median; min–max) "
          "| HV ratio vs arsbx (median; min–max) |")
    print("|---|---|---|---|---|")
    for a in ALGORITHMS:
        rt, rh = t[a] / t["arsbx"], h[a] / h["arsbx"]
        print(f"| {a} | {np.median(t[a]):.3f} | {np.median(h[a]):.5f} | {np.median(rt):.2f} "
              f"({rt.min():.2f}–{rt.max():.2f}) | {np.median(rh):.5f} ({rh.min():.5f}–{rh.max():.5f}) |")
    rt, rh = t["nsga2"] / t["arsbx"], h["nsga2"] / h["arsbx"]
    print(f"\nnsga2/arsbx: loop time ratio {np.median(rt):.2f} (the ARSBX loop is {np.median(rt):.2f}x faster), "
          f"hypervolume ratio {np.median(rh):.5f} (per seed {rh.min():.5f}–{rh.max():.5f})\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--pop", type=int, default=100)
    ap.add_argument("--gens", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=0, help="end-to-end CLI runs per algorithm (0: skip)")
    ap.add_argument("--surrogate", action="store_true", help="also run the paper surrogate (rsm_table11)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs; N = {args.pop}, G = {args.gens} "
          f"(maxFE = {args.pop * (args.gens + 1)})\n")
    cases = [("physical (quasi_steady)", [], case_study())]
    with tempfile.TemporaryDirectory() as tmp:
        if args.surrogate:
            sfile = os.path.join(tmp, "surrogate.toml")
            Path(sfile).write_text(SURROGATE_TOML, encoding="utf-8")
            cases.append(("paper surrogate (rsm_table11)", [sfile], surrogate_scenario()))
        for name, cli_args, sc in cases:
            in_process(name, sc, args.seeds, args.pop, args.gens)
            if args.repeat > 0:
                size = ["--pop", str(args.pop), "--gens", str(args.gens)]
                e2e = {a: end_to_end(cli_args + size + ["--algorithm", a], args.repeat) for a in ALGORITHMS}
                print(f"{name}: end to end (median of {args.repeat}, seed 0): "
                      + ", ".join(f"{a} {v:.2f} s" for a, v in e2e.items()) + "\n")
    print(f"HV: normalised hypervolume of the feasible final population, reference 1.1 x the initial nadir "
          f"(docs/optimization.md), with the arsbx run's normalisation for every algorithm. "
          f"Total wall time {time.perf_counter() - t0:.0f} s.")


if __name__ == "__main__":
    main()
