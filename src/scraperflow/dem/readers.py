"""Readers of LIGGGHTS outputs (numpy): the sensor file and the particle dumps.

* Sensor file: the ``fix ave/time`` output written by :mod:`scraperflow.dem.deck` — two ``#``
  header lines, the second naming the columns (``TimeStep v_t v_m_trough ...``). Columns are
  mapped to canonical names by their header names, never by position.
* Particle dumps: LAMMPS text ``dump custom`` files (one or several frames per file) with at
  least ``x y z vx mass`` (``radius``, ``id``, ``type`` optional).

Derived series: coal on the trough over time, mass per metre along the trough at chosen times
(mass-weighted histogram of x), mass in each sensor window over time, discharged mass, mass
balance against the inserted mass and the mass-weighted coal speed.
"""

from __future__ import annotations

import dataclasses
import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from scraperflow.dem.deck import DemCase
from scraperflow.dem.script import DUMP_PATTERN, FALLING_SPEED_M_PER_S, SENSOR_FILE
from scraperflow.errors import DemError

MANIFEST_FILE = "manifest.json"


class DemOutputError(DemError):
    """A DEM output file that is missing, truncated or lacks a required column."""


# --------------------------------------------------------------------------------------------
# sensor file
# --------------------------------------------------------------------------------------------
#: Columns the reader needs, with the canonical attribute each one maps to.
SENSOR_REQUIRED = {
    "v_t": "t_s",
    "v_m_trough": "on_trough_kg",
    "v_m_bed": "bed_kg",
    "v_m_out": "discharged_kg",
    "v_m_ins": "inserted_kg",
}


@dataclass(frozen=True)
class SensorSeries:
    """The sensor file as arrays (one row per output time).

    Attributes
    ----------
    t_s : ndarray
        Output times [s].
    on_trough_kg : ndarray
        Coal inside the trough footprint 0 ≤ x ≤ L, any height [kg] (for the mass balance).
    bed_kg : ndarray
        Coal on the conveyor: trough footprint below the insertion box [kg] (coal still
        falling from the source excluded; compared with the 1-D model).
    discharged_kg, inserted_kg : ndarray
        Cumulative mass through the head outlet and inserted by the source [kg].
    window_kg : ndarray, shape (n_times, n_windows)
        Coal on the bed in each sensor window [kg].
    momentum_kg_m_per_s : ndarray or None
        Σ m·v_x over the bed [kg m/s] (None if the column is absent).
    in_box_kg : ndarray or None
        All coal in the simulation box [kg] (None if absent).
    passage_kg : ndarray, shape (n_times, n_planes)
        Cumulative mass through each passage plane N(t) [kg] (``fix massflow/mesh ... count once``
        without ``delete_atoms``, at :meth:`DemCase.passage_planes_m`); no columns in case folders
        written before the planes existed.
    """

    t_s: np.ndarray
    on_trough_kg: np.ndarray
    bed_kg: np.ndarray
    discharged_kg: np.ndarray
    inserted_kg: np.ndarray
    window_kg: np.ndarray
    momentum_kg_m_per_s: np.ndarray | None = None
    in_box_kg: np.ndarray | None = None
    passage_kg: np.ndarray | None = None

    def mean_speed_m_per_s(self) -> np.ndarray:
        """Mass-weighted coal speed on the bed, Σ m v_x / Σ m [m/s] (NaN where empty)."""
        if self.momentum_kg_m_per_s is None:
            raise DemOutputError("the sensor file has no v_p_bed column (momentum)")
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.bed_kg > 0, self.momentum_kg_m_per_s / self.bed_kg, np.nan)


def read_sensor_file(path: str | Path, n_windows: int | None = None) -> SensorSeries:
    """Read a ``fix ave/time`` sensor file.

    Parameters
    ----------
    path : path
        The file (``post/sensors.txt`` of a case).
    n_windows : int, optional
        Expected number of window columns ``v_m_w1 ..``; checked when given.

    Raises
    ------
    DemOutputError
        Missing file, no header, a missing required column, ragged or non-numeric rows.
    """
    path = Path(path)
    if not path.is_file():
        raise DemOutputError(f"sensor file not found: {path}")
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    header = next((ln for ln in lines if ln.startswith("#") and "v_t" in ln.split()), None)
    if header is None:
        raise DemOutputError(f"{path}: no column header line ('# TimeStep v_t ...') found")
    names = header.lstrip("#").split()
    missing = [c for c in SENSOR_REQUIRED if c not in names]
    if missing:
        raise DemOutputError(f"{path}: missing column(s) {', '.join(missing)}; header has {' '.join(names)}")
    windows = sorted((c for c in names if re.fullmatch(r"v_m_w\d+", c)), key=lambda c: int(c[5:]))
    planes = sorted((c for c in names if re.fullmatch(r"v_n_p\d+", c)), key=lambda c: int(c[5:]))
    if n_windows is not None and len(windows) != n_windows:
        raise DemOutputError(f"{path}: expected {n_windows} sensor window columns, found {len(windows)}")
    rows = [ln.split() for ln in lines if ln.strip() and not ln.startswith("#")]
    if not rows:
        raise DemOutputError(f"{path}: no data rows")
    bad = [i for i, r in enumerate(rows) if len(r) != len(names)]
    if bad:
        raise DemOutputError(
            f"{path}: data row {bad[0] + 1} has {len(rows[bad[0]])} values, the header names {len(names)} "
            "(truncated or edited file?)")
    try:
        data = np.array(rows, dtype=float)
    except ValueError as err:
        raise DemOutputError(f"{path}: non-numeric value ({err})") from None
    col = {n: data[:, i] for i, n in enumerate(names)}
    # a run that restarts output at a segment boundary may repeat a row: keep the last one per time
    t = col["v_t"]
    keep = np.r_[np.diff(t) > 1e-9, True] if len(t) > 1 else np.array([True])
    if np.any(np.diff(t[keep]) <= 0):
        raise DemOutputError(f"{path}: output times are not increasing")
    pick = lambda k: col[k][keep] if k in col else None  # noqa: E731
    return SensorSeries(
        t_s=pick("v_t"),
        on_trough_kg=pick("v_m_trough"),
        bed_kg=pick("v_m_bed"),
        discharged_kg=pick("v_m_out"),
        inserted_kg=pick("v_m_ins"),
        window_kg=np.column_stack([col[w][keep] for w in windows]) if windows else np.zeros((keep.sum(), 0)),
        momentum_kg_m_per_s=pick("v_p_bed"),
        in_box_kg=pick("v_m_all"),
        passage_kg=np.column_stack([col[p][keep] for p in planes]) if planes else np.zeros((keep.sum(), 0)),
    )


# --------------------------------------------------------------------------------------------
# particle dumps
# --------------------------------------------------------------------------------------------
DUMP_REQUIRED = ("x", "y", "z", "vx", "mass")


@dataclass(frozen=True)
class DumpFrame:
    """One particle snapshot.

    Attributes
    ----------
    step : int
        Time step number.
    columns : dict of str -> ndarray
        Per-particle columns by their dump names (``x`` [m], ``vx`` [m/s], ``mass`` [kg] ...).
    """

    step: int
    columns: dict

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    @property
    def n_atoms(self) -> int:
        """Number of particles in the frame."""
        return len(self.columns["x"])


def _parse_dump_text(text: str, source: str) -> list[DumpFrame]:
    lines = text.splitlines()
    frames: list[DumpFrame] = []
    i, n_lines = 0, len(lines)
    while i < n_lines:
        if not lines[i].strip():
            i += 1
            continue
        where = f"{source}, line {i + 1}"
        if lines[i].strip() != "ITEM: TIMESTEP":
            raise DemOutputError(f"{where}: expected 'ITEM: TIMESTEP', got {lines[i][:40]!r}")
        try:
            step = int(lines[i + 1])
            if lines[i + 2].strip() != "ITEM: NUMBER OF ATOMS":
                raise DemOutputError(f"{where}: malformed frame header")
            n = int(lines[i + 3])
            if not lines[i + 4].startswith("ITEM: BOX BOUNDS"):
                raise DemOutputError(f"{where}: malformed frame header (no BOX BOUNDS)")
            atoms = lines[i + 8]
        except (IndexError, ValueError):
            raise DemOutputError(f"{where}: truncated frame header") from None
        if not atoms.startswith("ITEM: ATOMS"):
            raise DemOutputError(f"{where}: expected 'ITEM: ATOMS ...' header")
        names = atoms.split()[2:]
        missing = [c for c in DUMP_REQUIRED if c not in names]
        if missing:
            raise DemOutputError(f"{where}: dump lacks column(s) {', '.join(missing)} (has {' '.join(names)})")
        body = lines[i + 9:i + 9 + n]
        if len(body) < n:
            raise DemOutputError(f"{source}: truncated dump at step {step}: {len(body)} of {n} particle rows")
        try:
            vals = np.array(" ".join(body).split(), dtype=float)
        except ValueError as err:
            raise DemOutputError(f"{source}: step {step}: non-numeric value ({err})") from None
        if vals.size != n * len(names):
            raise DemOutputError(
                f"{source}: truncated dump at step {step}: {vals.size} values for {n} rows × {len(names)} columns")
        arr = vals.reshape(n, len(names)) if n else np.zeros((0, len(names)))
        frames.append(DumpFrame(step, {c: arr[:, k] for k, c in enumerate(names)}))
        i += 9 + n
    return frames


def read_dump(path: str | Path) -> list[DumpFrame]:
    """Read a LAMMPS text ``dump custom`` file (one or more frames).

    Raises
    ------
    DemOutputError
        Missing file, malformed header, a missing required column (x y z vx mass) or a
        truncated frame (fewer particle rows or values than announced).
    """
    path = Path(path)
    if not path.is_file():
        raise DemOutputError(f"dump file not found: {path}")
    return _parse_dump_text(path.read_text(encoding="utf-8", errors="replace"), str(path))


def read_dumps(paths, on_file=None) -> list[DumpFrame]:
    """Read several dump files; frames sorted by step, duplicates (same step) dropped.

    ``on_file(k, n)``, if given, is called after the k-th of n files (progress).
    """
    frames: dict[int, DumpFrame] = {}
    paths = list(paths)
    for k, p in enumerate(paths):
        for f in read_dump(p):
            frames[f.step] = f
        if on_file is not None:
            on_file(k + 1, len(paths))
    return [frames[k] for k in sorted(frames)]


def on_trough(frame: DumpFrame, length_m: float, pan_width_m: float) -> np.ndarray:
    """Boolean mask of the particles inside the trough footprint 0 ≤ x ≤ L, |y| ≤ b_p/2."""
    x, y = frame["x"], frame["y"]
    return (x >= 0) & (x <= length_m) & (np.abs(y) <= 0.5 * pan_width_m + 1e-9)


def on_conveyor(frame: DumpFrame, case: DemCase) -> np.ndarray:
    """Boolean mask of the coal on the conveyor, the one definition of the protocol (docs/dem.md).

    Inside the trough footprint (0 ≤ x ≤ L, |y| ≤ b_p/2), below the insertion box
    (z ≤ ``source_bottom_m``: the bed, in contact range of the pan) and not falling
    (v_z ≥ −``FALLING_SPEED_M_PER_S``; dumps without ``vz`` skip that test). The deck's sensor
    columns use the same test (``variable conv`` of :mod:`scraperflow.dem.script`).
    """
    mask = on_trough(frame, case.length_m, case.pan_width_m) & (frame["z"] <= case.source_bottom_m)
    if "vz" in frame.columns:
        mask &= frame["vz"] >= -FALLING_SPEED_M_PER_S
    return mask


def mass_per_metre(frame: DumpFrame, edges_m: np.ndarray, pan_width_m: float,
                   mask: np.ndarray | None = None) -> np.ndarray:
    """Linear load M [kg/m] in the bins ``edges_m``: mass-weighted histogram of x / bin width.

    ``mask`` selects the particles (default: |y| ≤ b_p/2); :meth:`DemRun.profiles_kg_per_m`
    passes :func:`on_conveyor`.
    """
    edges_m = np.asarray(edges_m, float)
    if mask is None:
        mask = np.abs(frame["y"]) <= 0.5 * pan_width_m + 1e-9
    h, _ = np.histogram(frame["x"][mask], bins=edges_m, weights=frame["mass"][mask])
    return h / np.diff(edges_m)


def coal_speed_m_per_s(frame: DumpFrame, x_range_m: tuple[float, float], pan_width_m: float,
                       z_max_m: float | None = None) -> float:
    """Mass-weighted mean x-velocity Σ m v_x / Σ m of the coal with x in ``x_range_m`` [m/s].

    ``z_max_m`` excludes particles still falling from the source (NaN if no particle qualifies).
    """
    x = frame["x"]
    mask = (x >= x_range_m[0]) & (x <= x_range_m[1]) & (np.abs(frame["y"]) <= 0.5 * pan_width_m + 1e-9)
    if z_max_m is not None:
        mask &= frame["z"] <= z_max_m
    m = frame["mass"][mask]
    return float(np.sum(m * frame["vx"][mask]) / np.sum(m)) if m.size and np.sum(m) > 0 else float("nan")


# --------------------------------------------------------------------------------------------
# a whole case folder
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class MassBalance:
    """Mass balance of a run at its last output [kg]; ``error`` relative to the inserted mass.

    ``error = |inserted − on_trough − discharged| / inserted`` counts coal that left the trough
    any other way (spilled over a wall or lost from the box); ``feed_error`` compares the
    inserted mass with the target Q·t (top-up accuracy).
    """

    target_kg: float
    inserted_kg: float
    on_trough_kg: float
    discharged_kg: float
    error: float
    feed_error: float


@dataclass(frozen=True)
class DemRun:
    """A finished case folder read back: its inputs, sensor series and dump frames."""

    folder: Path
    case: DemCase
    timestep_s: float
    sensors: SensorSeries
    frames: list[DumpFrame]
    manifest: dict

    @property
    def frame_times_s(self) -> np.ndarray:
        """Times of the dump frames [s]."""
        return np.array([f.step * self.timestep_s for f in self.frames])

    def frame_at(self, t_s: float) -> DumpFrame:
        """The dump frame nearest to ``t_s`` (error if none within half a dump interval)."""
        times = self.frame_times_s
        if not len(times):
            raise DemOutputError(f"{self.folder}: no particle dumps")
        k = int(np.argmin(np.abs(times - t_s)))
        if abs(times[k] - t_s) > 0.5 * self.case.dump_interval_s + 1e-9:
            raise DemOutputError(f"{self.folder}: no dump near t = {t_s:g} s")
        return self.frames[k]

    def profiles_kg_per_m(self, times_s, edges_m) -> np.ndarray:
        """Coal on the conveyor per metre (n_times, n_bins) at the dump frames nearest ``times_s`` [kg/m]
        (:func:`on_conveyor`)."""
        c = self.case
        return np.array([mass_per_metre(f, edges_m, c.pan_width_m, on_conveyor(f, c))
                         for f in (self.frame_at(t) for t in times_s)])

    def mass_balance(self) -> MassBalance:
        """Mass balance at the last sensor output."""
        s, c = self.sensors, self.case
        t_end = float(s.t_s[-1])
        target = c.fed_mass_kg(t_end)
        ins, on, out = float(s.inserted_kg[-1]), float(s.on_trough_kg[-1]), float(s.discharged_kg[-1])
        return MassBalance(target, ins, on, out, abs(ins - on - out) / ins if ins > 0 else 0.0,
                           (ins - target) / target if target > 0 else 0.0)

    def downstream_speed_m_per_s(self, t_min_s: float = 0.0) -> np.ndarray:
        """Mass-weighted coal speed downstream of the loading zone in each dump frame [m/s].

        Uses the coal on the bed (below the insertion box) between 1 m past the loading zone and 1 m
        before the outlet (NaN where empty or before ``t_min_s``).
        """
        c, out = self.case, []
        for t, f in zip(self.frame_times_s, self.frames):
            xs = float(c.source_centre_m(t))
            rng = (xs + 0.5 * c.source_width_m + 1.0, c.length_m - 1.0)
            out.append(coal_speed_m_per_s(f, rng, c.pan_width_m, c.source_bottom_m)
                       if t >= t_min_s and rng[1] > rng[0] else np.nan)
        return np.array(out)


def _found(folder: Path) -> str:
    """What a folder without a manifest does hold (engine outputs, dumps), for the refusal."""
    sensors = folder / SENSOR_FILE
    n_dumps = len(list(folder.glob(DUMP_PATTERN)))
    have = ([str(SENSOR_FILE)] if sensors.is_file() else []) + ([f"{n_dumps} particle dump(s)"] if n_dumps else [])
    return f" (it holds {', '.join(have)})" if have else " (and no engine outputs: post/sensors.txt, post/dump.*.txt)"


def read_case(folder: str | Path, *, dumps: bool = True, on_dump=None) -> DemRun:
    """Read a case folder written by :func:`scraperflow.dem.runner.run_case`.

    Parameters
    ----------
    folder : path
        The case folder.
    dumps : bool
        Read the particle dumps (``post/dump.*.txt``).
    on_dump : callable, optional
        Progress hook ``on_dump(k, n)`` after the k-th of n dump files.

    Raises
    ------
    DemOutputError
        No manifest, an unreadable manifest, a run that did not complete, a sensor file that
        ends before the run does (truncated), or unreadable outputs.
    """
    folder = Path(folder)
    mpath = folder / MANIFEST_FILE
    if not mpath.is_file():
        raise DemOutputError(f"{folder}: no {MANIFEST_FILE}{_found(folder)}; the manifest holds the case inputs "
                             "(its 'case' block: geometry, speeds, feed, sensor windows) and 'timestep_s', which the "
                             "engine's outputs do not; every case folder of 'scraperflow dem run' (0.1 and later) "
                             "has one")
    try:
        manifest = json.loads(mpath.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError, OSError) as err:
        raise DemOutputError(f"{mpath}: unreadable manifest ({err})") from None
    if not isinstance(manifest, dict):
        raise DemOutputError(f"{mpath}: unreadable manifest (not a JSON object)")
    missing = [k for k in ("case", "timestep_s") if k not in manifest]
    if missing:
        raise DemOutputError(f"{mpath}: the manifest has no {' and no '.join(repr(k) for k in missing)}")
    if isinstance(manifest["case"], dict):  # every case key has a default: a key added after 0.1 reads as off
        known = {f.name for f in dataclasses.fields(DemCase)}
        extra = [k for k in manifest["case"] if k not in known]
        if extra:
            raise DemOutputError(f"{mpath}: the manifest's case block has keys this version does not know: "
                                 f"{', '.join(extra)}")
    try:
        case = DemCase.from_dict(manifest["case"])
        dt = float(manifest["timestep_s"])
    except (KeyError, TypeError, ValueError) as err:
        raise DemOutputError(f"{mpath}: unreadable manifest ({err})") from None
    if manifest.get("status") != "completed":
        raise DemOutputError(f"{folder}: the run did not complete (status {manifest.get('status')!r}"
                             + (f": {manifest['error']}" if manifest.get("error") else "") + ")")
    sensors = read_sensor_file(folder / SENSOR_FILE, n_windows=len(case.sensor_windows_m))
    t_end = float(sensors.t_s[-1])
    if t_end < case.duration_s - case.sensor_interval_s - 1e-9:
        raise DemOutputError(f"{folder / SENSOR_FILE}: the last output is at t = {t_end:g} s, but the run lasted "
                             f"{case.duration_s:g} s (truncated file?)")
    frames = read_dumps(sorted(folder.glob(DUMP_PATTERN)), on_file=on_dump) if dumps else []
    return DemRun(folder, case, dt, sensors, frames, manifest)
