"""``scraperflow dem run|read`` and ``scraperflow validate`` (DEM validation, docs/dem.md).

Exit codes as everywhere: 2 for bad input — an option out of its documented range (named as
typed, with its unit), a case that cannot be built, an output location that cannot work, a
CASE_DIR that is not a complete, readable case folder —; 1 for a failed run (the engine is
missing, fails, times out or leaves unreadable output).

Documented option ranges (``dem run``): ``--particle-radius`` [0.02, 0.5] m, ``--duration``
[1, 3600] s (whole seconds: the dump interval is 1 s), ``--length`` [5, 600] m (a section
of at most the longest face; meshes and chain grow with it), ``--feed-rate`` [1, 5000] kg/s,
``--np`` [1, 1024] processes. ``dem read --bin`` [0.01, 100] m and at most the trough length.
``validate --xi`` [0.1, 1.5] (and ξ v_j faster than the shearer in every case).
"""

from __future__ import annotations

import math
from pathlib import Path

import click
import numpy as np
import pandas as pd

from scraperflow.cli import _ui, main, verbosity_options
from scraperflow.cli._types import Count, Quantity
from scraperflow.errors import InputError
from scraperflow.io import LOG_FILE, OutputDir, check_out_dir, write_csv, write_json

DEFAULT_ROOT = Path("scraperflow-out")
CAMPAIGN_MARKER = "campaign-plan.json"
#: DemCase fields set by ``dem run`` options: the option named in an error instead of the field.
_CASE_OPTIONS = {
    "duration_s": ("--duration", "s"),
    "length_m": ("--length", "m"),
    "particle_radius_m": ("--particle-radius", "m"),
    "feed_rate_kg_per_s": ("--feed-rate", "kg/s"),
    "chain_speed_m_per_s": ("speeds.chain_speed_m_per_min (scenario) / speeds.haulage_speed_m_per_min", "m/min"),
    "pan_width_m": ("conveyor.pan_inner_width_m (scenario)", "m"),
    "source_width_m": ("shearer.loading_zone_width_m (scenario)", "m"),
    "haulage_speed_m_per_s": ("speeds.haulage_speed_m_per_min (scenario)", "m/min"),
}


def _case_error(err) -> InputError:
    """A DemCaseError restated with the option (or scenario field) that sets the field."""
    opt = _CASE_OPTIONS.get(getattr(err, "field", ""))
    if opt is None:
        return InputError(f"DEM case: {err}")
    return InputError(f"{opt[0]} [{opt[1]}]: {err.message}")


def _read(folder: Path, name: str, *, dumps: bool = True, need_dumps: bool = False, bar=None):
    """Read a case folder given by the user; any problem is bad input naming ``name`` (exit 2)."""
    from scraperflow.dem.readers import DemOutputError, read_case

    folder = Path(folder)
    if not folder.exists():
        raise InputError(f"{name}: {folder} does not exist")
    if not folder.is_dir():
        raise InputError(f"{name}: {folder} is a file, not a DEM case folder")
    try:
        run = read_case(folder, dumps=dumps, on_dump=None if bar is None else (lambda k, n: bar.update(k / n)))
    except DemOutputError as err:
        raise InputError(f"{name}: {err}") from None
    if need_dumps and not run.frames:
        raise InputError(f"{name}: {folder} has no particle dumps (post/dump.*.txt); they are needed for the "
                         "spatial distribution")
    return run


def _default_case_out(command: str, name: str) -> Path:
    return DEFAULT_ROOT / command / _safe(name)


@main.group()
def dem() -> None:
    """Run LIGGGHTS DEM cases of a conveyor section and read their outputs."""


@dem.command("run")
@click.argument("scenario_file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--particle-radius", type=Quantity("m", 0.02, 0.5, low_open=False), default=0.14, show_default=True,
              metavar="M", help="Nominal particle radius [m], in [0.02, 0.5] (0.14 m: the paper's; sizes 0.8/1/1.2 r).")
@click.option("--duration", type=Quantity("s", 1.0, 3600.0, low_open=False), default=60.0, show_default=True,
              metavar="S", help="Physical time [s], whole seconds in [1, 3600].")
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="Case folder [default: scraperflow-out/dem-run/<scenario>-r<radius>].")
@click.option("--length", type=Quantity("m", 5.0, 600.0, low_open=False), default=25.0, show_default=True,
              metavar="M", help="Length of the DEM section [m], in [5, 600].")
@click.option("--feed-rate", type=Quantity("kg/s", 1.0, 5000.0, low_open=False), default=None, metavar="KG_PER_S",
              help="Feed Q [kg/s], in [1, 5000] (default: the scenario's cutting rate).")
@click.option("--conveyor", type=click.Choice(["afc", "belt"]), default="afc", show_default=True,
              help="Flight chain on a fixed pan, or the pan as a belt.")
@click.option("--real-modulus", is_flag=True, help="Use Table 1's shear modulus 0.38 GPa (slower).")
@click.option("--np", "n_procs", type=Count("processes", 1, 1024), default=None, metavar="N",
              help="MPI processes, in [1, 1024] [default: available cores].")
@click.option("--overwrite", is_flag=True, help="Replace an existing case folder.")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
@verbosity_options
def run_cmd(scenario_file, particle_radius, duration, out, length, feed_rate, conveyor, real_modulus, n_procs,
            overwrite, no_progress) -> None:
    """Build and run a DEM section of SCENARIO_FILE (default: the embedded case study).

    The case is staged in a hidden folder beside the case folder and published when the
    engine has finished and its output reads back; a failed or interrupted run publishes
    nothing (the engine's ERROR line is in the message).
    """
    from scraperflow.dem import DemCaseError, case_from_scenario
    from scraperflow.dem.readers import MANIFEST_FILE, read_case
    from scraperflow.dem.runner import run_case
    from scraperflow.scenario import load_scenario

    scenario = load_scenario(scenario_file)
    folder = out or _default_case_out("dem-run", f"{scenario.name}-r{particle_radius:g}")
    folder = check_out_dir(folder, inputs=[scenario_file])
    if folder.is_dir() and any(folder.iterdir()):
        if not overwrite:
            raise InputError(f"--out [folder]: {folder} already holds a case; use --overwrite to replace it")
        if not ((folder / LOG_FILE).is_file() or (folder / MANIFEST_FILE).is_file()):
            raise InputError(f"--out [folder]: {folder} is not a DEM case folder; it would be replaced as a whole")
    try:
        case = case_from_scenario(scenario, length_m=length, particle_radius_m=particle_radius, duration_s=duration,
                                  feed_rate_kg_per_s=feed_rate, modulus="real" if real_modulus else "reduced",
                                  conveyor=conveyor)
    except DemCaseError as err:
        raise _case_error(err) from None
    r3 = sum(w * r ** 3 for w, r in zip(case.mass_fractions, case.radii_m))  # mass-weighted mean r³
    n_est = case.feed_rate_kg_per_s * min(case.duration_s, case.feed_end_s) / (
        case.materials.coal_density_kg_per_m3 * 4.0 / 3.0 * math.pi * r3)
    _ui.info(f"DEM case {case.name}: L = {case.length_m:g} m, v_j = {case.chain_speed_m_per_s:.4g} m/s, "
             f"v_q = {case.haulage_speed_m_per_s:.4g} m/s (sigma {case.direction:+d}), "
             f"Q = {case.feed_rate_kg_per_s:.4g} kg/s, r = {particle_radius:g} m, {duration:g} s, "
             f"dt = {case.timestep_s():.3e} s, about {n_est:.3g} particles -> {folder}")
    with OutputDir(folder, inputs=[scenario_file], markers=(LOG_FILE, MANIFEST_FILE)) as od:
        if no_progress:
            run_case(case, od.path, n_procs=n_procs, progress=False, scenario=scenario.model_dump())
        else:
            with _ui.Progress(f"DEM {case.name}", case.duration_s, "s physical") as bar:
                run_case(case, od.path, n_procs=n_procs, progress=bar.update, scenario=scenario.model_dump())
    _print_summary(read_case(folder))


def _print_summary(run) -> None:
    bal = run.mass_balance()
    s, c = run.sensors, run.case
    v = s.mean_speed_m_per_s()
    late = s.t_s >= 0.5 * c.duration_s
    echo = _ui.echo
    echo(f"case folder        {run.folder}")
    echo(f"wall time          {run.manifest.get('wall_time_s', float('nan')):.1f} s "
               f"({run.manifest['engine']['n_procs']} process(es))")
    echo(f"inserted           {bal.inserted_kg:.1f} kg (target {bal.target_kg:.1f} kg, {bal.feed_error:+.2%})")
    echo(f"on the trough      {bal.on_trough_kg:.1f} kg; discharged {bal.discharged_kg:.1f} kg")
    echo(f"mass balance error {bal.error:.2e}")
    if np.any(np.isfinite(v[late])):
        echo(f"coal speed         {np.nanmean(v[late]):.3f} m/s = {np.nanmean(v[late]) / c.chain_speed_m_per_s:.3f}"
                   " of the chain speed (bed, second half)")
    last = s.t_s >= 0.75 * c.duration_s
    for j, (x0, x1) in enumerate(c.sensor_windows_m):
        mean = np.mean(s.window_kg[last, j]) / (x1 - x0) if last.any() else math.nan
        echo(f"sensor {j + 1} [{x0:g}, {x1:g}] m: last-quarter mean {mean:.1f} kg/m")


@dem.command("read")
@click.argument("case_dir", type=click.Path(path_type=Path))
@click.option("--bin", "bin_m", type=Quantity("m", 0.01, 100.0, low_open=False), default=1.0, show_default=True,
              metavar="M", help="Profile bin width [m], in [0.01, 100] and at most the trough length.")
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="Output folder [default: scraperflow-out/dem-read/<CASE_DIR name>].")
@verbosity_options
def read_cmd(case_dir: Path, bin_m: float, out: Path | None) -> None:
    """Read a finished case: mass balance, coal speed, sensors; writes series, profiles, summary."""
    out = check_out_dir(out or _default_case_out("dem-read", Path(case_dir).resolve().name), inputs=[case_dir])
    with _ui.Progress("dem read: dumps", 1.0) as bar:
        run = _read(case_dir, "CASE_DIR", bar=bar)
    s, c = run.sensors, run.case
    if bin_m > c.length_m:
        raise InputError(f"--bin [m]: must not exceed the trough length {c.length_m:g} m, got {bin_m:g}")
    _print_summary(run)
    series = pd.DataFrame({"t_s": s.t_s, "bed_kg": s.bed_kg, "on_trough_kg": s.on_trough_kg,
                           "discharged_kg": s.discharged_kg, "inserted_kg": s.inserted_kg,
                           **{f"window{j + 1}_kg": s.window_kg[:, j] for j in range(s.window_kg.shape[1])}})
    edges = np.arange(0.0, c.length_m + 1e-9, bin_m)
    times = run.frame_times_s
    prof = run.profiles_kg_per_m(times, edges) if len(times) else np.zeros((0, len(edges) - 1))
    profiles = pd.DataFrame(prof, columns=[f"x{0.5 * (a + b):g}_m" for a, b in zip(edges[:-1], edges[1:])])
    profiles.insert(0, "t_s", times)
    with OutputDir(out, inputs=[case_dir]) as od:
        write_csv(od.file("series.csv"), series, header_comment="DEM sensor series [s, kg]")
        write_csv(od.file("profiles.csv"), profiles, header_comment=f"DEM load M(x, t) [kg/m], bins {bin_m:g} m")
        write_json(od.file("summary.json"), {"case_folder": str(case_dir), "mass_balance": run.mass_balance(),
                                             "case": c.to_dict(), "wall_time_s": run.manifest.get("wall_time_s")})
    _ui.echo(f"wrote {out}/series.csv, profiles.csv, summary.json, {LOG_FILE}")


@dem.command("campaign")
@click.argument("plan", metavar="PLAN")
@click.option("--out", type=click.Path(path_type=Path), default=None,
              help="Campaign folder [default: scraperflow-out/dem-campaign/<plan name>]; a rerun into it "
                   "skips every finished task.")
@click.option("--executor", type=click.Choice(["serial", "dask"]), default="serial", show_default=True,
              help="Run the tasks one after the other, or as Dask tasks.")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Dask scheduler address (implies --executor dask; its workers must see --out).")
@click.option("--workers", type=Count("workers", 1, 256), default=2, show_default=True, metavar="N",
              help="Workers of the LocalCluster when --executor dask has no --scheduler, in [1, 256].")
@click.option("--analyse-only", is_flag=True, help="Only analyse the finished tasks (no runs).")
@click.option("--spill-fit", type=click.Choice(["compartments", "plateau-constrained"]), default="compartments",
              show_default=True,
              help="Flight-spill fit: tracked compartment samples (MODEL §3.5, plateaus a cross-check), or the "
                   "experiment that also fits the training plateaus' mass balance (written to "
                   "OUT/analysis-plateau-constrained/).")
@click.option("--only", default=None, metavar="NAMES",
              help="Run only these tasks of the plan (comma-separated names; the analysis is skipped). Two "
                   "campaigns with disjoint --only share one --out, e.g. one process per core.")
@click.option("--training-from", "training_from", type=click.Path(path_type=Path), default=None, metavar="DIR",
              help="Calibrate on the training runs of the finished campaign in DIR (its plan from its "
                   "campaign-plan.json) instead of this plan's own, which are then neither run nor read.")
@verbosity_options
def campaign_cmd(plan, out, executor, scheduler, workers, analyse_only, spill_fit, only, training_from) -> None:
    """Run a DEM validation campaign PLAN (a TOML plan file or a built-in: ci, heldout-r0.05,
    size-r0.07, size-r0.04, training-r0.05-fresh).

    Each run of the plan is one task, published whole when it finishes; a rerun never redoes a
    finished task. Then ξ and the spill law are fitted on the training runs and every held-out
    run is scored by the validation protocol (docs/dem.md) for each transport model, with the
    seed-to-seed noise floor; the tables go to OUT/analysis/.
    """
    import time as _time

    from scraperflow.dem.analysis import analyse, summary_lines, write_report
    from scraperflow.dem.campaign import execute, load_plan
    from scraperflow.dem.protocol import format_protocol

    import dataclasses
    import json

    p = load_plan(plan)
    training = None
    if training_from is not None:
        marker = Path(training_from) / CAMPAIGN_MARKER
        if not marker.is_file():
            raise InputError(f"--training-from: {training_from} is not a campaign folder (no {CAMPAIGN_MARKER})")
        m = json.loads(marker.read_text())
        training = (load_plan(m.get("plan_file") or m["plan"]), Path(training_from))
    run_plan = p
    if only is not None:
        names = [n.strip() for n in only.split(",") if n.strip()]
        unknown = [n for n in names if n not in {r.name for r in p.runs}]
        if unknown or not names:
            raise InputError(f"--only: {', '.join(unknown) or '(empty)'} not a task of plan {p.name} "
                             f"({', '.join(r.name for r in p.runs)})")
        run_plan = dataclasses.replace(p, runs=tuple(r for r in p.runs if r.name in names))
    elif training is not None:
        run_plan = dataclasses.replace(p, runs=tuple(r for r in p.runs if r.role != "training"))
    root = out or (DEFAULT_ROOT / "dem-campaign" / _safe(p.name))
    root = check_out_dir(root, markers=(CAMPAIGN_MARKER,))
    root.mkdir(parents=True, exist_ok=True)
    write_json(root / CAMPAIGN_MARKER, {"kind": "scraperflow-dem-campaign", "plan": p.name, "plan_file": p.source})
    if scheduler is not None:
        executor = "dask"
    echo = _ui.echo
    echo(f"campaign {p.name}: {len(run_plan.runs)} task(s) -> {root}" + ("" if p.tests_physics else
                                                                   " (tests the pipeline, not the physics)"))
    t0 = _time.perf_counter()
    records = []
    if not analyse_only:
        with _ui.Progress(f"campaign {p.name}", len(run_plan.runs), "tasks") as bar:
            def done(rec):
                bar.advance()
                _ui.info(f"task {rec.name} ({rec.role}): {rec.status}, {rec.wall_time_s:.1f} s")

            records = execute(run_plan, root, executor=executor, scheduler=scheduler, workers=workers, on_done=done)
        n_done = sum(r.status == "done" for r in records)
        echo(f"tasks: {n_done} run, {len(records) - n_done} already finished (skipped)")
    if only is not None:
        echo(f"--only: analysis skipped; campaign wall time {_time.perf_counter() - t0:.1f} s")
        return
    rep = analyse(p, root, spill_fit=spill_fit, training=training)
    target = write_report(rep, root, records)
    for line in summary_lines(rep):
        echo(line)
    for run, by_model in rep.tables.items():
        if by_model:
            echo(format_protocol(by_model, title=f"\nprotocol, held-out run {run} (error = model - DEM)"))
    echo(f"\ncampaign wall time {_time.perf_counter() - t0:.1f} s; wrote {target}/protocol.csv, campaign.json")


@main.command("validate")
@click.argument("case_dirs", metavar="CASE_DIR...", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--calibrate", "do_calibrate", is_flag=True,
              help="Fit the coal velocity ratio ξ on CASE_DIRS and compare calibrated with uncalibrated.")
@click.option("--holdout", multiple=True, type=click.Path(path_type=Path),
              help="Held-out case folder, validated with the fitted ξ (repeatable; with --calibrate).")
@click.option("--xi", type=Quantity("-", 0.1, 1.5, low_open=False), default=None, metavar="XI",
              help="Coal velocity ratio of the model [-], in [0.1, 1.5] (default 1).")
@click.option("--calibration", "cal_file", type=click.Path(path_type=Path), default=None,
              help="Use the ξ of a stored calibration JSON.")
@click.option("--scenario", "scenario_file", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Scenario TOML whose transport models are scored (default: the scenario stored in the case "
                   "manifest, else the embedded case study).")
@click.option("--dispersion-test", is_flag=True, help="With --calibrate: also test a dispersion coefficient.")
@click.option("--whole-run", is_flag=True, help="Score Table 4 on whole-run series (default: transient windows).")
@click.option("--noise-floor", "floor_dirs", multiple=True, type=click.Path(path_type=Path),
              help="Seed replicate case folder for the protocol's noise floor (repeatable, at least 2).")
@click.option("--out", type=click.Path(path_type=Path), default=DEFAULT_ROOT / "validate",
              show_default=True, help="Output folder (an earlier output folder is replaced as a whole).")
@click.option("--no-figures", is_flag=True, help="Skip the PNG figures.")
@verbosity_options
def validate_cmd(case_dirs, do_calibrate, holdout, xi, cal_file, scenario_file, dispersion_test, whole_run, floor_dirs,
                 out, no_figures) -> None:
    """Score DEM runs by the validation protocol (docs/dem.md) and, for comparison with the paper, Table 4.

    Both transport models are scored side by side, the scenario's own first: flight spill
    (β, M*, δ from the scenario, or the DEM calibration scaled to the case's flights) and the
    constant ratio (ξ from --xi, --calibration or --calibrate, else coal.coal_velocity_ratio).
    The protocol table gives each statistic, its bound, the seed-to-seed noise floor (from
    --noise-floor replicates) and pass/fail; Table 4 gives K-S p with n, D and a block-bootstrap p,
    Spearman R pooled and within each window or profile time, MAD and quantile errors.
    """
    from dataclasses import replace

    from scraperflow.dem.calibrate import CALIBRATION_PLAN, calibrate, misfit, read_calibration, write_calibration
    from scraperflow.dem.compare import DEFAULT_PLAN, case_flight_spill, compare_run, dem_samples
    from scraperflow.dem.figures import comparison_figures, plot_misfit
    from scraperflow.dem.protocol import format_protocol
    from scraperflow.validate import format_side_by_side, format_table4, table4_frame

    if (xi is not None) + (cal_file is not None) + bool(do_calibrate) > 1:
        raise InputError("choose one of --xi, --calibration and --calibrate")
    if holdout and not do_calibrate:
        raise InputError("--holdout needs --calibrate")
    if len(floor_dirs) == 1:
        raise InputError("--noise-floor: give at least 2 seed replicates (DEM.md asks for 3)")
    out = check_out_dir(out, inputs=[*case_dirs, *holdout, cal_file, *floor_dirs])
    plan = replace(DEFAULT_PLAN, transient_window_s=None) if whole_run else DEFAULT_PLAN
    with _ui.Progress("validate: reading cases", len(case_dirs) + len(holdout), "cases") as bar:
        runs, held = [], []
        for d in case_dirs:
            runs.append(_read(d, "CASE_DIR", need_dumps=True))
            bar.advance()
        for d in holdout:
            held.append(_read(d, "--holdout", need_dumps=True))
            bar.advance()
    floor = None
    if floor_dirs:
        from scraperflow.dem.observe import seed_noise_floor

        try:
            floor = seed_noise_floor([_read(d, "--noise-floor", need_dumps=True) for d in floor_dirs])
        except ValueError as err:
            raise InputError(f"--noise-floor: {err}") from None
    cal = None
    echo = _ui.echo
    if do_calibrate:
        with _ui.Progress("validate: calibrating xi", 1.0) as bar:
            cal = calibrate(runs, holdout=held, fit_dispersion=dispersion_test)
            bar.update(1.0)
        xi_used = cal.xi
        echo(f"calibrated coal velocity ratio xi = {cal.xi:.4f} on {len(runs)} run(s)"
                   + (f" (per run: {', '.join(f'{v:.3f}' for v in cal.per_run_xi.values())})" if len(runs) > 1 else ""))
        if cal.dispersion_test is not None:
            d = cal.dispersion_test
            echo(f"dispersion test: D = {d.dispersion_m2_per_s:.3g} m2/s, misfit gain {d.relative_gain:.1%} "
                       f"on the {d.judged_on} runs -> {'earned' if d.earned else 'not earned'} "
                       "(evidence only: the solver has no dispersion term)")
            for folder, fk in d.front.items():
                if fk.note is not None:
                    _ui.warn(f"dispersion test, front kinematics of {folder}: {fk.note}")
    elif cal_file is not None:
        xi_used = _read_calibration(cal_file, read_calibration).xi
    scenario, scenario_source = _validation_scenario(scenario_file, runs[0])
    if cal is None and cal_file is None:
        xi_used = scenario.coal.coal_velocity_ratio if xi is None else xi
    source = "--xi" if cal is None and cal_file is None else ("--calibration" if cal is None else "--calibrate")
    if cal is None and cal_file is None and xi is None:
        source = f"coal.coal_velocity_ratio of {scenario_source}"
    if not (math.isfinite(xi_used) and 0.1 <= xi_used <= 1.5):
        raise InputError(f"{source} [-]: the coal velocity ratio must lie in [0.1, 1.5], got {xi_used:g}")
    for run in (*runs, *held):
        c = run.case
        if xi_used * c.chain_speed_m_per_s - c.direction * c.haulage_speed_m_per_s <= 0:
            raise InputError(f"{source} [-]: at xi = {xi_used:g} the coal ({xi_used * c.chain_speed_m_per_s:.3g} m/s) "
                             f"is not faster than the shearer ({c.haulage_speed_m_per_s:.3g} m/s, with the chain) "
                             f"in {run.folder}")
    spill = {str(run.folder): case_flight_spill(run.case, scenario) for run in (*runs, *held)}
    own = scenario.coal.transport_model.value
    echo(f"transport models scored side by side, the scenario's own ({own}) first; scenario: {scenario_source}")
    closure0, params0 = spill[str((runs + held)[0].folder)]
    echo("  flight_spill: " + ", ".join(f"{k} = {v[0]:.4g} ({v[1]})" for k, v in params0.items()))
    echo(f"  constant_ratio: coal_velocity_ratio xi = {xi_used:.4g} ({source})"
         + ("; and xi = 1 (uncalibrated)" if cal is not None else ""))
    frames, summaries, protocols = [], [], []
    n_variants = (2 if cal is not None else 1) + 1
    with OutputDir(out, inputs=[*case_dirs, *holdout, cal_file, scenario_file]) as od, \
            _ui.Progress("validate: comparisons", n_variants * (len(runs) + len(held)), "comparisons") as bar:
        for role, group in (("case", runs), ("holdout", held)):
            for run in group:
                fs, fs_params = spill[str(run.folder)]
                ratio = [(1.0, "uncalibrated", f"xi={1.0:.3f}")] if cal is not None else []
                ratio.append((xi_used, "calibrated" if cal is not None else "model", f"xi={xi_used:.3f}"))
                spill_variant = [(fs, "flight_spill", f"flight_spill beta={fs.surcharge_speed_ratio:.3f}")]
                variants = spill_variant + ratio if own == "flight_spill" else ratio + spill_variant
                done = {}
                for x, tag, name in variants:
                    cmp = compare_run(run, x, plan, label=f"{run.case.name} [{role}, {tag}, {name}]")
                    _check_samples(cmp, run, "CASE_DIR" if role == "case" else "--holdout", whole_run)
                    done[tag] = cmp
                    echo(format_table4(cmp.stats, title="\n" + cmp.label, units=_units()))
                    arr = ", ".join(f"{a.difference_s:+.2f}" for a in cmp.arrival)
                    echo(f"plateau: DEM {cmp.plateau.dem_kg_per_m:.1f} kg/m, model "
                               f"{cmp.plateau.model_kg_per_m:.1f} kg/m ({cmp.plateau.relative_error:+.1%}); "
                               f"arrival DEM - model: {arr} s; mass balance {cmp.mass_balance.error:.2e}")
                    tab = table4_frame(cmp.stats, label=cmp.label)
                    tab.insert(1, "case_folder", str(run.folder))
                    tab.insert(2, "role", role)
                    tab.insert(3, "transport_model", cmp.transport["transport_model"])
                    tab.insert(4, "xi", x if tag != "flight_spill" else float("nan"))
                    tab.insert(5, "surcharge_speed_ratio", fs.surcharge_speed_ratio if tag == "flight_spill" else float("nan"))
                    tab.insert(6, "flight_held_load_kg_per_m",
                               fs.flight_held_load_kg_per_m if tag == "flight_spill" else float("nan"))
                    tab.insert(7, "spill_transition_kg_per_m",
                               fs.spill_transition_kg_per_m if tag == "flight_spill" else float("nan"))
                    frames.append(tab)
                    summaries.append(cmp.summary())
                    stem = f"{_safe(run.case.name)}_{role}_{tag}"
                    for name_, p in cmp.pairs.items():
                        write_csv(od.file(f"{stem}_{name_}.csv"),
                                  pd.DataFrame({"coord": p.coord, "group": p.group, "model": p.model, "dem": p.dem}),
                                  header_comment=f"{name_} [{p.unit}] model vs DEM; coord = time [s] or x [m]")
                    if not no_figures and tag != "uncalibrated":
                        comparison_figures(cmp, od.path, stem)
                    bar.advance()
                prot = _protocol(run, [(name, x) for x, _, name in variants], floor)
                echo(format_protocol(prot, title=f"\n{run.case.name} [{role}]: validation protocol (error = model - DEM)"
                                     + ("" if floor is not None else "; no noise floor (--noise-floor)")))
                protocols.append({"case_folder": str(run.folder), "role": role,
                                  "models": {k: [r.to_dict() for r in v] for k, v in prot.items()}})
                ratio_tag = "calibrated" if cal is not None else "model"
                echo(format_side_by_side(done["flight_spill"].stats, done[ratio_tag].stats,
                                         labels=("spill", f"xi={xi_used:.3f}"),
                                         title=f"\n{run.case.name} [{role}]: flight spill vs constant ratio"))
                if cal is not None:
                    echo(format_side_by_side(done["uncalibrated"].stats, done["calibrated"].stats,
                                             labels=("xi=1", f"xi={xi_used:.3f}"),
                                             title=f"\n{run.case.name} [{role}]: uncalibrated vs calibrated"))
        write_csv(od.file("table4.csv"), pd.concat(frames, ignore_index=True),
                  header_comment="Table-4 statistics (Lu et al. 2025) of the 1-D model vs DEM")
        payload = {"xi": xi_used, "comparisons": summaries, "protocol": protocols, "noise_floor": floor,
                   "scenario_source": scenario_source, "scenario_transport_model": own,
                   "transport_models": {
                       "flight_spill": {k: {"value": v[0], "source": v[1]} for k, v in params0.items()},
                       "constant_ratio": {"coal_velocity_ratio": {"value": xi_used, "source": source}}}}
        if cal is not None:
            write_calibration(od.file("calibration.json"), cal)
            payload["calibration"] = cal.to_dict()
            if not no_figures:
                sm = [dem_samples(r, CALIBRATION_PLAN) for r in runs]
                grid = np.linspace(max(0.5, cal.xi - 0.15), min(1.0, cal.xi + 0.15), 31)
                plot_misfit(grid, [misfit(sm, g) for g in grid], cal.xi, od.file("calibration_misfit.png"),
                            title=f"calibration misfit of {len(runs)} run(s)")
        write_json(od.file("validation.json"), payload)
    echo(f"\nwrote {out}/table4.csv, validation.json" + (", calibration.json" if cal else "")
         + f", {LOG_FILE}" + ("" if no_figures else " and figures"))


def _validation_scenario(path, run):
    """The scenario whose transport models validate scores, and where it comes from.

    ``--scenario FILE``; else the scenario the case was derived from (its manifest's ``scenario``);
    else the embedded case study. A bad file or stored scenario is bad input naming it.
    """
    from scraperflow.scenario import case_study, load_scenario, scenario_from_dict

    if path is not None:
        try:
            return load_scenario(path), str(path)
        except InputError as err:
            raise InputError(f"--scenario: {err}") from None
    stored = (run.manifest or {}).get("scenario")
    if isinstance(stored, dict):
        try:
            return scenario_from_dict(stored), f"stored in {run.folder}/manifest.json"
        except InputError as err:
            raise InputError(f"CASE_DIR {run.folder}: the scenario in manifest.json: {err}") from None
    return case_study(), "the embedded case study (the case manifest stores none)"


def _protocol(run, models, floor) -> dict:
    """Protocol rows of each (label, closure) against ``run`` (a model the solver cannot run: left out, warned)."""
    from scraperflow.dem.observe import run_errors
    from scraperflow.dem.protocol import judge
    from scraperflow.errors import UnsupportedSettingError

    out = {}
    for label, closure in models:
        try:
            out[label] = judge(run_errors(run, closure), floor)
        except UnsupportedSettingError as err:
            _ui.warn(f"protocol, {label}: not available ({err})")
    return out


def _read_calibration(path: Path, reader):
    """A stored calibration given by --calibration; a missing or broken file is bad input."""
    if not Path(path).is_file():
        raise InputError(f"--calibration: {path} is not a file")
    try:
        return reader(path)
    except InputError as err:
        raise InputError(f"--calibration: {err}") from None
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise InputError(f"--calibration: {path} is not a readable calibration JSON ({err})") from None


def _check_samples(cmp, run, name: str, whole_run: bool) -> None:
    """Refuse a comparison with no Table-4 quantity sampled (an all-NaN row); warn for some."""
    thin = [k for k, p in cmp.pairs.items() if len(p.dem) < 2]
    if not thin:
        return
    hint = "" if whole_run else "; --whole-run scores the whole run instead of the transient windows"
    text = (f"{run.folder} gives fewer than 2 samples of {', '.join(thin)} (run of {run.case.duration_s:g} s, "
            f"{len(run.frames)} particle dump(s)){hint}")
    if len(thin) == len(cmp.pairs):
        raise InputError(f"{name}: {text}; nothing to compare")
    _ui.warn(f"{text}: those statistics are NaN")


def _units() -> dict:
    from scraperflow.dem.compare import SERIES_UNITS

    return SERIES_UNITS


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name)
