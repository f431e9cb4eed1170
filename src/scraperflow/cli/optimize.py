"""``scraperflow optimize``: speed optimisation (NSGA-II-ARSBX or a baseline) with the Table-8 summary."""

from __future__ import annotations

import math
import sys
from contextlib import contextmanager
from pathlib import Path

import click

from scraperflow.cli import _ui, main, verbosity_options
from scraperflow.errors import InputError, ScenarioError
from scraperflow.scenario import PROFILES, apply_profile, load_scenario

DEFAULT_OUT = Path("scraperflow-out") / "optimize"
#: Scenario fields that command-line options override (for error messages).
_OPTIONS = {
    "optimization.population_size": "--pop",
    "optimization.generations": "--gens",
    "optimization.seed": "--seed",
    "optimization.algorithm": "--algorithm",
    "limits.production_goal_t_per_h": "--production-min",
}


def _short_bounds(text: str) -> str:
    """``"chain_speed_m_per_min=lower; ..."`` -> ``"v_j lo, ..."`` for the terminal (– when none)."""
    if not text:
        return "–"
    short = {"haulage_speed_m_per_min": "v_q", "chain_speed_m_per_min": "v_j", "drum_speed_r_per_min": "n",
             "cut_haulage_speed_m_per_min": "cut v_q", "snake_haulage_speed_m_per_min": "snake v_q",
             "cleanup_haulage_speed_m_per_min": "cleanup v_q", "cut_chain_speed_m_per_min": "cut v_j",
             "snake_chain_speed_m_per_min": "snake v_j", "cleanup_chain_speed_m_per_min": "cleanup v_j",
             "cut_chain_end_speed_m_per_min": "cut v_j end", "cut_breakpoint_fraction": "cut break",
             "target_fill": "ψ_t", "chain_speed_min_m_per_min": "v_min"}
    out = []
    for item in text.split("; "):
        name, side = item.split("=")
        out.append(f"{short.get(name, name)} {'lo' if side == 'lower' else 'hi'}")
    return ", ".join(out)


def _cycle_summary(result, profile: str, files, console) -> None:
    from rich.table import Table

    from scraperflow.optimize.decision import BOUND_TOLERANCE, format_bounds

    opt = result.scenario.optimization
    goal = result.production_goal_t_per_h
    console.print(
        f"[bold]profile[/bold] {profile} | {result.cycle} cycle, --cycle-speeds {result.mode.replace('_', '-')} | {result.algorithm} "
        f"({result.parameters.name}) | N={opt.population_size} G={opt.generations} seed={result.seed} | "
        f"production goal: " + ("none" if goal is None else f"{goal:.1f} t/h ({result.goal_source})")
        + f" | constraints: {', '.join(result.front.constraint_names)}")
    table = Table(title="Cycle optimisation (changes relative to the original constant speeds)")
    names = result.front.variable_names
    for col in ("point", *[_short_bounds(f"{n}=lower").removesuffix(" lo") for n in names], "kWh/t", "Δ %", "t/h",
                "peak kW", "peak load/cap", "feasible", "on bound"):
        table.add_column(col, justify="left" if col in ("point", "feasible", "on bound") else "right")
    orig = result.points["original"]
    for label in ("B", "C", "A", "original"):
        p = result.points[label]
        vals = [f"{p.variables[n]:.2f}" if n in p.variables else "–" for n in names] if label != "original" else \
            [_fmt(_original_value(result, n)) for n in names]
        change = 100.0 * (p.specific_energy_kwh_per_t / orig.specific_energy_kwh_per_t - 1.0)
        viol = [n for n, g in p.constraints.items() if g > 0]
        table.add_row(label, *vals, f"{p.specific_energy_kwh_per_t:.4f}", f"{change:+.1f}", f"{p.production_t_per_h:.1f}",
                      f"{p.peak_power_kw:.0f}", f"{p.peak_load_kg_per_m / p.trough_capacity_kg_per_m:.2f}",
                      "yes" if p.feasible else f"no ({', '.join(viol)})", _short_bounds(format_bounds(p.on_bounds)))
    console.print(table)
    console.print(f"on bound: within {BOUND_TOLERANCE:g} of the variable's range of a bound (lo/hi); the original "
                  "runs the scenario's own speeds on every stage (snake and cleanup by their ratios)")
    console.print(f"front: {len(result.front.x)} distinct feasible members; final hypervolume "
                  f"{result.hypervolume[-1]:.4f} (normalised); optimisation {result.elapsed_s:.2f} s")
    console.print("wrote " + ", ".join(str(f) for f in files))


def _fmt(value: float) -> str:
    return "–" if math.isnan(value) else f"{value:.2f}"


def _original_value(result, name: str) -> float:
    """The original operating point's value of a cycle variable (input units; NaN: none)."""
    from scraperflow.optimize.cycle_problem import scenario_speeds

    if name == "cut_breakpoint_fraction":
        return 1.0  # the original runs one chain speed: no change within a cut stage
    if name in ("target_fill", "chain_speed_min_m_per_min"):
        return float("nan")  # the original runs a constant chain speed, not a load-following schedule
    sp = scenario_speeds(result.scenario)
    return 60.0 * float({
        "cut_haulage_speed_m_per_min": sp.cut_haulage_m_per_s, "snake_haulage_speed_m_per_min": sp.snake_haulage_m_per_s,
        "cleanup_haulage_speed_m_per_min": sp.cleanup_haulage_m_per_s, "drum_speed_r_per_min": sp.drum_speed_r_per_s,
        "cut_chain_speed_m_per_min": sp.cut_chain_m_per_s, "snake_chain_speed_m_per_min": sp.snake_chain_m_per_s,
        "cleanup_chain_speed_m_per_min": sp.cleanup_chain_m_per_s, "haulage_speed_m_per_min": sp.cut_haulage_m_per_s,
        "chain_speed_m_per_min": sp.cut_chain_m_per_s, "cut_chain_end_speed_m_per_min": sp.cut_chain_m_per_s}[name][0])


def _summary(result, profile: str, files, console) -> None:
    from rich.table import Table

    sc = result.scenario
    opt = sc.optimization
    console.print(
        f"[bold]profile[/bold] {profile} | energy model {opt.energy_model} | lump model {sc.lump.model} | "
        f"{result.algorithm} ({result.parameters.name}) | N={opt.population_size} G={opt.generations} "
        f"seed={result.seed} | constraints: {', '.join(result.front.constraint_names)}"
    )
    table = Table(title="Table-8 comparison (changes relative to the original point)")
    for col, just in (("point", "left"), ("type", "left"), ("v_q m/min", "right"), ("v_j m/min", "right"),
                      ("n r/min", "right"), ("E 10⁹ J", "right"), ("ΔE %", "right"), ("Sa mm²", "right"),
                      ("ΔSa %", "right"), ("kWh/t", "right"), ("feasible", "left"), ("on bound", "left")):
        table.add_column(col, justify=just)
    for row in result.table.to_dict(orient="records"):
        kwh = row.get("specific_energy_kwh_per_t")
        feas = "yes" if row["feasible"] else f"no ({row['violated'].replace(';', ', ')})"
        table.add_row(
            row["point"], row["optimization_type"], f"{row['vq_m_per_min']:.3f}", f"{row['vj_m_per_min']:.2f}",
            f"{row['n_r_per_min']:.2f}", f"{row['e_1e9_j']:.4f}", f"{row['e_change_percent']:+.1f}",
            f"{row['sa_mm2']:.0f}", f"{row['sa_change_percent']:+.1f}",
            "–" if kwh is None else f"{kwh:.3f}", feas, _short_bounds(row.get("on_bounds", "")),
        )
    console.print(table)
    from scraperflow.optimize.decision import BOUND_TOLERANCE

    console.print(f"on bound: within {BOUND_TOLERANCE:g} of the variable's range of a bound (lo/hi)")
    b = result.points.b
    n_distinct, n_total = result.front_members_distinct, result.front_members_total
    duplicates = ""
    if n_total > n_distinct:
        k = n_total - n_distinct
        duplicates = f" ({k} duplicate row{'s' if k > 1 else ''} of the final population dropped)"
    console.print(
        f"front: {n_distinct} distinct feasible members{duplicates}; compromise B at distance "
        f"{b.distance_to_ideal:.3f} from the ideal point; final hypervolume "
        f"{result.hypervolume[-1]:.4f} (normalised); optimisation {result.elapsed_s:.2f} s"
    )
    console.print("wrote " + ", ".join(str(f) for f in files))


@main.command("optimize")
@click.argument("scenario_file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--algorithm", type=click.Choice(["arsbx", "sbx_only", "nsga2"]), default=None,
              help="arsbx: NSGA-II-ARSBX (default); sbx_only: the same loop and operators with SBX only "
                   "(ps = 1); nsga2: pymoo's stock NSGA-II (SBX eta 15, PM eta 20, duplicates eliminated).")
@click.option("--pop", "population_size", type=int, default=None, help="Population size N (even, >= 4).")
@click.option("--gens", "generations", type=int, default=None, help="Generations G (>= 1).")
@click.option("--seed", type=int, default=None, help="Seed of the random generator (>= 0).")
@click.option("--profile", type=click.Choice(list(PROFILES)), default="physical", show_default=True,
              help="physical: physical constraints on; paper_faithful: the paper's choices (Table 7, h6 only).")
@click.option("--out", "out_dir", type=click.Path(path_type=Path), default=DEFAULT_OUT,
              show_default=True, help="Output folder (an earlier output folder is replaced as a whole).")
@click.option("--ignore-resource-limits", is_flag=True, default=False,
              help="Run even when the predicted time of the optimisation exceeds 1 h.")
@click.option("--checkpoint", "checkpoint_file", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write the loop's state to this file (.npz, atomically) every --checkpoint-every generations.")
@click.option("--checkpoint-every", type=click.IntRange(min=1), default=10, show_default=True,
              help="Generations between checkpoints [-].")
@click.option("--resume", "resume_file", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Continue the run saved in this checkpoint file, with the settings stored in it (scenario, "
                   "--profile, --algorithm, --pop, --gens, --seed, --production-min); a setting typed as well must "
                   "agree with the checkpoint's.")
@click.option("--production-min", "production_min", type=float, default=None, metavar="T_PER_H",
              help="Production goal [t/h] as a constraint (h5): pass production (coal per pass / pass time) for a "
                   "single pass, cycle production with --cycle; sets limits.production_goal_t_per_h.")
@click.option("--cycle", "cycle", type=click.Choice(["bidirectional", "unidirectional"]), default=None,
              help="Optimise a whole cut cycle (speeds per stage type) for kWh/t and lump coal at a production goal "
                   "(default goal in the physical profile: the cycle production at the scenario's own speeds).")
@click.option("--cycle-speeds", type=click.Choice(["per-stage", "constant", "breakpoints", "load-following"]),
              default="per-stage", show_default=True,
              help="With --cycle: speeds per stage type (6 or 7 variables), one v_q, v_j, n for the whole cycle, "
                   "the optimised-breakpoints schedule (per-stage speeds plus a ramp-limited change of the cut v_j "
                   "within every cut stage: its end speed and breakpoint fraction are variables too; 8 or 9), or "
                   "the load-following chain speed (haulage and drum speeds per stage type plus the schedule's "
                   "target fill and minimum chain speed; v_max and the ramp limit from [cycle]; 5 or 6).")
@click.option("--robust", "robust_spec", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Robust optimisation over the uncertain inputs of a spec TOML (docs/sweeps.md).")
@verbosity_options
def optimize(scenario_file, algorithm, population_size, generations, seed, profile, out_dir,
             ignore_resource_limits, checkpoint_file, checkpoint_every, resume_file, production_min, cycle, cycle_speeds,
             robust_spec) -> None:
    """Optimise haulage, chain and drum speeds for lump-coal area and energy (embedded case study by default)."""
    if production_min is not None and not (production_min > 0 and production_min < float("inf")):
        raise InputError(f"--production-min [t/h]: must be a finite number > 0, got {production_min!r}")
    given = click.get_current_context().get_parameter_source("cycle_speeds")
    if cycle is None and given is not click.core.ParameterSource.DEFAULT:
        raise InputError(f"--cycle-speeds {cycle_speeds}: needs --cycle (it sets the speeds of the cycle's stages; "
                         "a single-pass optimisation has one v_q, v_j and n)")
    if cycle is not None:
        for flag, value in (("--robust", robust_spec), ("--checkpoint", checkpoint_file), ("--resume", resume_file)):
            if value is not None:
                raise InputError(f"{flag}: not available with --cycle (the nominal single-pass optimisation only)")
        return _cycle_command(scenario_file, cycle, cycle_speeds.replace("-", "_"), algorithm, population_size,
                              generations, seed, profile, out_dir, production_min)
    if robust_spec is not None and production_min is not None:
        raise InputError("--production-min: not available with --robust (set limits.production_goal_t_per_h in the "
                         "scenario)")
    if robust_spec is not None:  # the robust run lives in its own module
        if checkpoint_file is not None or resume_file is not None:
            raise InputError("--robust: --checkpoint and --resume are available for the nominal optimisation only")
        from scraperflow.cli._robust_run import robust_command
        return robust_command(robust_spec, scenario_file, algorithm, population_size, generations, seed,
                              out_dir, DEFAULT_OUT)
    from scraperflow.io import check_out_dir
    from scraperflow.optimize.decision import NoFeasibleFrontError
    from scraperflow.optimize.figures import FIGURES
    from scraperflow.optimize.outputs import write_outputs
    from scraperflow.optimize.problem import SpeedProblem
    from scraperflow.optimize.run import optimize_speeds

    check_out_dir(out_dir, inputs=[scenario_file])
    source = str(scenario_file) if scenario_file else "embedded case study"
    if resume_file is not None:  # the run's settings come from the checkpoint; a typed one must agree
        scenario, profile, source = _resumed(resume_file, scenario_file, algorithm, population_size, generations,
                                             seed, profile, production_min, source)
    else:
        scenario = _prepare(scenario_file, profile, algorithm, population_size, generations, seed, production_min)
    # validate the bounds and the energy model (one evaluation of the original point) before any work
    opt = scenario.optimization
    with _named_by_option():
        SpeedProblem(scenario).evaluate_detailed(
            [[opt.original_haulage_speed_m_per_min, opt.original_chain_speed_m_per_min,
              opt.original_drum_speed_r_per_min]]
        )
    from scraperflow import budget
    from scraperflow.optimize.checkpoint import CheckpointPlan

    estimate = budget.estimate_optimization(scenario)
    if not ignore_resource_limits:
        budget.check(estimate, override="--ignore-resource-limits")
    console = _ui.console(width=None if sys.stdout.isatty() else 150)
    if estimate.seconds > 30:
        _ui.log.info(f"estimate: {estimate.describe()}")
    plan = None if checkpoint_file is None else CheckpointPlan(
        checkpoint_file, checkpoint_every, settings={"profile": profile, "scenario_source": source})
    with _ui.Progress(f"optimize ({profile})", scenario.optimization.generations, "generations") as progress:
        try:
            result = optimize_speeds(scenario, on_generation=lambda gen, total: progress.update(gen),
                                     checkpoint=plan, resume=resume_file)
        except NoFeasibleFrontError as err:
            click.echo(f"error: {err}", err=True)
            sys.exit(1)
    with _ui.Progress("optimize: outputs", len(FIGURES) + 3, "files") as progress:
        files = write_outputs(result, out_dir, profile=profile, scenario_source=source,
                              on_file=lambda name: progress.advance(), inputs=[scenario_file])
    _summary(result, profile, files, console)


def _resumed(resume_file, scenario_file, algorithm, population_size, generations, seed, profile, production_min,
             source):
    """(scenario, profile, scenario source) of the run saved in a checkpoint, checked against what was typed.

    Every setting typed on the command line must equal the checkpoint's; otherwise the refusal
    names each setting that differs with both values (options as typed, scenario keys dotted).
    """
    from scraperflow.optimize.checkpoint import describe_differences, run_differences, stored_run

    ctx = click.get_current_context()

    def typed(name):
        return ctx.get_parameter_source(name) not in (None, click.core.ParameterSource.DEFAULT)

    stored, _, settings = stored_run(resume_file)
    opt = stored.optimization
    stored_profile = settings.get("profile", "physical")
    diffs = []
    for name, option, here, there in (
            ("profile", "--profile", profile, stored_profile),
            ("algorithm", "--algorithm", algorithm, opt.algorithm.value if hasattr(opt.algorithm, "value")
             else str(opt.algorithm)),
            ("population_size", "--pop", population_size, opt.population_size),
            ("generations", "--gens", generations, opt.generations),
            ("seed", "--seed", seed, opt.seed),
            ("production_min", "--production-min", production_min, stored.limits.production_goal_t_per_h)):
        if typed(name) and here != there:
            diffs.append((option, here, there))
    if scenario_file is not None:
        with _named_by_option():
            here = _prepare(scenario_file, profile if typed("profile") else stored_profile,
                            algorithm or opt.algorithm, population_size or opt.population_size,
                            generations or opt.generations, opt.seed if seed is None else seed,
                            production_min if production_min is not None else stored.limits.production_goal_t_per_h)
        diffs += [(f"{scenario_file}: {k}", a, b) for k, a, b in
                  run_differences(here.model_dump(mode="json"), stored.model_dump(mode="json"))
                  if _OPTIONS.get(k) not in {d[0] for d in diffs}]  # a typed option is named once, as typed
    if diffs:
        raise InputError(f"--resume {resume_file}: the run saved there has other settings: "
                         f"{describe_differences(diffs)} (leave a setting out to take the checkpoint's)")
    return stored, stored_profile, settings.get("scenario_source", source)


def _prepare(scenario_file, profile, algorithm, population_size, generations, seed, production_min):
    """The scenario with the profile and the command-line overrides (errors name the option)."""
    from scraperflow.optimize.run import resolve_settings
    from scraperflow.scenario import scenario_from_dict

    scenario = apply_profile(load_scenario(scenario_file), profile)
    with _named_by_option():
        if production_min is not None:  # one mechanism: the scenario's production goal (h5)
            data = scenario.model_dump()
            data["limits"]["production_goal_t_per_h"] = float(production_min)
            scenario = scenario_from_dict(data)
        return resolve_settings(scenario, algorithm, population_size, generations, seed)


@contextmanager
def _named_by_option():
    """A scenario error of a key that an option sets names the option first (``--production-min: ...``)."""
    try:
        yield
    except ScenarioError as err:
        option = _OPTIONS.get(err.field)
        if option is None:
            raise
        raise ScenarioError(err.field, err.message, text=f"{option}: {err}") from None


def _cycle_command(scenario_file, cycle, mode, algorithm, population_size, generations, seed, profile, out_dir,
                   production_min) -> None:
    """``optimize --cycle``: the production-aware cycle optimisation (optimize/cycle_run.py)."""
    from scraperflow.io import check_out_dir
    from scraperflow.optimize.cycle_problem import CycleProblem, production_goal_t_per_h
    from scraperflow.optimize.cycle_run import optimize_cycle, write_cycle_outputs
    from scraperflow.optimize.decision import NoFeasibleFrontError

    out_dir = out_dir if out_dir != DEFAULT_OUT else DEFAULT_OUT.with_name("optimize-cycle")
    check_out_dir(out_dir, inputs=[scenario_file])
    scenario = _prepare(scenario_file, profile, algorithm, population_size, generations, seed, production_min)
    # validate everything (refusals by name, bounds, goal) with one evaluation before the run
    goal = production_goal_t_per_h(scenario, cycle, profile)
    problem = CycleProblem(scenario, cycle, mode, goal)
    problem.evaluate_detailed(0.5 * (problem.xl + problem.xu))
    console = _ui.console(width=None if sys.stdout.isatty() else 170)
    with _ui.Progress(f"optimize --cycle {cycle} ({profile})", scenario.optimization.generations,
                      "generations") as progress:
        try:
            result = optimize_cycle(scenario, cycle, mode=mode, profile=profile,
                                    on_generation=lambda gen, total: progress.update(gen))
        except NoFeasibleFrontError as err:
            click.echo(f"error: {err}", err=True)
            sys.exit(1)
    source = str(scenario_file) if scenario_file else "embedded case study"
    files = write_cycle_outputs(result, out_dir, profile=profile, scenario_source=source, inputs=[scenario_file])
    _cycle_summary(result, profile, files, console)
