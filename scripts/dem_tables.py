"""Markdown tables of a finished DEM campaign's analysis: both transport models side by side.

Reads ``OUT/analysis/protocol.csv`` and ``campaign.json`` (written by
``scraperflow dem campaign PLAN --out OUT``) and prints, per held-out run, each statistic with its
bound, the seed noise floor, and the error and pass of every model; then the calibrations.
This is how the tables of docs/dem.md are made.

Run: ``python scripts/dem_tables.py OUT [ANALYSIS]`` (ANALYSIS: the analysis folder, default
``analysis``; ``analysis-plateau-constrained`` for ``--spill-fit plateau-constrained``)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd


def _num(v, unit="") -> str:
    if v is None or (isinstance(v, float) and v != v):
        return "–"
    return f"{v:+.3g}{unit}" if isinstance(v, float) else str(v)


def main(out: str, analysis: str = "analysis") -> None:
    root = Path(out) / analysis
    try:
        frame = pd.read_csv(root / "protocol.csv", comment="#")
    except pd.errors.EmptyDataError:  # a training-only plan (no held-out run): calibrations only
        frame = pd.DataFrame(columns=["run", "model", "statistic", "error", "bound", "passed", "floor", "unit"])
    camp = json.loads((root / "campaign.json").read_text())
    models = list(dict.fromkeys(frame.model))
    print(f"spill fit: {camp.get('spill_fit', 'compartments')}")
    print(f"plan {camp['plan']}; training {', '.join(camp['training'])}; held-out {', '.join(camp['held_out'])}")
    c = camp["calibration_constant_ratio"]
    print(f"constant ratio: ξ = {c['xi']:.4f}")
    s = camp["calibration_flight_spill"]
    if s:
        print(f"flight spill: β = {s['surcharge_speed_ratio']:.3f}, M* = {s['flight_held_load_kg_per_m']:.1f} kg/m, "
              f"δ = {s['spill_transition_kg_per_m']:.1f} kg/m, M_e = {s['effective_held_load_kg_per_m']:.1f} kg/m, "
              f"{s['n_samples']} samples, loads {s['load_range_kg_per_m'][0]:.0f}–{s['load_range_kg_per_m'][1]:.0f} "
              f"kg/m, rms {s['rms_kg_per_s']:.2f} kg/s, forward/back {s['forward_fraction']:.2g}")
        for run, chk in s.get("plateau_check", {}).items():
            print(f"  plateau check {Path(run).name}: q_DEM {chk['plateau_kg_per_m']:.1f} kg/m, ξ_plateau "
                  f"{chk['xi_plateau']:.4f}, ξ(q_DEM) {chk['xi_fit']:.4f}")
    st = camp.get("spill_speed_test")
    if st:
        ci = st["intervals_95"]
        print(f"95 % intervals ({st['n_boot']} block-bootstrap draws, blocks of {st['block_frames']} frame pairs): "
              f"β {ci['beta'][0]:.3f}–{ci['beta'][1]:.3f}, M* {ci['held_load'][0]:.1f}–{ci['held_load'][1]:.1f} kg/m, "
              f"δ {ci['transition'][0]:.1f}–{ci['transition'][1]:.1f} kg/m")
        print(f"β against chain speed: dβ/dv_j = {st['beta_slope_per_m_per_s']:+.4f} s/m (95 % {ci['slope'][0]:+.4f} "
              f"to {ci['slope'][1]:+.4f}, p = {st['p_value']:.3f}, v_ref {st['reference_speed_m_per_s']:.2f} m/s); over the "
              f"runs {st['run_level_slope_per_m_per_s']:+.4f} s/m (95 % {st['run_level_slope_95'][0]:+.4f} to "
              f"{st['run_level_slope_95'][1]:+.4f}); "
              + ("demanded" if st["demanded"] else "not demanded"))
        print("\n| run | v_j [m/s] | samples | loads [kg/m] | β (M*, δ pooled) | 95 % |\n|---|---|---|---|---|---|")
        for name, r in st["per_run"].items():
            lo, hi = r["load_range_kg_per_m"]
            print(f"| {name} | {r['chain_speed_m_per_s']:.2f} | {r['n_samples']} | {lo:.0f}–{hi:.0f} | {r['beta']:.3f} | "
                  f"{r['beta_95'][0]:.3f}–{r['beta_95'][1]:.3f} |")
    for note in camp.get("notes", []):
        print(f"note: {note}")
    for run, sub in frame.groupby("run", sort=False):
        print(f"\n#### {run}\n")
        head = "| statistic | bound | noise floor | " + " | ".join(f"{m} | pass" for m in models) + " |"
        print(head)
        print("|" + "---|" * (3 + 2 * len(models)))
        for stat, rows in sub.groupby("statistic", sort=False):
            r0 = rows.iloc[0]
            cells = []
            for m in models:
                r = rows[rows.model == m]
                if r.empty:
                    cells += ["–", "–"]
                else:
                    r = r.iloc[0]
                    cells += [_num(float(r.error)), "yes" if bool(r.passed) else "no"]
            floor = f"{r0.floor:.3g}" if "floor" in r0 and pd.notna(r0.floor) else "–"
            unit = "" if r0.unit in ("-", "", None) or pd.isna(r0.unit) else f" {r0.unit}"
            print(f"| {stat} | {r0.bound:g}{unit} | {floor} | " + " | ".join(cells) + " |")
    n = {m: int(frame[frame.model == m].passed.sum()) for m in models}
    tot = {m: int((frame.model == m).sum()) for m in models}
    print("\npassed: " + ", ".join(f"{m} {n[m]}/{tot[m]}" for m in models))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "scraperflow-out/dem-campaign/heldout-r0.05",
         *(sys.argv[2:3]))
