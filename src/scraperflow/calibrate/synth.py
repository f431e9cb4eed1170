"""Synthetic drive logs from the model with known parameters (verification of the calibration).

A shuttle of passes along the face with per-pass haulage and chain speeds, mid-pass stops and
reversals; the power of the model with the true θ plus AR(1) noise; sampling-time jitter, gaps
and NaN rows. The result is a log in the reader's format (docs/calibration.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from scraperflow.adapter import cut_params, mech_params
from scraperflow.calibrate import fit as F
from scraperflow.calibrate.drive import PathPiece, drive_path, pieces_from_samples
from scraperflow.calibrate.transport import transport_parameter
from scraperflow.errors import UnsupportedSettingError
from scraperflow.scenario import Scenario


@dataclass(frozen=True)
class SynthSettings:
    """Settings of a synthetic log.

    Attributes
    ----------
    passes : int
        Shearer passes (alternating direction).
    haulage_m_per_min : tuple
        Range of the haulage speed of a piece [m/min].
    chain_m_per_min : tuple
        Range of the chain speed of a pass [m/min] (None: the scenario's, constant).
    dt_s : float
        Nominal sampling step [s].
    jitter : float
        Relative jitter of the sampling step [-].
    noise_kw : float
        Stationary standard deviation of the AR(1) power noise [kW].
    noise_phi : float
        AR(1) coefficient per sample [-].
    gaps : int
        Number of logging gaps (30–120 s each).
    nan_rows : int
        Rows whose power is NaN.
    reversal_s : float
        Stop at each face end [s].
    delivered : bool
        Add a ``delivered_t_per_h`` column (3 % white noise).
    per_drive : bool
        Write ``power_head_kw``/``power_tail_kw`` instead of ``power_kw``.
    pieces_per_pass : tuple of int
        Smallest and largest number of haulage-speed pieces of a pass [-].
    head_share : float, optional
        With ``per_drive``: the head drives' share of the power [-] (None: the model's equal load
        sharing N_h/N_d).
    split_noise_kw : float
        With ``per_drive``: standard deviation of white noise moved between the head and the tail
        column (the total stays as it is) [kW].
    """

    passes: int = 2
    haulage_m_per_min: tuple = (4.0, 9.0)
    chain_m_per_min: tuple | None = (34.0, 56.0)
    dt_s: float = 1.0
    jitter: float = 0.3
    noise_kw: float = 10.0
    noise_phi: float = 0.8
    gaps: int = 2
    nan_rows: int = 5
    reversal_s: float = 60.0
    delivered: bool = False
    per_drive: bool = False
    pieces_per_pass: tuple = (2, 3)
    head_share: float | None = None
    split_noise_kw: float = 0.0


def synthetic_path(scenario: Scenario, settings: SynthSettings, rng: np.random.Generator) -> list[PathPiece]:
    """A shuttle of passes: 2–3 speed pieces per pass, an occasional stop, a stop at each end."""
    L = scenario.face.length_m
    x, t, sigma = L, 0.0, -1
    pieces = []
    for _ in range(settings.passes):
        if settings.chain_m_per_min is None:
            vj = scenario.speeds.chain_speed_m_per_min / 60.0
        else:
            vj = rng.uniform(*settings.chain_m_per_min) / 60.0
        n_sub = int(rng.integers(settings.pieces_per_pass[0], settings.pieces_per_pass[1] + 1))
        cuts = np.sort(rng.uniform(0.15, 0.85, n_sub - 1)) * L
        stops_at = set(rng.choice(n_sub, size=1)) if rng.random() < 0.5 and n_sub > 1 else set()
        dist = np.diff(np.concatenate([[0.0], cuts, [L]]))
        for k, dd in enumerate(dist):
            vq = rng.uniform(*settings.haulage_m_per_min) / 60.0
            dur = dd / vq
            pieces.append(PathPiece(t, t + dur, x, sigma * vq, vj, sigma))
            t += dur
            x = x + sigma * dd
            if k in stops_at and k < n_sub - 1:
                stop = rng.uniform(30, 90)
                pieces.append(PathPiece(t, t + stop, x, 0.0, vj, sigma))
                t += stop
        x = 0.0 if sigma == -1 else L
        pieces.append(PathPiece(t, t + settings.reversal_s, x, 0.0, vj, sigma))
        t += settings.reversal_s
        sigma = -sigma
    return pieces


def _position(pieces, t):
    t0 = np.array([p.t0_s for p in pieces])
    k = np.clip(np.searchsorted(t0, t, side="right") - 1, 0, len(pieces) - 1)
    x0 = np.array([p.x0_m for p in pieces])[k]
    u = np.array([p.velocity_m_per_s for p in pieces])[k]
    vj = np.array([p.chain_speed_m_per_s for p in pieces])[k]
    return x0 + u * (t - t0[k]), vj


def synthesize(scenario: Scenario, settings: SynthSettings, rng: np.random.Generator,
               theta_true=None, xi_true: float | None = None,
               beta_true: float | None = None) -> tuple[pd.DataFrame, dict]:
    """A synthetic log (DataFrame in the log format) and the true parameters.

    Parameters
    ----------
    scenario : Scenario
    settings : SynthSettings
    rng : numpy.random.Generator
    theta_true : array_like, optional
        True (f, f1, κ) [-] (default the scenario's).
    xi_true : float, optional
        True ξ [-] of the constant-ratio model (default the scenario's); refused with flight spill.
    beta_true : float, optional
        True β [-] of the flight-spill closure (default the scenario's; M* and δ the scenario's);
        refused with the constant ratio.

    Returns
    -------
    (frame, truth) : DataFrame, dict
        ``truth`` holds f, f1, kappa, lambda and the speed ratio of the scenario's transport model:
        xi (constant ratio) or beta (flight spill).

    Raises
    ------
    UnsupportedSettingError
        ``xi_true`` with flight spill or ``beta_true`` with the constant ratio (the scenario's
        ``coal.transport_model`` decides which one the log is generated with).
    """
    c, p = cut_params(scenario), mech_params(scenario)
    theta = F.theta_of(p) if theta_true is None else np.asarray(theta_true, float)
    tp = transport_parameter(c)
    given = {"xi": xi_true, "beta": beta_true}
    other = "beta" if tp.name == "xi" else "xi"
    if given[other] is not None:
        raise UnsupportedSettingError("coal.transport_model", f"{other}_true is not a parameter of the scenario's "
                                      f"transport model {tp.model.value!r} (its speed ratio is {tp.name}_true, "
                                      f"{tp.key})")
    ratio = tp.prior if given[tp.name] is None else float(given[tp.name])
    pieces = synthetic_path(scenario, settings, rng)
    t_end = pieces[-1].t1_s
    steps = settings.dt_s * (1.0 + rng.uniform(-settings.jitter, settings.jitter, int(t_end / settings.dt_s * 1.5) + 10))
    t = np.cumsum(steps)
    t = t[t < t_end]
    x, vj = _position(pieces, t)
    # the path the model runs is the logged one, linear between the samples (a log cannot say more);
    # the gaps are cut afterwards, so the path inside a gap is the true one and the calibration does not see it
    sampled = pieces_from_samples(t, x, vj, tolerance_m=1e-6, chain_tolerance=1e-9)
    keep = np.ones(t.size, bool)
    for _ in range(settings.gaps):
        a = rng.uniform(0.1, 0.9) * t_end
        keep &= ~((t > a) & (t < a + rng.uniform(30, 120)))
    t, x, vj = t[keep], x[keep], vj[keep]
    d = drive_path(sampled, c, p, t, **{tp.keyword: ratio})
    clean_w = F.predicted_power_w(p, theta, d)
    e = np.empty(t.size)
    s = settings.noise_kw * 1e3
    e[0] = rng.normal(0, s)
    innov = rng.normal(0, s * np.sqrt(1 - settings.noise_phi ** 2), t.size)
    for k in range(1, t.size):
        e[k] = settings.noise_phi * e[k - 1] + innov[k]
    power_kw = (clean_w + e) / 1e3
    frame = pd.DataFrame({"time_s": np.round(t, 4), "shearer_position_m": np.round(x, 4),
                          "chain_speed_m_per_min": np.round(vj * 60.0, 4)})
    nan_at = rng.choice(t.size, size=min(settings.nan_rows, t.size // 10), replace=False)
    power_kw[nan_at] = np.nan
    if settings.per_drive:
        share = p.head_drive_count / p.drive_count if settings.head_share is None else settings.head_share
        head_kw = power_kw * share
        if settings.split_noise_kw > 0:
            head_kw = head_kw + rng.normal(0, settings.split_noise_kw, t.size)
        frame["power_head_kw"] = np.round(head_kw, 4)
        frame["power_tail_kw"] = np.round(power_kw - head_kw, 4)
    else:
        frame["power_kw"] = np.round(power_kw, 4)
    if settings.delivered:
        q = d.delivered_kg_per_s * 3.6
        frame["delivered_t_per_h"] = np.round(np.maximum(0.0, q * (1 + rng.normal(0, 0.03, t.size))), 3)
    truth = {"f": float(theta[0]), "f1": float(theta[1]), "kappa": float(theta[2]),
             "lambda": float(theta[2] / theta[1]), tp.name: ratio}
    return frame, truth


#: tags of the long-format export written by :func:`long_format` (a 3-drive AFC: two maingate motors, one tailgate)
LONG_TAGS = {"shearer": "SHR.POS.SHIELD", "frequency": "AFC.VFD.FOUT", "voltage": "AFC.BUS.U",
             "current": {"head1": "AFC.MG1.I", "head2": "AFC.MG2.I", "tail": "AFC.TG1.I"}}


def long_format(frame: pd.DataFrame, scenario: Scenario, rng: np.random.Generator, *,
                start: str = "2026-03-02T06:00:00+10:00", shield_width_m: float = 1.75, shield_at_tail: float = 1.0,
                voltage_v: float = 3300.0) -> tuple[pd.DataFrame, str]:
    """A synthetic log as a historian exports it: rows (timestamp, tag, value) and the tag map TOML.

    Parameters
    ----------
    frame : DataFrame
        A log of :func:`synthesize` (``time_s``, ``shearer_position_m``, ``chain_speed_m_per_min``,
        ``power_kw`` or ``power_head_kw``/``power_tail_kw``).
    scenario : Scenario
        Must give ``drives.motor_pole_pairs``, ``drives.gear_ratio`` and ``drives.motor_power_factor``
        (the VFD frequency and the motor currents are computed back from them).
    start : str
        ISO 8601 time of the first sample, with its time zone.
    shield_width_m, shield_at_tail : float
        x = (n − n0) w_shield [m], n0 [-]; the shield number is logged to 0.01.
    voltage_v : float
        Bus voltage [V]; logged every 30 s with 0.5 % noise.

    Notes
    -----
    Motor currents I = P_group/(n_motors √3 U cos φ) per motor (the head group shared by its two
    motors, the power the scenario's 2-of-3 split when only ``power_kw`` is given); the VFD output
    frequency f = v_j p i/(2π r); the shearer position and the frequency are sampled 0.3 s after the
    currents (each tag at its own times).
    """
    from scraperflow.adapter import drive_train

    tr = drive_train(scenario)
    missing = [k for k, v in (("drives.motor_pole_pairs", tr.pole_pairs), ("drives.gear_ratio", tr.gear_ratio),
                              ("drives.motor_power_factor", tr.power_factor)) if v is None]
    if missing:
        raise UnsupportedSettingError(missing[0], "a long-format log with motor currents and a VFD frequency needs "
                                      f"{', '.join(missing)} in the scenario")
    t = frame["time_s"].to_numpy(float)
    t0 = pd.Timestamp(start)
    stamp = (lambda s: (t0 + pd.to_timedelta(s, unit="s")).map(lambda x: x.isoformat(timespec="milliseconds")))
    if "power_head_kw" in frame:
        head_kw, tail_kw = frame["power_head_kw"].to_numpy(float), frame["power_tail_kw"].to_numpy(float)
    else:
        p = mech_params(scenario)
        total = frame["power_kw"].to_numpy(float)
        head_kw, tail_kw = total * p.head_drive_count / p.drive_count, total * (1 - p.head_drive_count / p.drive_count)
    t_u = np.arange(t[0], t[-1] + 30.0, 30.0)
    u = voltage_v * (1 + rng.normal(0, 0.005, t_u.size))
    u_at = np.interp(t, t_u, u)
    amps = 1e3 / (np.sqrt(3) * u_at * tr.power_factor)
    cur = {"head1": head_kw / 2 * amps, "head2": head_kw / 2 * amps, "tail": tail_kw * amps}
    f_hz = frame["chain_speed_m_per_min"].to_numpy(float) / 60.0 * tr.pole_pairs * tr.gear_ratio / (
        2 * np.pi * tr.sprocket_radius_m)
    later = np.minimum(t + 0.3, t[-1])  # position and frequency are sampled 0.3 s after the currents
    f_hz = np.interp(later, t, f_hz)
    shield = np.interp(later, t, frame["shearer_position_m"].to_numpy(float)) / shield_width_m + shield_at_tail
    parts = [pd.DataFrame({"timestamp": stamp(t), "tag": LONG_TAGS["current"][k], "value": np.round(v, 2)})
             for k, v in cur.items()]
    parts.append(pd.DataFrame({"timestamp": stamp(later), "tag": LONG_TAGS["shearer"], "value": np.round(shield, 2)}))
    parts.append(pd.DataFrame({"timestamp": stamp(later), "tag": LONG_TAGS["frequency"], "value": np.round(f_hz, 3)}))
    parts.append(pd.DataFrame({"timestamp": stamp(t_u), "tag": LONG_TAGS["voltage"], "value": np.round(u, 1)}))
    long = pd.concat(parts, ignore_index=True)
    long["_t"] = np.concatenate([t, t, t, later, later, t_u])
    long = long.sort_values(["_t", "tag"], kind="stable").drop(columns="_t").reset_index(drop=True)
    long = long[np.isfinite(long["value"])]
    cur_lines = "\n".join(f'"{tag}" = {{ quantity = "current_{k}", unit = "A" }}'
                          for k, tag in LONG_TAGS["current"].items())
    tag_map = f'''# tag map of a historian export (scraperflow calibrate --tag-map): which tag is what, and its unit
layout = "long"
timestamp_column = "timestamp"
tag_column = "tag"
value_column = "value"

[shearer]
shield_width_m = {shield_width_m:g}   # x = (n - n0) * w_shield
shield_at_tail = {shield_at_tail:g}   # n0: the shield number at x = 0 (the tailgate end)

[tags]
"{LONG_TAGS['shearer']}" = {{ quantity = "shearer_position", unit = "shield" }}
"{LONG_TAGS['frequency']}" = {{ quantity = "chain_speed", unit = "Hz" }}
"{LONG_TAGS['voltage']}" = {{ quantity = "voltage", unit = "V" }}
{cur_lines}
'''
    return long, tag_map
