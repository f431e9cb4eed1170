"""Physical checks of a pass and the optimisation constraints they become (docs/model.md §6.4).

Every check is a pure function returning g, with g ≤ 0 satisfied (the optimiser's convention).
:func:`check_warnings` turns exceedances into named warnings for the pass result.
"""

from __future__ import annotations

from dataclasses import dataclass

import math

import numpy as np

#: g_cap value used when the shearer outruns the coal (σ = +1, v_c ≤ v_q): the trough fills without bound.
G_CAP_OUTRUN = 10.0


def g_capacity(peak_load_kg_per_m, trough_capacity_kg_per_m):
    """Trough capacity g_cap = q_peak/q_max − 1 (10 when the load is unbounded) [-]."""
    q = np.asarray(peak_load_kg_per_m, dtype=float)
    return np.where(np.isfinite(q), q / trough_capacity_kg_per_m - 1.0, G_CAP_OUTRUN)


def g_power(peak_electrical_power_w, *, spare_power_coefficient, drive_count, drive_rated_power_w):
    """Installed power g_pow = k max_t P_el/(N_d P_rated) − 1 [-]."""
    return spare_power_coefficient * np.asarray(peak_electrical_power_w) / (drive_count * drive_rated_power_w) - 1.0


def g_tension(max_chain_tension_n, *, safety_factor_min, chain_count, load_share_factor, breaking_load_n):
    """Chain strength g_ten = SF_min max_t S_max/(n_c λ_u F_b) − 1 [-]."""
    return safety_factor_min * np.asarray(max_chain_tension_n) / (chain_count * load_share_factor * breaking_load_n) - 1.0


def chain_safety_factor(max_chain_tension_n, *, chain_count, load_share_factor, breaking_load_n):
    """Chain safety factor SF = n_c λ_u F_b / S_max [-]."""
    return chain_count * load_share_factor * breaking_load_n / np.asarray(max_chain_tension_n, dtype=float)


def g_drum(max_drum_rate_kg_per_s, bulk_density_kg_per_m3, drum_capacity_m3_per_s):
    """Drum loading g_drum = max_d Q_d/(ρ_b V_i(n)) − 1 [-]."""
    return np.asarray(max_drum_rate_kg_per_s) / (bulk_density_kg_per_m3 * np.asarray(drum_capacity_m3_per_s)) - 1.0


@dataclass(frozen=True)
class CheckWarning:
    """A named exceedance of a physical limit.

    Attributes
    ----------
    code : str
        ``trough_capacity``, ``installed_power``, ``mean_power``, ``chain_strength``,
        ``drum_loading`` (the optimisation constraint names without ``g_``) or
        ``slack_return_strand`` (steep seam, see :func:`slack_return_strand_warning`).
    message : str
    value, limit : float
        The checked quantity and its limit, in the unit named in ``unit``.
    unit : str
    g : float
        Constraint value (> 0: violated).
    """

    code: str
    message: str
    value: float
    limit: float
    unit: str
    g: float


def check_warnings(*, g_cap, peak_load_kg_per_m, trough_capacity_kg_per_m, g_pow, peak_power_w, mean_power_w,
                   spare_power_coefficient, installed_power_w, g_ten, max_tension_n, safety_factor,
                   safety_factor_min, g_drum_value, drum_rate_kg_per_s, drum_capacity_kg_per_s):
    """Named warnings for every exceeded limit of one pass (scalars in, list out)."""
    out: list[CheckWarning] = []
    if g_cap > 0:
        out.append(CheckWarning(
            "trough_capacity",
            f"peak load {peak_load_kg_per_m:.1f} kg/m (outside the loading zones) exceeds the trough capacity "
            f"{trough_capacity_kg_per_m:.1f} kg/m", float(peak_load_kg_per_m), float(trough_capacity_kg_per_m), "kg/m",
            float(g_cap)))
    if g_pow > 0:
        out.append(CheckWarning(
            "installed_power",
            f"peak power × spare-power coefficient {spare_power_coefficient:g} = "
            f"{spare_power_coefficient * peak_power_w / 1e3:.0f} kW exceeds the installed {installed_power_w / 1e3:.0f} kW",
            float(spare_power_coefficient * peak_power_w), float(installed_power_w), "W", float(g_pow)))
    if mean_power_w > installed_power_w:
        out.append(CheckWarning(
            "mean_power", f"mean power {mean_power_w / 1e3:.0f} kW exceeds the installed {installed_power_w / 1e3:.0f} kW",
            float(mean_power_w), float(installed_power_w), "W", float(mean_power_w / installed_power_w - 1.0)))
    if g_ten > 0:
        out.append(CheckWarning(
            "chain_strength",
            f"maximum chain tension {max_tension_n / 1e3:.0f} kN gives a safety factor {safety_factor:.2f} "
            f"< the required {safety_factor_min:g}",
            float(safety_factor), float(safety_factor_min), "-", float(g_ten)))
    if g_drum_value > 0:
        out.append(CheckWarning(
            "drum_loading",
            f"drum loading rate {drum_rate_kg_per_s:.1f} kg/s exceeds the drum capacity {drum_capacity_kg_per_s:.1f} kg/s",
            float(drum_rate_kg_per_s), float(drum_capacity_kg_per_s), "kg/s", float(g_drum_value)))
    return out


def slack_return_strand_warning(*, inclination_rad, chain_pan_friction, required_pretension_n, pretension_n):
    """The steep-seam note: the return strand is pulled by gravity (a > arctan f).

    Notes
    -----
    w_e = q1 g (f cos a − sin a) < 0: the return strand's tension falls from the head to the
    tail, and with the set pretension it would go slack (below S_pre, or negative) at the tail.
    The tensions reported include the pretension needed to keep every point ≥ S_pre (§4.6).
    """
    limit = math.degrees(math.atan(chain_pan_friction))
    return CheckWarning(
        "slack_return_strand",
        f"inclination {math.degrees(inclination_rad):.1f} deg exceeds the chain-pan friction angle {limit:.2f} deg: "
        f"gravity pulls the return strand and the chain would go slack at the tail; the tensions include the "
        f"pretension that keeps every point >= {pretension_n / 1e3:.0f} kN, {required_pretension_n / 1e3:.1f} kN "
        f"in all",
        float(required_pretension_n), float(pretension_n), "N", float(required_pretension_n / pretension_n - 1.0))
