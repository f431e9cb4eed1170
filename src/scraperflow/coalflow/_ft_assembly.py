"""The pass assembly of front tracking fused with its nodes: totals per row, no (rows × nodes) history.

:func:`scraperflow.passmodel.assemble_direction` turns a :class:`~scraperflow.coalflow.history.LoadHistory`
into resistances, tensions, power and energy over (rows × nodes) arrays. When only the totals are
needed (:class:`~scraperflow.passmodel.DirectionTotals`: the pass evaluator of
:func:`scraperflow.model.evaluate_params_batch`), this module computes them row by row right after
the kernel has written the row's nodes, from the same formulas:

* the resistance model of :func:`~scraperflow.mechanics.tension.loop_resistances` is affine in the
  node features φ = (1, x_b0, x_b1, ∫M dx, ∫h² dx, ∫_0^{x_b0} M dx, ∫_0^{x_b0} h² dx, M_L, h_L²) for
  every setting (sums of linear terms and capstan factors proportional to a tension; the drive
  split is a fixed fraction of F_z), so F_z and the strand-end tensions S1, S2, S3′ = S3 − F_tail,
  S4′ = S4 − F_tail are rows of a coefficient matrix (:func:`loop_coefficients`), read off
  ``loop_resistances`` itself and checked against it at random points;
* S_max and the pretension shift Δ follow :func:`~scraperflow.mechanics.tension.drive_split_extremes`;
* W = Σ_k w_k k_E F_z v_j/η with the trapezoid weights on t = t0 + τ
  (:func:`~scraperflow.coalflow.history.trapezoid_weights_s`), the no-load energy with every load
  feature zero, the peaks the largest node values.

The results equal the numpy assembly's to round-off (benchmarks/bench_fast_evaluator.py). Pure
numerics; no I/O.
"""

from __future__ import annotations

import functools

import numpy as np
from numba import njit

from scraperflow.mechanics.tension import LoadIntegrals, loop_resistances
from scraperflow.params import LateralHeightMode, MechParams

#: Node features (the columns of :func:`loop_coefficients`).
FEATURES = ("one", "bend_lo_m", "bend_hi_m", "total_mass_kg", "lateral_h2_m3", "mass_below_bend_kg",
            "lateral_h2_below_bend_m3", "head_load_kg_per_m", "head_height2_m2")
#: Outputs (the rows): F_z, then the strand-end tensions after the drive split (before the shift) [N].
OUTPUTS = ("total_n", "s1_n", "s2_n", "s3p_n", "s4p_n")
#: Probe scale of each feature (about its size on a face, so the differences keep their digits).
_SCALE = np.array([1.0, 100.0, 100.0, 1e4, 10.0, 1e4, 10.0, 100.0, 0.1])
#: Largest deviation of the affine form from ``loop_resistances`` at the check points, relative [-].
_AFFINE_RTOL = 1e-11


def _loop_outputs(p: MechParams, phi: np.ndarray) -> np.ndarray:
    """F_z, S1, S2, S3′, S4′ [N] of ``loop_resistances`` at feature rows ``phi``, shape (5, m)."""
    lo, hi, m, h2, mb, hb, head, hh2 = phi[:, 1:].T
    res = loop_resistances(p, lo, hi, LoadIntegrals(m, h2, mb, hb, head, np.sqrt(hh2)))
    f_tail = np.asarray(res.tail_drive_force_n, dtype=float)
    return np.array([res.total_n, res.s1_n, res.s2_n, res.s3_n - f_tail, res.s4_n - f_tail], dtype=float)


def loop_coefficients(p: MechParams) -> np.ndarray | None:
    """Coefficients A with (F_z, S1, S2, S3′, S4′) = A φ [N], shape (5, 9); None if not affine.

    Notes
    -----
    Column 0 is ``loop_resistances`` at φ = e_0 (every feature zero); column j the difference at
    φ = e_0 + s_j e_j divided by s_j. The form is then checked at random feature points (all
    within the face's range) against ``loop_resistances`` to a relative 1e-11 of the largest
    output; a model that is not affine returns None and the caller assembles by numpy.
    """
    nf = len(FEATURES)
    probe = np.zeros((nf, nf))
    probe[:, 0] = 1.0
    for j in range(1, nf):
        probe[j, j] = _SCALE[j]
    out = _loop_outputs(p, probe)
    a = np.empty((len(OUTPUTS), nf))
    a[:, 0] = out[:, 0]
    for j in range(1, nf):
        a[:, j] = (out[:, j] - out[:, 0]) / _SCALE[j]
    rng = np.random.default_rng(0)
    check = rng.uniform(0.0, 1.0, size=(16, nf)) * _SCALE * 3.0
    check[:, 0] = 1.0
    ref = _loop_outputs(p, check)
    err = np.max(np.abs(a @ check.T - ref))
    if not np.all(np.isfinite(a)) or err > _AFFINE_RTOL * max(float(np.max(np.abs(ref))), 1.0):
        return None
    return np.ascontiguousarray(a)


@functools.lru_cache(maxsize=64)
def cached_loop_coefficients(p: MechParams) -> np.ndarray | None:
    """:func:`loop_coefficients`, once per parameter set (a provider is built per evaluation call; read-only)."""
    a = loop_coefficients(p)
    if a is not None:
        a.setflags(write=False)
    return a


def height_area_m2(p: MechParams) -> float:
    """ρ_b b_p [kg/m³·m] of h = min(M/(ρ_b b_p), h_cap) (mode "bed"); 0 for the paper's "plate"."""
    return p.bulk_density_kg_per_m3 * p.pan_inner_width_m if p.lateral_height_mode is LateralHeightMode.BED else 0.0


@njit(cache=True, inline="always")
def _affine(coef, q, lo, hi, m, h2, mb, hb, head, hh2):
    """Row q of A φ [N] (:func:`loop_coefficients`)."""
    return (coef[q, 0] + coef[q, 1] * lo + coef[q, 2] * hi + coef[q, 3] * m + coef[q, 4] * h2 + coef[q, 5] * mb
            + coef[q, 6] * hb + coef[q, 7] * head + coef[q, 8] * hh2)


@njit(cache=True, inline="always")
def _bend(xs, direction, length_m, snake_length_m):
    """Snake-bend section [x_b0, x_b1] behind the shearer at x_s, clipped to the face [m] (§4.2)."""
    if direction == -1:
        lo, hi = xs, xs + snake_length_m
    else:
        lo, hi = xs - snake_length_m, xs
    return min(max(lo, 0.0), length_m), min(max(hi, 0.0), length_m)


@njit(cache=True, inline="always")
def _point(coef, lo, hi, m, h2, mb, hb, head, hh2, v_j, drive_efficiency, energy_factor, pretension_n):
    """P = k_E P_el and its no-load value [W], P_el [W], S_max and Δ [N] at one node."""
    tz0 = _affine(coef, 0, lo, hi, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    tz = _affine(coef, 0, lo, hi, m, h2, mb, hb, head, hh2)
    s1 = _affine(coef, 1, lo, hi, m, h2, mb, hb, head, hh2)
    s2 = _affine(coef, 2, lo, hi, m, h2, mb, hb, head, hh2)
    s3 = _affine(coef, 3, lo, hi, m, h2, mb, hb, head, hh2)
    s4 = _affine(coef, 4, lo, hi, m, h2, mb, hb, head, hh2)
    p_el = tz * v_j / drive_efficiency
    low = min(min(s1, s2), min(s3, s4))
    high = max(max(s1, s2), max(s3, s4))
    sh = max(0.0, pretension_n - low)
    return energy_factor * p_el, energy_factor * (tz0 * v_j / drive_efficiency), p_el, high + sh, sh


@njit(cache=True, nogil=True)
def block_totals(node_t, node_m, node_h, node_mb, node_hb, node_head, n_nodes, rows,
                 t0, x0, v_q, v_j, direction, length_m, snake_length_m, area_m2, cap_m, coef,
                 drive_efficiency, energy_factor, pretension_n,
                 energy, no_load, peak_el, s_max, shift, row_offset):
    """Totals of rows 0 … ``rows`` − 1 of a block of nodes into entries ``row_offset`` + r of the outputs.

    Parameters
    ----------
    node_t, node_m, node_h, node_mb, node_hb, node_head : ndarray, shape (≥ rows, K)
        τ [s] from the piece start, ∫M dx [kg], ∫h² dx [m³], their parts below x_b0, M_L [kg/m].
    n_nodes : ndarray of int, shape (≥ rows,)
    t0, x0, v_q, v_j : ndarray, shape (≥ row_offset + rows,)
        Piece start [s], shearer start [m], v_q [m/s], v_j [m/s] (indexed by row_offset + r).
    direction : int
    length_m, snake_length_m, area_m2, cap_m : float
        L, L_b [m]; ρ_b b_p (0: plate) [kg/m²]; h_cap [m].
    coef : ndarray, shape (5, 9)
        :func:`loop_coefficients`.
    drive_efficiency, energy_factor, pretension_n : float
        η [-], k_E [-], S_pre [N].
    energy, no_load, peak_el, s_max, shift : ndarray
        Outputs: W [J], no-load W [J], max P_el [W], max S_max [N], max Δ [N].

    Notes
    -----
    The nodes, their trapezoid weights and the node maxima are those of the history
    (:func:`~scraperflow.coalflow.front_tracking.front_piece`), so the totals equal
    :func:`~scraperflow.passmodel.assemble_direction` of it to round-off.
    """
    for r in range(rows):
        g = row_offset + r
        e = 0.0
        e0 = 0.0
        pk = -np.inf
        smx = -np.inf
        shx = -np.inf
        ta = 0.0
        pa = 0.0
        pa0 = 0.0
        for k in range(n_nodes[r]):
            tb = node_t[r, k] + t0[g]
            xs = min(max(x0[g] + direction * v_q[g] * node_t[r, k], 0.0), length_m)
            lo, hi = _bend(xs, direction, length_m, snake_length_m)
            head = node_head[r, k]
            if area_m2 > 0.0:
                hh = min(head / area_m2, cap_m)
            else:
                hh = cap_m if head > 0.0 else 0.0
            p, p0, p_el, sm, sh = _point(coef, lo, hi, node_m[r, k], node_h[r, k], node_mb[r, k], node_hb[r, k], head,
                                         hh * hh, v_j[g], drive_efficiency, energy_factor, pretension_n)
            if k > 0:
                e += 0.5 * (tb - ta) * (pa + p)
                e0 += 0.5 * (tb - ta) * (pa0 + p0)
            pk = max(pk, p_el)
            smx = max(smx, sm)
            shx = max(shx, sh)
            ta, pa, pa0 = tb, p, p0
        energy[g] = e
        no_load[g] = e0
        peak_el[g] = pk
        s_max[g] = smx
        shift[g] = shx
