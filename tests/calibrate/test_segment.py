"""Segmenting a shift into passes (MG→TG, TG→MG), BIDI halves, partial passes and stops."""

from __future__ import annotations

import pytest

from scraperflow.adapter import cut_params
from scraperflow.calibrate.drive import PathPiece
from scraperflow.calibrate.segment import MG_TO_TG, STOP, TG_TO_MG, segment
from scraperflow import cutting

from .conftest import short_face


def _pieces(plan, L=160.0):
    """plan: (duration [s], velocity [m/s]) from x = L."""
    out, t, x, sigma = [], 0.0, L, -1
    for dur, u in plan:
        if u:
            sigma = 1 if u > 0 else -1
        out.append(PathPiece(t, t + dur, x, u, 0.8, sigma))
        t, x = t + dur, x + u * dur
    return out


def test_a_shift_is_cut_into_named_passes_and_stops():
    c = cut_params(short_face())
    v = 0.1
    plan = [(800, -v), (60, 0.0), (800, -v),     # MG→TG over the whole face, a short stop inside
            (60, 0.0),                           # reversal at the tailgate: the end of the pass
            (1600, v),                           # TG→MG, the whole face: with the first, a BIDI cycle
            (900, 0.0),                          # a 15 min breakdown: a stop of its own
            (400, -v), (200, 0.0), (400, v)]     # 40 m in and back out: partial passes
    st = segment(_pieces(plan), c)
    assert [s.kind for s in st] == [MG_TO_TG, TG_TO_MG, STOP, MG_TO_TG, STOP, TG_TO_MG]
    assert [s.pattern for s in st] == ["BIDI", "BIDI", "", "partial", "", "partial"]
    assert st[0].duration_s == pytest.approx(1720) and st[0].x1_m == pytest.approx(0.0)
    assert st[2].duration_s == pytest.approx(900) and st[2].coal_kg == 0.0
    rate = float(cutting.mean_cutting_rate_kg_per_s(v, c.web_depth_m, c.mining_height_m, c.density_kg_per_m3,
                                                    c.recovery_rate))
    assert st[1].coal_kg == pytest.approx(rate * 1600)
    assert sum(s.coal_kg for s in st) == pytest.approx(rate * 4000)


def test_a_fast_return_run_is_a_cleanup_not_half_a_bidi_cycle():
    c = cut_params(short_face())
    st = segment(_pieces([(1600, -0.1), (300, 0.0), (800, 0.2)]), c)  # cut MG→TG, stop, a run back at 2 v_q
    assert [(s.kind, s.pattern) for s in st] == [(MG_TO_TG, "UNI"), (STOP, ""), (TG_TO_MG, "cleanup")]
