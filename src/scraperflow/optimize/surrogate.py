"""The paper's own energy surface: the coded response-surface model of √E (docs/model.md §9.4).

``energy_model="rsm_table11"`` evaluates the full quadratic response surface that reproduces
Lu et al. (2025) Table 11 (an ANOVA of √E with E in J, fitted to the 13 Box–Behnken runs of
Table 10) and back-transforms it, Ê = ŷ². It is the paper's data surface, not a physical
model: it knows nothing of trough capacity, installed power or chain strength.
"""

from __future__ import annotations

import numpy as np

#: Coded coefficients of √E [√J] in the order b0, A, B, C, AB, AC, BC, A², B², C²
#: (docs/model.md §9.4: the OLS fit of √E to Lu et al. 2025 Table 10, which reproduces Table 11).
RSM_TABLE11_SQRT_E_COEFFICIENTS: tuple[float, ...] = (
    58485.3, -22823.7, 16915.6, 1384.0, -6358.0, -1019.3, 69.7, 10729.8, -2219.9, 189.2,
)
#: Coding of the factors (centre, half range) in input units: v_q [m/min], v_j [m/min], n [r/min]
#: (docs/model.md §9.1; Table 10 levels).
RSM_CODING: tuple[tuple[float, float], ...] = ((4.5, 2.5), (65.0, 35.0), (40.0, 10.0))


def coded_factors(haulage_speed_m_per_min, chain_speed_m_per_min, drum_speed_r_per_min):
    """Coded Box–Behnken factors (A, B, C) [-].

    Parameters
    ----------
    haulage_speed_m_per_min, chain_speed_m_per_min : array_like
        v_q and v_j [m/min].
    drum_speed_r_per_min : array_like
        n [r/min].

    Notes
    -----
    A = (v_q − 4.5)/2.5, B = (v_j − 65)/35, C = (n − 40)/10 (docs/model.md §9.1).
    """
    values = (haulage_speed_m_per_min, chain_speed_m_per_min, drum_speed_r_per_min)
    return tuple((np.asarray(v, dtype=float) - c) / h for v, (c, h) in zip(values, RSM_CODING))


def rsm_table11_energy_j(haulage_speed_m_per_s, chain_speed_m_per_s, drum_speed_r_per_s):
    """Energy per pass from the paper's response surface [J].

    Parameters
    ----------
    haulage_speed_m_per_s : array_like
        Haulage speed v_q [m/s].
    chain_speed_m_per_s : array_like
        Chain speed v_j [m/s].
    drum_speed_r_per_s : array_like
        Drum speed n [r/s].

    Returns
    -------
    numpy.ndarray
        Ê [J], broadcast over the inputs.

    Notes
    -----
    ŷ = b0 + b1 A + b2 B + b3 C + b12 AB + b13 AC + b23 BC + b11 A² + b22 B² + b33 C²,  Ê = ŷ²,
    with the coded factors of :func:`coded_factors` (speeds converted to m/min and r/min first).
    Ê/10⁹ J at the Table-8 points: B 1.1938, C 1.1334, A 1.7671, original 1.4326.

    References
    ----------
    Lu Q. et al. (2025), Appl. Sci. 15(13) 7366, Tables 10 and 11; coefficients and transform
    identified in docs/model.md §9.4.
    """
    a, b, c = coded_factors(
        np.asarray(haulage_speed_m_per_s, dtype=float) * 60.0,
        np.asarray(chain_speed_m_per_s, dtype=float) * 60.0,
        np.asarray(drum_speed_r_per_s, dtype=float) * 60.0,
    )
    b0, b1, b2, b3, b12, b13, b23, b11, b22, b33 = RSM_TABLE11_SQRT_E_COEFFICIENTS
    y = b0 + b1 * a + b2 * b + b3 * c + b12 * a * b + b13 * a * c + b23 * b * c + b11 * a * a + b22 * b * b + b33 * c * c
    return y * y
