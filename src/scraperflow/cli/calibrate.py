"""``scraperflow calibrate``: fit resistance coefficients (and the transport's speed ratio ξ or β) to a drive log.

``scraperflow calibrate --synthesize OUT.csv`` writes a synthetic log from the model instead.
"""

from __future__ import annotations

from pathlib import Path

import click

from scraperflow.cli import _ui, main
from scraperflow.errors import InputError


def _theta_option(value, name):
    if value is not None and not (0 <= value <= 1):
        raise InputError(f"{name} [-] must lie in [0, 1], got {value}")


@main.command()
@click.argument("log_file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.argument("scenario_file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("scraperflow-out/calibrate"), show_default=True, help="Output folder.")
@click.option("--seed", type=int, default=0, show_default=True,
              help="Seed of the draws of θ and the drive-split bootstrap (and of --synthesize).")
@click.option("--bootstrap", "n_boot", type=click.IntRange(50, 100000), default=400, show_default=True,
              help="Draws of θ from its covariance (intervals of λ and the derived shares) and replicates of "
                   "the drive-split bootstrap.")
@click.option("--gap-limit-s", type=float, default=None, metavar="S",
              help="Gaps longer than this split the log into segments [s] (default max(10 s, 10 × median step)).")
@click.option("--fit-until-s", type=float, default=None, metavar="S",
              help="Fit on rows up to this time [s]; predict the rest (held-out check).")
@click.option("--fit-transport/--no-fit-transport", "--fit-xi/--no-fit-xi", "fit_transport", default=None,
              help="Fit the transport's speed ratio on delivered_t_per_h: ξ (constant_ratio) or β (flight_spill, "
                   "M* and δ held) (default: when it is logged).")
@click.option("--path-tolerance-m", type=float, default=None, metavar="M",
              help="Largest deviation of a logged position from its straight path piece [m] "
                   "(default max(0.01 m, 4 × the estimated position noise)).")
@click.option("--tag-map", "tag_map", type=click.Path(dir_okay=False, path_type=Path), default=None, metavar="TOML",
              help="Which tag (or column) of a historian export is which quantity, and its unit "
                   "(docs/calibration.md, 'Logs as mines keep them').")
@click.option("--no-figures", is_flag=True, default=False, help="Skip the PNG figures.")
@click.option("--synthesize", "synth_out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              metavar="OUT.csv", help="Write a synthetic log from the model (the first argument is then the scenario).")
@click.option("--passes", type=click.IntRange(1, 50), default=2, show_default=True, help="--synthesize: passes.")
@click.option("--noise-kw", type=float, default=10.0, show_default=True, help="--synthesize: AR(1) noise std [kW].")
@click.option("--noise-phi", type=float, default=0.8, show_default=True, help="--synthesize: AR(1) coefficient [-].")
@click.option("--dt-s", type=float, default=1.0, show_default=True, help="--synthesize: sampling step [s].")
@click.option("--gaps", type=click.IntRange(0, 100), default=2, show_default=True, help="--synthesize: logging gaps.")
@click.option("--delivered/--no-delivered", default=False, help="--synthesize: add delivered_t_per_h.")
@click.option("--per-drive", is_flag=True, default=False, help="--synthesize: power_head_kw/power_tail_kw columns.")
@click.option("--long-format", is_flag=True, default=False,
              help="--synthesize: a historian export (timestamp, tag, value) with motor currents, a VFD frequency and "
                   "a shield number, and its tag map OUT.tags.toml (needs drives.motor_pole_pairs, drives.gear_ratio, "
                   "drives.motor_power_factor).")
@click.option("--pieces-per-pass", type=click.IntRange(1, 20), nargs=2, default=(2, 3), show_default=True,
              metavar="MIN MAX", help="--synthesize: fewest and most haulage-speed pieces of a pass.")
@click.option("--haulage-range", type=float, nargs=2, default=(4.0, 9.0), show_default=True, metavar="MIN MAX",
              help="--synthesize: range of the haulage speed of a piece [m/min].")
@click.option("--true-f", type=float, default=None, help="--synthesize: true chain–pan friction f [-].")
@click.option("--true-f1", type=float, default=None, help="--synthesize: true coal–pan friction f1 [-].")
@click.option("--true-lambda", type=float, default=None, help="--synthesize: true lateral pressure coefficient λ [-].")
@click.option("--true-xi", type=float, default=None,
              help="--synthesize: true coal/chain velocity ratio ξ [-] (constant_ratio scenarios).")
@click.option("--true-beta", type=float, default=None,
              help="--synthesize: true surcharge speed ratio β [-] (flight_spill scenarios; M* and δ the scenario's).")
def calibrate(log_file, scenario_file, out_dir, seed, n_boot, gap_limit_s, fit_until_s, fit_transport,
              path_tolerance_m, tag_map, no_figures, synth_out, passes, noise_kw, noise_phi, dt_s, gaps, delivered, per_drive,
              long_format, pieces_per_pass, haulage_range, true_f, true_f1, true_lambda, true_xi, true_beta):
    """Calibrate SCENARIO_FILE (default: the case study) to the drive log LOG_FILE (CSV or Parquet)."""
    import time

    import numpy as np

    from scraperflow.scenario import load_scenario

    if synth_out is not None:
        if scenario_file is not None:
            raise InputError("--synthesize takes at most one argument, the scenario file")
        from scraperflow.io import check_out_file

        check_out_file(synth_out, "--synthesize", inputs=[log_file])  # before any work
        _synthesize(load_scenario(log_file), synth_out, seed=seed, passes=passes, noise_kw=noise_kw,
                    noise_phi=noise_phi, dt_s=dt_s, gaps=gaps, delivered=delivered, per_drive=per_drive,
                    truth=(true_f, true_f1, true_lambda), xi=true_xi, beta=true_beta, pieces=tuple(pieces_per_pass),
                    haulage=tuple(haulage_range), long_format=long_format)
        return
    if log_file is None:
        raise InputError("calibrate: give a LOG_FILE (or --synthesize OUT.csv)")
    if path_tolerance_m is not None and not (path_tolerance_m > 0):
        raise InputError(f"--path-tolerance-m [m] must be > 0, got {path_tolerance_m}")
    from scraperflow.calibrate.log import read_log
    from scraperflow.calibrate.outputs import write_outputs
    from scraperflow.calibrate.run import calibrate as run_calibration

    from scraperflow.adapter import drive_train

    scenario = load_scenario(scenario_file)
    t0 = time.perf_counter()
    log = read_log(log_file, gap_limit_s=gap_limit_s, tag_map=tag_map, drive_train=drive_train(scenario))
    t_read = time.perf_counter() - t0
    result = run_calibration(log, scenario, rng=np.random.default_rng(seed), n_boot=n_boot, fit_until_s=fit_until_s,
                             fit_transport=fit_transport, tolerance_m=path_tolerance_m)
    t0 = time.perf_counter()
    settings = {"scenario": str(scenario_file) if scenario_file else "embedded case study",
                "scenario_name": scenario.name, "bootstrap_replicates": n_boot, "gap_limit_s": log.gap_limit_s,
                "dropped_rows": log.dropped_rows, "fit_until_s": fit_until_s,
                "fit_transport": bool(fit_transport) if fit_transport is not None else log.delivered_kg_per_s is not None,
                "transport_model": scenario.coal.transport_model.value,
                "path_tolerance_m": path_tolerance_m, "tag_map": str(tag_map) if tag_map else None,
                "conversions": dict(log.conversions)}
    names = write_outputs(result, out_dir, log_name=Path(log_file).name, seed=seed, figures=not no_figures,
                          settings=settings)
    t_out = time.perf_counter() - t0
    _report(result, log, out_dir, names, {"read": t_read, **result.timings_s, "outputs": t_out})
    if result.self_check is not None and not result.self_check.passed:
        from scraperflow.calibrate.result import SelfCheckError

        raise SelfCheckError(f"calibrate: {result.self_check.describe()}: the calibrated scenario does not reproduce "
                             "the fit, so calibrated_scenario.toml was not written (this is a bug; the other outputs "
                             f"are in {out_dir}/)")


def _report(result, log, out_dir, names, timings):
    import math

    from rich.table import Table

    con = _ui.console()
    if not con.is_terminal:  # piped: do not squeeze the scenario keys into 80 columns
        con = _ui.console(width=130)
    tab = Table(title=f"scraperflow calibrate — {log.source}", header_style="bold")
    for col in ("parameter", "scenario key", "value", "95 % interval", "±", "prior", "status"):
        tab.add_column(col)
    style = {"identified": "{}", "combined": "[bold yellow]{}[/]", "prior": "[bold red]{}[/]"}
    for e in result.parameters:
        ci = f"[{e.ci_low:.4g}, {e.ci_high:.4g}]" if math.isfinite(e.ci_low) else "— (held)"
        tab.add_row(e.name, e.key or "(f1·λ)", f"{e.value:.4g}", ci, _pct(e.rel_half_width), f"{e.prior:.4g}",
                    style[e.status].format(e.status))
    con.print(tab)
    con.print("status: identified = the log determines it; combined = fitted along the combination of collinear "
              "parameters the log fixes, the undetermined direction held at the prior (interval given that); prior = "
              "not fitted. The calibrated scenario carries the values of this table.")
    if result.passes:
        pt = Table(title="energy per pass and stop", header_style="bold")
        for col in ("stage", "kind", "start [min]", "duration [min]", "coal [t]", "measured [kWh]", "fit [kWh]",
                    "calibrated scenario [kWh]", "difference [%]", "measured [kWh/t]", "predicted [kWh/t]"):
            pt.add_column(col)
        for p in result.passes:
            diff = 100 * (p.scenario_kwh / p.measured_kwh - 1) if p.measured_kwh > 0 else math.nan
            kind = p.kind + (f" {p.pattern}" if p.pattern else "")
            spec = (lambda v: "—" if not math.isfinite(v) else f"{v:.3f}")
            pt.add_row(str(p.index + 1), kind, f"{p.start_s / 60:.1f}", f"{p.duration_s / 60:.1f}",
                       f"{p.coal_t:.0f}", f"{p.measured_kwh:.2f}", f"{p.predicted_kwh:.2f}", f"{p.scenario_kwh:.2f}",
                       f"{diff:+.2f}", spec(p.measured_kwh_per_t), spec(p.predicted_kwh_per_t))
        con.print(pt)
    if result.derived:
        der = Table(title="derived from the fit", header_style="bold")
        for col in ("quantity", "value [-]", "95 % interval [-]", "source"):
            der.add_column(col)
        for d in result.derived:
            der.add_row(d.name.replace("_", " "), f"{d.value:.4f}",
                        f"[{d.ci_low:.4f}, {d.ci_high:.4f}]" if d.fitted else "— (not fitted)", d.source)
        con.print(der)
    con.print(f"rows {result.time_s.size} ({int(result.fitted.sum())} fitted, {log.dropped_rows} dropped), "
              f"segments {log.n_segments}; R² = {result.r2:.4f}; power MAE = {result.mae_w / 1e3:.1f} kW "
              f"({100 * result.mae_fraction:.2f} %); residual lag-1 autocorrelation {result.residual_lag1:.2f}; "
              f"AR(1) ρ {result.residual_ar1:.2f}, HAC lags {result.hac_lags}; "
              f"condition number {result.condition_number:.3g}; "
              f"path: {result.path_pieces} pieces at tolerance {result.path_tolerance_m:.3g} m")
    if result.transport:
        con.print(result.transport["description"])
    for k, v in log.conversions.items():
        if v and k not in ("layout", "tag_map"):
            con.print(f"{k.replace('_', ' ')}: {v}")
    for m in result.messages:
        con.print(f"[bold yellow]warning[/] {m}")
    if not result.fit_ok:
        con.print("[bold red]no confident fit[/]: the calibrated scenario keeps the prior values")
    if result.self_check is not None:
        con.print(("" if result.self_check.passed else "[bold red]error[/] ") + result.self_check.describe())
    con.print("time \\[s]: " + ", ".join(f"{k} {v:.2f}" for k, v in timings.items()))
    con.print(f"wrote {out_dir}/: {', '.join(names)}")


def _pct(x) -> str:
    import math

    if not math.isfinite(x):
        return "—"
    return f"{100 * x:.2f} %" if x < 0.1 else f"{100 * x:.0f} %"


def _synthesize(scenario, out_path: Path, *, seed, passes, noise_kw, noise_phi, dt_s, gaps, delivered, per_drive,
                truth, xi, beta=None, pieces=(2, 3), haulage=(4.0, 9.0), long_format=False):
    import numpy as np

    from scraperflow.adapter import mech_params
    from scraperflow.calibrate.synth import SynthSettings, synthesize
    from scraperflow.io import write_csv

    if not (noise_kw >= 0 and 0 <= noise_phi < 1 and dt_s > 0):
        raise InputError("--noise-kw [kW] must be ≥ 0, --noise-phi [-] in [0, 1) and --dt-s [s] > 0")
    if pieces[0] > pieces[1]:
        raise InputError(f"--pieces-per-pass [-]: MIN {pieces[0]} > MAX {pieces[1]}")
    if not (0 < haulage[0] <= haulage[1]):
        raise InputError(f"--haulage-range [m/min]: need 0 < MIN ≤ MAX, got {haulage[0]:g} {haulage[1]:g}")
    p = mech_params(scenario)
    f, f1, lam = truth
    for v, n in ((f, "--true-f"), (f1, "--true-f1"), (lam, "--true-lambda")):
        _theta_option(v, n)
    for v, n in ((xi, "--true-xi"), (beta, "--true-beta")):
        if v is not None and not (0.5 <= v <= 1):
            raise InputError(f"{n} [-] must lie in [0.5, 1], got {v}")
    model = scenario.coal.transport_model.value
    if xi is not None and model != "constant_ratio":
        raise InputError(f"--true-xi [-]: the scenario's coal.transport_model is {model!r}, whose speed ratio is β; "
                         "use --true-beta (or a constant_ratio scenario)")
    if beta is not None and model != "flight_spill":
        raise InputError(f"--true-beta [-]: the scenario's coal.transport_model is {model!r}, whose speed ratio is ξ; "
                         "use --true-xi (or a flight_spill scenario)")
    f = p.chain_pan_friction if f is None else f
    f1 = p.coal_pan_friction if f1 is None else f1
    lam = p.lateral_pressure_coefficient if lam is None else lam
    settings = SynthSettings(passes=passes, noise_kw=noise_kw, noise_phi=noise_phi, dt_s=dt_s, gaps=gaps,
                             delivered=delivered, per_drive=per_drive, pieces_per_pass=pieces,
                             haulage_m_per_min=haulage)
    frame, tr = synthesize(scenario, settings, np.random.default_rng(seed), theta_true=[f, f1, f1 * lam], xi_true=xi,
                           beta_true=beta)
    truth_text = ", ".join(f"{k} = {v:.6g}" for k, v in tr.items())
    if long_format:
        from scraperflow.calibrate.synth import long_format as to_long
        from scraperflow.io import write_text

        if out_path.suffix.lower() in (".parquet", ".pq"):
            raise InputError("--long-format: write a .csv (the tag map goes beside it as OUT.tags.toml)")
        frame, tag_map = to_long(frame, scenario, np.random.default_rng(seed + 1))
        tags_path = out_path.with_suffix(".tags.toml")
        try:
            write_csv(out_path, frame, header_comment=f"synthetic historian export of scenario {scenario.name}, seed "
                                                      f"{seed}; true parameters: {truth_text}; noise AR(1) "
                                                      f"{noise_kw:g} kW, phi {noise_phi:g}; tag map {tags_path.name}")
            write_text(tags_path, tag_map)
        except OSError as err:
            from scraperflow.io import OutputWriteError

            raise OutputWriteError(f"--synthesize: cannot write {out_path}: {err.strerror or err}") from None
        _ui.echo(f"wrote {out_path} ({len(frame)} rows, long format) and {tags_path}; true {truth_text}")
        return
    try:
        if out_path.suffix.lower() in (".parquet", ".pq"):
            from scraperflow.io import atomic_path

            with atomic_path(out_path) as tmp:
                frame.to_parquet(tmp, index=False)
        else:
            write_csv(out_path, frame, header_comment=f"synthetic drive log of scenario {scenario.name}, seed {seed}; "
                                                      f"true parameters: {truth_text}; noise AR(1) "
                                                      f"{noise_kw:g} kW, phi {noise_phi:g}")
    except OSError as err:
        from scraperflow.io import OutputWriteError

        raise OutputWriteError(f"--synthesize: cannot write {out_path}: {err.strerror or err}; "
                               "nothing was written") from None
    _ui.echo(f"wrote {out_path}: {len(frame)} rows, {frame['time_s'].iloc[-1] / 60:.1f} min; true {truth_text}")
