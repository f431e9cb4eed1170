"""Decision making on the Pareto front: ideal-point compromise and extremes (docs/model.md §8).

Let F be the feasible members of front 1 of the final population. Over F:
E′ = (E − E_min)/(E_max − E_min), Sa′ = (Sa − Sa_min)/(Sa_max − Sa_min) (0 when max = min),
d = √(E′² + Sa′²) to the ideal point (E_min, Sa_min) ((81)–(83)). B = argmin d (compromise),
A = argmin Sa, C = argmin E; ties go to the smaller other objective.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from scraperflow.errors import ScraperflowError


class NoFeasibleFrontError(ScraperflowError):
    """The final population has no feasible member, so no decision can be made."""


@dataclass(frozen=True)
class Decision:
    """Compromise and extremes on a front.

    Attributes
    ----------
    index_a, index_b, index_c : int
        Rows of the front: A = min Sa, B = compromise (min distance to the ideal point),
        C = min E.
    e_norm, sa_norm : numpy.ndarray
        Normalised energy E′ and lump area Sa′ of every front row [-].
    distance : numpy.ndarray
        d = √(E′² + Sa′²) [-].
    ideal_energy_j, ideal_sa_mm2 : float
        The ideal point (E_min [J], Sa_min [mm²]).
    """

    index_a: int
    index_b: int
    index_c: int
    e_norm: np.ndarray
    sa_norm: np.ndarray
    distance: np.ndarray
    ideal_energy_j: float
    ideal_sa_mm2: float


def _normalise(v: np.ndarray) -> np.ndarray:
    span = v.max() - v.min()
    return np.zeros_like(v) if span <= 0 else (v - v.min()) / span


def decide(energy_j, sa_mm2) -> Decision:
    """Points A, B, C of a (feasible, non-dominated) front.

    Parameters
    ----------
    energy_j : array_like
        Energy per pass E [J] of each front member.
    sa_mm2 : array_like
        Lump-coal area Sa [mm²] of each front member.

    Returns
    -------
    Decision

    Raises
    ------
    NoFeasibleFrontError
        If the front is empty.

    Notes
    -----
    Sa (not f1 = (Sa − 2500)²) is normalised, as in (82). B ties go to the smaller E.
    """
    e = np.asarray(energy_j, dtype=float).reshape(-1)
    sa = np.asarray(sa_mm2, dtype=float).reshape(-1)
    if e.size == 0:
        raise NoFeasibleFrontError("no feasible non-dominated solution to decide on")
    if e.shape != sa.shape or not (np.all(np.isfinite(e)) and np.all(np.isfinite(sa))):
        raise ValueError("energy_j and sa_mm2 must be finite and of equal length")
    en, san = _normalise(e), _normalise(sa)
    d = np.hypot(en, san)
    index_b = int(np.lexsort((sa, e, d))[0])
    index_a = int(np.lexsort((e, sa))[0])
    index_c = int(np.lexsort((sa, e))[0])
    return Decision(index_a, index_b, index_c, en, san, d, float(e.min()), float(sa.min()))


#: Table-8 rows: point, the paper's label.
POINT_LABELS = {"B": "min (E,Sa)", "C": "min (E)", "A": "min (Sa)", "original": "original value"}


def comparison_table(points: dict[str, dict]) -> pd.DataFrame:
    """A Table-8-like comparison of points B, C, A against the original point.

    Parameters
    ----------
    points : dict
        ``{"B": {...}, "C": {...}, "A": {...}, "original": {...}}``; each with keys
        ``haulage_speed_m_per_min``, ``chain_speed_m_per_min``, ``drum_speed_r_per_min``,
        ``energy_j``, ``sa_mm2``, ``feasible``, ``violated`` (list of constraint names) and
        optionally ``specific_energy_kwh_per_t``.

    Returns
    -------
    pandas.DataFrame
        One row per point with absolute values, E in 10⁹ J, and the % change of E and Sa
        against the original: 100 (x − x_orig)/x_orig.
    """
    orig = points["original"]
    rows = []
    for key in ("B", "C", "A", "original"):
        p = points[key]
        row = {
            "point": key,
            "optimization_type": POINT_LABELS[key],
            "vq_m_per_min": p["haulage_speed_m_per_min"],
            "vj_m_per_min": p["chain_speed_m_per_min"],
            "n_r_per_min": p["drum_speed_r_per_min"],
            "e_1e9_j": p["energy_j"] / 1e9,
            "sa_mm2": p["sa_mm2"],
            "e_change_percent": 100.0 * (p["energy_j"] - orig["energy_j"]) / orig["energy_j"],
            "sa_change_percent": 100.0 * (p["sa_mm2"] - orig["sa_mm2"]) / orig["sa_mm2"],
        }
        if p.get("specific_energy_kwh_per_t") is not None:
            row["specific_energy_kwh_per_t"] = p["specific_energy_kwh_per_t"]
        row["feasible"] = bool(p["feasible"])
        row["violated"] = ";".join(p["violated"])
        rows.append(row)
    return pd.DataFrame(rows)
