"""Fitting the friction-type coefficients to logged power, with block-bootstrap intervals.

For a given load history the electrical power P = F_z v_j/η (§4.7–§4.8) is affine in the coal
coefficients (f1, κ = f1 λ) and nearly linear in the chain–pan friction f (which enters the
bends and sprockets through e^{2fα_b} − 1 and the tensions). The regressors φ_k = ∂P/∂θ_k are
built by evaluating :func:`~scraperflow.mechanics.loop_resistances` with unit perturbations of
θ = (f, f1, κ), and θ is found by bounded linear least squares (Gauss–Newton steps with
:func:`scipy.optimize.lsq_linear`; exact in f1 and κ, converged in f).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear

from scraperflow.calibrate.drive import DrivenLoads
from scraperflow.mechanics import electrical_power_w, loop_resistances
from scraperflow.params import MechParams

#: fitted coefficients θ: f, f1 and κ = f1 λ (the lateral-pressure term is linear in κ)
THETA_NAMES = ("chain_pan_friction", "coal_pan_friction", "lateral_friction")
#: bounds of θ: the scenario's admitted ranges (f ∈ [0.1, 0.6], f1 ∈ [0.1, 0.9], λ ∈ [0, 1])
THETA_LOWER = np.array([0.1, 0.1, 0.0])
THETA_UPPER = np.array([0.6, 0.9, 0.9])
#: a parameter whose variance inflation exceeds this is collinear with the others
VIF_LIMIT = 1.0e3
#: a parameter whose 95 % interval is wider than this fraction of its value is not identified
REL_WIDTH_LIMIT = 1.0
#: below this R² the log does not look like this conveyor
R2_LIMIT = 0.5
#: multiple of the AR(1) MSE-optimal block length: that length is tuned for the variance estimate's MSE and
#: biases it low by O(1/l); longer blocks cover better (24 synthetic logs: 96 % at 3, 83–88 % at 1)
BLOCK_FACTOR = 3.0


def theta_of(p: MechParams) -> np.ndarray:
    """θ = (f, f1, f1 λ) of a parameter set [-]."""
    return np.array([p.chain_pan_friction, p.coal_pan_friction, p.coal_pan_friction * p.lateral_pressure_coefficient])


def with_theta(p: MechParams, theta) -> MechParams:
    """``p`` with θ = (f, f1, κ) applied (λ = κ/f1)."""
    f, f1, kappa = (float(v) for v in theta)
    return dataclasses.replace(p, chain_pan_friction=f, coal_pan_friction=f1,
                               lateral_pressure_coefficient=kappa / f1 if f1 > 0 else 0.0)


def predicted_power_w(p: MechParams, theta, d: DrivenLoads) -> np.ndarray:
    """Electrical input power of all drives P_el = F_z v_j/η at the log times [W]."""
    res = loop_resistances(with_theta(p, theta), d.bend_lo_m, d.bend_hi_m, d.loads)
    return np.asarray(electrical_power_w(res.total_n, d.chain_speed_m_per_s, drive_efficiency=p.drive_efficiency))


def regressors(p: MechParams, theta, d: DrivenLoads, step: float = 1e-4) -> np.ndarray:
    """φ_k = ∂P/∂θ_k at θ by central unit perturbations [W per unit θ], shape (n, 3)."""
    cols = []
    for k in range(3):
        e = np.zeros(3)
        e[k] = step
        cols.append((predicted_power_w(p, theta + e, d) - predicted_power_w(p, theta - e, d)) / (2 * step))
    return np.column_stack(cols)


@dataclass(frozen=True)
class LinearFit:
    """Result of the bounded least-squares fit of θ on the power.

    Attributes
    ----------
    theta : ndarray
        Fitted (f, f1, κ) [-].
    jacobian : ndarray, shape (n, 3)
        Regressors at θ [W].
    predicted_w, residual_w : ndarray
        P(θ) and measured − predicted [W].
    r2 : float
        1 − SS_res/SS_tot [-].
    condition_number : float
        Of the regressor matrix with unit-norm columns [-].
    vif : ndarray
        Variance inflation of each θ_k (unit-norm columns) [-].
    singular_values : ndarray
        Of the scaled regressors, largest first [-].
    iterations : int
    hold : Hold
        The directions held at the prior (none: all of θ fitted); ``vif``, ``condition_number``
        and ``singular_values`` are those of the free parameters.
    """

    theta: np.ndarray
    jacobian: np.ndarray
    predicted_w: np.ndarray
    residual_w: np.ndarray
    r2: float
    condition_number: float
    vif: np.ndarray
    singular_values: np.ndarray
    iterations: int
    hold: "Hold | None" = None


@dataclass(frozen=True)
class Hold:
    """What a reduced fit holds at the prior: θ = offset + basis u, u the free parameters.

    Attributes
    ----------
    held : frozenset of str
        Held parameters among ``lambda`` (κ = f1 λ₀: the lateral-pressure direction), ``f`` and
        ``f1`` (f1 held implies κ held too).
    prior : ndarray
        θ₀ = (f, f1, κ) of the prior [-].

    Notes
    -----
    λ held: κ = λ₀ f1, so the f1 column becomes φ_f1 + λ₀ φ_κ (f1 carries the coal weight and
    the lateral pressure together). f1 held: f1 and κ at the prior. f held: f at the prior.
    """

    held: frozenset = frozenset()
    prior: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))

    @property
    def lambda_prior(self) -> float:
        """λ₀ = κ₀/f1₀ [-]."""
        return float(self.prior[2] / self.prior[1]) if self.prior[1] > 0 else 0.0

    def free(self) -> tuple[int, ...]:
        """Indices into θ of the free parameters (κ is never free when λ or f1 is held)."""
        out = []
        if "f" not in self.held:
            out.append(0)
        if "f1" not in self.held:
            out.append(1)
            if "lambda" not in self.held:
                out.append(2)
        return tuple(out)

    def basis(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, b) with θ = b + A u [-]: A of shape (3, m)."""
        free = self.free()
        A = np.zeros((3, len(free)))
        b = np.zeros(3)
        for j, k in enumerate(free):
            A[k, j] = 1.0
        if "f" in self.held:
            b[0] = self.prior[0]
        if "f1" in self.held:
            b[1], b[2] = self.prior[1], self.prior[2]
        elif "lambda" in self.held:
            A[2, free.index(1)] = self.lambda_prior
        return A, b

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds of u: those of the free θ (with λ held, f1 ≤ κ_max/λ₀ too)."""
        free = self.free()
        lo, hi = THETA_LOWER[list(free)].copy(), THETA_UPPER[list(free)].copy()
        if "lambda" in self.held and "f1" not in self.held and self.lambda_prior > 0:
            j = free.index(1)
            hi[j] = min(hi[j], THETA_UPPER[2] / self.lambda_prior)
        return lo, hi

    def theta(self, u) -> np.ndarray:
        """θ of the free parameters u [-]."""
        A, b = self.basis()
        return b + A @ np.asarray(u, float)

    def free_of(self, theta) -> np.ndarray:
        """u of θ (the free components) [-]."""
        return np.asarray(theta, float)[list(self.free())]


def _solve(jac, target, lower, upper) -> np.ndarray:
    scale = np.linalg.norm(jac, axis=0)
    scale[scale == 0] = 1.0
    sol = lsq_linear(jac / scale, target, bounds=(lower * scale, upper * scale), method="bvls")
    return sol.x / scale


def fit_power(p: MechParams, d: DrivenLoads, power_w, mask=None, *, theta0=None, max_iter: int = 20,
              hold: Hold | None = None) -> LinearFit:
    """Fit θ = (f, f1, κ) by bounded linear least squares on the measured power.

    Parameters
    ----------
    p : MechParams
    d : DrivenLoads
        Load integrals at the log times.
    power_w : array_like
        Measured total electrical power [W].
    mask : array_like of bool, optional
        Rows used in the fit (default all).
    theta0 : array_like, optional
        Start of the iteration (default the scenario's θ).
    hold : Hold, optional
        Directions held at the prior (default none: all of θ fitted).

    Notes
    -----
    Each step solves min ‖J Δ − (y − P(θ))‖ with J = ∂P/∂θ for θ + Δ in the bounds; the
    residual is exactly affine in f1 and κ, so the steps converge in a few iterations.
    """
    y = np.asarray(power_w, dtype=float)
    sel = np.ones(y.size, bool) if mask is None else np.asarray(mask, bool)
    hold = Hold(frozenset(), theta_of(p)) if hold is None else hold
    A, _ = hold.basis()
    lower, upper = hold.bounds()
    theta = np.clip(theta_of(p) if theta0 is None else np.asarray(theta0, float), THETA_LOWER, THETA_UPPER)
    u = np.clip(hold.free_of(theta), lower, upper)
    theta = hold.theta(u)
    it = 0
    for it in range(1, max_iter + 1):
        if A.shape[1] == 0:
            break
        jac = regressors(p, theta, d) @ A
        pred = predicted_power_w(p, theta, d)
        new = _solve(jac[sel], (y - pred + jac @ u)[sel], lower, upper)
        done = np.max(np.abs(new - u)) < 1e-10
        u = new
        theta = hold.theta(u)
        if done:
            break
    jac = regressors(p, theta, d)
    pred = predicted_power_w(p, theta, d)
    res = y - pred
    vif = np.full(3, math.inf)
    cond, sv = math.inf, np.zeros(0)
    ju = (jac @ A)[sel]
    if ju.shape[1]:
        norms = np.linalg.norm(ju, axis=0)
        live = norms > 1e-12 * max(1.0, float(norms.max()))  # a zero regressor (e.g. no coal at all) identifies nothing
        js = ju / np.where(live, norms, 1.0)
        sv = np.linalg.svd(js * live, compute_uv=False)
        cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
        vu = np.full(ju.shape[1], math.inf)
        if live.any():
            sub = js[:, live]
            try:
                vu[live] = np.diag(np.linalg.inv(sub.T @ sub))
            except np.linalg.LinAlgError:
                pass
        free = hold.free()
        for j, k in enumerate(free):
            vif[k] = vu[j]
        if "lambda" in hold.held and 1 in free:
            vif[2] = vu[free.index(1)]  # κ = λ₀ f1 moves with f1
    vif = np.where([k in hold.free() or (k == 2 and 1 in hold.free()) for k in range(3)], vif, np.nan)
    ss_tot = float(np.sum((y[sel] - y[sel].mean()) ** 2))
    r2 = 1.0 - float(np.sum(res[sel] ** 2)) / ss_tot if ss_tot > 0 else -math.inf
    return LinearFit(theta=theta, jacobian=jac, predicted_w=pred, residual_w=res, r2=r2, condition_number=cond,
                     vif=vif, singular_values=sv, iterations=it, hold=hold)


def lag1_autocorrelation(residual, segment) -> float:
    """Lag-1 autocorrelation of the residuals, pairs within one segment only [-]."""
    r = np.asarray(residual, float) - np.mean(residual)
    seg = np.asarray(segment)
    same = seg[1:] == seg[:-1]
    den = float(np.sum(r * r))
    return float(np.sum(r[1:][same] * r[:-1][same]) / den) if den > 0 else 0.0


def block_length(n: int, rho: float) -> int:
    """Moving-block length for AR(1)-like residuals [samples].

    Notes
    -----
    l = c (3n/2)^{1/3} (2ρ/(1 − ρ²))^{2/3}: the AR(1) case of the MSE-optimal moving-block length
    (Bühlmann & Künsch 1999) times c = :data:`BLOCK_FACTOR`, at least 1 and at most n/4.
    """
    rho = min(max(rho, 0.0), 0.99)
    if rho <= 0:
        return 1
    b = BLOCK_FACTOR * (1.5 * n) ** (1 / 3) * (2 * rho / (1 - rho * rho)) ** (2 / 3)
    return int(min(max(1, math.ceil(b)), max(1, n // 4)))


def moving_block_indices(segment, length: int, rng: np.random.Generator) -> np.ndarray:
    """Row indices of one moving-block bootstrap series: blocks of ``length`` drawn within each segment.

    Out[i] is the row whose value takes the place of row i; the rows of a segment are drawn from
    that segment only (no block spans a gap).
    """
    seg = np.asarray(segment)
    out = np.empty(seg.size, dtype=int)
    for s in np.unique(seg):
        idx = np.flatnonzero(seg == s)
        n = idx.size
        lb = min(length, n)
        starts = rng.integers(0, n - lb + 1, size=math.ceil(n / lb))
        local = (starts[:, None] + np.arange(lb)[None, :]).ravel()[:n]
        out[idx] = idx[local]
    return out


def moving_block_resample(residual, segment, length: int, rng: np.random.Generator) -> np.ndarray:
    """One moving-block bootstrap series: blocks of ``length`` drawn within each segment, centred."""
    r = np.asarray(residual, float)
    seg = np.asarray(segment)
    centred = r.copy()
    for s in np.unique(seg):
        m = seg == s
        centred[m] -= r[m].mean()
    return centred[moving_block_indices(seg, length, rng)]


@dataclass(frozen=True)
class Bootstrap:
    """Moving-block bootstrap replicates of θ.

    Attributes
    ----------
    replicates : ndarray, shape (B, 3)
    block_length : int
        [samples].
    lag1 : float
        Residual lag-1 autocorrelation [-].
    """

    replicates: np.ndarray
    block_length: int
    lag1: float


def bootstrap_theta(fit: LinearFit, segment, mask, rng: np.random.Generator, n_boot: int = 400) -> Bootstrap:
    """Refit θ on ŷ + resampled residual blocks, linearised at the fit [-].

    Notes
    -----
    y* = P(θ̂) + r*, r* from a moving-block bootstrap of the residuals within segments; each
    replicate solves the bounded linear problem J θ* ≈ y* − P(θ̂) + J θ̂.
    """
    sel = np.asarray(mask, bool)
    res = fit.residual_w[sel]
    seg = np.asarray(segment)[sel]
    rho = lag1_autocorrelation(res, seg)
    length = block_length(res.size, rho)
    hold = fit.hold if fit.hold is not None else Hold(frozenset(), fit.theta)
    A, _ = hold.basis()
    u_hat = hold.free_of(fit.theta)
    jac = fit.jacobian[sel] @ A
    reps = np.tile(fit.theta, (n_boot, 1))
    if jac.shape[1] == 0:
        return Bootstrap(replicates=reps, block_length=length, lag1=rho)
    base = fit.predicted_w[sel] - jac @ u_hat
    scale = np.linalg.norm(jac, axis=0)
    scale[scale == 0] = 1.0
    js = jac / scale
    lower, upper = hold.bounds()
    lo, hi = lower * scale, upper * scale
    pinv = np.linalg.pinv(js)
    for b in range(n_boot):
        target = fit.predicted_w[sel] + moving_block_resample(res, seg, length, rng) - base
        x = pinv @ target  # the unconstrained solution; the bounded one only where it leaves the box
        if np.any(x < lo) or np.any(x > hi):
            x = lsq_linear(js, target, bounds=(lo, hi), method="bvls").x
        reps[b] = hold.theta(x / scale)
    return Bootstrap(replicates=reps, block_length=length, lag1=rho)
