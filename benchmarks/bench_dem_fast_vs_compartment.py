"""What the non-dispersive fast evaluator misses against the compartment model (issue 22, V8/V22 matrix).

The fast path (front tracking / closed form, continuum flight spill) against the dynamic finite
volumes with ``coal.spill_dispersion = "compartment"``, on the V22 matrix: σ = ±1 × L_sh ∈
{0, 12} m, the Table-8 points and 20 random box points each (``verify.box_points``, the seeds of
tests/validation/test_v22_fast_vs_dynamic_spill.py), with the scenario's default closure (or
``--beta/--held/--delta`` on the face). Prints the largest and median |W_fast/W_compartment − 1|
per cell, and the same against the continuum finite volumes for reference. Usage::

    PYTHONPATH=src .venv/bin/python benchmarks/bench_dem_fast_vs_compartment.py [--cells 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from scraperflow import cutting
from scraperflow.adapter import cut_params, mech_params
from scraperflow.coalflow.dynamic import dynamic_pass
from scraperflow.model import evaluate_params_batch
from scraperflow.params import SpillDispersion
from scraperflow.scenario import case_study
from scraperflow.verify import box_points

CELLS = [(sigma, spacing) for sigma in (-1, 1) for spacing in (0.0, 12.0)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cells", type=int, default=4, help="first N cells of the matrix [4]")
    ap.add_argument("--beta", type=float, default=None)
    ap.add_argument("--held", type=float, default=None, help="M* on the face [kg/m]")
    ap.add_argument("--delta", type=float, default=None, help="δ on the face [kg/m]")
    args = ap.parse_args()
    s = case_study()
    base = cut_params(s)
    closure = base.flight_spill
    if args.beta is not None:
        closure = dataclasses.replace(closure, surcharge_speed_ratio=args.beta, flight_held_load_kg_per_m=args.held,
                                      spill_transition_kg_per_m=args.delta)
    p = mech_params(s)
    print(f"closure: {closure}")
    print("| σ | L_sh [m] | points | max |fast/compartment − 1| | median | max |fast/continuum FV − 1| | wall [s] |")
    print("|---|---|---|---|---|---|---|")
    for sigma, spacing in CELLS[:args.cells]:
        t0 = time.perf_counter()
        c = dataclasses.replace(base, directions=(sigma,), drum_spacing_m=spacing, flight_spill=closure)
        cc = dataclasses.replace(c, flight_spill=dataclasses.replace(closure, dispersion=SpillDispersion.COMPARTMENT))
        pts = box_points(np.random.default_rng(22 + CELLS.index((sigma, spacing))), 20)
        fast = evaluate_params_batch(c, p, *(pts / 60.0).T).energy_j

        def dyn(cp, pt):
            v_q, v_j, n_d = np.asarray(pt, dtype=float) / 60.0
            rate = float(cutting.mean_cutting_rate_kg_per_s(v_q, cp.web_depth_m, cp.mining_height_m,
                                                            cp.density_kg_per_m3, cp.recovery_rate))
            return float(dynamic_pass(cp, p, sigma, v_q, v_j, n_d, rate)[0].totals.energy_j[0])

        comp = np.array([dyn(cc, pt) for pt in pts])
        cont = np.array([dyn(c, pt) for pt in pts])
        e = np.abs(fast / comp - 1.0)
        e0 = np.abs(fast / cont - 1.0)
        print(f"| {sigma:+d} | {spacing:g} | {len(pts)} | {e.max():.2e} | {np.median(e):.2e} | {e0.max():.2e} | "
              f"{time.perf_counter() - t0:.0f} |", flush=True)


if __name__ == "__main__":
    main()
