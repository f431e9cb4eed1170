"""The speed-optimisation problem (docs/model.md §6) as plain functions and a pymoo Problem.

Variables x = (v_q [m/min], v_j [m/min], n [r/min]); objectives f1 = (Sa − Sa*)² [mm⁴] and
f2 = W [J] per pass; constraints g ≤ 0: h1, h5 (when their goals are set), h6 (Sa window),
and the physical constraints g_cap, g_pow, g_ten, g_drum selected by
``scenario.limits.use_*_constraint``.

The energy (and physical-constraint) source is a plain function chosen by
``scenario.optimization.energy_model`` from :data:`ENERGY_SOURCES`:

* ``"rsm_table11"``: the paper's response surface (:mod:`scraperflow.optimize.surrogate`);
* ``"quasi_steady"``: the fast evaluator ``scraperflow.model.evaluate_batch`` (default);
* ``"dynamic"``: the finite-volume model ``scraperflow.model.run_pass`` (slow).

The response surface has no physical constraints; when some are active they are taken
from the fast evaluator.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from pymoo.core.problem import Problem

from scraperflow.adapter import cut_params, lump_params, mech_params
from scraperflow.cutting import mean_cutting_rate_kg_per_s
from scraperflow.errors import InputError, ScenarioError
from scraperflow.lump import TABLE10_POLE_M, lump_area_m2
from scraperflow.optimize.selection import constraint_violation
from scraperflow.optimize.surrogate import rsm_table11_energy_j
from scraperflow.params import EnergyModel, LumpModel, TransportModel

#: Variable names and units, in order.
VARIABLES: tuple[tuple[str, str], ...] = (
    ("haulage_speed_m_per_min", "m/min"),
    ("chain_speed_m_per_min", "m/min"),
    ("drum_speed_r_per_min", "r/min"),
)
#: Physical constraints: (name, ``limits`` switch).
PHYSICAL_CONSTRAINTS: tuple[tuple[str, str], ...] = (
    ("g_cap", "use_capacity_constraint"),
    ("g_pow", "use_power_constraint"),
    ("g_ten", "use_tension_constraint"),
    ("g_drum", "use_drum_constraint"),
)
#: Optional per-point outputs copied from the physical model when it provides them.
_EXTRA_FIELDS = (
    "specific_energy_kwh_per_t", "mean_power_w", "peak_power_w", "steady_load_kg_per_m", "max_chain_tension_n",
    "required_pretension_n",
)


@dataclass(frozen=True)
class ModelOutputs:
    """What an energy source returns for a batch of speed triples.

    Attributes
    ----------
    energy_j : numpy.ndarray
        Energy per pass W [J].
    constraints : dict of str to numpy.ndarray
        The requested physical constraints (g ≤ 0 feasible) [-].
    extras : dict of str to numpy.ndarray
        Further per-point outputs (specific energy [kWh/t], powers [W], …) when available.
    """

    energy_j: np.ndarray
    constraints: dict[str, np.ndarray] = field(default_factory=dict)
    extras: dict[str, np.ndarray] = field(default_factory=dict)


EnergySource = Callable[..., ModelOutputs]


def _summary_outputs(summary, needed: tuple[str, ...]) -> ModelOutputs:
    """Energy, the needed constraints and the extras from a pass summary (fast or dynamic)."""
    extras = {k: np.asarray(summary.response(k), dtype=float) for k in _EXTRA_FIELDS}
    cons = {k: np.asarray(summary.response(k), dtype=float) for k in needed}
    return ModelOutputs(energy_j=np.asarray(summary.energy_j, dtype=float), constraints=cons, extras=extras)


def _fast_outputs(scenario, v_q, v_j, n, needed: tuple[str, ...]) -> ModelOutputs:
    from scraperflow.model import evaluate_batch

    return _summary_outputs(evaluate_batch(scenario, v_q, v_j, n), needed)


def quasi_steady_source(scenario, v_q, v_j, n, needed: tuple[str, ...]) -> ModelOutputs:
    """Energy and physical constraints from the fast evaluator (SI speeds) (docs/model.md §3.4)."""
    return _fast_outputs(scenario, v_q, v_j, n, needed)


def rsm_table11_source(scenario, v_q, v_j, n, needed: tuple[str, ...]) -> ModelOutputs:
    """Energy from the paper's response surface; physical constraints, if any, from the fast model."""
    energy = rsm_table11_energy_j(v_q, v_j, n)
    face, coal = scenario.face, scenario.coal
    m_pass_t = face.length_m * face.web_depth_m * face.mining_height_m * coal.density_kg_per_m3 * face.recovery_rate / 1e3
    extras = {"specific_energy_kwh_per_t": energy / 3.6e6 / m_pass_t}
    cons: dict[str, np.ndarray] = {}
    if needed:
        cons = _fast_outputs(scenario, v_q, v_j, n, needed).constraints
    return ModelOutputs(energy_j=energy, constraints=cons, extras=extras)


def dynamic_source(scenario, v_q, v_j, n, needed: tuple[str, ...]) -> ModelOutputs:
    """Energy and physical constraints from the finite-volume model, one pass per point (slow)."""
    from scraperflow import model
    rows = [_summary_outputs(model.run_pass(scenario, model.OperatingPoint(float(a), float(b), float(c))).summary_arrays,
                             needed) for a, b, c in zip(v_q, v_j, n)]
    return ModelOutputs(
        energy_j=np.concatenate([r.energy_j for r in rows]),
        constraints={k: np.concatenate([r.constraints[k] for r in rows]) for k in needed},
        extras={k: np.concatenate([r.extras[k] for r in rows]) for k in _EXTRA_FIELDS})


#: Energy sources by ``optimization.energy_model``.
ENERGY_SOURCES: dict[EnergyModel, EnergySource] = {
    EnergyModel.QUASI_STEADY: quasi_steady_source,
    EnergyModel.RSM_TABLE11: rsm_table11_source,
    EnergyModel.DYNAMIC: dynamic_source,
}


@dataclass(frozen=True)
class Evaluation:
    """Objectives, constraints and outputs of a batch of speed triples.

    Attributes
    ----------
    x : numpy.ndarray
        (v_q [m/min], v_j [m/min], n [r/min]) rows.
    sa_mm2 : numpy.ndarray
        Lump-coal area Sa [mm²].
    energy_j : numpy.ndarray
        Energy per pass W [J].
    f : numpy.ndarray
        Objectives (f1 [mm⁴], f2 [J]), shape (n, 2).
    g : numpy.ndarray
        Constraint values, shape (n, len(constraint_names)); g ≤ 0 feasible.
    constraint_names : tuple of str
        Names of the columns of ``g``.
    cv : numpy.ndarray
        Σ max(0, g) [-].
    extras : dict of str to numpy.ndarray
        pass_time_s [s], mean_inflow_t_per_h [t/h] and model outputs when available.
    """

    x: np.ndarray
    sa_mm2: np.ndarray
    energy_j: np.ndarray
    f: np.ndarray
    g: np.ndarray
    constraint_names: tuple[str, ...]
    cv: np.ndarray
    extras: dict[str, np.ndarray]

    @property
    def feasible(self) -> np.ndarray:
        """True where every active constraint holds (CV = 0)."""
        return self.cv <= 0

    def violated(self, i: int) -> list[str]:
        """Names of the constraints that point ``i`` violates (g > 0)."""
        return [name for name, v in zip(self.constraint_names, self.g[i]) if v > 0]


def constraint_names(scenario) -> tuple[str, ...]:
    """Active constraints of a scenario, in the column order of :attr:`Evaluation.g`."""
    lim = scenario.limits
    names = []
    if lim.pass_time_goal_min is not None:
        names.append("h1_pass_time")
    if lim.production_goal_t_per_h is not None:
        names.append("h5_production")
    names += ["h6_sa_min", "h6_sa_max"]
    names += [name for name, switch in PHYSICAL_CONSTRAINTS if getattr(lim, switch)]
    return tuple(names)


def variable_bounds(scenario) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of (v_q [m/min], v_j [m/min], n [r/min])."""
    opt = scenario.optimization
    b = np.array([opt.haulage_speed_bounds_m_per_min, opt.chain_speed_bounds_m_per_min, opt.drum_speed_bounds_r_per_min])
    return b[:, 0].astype(float), b[:, 1].astype(float)


def check_problem(scenario) -> None:
    """Reject scenarios the problem cannot evaluate.

    Raises
    ------
    InputError
        If the energy model is unknown or the bounds reach the pole of the Table-10 law
        (H = 1000 v_q/n ≥ 621.37 mm).
    ScenarioError
        If a goal (h1 pass time, h5 production) is out of reach at every speed within the bounds,
        naming the goal's key (``limits.production_goal_t_per_h``, ``limits.pass_time_goal_min``).
    """
    energy_model = scenario.optimization.energy_model
    if energy_model not in ENERGY_SOURCES:
        raise InputError(f"optimization.energy_model: unknown model {energy_model!r}")
    uses_closed_form = energy_model is EnergyModel.QUASI_STEADY or (
        energy_model is EnergyModel.RSM_TABLE11 and any(n.startswith("g_") for n in constraint_names(scenario)))
    if uses_closed_form:  # refuse, by name, what the fast evaluator (front tracking) cannot honour
        from scraperflow.model import check_supported

        check_supported(cut_params(scenario), mech_params(scenario))
    lo, hi = variable_bounds(scenario)
    _check_goals_reachable(scenario, hi[0])
    # the slowest coal moves at ξ v_j (constant ratio) or β v_j (flight spill, above the flights)
    c = cut_params(scenario)
    ratio = c.closure.surcharge_speed_ratio
    name = "surcharge_speed_ratio" if c.transport_model is TransportModel.FLIGHT_SPILL else "coal_velocity_ratio"
    if scenario.shearer.direction in ("with", "both") and ratio * lo[1] <= hi[0]:
        raise InputError(
            "optimization.chain_speed_bounds_m_per_min [m/min]: cutting with the chain needs coal faster than "
            f"the shearer everywhere in the box, i.e. {name} x {lo[1]:g} > {hi[0]:g} m/min"
        )
    if scenario.lump.model is LumpModel.TABLE10_LAW:
        h_max = hi[0] / lo[2]
        if h_max >= TABLE10_POLE_M:
            raise InputError(
                "optimization.haulage_speed_bounds_m_per_min [m/min]: the bounds reach an advance per "
                f"revolution of {1000 * h_max:.1f} mm, at or beyond the pole of the Table-10 lump law "
                f"({1000 * TABLE10_POLE_M:.2f} mm)"
            )


def _check_goals_reachable(scenario, vq_max_m_per_min: float) -> None:
    """Refuse, by name, a pass-time or production goal that no speed within the bounds meets.

    Both goals depend on v_q only (T_pass = L/v_q, Q̄ = v_q H_w B_h ρ c), so the upper haulage-speed
    bound is the best any candidate can do; an optimisation against such a goal could only end with
    no feasible solution.
    """
    lim, face, coal = scenario.limits, scenario.face, scenario.coal
    bound = f"the upper haulage-speed bound {vq_max_m_per_min:g} m/min (optimization.haulage_speed_bounds_m_per_min)"
    if lim.production_goal_t_per_h is not None:
        best = 3.6 * float(mean_cutting_rate_kg_per_s(vq_max_m_per_min / 60.0, face.web_depth_m, face.mining_height_m,
                                                      coal.density_kg_per_m3, face.recovery_rate))
        if best < lim.production_goal_t_per_h:
            why = (f"the production goal {lim.production_goal_t_per_h:g} t/h is out of reach: a pass produces at most "
                   f"{best:.0f} t/h, at {bound}; lower the goal or raise the bound")
            raise ScenarioError("limits.production_goal_t_per_h", why,
                                text=f"limits.production_goal_t_per_h [t/h]: {why}")
    if lim.pass_time_goal_min is not None:
        shortest_min = face.length_m / vq_max_m_per_min
        if shortest_min > lim.pass_time_goal_min:
            why = (f"the pass-time goal {lim.pass_time_goal_min:g} min is out of reach: a pass takes at least "
                   f"{shortest_min:.3g} min, at {bound}; raise the goal or the bound")
            raise ScenarioError("limits.pass_time_goal_min", why, text=f"limits.pass_time_goal_min [min]: {why}")


def evaluate_speeds(scenario, x) -> Evaluation:
    """Evaluate objectives and constraints for speed triples in input units.

    Parameters
    ----------
    scenario : scraperflow.scenario.Scenario
        Face, machine, limits and the energy model.
    x : array_like
        Rows (v_q [m/min], v_j [m/min], n [r/min]); a single triple is accepted.

    Returns
    -------
    Evaluation

    Notes
    -----
    f1 = (Sa − Sa*)² [mm⁴], f2 = W [J] (74);
    h1 = T_pass/T_goal − 1 with T_pass = L/v_q; h5 = 1 − Q̄/Q_goal with Q̄ = v_q H_w B_h ρ c (§2.1);
    h6: 1 − Sa/Sa_min ≤ 0 and Sa/Sa_max − 1 ≤ 0 (75); physical g from the energy source (§6.4).
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    if x.ndim != 2 or x.shape[1] != 3:
        raise InputError(f"speeds must have shape (n, 3) (v_q [m/min], v_j [m/min], n [r/min]), got {x.shape}")
    if not np.all(np.isfinite(x)) or np.any(x <= 0):
        raise InputError("speeds [m/min, m/min, r/min] must be finite and > 0")
    v_q, v_j, n = (x[:, j] / 60.0 for j in range(3))  # SI: m/s, m/s, r/s
    lim, face, coal = scenario.limits, scenario.face, scenario.coal
    names = constraint_names(scenario)
    needed = tuple(nm for nm in names if nm.startswith("g_"))
    source = ENERGY_SOURCES[scenario.optimization.energy_model]
    out = source(scenario, v_q, v_j, n, needed)

    sa = lump_area_m2(lump_params(scenario), v_q, n) * 1e6
    pass_time_s = face.length_m / v_q
    inflow_t_per_h = 3.6 * mean_cutting_rate_kg_per_s(
        v_q, face.web_depth_m, face.mining_height_m, coal.density_kg_per_m3, face.recovery_rate
    )
    cols = {
        "h1_pass_time": lambda: pass_time_s / (60.0 * lim.pass_time_goal_min) - 1.0,
        "h5_production": lambda: 1.0 - inflow_t_per_h / lim.production_goal_t_per_h,
        "h6_sa_min": lambda: 1.0 - sa / lim.sa_min_mm2,
        "h6_sa_max": lambda: sa / lim.sa_max_mm2 - 1.0,
    }
    g = np.column_stack([cols[nm]() if nm in cols else out.constraints[nm] for nm in names])
    f = np.column_stack([(sa - scenario.lump.sa_target_mm2) ** 2, out.energy_j])
    extras = {"pass_time_s": pass_time_s, "mean_inflow_t_per_h": inflow_t_per_h, **out.extras}
    return Evaluation(
        x=x, sa_mm2=sa, energy_j=np.asarray(out.energy_j, dtype=float), f=f, g=g,
        constraint_names=names, cv=constraint_violation(g), extras=extras,
    )


class SpeedProblem(Problem):
    """pymoo problem of the shearer/conveyor speed optimisation (vectorised).

    Parameters
    ----------
    scenario : scraperflow.scenario.Scenario
        Bounds (``optimization``), limits and constraint switches (``limits``), lump model
        (``lump``) and energy model (``optimization.energy_model``).

    Notes
    -----
    ``F`` = (f1 [mm⁴], f2 [J]); ``G`` = the columns of :func:`constraint_names`.
    """

    def __init__(self, scenario):
        check_problem(scenario)
        self.scenario = scenario
        self.names = constraint_names(scenario)
        xl, xu = variable_bounds(scenario)
        super().__init__(n_var=3, n_obj=2, n_ieq_constr=len(self.names), xl=xl, xu=xu)

    def _evaluate(self, x, out, *args, **kwargs):
        ev = evaluate_speeds(self.scenario, x)
        out["F"] = ev.f
        out["G"] = ev.g

    def evaluate_detailed(self, x) -> Evaluation:
        """Full :class:`Evaluation` (Sa, W, constraints, extras) of rows ``x``."""
        return evaluate_speeds(self.scenario, x)

    def evaluate_for_engine(self, x) -> tuple[np.ndarray, np.ndarray]:
        """(f, cv) for :func:`scraperflow.optimize.algorithm.run_engine`."""
        ev = evaluate_speeds(self.scenario, x)
        return ev.f, ev.cv
