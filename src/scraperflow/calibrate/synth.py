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
from scraperflow.calibrate.run import transport_parameter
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
