"""The fast pass: a one-piece path by front tracking (MODEL §3.6), every closure (docs/model.md §3.5, §12 V20, V22, V25).

Reference: a C = 1 Godunov solver of the flight-spill flux written for these tests (the
``spill_reference`` fixture of conftest.py: exact shift plus spill correction, deposits on the v_j
characteristic over the loading zones of coalflow/source.py), fed through the same pass assembly.
The V22 test against the project's own dynamic path is tests/validation/test_v22_fast_vs_dynamic_spill.py.
"""

import dataclasses

import numpy as np
import pytest

from scraperflow import cutting
from scraperflow.adapter import cut_params, mech_params
from scraperflow.coalflow.front_tracking import FrontTracking, Tracking
from scraperflow.coalflow.path import pass_pieces
from scraperflow.coalflow.transport import FlightSpill
from scraperflow.errors import UnsupportedSettingError
from scraperflow.model import evaluate_params_batch
from scraperflow.params import TransportModel
from scraperflow.scenario import case_study
from scraperflow.verify import TABLE8_POINTS, box_points

TOL = 1e-3  # V22: W within 0.1 %
#: §3.5 example closure: β = 0.8, M_e = M* + δ/2 = 133 kg/m (ρ_b 950 × b_p 1.0 × h_f 0.14).
CLOSURE = FlightSpill(0.8, 83.0, 100.0)
KINK = FlightSpill(0.82, 119.0, 0.0)  # δ = 0: the fan collapses to the level M* between two contacts


def _cut(spacing=12.0, closure=CLOSURE, sigma=-1, **kw):
    c = cut_params(case_study())
    return dataclasses.replace(c, drum_spacing_m=spacing, transport_model=TransportModel.FLIGHT_SPILL,
                               flight_spill=closure, directions=(sigma,), **kw)


def _rate(c, v_q):
    return cutting.mean_cutting_rate_kg_per_s(v_q, c.web_depth_m, c.mining_height_m, c.density_kg_per_m3,
                                              c.recovery_rate)


def _fast(c, p, pts, **kw):
    v = np.asarray(pts, dtype=float) / 60.0
    return evaluate_params_batch(c, p, *v.T, **kw)


def _relative_errors(reference_pass, c, p, sigma, pts):
    fast = _fast(c, p, pts).energy_j
    ref = [reference_pass(c, p, sigma, vq, vj, float(_rate(c, vq))).energy_j
           for vq, vj, _ in np.asarray(pts, dtype=float) / 60.0]
    return fast / np.array(ref) - 1.0


P = mech_params(case_study())


# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("spacing", [0.0, 12.0])
@pytest.mark.parametrize("sigma", [-1, 1])
@pytest.mark.parametrize("closure", [CLOSURE, KINK], ids=["smooth", "kink"])
def test_energy_matches_reference_solver_at_the_original_point(spill_reference, sigma, spacing, closure):
    err = _relative_errors(spill_reference, _cut(spacing, closure, sigma), P, sigma, [TABLE8_POINTS[3]])
    assert np.all(np.abs(err) <= TOL), err


@pytest.mark.slow
@pytest.mark.parametrize("spacing", [0.0, 12.0])
@pytest.mark.parametrize("sigma", [-1, 1])
def test_energy_matches_reference_solver_t8_and_random_points(spill_reference, sigma, spacing):
    """V22 against the reference solver: the Table-8 points and 20 random box points."""
    pts = box_points(np.random.default_rng(22 + sigma + int(spacing)), 20)
    err = _relative_errors(spill_reference, _cut(spacing, CLOSURE, sigma), P, sigma, pts)
    assert len(pts) >= 24
    assert np.all(np.isfinite(err)) and np.max(np.abs(err)) <= TOL, err


# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("clearance", [False, True])
@pytest.mark.parametrize("closure", [CLOSURE, KINK], ids=["smooth", "kink"])
@pytest.mark.parametrize("sigma", [-1, 1])
def test_mass_balance_of_the_pass_path(sigma, closure, clearance):
    """Cut = delivered + stored after every piece, to 1e-12; with the run-out the conveyor ends empty."""
    c = _cut(12.0, closure, sigma, clearance=clearance)
    v = box_points(np.random.default_rng(5), 30) / 60.0
    v = v[closure.surcharge_speed_ratio * v[:, 1] > sigma * v[:, 0]]
    ft = FrontTracking(c, P)
    state = ft.empty(v.shape[0])
    cut = delivered = 0.0
    for pc in pass_pieces(c, sigma, v[:, 0], v[:, 1]):
        out = ft.piece(state, pc)
        state = out.end_state
        cut, delivered = cut + out.cut_kg, delivered + out.delivered_kg
        assert np.max(np.abs(cut - delivered - ft.mass_kg(state)) / cut) <= 1e-12
    np.testing.assert_allclose(cut, _rate(c, v[:, 0]) * c.length_m / v[:, 0], rtol=1e-12)
    assert np.all(delivered > 0)  # coal did reach the head: the balance is not vacuous
    if clearance:
        assert np.max(ft.mass_kg(state) / cut) <= 1e-12


def test_mass_agrees_with_the_reference_solver_mid_pass(spill_reference):
    """The stored mass at times inside the pass against the reference grid (pieces split at those times)."""
    c = _cut(12.0, CLOSURE, 1)
    vq, vj = 6.0 / 60, 40.0 / 60
    ref = spill_reference(c, P, 1, vq, vj, float(_rate(c, vq)))
    ft = FrontTracking(c, P)
    state, t_prev, got = ft.empty(1), 0.0, []
    for t in ref.t_s[::97][1:]:
        state = ft.piece(state, dataclasses.replace(pass_pieces(c, 1, np.array([vq]), np.array([vj]))[0],
                                                    x_start_m=np.array([vq * t_prev]),
                                                    duration_s=np.array([t - t_prev])), assemble=False).end_state
        got.append(ft.mass_kg(state)[0])
        t_prev = t
    total = float(_rate(c, vq)) * c.length_m / vq
    assert np.max(np.abs(np.array(got) - ref.mass_kg[::97][1:])) <= 2e-3 * total


# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("xi", [1.0, 0.9])
@pytest.mark.parametrize("spacing", [0.0, 12.0])
@pytest.mark.parametrize("sigma", [-1, 1])
def test_reduces_to_the_constant_ratio(sigma, spacing, xi):
    """V20: β = ξ, M* = δ = 0 gives the constant-ratio pass (the same kernel with one segment; 1e-12)."""
    c = dataclasses.replace(_cut(spacing, FlightSpill.constant_ratio(xi), sigma), coal_velocity_ratio=xi)
    v = box_points(np.random.default_rng(20), 20)
    v = v[xi * v[:, 1] > sigma * v[:, 0]]
    spill = _fast(c, P, v)
    const = _fast(dataclasses.replace(c, transport_model=TransportModel.CONSTANT_RATIO), P, v)
    for name in ("energy_j", "peak_power_w", "max_chain_tension_n", "steady_load_kg_per_m"):
        a, b = getattr(spill, name), getattr(const, name)
        assert np.max(np.abs(a / b - 1)) <= 1e-12, name


def test_node_spacing_does_not_change_the_integrals():
    """Between events the load integrals are linear and F_z is affine in them and in the snake-bend
    section, which has a kink where it meets a face end: nodes every 0.5 m of shearer travel instead of
    5 m change W by < 1e-6 (2e-7 measured) and the peaks by < 1e-4."""
    c = dataclasses.replace(_cut(12.0, CLOSURE), directions=(1, -1))
    v = box_points(np.random.default_rng(3), 10)
    a = _fast(c, P, v)
    b = _fast(c, P, v, tracking=Tracking(max_node_dx_m=0.5))
    assert np.max(np.abs(a.energy_j / b.energy_j - 1)) <= 1e-6
    assert np.max(np.abs(a.peak_power_w / b.peak_power_w - 1)) <= 1e-4
    assert np.max(np.abs(a.max_chain_tension_n / b.max_chain_tension_n - 1)) <= 1e-4


def test_the_spill_changes_the_energy_so_the_comparison_can_fail():
    """Flight spill against the constant ratio at ξ = 1: far more than the V22 tolerance apart."""
    for sigma in (-1, 1):
        spill = _fast(_cut(12.0, CLOSURE, sigma), P, TABLE8_POINTS).energy_j
        const = _fast(_cut(12.0, FlightSpill.constant_ratio(1.0), sigma), P, TABLE8_POINTS).energy_j
        assert np.all(np.abs(spill / const - 1) > 10 * TOL)


def test_both_directions_are_the_mean_of_each():
    c = _cut(12.0)
    both = _fast(dataclasses.replace(c, directions=(1, -1)), P, TABLE8_POINTS).energy_j
    each = [_fast(dataclasses.replace(c, directions=(s,)), P, TABLE8_POINTS).energy_j for s in (1, -1)]
    np.testing.assert_allclose(both, np.mean(each, axis=0), rtol=1e-12)


def test_infeasible_with_the_chain_is_nan_where_beta_vj_le_vq():
    c = _cut(12.0, CLOSURE, 1)
    got = evaluate_params_batch(c, P, [6 / 60, 6 / 60], [7 / 60, 40 / 60], [35 / 60, 35 / 60])  # β v_j = 5.6 < 6
    assert np.isnan(got.energy_j[0]) and np.isfinite(got.energy_j[1]) and got.constraints.g_cap[0] == 10.0


def test_clearance_is_honoured_and_adds_the_run_out():
    """The run-out piece: more energy than the pass alone, by at least the no-load energy of (L + 2Δx)/(β v_j)."""
    c = _cut(12.0)
    v = TABLE8_POINTS
    base = _fast(c, P, v)
    clear = _fast(dataclasses.replace(c, clearance=True), P, v)
    assert np.all(clear.energy_j > base.energy_j) and np.all(clear.duration_s > base.duration_s)
    run_out = (c.length_m + 0.5) / (CLOSURE.surcharge_speed_ratio * v[:, 1] / 60.0)
    np.testing.assert_allclose(clear.duration_s - base.duration_s, run_out, rtol=1e-12)


@pytest.mark.parametrize("field, change", [
    ("coal.loss_coefficient_per_m", {"loss_per_m": 5e-4}),
    ("shearer.pulsation", {"pulsation": True}),
])
def test_refuses_what_it_cannot_honour_by_name(field, change):
    c = dataclasses.replace(_cut(12.0), **change)
    with pytest.raises(UnsupportedSettingError) as exc:
        evaluate_params_batch(c, P, [6 / 60], [40 / 60], [35 / 60])
    assert field in str(exc.value)


def test_batch_is_independent_of_chunking_and_order():
    """Chunks of similar v_j/v_q: every row as when evaluated alone (1e-12)."""
    c = dataclasses.replace(_cut(12.0), directions=(1, -1))
    v = box_points(np.random.default_rng(7), 40) / 60.0
    big = evaluate_params_batch(c, P, *v.T)  # one chunk of the default size
    small = evaluate_params_batch(c, P, *v[::-1].T, chunk=3)
    for name in ("energy_j", "peak_power_w", "max_chain_tension_n", "mean_power_w"):
        a, b = getattr(big, name), getattr(small, name)[::-1]
        assert np.max(np.abs(a / b - 1)) <= 1e-12, name
    alone = [evaluate_params_batch(c, P, *row[:, None]).energy_j[0] for row in v[:5]]
    assert np.max(np.abs(big.energy_j[:5] / np.array(alone) - 1)) <= 1e-12
    with pytest.raises(ValueError, match="chunk"):
        evaluate_params_batch(c, P, *v.T, chunk=0)
