"""Analysis of a finished DEM campaign: calibration on the training runs only, then the protocol
table of every held-out run for each transport model, with the seed-to-seed noise floor.

* constant ratio: ξ fitted on the training runs (:func:`scraperflow.dem.calibrate.calibrate`);
* flight spill: (β, M*, δ) fitted from the tracked particles of the training runs
  (:func:`scraperflow.dem.spill.calibrate_spill`), with the plateau cross-check and d/h_f;
* flight spill between compartments: the same fitted law with ``spill_dispersion =
  "compartment"`` (MODEL.md §3.5 decision rule; no parameter of its own).

The training runs are the plan's own, or those of another finished campaign (``training``:
fresh training runs scored against an existing held-out set).

Held-out runs and seed replicates are never used to choose a model or a parameter. A model the
solver cannot run yet is reported as not available (a note), not skipped silently.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import pandas as pd

from scraperflow.coalflow.transport import FlightSpill
from scraperflow.dem.calibrate import calibrate
from scraperflow.dem.campaign import RUNS_DIR, CampaignError, CampaignPlan, CampaignReport, TASK_FILE
from scraperflow.dem.observe import dem_observation, model_observation, protocol_context, seed_noise_floor
from scraperflow.dem.protocol import judge, plateau_of, protocol_errors
from scraperflow.dem.readers import DemOutputError, DemRun, read_case
from scraperflow.dem.spill import SpillFitError, calibrate_spill, run_spill_samples, spill_speed_test
from scraperflow.errors import UnsupportedSettingError
from scraperflow.io import OutputDir, write_csv, write_json
from scraperflow.params import SpillDispersion

MODELS = ("constant_ratio", "flight_spill", "flight_spill_compartment")
ANALYSIS_DIR = "analysis"
#: Spill-law fits :func:`analyse` offers, and the folder each writes to: MODEL.md §3.5 (compartment
#: samples, the plateaus a cross-check) and the experiment with the plateau balances in the fit.
SPILL_FITS = {"compartments": ANALYSIS_DIR, "plateau-constrained": "analysis-plateau-constrained"}
PIPELINE_ONLY_NOTE = ("this plan tests the pipeline, not the physics: its particles are larger than the flights "
                      "(d/h_f > 1), so the flights cannot hold or spill coal as in the real conveyor")


def read_runs(plan: CampaignPlan, root: str | Path, roles: tuple[str, ...] | None = None) -> dict[str, DemRun]:
    """The finished case folders of every task (of ``roles``, default all; error naming the first unfinished task)."""
    root, out = Path(root), {}
    for r in plan.runs:
        if roles is not None and r.role not in roles:
            continue
        folder = root / RUNS_DIR / r.name
        if not (folder / TASK_FILE).is_file():
            raise CampaignError(f"task {r.name} of plan {plan.name} has not finished ({folder}); run the campaign first")
        try:
            out[r.name] = read_case(folder)
        except DemOutputError as err:
            raise CampaignError(f"task {r.name}: {err}") from None
    return out


def analyse(plan: CampaignPlan, root: str | Path, spill_fit: str = "compartments",
            training: tuple[CampaignPlan, str | Path] | None = None) -> CampaignReport:
    """Calibrate on the training runs and score the held-out runs by the protocol (every model).

    ``spill_fit`` (a key of :data:`SPILL_FITS`) chooses the flight-spill fit: "compartments"
    (MODEL.md §3.5) or "plateau-constrained" (:func:`scraperflow.dem.spill.calibrate_spill` with
    ``plateau_constraint=True``). ``training`` = (plan, folder) of another finished campaign
    whose training runs calibrate the models instead of this plan's own (which are then not read).
    """
    if spill_fit not in SPILL_FITS:
        raise CampaignError(f"spill fit {spill_fit!r}: one of {', '.join(SPILL_FITS)}")
    if training is None:
        runs = read_runs(plan, root)
        train_plan, train_runs = plan, runs
    else:
        runs = read_runs(plan, root, roles=("held-out", "seed-replicate"))
        train_plan = training[0]
        train_runs = read_runs(train_plan, training[1], roles=("training",))
    train = [train_runs[r.name] for r in train_plan.by_role("training")]
    held = plan.by_role("held-out")
    notes: list[str] = []
    if not plan.tests_physics:
        notes.append(PIPELINE_ONLY_NOTE)
    if not train:
        raise CampaignError(f"plan {plan.name} has no training run: nothing to calibrate")
    cal = calibrate(train)
    closures: dict[str, FlightSpill] = {"constant_ratio": FlightSpill.constant_ratio(min(cal.xi, 1.0))}
    plateaus = {}
    for r in train:
        obs = dem_observation(r)
        plateaus[str(r.folder)] = plateau_of(obs, protocol_context(r.case, obs.frame_t_s))
    spill = None
    try:
        spill = calibrate_spill(train, plateaus_kg_per_m=plateaus,
                                plateau_constraint=spill_fit == "plateau-constrained")
        closures["flight_spill"] = spill.closure
        closures["flight_spill_compartment"] = replace(spill.closure, dispersion=SpillDispersion.COMPARTMENT)
    except SpillFitError as err:
        notes.append(f"flight_spill: no spill-law fit ({err})")
    speed_test = None
    if spill is not None and len({r.case.chain_speed_m_per_s for r in train}) >= 2:
        try:
            speed_test = spill_speed_test([run_spill_samples(r) for r in train], [r.folder.name for r in train],
                                          [max(len(r.frames) - 1, 1) for r in train])
        except SpillFitError as err:
            notes.append(f"chain-speed test of β: not done ({err})")
    floor, floor_of = None, None
    groups = plan.replicate_groups()
    if groups:
        floor_of, members = next(iter(groups.items()))
        floor = seed_noise_floor([runs[m.name] for m in members])
    else:
        notes.append("no seed replicates in the plan: no noise floor (pass = within the bound only)")
    tables: dict[str, dict[str, list]] = {}
    errors: dict[str, dict[str, dict]] = {}
    for h in held:
        run = runs[h.name]
        dem = dem_observation(run)
        ctx = protocol_context(run.case, dem.frame_t_s)
        tables[h.name], errors[h.name] = {}, {}
        for model, closure in closures.items():
            try:
                e = protocol_errors(model_observation(run, closure), dem, ctx)
            except UnsupportedSettingError as err:
                if h is held[0]:
                    notes.append(f"{model}: not available ({err})")
                continue
            errors[h.name][model] = e
            tables[h.name][model] = judge(e, floor)
    payload = {
        "plan": plan.name, "plan_file": plan.source, "tests_physics": plan.tests_physics, "spill_fit": spill_fit,
        "training": [r.name for r in train_plan.by_role("training")], "held_out": [r.name for r in held],
        "training_plan": train_plan.name, "training_folder": str(training[1]) if training else str(root),
        "calibration_constant_ratio": cal.to_dict(),
        "calibration_flight_spill": spill.to_dict() if spill is not None else None,
        "spill_speed_test": speed_test.to_dict() if speed_test is not None else None,
        "noise_floor": {"case": floor_of, "values": floor},
        "diameter_over_flight_height": {r.name: 2 * r.case.particle_radius_m / r.case.flight_height_m
                                        for r in (*train_plan.by_role("training"), *plan.runs)},
        "protocol": {h: {m: [row.to_dict() for row in rows] for m, rows in t.items()} for h, t in tables.items()},
        "notes": notes,
    }
    return CampaignReport(plan, tables, notes, payload)


def protocol_frame(report: CampaignReport) -> pd.DataFrame:
    """The protocol tables as one long table (run, model, statistic, error, bound, pass, floor)."""
    recs = []
    for run, by_model in report.tables.items():
        for model, rows in by_model.items():
            for row in rows:
                recs.append({"run": run, "model": model, **row.to_dict()})
    return pd.DataFrame.from_records(recs)


def write_report(report: CampaignReport, root: str | Path, records=None) -> Path:
    """Write ``analysis/`` (protocol.csv, campaign.json) as a whole (atomic replace); the
    plateau-constrained experiment goes to its own folder (:data:`SPILL_FITS`)."""
    target = Path(root) / SPILL_FITS[report.payload.get("spill_fit", "compartments")]
    with OutputDir(target, option="--out") as od:
        write_csv(od.file("protocol.csv"), protocol_frame(report),
                  header_comment="DEM validation protocol (DEM.md): model vs DEM on the held-out runs")
        write_json(od.file("campaign.json"), {**report.payload, "tasks": [r.to_dict() for r in records or []]})
    return target


def summary_lines(report: CampaignReport) -> list[str]:
    """Short lines for the console: calibrations, d/h_f, floor source, notes."""
    p = report.payload
    c = p["calibration_constant_ratio"]
    lines = [f"constant ratio: xi = {c['xi']:.4f} fitted on {', '.join(p['training'])}"]
    s = p["calibration_flight_spill"]
    if s is not None:
        lines.append(f"flight spill: beta = {s['surcharge_speed_ratio']:.3f}, M* = {s['flight_held_load_kg_per_m']:.1f} "
                     f"kg/m, delta = {s['spill_transition_kg_per_m']:.1f} kg/m (M_e = "
                     f"{s['effective_held_load_kg_per_m']:.1f} kg/m) from {s['n_samples']} compartment samples, "
                     f"loads {s['load_range_kg_per_m'][0]:.0f}-{s['load_range_kg_per_m'][1]:.0f} kg/m, "
                     f"rms {s['rms_kg_per_s']:.2f} kg/s, forward/back {s['forward_fraction']:.3f}")
        if not s["identified"]:
            lines.append(f"  not identified: only {s['samples_beyond_onset']} samples beyond the onset M* + delta, so "
                         "only (1 - beta)/delta is determined; the training loads must reach further")
        for run, chk in s["plateau_check"].items():
            lines.append(f"  plateau check {Path(run).name}: q_DEM {chk['plateau_kg_per_m']:.1f} kg/m, xi_plateau "
                         f"{chk['xi_plateau']:.4f}, xi(q_DEM) {chk['xi_fit']:.4f}")
    st = p.get("spill_speed_test")
    if st:
        ci = st["intervals_95"]
        lines.append(f"  95 % intervals (block bootstrap, {st['n_boot']} draws): beta {ci['beta'][0]:.3f}-"
                     f"{ci['beta'][1]:.3f}, M* {ci['held_load'][0]:.1f}-{ci['held_load'][1]:.1f} kg/m, delta "
                     f"{ci['transition'][0]:.1f}-{ci['transition'][1]:.1f} kg/m")
        lines.append(f"  beta against chain speed: d beta/d v_j = {st['beta_slope_per_m_per_s']:+.4f} s/m (95 % "
                     f"{ci['slope'][0]:+.4f} to {ci['slope'][1]:+.4f}, p = {st['p_value']:.3f}); "
                     + f"over the runs {st['run_level_slope_per_m_per_s']:+.4f} s/m (95 % "
                     f"{st['run_level_slope_95'][0]:+.4f} to {st['run_level_slope_95'][1]:+.4f}): "
                     + ("the data demand the dependence" if st["demanded"] else "no dependence demanded"))
        for name, r in st["per_run"].items():
            lines.append(f"    {name}: v_j {r['chain_speed_m_per_s']:.2f} m/s, beta {r['beta']:.3f} "
                         f"({r['beta_95'][0]:.3f}-{r['beta_95'][1]:.3f}), {r['n_samples']} samples")
    dh = sorted(set(round(v, 3) for v in p["diameter_over_flight_height"].values()))
    lines.append(f"d/h_f of the runs: {', '.join(f'{v:g}' for v in dh)}")
    nf = p["noise_floor"]
    lines.append(f"noise floor from the seed replicates of {nf['case']}" if nf["case"] else "no noise floor")
    lines += [f"note: {n}" for n in report.notes]
    return lines


