"""Operator kernels of NSGA-II-ARSBX: V13 (docs/model.md §7.2–§7.6, §12)."""

import math

import numpy as np
import pytest

from scraperflow.optimize.adaptation import default_ps_slope, ps_update, update_parameters
from scraperflow.optimize.operators import (
    arsbx_variation,
    clamp,
    draw_polynomial_mutation,
    draw_sbx,
    operator_split,
    polynomial_mutation,
    rotation_basis,
    rsbx_children,
    sbx_children,
)
from scraperflow.optimize.operators.sbx import SbxDraws, sbx_beta
from scraperflow.optimize.operators.split import TAG_RSBX, TAG_SBX, VariationSettings

LOWER = np.array([2.0, 30.0, 30.0])
UPPER = np.array([7.0, 100.0, 50.0])


def _population(rng, n=100):
    """A correlated population in the speed box (raw units)."""
    z = rng.normal(size=(n, 3)) @ np.array([[1.0, 0.8, 0.0], [0.0, 1.0, 0.5], [0.0, 0.0, 1.0]])
    return LOWER + (UPPER - LOWER) * (0.5 + 0.15 * z)


def _random_orthonormal(rng, d=3):
    q, r = np.linalg.qr(rng.normal(size=(d, d)))
    return q * np.sign(np.diag(r))


# ------------------------------------------------------------------------------- rotation
@pytest.mark.parametrize("seed", range(5))
def test_rotation_basis_is_orthonormal_and_sorted(seed):
    rng = np.random.default_rng(seed)
    x = _population(rng)
    basis, centre = rotation_basis(x)
    assert np.allclose(basis.T @ basis, np.eye(3), atol=1e-12, rtol=0)
    cov = np.cov(x, rowvar=False)
    lam = np.diag(basis.T @ cov @ basis)
    assert np.all(np.diff(lam) <= 1e-9)  # descending eigenvalues
    assert np.allclose(basis.T @ cov @ basis, np.diag(lam), atol=1e-9 * lam.max())
    assert np.allclose(centre, x.mean(axis=0), rtol=0, atol=1e-12)


def test_rotation_basis_rejects_bad_input():
    with pytest.raises(ValueError):
        rotation_basis(np.ones((1, 3)))


def test_rsbx_with_identity_basis_equals_sbx_for_identical_draws():
    rng = np.random.default_rng(3)
    p1, p2 = _population(rng, 20), _population(rng, 20)
    draws = draw_sbx(rng, 20, 3, 1.0)
    beta = sbx_beta(draws, 2.0)
    s1, s2 = sbx_children(p1, p2, beta)
    r1, r2 = rsbx_children(p1, p2, beta, np.eye(3), np.array([1.0, -7.0, 123.0]))
    np.testing.assert_allclose(r1, s1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r2, s2, rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_rsbx_is_independent_of_the_centring_point(seed):
    rng = np.random.default_rng(seed)
    p1, p2 = _population(rng, 30), _population(rng, 30)
    basis = _random_orthonormal(rng)
    beta = sbx_beta(draw_sbx(rng, 30, 3, 1.0), 2.0)
    a1, a2 = rsbx_children(p1, p2, beta, basis, np.zeros(3))
    b1, b2 = rsbx_children(p1, p2, beta, basis, np.array([50.0, -20.0, 3.0]))
    np.testing.assert_allclose(a1, b1, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a2, b2, rtol=1e-12, atol=1e-12)
    # the identity of §7.4: x = (p1+p2)/2 ± [β∘((p1−p2)B)]Bᵀ/2
    half = 0.5 * (beta * ((p1 - p2) @ basis)) @ basis.T
    np.testing.assert_allclose(a1, 0.5 * (p1 + p2) + half, rtol=1e-12, atol=1e-12)


def test_rsbx_rotated_differs_from_sbx():
    rng = np.random.default_rng(9)
    p1, p2 = _population(rng, 10), _population(rng, 10)
    beta = sbx_beta(draw_sbx(rng, 10, 3, 1.0), 2.0)
    r1, _ = rsbx_children(p1, p2, beta, _random_orthonormal(rng), np.zeros(3))
    s1, _ = sbx_children(p1, p2, beta)
    assert not np.allclose(r1, s1)


# ------------------------------------------------------------------------------- SBX
def test_sbx_beta_formula_and_masks():
    u = np.array([[0.25, 0.75, 0.5]])
    no = np.zeros((1, 3), dtype=bool)
    beta = sbx_beta(SbxDraws(u=u, flip=no, keep=no, crossed=np.array([True])), 2.0)
    np.testing.assert_allclose(beta, [[0.5 ** (1 / 3), 0.5 ** (-1 / 3), 1.0]], rtol=1e-14)
    flip = np.array([[True, False, False]])
    keep = np.array([[False, True, False]])
    beta = sbx_beta(SbxDraws(u=u, flip=flip, keep=keep, crossed=np.array([True])), 2.0)
    np.testing.assert_allclose(beta, [[-(0.5 ** (1 / 3)), 1.0, 1.0]], rtol=1e-14)
    beta = sbx_beta(SbxDraws(u=u, flip=flip, keep=keep, crossed=np.array([False])), 2.0)
    np.testing.assert_array_equal(beta, np.ones((1, 3)))


def test_sbx_children_preserve_the_mean_and_are_unbounded():
    rng = np.random.default_rng(0)
    p1, p2 = _population(rng, 200), _population(rng, 200)
    c1, c2 = sbx_children(p1, p2, sbx_beta(draw_sbx(rng, 200, 3, 1.0), 2.0))
    np.testing.assert_allclose(c1 + c2, p1 + p2, rtol=1e-12)
    assert np.any(c1 < LOWER) or np.any(c1 > UPPER)  # η_c = 2 spreads beyond the box: no bounds inside SBX


def test_sbx_uncrossed_pairs_copy_the_parents():
    rng = np.random.default_rng(1)
    p1, p2 = _population(rng, 50), _population(rng, 50)
    draws = draw_sbx(rng, 50, 3, 0.0)
    assert not draws.crossed.any()
    c1, c2 = sbx_children(p1, p2, sbx_beta(draws, 10.0))
    np.testing.assert_allclose(c1, p1, rtol=1e-14)
    np.testing.assert_allclose(c2, p2, rtol=1e-14)


def test_sbx_input_validation():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError):
        draw_sbx(rng, 3, 3, 1.5)
    with pytest.raises(ValueError):
        sbx_children(np.ones((2, 3)), np.ones((3, 3)), np.ones((2, 3)))


# ------------------------------------------------------------------------------- mutation
def test_polynomial_mutation_stays_in_the_box_and_respects_the_sites():
    rng = np.random.default_rng(2)
    x = LOWER + (UPPER - LOWER) * rng.random((500, 3))
    site, r = draw_polynomial_mutation(rng, x.shape, 1 / 3)
    y = polynomial_mutation(x, LOWER, UPPER, site, r, 20.0)
    assert np.all(y >= LOWER) and np.all(y <= UPPER)
    np.testing.assert_array_equal(y[~site], x[~site])
    assert np.all(y[site] != x[site])
    assert abs(site.mean() - 1 / 3) < 0.03


def test_polynomial_mutation_at_r_half_is_identity():
    x = np.array([[4.0, 60.0, 40.0]])
    y = polynomial_mutation(x, LOWER, UPPER, np.ones((1, 3), bool), np.full((1, 3), 0.5), 20.0)
    np.testing.assert_allclose(y, x, rtol=1e-14)


def test_clamp_orders_agree_inside_and_differ_outside():
    rng = np.random.default_rng(4)
    inside = LOWER + (UPPER - LOWER) * rng.random((50, 3))
    site, r = draw_polynomial_mutation(rng, inside.shape, 1.0)
    a = polynomial_mutation(inside, LOWER, UPPER, site, r, 20.0, clamp_order="clamp_pm_clamp")
    b = polynomial_mutation(inside, LOWER, UPPER, site, r, 20.0, clamp_order="reference")
    np.testing.assert_allclose(a, b, rtol=1e-12)
    outside = inside + (UPPER - LOWER) * 0.3
    a = polynomial_mutation(outside, LOWER, UPPER, site, r, 20.0, clamp_order="clamp_pm_clamp")
    b = polynomial_mutation(outside, LOWER, UPPER, site, r, 20.0, clamp_order="reference")
    assert np.all(b >= LOWER) and np.all(b <= UPPER) and np.all(np.isfinite(b))
    assert not np.allclose(a, b)
    far = np.full((2, 3), 1e30)
    c = polynomial_mutation(far, LOWER, UPPER, np.ones((2, 3), bool), np.full((2, 3), 0.2), 20.0,
                            clamp_order="reference")
    assert np.all(np.isfinite(c)) and np.all(c >= LOWER) and np.all(c <= UPPER)  # overflow: IEEE, as MATLAB
    np.testing.assert_array_equal(clamp(far, LOWER, UPPER), np.vstack([UPPER, UPPER]))


def test_polynomial_mutation_validation():
    x = np.ones((1, 3)) * 40
    site = np.ones((1, 3), bool)
    with pytest.raises(ValueError):
        polynomial_mutation(x, LOWER, UPPER, site, site * 0.3, 19.5, clamp_order="reference")
    with pytest.raises(ValueError):
        polynomial_mutation(x, LOWER, UPPER, site, site * 0.3, 20.0, clamp_order="sideways")
    with pytest.raises(ValueError):
        draw_polynomial_mutation(np.random.default_rng(0), (1, 3), -0.1)


# ------------------------------------------------------------------------------- split, ps
@pytest.mark.parametrize("n", [4, 10, 100, 102, 1000])
def test_operator_split_sums_to_half(n):
    for ps in np.linspace(0, 1, 101):
        n_s, n_r = operator_split(n, float(ps))
        assert n_s + n_r == n // 2 and n_s >= 0 and n_r >= 0
        assert n_s == math.floor(ps * n / 2 + 0.5)
    assert operator_split(n, 1.0) == (n // 2, 0)
    assert operator_split(n, 0.0) == (0, n // 2)


def test_operator_split_validation():
    with pytest.raises(ValueError):
        operator_split(7, 0.5)
    with pytest.raises(ValueError):
        operator_split(10, 1.2)


def test_ps_update_start_equal_counts_and_bounds():
    k = default_ps_slope(2, 3)
    assert k == pytest.approx(2 * math.sqrt(3), rel=1e-15)
    assert ps_update(0, 0, 0, 20100, k) == 0.5
    assert ps_update(37, 63, 0, 20100, k) == 0.5  # FE = 0
    for n1 in range(51):
        for fe in (100, 10000, 20100):
            assert ps_update(n1, n1, fe, 20100, k) == pytest.approx(0.5, abs=1e-15)
    values = [ps_update(n1, n2, fe, 20100, k) for n1 in range(101) for n2 in range(101 - n1) for fe in (0, 5000, 20100)]
    assert min(values) == pytest.approx(0.1547, abs=5e-5)
    assert max(values) == pytest.approx(0.8453, abs=5e-5)
    assert ps_update(100, 0, 20100, 20100, k) > 0.5 > ps_update(0, 100, 20100, 20100, k)
    with pytest.raises(ValueError):
        ps_update(1, 1, 30000, 20100, k)


def test_update_parameters_counts_tags():
    rng = np.random.default_rng(5)
    x = _population(rng, 100)
    tags = np.array([0] * 10 + [1] * 60 + [2] * 30)
    st = update_parameters(x, tags, 10000, 20100, default_ps_slope(2, 3))
    assert (st.n_sbx, st.n_rsbx) == (60, 30)
    assert st.ps == pytest.approx(ps_update(60, 30, 10000, 20100, default_ps_slope(2, 3)))
    assert np.allclose(st.basis.T @ st.basis, np.eye(3), atol=1e-12)


# ------------------------------------------------------------------------------- ARSBX variation
def test_arsbx_variation_blocks_tags_and_bounds():
    rng = np.random.default_rng(6)
    pool = _population(rng, 100)
    basis, centre = rotation_basis(pool)
    settings = VariationSettings(1.0, 2.0, 1 / 3, 20.0)
    off, tags = arsbx_variation(pool, LOWER, UPPER, basis, centre, 0.3, settings, rng)
    n_s, n_r = operator_split(100, 0.3)
    assert off.shape == (100, 3)
    assert np.all(off >= LOWER) and np.all(off <= UPPER)
    np.testing.assert_array_equal(tags, [TAG_SBX] * (2 * n_s) + [TAG_RSBX] * (2 * n_r))


def test_arsbx_variation_sbx_block_pairs_rows_i_and_i_plus_ns():
    """With no mutation and β = 1 forced by p_c = 0 the children are copies of their pair."""
    rng = np.random.default_rng(7)
    pool = LOWER + (UPPER - LOWER) * rng.random((20, 3))
    settings = VariationSettings(0.0, 2.0, 0.0, 20.0)
    off, _ = arsbx_variation(pool, LOWER, UPPER, np.eye(3), np.zeros(3), 0.6, settings, rng)
    n_s, n_r = operator_split(20, 0.6)
    np.testing.assert_allclose(off[:n_s], pool[:n_s])
    np.testing.assert_allclose(off[n_s:2 * n_s], pool[n_s:2 * n_s])
    rest = pool[2 * n_s:]
    np.testing.assert_allclose(off[2 * n_s:2 * n_s + n_r], rest[:n_r])
    np.testing.assert_allclose(off[2 * n_s + n_r:], rest[n_r:])


def test_arsbx_variation_is_deterministic_for_a_seed():
    pool = _population(np.random.default_rng(8), 40)
    settings = VariationSettings(1.0, 2.0, 1 / 3, 20.0)
    a = arsbx_variation(pool, LOWER, UPPER, np.eye(3), np.zeros(3), 0.5, settings, np.random.default_rng(1))
    b = arsbx_variation(pool, LOWER, UPPER, np.eye(3), np.zeros(3), 0.5, settings, np.random.default_rng(1))
    c = arsbx_variation(pool, LOWER, UPPER, np.eye(3), np.zeros(3), 0.5, settings, np.random.default_rng(2))
    np.testing.assert_array_equal(a[0], b[0])
    assert not np.array_equal(a[0], c[0])
