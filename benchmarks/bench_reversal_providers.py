"""Front tracking against the finite volumes on a path with a chain reversal (docs/model.md §3.6, "Chain reversal").

Case study (340 m, 6°), both closures: half a pass against the chain at 6 m/min, 39 m/min (a cut piece
that loads the conveyor), the chain reversed for 300 s with the shearer stopped, then forward again
for 800 s (the conveyor runs empty). Prints per piece the energy W, the peak electrical power and the
maximum chain tension of both providers and their relative difference, the coal carried past the
tail, and (``--grids``) the finite volumes at Δx = 0.25, 0.125, 0.0625 m.

    python benchmarks/bench_reversal_providers.py [--grids]
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from scraperflow.adapter import cut_params, mech_params
from scraperflow.coalflow.dynamic import FiniteVolumes
from scraperflow.coalflow.front_tracking import FrontTracking
from scraperflow.coalflow.path import Piece, pass_pieces
from scraperflow.scenario import case_study

V_Q, V_J, T_REV, T_FWD = 0.1, 0.65, 300.0, 800.0


def path(prov, c):
    L = c.length_m
    (cut,) = pass_pieces(c, -1, np.array([V_Q]), np.array([V_J]))
    half = replace(cut, duration_s=cut.duration_s / 2)
    t1 = float(half.duration_s[0])
    xs = L - V_Q * t1
    pieces = (half, replace(Piece.of(-1, xs, 0.0, -V_J, T_REV, t1), chain_travel_m=np.array([V_J * t1])),
              replace(Piece.of(-1, xs, 0.0, V_J, T_FWD, t1 + T_REV), chain_travel_m=np.array([V_J * (t1 + T_REV)])))
    state, outs = prov.empty(1), []
    for pc in pieces:
        out = prov.piece(state, pc)
        outs.append(out)
        state = out.end_state
    return outs


def row(out):
    t = out.assembled.totals
    return np.array([t.energy_j[0], t.peak_electrical_power_w[0], t.max_chain_tension_n[0]])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grids", action="store_true", help="the finite volumes on three grids as well")
    args = ap.parse_args()
    for model in ("constant_ratio", "flight_spill"):
        sc = case_study(model)
        c, p = cut_params(sc), mech_params(sc)
        fv, ft = path(FiniteVolumes(c, p), c), path(FrontTracking(c, p), c)
        print(f"{model}:")
        for k, name in enumerate(("cut (forward)", "reversed idle", "forward idle")):
            a, b = row(fv[k]), row(ft[k])
            rel = (b - a) / a
            print(f"  {name:14s} W {a[0]:.6e} / {b[0]:.6e} J ({rel[0]:+.2e}), peak P {a[1]:.6e} / {b[1]:.6e} W "
                  f"({rel[1]:+.2e}), S_max {a[2]:.6e} / {b[2]:.6e} N ({rel[2]:+.2e})")
        w = [sum(row(o)[0] for o in outs) for outs in (fv, ft)]
        pk = [max(row(o)[1] for o in outs) for outs in (fv, ft)]
        sm = [max(row(o)[2] for o in outs) for outs in (fv, ft)]
        print(f"  path           W {(w[1] - w[0]) / w[0]:+.2e}, peak P {(pk[1] - pk[0]) / pk[0]:+.2e}, "
              f"S_max {(sm[1] - sm[0]) / sm[0]:+.2e} (front tracking − finite volumes, relative)")
        print(f"  past the tail  {fv[1].past_tail_kg[0]:.2f} kg (finite volumes) / {ft[1].past_tail_kg[0]:.2f} kg "
              f"(front tracking); delivered in the reversed piece {fv[1].delivered_kg[0]:g} / "
              f"{ft[1].delivered_kg[0]:g}")
        if args.grids:
            for dx in (0.125, 0.0625):
                g = path(FiniteVolumes(replace(c, dx_m=dx), p), c)
                print(f"  finite volumes Δx = {dx} m: past the tail {g[1].past_tail_kg[0]:.2f} kg, W per piece "
                      + ", ".join(f"{row(o)[0]:.6e}" for o in g))


if __name__ == "__main__":
    main()
