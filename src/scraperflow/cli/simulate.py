"""``scraperflow simulate``: one shearer pass with the dynamic model; summary, series, figures."""

from __future__ import annotations

import contextlib
from pathlib import Path

import click

from scraperflow.cli import _ui, main, verbosity_options
from scraperflow.cli._types import Quantity
from scraperflow.errors import InputError, ScenarioError
from scraperflow.scenario import apply_profile, load_scenario, with_speeds

_DIR_KEY = {-1: "against", 1: "with"}
FIGURES = ("load_map.png", "load_at_positions.png", "power.png")


def _summary_table(result):
    from rich.table import Table

    s = result.summary()
    tab = Table(title=f"scraperflow simulate — {result.scenario.name}", show_header=True, header_style="bold")
    tab.add_column("quantity")
    tab.add_column("value", justify="right")
    tab.add_column("unit")
    rows = [
        ("haulage speed v_q", f"{s['haulage_speed_m_per_min']:.3g}", "m/min"),
        ("chain speed v_j", f"{s['chain_speed_m_per_min']:.3g}", "m/min"),
        ("drum speed n", f"{s['drum_speed_r_per_min']:.3g}", "r/min"),
        ("shearer direction", s["shearer_direction"], ""),
        ("pass time", f"{s['pass_time_min']:.1f}", "min"),
        ("coal cut", f"{s['coal_cut_t']:.1f}", "t"),
        ("mean cutting rate", f"{s['mean_inflow_t_per_h']:.0f}", "t/h"),
        ("energy per pass", f"{result.energy_j:.4e}", "J"),
        ("energy per pass", f"{s['energy_kwh']:.1f}", "kWh"),
        ("specific energy", f"{s['specific_energy_kwh_per_t']:.4f}", "kWh/t"),
        ("no-load energy", f"{result.no_load_energy_j:.4e}", "J"),
        ("mean power, total / per drive", f"{s['mean_power_kw']:.0f} / {s['mean_power_per_drive_kw']:.0f}", "kW"),
        ("peak power, total / per drive", f"{s['peak_power_kw']:.0f} / {s['peak_power_per_drive_kw']:.0f}", "kW"),
        ("steady load behind shearer", f"{s['steady_load_kg_per_m']:.1f}", "kg/m"),
        ("peak load (outside the loading zones; g_cap)", f"{s['peak_load_kg_per_m']:.1f}", "kg/m"),
        ("trough capacity", f"{s['trough_capacity_kg_per_m']:.1f}", "kg/m"),
        ("max chain tension", f"{s['max_chain_tension_kn']:.0f}", "kN"),
        ("chain safety factor", f"{s['min_chain_safety_factor']:.2f}", "-"),
        ("mass balance residual", f"{s['mass_balance_residual_rel']:.1e}", "rel."),
    ]
    for r in rows:
        tab.add_row(*r)
    return tab


def _timeseries(result):
    import numpy as np
    import pandas as pd

    frames = []
    for ps in result.passes:
        r = ps.resistances
        f = ps.flow
        at = np.searchsorted(f.t_s, ps.t_s)  # the series nodes are step ends (decimated on long passes)
        data = {
            "direction": _DIR_KEY[ps.direction],
            "t_s": ps.t_s,
            "shearer_position_m": ps.shearer_position_m,
            "coal_on_conveyor_kg": f.mass_on_conveyor_kg[at],
            "coal_inflow_kg": f.inflow_kg[at],
            "coal_delivered_kg": f.delivered_kg[at],
            "coal_lost_kg": f.lost_kg[at],
            "delivered_flow_kg_per_s": f.outflow_kg_per_s[at],
        }
        for name in r.COMPONENTS:
            data[f"resistance_{name}"] = getattr(r, name)
        for name, value in r.loop_tensions().items():  # after the drive split and the pretension shift
            data[f"tension_{name}"] = value
        data["tension_s_max_n"] = r.s_max_n
        data["pretension_shift_n"] = r.pretension_shift_n
        data["electrical_power_w"] = ps.electrical_power_w
        data["power_w"] = ps.power_w
        data["power_per_drive_w"] = ps.power_per_drive_w
        frames.append(pd.DataFrame(data))
    return pd.concat(frames, ignore_index=True)


@main.command()
@click.argument("scenario_file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--haulage-speed", "haulage", type=float, default=None, metavar="M_PER_MIN",
              help="Shearer haulage speed v_q [m/min] (default: the scenario's).")
@click.option("--chain-speed", "chain", type=float, default=None, metavar="M_PER_MIN",
              help="Chain speed v_j [m/min].")
@click.option("--drum-speed", "drum", type=float, default=None, metavar="R_PER_MIN", help="Drum speed n [r/min].")
@click.option("--profile", type=click.Choice(["physical", "paper_faithful"]), default="physical", show_default=True,
              help="Modelling profile (docs/model.md §10).")
@click.option("--profile-time", "profile_times", type=Quantity("s", 0.0, low_open=False), multiple=True,
              metavar="S", help="Time [s] of a load profile in the figure, within the pass [0, L/v_q] "
                                "(repeatable; default 25/50/75/100 % of the pass).")
@click.option("--position", "positions", type=Quantity("m", 0.0, low_open=False), multiple=True, metavar="M",
              help="Position [m] for the load-over-time figure, within the face [0, L] (repeatable; "
                   "default 25/50/75 % of L).")
@click.option("--out", "out_dir", type=click.Path(path_type=Path),
              default=Path("scraperflow-out/simulate"), show_default=True,
              help="Output folder (created; an earlier output folder is replaced as a whole).")
@click.option("--ignore-resource-limits", is_flag=True, default=False,
              help="Run even when the predicted memory (> 1 GiB) or time (> 1 h) exceeds the limits.")
@verbosity_options
def simulate(scenario_file, haulage, chain, drum, profile, profile_times, positions, out_dir, ignore_resource_limits):
    """Simulate one shearer pass (embedded case study when SCENARIO_FILE is omitted)."""
    with contextlib.ExitStack() as stack:
        _simulate(stack, scenario_file, haulage, chain, drum, profile, profile_times, positions, out_dir,
                  ignore_resource_limits)


def _simulate(stack, scenario_file, haulage, chain, drum, profile, profile_times, positions, out_dir,
              ignore_resource_limits):
    import numpy as np

    from scraperflow.io import OutputDir, check_out_dir, write_csv, write_json, write_npz
    from scraperflow.model import OperatingPoint, run_pass
    from scraperflow.report.simulate_figures import plot_load_at_positions, plot_load_map, plot_power

    check_out_dir(out_dir, inputs=[scenario_file])
    base = load_scenario(scenario_file)
    try:
        scenario = with_speeds(base, haulage_speed_m_per_min=haulage, chain_speed_m_per_min=chain,
                               drum_speed_r_per_min=drum)
    except ScenarioError as err:  # name the option the user typed, with the field it sets
        given = {"speeds.haulage_speed_m_per_min": ("--haulage-speed", haulage),
                 "speeds.chain_speed_m_per_min": ("--chain-speed", chain),
                 "speeds.drum_speed_r_per_min": ("--drum-speed", drum)}.get(err.field)
        if given is None or given[1] is None:
            raise
        raise ScenarioError(err.field, err.message, text=f"{given[0]}: {err}") from None
    scenario = apply_profile(scenario, profile)
    length = scenario.face.length_m
    # the pass takes L / v_q (passmodel); refuse figure times outside it before the run
    t_pass_s = length / (scenario.speeds.haulage_speed_m_per_min / 60.0)
    for t in profile_times:
        if t > t_pass_s * (1 + 1e-9):
            raise InputError(f"--profile-time [s]: must lie within the pass [0, {t_pass_s:.6g}] s "
                             f"(L / v_q = {length:g} m / {scenario.speeds.haulage_speed_m_per_min:g} m/min), got {t:g}")
    for x in positions:
        if x > length:
            raise InputError(f"--position [m]: must lie within the face [0, {length:g}] m, got {x:g}")
    op = OperatingPoint.from_scenario(scenario)
    from scraperflow import budget

    estimate = budget.estimate_scenario_pass(scenario, op)
    if not ignore_resource_limits:
        budget.check(estimate, override="--ignore-resource-limits")
    unstable = scenario.numerics.scheme.value == "paper_ftfs"
    if unstable:  # overflow is what this scheme demonstrates: no numpy warnings, one line below
        stack.enter_context(np.errstate(all="ignore"))
    with _ui.Progress("simulate: pass", 1.0) as bar:
        result = run_pass(scenario, op, progress=bar.update)
    if unstable:  # the paper's scheme is a demonstration of instability: say what it produced
        m = np.concatenate([ps.flow.frames_kg_per_m.ravel() for ps in result.passes])
        _ui.warn(f'numerics.scheme = "paper_ftfs" is unstable (docs/model.md): {100 * np.mean(~np.isfinite(m)):.1f} % '
                 f"of the load map is not finite, energy {result.energy_j:.4g} J; the figures draw what is finite")
    for w in result.warnings:  # into the run log, which is published with the outputs
        _ui.log.info(f"physical check: {w.code}: {w.message}", extra={"console": False})
    t_pass = result.pass_time_s
    times = list(profile_times) or [f * t_pass for f in (0.25, 0.5, 0.75, 1.0)]
    pos = list(positions) or [f * length for f in (0.25, 0.5, 0.75)]

    with OutputDir(out_dir, inputs=[scenario_file]) as out:
        write_json(out.file("summary.json"), {
            "command": "simulate",
            "profile": profile,
            "result": result.summary(),
            "warnings": [w.__dict__ for w in result.warnings],
            "scenario": scenario.model_dump(),
        })
        write_csv(out.file("timeseries.csv"), _timeseries(result),
                  header_comment=f"scraperflow simulate time series; scenario {scenario.name}")
        arrays = {"x_m": result.passes[0].flow.grid.centres_m}
        for ps in result.passes:
            key = _DIR_KEY[ps.direction]
            arrays[f"t_s_{key}"] = ps.flow.frames_t_s
            arrays[f"load_kg_per_m_{key}"] = ps.flow.frames_kg_per_m
        write_npz(out.file("load_map.npz"), **arrays)
        with _ui.Progress("simulate: figures", len(FIGURES), "figures") as bar:
            for name, plot in zip(FIGURES, (lambda p: plot_load_map(result, p, profile_times_s=times),
                                            lambda p: plot_load_at_positions(result, p, positions_m=pos),
                                            lambda p: plot_power(result, p))):
                plot(out.file(name))
                bar.advance()

    out_console = _ui.console()
    out_console.print(_summary_table(result))
    if result.warnings:
        for w in result.warnings:
            out_console.print(f"[bold yellow]warning[/] {w.code}: {w.message}")
    else:
        out_console.print("all physical checks passed")
    out_console.print(f"wrote {out_dir}/: summary.json, timeseries.csv, load_map.npz, load_map.png, "
                      "load_at_positions.png, power.png, scraperflow.log")
