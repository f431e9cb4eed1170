"""A DEM validation campaign: a plan of runs, each run one task, restartable, serial or on Dask.

A plan (TOML; five ship with the package, :data:`BUILTIN_PLANS`) lists runs by name with their
role — ``training`` (fits ξ and the spill law), ``held-out`` (scored by the protocol, never
used to choose a model or a parameter) or ``seed-replicate`` (a held-out run repeated with
another seed: the noise floor) — and their case: operating point, particle radius, seed and any
other :class:`~scraperflow.dem.deck.DemCase` field, over the plan's ``[defaults]``. A run with
``seeds = [s1, s2, s3]`` expands into the run (seed s1) and its replicates ``<name>-seed2``, ...

Layout of the campaign folder::

    runs/<name>/          one finished case folder per task, with task.json (the marker)
    runs/.<name>.staging  a task in progress (removed and redone on restart)
    analysis/             the protocol tables and the calibration (replaced as a whole)

A task runs in its staging folder, writes ``task.json`` (its plan entry and hash) there and is
published by one rename: a folder ``runs/<name>`` with a ``task.json`` of the same hash is a
finished task and is never redone; a killed task leaves only its staging folder.
"""

from __future__ import annotations

import hashlib
import json
import math
import shutil
import time
import tomllib
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Callable

from scraperflow.dem.deck import DemCase, DemCaseError
from scraperflow.errors import InputError
from scraperflow.io import write_json

ROLES = ("training", "held-out", "seed-replicate")
PLAN_DIR = Path(__file__).with_name("plans")
BUILTIN_PLANS = {name: PLAN_DIR / f"{name}.toml" for name in ("ci", "heldout-r0.05", "size-r0.07", "size-r0.04",
                                                                  "training-r0.05-fresh")}
TASK_FILE = "task.json"
RUNS_DIR = "runs"


class CampaignError(InputError):
    """A plan that cannot be read or run (unknown field, bad role, duplicate names, ...)."""


@dataclass(frozen=True)
class CampaignRun:
    """One task of a campaign: a named DEM case with its role.

    Attributes
    ----------
    name : str
        Task name (folder ``runs/<name>``).
    role : str
        ``training``, ``held-out`` or ``seed-replicate``.
    case : DemCase
        The case (operating point, particle radius, seed, ...).
    replicate_of : str or None
        For a seed replicate: the held-out run it repeats.
    """

    name: str
    role: str
    case: DemCase
    replicate_of: str | None = None

    def task_hash(self, n_procs: int) -> str:
        """SHA-256 of what the result depends on: the case and the process count."""
        blob = json.dumps({"case": self.case.to_dict(), "n_procs": n_procs}, sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()


@dataclass(frozen=True)
class CampaignPlan:
    """A campaign plan: its runs, MPI processes per run and what it tests."""

    name: str
    runs: tuple[CampaignRun, ...]
    n_procs: int = 1
    description: str = ""
    tests_physics: bool = True
    source: str = ""

    def by_role(self, role: str) -> list[CampaignRun]:
        """The runs of one role, in plan order."""
        return [r for r in self.runs if r.role == role]

    def replicate_groups(self) -> dict[str, list[CampaignRun]]:
        """Held-out runs with seed replicates: name → [the run, its replicates]."""
        out: dict[str, list[CampaignRun]] = {}
        for r in self.runs:
            if r.replicate_of is not None:
                out.setdefault(r.replicate_of, [self.run(r.replicate_of)]).append(r)
        return out

    def run(self, name: str) -> CampaignRun:
        """The run called ``name``."""
        for r in self.runs:
            if r.name == name:
                return r
        raise KeyError(name)


def _default_start(fields: dict) -> float:
    """Source start: 1 m plus half a loading zone from the tail (plus v_q T against the chain)."""
    base = DemCase.__dataclass_fields__
    get = lambda k: fields.get(k, base[k].default)  # noqa: E731
    w, sigma = get("source_width_m"), get("direction")
    return 0.5 * w + 1.0 + (0.0 if sigma > 0 else get("haulage_speed_m_per_s") * get("duration_s"))


def _case(name: str, fields: dict, where: str) -> DemCase:
    known = set(DemCase.__dataclass_fields__) - {"name", "materials"}
    bad = sorted(set(fields) - known)
    if bad:
        raise CampaignError(f"{where}: unknown case field(s) {', '.join(bad)} (DemCase fields: "
                            f"{', '.join(sorted(known))})")
    f = dict(fields)
    if "sensor_windows_m" in f:
        f["sensor_windows_m"] = tuple(tuple(float(v) for v in w) for w in f["sensor_windows_m"])
    for k in ("radius_factors", "mass_fractions"):
        if k in f:
            f[k] = tuple(float(v) for v in f[k])
    f.setdefault("source_start_m", _default_start(f))
    try:
        return DemCase(name=name, **f)
    except DemCaseError as err:
        raise CampaignError(f"{where}: {err}") from None
    except TypeError as err:
        raise CampaignError(f"{where}: {err}") from None


def plan_from_dict(data: dict, source: str = "<plan>") -> CampaignPlan:
    """Build and check a plan from its TOML mapping (see the module notes)."""
    allowed = {"name", "description", "n_procs", "tests_physics", "defaults", "runs"}
    bad = sorted(set(data) - allowed)
    if bad:
        raise CampaignError(f"{source}: unknown key(s) {', '.join(bad)}; allowed: {', '.join(sorted(allowed))}")
    defaults = dict(data.get("defaults", {}))
    runs: list[CampaignRun] = []
    for i, entry in enumerate(data.get("runs", [])):
        entry = dict(entry)
        where = f"{source}: runs[{i}]"
        name, role = entry.pop("name", None), entry.pop("role", None)
        if not isinstance(name, str) or not name or any(c in name for c in "/\\ ") or name.startswith("."):
            raise CampaignError(f"{where}: 'name' must be a plain non-empty string (no slash, space or leading dot)")
        if role not in ROLES[:2]:
            raise CampaignError(f"{where} ({name}): role must be 'training' or 'held-out' (seed replicates come "
                                f"from 'seeds = [...]'), got {role!r}")
        seeds = entry.pop("seeds", None)
        fields = {**defaults, **entry}
        if seeds is None:
            runs.append(CampaignRun(name, role, _case(name, fields, where)))
            continue
        if role != "held-out" or not isinstance(seeds, list) or len(seeds) < 2:
            raise CampaignError(f"{where} ({name}): 'seeds' must list ≥ 2 seeds of a held-out run")
        runs.append(CampaignRun(name, role, _case(name, {**fields, "seed": int(seeds[0])}, where)))
        for k, s in enumerate(seeds[1:], start=2):
            rn = f"{name}-seed{k}"
            runs.append(CampaignRun(rn, "seed-replicate", _case(rn, {**fields, "seed": int(s)}, where), name))
    names = [r.name for r in runs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise CampaignError(f"{source}: duplicate run name(s) {', '.join(dup)}")
    if not runs:
        raise CampaignError(f"{source}: the plan has no runs")
    n_procs = data.get("n_procs", 1)
    if not (isinstance(n_procs, int) and 1 <= n_procs <= 1024):
        raise CampaignError(f"{source}: n_procs [processes] must be an integer in [1, 1024], got {n_procs!r}")
    return CampaignPlan(str(data.get("name", Path(source).stem)), tuple(runs), n_procs,
                        str(data.get("description", "")), bool(data.get("tests_physics", True)), source)


def load_plan(plan: str | Path) -> CampaignPlan:
    """A plan from a TOML file or a built-in name (:data:`BUILTIN_PLANS`)."""
    path = BUILTIN_PLANS.get(str(plan), Path(plan))
    if not path.is_file():
        raise CampaignError(f"PLAN: {plan} is neither a plan file nor a built-in plan ({', '.join(BUILTIN_PLANS)})")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as err:
        raise CampaignError(f"PLAN: {path} is not a readable TOML plan ({err})") from None
    return plan_from_dict(data, str(path))


# --------------------------------------------------------------------------------------------
# tasks
# --------------------------------------------------------------------------------------------
Runner = Callable[[DemCase, Path, int], None]


def liggghts_runner(case: DemCase, folder: Path, n_procs: int) -> None:
    """Run the case with LIGGGHTS into ``folder`` (:func:`scraperflow.dem.runner.run_case`)."""
    from scraperflow.dem.runner import run_case

    run_case(case, folder, n_procs=n_procs, progress=False, overwrite=True)


def is_finished(folder: Path, task_hash: str) -> bool:
    """Whether ``folder`` is a published task with this hash (the completion marker)."""
    try:
        return json.loads((folder / TASK_FILE).read_text(encoding="utf-8")).get("task_hash") == task_hash
    except (OSError, json.JSONDecodeError, AttributeError):
        return False


@dataclass(frozen=True)
class TaskRecord:
    """What one task did.

    Attributes
    ----------
    name, role : str
        The plan entry.
    replicate_of : str or None
        The held-out run a seed replicate repeats.
    folder : str
        The published case folder.
    wall_time_s : float
        Wall time of the run [s] (of the run that produced the folder, also when skipped).
    particle_radius_m : float
        Nominal particle radius [m].
    seed : int
        Base seed of the case.
    status : str
        ``done`` (run now) or ``skipped`` (finished before).
    """

    name: str
    role: str
    replicate_of: str | None
    folder: str
    wall_time_s: float
    particle_radius_m: float
    seed: int
    status: str = "done"

    def to_dict(self) -> dict:
        """JSON-able mapping."""
        return asdict(self)


def run_task(run: CampaignRun, root: str | Path, n_procs: int = 1, runner: Runner | None = None) -> TaskRecord:
    """Run one task unless it is finished; returns its record (``status`` ``done`` or ``skipped``).

    The case runs in ``runs/.<name>.staging``; ``task.json`` is written there and the folder is
    renamed to ``runs/<name>``, so a task is either published whole or not at all. A stale
    staging folder or a published folder of another hash (the plan changed) is replaced.
    """
    root = Path(root)
    runs = root / RUNS_DIR
    final, staging = runs / run.name, runs / f".{run.name}.staging"
    h = run.task_hash(n_procs)
    if is_finished(final, h):
        rec = json.loads((final / TASK_FILE).read_text(encoding="utf-8"))
        return TaskRecord(**{**rec["record"], "status": "skipped"})
    runs.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(staging, ignore_errors=True)
    t0 = time.perf_counter()
    (runner or liggghts_runner)(run.case, staging, n_procs)
    wall = time.perf_counter() - t0
    record = TaskRecord(run.name, run.role, run.replicate_of, str(final), wall, run.case.particle_radius_m,
                        run.case.seed)
    write_json(staging / TASK_FILE, {"kind": "scraperflow-dem-campaign-task", "task_hash": h,
                                     "case": run.case.to_dict(), "n_procs": n_procs, "record": record.to_dict()})
    if final.exists():
        shutil.rmtree(final)
    staging.rename(final)
    return record


def execute(plan: CampaignPlan, root: str | Path, *, runner: Runner | None = None, executor: str = "serial",
            scheduler: str | None = None, workers: int = 1,
            on_done: Callable[[TaskRecord], None] | None = None) -> list[TaskRecord]:
    """Run every task of the plan (finished ones are skipped); records in plan order.

    Parameters
    ----------
    executor : {"serial", "dask"}
        Serial in this process, or one Dask task per run: on the cluster at ``scheduler`` when
        given (its workers must see ``root``), else on a LocalCluster of ``workers`` in-process
        workers with one thread each (a LIGGGHTS run is a subprocess: threads suffice).
    """
    root = Path(root)
    if executor not in ("serial", "dask"):
        raise CampaignError(f"--executor: must be 'serial' or 'dask', got {executor!r}")
    if executor == "serial":
        out = []
        for r in plan.runs:
            out.append(run_task(r, root, plan.n_procs, runner))
            if on_done is not None:
                on_done(out[-1])
        return out
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=max(1, workers), threads_per_worker=1, processes=False,
                               dashboard_address=None)
    try:
        with Client(scheduler if scheduler is not None else cluster) as client:
            futures = [client.submit(run_task, r, str(root), plan.n_procs, runner, key=f"dem-task-{r.name}-"
                                     f"{r.task_hash(plan.n_procs)[:12]}", pure=False) for r in plan.runs]
            done: dict[str, TaskRecord] = {}
            for fut in as_completed(futures):
                rec = fut.result()
                done[rec.name] = rec
                if on_done is not None:
                    on_done(rec)
    finally:
        if cluster is not None:
            cluster.close()
    return [done[r.name] for r in plan.runs]


@dataclass(frozen=True)
class CampaignReport:
    """What the analysis of a campaign found (:func:`scraperflow.dem.analysis.analyse`)."""

    plan: CampaignPlan
    tables: dict[str, dict[str, list]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    payload: dict = field(default_factory=dict)


def estimated_particle_steps(case: DemCase, coal_velocity_ratio: float = 0.85) -> float:
    """A-priori work of a run, ∫N(t) dt / Δt [particle-steps] (for the benchmark's extrapolation).

    N(t) = coal on the trough / mean particle mass, the coal growing as the fed mass until the
    front reaches the head and then held at the steady load times the trough downstream of the
    source (feed stops and steps ignored). Mean particle mass from the size classes by mass fraction.
    """
    import numpy as np

    rho = case.materials.coal_density_kg_per_m3
    n_per_kg = sum(w / (rho * 4.0 / 3.0 * math.pi * r ** 3) for w, r in zip(case.mass_fractions, case.radii_m))
    q = case.expected_load_kg_per_m(coal_velocity_ratio)
    t = np.linspace(0.0, case.duration_s, 241)
    cap = q * max(case.length_m - float(case.source_start_m), 1.0)
    mass = np.minimum([case.fed_mass_kg(tt) for tt in t], cap)
    return float(np.trapezoid(mass * n_per_kg, t) / case.timestep_s())


def with_overrides(plan: CampaignPlan, **case_fields) -> CampaignPlan:
    """The plan with some case fields replaced in every run (e.g. a shorter ``duration_s`` for a test)."""
    return replace(plan, runs=tuple(replace(r, case=replace(r.case, **case_fields)) for r in plan.runs))
