"""One-pass logs with collinear regressors: does the calibrated scenario beat the prior? (issue 19)

Two faces, each logged over one pass at constant speeds, so f1 ∫M dx and κ ∫h² dx are collinear:
- ``A``: a 250 m face whose frictions differ from the defaults (f 0.40, f1 0.38), logged at
  4.5 m/min haulage, 60 m/min chain, 30 r/min drums, 2 Hz with jitter, 3 % AR(1) noise and 10
  single-row spikes; the prior is the true geometry with the default frictions;
- ``A'``: the same with λ 0.5, not the prior's 0.35 (holding λ at the prior is then not the truth);
- ``B``: the case study (340 m, 6/40/35), overloaded (trough at the lateral-height cap), f1 0.55.

For each: calibrate on the log, then simulate held-out passes of the same face at other operating
points with the truth, the prior and the calibrated scenario (the finite volumes along a one-pass
path, :func:`scraperflow.calibrate.run.path_power_w`) and print the energy errors against the truth.
"reachable" is the truth with its component along the direction the log does not determine put back
at the prior's (:meth:`scraperflow.calibrate.fit.PriorProjection.nearest`): what a noise-free log of
the same pass would calibrate to. Where the prior beats the calibrated scenario, "reachable" shows
whether any calibration from this log could have done better.

Run: ``.venv/bin/python scripts/calibration_collinear.py [--quick]``.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from scraperflow.calibrate.drive import pieces_from_samples
from scraperflow.calibrate.log import read_log
from scraperflow.calibrate.run import calibrate, path_power_w
from scraperflow.calibrate.synth import SynthSettings, synthesize, synthetic_path
from scraperflow.scenario import load_scenario, scenario_from_dict


def face(length_m: float, speeds: tuple, resistance: dict | None = None, dx_m: float | None = None):
    data = load_scenario(None).model_dump()
    data["face"]["length_m"] = length_m
    data["speeds"].update(zip(("haulage_speed_m_per_min", "chain_speed_m_per_min", "drum_speed_r_per_min"), speeds))
    data["resistance"].update(resistance or {})
    if dx_m is not None:
        data["numerics"]["grid_dx_m"] = dx_m
    return scenario_from_dict(data)


def one_pass_energy_kwh(scenario, haulage_m_per_min: float, chain_m_per_min: float) -> float:
    """Energy of one pass (tail-ward, then the reversal stop) along the path model [kWh]."""
    st = SynthSettings(passes=1, pieces_per_pass=(1, 1), haulage_m_per_min=(haulage_m_per_min,) * 2,
                       chain_m_per_min=(chain_m_per_min,) * 2)
    pieces = synthetic_path(scenario, st, np.random.default_rng(0))
    t = np.linspace(pieces[0].t0_s, pieces[-1].t1_s, 4001)
    return float(np.trapezoid(path_power_w(scenario, pieces, t), t)) / 3.6e6


def write_log(path, truth, theta, speeds, *, dt_s, noise_fraction, spikes, seed):
    rng = np.random.default_rng(seed)
    st = SynthSettings(passes=1, pieces_per_pass=(1, 1), haulage_m_per_min=(speeds[0],) * 2,
                       chain_m_per_min=(speeds[1],) * 2, dt_s=dt_s, noise_kw=0.0, gaps=0, nan_rows=0)
    clean, _ = synthesize(truth, st, rng, theta_true=theta)
    mean_kw = float(clean["power_kw"].mean())
    st = dataclasses.replace(st, noise_kw=noise_fraction * mean_kw, noise_phi=0.8)
    frame, _ = synthesize(truth, st, np.random.default_rng(seed), theta_true=theta)
    at = rng.choice(len(frame), size=spikes, replace=False)
    frame.loc[at, "power_kw"] *= 1.5
    frame.to_csv(path, index=False)
    return frame


def study(name, truth, prior, held_out, tmp, *, dt_s, spikes, seed=19):
    th = [truth.resistance.chain_pan_friction, truth.resistance.coal_pan_friction,
          truth.resistance.coal_pan_friction * truth.resistance.lateral_pressure_coefficient]
    sp = (truth.speeds.haulage_speed_m_per_min, truth.speeds.chain_speed_m_per_min)
    path = f"{tmp}/{name}.csv"
    write_log(path, truth, th, sp, dt_s=dt_s, noise_fraction=0.03, spikes=spikes, seed=seed)
    log = read_log(path)
    r = calibrate(log, prior, rng=np.random.default_rng(0), n_boot=200)
    cal = r.scenario
    print(f"\n== face {name}: {truth.face.length_m:g} m, log at {sp[0]:g} m/min haulage, {sp[1]:g} m/min chain; "
          f"true f {th[0]:.3g}, f1 {th[1]:.3g}, λ {truth.resistance.lateral_pressure_coefficient:.3g}")
    for e in r.parameters:
        print(f"   {e.name:7s} {e.status:10s} value {e.value:.4f}  prior {e.prior:.4f}  [{e.ci_low:.4g}, {e.ci_high:.4g}]")
    print("  ", r.self_check.describe())
    # the log's own pass: measured (noisy) energy against the calibrated scenario along the same path
    own = r.self_check
    print(f"   own pass: calibrated scenario {100 * (own.scenario_kwh / own.measured_kwh - 1):+.2f} % of the measured")
    prior_own = log_energy_kwh(prior, r, log)
    print(f"   own pass: prior                {100 * (prior_own / own.measured_kwh - 1):+.2f} % of the measured")
    # what any calibration from this log can reach: the truth with its component along the undetermined direction
    # replaced by the prior's (PriorProjection.nearest), i.e. the calibration of a noise-free log
    best = None
    if r.projection is not None:
        f, f1, kappa = r.projection.nearest(th)
        best = with_resistance(truth, f, f1, kappa / f1)
        print(f"   reachable from this log (noise-free): f {f:.4f}, f1 {f1:.4f}, λ {kappa / f1:.4f}")
    rows = []
    for vq, vj in [sp, *held_out]:
        e_true = one_pass_energy_kwh(truth, vq, vj)
        e_prior = one_pass_energy_kwh(prior, vq, vj)
        e_cal = one_pass_energy_kwh(cal, vq, vj)
        e_best = one_pass_energy_kwh(best, vq, vj) if best is not None else float("nan")
        rows.append((vq, vj, e_true, 100 * (e_prior / e_true - 1), 100 * (e_cal / e_true - 1),
                     100 * (e_best / e_true - 1)))
        worse = abs(rows[-1][4]) > abs(rows[-1][3])
        print(f"   pass at {vq:4.1f} m/min, {vj:4.0f} m/min chain: truth {e_true:7.2f} kWh; prior "
              f"{rows[-1][3]:+6.2f} %, calibrated {rows[-1][4]:+6.2f} %, reachable {rows[-1][5]:+6.2f} %"
              + ("  (calibrated further off than the prior)" if worse else ""))
    return r, rows


def with_resistance(scenario, f: float, f1: float, lam: float):
    data = scenario.model_dump()
    data["resistance"].update(chain_pan_friction=float(f), coal_pan_friction=float(f1),
                              lateral_pressure_coefficient=float(lam))
    return scenario_from_dict(data)


def log_energy_kwh(scenario, r, log) -> float:
    from scraperflow.calibrate import shares as S
    from scraperflow.calibrate.run import log_pieces

    pieces = log_pieces(log, scenario.speeds.chain_speed_m_per_min / 60, tolerance_m=r.path_tolerance_m)
    w = S.energy_weights(log.time_s, log.segment, r.fitted)
    return float(w @ path_power_w(scenario, pieces, log.time_s)) / 3.6e6


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="coarser grids (0.45 m)")
    ap.add_argument("--tmp", default="/tmp")
    a = ap.parse_args()
    dx = 0.45 if a.quick else None
    truth_a = face(250.0, (4.5, 60.0, 30.0), {"chain_pan_friction": 0.40, "coal_pan_friction": 0.38}, dx)
    prior_a = face(250.0, (4.5, 60.0, 30.0), None, dx)
    study("A", truth_a, prior_a, [(3.0, 40.0), (6.0, 50.0), (7.0, 50.0), (8.0, 70.0), (5.0, 30.0)], a.tmp, dt_s=0.5,
          spikes=10)
    truth_a2 = face(250.0, (4.5, 60.0, 30.0), {"chain_pan_friction": 0.40, "coal_pan_friction": 0.38,
                                               "lateral_pressure_coefficient": 0.5}, dx)
    study("A'", truth_a2, prior_a, [(3.0, 40.0), (6.0, 50.0), (7.0, 50.0), (8.0, 70.0), (5.0, 30.0)], a.tmp,
          dt_s=0.5, spikes=10)
    truth_b = face(340.0, (6.0, 40.0, 35.0), {"coal_pan_friction": 0.55}, dx)
    prior_b = face(340.0, (6.0, 40.0, 35.0), None, dx)
    study("B", truth_b, prior_b, [(4.0, 40.0), (8.0, 50.0), (5.0, 30.0), (3.0, 40.0), (8.0, 70.0)], a.tmp, dt_s=1.0,
          spikes=10)


if __name__ == "__main__":
    main()
