"""Checkpoint and resume of the ARSBX optimisation loop.

A checkpoint holds everything the loop needs to go on exactly where it stopped: the
population arrays, the rotation basis, the operator probability ps and its trace, the
evaluation count, the state of the random generator, and the per-generation (f, cv)
snapshots the hypervolume history is computed from. It is written atomically (one ``.npz``
renamed into place) at a generation boundary, so a run killed at any moment leaves either
the previous checkpoint or the new one. A resumed run draws the same random numbers as the
uninterrupted run and gives a byte-identical front.

A checkpoint records a fingerprint of the run (scenario, algorithm, N, G, seed) and the run's
settings themselves (the scenario as run, the algorithm, and what the command line knew: the
profile and the scenario source), so ``optimize --resume FILE`` takes them from the file.
Resuming with a setting that differs is refused naming the setting and both values.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import astuple, dataclass
from pathlib import Path

import numpy as np

from scraperflow import __version__
from scraperflow.errors import InputError
from scraperflow.io import atomic_path
from scraperflow.optimize.algorithm import ArsbxEngine, GenerationRecord, _State

#: Format of the checkpoint file.
CHECKPOINT_VERSION = 1
_ARRAYS = ("x", "f", "cv", "tags", "front_no", "crowding", "basis", "centre")


class CheckpointError(InputError):
    """A checkpoint that cannot be read, or belongs to another run."""


@dataclass(frozen=True)
class CheckpointPlan:
    """Where and how often to checkpoint.

    Attributes
    ----------
    path : Path
        The checkpoint file (``.npz``).
    every : int
        Write after every ``every``-th generation (and after the last) [-].
    settings : dict, optional
        What the command line knew beyond the scenario (``profile``, ``scenario_source``), stored
        in the file for ``--resume``.
    run : dict, optional
        :func:`run_document` of the run (set by :func:`~scraperflow.optimize.run.optimize_speeds`).
    """

    path: Path
    every: int = 10
    settings: dict | None = None
    run: dict | None = None

    def __post_init__(self):
        if self.every < 1:
            raise InputError(f"--checkpoint-every [-] must be >= 1, got {self.every}")


def run_document(scenario, algorithm: str) -> dict:
    """What makes a run, as JSON: the scenario (with N, G, seed) and the algorithm."""
    return {"scenario": scenario.model_dump(mode="json"), "algorithm": str(algorithm)}


def run_fingerprint(scenario, algorithm: str) -> str:
    """SHA-256 of what makes a run: the scenario (with N, G, seed) and the algorithm."""
    text = json.dumps(run_document(scenario, algorithm), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _flat(doc, prefix: str = "") -> dict:
    if isinstance(doc, dict):
        out = {}
        for k, v in doc.items():
            out.update(_flat(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: doc}


def run_differences(here: dict, stored: dict) -> list[tuple[str, object, object]]:
    """(dotted setting, value here, value in the checkpoint) of every setting that differs between two runs."""
    a, b = _flat(here), _flat(stored)
    return [(k.removeprefix("scenario."), a.get(k), b.get(k)) for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]


def describe_differences(diffs, names: dict | None = None, limit: int = 4) -> str:
    """``"--seed 5 here, 4 in the checkpoint; ..."`` (options named as typed where ``names`` maps them)."""
    parts = [f"{(names or {}).get(k, k)} {here!r} here, {stored!r} in the checkpoint" for k, here, stored in diffs[:limit]]
    more = f"; and {len(diffs) - limit} more" if len(diffs) > limit else ""
    return "; ".join(parts) + more


def write_checkpoint(plan: CheckpointPlan, engine: ArsbxEngine, snapshots: list, fingerprint: str) -> Path:
    """Write the engine's state at a generation boundary, atomically."""
    s = engine._s
    if s is None or engine._pending is not None:
        raise RuntimeError("checkpoints are taken between generations only")
    meta = {
        "kind": "scraperflow-optimize-checkpoint", "checkpoint_version": CHECKPOINT_VERSION,
        "package_version": __version__, "fingerprint": fingerprint, "evaluations": engine.evaluations,
        "ps": float(s.ps), "records": [list(astuple(r)) for r in s.records],
        "rng": engine.rng.bit_generator.state, "generations_done": len(snapshots) - 1,
        "run": plan.run, "settings": plan.settings,
    }
    arrays = {name: getattr(s, name) for name in _ARRAYS}
    arrays["last_index"] = engine.last_index
    arrays["snapshots_f"] = np.stack([f for f, _ in snapshots])
    arrays["snapshots_cv"] = np.stack([cv for _, cv in snapshots])
    plan.path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(plan.path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, meta=np.array(json.dumps(meta)), **arrays)
    return plan.path


def read_meta(path: Path) -> tuple[dict, dict]:
    """Meta data and arrays of a checkpoint file, of any run (:class:`CheckpointError` if it is not one)."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"--resume: no checkpoint file at {path}")
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            arrays = {k: z[k] for k in z.files if k != "meta"}
    except (OSError, ValueError, KeyError) as err:
        raise CheckpointError(f"--resume: {path} is not a scraperflow checkpoint ({err})") from None
    if meta.get("kind") != "scraperflow-optimize-checkpoint" or meta.get("checkpoint_version") != CHECKPOINT_VERSION:
        raise CheckpointError(f"--resume: {path} is not a scraperflow optimize checkpoint of version {CHECKPOINT_VERSION}")
    return meta, arrays


def read_checkpoint(path: Path, fingerprint: str, run: dict | None = None) -> tuple[dict, dict]:
    """Meta data and arrays of a checkpoint of this run.

    ``run`` (:func:`run_document` of this run) lets the refusal of another run's checkpoint name
    the settings that differ, with both values.

    Raises
    ------
    CheckpointError
        If the file is missing, unreadable, of another format, or of another run.
    """
    meta, arrays = read_meta(path)
    if meta["fingerprint"] != fingerprint:
        stored = meta.get("run")
        if run is not None and isinstance(stored, dict):
            diffs = run_differences(run, stored)
            raise CheckpointError(f"--resume: {path} belongs to another run: {describe_differences(diffs)}")
        raise CheckpointError(
            f"--resume: {path} belongs to another run (scenario, algorithm, --pop, --gens or --seed differ); "
            "resume with the settings it was written with")
    return meta, arrays


def stored_run(path: Path):
    """(scenario, algorithm, settings) a checkpoint was written with, for ``--resume FILE`` alone.

    Raises
    ------
    CheckpointError
        Not a checkpoint, or one written before checkpoints recorded their settings (then the
        settings must be typed again, as they were).
    """
    from scraperflow.scenario import scenario_from_dict

    meta, _ = read_meta(path)
    run = meta.get("run")
    if not isinstance(run, dict) or not isinstance(run.get("scenario"), dict):
        raise CheckpointError(f"--resume: {path} was written by scraperflow {meta.get('package_version', '?')}, "
                              "which did not record the run's settings in it; type the scenario, --profile, "
                              "--algorithm, --pop, --gens and --seed it was written with")
    return scenario_from_dict(run["scenario"]), str(run.get("algorithm")), dict(meta.get("settings") or {})


def restore(engine: ArsbxEngine, meta: dict, arrays: dict) -> list:
    """Put a fresh engine into the checkpointed state; returns the (f, cv) snapshots so far."""
    records = [GenerationRecord(*r) for r in meta["records"]]
    engine._s = _State(**{name: np.array(arrays[name]) for name in _ARRAYS}, ps=float(meta["ps"]), records=records)
    engine.evaluations = int(meta["evaluations"])
    engine.last_index = np.array(arrays["last_index"])
    engine._pending = None
    engine.rng.bit_generator.state = meta["rng"]
    return [(np.array(f), np.array(cv)) for f, cv in zip(arrays["snapshots_f"], arrays["snapshots_cv"])]
