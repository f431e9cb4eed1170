"""Reader of measured or simulated runs (CSV) for the response-surface analysis.

Format: UTF-8 CSV with a header row; blank lines and lines starting with ``#`` are skipped.
Columns (case and surrounding spaces ignored):

* the factors ``haulage_speed_m_per_min``, ``chain_speed_m_per_min``, ``drum_speed_r_per_min``
  (all > 0);
* one or more response columns, named with their unit suffix (``energy_j``, ``sa_mm2``, …);
* optionally ``run``: a unique integer run number (default 1, 2, …);
* other columns are ignored.

Source column names are mapped to canonical names by :data:`COLUMN_MAP` (as pvlib's
``iotools`` do), so the paper's Table 10 (``vq_m_per_min, vj_m_per_min, n_r_per_min,
sa_mm2, e_1e9_j``) is read as it is; ``e_1e9_j`` (E/10⁹ J) becomes ``energy_j`` [J] by
:data:`COLUMN_SCALE`.

All problems raise :class:`~scraperflow.errors.RunsFileError` naming the file, line and column.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from scraperflow.errors import RunsFileError
from scraperflow.rsm.design import SPEED_FACTOR_NAMES, response_unit

#: Source column name -> canonical name.
COLUMN_MAP: dict[str, str] = {
    "vq_m_per_min": "haulage_speed_m_per_min",
    "vj_m_per_min": "chain_speed_m_per_min",
    "n_r_per_min": "drum_speed_r_per_min",
    "e_1e9_j": "energy_j",
}

#: Source column name -> factor that converts its values to the canonical unit.
COLUMN_SCALE: dict[str, float] = {"e_1e9_j": 1e9}

#: Name of the optional run-number column.
RUN_COLUMN = "run"


@dataclass(frozen=True, eq=False)
class RunsTable:
    """Runs read from a file, with canonical column names.

    Attributes
    ----------
    frame : pandas.DataFrame
        Columns ``run``, the factor columns (:data:`~scraperflow.rsm.design.SPEED_FACTOR_NAMES`
        order by default) and the response columns, all float except ``run`` (int).
    path : pathlib.Path
        The source file.
    source_columns : dict of str to str
        Canonical name -> column name in the file.
    factor_columns : tuple of str
        The canonical factor columns.
    response_columns : tuple of str
        The canonical response columns read.
    """

    frame: pd.DataFrame
    path: Path
    source_columns: dict[str, str]
    factor_columns: tuple[str, ...]
    response_columns: tuple[str, ...]

    @property
    def natural(self) -> np.ndarray:
        """Factor values, shape (n, k) [factor units]."""
        return self.frame[list(self.factor_columns)].to_numpy(dtype=float)

    def response(self, name: str) -> np.ndarray:
        """Values of a response column [its unit]."""
        if name not in self.response_columns:
            raise RunsFileError(f"{self.path}: no response column {name!r} (have {', '.join(self.response_columns)})")
        return self.frame[name].to_numpy(dtype=float)


def _label(canonical: str, source: str) -> str:
    return f"'{canonical}'" if canonical == source else f"'{canonical}' (file column '{source}')"


def _parse_number(text: str, where: str) -> float:
    cell = text.strip()
    if cell == "":
        raise RunsFileError(f"{where}: empty cell (a number is required)")
    try:
        value = float(cell)
    except ValueError:
        raise RunsFileError(f"{where}: {cell!r} is not a number") from None
    if not math.isfinite(value):
        raise RunsFileError(f"{where}: {cell!r} is not a finite number")
    return value


def read_runs(
    path: str | Path,
    responses: Sequence[str] | None = None,
    *,
    factor_columns: Sequence[str] = SPEED_FACTOR_NAMES,
) -> RunsTable:
    """Read a CSV of runs: factor settings and measured/simulated responses.

    Parameters
    ----------
    path : str or pathlib.Path
        The CSV file.
    responses : sequence of str, optional
        Canonical response columns to read (e.g. ``["energy_j"]``); default: every column
        that is neither a factor nor ``run`` (all of them must then be numeric).
    factor_columns : sequence of str
        Canonical factor columns (default haulage [m/min], chain [m/min], drum [r/min]).

    Returns
    -------
    RunsTable

    Raises
    ------
    RunsFileError
        Missing file, empty file, ragged rows, duplicate or conflicting columns, missing
        factor or response columns, empty / non-numeric / non-finite cells, factor values
        ≤ 0, duplicate run numbers.
    """
    path = Path(path)
    factor_columns = tuple(factor_columns)
    if not factor_columns:
        raise ValueError("factor_columns must not be empty")
    if not path.is_file():
        raise RunsFileError(f"{path}: runs file not found")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as err:
        raise RunsFileError(f"{path}: cannot read the runs file as UTF-8 text ({err})") from None

    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise RunsFileError(f"{path}: the runs file is empty (a header row and runs are needed)")
    try:
        rows = list(csv.reader(io.StringIO("\n".join(ln for _, ln in lines))))
    except csv.Error as err:
        raise RunsFileError(f"{path}: not a valid CSV file ({err})") from None
    header = [h.strip().lower() for h in rows[0]]
    data = list(zip((no for no, _ in lines[1:]), rows[1:]))

    # ---- columns: names, duplicates, canonical mapping
    for j, h in enumerate(header):
        if not h:
            raise RunsFileError(f"{path}: line {lines[0][0]}: header column {j + 1} has no name")
    seen: dict[str, str] = {}
    canon_of: list[str] = []
    for h in header:
        canon = COLUMN_MAP.get(h, h)
        if h in seen.values():
            raise RunsFileError(f"{path}: column '{h}' appears more than once in the header")
        if canon in seen:
            raise RunsFileError(
                f"{path}: columns '{seen[canon]}' and '{h}' both give '{canon}'; keep one of them"
            )
        seen[canon] = h
        canon_of.append(canon)
    index = {c: j for j, c in enumerate(canon_of)}

    missing = [c for c in factor_columns if c not in index]
    if missing:
        aliases = {v: k for k, v in COLUMN_MAP.items()}
        names = ", ".join(f"'{c}'" + (f" (or '{aliases[c]}')" if c in aliases else "") for c in missing)
        raise RunsFileError(f"{path}: missing factor column(s) {names}; found columns {', '.join(header)}")
    others = [c for c in canon_of if c not in factor_columns and c != RUN_COLUMN]
    if responses is None:
        wanted = others
        if not wanted:
            raise RunsFileError(f"{path}: no response column (only factor/run columns found)")
    else:
        wanted = list(dict.fromkeys(responses))
        absent = [r for r in wanted if r not in index]
        if absent:
            have = ", ".join(others) if others else "none"
            raise RunsFileError(
                f"{path}: missing response column(s) {', '.join(repr(r) for r in absent)} "
                f"[{', '.join(response_unit(r) for r in absent)}]; response columns in the file: {have}"
            )
    if not data:
        raise RunsFileError(f"{path}: the runs file has a header but no runs")

    # ---- cells
    width = len(header)
    values: dict[str, list[float]] = {c: [] for c in (*factor_columns, *wanted)}
    run_numbers: list[int] = []
    run_lines: dict[int, int] = {}
    for line_no, row in data:
        if len(row) != width:
            raise RunsFileError(f"{path}: line {line_no}: {len(row)} fields, but the header has {width}")
        for c in values:
            src = seen[c]
            where = f"{path}: line {line_no}, column {_label(c, src)}"
            v = _parse_number(row[index[c]], where) * COLUMN_SCALE.get(src, 1.0)
            if c in factor_columns and v <= 0:
                raise RunsFileError(f"{where}: factor values must be > 0 [{response_unit(c)}], got {v:g}")
            values[c].append(v)
        if RUN_COLUMN in index:
            where = f"{path}: line {line_no}, column '{RUN_COLUMN}'"
            r = _parse_number(row[index[RUN_COLUMN]], where)
            if r != int(r):
                raise RunsFileError(f"{where}: run numbers must be integers, got {r:g}")
            r = int(r)
            if r in run_lines:
                raise RunsFileError(
                    f"{path}: duplicate run: column '{RUN_COLUMN}' has run {r} on lines {run_lines[r]} and {line_no}"
                )
            run_lines[r] = line_no
            run_numbers.append(r)
        else:
            run_numbers.append(len(run_numbers) + 1)

    frame = pd.DataFrame({RUN_COLUMN: np.asarray(run_numbers, dtype=int)})
    for c, v in values.items():
        frame[c] = np.asarray(v, dtype=float)
    return RunsTable(
        frame=frame,
        path=path,
        source_columns={c: seen[c] for c in (*factor_columns, *wanted)},
        factor_columns=factor_columns,
        response_columns=tuple(wanted),
    )
