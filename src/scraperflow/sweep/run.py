"""Run a sweep: batches of points as pure Dask tasks, per-batch checkpoints, one Parquet table.

Every batch of points is one task of :func:`run_batch`, a pure function of its inputs (the
base scenario, the input values, the run settings): a task that Dask re-runs after losing a
worker returns the same rows, and rows are keyed by the point id of
:mod:`scraperflow.sweep.design`, so no point is lost or counted twice. Within a batch, points
that differ only in the speeds share one call of the vectorised evaluator
(:func:`scraperflow.model.evaluate_batch`); points with different scenarios are evaluated one
scenario at a time (about 1.4 ms each, against 20 µs per extra speed triple).

The driver writes each finished batch to ``<out>/.sweep-checkpoint/`` (atomically) as it
arrives; a restarted sweep reads the checkpoints and the previous ``results.parquet`` and
runs only the batches not yet done (batches are fixed by the design and the batch size, so a
restarted run gives the same bits as an uninterrupted one). The final table is written atomically and the
checkpoints are then removed.
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
import shutil
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import numpy as np
import pandas as pd

from scraperflow import SCHEMA_VERSION, __version__
from scraperflow.errors import InputError, ScraperflowError
from scraperflow.io import atomic_path, write_json
from scraperflow.sweep.design import SMALL_SWEEP_S, auto_batch_size, design_frame, estimated_pass_work_s
from scraperflow.sweep.spec import OUTPUT_SOURCES, SPEED_KEYS, DesignKind, RunKind, SweepSpec

CHECKPOINT_DIR = ".sweep-checkpoint"
RESULTS_FILE = "results.parquet"
#: Columns that describe a point's evaluation besides inputs and outputs.
STATUS_COLUMNS = ("status", "error")
#: Extra columns of an ``optimize`` point: the compromise B and the size of the front.
OPTIMIZE_COLUMNS = ("front_size",)

ProgressHook = Callable[[int, int], None]


@dataclass(frozen=True)
class Batch:
    """The inputs of one task: everything :func:`run_batch` needs, nothing else.

    Attributes
    ----------
    base : dict
        The base scenario as ``Scenario.model_dump()`` (input units).
    keys : tuple of str
        Varied dotted scenario keys.
    values : numpy.ndarray
        Input values, shape (m, len(keys)) [units of the keys].
    point_ids : tuple of str
    point_index : numpy.ndarray
        Design order of the points [-].
    run : dict
        ``RunSpec.model_dump()``.
    outputs : tuple of str
        Response names to keep.
    """

    base: dict
    keys: tuple[str, ...]
    values: np.ndarray
    point_ids: tuple[str, ...]
    point_index: np.ndarray
    run: dict
    outputs: tuple[str, ...]

    @property
    def key(self) -> str:
        """Deterministic task key (hash of the point ids)."""
        return "sweep-batch-" + hashlib.sha256(",".join(self.point_ids).encode()).hexdigest()[:20]


def _speed_columns(batch: Batch) -> np.ndarray:
    """Speeds (v_q [m/min], v_j [m/min], n [r/min]) of every point: run > varied key > base scenario."""
    m = batch.values.shape[0]
    out = np.empty((m, 3))
    for j, key in enumerate(SPEED_KEYS):
        name = key.split(".")[1]
        if batch.run.get(name) is not None:
            out[:, j] = batch.run[name]
        elif key in batch.keys:
            out[:, j] = batch.values[:, batch.keys.index(key)]
        else:
            out[:, j] = batch.base["speeds"][name]
    return out


def _scenario_for(base: dict, keys: tuple[str, ...], row: np.ndarray):
    from scraperflow.scenario import scenario_from_dict

    data = copy.deepcopy(base)
    for key, v in zip(keys, row):
        section, name = key.split(".")
        data[section][name] = float(v)
    return scenario_from_dict(data)


def _evaluate_pass(scenario, speeds: np.ndarray, outputs: tuple[str, ...]) -> dict[str, np.ndarray]:
    from scraperflow.model import evaluate_batch

    summary = evaluate_batch(scenario, speeds[:, 0] / 60.0, speeds[:, 1] / 60.0, speeds[:, 2] / 60.0)
    out = {}
    for name in outputs:  # powers in kW, forces in kN, as the column names say
        source, scale = OUTPUT_SOURCES[name]
        out[name] = np.asarray(summary.response(source), dtype=float) * scale
    return out


def _evaluate_optimize(scenario, run: dict, outputs: tuple[str, ...]) -> tuple[np.ndarray, dict[str, float]]:
    from scraperflow.optimize.run import optimize_speeds

    result = optimize_speeds(scenario, population_size=run["population_size"], generations=run["generations"],
                             seed=run["seed"])
    b = result.points.b
    speeds = np.array([[b.haulage_speed_m_per_min, b.chain_speed_m_per_min, b.drum_speed_r_per_min]])
    values = {k: float(v[0]) for k, v in _evaluate_pass(result.scenario, speeds, outputs).items()}
    values["front_size"] = float(result.front_members_distinct)
    return speeds[0], values


def run_batch(batch: Batch) -> pd.DataFrame:
    """Evaluate a batch of points (pure: the same batch always gives the same rows).

    Points whose non-speed inputs coincide share one scenario and, for a pass, one vectorised
    evaluation of all their speeds. A point the model refuses (scenario validation, the
    inclination limit, no feasible front) gets ``status = "error"``, the message in ``error``
    and NaN outputs; it does not stop the sweep.

    Returns
    -------
    pandas.DataFrame
        One row per point: ``point_index``, ``point_id``, the inputs, the three speeds
        (``speeds.*``; for ``optimize`` the compromise B), the outputs, ``status``, ``error``.
    """
    m = batch.values.shape[0]
    speeds = _speed_columns(batch)
    optimize = batch.run["kind"] == RunKind.OPTIMIZE.value or batch.run["kind"] == RunKind.OPTIMIZE
    out_names = batch.outputs + (OPTIMIZE_COLUMNS if optimize else ())
    results = {name: np.full(m, np.nan) for name in out_names}
    status = np.full(m, "ok", dtype=object)
    error = np.full(m, "", dtype=object)
    scenario_cols = [j for j, k in enumerate(batch.keys) if k not in SPEED_KEYS]
    groups: dict[tuple, list[int]] = {}
    for i in range(m):
        groups.setdefault(tuple(batch.values[i, scenario_cols].tolist()), []).append(i)
    for rows in groups.values():
        idx = np.asarray(rows)
        try:
            scenario = _scenario_for(batch.base, batch.keys, batch.values[idx[0]])
            if optimize:
                for i in idx:
                    speeds[i], values = _evaluate_optimize(scenario, batch.run, batch.outputs)
                    for name, v in values.items():
                        results[name][i] = v
            else:
                for name, v in _evaluate_pass(scenario, speeds[idx], batch.outputs).items():
                    results[name][idx] = v
        except (ScraperflowError, ValueError) as err:  # refused input, no feasible front, bad speeds
            status[idx] = "error"
            error[idx] = str(err).splitlines()[0] if str(err) else type(err).__name__
    cols: dict[str, object] = {"point_index": np.asarray(batch.point_index, dtype=np.int64),
                               "point_id": list(batch.point_ids)}
    for j, key in enumerate(batch.keys):
        cols[key] = batch.values[:, j]
    for j, key in enumerate(SPEED_KEYS):
        if key not in batch.keys:
            cols[key] = speeds[:, j]
    cols.update(results)
    cols["status"] = pd.array(status.tolist(), dtype="string")
    cols["error"] = pd.array(error.tolist(), dtype="string")
    frame = pd.DataFrame(cols)  # one construction: column-by-column insertion costs ms per batch
    return frame


def make_batches(design: pd.DataFrame, spec: SweepSpec, base_dump: dict, batch_size: int) -> list[Batch]:
    """Cut the design into batches of at most ``batch_size`` points, keeping equal scenarios together."""
    keys = tuple(spec.parameters)
    scenario_keys = [k for k in keys if k not in SPEED_KEYS]
    order = design.sort_values(scenario_keys, kind="stable").index if scenario_keys else design.index
    ordered = design.loc[order]
    run = spec.run.model_dump(mode="json")
    out = []
    for s0 in range(0, len(ordered), batch_size):
        part = ordered.iloc[s0:s0 + batch_size]
        out.append(Batch(base=base_dump, keys=keys, values=part[list(keys)].to_numpy(dtype=float),
                         point_ids=tuple(part["point_id"]), point_index=part["point_index"].to_numpy(),
                         run=run, outputs=tuple(spec.outputs.keep)))
    return out


# ------------------------------------------------------------------------------------------
# checkpoints and the results file
# ------------------------------------------------------------------------------------------
def write_parquet(path: Path, frame: pd.DataFrame, metadata: dict | None = None) -> Path:
    """Write a frame as Parquet atomically (temporary file + rename), with JSON metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(frame, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[b"scraperflow"] = json.dumps({"package_version": __version__, "schema_version": SCHEMA_VERSION,
                                       **(metadata or {})}, default=str).encode()
    table = table.replace_schema_metadata(meta)
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    return Path(path)


def read_done(out_dir: Path, wanted: set[str]) -> pd.DataFrame | None:
    """Rows already finished: previous results and checkpoints, restricted to ``wanted`` ids, each id once."""
    import pyarrow.parquet as pq

    files = []
    if (out_dir / RESULTS_FILE).is_file():
        files.append(out_dir / RESULTS_FILE)
    ckpt = out_dir / CHECKPOINT_DIR
    if ckpt.is_dir():
        files += sorted(ckpt.glob("batch-*.parquet"))
    parts = []
    for f in files:
        try:
            part = pq.read_table(f).to_pandas()
        except Exception:  # noqa: BLE001 - a damaged checkpoint is redone, not trusted
            continue
        if "point_id" in part.columns:
            parts.append(part[part["point_id"].isin(wanted)])
    if not parts:
        return None
    done = pd.concat(parts, ignore_index=True)
    return done.drop_duplicates("point_id", keep="first")


# ------------------------------------------------------------------------------------------
# clients
# ------------------------------------------------------------------------------------------
def check_scheduler_address(address: str, option: str = "--scheduler") -> str:
    """Refuse, naming ``option``, a Dask scheduler address that no client could connect to.

    Accepted: ``[tcp://|tls://|ws://|wss://]host:port``, or another scheme Dask registers
    (``inproc://``, ``ucx://``). Raises :class:`~scraperflow.errors.InputError`.
    """
    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port
    from distributed.comm.registry import backends

    text = str(address).strip()
    try:
        scheme, loc = parse_address(text)
        if scheme not in backends:
            raise ValueError(f"unknown scheme {scheme!r} (known: {', '.join(sorted(backends))})")
        if scheme in ("tcp", "tls", "ws", "wss"):
            host, port = parse_host_port(loc)
            if not host or any(c.isspace() for c in host) or not (0 < int(port) < 65536):
                raise ValueError("needs a host name and a port 1-65535")
    except (ValueError, TypeError) as err:
        raise InputError(f"{option}: {address!r} is not a Dask scheduler address (tcp://host:port): {err}") from None
    return text


@contextmanager
def open_client(scheduler: str | None = None, n_workers: int | None = None, *,
                option: str = "--scheduler") -> Iterator[object]:
    """A Dask client: ``Client(scheduler)`` for an address, else a process ``LocalCluster``.

    The local cluster has ``n_workers`` single-threaded worker processes (default: the
    machine's cores), no dashboard, and its scheduler's HTTP endpoint on a free loopback port
    (so it never collides with another user's cluster on 8787). A malformed address or one
    that cannot be reached is an :class:`~scraperflow.errors.InputError` naming ``option``.
    """
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        scheduler = check_scheduler_address(scheduler, option)

    # The workers' statistical profiler samples every thread each 10 ms: it slowed the
    # Python-heavy per-scenario evaluation by about 1.6x here, and a sweep never reads it.
    with dask.config.set({"distributed.worker.daemon": False, "logging.distributed": "error",
                          "distributed.worker.profile.enabled": False}):
        if scheduler:
            try:
                client = Client(scheduler, timeout="20s")
            except (OSError, TimeoutError, ValueError) as err:
                raise InputError(f"{option}: cannot connect to {scheduler}: {err}") from None
            try:
                yield client
            finally:
                client.close()
            return
        n = n_workers or os.cpu_count() or 1
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                          scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"}, silence_logs=50) as cluster, \
                Client(cluster) as client:
            yield client


def n_workers_of(client) -> int:
    """Number of workers the scheduler knows [-]."""
    return max(1, len(client.scheduler_info().get("workers", {})))


def _warm(optimize: bool) -> bool:
    """Import the model on a worker once, before the first task (all workers at the same time)."""
    import scraperflow.model  # noqa: F401

    if optimize:
        import scraperflow.optimize.run  # noqa: F401
    return True


# ------------------------------------------------------------------------------------------
# the driver
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SweepResult:
    """What a sweep produced.

    Attributes
    ----------
    frame : pandas.DataFrame
        One row per design point, in design order.
    results_path : pathlib.Path
    files : list of pathlib.Path
        Every file written (results, run JSON, figures, sensitivity table).
    n_points, n_restored, n_tasks, batch_size, n_errors : int
        Design points; points taken from checkpoints; tasks run; points per task; points
        the model refused [-].
    elapsed_s : float
        Wall time of the evaluation (without figures) [s].
    sensitivity : object or None
        :class:`~scraperflow.sweep.sensitivity.SobolTable` for a Saltelli design.
    """

    frame: pd.DataFrame
    results_path: Path
    files: list[Path]
    n_points: int
    n_restored: int
    n_tasks: int
    batch_size: int
    n_errors: int
    elapsed_s: float
    sensitivity: object | None = None
    scheduler: str = "serial"
    in_process: bool = False


def is_small_sweep(spec: SweepSpec) -> bool:
    """True when a pass sweep with the automatic batch size is estimated below ``SMALL_SWEEP_S``.

    Such a sweep runs in the calling process even when a client is given; the CLI then does
    not start a local cluster at all.
    """
    if spec.run.kind is RunKind.OPTIMIZE or spec.execution.batch_size:
        return False
    from scraperflow.sweep.design import design_values

    values = design_values(spec)
    cols = [j for j, k in enumerate(spec.parameters) if k not in SPEED_KEYS]
    n_scen = len(np.unique(values[:, cols], axis=0)) if cols else 1
    return estimated_pass_work_s(len(values), n_scen) < SMALL_SWEEP_S


def evaluate_design(spec: SweepSpec, base, out_dir: Path, *, client=None, batch_size: int | None = None,
                    on_progress: ProgressHook | None = None) -> tuple[pd.DataFrame, dict]:
    """Evaluate every design point not yet done, checkpointing each batch; return the full table.

    Parameters
    ----------
    spec : SweepSpec
    base : Scenario
        Base scenario (profile applied).
    out_dir : pathlib.Path
        Holds the checkpoints and any earlier results.
    client : distributed.Client, optional
        Run the batches as Dask tasks; ``None`` runs them here, one after the other.
    batch_size : int, optional
        Points per task; default ``spec.execution.batch_size`` or :func:`auto_batch_size`. With
        the automatic size, a pass sweep estimated below ``SMALL_SWEEP_S`` runs here even when
        a client is given (``stats["in_process"]``): it cannot pay for one Dask round. The
        rows of a run do not depend on the client or on the number of workers; a different
        batch size can change them at the level of 1e-16 relative (vectorised sums).
    on_progress : callable, optional
        ``on_progress(points_done, points_total)`` after each batch.

    Returns
    -------
    (pandas.DataFrame, dict)
        The table in design order, and run statistics (n_restored, n_tasks, batch_size, elapsed_s).
    """
    t0 = time.perf_counter()
    base_dump = base.model_dump()
    design = design_frame(spec, base.model_dump(mode="json"))
    wanted = set(design["point_id"])
    scenario_keys = [k for k in spec.parameters if k not in SPEED_KEYS]
    n_scenarios = len(design.drop_duplicates(scenario_keys)) if scenario_keys else 1
    optimize = spec.run.kind is RunKind.OPTIMIZE
    size = batch_size or spec.execution.batch_size or auto_batch_size(len(design), n_scenarios, optimize=optimize)
    in_process = (client is not None and not (batch_size or spec.execution.batch_size) and not optimize
                  and estimated_pass_work_s(len(design), n_scenarios) < SMALL_SWEEP_S)
    if in_process:  # too small to pay for one Dask round: same batches, same rows, here
        client = None
    all_batches = make_batches(design, spec, base_dump, size)
    done = read_done(out_dir, wanted)
    done_ids = set() if done is None else set(done["point_id"])
    batches = [b for b in all_batches if not done_ids.issuperset(b.point_ids)]
    kept = wanted - {i for b in batches for i in b.point_ids}  # points of whole batches already done
    done = None if done is None else done[done["point_id"].isin(kept)]
    n_restored = 0 if done is None else len(done)
    ckpt = out_dir / CHECKPOINT_DIR
    parts = [] if done is None else [done]
    total, count = len(design), n_restored
    if on_progress:
        on_progress(count, total)

    def _keep(batch: Batch, frame: pd.DataFrame) -> None:
        nonlocal count
        write_parquet(ckpt / f"batch-{batch.key}.parquet", frame)
        parts.append(frame)
        count += len(frame)
        if on_progress:
            on_progress(count, total)

    if client is None:
        for batch in batches:
            _keep(batch, run_batch(batch))
    elif batches:
        from distributed import as_completed

        client.run(_warm, spec.run.kind is RunKind.OPTIMIZE)
        futures = dict(zip(client.map(run_batch, batches, key=[b.key for b in batches]), batches))
        for future, frame in as_completed(list(futures), with_results=True):
            _keep(futures[future], frame)
    frame = pd.concat(parts, ignore_index=True) if parts else design.iloc[:0]
    frame = frame.drop_duplicates("point_id", keep="first").sort_values("point_index", kind="stable")
    frame = frame.reset_index(drop=True)
    if len(frame) != total or set(frame["point_id"]) != wanted:
        raise ScraperflowError(f"sweep incomplete: {len(frame)} of {total} points")
    stats = {"n_restored": n_restored, "n_tasks": len(batches), "batch_size": size,
             "elapsed_s": time.perf_counter() - t0, "in_process": in_process}
    return frame, stats


def run_sweep(spec: SweepSpec, base, out_dir: str | Path, *, client=None, batch_size: int | None = None,
              on_progress: ProgressHook | None = None, figures: bool = True, spec_source: str = "",
              scheduler: str = "serial") -> SweepResult:
    """Run a sweep end to end: evaluate (restartable), write ``results.parquet``, figures, sensitivity.

    Returns
    -------
    SweepResult

    Raises
    ------
    InputError
        Unwritable output folder.
    """
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"--out: cannot write to {out_dir}: {err}") from None
    frame, stats = evaluate_design(spec, base, out_dir, client=client, batch_size=batch_size,
                                   on_progress=on_progress)
    meta = {"spec": spec.model_dump(mode="json"), "spec_source": spec_source,
            "base_scenario": base.model_dump(mode="json")}
    results_path = write_parquet(out_dir / RESULTS_FILE, frame, meta)
    shutil.rmtree(out_dir / CHECKPOINT_DIR, ignore_errors=True)
    files = [results_path]
    sens = None
    keys, outputs = list(spec.parameters), list(spec.outputs.keep)
    if spec.design.kind is DesignKind.SALTELLI:
        from scraperflow.sweep.sensitivity import sobol_from_frame

        sens = sobol_from_frame(frame, spec)
        files += sens.write(out_dir, figures=figures)
    if figures:
        from scraperflow.sweep.figures import parallel_coordinates, response_grid

        ok = frame[frame["status"] == "ok"]
        if len(ok):
            files.append(response_grid(ok, keys, outputs, out_dir / "fig_responses.png", title=spec.name))
            files.append(parallel_coordinates(ok, keys + outputs, outputs[0], out_dir / "fig_parallel.png",
                                              title=spec.name))
    n_err = int((frame["status"] != "ok").sum())
    summary = {"name": spec.name, "spec_source": spec_source, "scheduler": scheduler, "points": len(frame),
               "errors": n_err, **stats, "files": [f.name for f in files], "spec": spec.model_dump(mode="json")}
    files.append(write_json(out_dir / "sweep_run.json", summary))
    return SweepResult(frame=frame, results_path=results_path, files=files, n_points=len(frame),
                       n_restored=stats["n_restored"], n_tasks=stats["n_tasks"], batch_size=stats["batch_size"],
                       n_errors=n_err, elapsed_s=stats["elapsed_s"], sensitivity=sens,
                       scheduler="in this process (too small to pay for a cluster)" if stats["in_process"] else scheduler,
                       in_process=stats["in_process"])
