"""One optimisation run: problem → optimiser → front → decision → comparison (§6–§8).

:func:`optimize_speeds` is the one-call entry point used by ``scraperflow optimize``. The
optimiser is the NSGA-II-ARSBX loop (``arsbx``, ``sbx_only``, ``rsbx``) or pymoo's stock
NSGA-II (``nsga2``), see :mod:`scraperflow.optimize.engines`; both hand a
:class:`~scraperflow.optimize.engines.LoopTrace` to the same post-processing. Indicators
(hypervolume) are computed after the run from per-generation snapshots, never inside the
algorithm.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import moocore
import numpy as np
import pandas as pd

from scraperflow.errors import InputError
from scraperflow.optimize.algorithm import (
    PARAMETER_SETS,
    ArsbxParameters,
    GenerationRecord,
    operator_mode_of,
)
from scraperflow.optimize.decision import (
    Decision,
    DecisionPoint,
    DecisionPoints,
    NoFeasibleFrontError,
    comparison_table,
    decide,
)
from scraperflow.optimize.engines import (
    STOCK_NSGA2,
    LoopTrace,
    StockNsga2Parameters,
    run_arsbx,
    run_stock_nsga2,
)
from scraperflow.optimize.problem import Evaluation, SpeedProblem, variable_bounds

#: Hypervolume reference point in normalised objectives: the initial population's nadir × 1.1.
HV_REFERENCE = 1.1


@dataclass(frozen=True)
class HypervolumeNormalisation:
    """Fixed per run: objectives are mapped by (f − ideal)/(nadir − ideal), reference 1.1.

    Attributes
    ----------
    ideal, nadir : numpy.ndarray
        Per-objective min and max over the feasible members of the initial population (all
        members if fewer than two are feasible), in raw units (mm⁴, J).
    reference : float
        Reference point in normalised units (the same in every objective) [-].
    """

    ideal: np.ndarray
    nadir: np.ndarray
    reference: float = HV_REFERENCE

    @classmethod
    def from_population(cls, f: np.ndarray, cv: np.ndarray, reference: float = HV_REFERENCE):
        """Normalisation from an (initial) population's objectives and violations."""
        f = np.asarray(f, dtype=float)
        feas = np.asarray(cv) <= 0
        base = f[feas] if feas.sum() >= 2 else f
        ideal, nadir = base.min(axis=0), base.max(axis=0)
        nadir = np.where(nadir > ideal, nadir, ideal + 1.0)
        return cls(ideal=ideal, nadir=nadir, reference=reference)

    def normalise(self, f: np.ndarray) -> np.ndarray:
        """(f − ideal)/(nadir − ideal) [-]."""
        return (np.asarray(f, dtype=float) - self.ideal) / (self.nadir - self.ideal)

    def hypervolume(self, f: np.ndarray, cv: np.ndarray) -> float:
        """Hypervolume of the feasible rows in normalised objectives (moocore) [-]."""
        feas = np.asarray(cv) <= 0
        if not feas.any():
            return 0.0
        return float(moocore.hypervolume(self.normalise(np.asarray(f)[feas]), ref=np.full(f.shape[1], self.reference)))


@dataclass(frozen=True)
class OptimizationResult:
    """Everything a run produced.

    Attributes
    ----------
    scenario : scraperflow.scenario.Scenario
        The scenario actually run (overrides applied).
    algorithm : str
        ``"arsbx"``, ``"sbx_only"``, ``"nsga2"`` or ``"rsbx"``.
    parameters : ArsbxParameters or StockNsga2Parameters
        Operator settings (:data:`~scraperflow.optimize.engines.STOCK_NSGA2` for ``nsga2``).
    seed : int
        Seed of the generator.
    population : dict of str to numpy.ndarray
        Final population arrays (x, f, cv, tags, front_no, crowding); tags are 0 for ``nsga2``.
    front : Evaluation
        Distinct feasible members of front 1 (the Pareto front), full evaluation: each
        decision vector once (first occurrence in the population), so the CSV, the JSON,
        the decision and the figures count the same points.
    front_tags : numpy.ndarray
        Operator tags of the front members.
    front_members_total : int
        Feasible front-1 members of the final population before removing duplicate rows [-].
    decision : Decision
        A, B, C on the front.
    original : Evaluation
        Evaluation of the original operating point.
    points : DecisionPoints
        A, B, C and the original point, each a :class:`DecisionPoint` (speeds, E, Sa,
        constraints, feasibility, model outputs; B with its distance to the ideal point).
    table : pandas.DataFrame
        Table-8-like comparison.
    records : list of GenerationRecord
        ps trace (empty for ``nsga2``, which has no ps).
    hypervolume : numpy.ndarray
        Normalised hypervolume per generation 0…G [-].
    hv_normalisation : HypervolumeNormalisation
        How the hypervolume was normalised.
    elapsed_s : float
        Wall time of the optimisation loop [s].
    evaluations : int
        Objective evaluations of the loop [-] (N(G + 1)).
    """

    scenario: object
    algorithm: str
    parameters: ArsbxParameters | StockNsga2Parameters
    seed: int
    population: dict
    front: Evaluation
    front_tags: np.ndarray
    decision: Decision
    original: Evaluation
    points: DecisionPoints
    table: pd.DataFrame
    records: list[GenerationRecord]
    hypervolume: np.ndarray
    hv_normalisation: HypervolumeNormalisation
    elapsed_s: float
    evaluations: int
    front_members_total: int

    @property
    def front_members_distinct(self) -> int:
        """Distinct decision vectors on the front (the rows of :attr:`front`) [-]."""
        return len(self.front.x)


def distinct_rows(x) -> np.ndarray:
    """Row indices of the first occurrence of each distinct row of ``x`` (exact equality), ascending.

    The ARSBX loop has no duplicate elimination (PlatEMO), so offspring that copy a parent
    and clamping to the bounds put identical decision vectors into the final population.
    """
    x = np.asarray(x)
    if x.shape[0] == 0:
        return np.zeros(0, dtype=np.intp)
    _, first = np.unique(x.reshape(x.shape[0], -1), axis=0, return_index=True)
    return np.sort(first)


def resolve_settings(scenario, algorithm=None, population_size=None, generations=None, seed=None):
    """Scenario with the run overrides applied and validated (errors name the field)."""
    from scraperflow.scenario import scenario_from_dict

    data = scenario.model_dump()
    upd = {
        "algorithm": algorithm, "population_size": population_size, "generations": generations, "seed": seed,
    }
    data["optimization"].update({k: v for k, v in upd.items() if v is not None})
    return scenario_from_dict(data)


def optimize_speeds(
    scenario,
    *,
    algorithm: str | None = None,
    population_size: int | None = None,
    generations: int | None = None,
    seed: int | None = None,
    on_generation: Callable[[int, int], None] | None = None,
    checkpoint=None,
    resume=None,
) -> OptimizationResult:
    """Run the speed optimisation of a scenario and decide on the front.

    ``checkpoint`` (a :class:`~scraperflow.optimize.checkpoint.CheckpointPlan`) writes the loop's
    state every K generations; ``resume`` (a path) continues from such a file, and the result
    equals the uninterrupted run's. Both are refused for ``nsga2`` (pymoo's loop).

    Parameters
    ----------
    scenario : scraperflow.scenario.Scenario
        Scenario (profile already applied).
    algorithm : {"arsbx", "sbx_only", "nsga2", "rsbx"}, optional
        Default ``scenario.optimization.algorithm``. ``nsga2`` is pymoo's stock NSGA-II; it
        refuses non-default ``parameter_set``, ``clamp_order`` and ``rotation_normalise``.
    population_size, generations, seed : int, optional
        Defaults from ``scenario.optimization``.
    on_generation : callable, optional
        Progress hook ``on_generation(generation, n_generations)``.

    Returns
    -------
    OptimizationResult

    Raises
    ------
    InputError
        For invalid settings (exit code 2 in the CLI).
    NoFeasibleFrontError
        If the final population holds no feasible solution.
    """
    if algorithm == "rsbx":
        scenario = resolve_settings(scenario, None, population_size, generations, seed)
    else:
        scenario = resolve_settings(scenario, algorithm, population_size, generations, seed)
    algorithm = algorithm or scenario.optimization.algorithm
    opt = scenario.optimization
    mode = None
    if algorithm != "nsga2":
        try:
            mode = operator_mode_of(algorithm)
        except ValueError as err:
            raise InputError(f"algorithm: {err}") from None
    if mode is None:
        _refuse_arsbx_settings(opt)
        if checkpoint is not None or resume is not None:
            raise InputError("--checkpoint/--resume: available for the arsbx and sbx_only loops, not for nsga2 "
                             "(pymoo's stock loop keeps its state in pymoo objects)")
    from scraperflow.optimize import checkpoint as ckpt

    fingerprint = ckpt.run_fingerprint(scenario, algorithm)
    run_doc = ckpt.run_document(scenario, algorithm)
    resume_state = ckpt.read_checkpoint(resume, fingerprint, run_doc) if resume is not None else None
    if checkpoint is not None:
        from dataclasses import replace

        checkpoint = replace(checkpoint, run=run_doc)  # the file records the run's settings for --resume
    problem = SpeedProblem(scenario)
    rng = np.random.default_rng(opt.seed)
    if mode is None:
        parameters = STOCK_NSGA2
        trace = run_stock_nsga2(problem, opt.population_size, opt.generations, rng, on_generation=on_generation)
    else:
        parameters = PARAMETER_SETS[opt.parameter_set]
        trace = run_arsbx(
            problem, parameters, opt.population_size, opt.generations, rng, operator_mode=mode,
            clamp_order=opt.clamp_order, rotation_normalise=opt.rotation_normalise, on_generation=on_generation,
            checkpoint=None if checkpoint is None else (checkpoint, fingerprint), resume=resume_state,
        )
    return _post_process(scenario, algorithm, parameters, problem, trace)


def _refuse_arsbx_settings(opt) -> None:
    """Stock NSGA-II runs pymoo's own operators: ARSBX-loop settings it cannot honour are refused by name."""
    from scraperflow.errors import ScenarioError
    from scraperflow.params import ClampOrder, ParameterSet

    defaults = {"parameter_set": ParameterSet.ARSBX_REFERENCE, "clamp_order": ClampOrder.CLAMP_PM_CLAMP,
                "rotation_normalise": False}
    for key, default in defaults.items():
        value = getattr(opt, key)
        if value != default:
            raise ScenarioError(
                f"optimization.{key}",
                f"{value!s} is a setting of the ARSBX loop; algorithm nsga2 (pymoo's stock NSGA-II) runs pymoo's "
                f"default operators and cannot honour it: use algorithm arsbx or sbx_only, or reset it to {default!s}")


def loop_front(trace: LoopTrace, no_front_message: str):
    """Hypervolume trace and the distinct feasible front-1 members of a finished loop.

    Returns
    -------
    (HypervolumeNormalisation, ndarray, ndarray, ndarray)
        The normalisation (from generation 0), the normalised hypervolume per generation [-], the
        indices of the feasible front-1 members, and of their first distinct rows.

    Raises
    ------
    NoFeasibleFrontError
        With ``no_front_message`` when no feasible member is on front 1.
    """
    pop = trace.population
    hv_norm = HypervolumeNormalisation.from_population(*trace.snapshots[0])
    hv = np.array([hv_norm.hypervolume(f, cv) for f, cv in trace.snapshots])
    on_front = np.flatnonzero((pop["front_no"] == 1) & (pop["cv"] <= 0))
    if on_front.size == 0:
        raise NoFeasibleFrontError(no_front_message)
    return hv_norm, hv, on_front, on_front[distinct_rows(pop["x"][on_front])]


#: What each constraint of :func:`scraperflow.optimize.problem.constraint_names` is set by.
CONSTRAINT_KEYS = {
    "h1_pass_time": ("pass-time goal", "limits.pass_time_goal_min", "min"),
    "h5_production": ("production goal", "limits.production_goal_t_per_h", "t/h"),
    "h6_sa_min": ("lump-area minimum", "limits.sa_min_mm2", "mm²"),
    "h6_sa_max": ("lump-area maximum", "limits.sa_max_mm2", "mm²"),
    "g_cap": ("trough capacity", "limits.use_capacity_constraint", ""),
    "g_pow": ("installed power", "limits.use_power_constraint", ""),
    "g_ten": ("chain tension", "limits.use_tension_constraint", ""),
    "g_drum": ("drum loading", "limits.use_drum_constraint", ""),
}


def _least_violating(problem: SpeedProblem, pop) -> str:
    """Which constraints the final population's least-violating member breaks, each with its key."""
    i = int(np.argmin(pop["cv"]))
    ev = problem.evaluate_detailed(pop["x"][i:i + 1])
    lim = problem.scenario.limits
    parts = []
    for name in ev.violated(0):
        label, key, unit = CONSTRAINT_KEYS.get(name, (name, name, ""))
        value = getattr(lim, key.split(".", 1)[1], None) if unit else None
        parts.append(f"{name}, the {label} ({key} = {value:g} {unit})" if value is not None
                     else f"{name}, the {label} ({key})")
    v_q, v_j, n = (float(a) for a in pop["x"][i])
    return (f"the least-violating candidate (v_q {v_q:.3g} m/min, v_j {v_j:.3g} m/min, n {n:.3g} r/min) breaks "
            + (", ".join(parts) or "no single constraint"))


def _post_process(scenario, algorithm: str, parameters, problem: SpeedProblem, trace: LoopTrace) -> OptimizationResult:
    """Hypervolume, front, decision and comparison of a finished loop (the same for every algorithm)."""
    opt = scenario.optimization
    pop = trace.population
    hv_norm, hv, on_front, members = loop_front(
        trace, f"no feasible solution after {opt.generations} generations; {_least_violating(problem, pop)}; "
               "relax these constraints or widen the bounds")
    front = problem.evaluate_detailed(pop["x"][members])
    decision = decide(front.energy_j, front.sa_mm2)
    original = problem.evaluate_detailed(
        [[opt.original_haulage_speed_m_per_min, opt.original_chain_speed_m_per_min, opt.original_drum_speed_r_per_min]]
    )
    box = variable_bounds(scenario)
    points = DecisionPoints(
        a=DecisionPoint.from_evaluation(front, decision.index_a, bounds=box),
        b=DecisionPoint.from_evaluation(front, decision.index_b,
                                        distance_to_ideal=decision.distance[decision.index_b], bounds=box),
        c=DecisionPoint.from_evaluation(front, decision.index_c, bounds=box),
        original=DecisionPoint.from_evaluation(original, 0, bounds=box),
    )
    return OptimizationResult(
        scenario=scenario, algorithm=algorithm, parameters=parameters, seed=opt.seed, population=pop,
        front=front, front_tags=pop["tags"][members], decision=decision, original=original, points=points,
        table=comparison_table(points), records=trace.records, hypervolume=hv, hv_normalisation=hv_norm,
        elapsed_s=trace.elapsed_s, evaluations=trace.evaluations, front_members_total=int(on_front.size),
    )
