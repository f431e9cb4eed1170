"""Reader of measured drive logs (CSV or Parquet, unit-suffixed columns; docs/calibration.md).

Maps the file's columns once to a :class:`MeasuredLog` in SI. Irregular sampling is kept as
it is, rows with a missing time, position or power are dropped, and a gap in time longer than
the gap limit splits the log into segments. Anything unusable raises :class:`LogError`
naming the column and its unit (the CLI exits with code 2).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from scraperflow.errors import InputError

#: unit of every column the reader knows
UNITS = {"time_s": "s", "shearer_position_m": "m", "chain_speed_m_per_min": "m/min",
         "haulage_speed_m_per_min": "m/min", "power_kw": "kW", "delivered_t_per_h": "t/h"}
_DRIVE = re.compile(r"^power_(?P<drive>[a-z0-9_]+)_kw$")
#: fewest usable rows a fit is attempted on
MIN_ROWS = 20
#: the largest magnitude a logged value may have, per unit: far beyond any longwall (drives of a few
#: MW, faces of a few km, shifts of hours), and small enough that sums of squares stay finite
PLAUSIBLE_MAX = {"s": 1e9, "m": 1e6, "m/min": 1e4, "kW": 1e6, "t/h": 1e6}


class LogError(InputError):
    """A measured log that cannot be used: the message names the column and its unit."""

    def __init__(self, column: str, message: str):
        unit = UNITS.get(column, "kW" if _DRIVE.match(column) else "-")
        self.column = column
        super().__init__(f"log column {column} [{unit}]: {message}")


@dataclass(frozen=True)
class MeasuredLog:
    """A drive log in SI, rows sorted by time (1-D arrays of equal length).

    Attributes
    ----------
    time_s : ndarray
        Sample times [s], strictly increasing.
    shearer_position_m : ndarray
        x_s [m].
    chain_speed_m_per_s : ndarray or None
        Logged v_j [m/s] (None: take the scenario's).
    haulage_speed_m_per_s : ndarray
        Logged |v_q|, or derived from the position by central differences [m/s].
    power_w : ndarray
        Total electrical input of all drives [W].
    drive_power_w : dict
        Per-drive columns [W] (empty when only ``power_kw`` is logged).
    delivered_kg_per_s : ndarray or None
        Belt-scale flow at the head [kg/s].
    segment : ndarray of int
        Segment index of each row (a new one after each gap).
    gap_limit_s : float
        Gaps longer than this split segments [s].
    dropped_rows : int
        Rows dropped for a missing time, position or power.
    source : str
        File name.
    """

    time_s: np.ndarray
    shearer_position_m: np.ndarray
    chain_speed_m_per_s: np.ndarray | None
    haulage_speed_m_per_s: np.ndarray
    power_w: np.ndarray
    drive_power_w: dict
    delivered_kg_per_s: np.ndarray | None
    segment: np.ndarray
    gap_limit_s: float
    dropped_rows: int
    source: str
    conversions: dict = field(default_factory=dict)

    @property
    def n_segments(self) -> int:
        """Number of gap-free segments."""
        return int(self.segment.max()) + 1 if self.segment.size else 0


def _read_table(path: Path) -> pd.DataFrame:
    if not path.is_file():
        raise InputError(f"log: file not found: {path}")
    suffix = path.suffix.lower()
    try:
        if suffix in (".parquet", ".pq"):
            return pd.read_parquet(path)
        return pd.read_csv(path, comment="#", skipinitialspace=True)
    except (ValueError, OSError, pd.errors.ParserError, ImportError) as err:
        raise InputError(f"log: cannot read {path.name}: {err}") from None


def _numeric(frame: pd.DataFrame, column: str) -> np.ndarray:
    raw = frame[column]
    if pd.api.types.is_numeric_dtype(raw) and not pd.api.types.is_bool_dtype(raw):
        return raw.to_numpy(dtype=float)
    vals = pd.to_numeric(raw, errors="coerce")
    blank = raw.astype(str).str.strip().str.lower().isin(("", "nan", "na"))
    bad = vals.isna() & raw.notna() & ~blank
    if bad.any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise LogError(column, f"non-numeric value {raw.iloc[i]!r} in data row {i + 1}")
    return vals.to_numpy(dtype=float)


def _check_plausible(column: str, values: np.ndarray) -> None:
    """Refuse a finite value beyond :data:`PLAUSIBLE_MAX` of its unit (a unit mix-up or a logger glitch)."""
    unit = UNITS.get(column, "kW")
    bound = PLAUSIBLE_MAX[unit]
    bad = np.flatnonzero(np.isfinite(values) & (np.abs(values) > bound))
    if bad.size:
        i = int(bad[0])
        raise LogError(column, f"{values[i]:g} in data row {i + 1} is beyond any plausible value "
                               f"(|value| ≤ {bound:g} {unit}); {bad.size} such row(s)")


_CURRENT = re.compile(r"^current_(?P<drive>[a-z0-9_]+)_a$")
_VOLTAGE = re.compile(r"^voltage(?:_(?P<drive>[a-z0-9_]+))?_v$")
_PF = re.compile(r"^power_factor(?:_(?P<drive>[a-z0-9_]+))?$")


def _implicit_tag_map(frame: pd.DataFrame):
    """A wide log with ISO timestamps, motor currents or a VFD frequency: the tag map its column names imply."""
    from scraperflow.calibrate.historian import Tag, TagMap

    cols = list(frame.columns)
    if not ("timestamp" in cols or "vfd_frequency_hz" in cols or any(_CURRENT.match(c) for c in cols)):
        return None
    tags = []
    if "shearer_position_m" in cols:
        tags.append(Tag("shearer_position_m", "shearer_position", "", "m"))
    if "vfd_frequency_hz" in cols:
        tags.append(Tag("vfd_frequency_hz", "chain_speed", "", "Hz"))
    elif "chain_speed_m_per_min" in cols:
        tags.append(Tag("chain_speed_m_per_min", "chain_speed", "", "m/min"))
    for c, q, u in (("haulage_speed_m_per_min", "haulage_speed", "m/min"), ("delivered_t_per_h", "delivered", "t/h")):
        if c in cols:
            tags.append(Tag(c, q, "", u))
    currents = [c for c in cols if _CURRENT.match(c)]
    if currents:
        tags += [Tag(c, "current", _CURRENT.match(c)["drive"], "A") for c in currents]
        tags += [Tag(c, "voltage", _VOLTAGE.match(c)["drive"] or "", "V") for c in cols if _VOLTAGE.match(c)]
        tags += [Tag(c, "power_factor", _PF.match(c)["drive"] or "", "-") for c in cols if _PF.match(c)]
    else:
        tags += [Tag(c, "power", _DRIVE.match(c)["drive"] if _DRIVE.match(c) else "", "kW") for c in cols
                 if c == "power_kw" or _DRIVE.match(c)]
    if not any(t.quantity == "shearer_position" for t in tags):
        raise LogError("shearer_position_m", f"missing column (columns found: {', '.join(cols)})")
    if not any(t.quantity in ("power", "current") for t in tags):
        raise LogError("power_kw", "missing column: give power_kw, power_<drive>_kw or current_<drive>_a")
    iso = "timestamp" in cols
    if not iso and "time_s" not in cols:
        raise LogError("time_s", f"missing column (or an ISO 8601 timestamp column; columns found: {', '.join(cols)})")
    return TagMap("wide", "timestamp" if iso else "time_s", "", "", "iso8601" if iso else "s", tuple(tags),
                  source="(the log's column names)")


def read_log(path: str | Path, *, gap_limit_s: float | None = None, tag_map=None, drive_train=None) -> MeasuredLog:
    """Read a drive log and check it.

    Parameters
    ----------
    path : str or Path
        CSV (``#`` comment lines allowed) or Parquet (``.parquet``).
    gap_limit_s : float, optional
        Gaps longer than this split segments [s]; default max(10 s, 10 × median step).
    tag_map : str, Path or TagMap, optional
        A historian export (long or wide) and the tag map naming its tags
        (:mod:`scraperflow.calibrate.historian`). Without one, a wide log with a ``timestamp``
        (ISO 8601), ``current_<drive>_a`` (with ``voltage[_<drive>]_v``, ``power_factor[_<drive>]``
        or the scenario's keys) or ``vfd_frequency_hz`` column is read through the tag map its
        column names imply.
    drive_train : DriveTrain, optional
        The scenario's drive train and supply (``scraperflow.adapter.drive_train``), for
        frequencies and currents.

    Raises
    ------
    LogError
        Missing column, non-numeric value, a value beyond :data:`PLAUSIBLE_MAX`, non-monotone
        time, too few rows, constant power.
    """
    from scraperflow.calibrate.historian import TagMap, load_tag_map, wide_frame
    from scraperflow.params import DriveTrain

    path = Path(path)
    frame = _read_table(path)
    frame.columns = [str(c).strip() for c in frame.columns]
    tm = load_tag_map(tag_map) if isinstance(tag_map, (str, Path)) else tag_map
    if tm is None:
        tm = _implicit_tag_map(frame)
    conversions = {}
    if tm is not None:
        assert isinstance(tm, TagMap)
        train = drive_train if drive_train is not None else DriveTrain(None, None, 0.0, None, None)
        frame, conversions = wide_frame(frame, tm, train)
    for col in ("time_s", "shearer_position_m"):
        if col not in frame.columns:
            raise LogError(col, f"missing column (columns found: {', '.join(frame.columns) or 'none'})")
    drives = sorted(c for c in frame.columns if _DRIVE.match(c))
    if "power_kw" not in frame.columns and not drives:
        raise LogError("power_kw", "missing column: give the total power_kw or one power_<drive>_kw per drive")
    t = _numeric(frame, "time_s")
    x = _numeric(frame, "shearer_position_m")
    drive_kw = {_DRIVE.match(c)["drive"]: _numeric(frame, c) for c in drives}
    if "power_kw" in frame.columns:
        p_kw = _numeric(frame, "power_kw")
    else:
        p_kw = np.sum(list(drive_kw.values()), axis=0)
    opt = {c: _numeric(frame, c) if c in frame.columns else None
           for c in ("chain_speed_m_per_min", "haulage_speed_m_per_min", "delivered_t_per_h")}
    columns = {"time_s": t, "shearer_position_m": x, **{c: drive_kw[_DRIVE.match(c)["drive"]] for c in drives},
               **({"power_kw": p_kw} if "power_kw" in frame.columns else {}),
               **{c: v for c, v in opt.items() if v is not None}}
    for col, values in columns.items():
        _check_plausible(col, values)
    keep = np.isfinite(t) & np.isfinite(x) & np.isfinite(p_kw)
    if opt["chain_speed_m_per_min"] is not None:
        keep &= np.isfinite(opt["chain_speed_m_per_min"])
    dropped = int(keep.size - keep.sum())
    t, x, p_kw = t[keep], x[keep], p_kw[keep]
    drive_kw = {k: v[keep] for k, v in drive_kw.items()}
    opt = {k: (v[keep] if v is not None else None) for k, v in opt.items()}
    if t.size < MIN_ROWS:
        col = "power_kw" if "power_kw" in frame.columns else drives[0]
        raise LogError(col, f"only {t.size} usable rows (rows with time, position and power); need ≥ {MIN_ROWS}")
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.flatnonzero(dt <= 0)[0])
        raise LogError("time_s", f"not strictly increasing: {t[i]:g} s then {t[i + 1]:g} s at usable rows {i + 1}-{i + 2}")
    if np.ptp(p_kw) <= 1e-9 * max(1.0, float(np.max(np.abs(p_kw)))):
        col = "power_kw" if "power_kw" in frame.columns else drives[0]
        raise LogError(col, f"constant power ({p_kw[0]:g} kW): a constant trace identifies nothing")
    if np.any(p_kw < 0):
        col = "power_kw" if "power_kw" in frame.columns else drives[0]
        raise LogError(col, "negative electrical input power")
    cs = opt["chain_speed_m_per_min"]
    if cs is not None and np.any(cs <= 0):
        raise LogError("chain_speed_m_per_min", "chain speed must be > 0")
    limit = float(gap_limit_s) if gap_limit_s is not None else max(10.0, 10.0 * float(np.median(dt)))
    if not (math.isfinite(limit) and limit > 0):
        raise InputError("--gap-limit-s [s] must be > 0")
    segment = np.concatenate([[0], np.cumsum(dt > limit)]).astype(int)
    if opt["haulage_speed_m_per_min"] is not None and np.all(np.isfinite(opt["haulage_speed_m_per_min"])):
        v_q = np.abs(opt["haulage_speed_m_per_min"]) / 60.0
    else:
        v_q = np.abs(np.gradient(x, t))
    deliv = opt["delivered_t_per_h"]
    if deliv is not None and np.all(~np.isfinite(deliv)):
        deliv = None
    return MeasuredLog(
        time_s=t, shearer_position_m=x, chain_speed_m_per_s=None if cs is None else cs / 60.0,
        haulage_speed_m_per_s=v_q, power_w=p_kw * 1e3, drive_power_w={k: v * 1e3 for k, v in drive_kw.items()},
        delivered_kg_per_s=None if deliv is None else deliv / 3.6, segment=segment, gap_limit_s=limit,
        dropped_rows=dropped, source=path.name, conversions=conversions)
