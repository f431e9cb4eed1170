"""The one path model (coalflow/path.py): pieces, the pass as a path, and the two load providers."""

import dataclasses

import numpy as np
import pytest

from scraperflow.adapter import cut_params, mech_params
from scraperflow.coalflow.dynamic import FiniteVolumes
from scraperflow.coalflow.front_tracking import FrontTracking
from scraperflow.coalflow.history import slowest_coal_speed_m_per_s
from scraperflow.coalflow.path import LoadProvider, Piece, pass_pieces, row_path_pieces
from scraperflow.errors import UnsupportedSettingError
from scraperflow.scenario import case_study

S = case_study()
C, P = cut_params(S), mech_params(S)


def test_piece_broadcasts_and_takes_rows():
    pc = Piece.of(-1, 340.0, [0.1, 0.08], 0.7, [3400.0, 4250.0], 0.0, ((0.0, 1.0), (340.0, 1.0)))
    assert pc.rows == 2 and pc.x_start_m.shape == (2,) and pc.chain_speed_m_per_s.tolist() == [0.7, 0.7]
    assert not pc.idle and Piece.of(1, 0.0, 0.0, 0.7, 10.0).idle
    one = pc.take(np.array([1]))
    assert one.rows == 1 and one.haulage_speed_m_per_s[0] == 0.08 and one.web_knots == pc.web_knots
    np.testing.assert_allclose(pc.web_fraction([0.0, 170.0, 340.0]), 1.0)


@pytest.mark.parametrize("sigma", [-1, 1])
def test_a_pass_is_one_piece_plus_the_run_out(sigma):
    vq, vj = np.array([0.1, 0.05]), np.array([0.6, 1.2])
    (cut,) = pass_pieces(C, sigma, vq, vj)
    assert cut.direction == sigma and np.all(cut.x_start_m == (0.0 if sigma == 1 else C.length_m))
    np.testing.assert_allclose(cut.duration_s, C.length_m / vq)
    cut2, run_out = pass_pieces(dataclasses.replace(C, clearance=True), sigma, vq, vj)
    assert run_out.idle and run_out.web_knots == ()
    np.testing.assert_allclose(run_out.t0_s, C.length_m / vq)
    np.testing.assert_allclose(run_out.duration_s, (C.length_m + 0.5) / slowest_coal_speed_m_per_s(C, vj))
    assert np.all(run_out.x_start_m == (C.length_m if sigma == 1 else 0.0))  # parked where the cut ended


def test_the_finite_volumes_take_pieces_cut_at_the_web_knots():
    """ω linear in time within each finite-volume sub-piece: cuts where the shearer passes a knot."""
    knots = ((0.0, 0.0), (30.0, 1.0), (340.0, 1.0))
    pc = Piece.of(1, 0.0, 0.05, 0.7, 100.0 / 0.05, 50.0, knots)
    parts = row_path_pieces(pc, 0)
    assert [round(p.x0_m, 9) for p in parts] == [0.0, 30.0]
    assert parts[0].t0_s == 50.0 and parts[-1].t1_s == pytest.approx(50.0 + 2000.0)
    assert parts[0].web_fraction_start == 0.0 and parts[0].web_fraction_end == pytest.approx(1.0)
    assert parts[1].web_fraction_start == pytest.approx(1.0) and parts[1].web_fraction_end == 1.0


def test_both_providers_satisfy_the_protocol_and_agree_on_a_piece():
    """The same piece from the same (empty) load: coal cut exact in both, delivered and stored within 1e-3."""
    fv, ft = FiniteVolumes(C, P), FrontTracking(C, P)
    for prov in (fv, ft):
        assert isinstance(prov, LoadProvider)
        assert prov.name in ("finite_volumes", "front_tracking")
    (pc,) = pass_pieces(C, -1, np.array([0.1]), np.array([0.65]))
    half = dataclasses.replace(pc, duration_s=pc.duration_s / 2)
    a, b = fv.piece(fv.empty(1), half), ft.piece(ft.empty(1), half)
    assert a.cut_kg[0] == pytest.approx(b.cut_kg[0], rel=1e-12)
    assert a.delivered_kg[0] == pytest.approx(b.delivered_kg[0], rel=1e-3)
    assert fv.mass_kg(a.end_state)[0] == pytest.approx(ft.mass_kg(b.end_state)[0], rel=1e-3)
    assert a.assembled.totals.energy_j[0] == pytest.approx(b.assembled.totals.energy_j[0], rel=1e-3)
    # the profiles on the cells agree away from the fronts (the grid smears them over a few cells)
    pa, pb = fv.profile(a.end_state)[0], ft.profile(b.end_state)[0]
    assert np.median(np.abs(pa - pb)) <= 1e-6 * pb.max()


def test_loss_runs_on_the_finite_volumes_and_front_tracking_refuses_it():
    c = dataclasses.replace(C, loss_per_m=5e-4)
    with pytest.raises(UnsupportedSettingError, match="coal.loss_coefficient_per_m"):
        FrontTracking(c, P)
    fv = FiniteVolumes(c, P)
    (pc,) = pass_pieces(c, -1, np.array([0.1]), np.array([0.65]))
    out = fv.piece(fv.empty(1), pc)
    assert out.lost_kg[0] > 0.01 * out.cut_kg[0]
    assert out.cut_kg[0] == pytest.approx(out.delivered_kg[0] + out.lost_kg[0] + fv.mass_kg(out.end_state)[0],
                                          rel=1e-12)


def test_front_tracking_refuses_a_load_it_does_not_own():
    ft = FrontTracking(C, P)
    (pc,) = pass_pieces(C, -1, np.array([0.1]), np.array([0.65]))
    with pytest.raises(TypeError, match="FrontLoad"):
        ft.piece(np.zeros((1, 10)), pc)
