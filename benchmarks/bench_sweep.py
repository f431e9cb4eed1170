"""Sweep throughput: Dask LocalCluster against the serial vectorised evaluator, and the optimisation speed-up.

Prints, on this machine:

1. a pass sweep of 10 000 points that differ only in the speeds: one ``evaluate_batch`` call
   on all triples (the serial vectorised evaluator) vs the sweep on the LocalCluster at
   several batch sizes (points per task);
2. a pass sweep of 10 000 points that all differ in the scenario (face length x inclination x
   chain-pan friction): the serial sweep path vs the LocalCluster;
3. a sweep of 16 optimisations (pop 40, gens 40): serial vs the LocalCluster, speed-up;
4. the robust problem's per-generation sample evaluation, serial vs Dask, by sample size
   (where ``DASK_MIN_SAMPLE`` comes from).

The machine is shared: the header prints the load average and the parallel capacity (two
plain processes doing the same work at once against one alone), without which a speed-up
of 2 workers cannot be read.

Cluster start-up is reported apart; sweep times include the workers' first imports
(``client.run`` warm-up), the task round trips, the per-batch Parquet checkpoints, and the
final table. Run:  .venv/bin/python benchmarks/bench_sweep.py [--workers 2] [--quick]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np


def _spec(params: dict, run: dict | None = None, keep=("specific_energy_kwh_per_t", "peak_power_w")):
    from scraperflow.sweep.spec import sweep_spec_from_dict

    return sweep_spec_from_dict({"parameters": params, "run": run or {}, "outputs": {"keep": list(keep)}})


REPEATS = 3


def _timed_design(spec, base, client, batch_size=None, repeats=None):
    """Best of ``repeats`` runs (the machine is shared: the minimum is the least disturbed run)."""
    from scraperflow.sweep.run import evaluate_design

    best = None
    for _ in range(repeats or REPEATS):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            frame, stats = evaluate_design(spec, base, Path(tmp), client=client, batch_size=batch_size)
            t = time.perf_counter() - t0
        best = t if best is None else min(best, t)
    return best, frame, stats


def _load() -> str:
    one, five, _ = os.getloadavg()
    return f"load average {one:.2f} (1 min), {five:.2f} (5 min) on {os.cpu_count()} cores"


def _probe(_=None) -> float:
    from scraperflow.model import evaluate_batch
    from scraperflow.scenario import case_study

    sc = case_study()
    evaluate_batch(sc, 0.1, 0.6667, 0.5833)
    t0 = time.perf_counter()
    for _ in range(150):
        evaluate_batch(sc, 0.1, 0.6667, 0.5833)
    return time.perf_counter() - t0


def _capacity() -> float:
    """Effective cores: 2 t_alone / t_pair for the per-scenario evaluation in plain processes."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    with ctx.Pool(2) as pool:
        pool.map(_probe, range(2))  # imports
        alone = pool.apply(_probe)
        pair = max(pool.map(_probe, range(2)))
    return 2 * alone / pair


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=os.cpu_count())
    ap.add_argument("--quick", action="store_true", help="1 000 points and 4 optimisations")
    args = ap.parse_args()
    from scraperflow.model import evaluate_batch
    from scraperflow.optimize.robust import DaskSampleEvaluator, RobustSpec, SerialSampleEvaluator
    from scraperflow.optimize.robust import draw_sample, sample_scenarios
    from scraperflow.scenario import case_study
    from scraperflow.sweep.run import open_client

    base = case_study()
    speed_params = {"speeds.haulage_speed_m_per_min": {"low": 2.0, "high": 7.0, "levels": 25 if not args.quick else 10},
                    "speeds.chain_speed_m_per_min": {"low": 30.0, "high": 100.0, "levels": 20 if not args.quick else 10},
                    "speeds.drum_speed_r_per_min": {"low": 30.0, "high": 50.0, "levels": 20 if not args.quick else 10}}
    speed_spec = _spec(speed_params)
    face_params = {"face.length_m": {"low": 200.0, "high": 500.0, "levels": 25 if not args.quick else 10},
                   "face.inclination_deg": {"low": -10.0, "high": 10.0, "levels": 20 if not args.quick else 10},
                   "resistance.chain_pan_friction": {"low": 0.3, "high": 0.4, "levels": 20 if not args.quick else 10}}
    face_spec = _spec(face_params)
    n = speed_spec.n_points()

    # serial baselines
    from scraperflow.sweep.design import design_frame

    d = design_frame(speed_spec, base.model_dump(mode="json"))
    t_vec = np.inf
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        evaluate_batch(base, d["speeds.haulage_speed_m_per_min"] / 60, d["speeds.chain_speed_m_per_min"] / 60,
                       d["speeds.drum_speed_r_per_min"] / 60)
        t_vec = min(t_vec, time.perf_counter() - t0)
    t_speed_serial, ref_speed, _ = _timed_design(speed_spec, base, None)
    t_face_serial, ref_face, _ = _timed_design(face_spec, base, None, repeats=2)
    n_opt = 4 if args.quick else 16
    opt_spec = _spec({"face.length_m": {"low": 200.0, "high": 500.0, "levels": n_opt}},
                     run={"kind": "optimize", "population_size": 40, "generations": 40, "seed": 0})
    t_opt_serial, ref_opt, _ = _timed_design(opt_spec, base, None)

    print(f"machine: {os.cpu_count()} cores; LocalCluster of {args.workers} single-threaded worker processes; "
          f"every time is the best of {REPEATS} runs (2 for section 2)")
    print(f"before: {_load()}")
    print(f"parallel capacity now: {_capacity():.2f} of {os.cpu_count()} cores (two processes doing the same "
          "per-scenario work at once, against one alone; other users' load takes the rest)")
    t0 = time.perf_counter()
    with open_client(None, args.workers) as client:
        t_start = time.perf_counter() - t0
        print(f"cluster start-up: {t_start:.2f} s (not counted below)")
        from scraperflow.sweep.run import _warm

        t0 = time.perf_counter()
        client.run(_warm, False)
        print(f"workers import the model first: {time.perf_counter() - t0:.2f} s (not counted below; a sweep "
              "pays it once, at its start)")
        print(f"\n1. pass sweep, {n} points differing only in speeds")
        print(f"   serial vectorised evaluator (one evaluate_batch call): {t_vec:.3f} s = {n / t_vec:,.0f} points/s")
        print(f"   serial sweep path (batches, checkpoints, table):       {t_speed_serial:.3f} s = "
              f"{n / t_speed_serial:,.0f} points/s")
        auto_bs = None
        for bs in (None, 10000, 2500, 1000, 100):
            t, frame, stats = _timed_design(speed_spec, base, client, batch_size=bs)
            if bs is None:
                auto_bs = stats["batch_size"]
            if bs in (None, auto_bs):  # the same batches give the same bits; other sizes differ by ~1e-16
                assert frame.equals(ref_speed), "dask rows differ from serial rows"
            label = f"auto ({stats['batch_size']})" if bs is None else str(bs)
            where = "client given, run in this process (estimated work < SMALL_SWEEP_S)" if stats["in_process"] \
                else f"LocalCluster, {stats['n_tasks']:3d} tasks"
            print(f"   batch {label:>11}, {where}: {t:.3f} s = {n / t:,.0f} points/s")

        print(f"\n2. pass sweep, {face_spec.n_points()} points with {int(ref_face.groupby(['face.length_m', 'face.inclination_deg', 'resistance.chain_pan_friction']).ngroups)} "
              "distinct scenarios (length x inclination x chain-pan friction): one evaluation per point")
        print(f"   serial sweep path: {t_face_serial:.3f} s = {face_spec.n_points() / t_face_serial:,.0f} points/s")
        t, frame, stats = _timed_design(face_spec, base, client, repeats=2)
        assert frame.equals(ref_face)
        print(f"   LocalCluster, batch auto ({stats['batch_size']}), {stats['n_tasks']} tasks: {t:.3f} s = "
              f"{face_spec.n_points() / t:,.0f} points/s; speed-up {t_face_serial / t:.2f}x")

        print(f"\n3. optimisation sweep, {n_opt} optimisations (pop 40, gens 40), one per task")
        t0 = time.perf_counter()
        client.run(_warm, True)
        print(f"   workers import the optimiser (pymoo) first: {time.perf_counter() - t0:.2f} s (not counted)")
        t, frame, stats = _timed_design(opt_spec, base, client)
        assert frame.equals(ref_opt)
        print(f"   serial: {t_opt_serial:.2f} s ({t_opt_serial / n_opt:.2f} s each); LocalCluster: {t:.2f} s; "
              f"speed-up {t_opt_serial / t:.2f}x on {args.workers} workers")

        print("\n4. robust problem: one generation (N = 40 candidates) over S sample scenarios")
        x = np.column_stack([np.linspace(2, 7, 40), np.linspace(30, 100, 40), np.linspace(30, 50, 40)])
        for s in ((32, 128) if args.quick else (32, 128, 256, 512)):
            spec = RobustSpec.model_validate({"uncertain": {"coal.coal_velocity_ratio": {"low": 0.85, "high": 1.0}},
                                              "sample": {"size": s}})
            scen = sample_scenarios(base, ["coal.coal_velocity_ratio"], draw_sample(spec, np.random.default_rng(0)))
            ser = SerialSampleEvaluator(scen, "energy_j")
            das = DaskSampleEvaluator(client, scen, "energy_j", args.workers)
            das(x)  # first call ships the code
            ts = td = np.inf
            for _ in range(5):
                t0 = time.perf_counter()
                ser(x)
                ts = min(ts, time.perf_counter() - t0)
                t0 = time.perf_counter()
                das(x)
                td = min(td, time.perf_counter() - t0)
            print(f"   S = {s:4d}: serial {1e3 * ts:7.1f} ms, Dask {1e3 * td:7.1f} ms per generation "
                  f"({ts / td:.2f}x)")
    print(f"after: {_load()}")


if __name__ == "__main__":
    main()
