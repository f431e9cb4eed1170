"""Every physical check can fail: a scenario that triggers its warning in a pass and makes its
constraint bind in the optimiser, with the threshold worked out by hand (docs/model.md §6.4).

The hand calculations use a loss-free loop (no bends, frictionless wheels, all traction at the
head), where the tensions and the resistance are sums of the straight-section terms of §4.1 and
the discharge-wheel term of §4.5, so every factor of g_pow, g_ten, g_cap and g_drum is visible.
At the end of a pass against the chain with both drums together (L_sh = 0) the whole face
carries the steady load q = Q̄/(v_j + v_q): the peak of the resistance.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from scraperflow.model import evaluate_batch
from scraperflow.model import OperatingPoint, run_pass
from scraperflow.optimize.run import optimize_speeds
from scraperflow.scenario import case_study, scenario_from_dict

G = 9.81
SPEEDS = (6.0, 40.0, 35.0)  # v_q [m/min], v_j [m/min], n [r/min]
MARGIN = 0.03  # the scenarios sit 3 % on either side of each threshold


def _scenario(**sections):
    d = case_study("constant_ratio").model_dump()
    d["conveyor"].update(inter_pan_angle_deg=0.0, vertical_bend_angle_rad=0.0)
    d["resistance"].update(chain_link_friction=0.0, bearing_friction=0.0)
    d["drives"]["drive_split"] = "head"
    d["shearer"]["drum_spacing_m"] = 0.0
    d["limits"].update(use_capacity_constraint=False, use_power_constraint=False, use_tension_constraint=False,
                       use_drum_constraint=False)
    for sec, vals in sections.items():
        d[sec].update(vals)
    return scenario_from_dict(d)


def _hand(s, v_q_min=SPEEDS[0], v_j_min=SPEEDS[1]):
    """Peak F_z [N], peak P_el [W], S_max [N] and q [kg/m] of the loss-free loop, by hand."""
    f, co, cv = s.face, s.conveyor, s.coal
    r, dr = s.resistance, s.drives
    v_q, v_j = v_q_min / 60.0, v_j_min / 60.0
    a = math.radians(f.inclination_deg)
    L = f.length_m
    rate = v_q * f.web_depth_m * f.mining_height_m * cv.density_kg_per_m3 * f.recovery_rate  # Q̄ [kg/s]
    q = rate / (v_j + v_q)  # steady load, σ = −1 [kg/m]
    # the g_cap load (the peak outside the loading zone, docs/model.md §6.4): as the one drum reaches the tail its
    # zone [0, h(t)] shrinks at v_q; along a characteristic through it M = ∫ Q̄/h dτ = (Q̄/v_q) ln(1 + v_q/v_j) at
    # the zone's edge, whatever h (the zone model exactly; 7.2 % above q here)
    q_peak = rate / v_q * math.log1p(v_q / v_j)
    h = min(q / (cv.bulk_density_kg_per_m3 * co.pan_inner_width_m), co.pan_height_m)
    gamma = cv.bulk_density_kg_per_m3 * G
    w_e = co.chain_mass_kg_per_m * G * (r.chain_pan_friction * math.cos(a) - math.sin(a))
    w_c = co.chain_mass_kg_per_m * G * (r.chain_pan_friction * math.cos(a) + math.sin(a))
    t3 = G * (r.coal_pan_friction * math.cos(a) + math.sin(a)) * q * L + r.coal_pan_friction * \
        r.lateral_pressure_coefficient * gamma * h * h * L
    half = math.pi / (2 * co.sprocket_teeth)
    dia = math.hypot(co.chain_pitch_mm / 1000 / math.sin(half), co.chain_wire_diameter_mm / 1000 / math.cos(half))
    wrap = math.radians(co.wrap_angle_deg)
    t_g = dia / 2 * wrap * (G * q * (math.sin(wrap / 2) + r.coal_pan_friction * wrap / 2)
                            + r.coal_pan_friction * r.lateral_pressure_coefficient * gamma * h * h)
    f_z = w_e * L + w_c * L + t3 + t_g
    s_max = co.pretension_kn * 1e3 + w_e * L + w_c * L + t3
    return {"f_z": f_z, "p_el": f_z * v_j / dr.drive_efficiency, "s_max": s_max, "q": q, "q_peak": q_peak,
            "rate": rate}


def _pass(s):
    return run_pass(s, OperatingPoint.from_input_units(*SPEEDS))


def test_hand_calculation_matches_the_model_peak():
    s = _scenario()
    hand = _hand(s)
    r = _pass(s)
    assert r.steady_load_kg_per_m == pytest.approx(hand["q"], rel=1e-12)
    assert r.peak_power_w == pytest.approx(hand["p_el"], rel=5e-3)
    assert r.max_chain_tension_n == pytest.approx(hand["s_max"], rel=5e-3)


# ------------------------------------------------------------------------------ installed power
@pytest.mark.parametrize("side", [+1, -1])
def test_installed_power_warning_at_its_hand_threshold(side):
    s0 = _scenario()
    hand = _hand(s0)
    k, n_d = s0.drives.spare_power_coefficient, s0.drives.drive_count
    rated_kw = k * hand["p_el"] / n_d / 1e3 / (1 + side * MARGIN)  # side +1: peak exceeds the rating
    s = _scenario(drives={"drive_rated_power_kw": rated_kw})
    r = _pass(s)
    codes = [w.code for w in r.warnings]
    assert ("installed_power" in codes) == (side > 0)
    assert r.constraints.g_pow == pytest.approx(side * MARGIN / (1 - side * MARGIN), abs=6e-3)


# ------------------------------------------------------------------------------ chain strength
@pytest.mark.parametrize("side", [+1, -1])
def test_chain_strength_warning_at_its_hand_threshold(side):
    s0 = _scenario()
    hand = _hand(s0)
    co = s0.conveyor
    f_b = s0.limits.chain_safety_factor_min * hand["s_max"] / (co.chain_count * co.chain_load_share_factor)
    s = _scenario(conveyor={"chain_breaking_load_kn": f_b / 1e3 / (1 + side * MARGIN)})
    r = _pass(s)
    assert ("chain_strength" in [w.code for w in r.warnings]) == (side > 0)
    assert r.constraints.g_ten == pytest.approx(side * MARGIN / (1 - side * MARGIN), abs=6e-3)
    assert r.min_safety_factor == pytest.approx(s.limits.chain_safety_factor_min / (1 + r.constraints.g_ten), rel=1e-9)


# ------------------------------------------------------------------------------ trough capacity
@pytest.mark.parametrize("side", [+1, -1])
def test_trough_capacity_warning_at_its_hand_threshold(side):
    hand = _hand(_scenario())
    s = _scenario(conveyor={"trough_capacity_kg_per_m": hand["q_peak"] / (1 + side * MARGIN)})
    r = _pass(s)
    assert ("trough_capacity" in [w.code for w in r.warnings]) == (side > 0)
    assert r.peak_load_kg_per_m == pytest.approx(hand["q_peak"], rel=5e-4)  # the grid at Δx = 0.25 m: 2e-4
    assert r.constraints.g_cap == pytest.approx(side * MARGIN, abs=6e-4)
    assert r.steady_load_kg_per_m == pytest.approx(hand["q"], rel=1e-12)  # reported beside it


# ------------------------------------------------------------------------------ drum loading
def _drum_capacity_by_quadrature(s, n_r_per_min):
    """ρ_b V_i(n) [kg/s] from (19)–(20) by numerical quadrature (independent of cutting.py)."""
    sh = s.shearer
    lead = math.pi * sh.vane_diameter_mm / 1000 * math.tan(math.radians(sh.vane_helix_angle_deg))
    phi = math.radians(sh.coal_vane_friction_deg)

    def integrand(r):
        alpha = math.atan(lead / (2 * math.pi * r))
        return r * r * math.sin(alpha) * math.cos(alpha + phi) / math.cos(phi)

    area, _ = quad(integrand, sh.hub_diameter_mm / 2000, sh.vane_diameter_mm / 2000)
    return s.coal.bulk_density_kg_per_m3 * math.radians(sh.filled_angle_deg) * 2 * math.pi * n_r_per_min / 60 * area


@pytest.mark.parametrize("side", [+1, -1])
def test_drum_loading_warning_at_its_hand_threshold(side):
    s0 = _scenario()
    hand = _hand(s0)
    drum_rate = hand["rate"] * max(s0.shearer.front_drum_share, 1 - s0.shearer.front_drum_share)
    cap_at_180 = _drum_capacity_by_quadrature(s0, SPEEDS[2])
    filled = 180.0 * drum_rate / cap_at_180 / (1 + side * MARGIN)  # capacity ∝ filled angle
    s = _scenario(shearer={"filled_angle_deg": filled})
    r = _pass(s)
    assert r.drum_capacity_kg_per_s == pytest.approx(_drum_capacity_by_quadrature(s, SPEEDS[2]), rel=1e-6)
    assert ("drum_loading" in [w.code for w in r.warnings]) == (side > 0)
    assert r.constraints.g_drum == pytest.approx(side * MARGIN, rel=1e-6)


# ------------------------------------------------------------------------------ fast evaluator, every profile
@pytest.mark.parametrize("profile", ["physical", "paper_faithful"])
def test_fast_evaluator_constraints_equal_the_pass_on_every_profile(profile):
    from scraperflow.scenario import apply_profile

    s = apply_profile(_scenario(drives={"drive_rated_power_kw": 300.0}, conveyor={"chain_breaking_load_kn": 1500.0}),
                      profile)
    r = _pass(s)
    b = evaluate_batch(s, *(np.array(SPEEDS) / 60.0))
    assert b.constraints.g_drum[0] == pytest.approx(r.constraints.g_drum, rel=1e-12)
    # g_cap: front tracking's point source at the zone's centroid against the grid's zone deposit: 0.19 % at the
    # tail, where the zone shrinks (the hand value of the trough test above)
    assert b.constraints.g_cap[0] + 1 == pytest.approx(r.constraints.g_cap + 1, rel=3e-3)
    # g_pow and g_ten carry the profile's factors (k, η, the split); fast and dynamic agree to V8
    assert b.constraints.g_pow[0] + 1 == pytest.approx(r.constraints.g_pow + 1, rel=1e-3)
    assert b.constraints.g_ten[0] + 1 == pytest.approx(r.constraints.g_ten + 1, rel=1e-3)
    assert r.constraints.g_pow > 0 and r.constraints.g_ten > 0  # both exceeded: the factors matter


# ------------------------------------------------------------------------------ constraints bind in optimize
def _optimum(s):
    res = optimize_speeds(s, population_size=40, generations=40, seed=3)
    return res


@pytest.mark.parametrize("switch,section,key,value,name", [
    ("use_power_constraint", "drives", "drive_rated_power_kw", 300.0, "g_pow"),
    ("use_tension_constraint", "conveyor", "chain_breaking_load_kn", 2000.0, "g_ten"),
    ("use_capacity_constraint", "conveyor", "trough_capacity_kg_per_m", 300.0, "g_cap"),
    ("use_drum_constraint", "shearer", "filled_angle_deg", 100.0, "g_drum"),
])
def test_each_constraint_binds_at_the_minimum_energy_point(switch, section, key, value, name):
    """With the limit tightened, the unconstrained minimum-energy point violates it, and the
    optimiser's minimum-energy point C sits on the constraint (g ≈ 0) instead."""
    free = _optimum(_scenario())
    s = _scenario(limits={switch: True}, **{section: {key: value}})
    fc = free.points.c
    x_free = [[fc.haulage_speed_m_per_min, fc.chain_speed_m_per_min, fc.drum_speed_r_per_min]]
    b = evaluate_batch(s, *(np.array(x_free[0]) / 60.0))
    assert b.response(name)[0] > 0.02  # the free optimum is infeasible under the tightened limit
    res = _optimum(s)
    c = res.points.c
    assert c.feasible
    assert -0.02 < c.constraints[name] <= 0.0
    assert c.energy_j > fc.energy_j  # the constraint costs energy
