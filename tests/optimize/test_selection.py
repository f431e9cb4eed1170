"""Environmental and mating selection (docs/model.md §7.1, §7.7)."""

import moocore
import numpy as np
import pytest

from scraperflow.optimize.selection import (
    constrained_objectives,
    constraint_violation,
    crowding_distance,
    environmental_selection,
    nondominated_sort,
    tournament,
)


@pytest.mark.parametrize("seed", range(4))
def test_nondominated_sort_matches_moocore(seed):
    rng = np.random.default_rng(seed)
    f = np.round(rng.random((150, 2)), 1)  # many ties and duplicates
    np.testing.assert_array_equal(nondominated_sort(f), moocore.pareto_rank(f) + 1)


def test_nondominated_sort_partial():
    f = np.array([[0, 3], [1, 2], [2, 1], [1, 3], [2, 2], [3, 3]], dtype=float)
    full = nondominated_sort(f)
    np.testing.assert_array_equal(full, [1, 1, 1, 2, 2, 3])
    part = nondominated_sort(f, 2)
    np.testing.assert_array_equal(part, [1, 1, 1, np.inf, np.inf, np.inf])


def test_constraint_violation_and_replacement():
    g = np.array([[-1.0, -2.0], [0.5, -1.0], [0.25, 0.25]])
    cv = constraint_violation(g)
    np.testing.assert_allclose(cv, [0.0, 0.5, 0.5])
    f = np.array([[1.0, 5.0], [0.0, 0.0], [9.0, 1.0]])
    fc = constrained_objectives(f, cv)
    np.testing.assert_allclose(fc, [[1.0, 5.0], [9.5, 5.5], [9.5, 5.5]])
    assert nondominated_sort(fc)[0] == 1  # a feasible point dominates every infeasible one
    assert constraint_violation(np.zeros((3, 0))).tolist() == [0.0, 0.0, 0.0]
    with pytest.raises(ValueError):
        constraint_violation(np.zeros(3))


def test_crowding_distance_small_front():
    f = np.array([[0.0, 4.0], [1.0, 2.0], [3.0, 1.0], [4.0, 0.0], [5.0, 5.0]])
    front = np.array([1, 1, 1, 1, 2.0])
    cd = crowding_distance(f, front)
    assert np.isinf(cd[0]) and np.isinf(cd[3])
    assert cd[1] == pytest.approx(3 / 4 + 3 / 4)
    assert cd[2] == pytest.approx(3 / 4 + 2 / 4)
    assert np.isinf(cd[4])  # single-member front: boundary
    same = crowding_distance(np.ones((4, 2)), np.ones(4))  # zero range: skipped, ends still ∞
    assert np.isinf(same[0]) and same[1] == 0.0


def test_environmental_selection_fills_by_front_then_crowding():
    f = np.array([[0.0, 4.0], [1.0, 2.0], [3.0, 1.0], [4.0, 0.0], [2.0, 3.0], [5.0, 5.0], [1.2, 1.9]])
    cv = np.zeros(len(f))
    sel = environmental_selection(f, cv, 3)
    # front 1 = rows 0, 2, 3, 6 (row 1 is dominated by row 6); crowding drops the densest interior one
    assert len(sel.index) == 3
    assert set(sel.index) <= {0, 2, 3, 6}
    assert {0, 3} <= set(sel.index)
    assert np.all(sel.front_no == 1)
    sel = environmental_selection(f, cv, 6)
    assert 5 not in sel.index
    with pytest.raises(ValueError):
        environmental_selection(f, cv, 8)


def test_environmental_selection_keeps_duplicates_and_prefers_feasible():
    f = np.array([[1.0, 1.0], [1.0, 1.0], [0.0, 0.0], [2.0, 2.0]])
    cv = np.array([0.0, 0.0, 0.3, 0.0])
    sel = environmental_selection(f, cv, 2)
    np.testing.assert_array_equal(sel.index, [0, 1])  # the infeasible (0, 0) loses; duplicates survive


def test_tournament_prefers_front_then_crowding_then_lower_index():
    front = np.array([2.0, 1.0, 1.0, 1.0])
    crowd = np.array([np.inf, 0.5, 0.5, 0.9])
    rng = np.random.default_rng(0)
    picks = tournament(rng, front, crowd, 4000)
    cand = np.random.default_rng(0).integers(0, 4, size=(2, 4000))
    rank = {0: 3, 1: 1, 2: 2, 3: 0}
    expected = np.where([rank[a] <= rank[b] for a, b in cand.T], cand[0], cand[1])
    np.testing.assert_array_equal(picks, expected)
    assert (picks == 0).sum() < (picks == 3).sum()
