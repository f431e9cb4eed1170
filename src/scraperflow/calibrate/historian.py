"""Logs as mines keep them: historian exports mapped once to the reader's canonical columns.

A **tag map** (small TOML) says which tag or column is which quantity and in which unit:

.. code-block:: toml

    layout = "long"                 # "long": rows of (timestamp, tag, value); "wide": one column per tag
    timestamp_column = "timestamp"  # ISO 8601 with a time zone (or seconds, "time_unit = 's'")
    tag_column = "tag"
    value_column = "value"

    [shearer]
    shield_width_m = 1.75           # x = (n − n0) w_shield
    shield_at_tail = 1              # n0: the shield number at x = 0

    [tags]
    "SHR.POS"     = { quantity = "shearer_position", unit = "shield" }
    "AFC.VFD.F"   = { quantity = "chain_speed", unit = "Hz" }
    "AFC.MG1.I"   = { quantity = "current_head1", unit = "A" }
    "AFC.TG.I"    = { quantity = "current_tail", unit = "A" }
    "AFC.U"       = { quantity = "voltage", unit = "V" }

Quantities and units: ``shearer_position`` [m | shield], ``chain_speed`` [m/min | m/s | Hz],
``haulage_speed`` [m/min], ``power`` or ``power_<drive>`` [kW | W | MW], ``current_<drive>`` [A],
``voltage`` or ``voltage_<drive>`` [V | kV], ``power_factor`` or ``power_factor_<drive>`` [-],
``delivered`` [t/h]. A VFD frequency becomes the chain speed v_j = f/p · 2π r / i (the scenario's
``drives.motor_pole_pairs``, ``drives.gear_ratio``, ``drives.sprocket_radius_m``); a motor current
the electrical input P = √3 U I cos φ (U and cos φ from tags, else ``drives.motor_voltage_v`` and
``drives.motor_power_factor``).

In the long layout every tag is sampled at its own times; the rows of the result are the times of
the power (or current) tags, and the other tags are interpolated linearly onto them (NaN outside
a tag's own time span: those rows are dropped by the reader).
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from scraperflow.drivetrain import MissingDriveKeyError, motor_power_w, vfd_speed_factor_m_per_s_per_hz
from scraperflow.errors import InputError
from scraperflow.params import DriveTrain

#: units each quantity admits, with the factor to the reader's column unit (None: converted by a rule)
UNITS = {
    "shearer_position": {"m": 1.0, "shield": None},
    "chain_speed": {"m/min": 1.0, "m/s": 60.0, "Hz": None},
    "haulage_speed": {"m/min": 1.0, "m/s": 60.0},
    "power": {"kW": 1.0, "W": 1e-3, "MW": 1e3},
    "current": {"A": 1.0},
    "voltage": {"V": 1.0, "kV": 1e3},
    "power_factor": {"-": 1.0},
    "delivered": {"t/h": 1.0},
}
_QUANTITY = re.compile(r"^(?P<base>shearer_position|chain_speed|haulage_speed|delivered|power_factor|power|current|"
                       r"voltage)(?:_(?P<drive>[a-z0-9_]+))?$")
_PER_DRIVE = ("power", "current", "voltage", "power_factor")


class TagError(InputError):
    """An unusable tag map or historian export: the message names the tag (or column) and its unit."""


@dataclass(frozen=True)
class Tag:
    """One mapped tag: its name in the file, the quantity, the drive (or ""), the unit."""

    name: str
    quantity: str
    drive: str
    unit: str

    @property
    def label(self) -> str:
        return f"log tag {self.name} ({self.quantity}{'_' + self.drive if self.drive else ''}) [{self.unit}]"


@dataclass(frozen=True)
class TagMap:
    """A parsed tag map (module docstring)."""

    layout: str
    timestamp_column: str
    tag_column: str
    value_column: str
    time_unit: str
    tags: tuple
    shield_width_m: float | None = None
    shield_at_tail: float = 0.0
    source: str = ""
    extra: dict = field(default_factory=dict)

    def of(self, base: str) -> list[Tag]:
        return [t for t in self.tags if t.quantity == base]


def load_tag_map(path: str | Path) -> TagMap:
    """Read and check a tag map TOML.

    Raises
    ------
    TagError
        Unknown keys, quantities or units; a shield position without ``shield_width_m``; no
        position or no power/current tag.
    """
    p = Path(path)
    if not p.is_file():
        raise TagError(f"--tag-map: file not found: {p}")
    try:
        doc = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise TagError(f"--tag-map: {p.name} is not valid TOML: {err}") from None
    known = {"layout", "timestamp_column", "tag_column", "value_column", "time_unit", "shearer", "tags"}
    for k in doc:
        if k not in known:
            raise TagError(f"tag map {p.name}: unknown key {k!r} (known: {', '.join(sorted(known))})")
    layout = doc.get("layout", "long")
    if layout not in ("long", "wide"):
        raise TagError(f"tag map {p.name}: layout must be \"long\" or \"wide\", got {layout!r}")
    time_unit = doc.get("time_unit", "iso8601")
    if time_unit not in ("iso8601", "s"):
        raise TagError(f"tag map {p.name}: time_unit must be \"iso8601\" or \"s\", got {time_unit!r}")
    tags = []
    for name, spec in (doc.get("tags") or {}).items():
        if not isinstance(spec, dict) or set(spec) - {"quantity", "unit"} or "quantity" not in spec:
            raise TagError(f"tag map {p.name}: tag {name!r} needs {{ quantity = ..., unit = ... }}")
        m = _QUANTITY.match(str(spec["quantity"]))
        if not m or (m["drive"] and m["base"] not in _PER_DRIVE):
            raise TagError(f"tag map {p.name}: tag {name!r}: unknown quantity {spec['quantity']!r} (known: "
                           f"{', '.join(UNITS)}; power, current, voltage, power_factor may end in _<drive>)")
        base = m["base"]
        unit = str(spec.get("unit", "-" if base == "power_factor" else ""))
        if unit not in UNITS[base]:
            raise TagError(f"log tag {name} ({spec['quantity']}) [{unit or '?'}]: unit must be one of "
                           f"{', '.join(UNITS[base])}")
        tags.append(Tag(str(name), base, m["drive"] or "", unit))
    sh = doc.get("shearer") or {}
    for k in sh:
        if k not in ("shield_width_m", "shield_at_tail"):
            raise TagError(f"tag map {p.name}: unknown key shearer.{k}")
    tm = TagMap(layout, doc.get("timestamp_column", "timestamp"), doc.get("tag_column", "tag"),
                doc.get("value_column", "value"), time_unit, tuple(tags), sh.get("shield_width_m"),
                float(sh.get("shield_at_tail", 0.0)), p.name)
    pos = tm.of("shearer_position")
    if len(pos) != 1:
        raise TagError(f"tag map {p.name}: map exactly one tag to shearer_position [m or shield], found {len(pos)}")
    if pos[0].unit == "shield" and not (isinstance(tm.shield_width_m, (int, float)) and tm.shield_width_m > 0):
        raise TagError(f"{pos[0].label}: a shield number needs [shearer] shield_width_m [m] > 0 in the tag map")
    if not tm.of("power") and not tm.of("current"):
        raise TagError(f"tag map {p.name}: no power [kW] or current [A] tag: map power, power_<drive> or "
                       "current_<drive>")
    if tm.of("power") and tm.of("current"):
        raise TagError(f"tag map {p.name}: map either power or current tags, not both")
    return tm


def parse_timestamps(raw: pd.Series, label: str) -> np.ndarray:
    """ISO 8601 timestamps with a time zone → seconds since the epoch [s] (UTC)."""
    text = raw.astype(str).str.strip()
    tz = text.str.contains(r"(?:Z|[+-]\d\d:?\d\d)$", regex=True)
    if not tz.all():
        i = int(np.flatnonzero(~tz.to_numpy())[0])
        raise TagError(f"{label} [ISO 8601]: {raw.iloc[i]!r} in data row {i + 1} has no time zone (write Z or "
                       "±hh:mm: a local time is ambiguous at the change to and from daylight saving)")
    try:
        ts = pd.to_datetime(text, utc=True, format="ISO8601")
    except (ValueError, TypeError) as err:
        raise TagError(f"{label} [ISO 8601]: cannot parse: {err}") from None
    return (ts - pd.Timestamp("1970-01-01", tz="UTC")).dt.total_seconds().to_numpy()


def _values(raw: pd.Series, label: str) -> np.ndarray:
    vals = pd.to_numeric(raw, errors="coerce")
    blank = raw.astype(str).str.strip().str.lower().isin(("", "nan", "na", "none"))
    bad = vals.isna() & raw.notna() & ~blank
    if bad.any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise TagError(f"{label}: non-numeric value {raw.iloc[i]!r} in data row {i + 1}")
    return vals.to_numpy(dtype=float)


def _series(frame: pd.DataFrame, tm: TagMap) -> tuple[dict, str]:
    """Per tag: (times [s], values in the tag's unit); and the time label."""
    tlabel = f"log column {tm.timestamp_column}"
    for col in (tm.timestamp_column,) + ((tm.tag_column, tm.value_column) if tm.layout == "long" else ()):
        if col not in frame.columns:
            raise TagError(f"log column {col}: missing (columns found: {', '.join(map(str, frame.columns))}; "
                           f"named in the tag map {tm.source})")
    raw_t = frame[tm.timestamp_column]
    t = parse_timestamps(raw_t, tlabel) if tm.time_unit == "iso8601" else _values(raw_t, tlabel + " [s]")
    out = {}
    if tm.layout == "long":
        names = frame[tm.tag_column].astype(str).str.strip()
        for tag in tm.tags:
            sel = (names == tag.name).to_numpy()
            if not sel.any():
                raise TagError(f"{tag.label}: no rows with this tag in the log")
            out[tag.name] = (t[sel], _values(frame[tm.value_column][sel], tag.label))
    else:
        for tag in tm.tags:
            if tag.name not in frame.columns:
                raise TagError(f"{tag.label}: missing column in the log")
            out[tag.name] = (t, _values(frame[tag.name], tag.label))
    for tag in tm.tags:
        ts, v = out[tag.name]
        ok = np.isfinite(ts) & np.isfinite(v)
        order = np.argsort(ts[ok], kind="stable")
        ts, v = ts[ok][order], v[ok][order]
        if ts.size and np.any(np.diff(ts) == 0):
            keep = np.concatenate([[True], np.diff(ts) > 0])  # a repeated stamp: the first value
            ts, v = ts[keep], v[keep]
        if ts.size < 2:
            raise TagError(f"{tag.label}: fewer than 2 usable samples")
        out[tag.name] = (ts, v)
    return out, tlabel


def is_staircase(n) -> bool:
    """Whole shield numbers that change at most by one shield per sample (a shearer logged by shield) [-]."""
    n = np.asarray(n, float)
    return n.size > 2 and bool(np.all(np.abs(n - np.round(n)) < 1e-9)) and bool(np.any(np.diff(n) != 0))


def smooth_staircase(t_s, n) -> tuple[np.ndarray, np.ndarray]:
    """Anchor points of a shield-number staircase: the shearer is at the boundary between two shields
    when the number changes (midway between the samples either side), at a shield's centre while it
    stands [s, shield].

    Notes
    -----
    A change from n to n' between samples at t_a and t_b puts the shearer at (n + n')/2 at
    (t_a + t_b)/2. Between two changes more than 3 × the median change interval τ apart the
    shearer stood: it reaches the centre n τ/2 after the first change and leaves it τ/2 before
    the next. The path is linear between anchors.
    """
    t = np.asarray(t_s, float)
    n = np.asarray(n, float)
    ch = np.flatnonzero(np.diff(n) != 0)
    tc = (t[ch] + t[ch + 1]) / 2
    xc = (n[ch] + n[ch + 1]) / 2
    tau = float(np.median(np.diff(tc))) if tc.size > 1 else float(t[-1] - t[0])
    at_t, at_x = [t[0]], [n[0]]
    if tc.size and tc[0] - t[0] > tau / 2:
        at_t.append(tc[0] - tau / 2)
        at_x.append(n[0])
    for k in range(tc.size):
        at_t.append(tc[k])
        at_x.append(xc[k])
        nxt = tc[k + 1] if k + 1 < tc.size else t[-1]
        centre = n[ch[k] + 1]
        if nxt - tc[k] > (3 * tau if k + 1 < tc.size else tau / 2):
            at_t += [tc[k] + tau / 2] + ([nxt - tau / 2] if k + 1 < tc.size else [])
            at_x += [centre] + ([centre] if k + 1 < tc.size else [])
    if at_t[-1] < t[-1]:
        at_t.append(t[-1])
        at_x.append(at_x[-1])
    at_t, at_x = np.asarray(at_t), np.asarray(at_x)
    keep = np.concatenate([[True], np.diff(at_t) > 0])
    return at_t[keep], at_x[keep]


def wide_frame(frame: pd.DataFrame, tm: TagMap, train: DriveTrain) -> tuple[pd.DataFrame, dict]:
    """The reader's canonical columns (``time_s``, ``shearer_position_m``, ``power_<drive>_kw``, …) from a
    historian export, and the conversions made (for the output).

    Raises
    ------
    TagError
        Naming the tag and its unit: missing tags, non-numeric values, timestamps without a time
        zone, a frequency without the drive train, a current without voltage or power factor.
    """
    series, _ = _series(frame, tm)
    fitted = tm.of("power") or tm.of("current")
    base_t = np.unique(np.concatenate([series[t.name][0] for t in fitted]))
    t0 = float(base_t[0])

    def at(tag: Tag) -> np.ndarray:
        ts, v = series[tag.name]
        y = np.interp(base_t, ts, v)
        y[(base_t < ts[0]) | (base_t > ts[-1])] = np.nan
        return y

    notes = {"time_origin_utc": pd.Timestamp(t0, unit="s", tz="UTC").round("ms").isoformat()
             if tm.time_unit == "iso8601" else None, "layout": tm.layout, "tag_map": tm.source}
    cols = {"time_s": base_t - t0}
    pos = tm.of("shearer_position")[0]
    if pos.unit == "shield":
        ts, n = series[pos.name]
        how = ""
        if is_staircase(n):
            ts, n = smooth_staircase(ts, n)
            series[pos.name] = (ts, n)
            how = "; integer shield numbers smoothed (shield boundaries at the change times)"
        x = (at(pos) - tm.shield_at_tail) * float(tm.shield_width_m)
        notes["shearer_position"] = (f"{pos.name}: x = (n − {tm.shield_at_tail:g}) × {tm.shield_width_m:g} m{how}")
    else:
        x = at(pos)
    cols["shearer_position_m"] = x
    for q, col in (("chain_speed", "chain_speed_m_per_min"), ("haulage_speed", "haulage_speed_m_per_min"),
                   ("delivered", "delivered_t_per_h")):
        tags = tm.of(q)
        if len(tags) > 1:
            raise TagError(f"{tags[1].label}: {q} is mapped twice ({tags[0].name}, {tags[1].name})")
        if not tags:
            continue
        tag = tags[0]
        v = at(tag)
        if tag.unit == "Hz":
            try:
                factor = vfd_speed_factor_m_per_s_per_hz(train) * 60.0
            except MissingDriveKeyError as err:
                raise TagError(f"{tag.label}: a VFD output frequency needs the scenario's {' and '.join(err.keys)} "
                               "(v_j = f/p · 2π r / i)") from None
            v = v * factor
            notes["chain_speed"] = (f"{tag.name}: v_j = f/{train.pole_pairs} · 2π·{train.sprocket_radius_m:.4g} m / "
                                    f"{train.gear_ratio:g} = {factor:.5g} (m/min)/Hz")
        else:
            v = v * UNITS[q][tag.unit]
        cols[col] = v
    if tm.of("power"):
        for tag in tm.of("power"):
            name = f"power_{tag.drive}_kw" if tag.drive else "power_kw"
            if name in cols:
                raise TagError(f"{tag.label}: mapped twice")
            v = at(tag) * UNITS["power"][tag.unit]
            if np.any(v[np.isfinite(v)] < 0):
                raise TagError(f"{tag.label}: negative electrical input power")
            cols[name] = v
    else:
        volt = {t.drive: t for t in tm.of("voltage")}
        pf = {t.drive: t for t in tm.of("power_factor")}
        how = []
        for tag in tm.of("current"):
            if not tag.drive:
                raise TagError(f"{tag.label}: name the drive: current_<drive> (e.g. current_head1)")
            u_tag, c_tag = volt.get(tag.drive) or volt.get(""), pf.get(tag.drive) or pf.get("")
            if u_tag is None and train.voltage_v is None:
                raise TagError(f"{tag.label}: a motor current needs a voltage [V] tag or the scenario's "
                               "drives.motor_voltage_v (P = √3 U I cos φ)")
            if c_tag is None and train.power_factor is None:
                raise TagError(f"{tag.label}: a motor current needs a power_factor [-] tag or the scenario's "
                               "drives.motor_power_factor (P = √3 U I cos φ)")
            u = at(u_tag) * UNITS["voltage"][u_tag.unit] if u_tag else train.voltage_v
            c = at(c_tag) if c_tag else train.power_factor
            if c_tag is not None:
                bad = np.isfinite(c) & ((c <= 0) | (c > 1))
                if bad.any():
                    raise TagError(f"{c_tag.label}: {c[bad][0]:g} outside (0, 1]")
            i_a = at(tag)
            if np.any(i_a[np.isfinite(i_a)] < 0):
                raise TagError(f"{tag.label}: negative motor current")
            cols[f"power_{tag.drive}_kw"] = motor_power_w(i_a, train, u, c) / 1e3
            how.append(f"{tag.name}: P = √3 · {u_tag.name if u_tag else f'{train.voltage_v:g} V'} · I · "
                       f"{c_tag.name if c_tag else f'{train.power_factor:g}'}")
        notes["power"] = "; ".join(how)
    return pd.DataFrame(cols), notes
