"""Chain reversal (v_j < 0) in both load providers, by mirror symmetry (coalflow/reversal.py; docs/model.md §3.6).

The reversed piece on a face is the forward piece at |v_j| on the face seen from the other end
(x′ = L − x, σ′ = −σ, inclination −a, head and tail drives swapped); the coal the reversed
chain carries past the tail leaves the model there, counted as lost, never as delivered.
The mirrored problems below are built by hand (loads, pieces, mechanics), not by the module.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from scraperflow.adapter import cut_params, mech_params
from scraperflow.coalflow import reversal
from scraperflow.coalflow.dynamic import FiniteVolumes
from scraperflow.coalflow.front_tracking import FrontLoad, FrontTracking
from scraperflow.coalflow.grid import Grid
from scraperflow.coalflow.path import LoadProvider, Piece, pass_pieces
from scraperflow.errors import InfeasibleSpeedError, UnsupportedSettingError
from scraperflow.params import SpillDispersion
from scraperflow.scenario import case_study

CASES = {m: (cut_params(case_study(m)), mech_params(case_study(m))) for m in ("constant_ratio", "flight_spill")}
C, P = CASES["flight_spill"]
L = C.length_m
PROVIDERS = {"finite_volumes": FiniteVolumes, "front_tracking": FrontTracking}
V_J = 0.65  # [m/s]

# a piecewise-constant load: 0 up to 100 m, 300 kg/m to 250 m, 150 kg/m to the head (coal at the head end)
EDGES, LEVELS = (100.0, 250.0), (0.0, 300.0, 150.0)


def _load(provider, edges, levels):
    """The load ``levels`` between ``edges`` in the provider's representation (one row)."""
    if isinstance(provider, FrontTracking):
        return FrontLoad(np.array([edges], dtype=float), np.array([levels], dtype=float),
                         np.array([len(edges)]), L)
    x = Grid.uniform(L, C.dx_m).centres_m
    return np.asarray(levels, dtype=float)[np.searchsorted(edges, x)][None, :]


def _mirrored_load(provider):
    """The same load seen from the head, written out by hand: 150 kg/m to 90 m, 300 to 240 m, then 0."""
    if isinstance(provider, FrontTracking):  # the empty tail in front of the coal is a front at 0
        return _load(provider, (0.0, 90.0, 240.0), (0.0, 150.0, 300.0, 0.0))
    return _load(provider, (90.0, 240.0), (150.0, 300.0, 0.0))


def _totals(out):
    t = out.assembled.totals
    return np.array([t.energy_j[0], t.no_load_energy_j[0], t.peak_electrical_power_w[0], t.max_chain_tension_n[0],
                     t.max_pretension_shift_n[0]])


@pytest.mark.parametrize("model", sorted(CASES))
@pytest.mark.parametrize("name", sorted(PROVIDERS))
def test_a_reversed_piece_is_the_forward_piece_on_the_mirrored_face(name, model):
    """Load, cut, delivered/past the tail, lost, energy, power, tension: equal to round-off (a 6° face, cutting)."""
    c, p = CASES[model]
    prov = PROVIDERS[name](c, p)
    knots = ((0.0, 0.3), (150.0, 1.0), (L, 1.0))  # an asymmetric web: mirrored knots matter
    rev = Piece.of(-1, 220.0, 0.08, -V_J, 400.0, 1000.0, knots, 0.6)
    out = prov.piece(_load(prov, EDGES, LEVELS), rev)

    p_m = replace(p, inclination_rad=-p.inclination_rad, head_drive_count=p.drive_count - p.head_drive_count)
    prov_m = PROVIDERS[name](c, p_m)
    fwd = Piece.of(1, L - 220.0, 0.08, V_J, 400.0, 1000.0, tuple((L - x, w) for x, w in knots), 0.6)
    ref = prov_m.piece(_mirrored_load(prov_m), fwd)

    assert p.inclination_rad > 0.1 and ref.delivered_kg[0] > 1e4  # inclined, and coal does pass the tail
    np.testing.assert_allclose(out.cut_kg, ref.cut_kg, rtol=1e-12)
    np.testing.assert_array_equal(out.delivered_kg, 0.0)  # nothing is delivered at the head
    np.testing.assert_allclose(out.past_tail_kg, ref.delivered_kg, rtol=1e-12)
    np.testing.assert_allclose(out.lost_kg, ref.lost_kg + ref.delivered_kg, rtol=1e-12)
    np.testing.assert_allclose(out.peak_load_kg_per_m, ref.peak_load_kg_per_m, rtol=1e-12)
    np.testing.assert_allclose(_totals(out), _totals(ref), rtol=1e-12)
    m_out, m_ref = prov.profile(out.end_state), prov_m.profile(ref.end_state)[:, ::-1]
    np.testing.assert_allclose(m_out, m_ref, rtol=0, atol=1e-9 * m_ref.max())
    np.testing.assert_allclose(prov.mass_kg(out.end_state), prov_m.mass_kg(ref.end_state), rtol=1e-12)


def _path(prov, c, *, reverse_s=300.0, forward_s=800.0, v_rev=-V_J):
    """A forward cut (half a pass against the chain), a reversed idle piece, forward again (idle)."""
    (cut,) = pass_pieces(c, -1, np.array([0.1]), np.array([V_J]))
    half = replace(cut, duration_s=cut.duration_s / 2)
    t1 = float(half.duration_s[0])
    xs = L - 0.1 * t1
    rev = replace(Piece.of(-1, xs, 0.0, v_rev, reverse_s, t1), chain_travel_m=np.array([V_J * t1]))
    fwd = replace(Piece.of(-1, xs, 0.0, V_J, forward_s, t1 + reverse_s),
                  chain_travel_m=np.array([V_J * t1 + abs(v_rev) * reverse_s]))  # ∫|v_j| dt keeps increasing
    state, outs = prov.empty(1), []
    for pc in (half, rev, fwd):
        out = prov.piece(state, pc)
        outs.append(out)
        state = out.end_state
    return outs, state


@pytest.mark.parametrize("model", sorted(CASES))
def test_both_providers_agree_on_a_path_with_a_reversal(model):
    """W, peak power and maximum tension of every piece and of the path within 1e-3 at Δx = 0.25 m."""
    c, p = CASES[model]
    fv, _ = _path(FiniteVolumes(c, p), c)
    ft, _ = _path(FrontTracking(c, p), c)
    for a, b in zip(fv, ft):
        np.testing.assert_allclose(_totals(b)[[0, 2, 3]], _totals(a)[[0, 2, 3]], rtol=1e-3)
    w_fv, w_ft = (sum(_totals(o)[0] for o in outs) for outs in (fv, ft))
    assert abs(w_ft - w_fv) <= 1e-3 * w_fv
    # the coal past the tail: the finite volumes smear the front that runs to the tail (see docs/model.md §3.6)
    np.testing.assert_allclose(ft[1].past_tail_kg, fv[1].past_tail_kg, rtol=2.5e-2)


@pytest.mark.parametrize("name", sorted(PROVIDERS))
def test_mass_balance_across_a_reversal_counts_the_tail_as_lost(name):
    prov = PROVIDERS[name](C, P)
    outs, end = _path(prov, C, forward_s=200.0)
    cut, dl, lost = (sum(getattr(o, f)[0] for o in outs) for f in ("cut_kg", "delivered_kg", "lost_kg"))
    on = prov.mass_kg(end)[0]
    assert on > 1e4 and outs[1].past_tail_kg[0] > 1e3  # coal left on the conveyor and past the tail
    assert abs(cut - dl - on - lost) <= 1e-12 * cut
    assert outs[1].delivered_kg[0] == 0.0 and lost == pytest.approx(outs[1].past_tail_kg[0], rel=1e-15)
    assert outs[0].past_tail_kg[0] == 0.0 and outs[2].past_tail_kg[0] == 0.0


def test_mass_balance_with_loss_on_the_finite_volumes():
    """Lost = the k_d loss plus the coal past the tail; the balance holds to 1e-12."""
    c = replace(C, loss_per_m=2e-4)
    prov = FiniteVolumes(c, P)
    outs, end = _path(prov, c, forward_s=200.0)
    cut, dl, lost = (sum(getattr(o, f)[0] for o in outs) for f in ("cut_kg", "delivered_kg", "lost_kg"))
    assert abs(cut - dl - prov.mass_kg(end)[0] - lost) <= 1e-12 * cut
    assert outs[1].lost_kg[0] > outs[1].past_tail_kg[0] > 0.0


@pytest.mark.parametrize("name", sorted(PROVIDERS))
def test_reversing_a_loaded_chain_delivers_only_what_did_not_pass_the_tail(name):
    """Constant ratio ξ = 1: the reversed chain carries exactly the coal within |v_j| T of the tail past it."""
    c, p = CASES["constant_ratio"]
    prov = PROVIDERS[name](c, p)
    v, T = 0.5, 200.0  # 100 m = 400 cells: the finite volumes' exact shift at C = 1
    start = _load(prov, EDGES, LEVELS)
    rev = prov.piece(start, Piece.of(-1, 170.0, 0.0, -v, T))
    expected_tail = 300.0 * (c.coal_velocity_ratio * v * T - EDGES[0])  # 0 up to 100 m, then 300 kg/m
    np.testing.assert_allclose(rev.past_tail_kg, expected_tail, rtol=1e-12)
    out = prov.piece(rev.end_state, Piece.of(-1, 170.0, 0.0, V_J, 600.0, T))  # run the conveyor empty
    assert prov.mass_kg(out.end_state)[0] <= 1e-9
    np.testing.assert_allclose(out.delivered_kg, prov.mass_kg(start) - expected_tail, rtol=1e-12)


@pytest.mark.parametrize("name", sorted(PROVIDERS))
def test_empty_chain_power_is_symmetric_on_a_level_face_and_not_on_an_inclined_one(name):
    """Level: reversed = forward (the snake bend centred on the face: a bend nearer one end meets a different
    strand tension in each running direction, which is physics, not asymmetry). Head uphill (a > 0): the return
    strand climbs when reversed, so the tensions entering the wheels and bends, and with them the empty-chain
    power, are higher; the reversed loaded chain runs its coal downhill and needs less power."""
    x_s = 0.5 * (L - P.snake_length_m)  # σ = −1: the bend [x_s, x_s + L_b] centred on the face

    def power(p, v, state=None, T=60.0):
        prov = PROVIDERS[name](C, p)
        out = prov.piece(prov.empty(1) if state is None else state(prov), Piece.of(-1, x_s, 0.0, v, T))
        return _totals(out)

    level = replace(P, inclination_rad=0.0)
    np.testing.assert_allclose(power(level, -V_J)[:3], power(level, V_J)[:3], rtol=1e-12)
    assert P.inclination_rad > 0  # a = +6°: the head uphill
    T = 10.0
    fwd, rev = power(P, V_J, T=T), power(P, -V_J, T=T)
    # empty chain: the gravity of the two strands cancels, but reversed the return strand climbs (w_e with
    # + sin a), S2 rises by 2 q1 g L sin a and every wheel and bend loss that scales with tension with it
    assert rev[0] > fwd[0] * (1 + 1e-2)
    loaded = lambda prov: _load(prov, (0.0,), (0.0, 250.0))  # noqa: E731  250 kg/m over the whole face
    fwd_l, rev_l = power(P, V_J, loaded, T), power(P, -V_J, loaded, T)
    # loaded: the coal runs downhill, g M (f1 cos a − sin a) instead of + sin a: 2 g sin a ∫M dx less, to first
    # order (the mean ∫M dx over T: 250 kg/m less the |v_j| T/2 that has left at the inflow end)
    coal = 2 * 9.81 * math.sin(P.inclination_rad) * 250.0 * (L - V_J * T / 2) * V_J * T / P.drive_efficiency
    ratio = ((fwd_l[0] - rev_l[0]) - (fwd[0] - rev[0])) / coal
    assert 1.0 < ratio < 1.1  # measured 1.056: the wheel and bend losses on the coal's tension


@pytest.mark.parametrize("name", sorted(PROVIDERS))
def test_mixed_signs_and_a_stopped_chain_are_refused_by_name(name):
    prov = PROVIDERS[name](C, P)
    assert isinstance(prov, LoadProvider)
    state = prov.empty(2)
    for v in ([-V_J, V_J], [-V_J, 0.0], [-V_J, math.nan]):
        with pytest.raises(InfeasibleSpeedError, match="chain_speed_m_per_min"):
            prov.piece(state, Piece.of(-1, 170.0, 0.0, v, 10.0))
    with pytest.raises(InfeasibleSpeedError, match="chain_speed_m_per_min"):
        prov.piece(state, Piece.of(-1, 170.0, 0.0, 0.0, 10.0))


def test_settings_a_reversal_cannot_honour_are_refused_by_name():
    steep = replace(P, inclination_rad=math.radians(25.0))  # reversed: the loaded strand 25° downhill
    for prov in (FiniteVolumes(C, steep), FrontTracking(C, steep)):
        with pytest.raises(UnsupportedSettingError, match="face.inclination_deg"):
            prov.piece(prov.empty(1), Piece.of(-1, 170.0, 0.0, -V_J, 10.0))
    comp = replace(C, flight_spill=replace(C.flight_spill, dispersion=SpillDispersion.COMPARTMENT))
    prov = FiniteVolumes(comp, P)
    with pytest.raises(UnsupportedSettingError, match="coal.spill_dispersion"):
        prov.piece(prov.empty(1), Piece.of(-1, 170.0, 0.0, -V_J, 10.0))


def test_the_mirror_of_a_piece_and_of_the_mechanics():
    pc = replace(Piece.of(-1, [30.0, 200.0], 0.05, -V_J, 10.0, 5.0, ((0.0, 0.0), (50.0, 1.0))),
                 chain_travel_m=np.array([7.0, 8.0]))
    m = reversal.mirror_piece(pc, L)
    assert m.direction == 1 and m.web_knots == ((L - 50.0, 1.0), (L, 0.0))
    np.testing.assert_array_equal(m.x_start_m, [L - 30.0, L - 200.0])
    np.testing.assert_array_equal(m.chain_speed_m_per_s, V_J)
    np.testing.assert_array_equal(m.chain_travel_m, [7.0, 8.0])  # the clock ∫|v_j| dt is not mirrored
    q = reversal.mirror_mech(P)
    assert q.inclination_rad == -P.inclination_rad and q.head_drive_count == P.drive_count - P.head_drive_count
    assert reversal.mirror_mech(q) == P
    for name, cls in PROVIDERS.items():  # the state mirror is an involution
        prov = cls(C, P)
        s = _load(prov, EDGES, LEVELS)
        np.testing.assert_allclose(prov.profile(prov.mirror(prov.mirror(s))), prov.profile(s))


@pytest.mark.parametrize("model", sorted(CASES))
@pytest.mark.parametrize("name", sorted(PROVIDERS))
def test_a_reversed_piece_split_in_two_equals_the_whole(name, model):
    """The load carried from one reversed piece to the next (twice through the state mirror) loses nothing."""
    c, p = CASES[model]
    prov = PROVIDERS[name](c, p)
    start = _load(prov, EDGES, LEVELS)
    whole = prov.piece(start, Piece.of(1, 120.0, 0.05, -V_J, 240.0, 0.0, ((0.0, 1.0), (L, 1.0))))
    a = prov.piece(start, Piece.of(1, 120.0, 0.05, -V_J, 120.0, 0.0, ((0.0, 1.0), (L, 1.0))))
    b = prov.piece(a.end_state, Piece.of(1, 126.0, 0.05, -V_J, 120.0, 120.0, ((0.0, 1.0), (L, 1.0))))
    np.testing.assert_allclose(a.past_tail_kg + b.past_tail_kg, whole.past_tail_kg, rtol=1e-9)
    np.testing.assert_allclose(a.cut_kg + b.cut_kg, whole.cut_kg, rtol=1e-12)
    np.testing.assert_allclose(prov.mass_kg(b.end_state), prov.mass_kg(whole.end_state), rtol=1e-9)
    m_w, m_b = prov.profile(whole.end_state), prov.profile(b.end_state)
    assert np.abs(m_b - m_w).sum() * c.dx_m <= 1e-6 * prov.mass_kg(whole.end_state)[0]


def test_the_observers_of_the_finite_volumes_see_the_real_face():
    seen = []
    prov = FiniteVolumes(C, P, observer=lambda t, states: seen.append((np.asarray(t)[-1], np.array(states[-1]))))
    out = prov.piece(_load(prov, EDGES, LEVELS), Piece.of(-1, 170.0, 0.0, -V_J, 50.0, 10.0))
    t_last, m_last = seen[-1]
    assert t_last == pytest.approx(60.0)
    np.testing.assert_array_equal(m_last, out.end_state[0])
    # the front of the coal moved |v_j| t = 32.5 m toward the tail (to 67.5 m, no further); the head end empty
    assert m_last[int(75.0 / C.dx_m)] > 0 and m_last[int(65.0 / C.dx_m)] == 0 and m_last[-1] == 0


def test_front_tracking_reverses_a_batch_as_one_row_at_a_time():
    """Rows with different loads (coal at the head in one, not in the other) and speeds, batched or alone."""
    prov = FrontTracking(C, P)
    start = FrontLoad(np.array([[100.0, 250.0], [50.0, 120.0]]), np.array([[0.0, 300.0, 150.0], [0.0, 200.0, 0.0]]),
                      np.array([2, 2]), L)
    rev = Piece.of(-1, [250.0, 140.0], 0.08, [-0.4, -0.8], [200.0, 120.0], [900.0, 2000.0], ((0.0, 1.0), (L, 1.0)))
    both = prov.piece(start, rev)
    assert both.past_tail_kg[0] == 0 < both.past_tail_kg[1]  # row 0 has coal at the head, row 1 reaches the tail
    for r in range(2):
        one = FrontLoad(start.positions_m[r:r + 1], start.states_kg_per_m[r:r + 1], start.count[r:r + 1], L)
        alone = prov.piece(one, rev.take(np.array([r])))
        np.testing.assert_allclose(both.past_tail_kg[r], alone.past_tail_kg[0], rtol=1e-12)
        np.testing.assert_allclose(_totals_row(both, r), _totals_row(alone, 0), rtol=1e-12)
        np.testing.assert_allclose(prov.profile(both.end_state)[r], prov.profile(alone.end_state)[0], atol=1e-9)


def _totals_row(out, r):
    t = out.assembled.totals
    return np.array([t.energy_j[r], t.peak_electrical_power_w[r], t.max_chain_tension_n[r]])
