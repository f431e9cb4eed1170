"""Effect of ``coal.spill_dispersion = "compartment"`` on the case study (issue 22).

Runs the case-study pass (``model.run_pass``, finite volumes) and its cut cycle
(``cycle.run.simulate_cycle``, finite volumes) with the flight-spill closure, once with the
spill between grid cells (``none``) and once between flight compartments (``compartment``),
and prints W, the peak load and the peak power of each and the change in %. The closure is the
scenario's default (β, M*, δ of ``scenario.SPILL_CALIBRATION`` scaled to the face) unless
``--beta/--held/--delta`` give another (e.g. the fresh training fit, in kg/m on the DEM deck's
flights: scaled to the face like the default). Usage::

    PYTHONPATH=src .venv/bin/python benchmarks/bench_dem_dispersion_effect.py [--no-cycle]
"""

from __future__ import annotations

import argparse
import time

from scraperflow.cycle.run import simulate_cycle
from scraperflow.model import run_pass
from scraperflow.scenario import DEM_FLIGHT_HELD_LOAD_KG_PER_M, Scenario


def _scenario(dispersion: str, beta, held, delta) -> Scenario:
    coal = {"spill_dispersion": dispersion}
    if beta is not None:
        s0 = Scenario()
        face_held = s0.coal.bulk_density_kg_per_m3 * s0.conveyor.pan_inner_width_m * s0.conveyor.flight_height_m
        scale = face_held / DEM_FLIGHT_HELD_LOAD_KG_PER_M
        coal.update(surcharge_speed_ratio=beta, flight_held_load_kg_per_m=held * scale,
                    spill_transition_kg_per_m=delta * scale)
    return Scenario(coal=coal)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--beta", type=float, default=None)
    ap.add_argument("--held", type=float, default=0.0, help="M* on the DEM deck's flights [kg/m]")
    ap.add_argument("--delta", type=float, default=None, help="δ on the DEM deck's flights [kg/m]")
    ap.add_argument("--no-cycle", action="store_true")
    args = ap.parse_args()
    rows = {}
    for disp in ("none", "compartment"):
        s = _scenario(disp, args.beta, args.held, args.delta)
        t0 = time.perf_counter()
        r = run_pass(s)
        rows[("pass", disp)] = (r.energy_j, r.peak_load_kg_per_m, r.peak_power_w, time.perf_counter() - t0)
        if not args.no_cycle:
            t0 = time.perf_counter()
            cy = simulate_cycle(s)
            rows[("cycle", disp)] = (cy.energy_j, max(st.peak_load_kg_per_m for st in cy.stages),
                                     max(st.peak_electrical_power_w for st in cy.stages), time.perf_counter() - t0)
        c = s.coal
        print(f"{disp}: beta {c.surcharge_speed_ratio}, M* {c.flight_held_load_kg_per_m}, delta {c.spill_transition_kg_per_m}")
    print("\n| run | W none [J] | W compartment [J] | ΔW | peak load none / compartment [kg/m] | Δ | "
          "peak power none / compartment [kW] | Δ | wall [s] |\n|---|---|---|---|---|---|---|---|---|")
    for what in ("pass", "cycle"):
        if (what, "none") not in rows:
            continue
        a, b = rows[(what, "none")], rows[(what, "compartment")]
        pct = [100.0 * (b[i] / a[i] - 1.0) for i in range(3)]
        print(f"| {what} | {a[0]:.5g} | {b[0]:.5g} | {pct[0]:+.3f} % | {a[1]:.1f} / {b[1]:.1f} | {pct[1]:+.3f} % | "
              f"{a[2] / 1e3:.1f} / {b[2] / 1e3:.1f} | {pct[2]:+.3f} % | {a[3]:.1f} / {b[3]:.1f} |")


if __name__ == "__main__":
    main()
