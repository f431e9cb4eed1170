"""The built-in cycles for the fast evaluator, with speeds per stage type (MODEL §14).

A built-in cycle's stages fall into roles: ``cut`` (full web), ``snake`` (sumping in and
cleaning the wedge, at the snake speed), ``run_through`` (through the sumped section at the
cutting speed, no new web), ``cleanup`` (the unidirectional return run) and ``idle``
(reversals). The speeds are set per role:

* haulage: cut v_q for ``cut`` and ``run_through``, snake v_q for ``snake``, cleanup v_q for
  ``cleanup``;
* chain: cut v_j for ``cut``, snake v_j for ``snake``, cleanup v_j for ``run_through``,
  ``cleanup`` and ``idle`` (the stages without new coal of their own);
* one drum speed n for every stage;
* optionally (the ``breakpoints`` schedule) a ramp-limited change of the cut v_j within every cut
  stage, from the cut v_j to ``cut_chain_end_m_per_s`` at the fraction
  ``cut_breakpoint_fraction`` of the stage (:func:`scraperflow.cycle.schedule.breakpoint_steps`,
  a_max = ``cycle.chain_acceleration_m_per_s2``);
* or (the ``load-following`` schedule, MODEL §14 (b)) the chain speed of every stage from
  :func:`scraperflow.cycle.schedule.load_following_schedules` with each candidate's target fill
  ψ_t and minimum chain speed v_min (v_max, a_max and the ramp pieces from ``[cycle]``): the
  per-type chain speeds are then unused (:func:`load_following_steps`).

:func:`evaluate_cycle_batch` evaluates n candidates (arrays of these speeds) with
:func:`scraperflow.cycle.evaluate.evaluate_stages`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scraperflow.adapter import cut_params, mech_params
from scraperflow.cycle.evaluate import CycleSummary, StageSpeeds, evaluate_stages
from scraperflow.cycle.stages import CycleName, Stage, StageKind, StageRole, builtin_cycle

#: Machine limit of the haulage speed (T5) [m/s]: the cleanup speed is capped here.
MAX_HAULAGE_M_PER_S = 30.4 / 60.0
ROLES = ("cut", "snake", "run_through", "cleanup", "idle")


@dataclass(frozen=True)
class CycleSettings:
    """Geometry and defaults of a built-in cycle, SI (from the scenario's ``[cycle]`` section).

    Attributes
    ----------
    snake_length_m : float
        L_b [m] (``face.snake_length_m``).
    snake_speed_ratio : float
        Snake v_q / cut v_q [-] (``cycle.snake_speed_ratio``).
    reversal_time_s : float
        Idle time at each reversal [s] (``cycle.reversal_time_s``).
    cleanup_speed_m_per_s : float or None
        Unidirectional cleanup v_q [m/s] (``cycle.cleanup_speed_m_per_min``); None: 2 v_q, capped
        at the machine limit.
    """

    snake_length_m: float
    snake_speed_ratio: float = 0.3
    reversal_time_s: float = 60.0
    cleanup_speed_m_per_s: float | None = None

    def cleanup_speed(self, cut_haulage_m_per_s):
        """The cleanup v_q for a cut v_q [m/s]."""
        if self.cleanup_speed_m_per_s is not None:
            return np.full_like(np.asarray(cut_haulage_m_per_s, dtype=float), self.cleanup_speed_m_per_s)
        return np.minimum(2.0 * np.asarray(cut_haulage_m_per_s, dtype=float), MAX_HAULAGE_M_PER_S)


def cycle_settings(scenario) -> CycleSettings:
    """The cycle settings of a scenario's ``[cycle]`` section (MODEL §14 defaults)."""
    cy = scenario.cycle
    clean = None if cy.cleanup_speed_m_per_min is None else cy.cleanup_speed_m_per_min / 60.0
    return CycleSettings(snake_length_m=scenario.face.snake_length_m, snake_speed_ratio=cy.snake_speed_ratio,
                         reversal_time_s=cy.reversal_time_s, cleanup_speed_m_per_s=clean)


def template(name: CycleName | str, length_m: float, settings: CycleSettings) -> tuple[list[Stage], list[StageRole]]:
    """Stages of a built-in cycle (speeds of the Stage objects are placeholders) and the role of each.

    The roles are those the built-in cycle gives its stages (:class:`~scraperflow.params.StageRole`),
    not inferred from the placeholder speeds."""
    stages = builtin_cycle(name, length_m=length_m, snake_length_m=settings.snake_length_m, haulage_speed_m_per_s=1.0,
                           drum_speed_r_per_s=1.0, chain_speed_m_per_s=1.0, snake_speed_ratio=0.5,
                           cleanup_speed_m_per_s=3.0, reversal_time_s=settings.reversal_time_s)
    return stages, [st.role for st in stages]


@dataclass(frozen=True)
class TypeSpeeds:
    """Speeds per stage type for n candidates, SI arrays of shape (n,).

    Attributes
    ----------
    cut_haulage_m_per_s, snake_haulage_m_per_s, cleanup_haulage_m_per_s : ndarray
        v_q of the cut (and run-through), snake and cleanup stages [m/s].
    drum_speed_r_per_s : ndarray
        n [r/s].
    cut_chain_m_per_s, snake_chain_m_per_s, cleanup_chain_m_per_s : ndarray
        v_j of the cut, snake and cleanup/run-through/idle stages [m/s] (the cut v_j: up to the
        breakpoint when one is given).
    cut_chain_end_m_per_s, cut_breakpoint_fraction : ndarray, optional
        The breakpoint schedule of the cut stages: v_j after the breakpoint [m/s] and the
        breakpoint as a fraction of the stage [-] (both or neither).
    target_fill, chain_speed_min_m_per_s : ndarray, optional
        The load-following schedule of the whole cycle: ψ_t [-] and v_min [m/s] (both or neither;
        not with breakpoints). The per-type chain speeds are then placeholders (v_min): every
        stage's v_j comes from the schedule.
    """

    cut_haulage_m_per_s: np.ndarray
    snake_haulage_m_per_s: np.ndarray
    cleanup_haulage_m_per_s: np.ndarray
    drum_speed_r_per_s: np.ndarray
    cut_chain_m_per_s: np.ndarray
    snake_chain_m_per_s: np.ndarray
    cleanup_chain_m_per_s: np.ndarray
    cut_chain_end_m_per_s: np.ndarray | None = None
    cut_breakpoint_fraction: np.ndarray | None = None
    target_fill: np.ndarray | None = None
    chain_speed_min_m_per_s: np.ndarray | None = None

    def __post_init__(self):
        if (self.cut_chain_end_m_per_s is None) != (self.cut_breakpoint_fraction is None):
            raise ValueError("cut_chain_end_m_per_s and cut_breakpoint_fraction go together (the breakpoint schedule)")
        if (self.target_fill is None) != (self.chain_speed_min_m_per_s is None):
            raise ValueError("target_fill and chain_speed_min_m_per_s go together (the load-following schedule)")
        if self.has_breakpoints and self.has_load_following:
            raise ValueError("one chain-speed schedule at a time: breakpoints or load-following")

    @property
    def has_breakpoints(self) -> bool:
        return self.cut_breakpoint_fraction is not None

    @property
    def has_load_following(self) -> bool:
        return self.target_fill is not None

    @classmethod
    def load_following(cls, cut_haulage_m_per_s, snake_haulage_m_per_s, cleanup_haulage_m_per_s, drum_r_per_s,
                       target_fill, chain_speed_min_m_per_s) -> TypeSpeeds:
        """Haulage and drum speeds per type with the load-following parameters (ψ_t [-], v_min [m/s])."""
        a = np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, dtype=float)) for v in (
            cut_haulage_m_per_s, snake_haulage_m_per_s, cleanup_haulage_m_per_s, drum_r_per_s, target_fill,
            chain_speed_min_m_per_s)))
        return cls(a[0], a[1], a[2], a[3], a[5], a[5], a[5], target_fill=a[4], chain_speed_min_m_per_s=a[5])

    def load_following_settings(self, base, i: int):
        """The :class:`~scraperflow.cycle.schedule.LoadFollowing` of candidate ``i``: ``base`` (the
        scenario's) with this candidate's ψ_t and v_min."""
        from dataclasses import replace

        return replace(base, target_fill=float(self.target_fill[i]),
                       chain_speed_min_m_per_s=float(self.chain_speed_min_m_per_s[i]))

    @classmethod
    def constant(cls, haulage_m_per_s, chain_m_per_s, drum_r_per_s, settings: CycleSettings) -> TypeSpeeds:
        """One v_q, v_j, n for the whole cycle: snake at the snake ratio, cleanup at the cleanup ratio (capped)."""
        vq, vj, nd = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (haulage_m_per_s, chain_m_per_s,
                                                                         drum_r_per_s))
        vq, vj, nd = np.broadcast_arrays(vq, vj, nd)
        return cls(vq, settings.snake_speed_ratio * vq, settings.cleanup_speed(vq), nd, vj, vj, vj)

    def for_role(self, role: str) -> tuple[np.ndarray, np.ndarray]:
        """(v_q, v_j) of a stage role."""
        return {
            "cut": (self.cut_haulage_m_per_s, self.cut_chain_m_per_s),
            "snake": (self.snake_haulage_m_per_s, self.snake_chain_m_per_s),
            "run_through": (self.cut_haulage_m_per_s, self.cleanup_chain_m_per_s),
            "cleanup": (self.cleanup_haulage_m_per_s, self.cleanup_chain_m_per_s),
            "idle": (np.ones_like(self.cut_haulage_m_per_s), self.cleanup_chain_m_per_s),
        }[role]


def stage_speeds(roles: list[str], speeds: TypeSpeeds, stages: list[Stage] | None = None,
                 chain_acceleration_m_per_s2: float | None = None,
                 chain_steps: list[tuple[np.ndarray, np.ndarray]] | None = None) -> list[StageSpeeds]:
    """One :class:`StageSpeeds` per stage from the speeds per type (``stages`` and a_max [m/s²]:
    needed for the breakpoint schedule of the cut stages; ``chain_steps``: the per-stage steps of
    the load-following schedule, :func:`load_following_steps`)."""
    from scraperflow.cycle.schedule import breakpoint_steps

    if speeds.has_breakpoints and (stages is None or chain_acceleration_m_per_s2 is None):
        raise ValueError("the breakpoint schedule needs the stages and the chain acceleration")
    if speeds.has_load_following != (chain_steps is not None):
        raise ValueError("the load-following schedule needs its chain steps (load_following_steps), and only it")
    out = []
    for k, role in enumerate(roles):
        vq, vj = speeds.for_role(role)
        steps = None if chain_steps is None else chain_steps[k]
        if role == "cut" and speeds.has_breakpoints:
            dur = abs(stages[k].end_m - stages[k].start_m) / np.asarray(vq, dtype=float)
            steps = breakpoint_steps(dur, vj, speeds.cut_chain_end_m_per_s, speeds.cut_breakpoint_fraction,
                                     chain_acceleration_m_per_s2)
        out.append(StageSpeeds(vq, speeds.drum_speed_r_per_s, vj, chain_steps=steps))
    return out


def evaluate_cycle_batch(scenario, cycle: CycleName | str, speeds: TypeSpeeds, *, warmup: bool = True,
                         chunk: int = 128) -> tuple[CycleSummary, list[Stage], list[str]]:
    """A built-in cycle of a scenario for n candidates, in chunks (closed form).

    Returns
    -------
    (CycleSummary, stages, roles)
        The summary over all candidates; the stage geometry and roles of the cycle.
    """
    c, p = cut_params(scenario), mech_params(scenario)
    stages, roles = template(cycle, c.length_m, cycle_settings(scenario))
    a_max = scenario.cycle.chain_acceleration_m_per_s2
    base = None
    if speeds.has_load_following:
        from scraperflow.cycle.setup import load_following_settings

        base = load_following_settings(scenario)

    def run(sp):
        steps = None if base is None else load_following_steps(stages, roles, sp, c, base)
        return evaluate_stages(c, p, stages, stage_speeds(roles, sp, stages, a_max, steps), warmup=warmup)

    n = np.asarray(speeds.cut_haulage_m_per_s).size
    if n <= chunk:
        return run(speeds), stages, roles
    parts = []
    for a in range(0, n, chunk):
        sl = slice(a, a + chunk)
        parts.append(run(TypeSpeeds(**{k: None if v is None else np.asarray(v)[sl]
                                       for k, v in speeds.__dict__.items()})))
    return concatenate(parts), stages, roles


def load_following_steps(stages: list[Stage], roles: list[str], speeds: TypeSpeeds, c, base
                         ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per stage, the load-following chain speed of n candidates as steps (durations [s], v_j [m/s]).

    Parameters
    ----------
    stages, roles : the cycle template (:func:`template`).
    speeds : TypeSpeeds
        With ``target_fill`` and ``chain_speed_min_m_per_s``.
    c : CutParams
    base : LoadFollowing
        The scenario's settings (v_max, a_max, q_max, ramp pieces); ψ_t and v_min per candidate.

    Returns
    -------
    list of (ndarray, ndarray), shape (n, P_k) each
        For stage k, the pieces of each candidate's schedule inside the stage in order (durations
        summing to the stage duration), padded to a common P_k with zero-length pieces at the
        candidate's last speed of the stage (:attr:`scraperflow.cycle.evaluate.StageSpeeds.chain_steps`).

    Notes
    -----
    The schedule of candidate i is :func:`scraperflow.cycle.schedule.load_following_schedules` on
    :func:`stages_with_speeds` (per-candidate Python, ≈ 3 ms for the bidirectional cycle); the pieces
    are cut at the stage boundaries by :meth:`~scraperflow.cycle.schedule.ChainSchedule.steps_within`,
    as :func:`scraperflow.cycle.evaluate.evaluate_schedule` cuts them, so the batch equals the
    one-candidate evaluation.
    """
    from scraperflow.cycle.schedule import load_following_schedules
    from scraperflow.cycle.stages import stage_start_times_s

    n = np.asarray(speeds.cut_haulage_m_per_s).size
    lists = [stages_with_speeds(stages, roles, speeds, i) for i in range(n)]
    scheds = load_following_schedules(lists, c, [speeds.load_following_settings(base, i) for i in range(n)])
    per_stage: list[list[tuple[np.ndarray, np.ndarray]]] = [[] for _ in stages]
    for st, sched in zip(lists, scheds):
        t = stage_start_times_s(st)
        for k in range(len(st)):
            per_stage[k].append(sched.steps_within(t[k], t[k + 1]))
    out = []
    for rows in per_stage:
        P = max(d.size for d, _ in rows)
        dur = np.zeros((n, P))
        vel = np.empty((n, P))
        for i, (d, vk) in enumerate(rows):
            dur[i, :d.size] = d
            vel[i, :d.size] = vk
            vel[i, d.size:] = vk[-1]
        out.append((dur, vel))
    return out


def concatenate(parts: list[CycleSummary]) -> CycleSummary:
    """Join the summaries of consecutive candidate chunks."""
    from dataclasses import fields, replace

    from scraperflow.cycle.evaluate import StageTotals
    from scraperflow.passmodel import Constraints

    def cat_cons(cs):
        return Constraints(**{g: np.concatenate([np.asarray(getattr(x, g)) for x in cs]) for g in Constraints.names()})

    stages = []
    for k, st in enumerate(parts[0].stages):
        kw = {}
        for f in fields(StageTotals):
            if f.name in ("name", "kind"):
                kw[f.name] = getattr(st, f.name)
            elif f.name == "constraints":
                kw[f.name] = cat_cons([p.stages[k].constraints for p in parts])
            else:
                kw[f.name] = np.concatenate([getattr(p.stages[k], f.name) for p in parts])
        stages.append(StageTotals(**kw))
    kw = {}
    for f in fields(CycleSummary):
        if f.name == "stages":
            kw[f.name] = tuple(stages)
        elif f.name == "constraints":
            kw[f.name] = cat_cons([p.constraints for p in parts])
        elif f.name == "trough_capacity_kg_per_m":
            kw[f.name] = parts[0].trough_capacity_kg_per_m
        else:
            kw[f.name] = np.concatenate([getattr(p, f.name) for p in parts])
    return replace(parts[0], **kw)


def stages_with_speeds(stages: list[Stage], roles: list[str], speeds: TypeSpeeds, i: int = 0) -> list[Stage]:
    """The stages of candidate ``i`` with its speeds filled in (for the dynamic cycle and the schedules)."""
    from dataclasses import replace

    out = []
    for st, role in zip(stages, roles):
        vq, vj = speeds.for_role(role)
        kw = dict(drum_speed_r_per_s=float(speeds.drum_speed_r_per_s[i]), chain_speed_m_per_s=float(vj[i]))
        if st.kind is not StageKind.IDLE:
            kw["haulage_speed_m_per_s"] = float(vq[i])
        out.append(replace(st, **kw))
    return out


def chain_schedule(stages: list[Stage], roles: list[str], speeds: TypeSpeeds, chain_acceleration_m_per_s2: float,
                   i: int = 0):
    """The chain-speed schedule of candidate ``i`` over the cycle (for the dynamic cycle and
    :func:`scraperflow.cycle.evaluate.evaluate_schedule`): per stage, or with the cut stages'
    breakpoints (:func:`scraperflow.cycle.schedule.breakpoint_schedule`).

    ``stages`` are those of :func:`stages_with_speeds` for the same candidate.
    """
    from scraperflow.cycle.schedule import (
        ScheduleKind,
        breakpoint_schedule,
        stage_schedule,
    )

    if speeds.has_load_following:
        raise ValueError("the load-following schedule of a candidate: load_following_chain_schedule")
    if not speeds.has_breakpoints:
        return stage_schedule(stages, ScheduleKind.PER_STAGE)
    bps = {k: (float(speeds.cut_chain_m_per_s[i]), float(speeds.cut_chain_end_m_per_s[i]),
               float(speeds.cut_breakpoint_fraction[i])) for k, role in enumerate(roles) if role == "cut"}
    return breakpoint_schedule(stages, bps, chain_acceleration_m_per_s2)


def load_following_chain_schedule(stages: list[Stage], speeds: TypeSpeeds, c, base, i: int = 0):
    """The load-following schedule of candidate ``i`` (for the dynamic cycle and
    :func:`scraperflow.cycle.evaluate.evaluate_schedule`): ``stages`` from :func:`stages_with_speeds`,
    ``base`` the scenario's :class:`~scraperflow.cycle.schedule.LoadFollowing`."""
    from scraperflow.cycle.schedule import load_following_schedule

    return load_following_schedule(stages, c, speeds.load_following_settings(base, i))
