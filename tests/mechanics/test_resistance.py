"""Each resistance term against a hand calculation with its inputs written out (docs/model.md §4)."""

import math

import numpy as np
import pytest

from scraperflow.mechanics import resistance as rz

G = 9.81
A = math.radians(6.0)  # case face inclination, uphill
Q1, F, F1, LAM = 160.0, 0.35, 0.46, 0.35
GAMMA = 950.0 * G


def test_return_strand_hand_calculation():
    # w_e = q1 g (f cos a − sin a) = 160·9.81·(0.35·0.994522 − 0.104528) = 382.28 N/m
    hand = 160 * 9.81 * (0.35 * 0.9945219 - 0.1045285)
    assert hand == pytest.approx(382.28, abs=0.01)
    assert rz.return_strand_resistance_n_per_m(chain_mass_kg_per_m=Q1, chain_pan_friction=F,
                                               inclination_rad=A) == pytest.approx(hand, rel=1e-6)
    # downhill conveying (a < 0) makes the return strand run uphill
    assert rz.return_strand_resistance_n_per_m(chain_mass_kg_per_m=Q1, chain_pan_friction=F, inclination_rad=-A) == \
        pytest.approx(160 * 9.81 * (0.35 * 0.9945219 + 0.1045285), rel=1e-6)


def test_loaded_strand_hand_calculation():
    # M = 482.57 kg/m, bed height h = min(482.57/(950·1.0), 0.37) = 0.37 m (capped)
    h = rz.bed_height_m(482.57, bulk_density_kg_per_m3=950.0, pan_inner_width_m=1.0, cap_height_m=0.37)
    assert h == pytest.approx(0.37)
    assert rz.bed_height_m(190.0, bulk_density_kg_per_m3=950.0, pan_inner_width_m=1.0, cap_height_m=0.37) == \
        pytest.approx(0.2)
    # chain: 160·9.81·(0.35·0.994522 + 0.104528) = 710.42; coal: 9.81·482.57·(0.46·0.994522 + 0.104528) = 2660.56
    # wall: 0.46·0.35·9319.5·0.37² = 205.41  → w_l = 3576.4 N/m
    chain = 160 * 9.81 * (0.35 * 0.9945219 + 0.1045285)
    coal = 9.81 * 482.57 * (0.46 * 0.9945219 + 0.1045285)
    wall = 0.46 * 0.35 * 950 * 9.81 * 0.37**2
    assert (chain, coal, wall) == pytest.approx((710.42, 2660.56, 205.41), abs=0.01)
    got = rz.loaded_strand_resistance_n_per_m(482.57, h, chain_mass_kg_per_m=Q1, chain_pan_friction=F,
                                              coal_pan_friction=F1, inclination_rad=A,
                                              lateral_pressure_coefficient=LAM, unit_weight_n_per_m3=GAMMA)
    assert got == pytest.approx(chain + coal + wall, rel=1e-6)


def test_coal_resistance_from_integrals():
    # T3 = g (f1 cos a + sin a) ∫M + f1 λ γ ∫h²; ∫M = 1e5 kg, ∫h² = 20 m³
    hand = 9.81 * (0.46 * 0.9945219 + 0.1045285) * 1e5 + 0.46 * 0.35 * 950 * 9.81 * 20.0
    got = rz.coal_resistance_n(1e5, 20.0, coal_pan_friction=F1, inclination_rad=A, lateral_pressure_coefficient=LAM,
                               unit_weight_n_per_m3=GAMMA)
    assert got == pytest.approx(hand, rel=1e-6)
    arr = rz.coal_resistance_n(np.array([0.0, 1e5]), np.array([0.0, 20.0]), coal_pan_friction=F1, inclination_rad=A,
                               lateral_pressure_coefficient=LAM, unit_weight_n_per_m3=GAMMA)
    np.testing.assert_allclose(arr, [0.0, hand], rtol=1e-6)


def test_snake_bend_geometry_v10():
    # α_b = 2 arcsin √(0.8·sin(0.5°)/(2·1.75)) = 0.089352 rad; e^{2·0.35·α_b} − 1 = 0.064544
    alpha = rz.snake_bend_angle_rad(advance_step_m=0.8, inter_pan_angle_rad=math.radians(1.0), pan_length_m=1.75)
    assert alpha == pytest.approx(0.089352, rel=1e-5)
    assert rz.capstan_excess(0.35, 2 * alpha) == pytest.approx(0.064544, rel=1e-5)
    # two arcs of radius R = l/(2 sin(α′/2)) with offset b_w = 4R sin²(α_b/2): the geometry closes
    r = 1.75 / (2 * math.sin(math.radians(0.5)))
    assert 4 * r * math.sin(alpha / 2) ** 2 == pytest.approx(0.8, rel=1e-12)
    assert 2 * r * alpha == pytest.approx(17.9, abs=0.05)
    with pytest.raises(ValueError):
        rz.snake_bend_angle_rad(advance_step_m=1e4, inter_pan_angle_rad=0.05, pan_length_m=1.0)


def test_snake_and_vertical_bend_resistance_hand():
    # F = T (e^{2 f α_b} − 1) with T = 500 kN: 500e3·0.064544 = 32272 N
    alpha = 0.0893520
    assert rz.snake_bend_resistance_n(500e3, chain_pan_friction=0.35, bend_angle_rad=alpha) == \
        pytest.approx(500e3 * math.expm1(0.7 * alpha), rel=1e-12)
    assert rz.snake_bend_resistance_n(500e3, chain_pan_friction=0.35, bend_angle_rad=alpha) == pytest.approx(32272, abs=2)
    # F9 = S (e^{f β_v} − 1) = 50 kN·(e^{0.035} − 1) = 1780.99 N
    assert rz.vertical_bend_resistance_n(50e3, chain_pan_friction=0.35, vertical_bend_angle_rad=0.1) == \
        pytest.approx(1780.985, abs=1e-3)


def test_bend_section_behind_the_shearer():
    lo, hi = rz.bend_section_m(np.array([100.0, 320.0]), direction=-1, snake_length_m=50.0, length_m=340.0)
    np.testing.assert_allclose(lo, [100.0, 320.0])
    np.testing.assert_allclose(hi, [150.0, 340.0])
    lo, hi = rz.bend_section_m(np.array([30.0, 200.0]), direction=1, snake_length_m=50.0, length_m=340.0)
    np.testing.assert_allclose(lo, [0.0, 150.0])
    np.testing.assert_allclose(hi, [30.0, 200.0])
    with pytest.raises(ValueError):
        rz.bend_section_m(1.0, direction=0, snake_length_m=50.0, length_m=340.0)


def test_pan_by_pan_forms_match_their_joint_recursions():
    """(46) and the corrected (50)–(51) equal the per-joint Euler–Eytelwein recursion."""
    s_e, t_c, f, ang, n = 4e5, 1200.0, 0.35, math.radians(1.0), 10
    # horizontal (46): n+1 joints, straight pans between them; extra over n straight pans
    s = s_e
    for _ in range(n):
        s = s * math.exp(f * ang) + t_c
    s = s * math.exp(f * ang)
    extra_h = s - s_e - n * t_c
    assert rz.horizontal_bend_pan_by_pan_n(s_e, t_c, chain_pan_friction=f, inter_pan_angle_rad=ang, n_pans=n) == \
        pytest.approx(extra_h, rel=1e-12)
    # vertical (48): S_k = S_{k−1} e^{fᾱ} + T_C for k = 1..n
    s = s_e
    for _ in range(n):
        s = s * math.exp(f * ang) + t_c
    assert rz.vertical_bend_pan_by_pan_n(s_e, t_c, chain_pan_friction=f, mean_joint_angle_rad=ang, n_pans=n) == \
        pytest.approx(s - s_e - n * t_c, rel=1e-12)


def test_discharge_wheel_coal_hand():
    # T_g = R1 α_w [g M_L (sin(α_w/2) + f1 α_w/2) + f1 λ γ h²], D = 0.68485 m, α_w = π, M_L = 482.57, h = 0.37
    r1, aw = 0.68485 / 2, math.pi
    hand = r1 * aw * (9.81 * 482.57 * (1.0 + 0.46 * aw / 2) + 0.46 * 0.35 * 950 * 9.81 * 0.37**2)
    got = rz.discharge_wheel_coal_resistance_n(482.57, 0.37, sprocket_diameter_m=0.68485, wrap_angle_rad=aw,
                                               coal_pan_friction=F1, lateral_pressure_coefficient=LAM,
                                               unit_weight_n_per_m3=GAMMA)
    assert got == pytest.approx(hand, rel=1e-12)
    assert got == pytest.approx(8.99e3, rel=0.01)
    assert rz.plate_height_m(np.array([0.0, 3.0]), plate_height_m=0.37).tolist() == [0.0, 0.37]
