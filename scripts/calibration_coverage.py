"""Coverage study of the calibration over synthetic logs (issue 19, "Must show").

Logs cycle through every combination of: one pass at constant speeds (collinear f1/κ) or 4 passes
with 3–5 speed pieces each; a normal or an overloaded trough (fast haulage, slow chain); the
flight-spill or the constant-ratio transport; power logged per drive (wide CSV) or motor currents,
VFD frequency and a shield number in a historian's long format with a tag map. True θ random
(f 0.25–0.45, f1 0.35–0.65, λ 0.2–0.6), AR(1) noise 10 kW (φ 0.8), 1–2 s sampling with jitter.

Per log: the status of every parameter; for identified ones the error and whether the 95 %
interval covers the truth; the self-check; and two held-out one-pass operating points of the same
face simulated with the truth, the prior and the calibrated scenario (the path model), and, where
the log leaves a direction undetermined, with the reachable θ (the truth with that component put
back at the prior's: what a noise-free log calibrates to).

Run: ``.venv/bin/python scripts/calibration_coverage.py [--logs 32] [--json OUT.json]``
(about 2 s per log on the shared 2-core machine).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from scraperflow.adapter import drive_train
from scraperflow.calibrate.log import read_log
from scraperflow.calibrate.run import calibrate, path_power_w
from scraperflow.calibrate.synth import SynthSettings, long_format, synthesize, synthetic_path
from scraperflow.scenario import FLIGHT_SPILL_KEYS, load_scenario, scenario_from_dict

DRIVES = {"motor_pole_pairs": 2, "gear_ratio": 39.0, "motor_power_factor": 0.86, "motor_voltage_v": 3300.0}
COMBOS = list(itertools.product((1, 4), (False, True), ("flight_spill", "constant_ratio"), ("power", "current")))


def face(transport: str, theta=None, speeds=(6.0, 40.0, 35.0)):
    data = load_scenario(None).model_dump()
    data["face"].update(length_m=160.0, snake_length_m=30.0)
    data["numerics"]["grid_dx_m"] = 0.45
    data["drives"].update(DRIVES)
    data["speeds"].update(zip(("haulage_speed_m_per_min", "chain_speed_m_per_min", "drum_speed_r_per_min"), speeds))
    if transport == "constant_ratio":
        data["coal"].update({k: None for k in FLIGHT_SPILL_KEYS})
        data["coal"]["transport_model"] = "constant_ratio"
    if theta is not None:
        f, f1, kappa = theta
        data["resistance"].update(chain_pan_friction=f, coal_pan_friction=f1, lateral_pressure_coefficient=kappa / f1)
    return scenario_from_dict(data)


def pass_energy_kwh(scenario, vq, vj) -> float:
    st = SynthSettings(passes=1, pieces_per_pass=(1, 1), haulage_m_per_min=(vq, vq), chain_m_per_min=(vj, vj))
    pieces = synthetic_path(scenario, st, np.random.default_rng(0))
    t = np.linspace(pieces[0].t0_s, pieces[-1].t1_s, 2001)
    return float(np.trapezoid(path_power_w(scenario, pieces, t), t)) / 3.6e6


def one_log(k: int, tmp: Path) -> dict:
    passes, overloaded, transport, logged = COMBOS[k % len(COMBOS)]
    rng = np.random.default_rng(1000 + k)
    f, f1, lam = rng.uniform(0.25, 0.45), rng.uniform(0.35, 0.65), rng.uniform(0.2, 0.6)
    theta = [f, f1, f1 * lam]
    if passes == 1:
        vq, vj = (9.0, 30.0) if overloaded else (5.0, 50.0)
        st = SynthSettings(passes=1, pieces_per_pass=(1, 1), haulage_m_per_min=(vq, vq), chain_m_per_min=(vj, vj),
                           dt_s=1.0, gaps=0, per_drive=True)
    else:
        st = SynthSettings(passes=4, pieces_per_pass=(3, 5), dt_s=2.0, per_drive=True,
                           haulage_m_per_min=(6.0, 10.0) if overloaded else (3.0, 8.0),
                           chain_m_per_min=(28.0, 36.0) if overloaded else (40.0, 60.0))
    prior = face(transport)
    truth = face(transport, theta)
    frame, tr = synthesize(prior, st, rng, theta_true=theta)
    if logged == "current":
        long, tags = long_format(frame, prior, rng)
        long.to_csv(tmp / f"l{k}.csv", index=False)
        (tmp / f"l{k}.tags.toml").write_text(tags)
        log = read_log(tmp / f"l{k}.csv", tag_map=tmp / f"l{k}.tags.toml", drive_train=drive_train(prior))
    else:
        frame.to_csv(tmp / f"l{k}.csv", index=False)
        log = read_log(tmp / f"l{k}.csv")
    r = calibrate(log, prior, rng=np.random.default_rng(k), n_boot=200)
    out = {"log": k, "passes": passes, "overloaded": overloaded, "transport": transport, "logged": logged,
           "truth": {n: tr[n] for n in ("f", "f1", "kappa", "lambda")}, "parameters": {},
           "self_check": r.self_check.relative_difference, "self_check_passed": r.self_check.passed,
           "own_energy": r.self_check.scenario_kwh / r.self_check.measured_kwh - 1,
           "peak_fill": None, "held_out": []}
    for e in r.parameters:
        if e.name not in out["truth"]:
            continue
        t = out["truth"][e.name]
        out["parameters"][e.name] = {"status": e.status, "value": e.value, "error": e.value / t - 1,
                                     "covered": bool(e.ci_low <= t <= e.ci_high) if math.isfinite(e.ci_low) else None}
    # reachable: the truth with its component along the direction the log does not determine put back at the
    # prior's (what a noise-free log of the same path calibrates to); only when a direction is held
    reach = None
    if r.projection is not None:
        rf, rf1, rk = r.projection.nearest(theta)
        reach = face(transport, [rf, rf1, rk])
    for vq, vj in ((4.0, 45.0), (8.0, 35.0)):
        e_true, e_prior, e_cal = (pass_energy_kwh(s, vq, vj) for s in (truth, prior, r.scenario))
        e_reach = pass_energy_kwh(reach, vq, vj) if reach is not None else math.nan
        out["held_out"].append({"haulage_m_per_min": vq, "chain_m_per_min": vj, "truth_kwh": e_true,
                                "prior_error": e_prior / e_true - 1, "calibrated_error": e_cal / e_true - 1,
                                "reachable_error": e_reach / e_true - 1})
    return out


def summarise(rows: list[dict]) -> dict:
    s = {"logs": len(rows), "self_check_all_passed": all(r["self_check_passed"] for r in rows),
         "self_check_max_abs": max(abs(r["self_check"]) for r in rows),
         "own_energy_max_abs": max(abs(r["own_energy"]) for r in rows), "parameters": {}}
    for n in ("f", "f1", "kappa", "lambda"):
        ident = [r["parameters"][n] for r in rows if r["parameters"][n]["status"] == "identified"]
        comb = [r["parameters"][n] for r in rows if r["parameters"][n]["status"] == "combined"]
        s["parameters"][n] = {
            "identified": len(ident), "combined": len(comb),
            "prior": sum(r["parameters"][n]["status"] == "prior" for r in rows),
            "identified_within_3pct": float(np.mean([abs(p["error"]) <= 0.03 for p in ident])) if ident else None,
            "identified_coverage": float(np.mean([p["covered"] for p in ident])) if ident else None,
            "identified_median_abs_error": float(np.median([abs(p["error"]) for p in ident])) if ident else None,
            "combined_median_abs_error": float(np.median([abs(p["error"]) for p in comb])) if comb else None}
    ho = [h for r in rows for h in r["held_out"]]
    s["held_out"] = {"passes": len(ho), "calibrated_within_3pct": float(np.mean([abs(h["calibrated_error"]) <= 0.03
                                                                                for h in ho])),
                     "calibrated_max_abs": max(abs(h["calibrated_error"]) for h in ho),
                     "prior_max_abs": max(abs(h["prior_error"]) for h in ho),
                     "calibrated_not_worse_than_prior": float(np.mean(
                         [abs(h["calibrated_error"]) <= abs(h["prior_error"]) + 0.005 for h in ho])),
                     "worse_than_prior": [
                         {"log": r["log"], **h} for r in rows for h in r["held_out"]
                         if abs(h["calibrated_error"]) > abs(h["prior_error"])]}
    worse = s["held_out"]["worse_than_prior"]
    s["held_out"]["worse_than_prior_count"] = len(worse)
    s["held_out"]["worse_max_calibrated_minus_reachable"] = max(
        (abs(w["calibrated_error"] - w["reachable_error"]) for w in worse if math.isfinite(w["reachable_error"])),
        default=None)
    return s


def run(logs) -> tuple[list[dict], dict]:
    """The study over log numbers ``logs`` (an int n: 0 … n−1)."""
    ks = range(logs) if isinstance(logs, int) else logs
    with tempfile.TemporaryDirectory() as d:
        rows = [one_log(k, Path(d)) for k in ks]
    return rows, summarise(rows)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--logs", type=int, default=32)
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args(argv)
    rows, s = run(a.logs)
    for r in rows:
        par = " ".join(f"{n} {p['status'][:5]} {100 * p['error']:+.2f}%" for n, p in r["parameters"].items())
        ho = " ".join(f"{100 * h['calibrated_error']:+.2f}% (prior {100 * h['prior_error']:+.2f}%)"
                      for h in r["held_out"])
        print(f"{r['log']:2d} {r['passes']}p {'over' if r['overloaded'] else 'norm'} {r['transport'][:8]:8s} "
              f"{r['logged']:7s} | {par} | own {100 * r['own_energy']:+.2f}% | held out {ho}")
    print(json.dumps(s, indent=1))
    if a.json:
        a.json.write_text(json.dumps({"rows": rows, "summary": s}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
