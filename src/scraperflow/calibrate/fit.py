"""Fitting the friction-type coefficients to logged power, with autocorrelation-consistent intervals.

For a given load history the electrical power P = F_z v_j/η (§4.7–§4.8) is affine in the coal
coefficients (f1, κ = f1 λ) and nearly linear in the chain–pan friction f (which enters the
bends and sprockets through e^{2fα_b} − 1 and the tensions). The regressors φ_k = ∂P/∂θ_k are
built by evaluating :func:`~scraperflow.mechanics.loop_resistances` with unit perturbations of
θ = (f, f1, κ), and θ is found by bounded linear least squares (Gauss–Newton steps with
:func:`scipy.optimize.lsq_linear`; exact in f1 and κ, converged in f).

Drive-log residuals are serially correlated (lag-1 ≈ 0.8 at 1 Hz), so ordinary least-squares
standard errors are several times too small. The fit is therefore feasible GLS with AR(1) errors
(Prais–Winsten within segments, ρ from the least-squares residuals), and the covariance of θ is the
heteroskedasticity-and-autocorrelation-consistent (Newey–West, Bartlett kernel) one of the
prewhitened regression (Andrews & Monahan 1992), with the Andrews (1991) AR(1) plug-in bandwidth,
computed by statsmodels (``cov_type="hac-panel"``, segments as panels).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import statsmodels.api as sm
from scipy.optimize import lsq_linear
from scipy.stats import norm

from scraperflow.calibrate.drive import DrivenLoads
from scraperflow.calibrate.serial import (BLOCK_FACTOR, RHO_MAX, andrews_bandwidth, ar1_coefficient,  # noqa: F401
                                          block_length, lag1_autocorrelation, moving_block_indices,
                                          moving_block_resample, prais_winsten)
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
#: two-sided 95 % quantile of the normal distribution [-]
Z95 = float(norm.ppf(0.975))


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
    ar1 : float
        AR(1) coefficient ρ of the least-squares residuals the fit was prewhitened with [-] (0: ordinary
        least squares).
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
    ar1: float = 0.0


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


#: prior standard deviations of the scenario keys f, f1 and λ [-]: their admitted ranges [0.1, 0.6], [0.1, 0.9]
#: and [0, 1] taken as uniform distributions (width/√12); they set the metric in which the calibrated scenario
#: is the nearest to the prior (:func:`prior_projection`)
PRIOR_SD = np.array([0.5, 0.8, 1.0]) / math.sqrt(12.0)


@dataclass(frozen=True)
class PriorProjection:
    """θ = θ₀ + D u: the prior moved only along the directions of θ that the log determines.

    Attributes
    ----------
    prior : ndarray
        θ₀ = (f, f1, κ) of the prior [-].
    directions : ndarray, shape (3, m)
        D: the m determined directions in θ [-].
    dropped : ndarray, shape (3,)
        The undetermined direction in θ (held at the prior) [-].
    singular_values : ndarray
        Of the regressors in prior-scaled coordinates, largest first [W] (the last one dropped).
    scale : ndarray, shape (3, 3)
        L = G diag(σ): θ − θ₀ = L z, z the prior-scaled coordinates [-].
    condition_number : float
        Of the full regressors (f, f1, κ) with unit-norm columns [-] (the reduced fit's, of
        orthogonal directions, is ≈ 1 and says nothing).

    Notes
    -----
    Same interface as :class:`Hold` (``basis``, ``bounds``, ``theta``, ``free_of``); ``held`` is
    ``{"direction"}``. The free parameters u are unbounded; the caller checks θ against the admitted
    ranges.
    """

    prior: np.ndarray
    directions: np.ndarray
    dropped: np.ndarray
    singular_values: np.ndarray
    scale: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(3))
    condition_number: float = math.nan
    held: frozenset = frozenset({"direction"})

    @property
    def lambda_prior(self) -> float:
        """λ₀ = κ₀/f1₀ [-]."""
        return float(self.prior[2] / self.prior[1]) if self.prior[1] > 0 else 0.0

    def free(self) -> tuple[int, ...]:
        """Every component of θ moves (along the determined directions)."""
        return (0, 1, 2)

    def basis(self) -> tuple[np.ndarray, np.ndarray]:
        """(D, θ₀) with θ = θ₀ + D u [-]."""
        return self.directions, np.asarray(self.prior, float)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Unbounded u."""
        m = self.directions.shape[1]
        return np.full(m, -np.inf), np.full(m, np.inf)

    def theta(self, u) -> np.ndarray:
        """θ of the free parameters u [-]."""
        return np.asarray(self.prior, float) + self.directions @ np.asarray(u, float)

    def free_of(self, theta) -> np.ndarray:
        """u of θ: the least-squares coordinates of θ − θ₀ along D [-]."""
        return np.linalg.lstsq(self.directions, np.asarray(theta, float) - self.prior, rcond=None)[0]

    def nearest(self, theta) -> np.ndarray:
        """The θ of the determined plane nearest to ``theta`` in prior-scaled coordinates [-]: what a noise-free
        log would give if ``theta`` were the truth (its component along the undetermined direction is the
        prior's)."""
        z = np.linalg.solve(self.scale, np.asarray(theta, float) - self.prior)
        v = np.linalg.solve(self.scale, self.dropped)
        return np.asarray(theta, float) - float(z @ v) / float(v @ v) * self.dropped


def prior_projection(prior, jacobian, mask=None, segment=None, rho: float = 0.0, drop: int = 1) -> PriorProjection:
    """The directions of θ a log determines, in coordinates scaled by the prior's uncertainty (MODEL §15).

    Parameters
    ----------
    prior : array_like
        θ₀ = (f, f1, κ) [-].
    jacobian : ndarray, shape (n, 3)
        Regressors ∂P/∂θ at the fit [W].
    mask, segment, rho
        Fitted rows, their segments and the AR(1) ρ the fit was whitened with.
    drop : int
        Number of weakest directions held at the prior.

    Notes
    -----
    The prior is independent in the scenario keys (f, f1, λ) with standard deviations
    :data:`PRIOR_SD`; linearised at the prior, θ = θ₀ + G diag(σ) z with G = ∂(f, f1, f1 λ)/∂(f, f1, λ).
    In z the whitened regressors J G diag(σ) = U S Vᵀ; the weakest ``drop`` right singular vectors
    are what the log cannot tell apart. Fitting u along the others, θ = θ₀ + G diag(σ) V_r u, gives
    of all θ that fit the log equally well the one nearest to the prior in z: the posterior mean of
    a Gaussian prior whose variance along the undetermined direction vanishes relative to the
    data's information there (the ridge / truncated-SVD solution). The calibrated scenario moves
    the prior only along what the log fixes.
    """
    th0 = np.asarray(prior, float)
    jac = np.asarray(jacobian, float)
    sel = np.ones(jac.shape[0], bool) if mask is None else np.asarray(mask, bool)
    seg = np.zeros(jac.shape[0], int) if segment is None else np.asarray(segment)
    lam0 = th0[2] / th0[1] if th0[1] > 0 else 0.0
    G = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, lam0, th0[1]]])
    L = G * PRIOR_SD[None, :]
    jz = prais_winsten(jac[sel], seg[sel], rho) @ L
    _, sv, vt = np.linalg.svd(jz, full_matrices=False)
    keep = vt[: 3 - drop].T
    ju = jac[sel] / np.where(np.linalg.norm(jac[sel], axis=0) > 0, np.linalg.norm(jac[sel], axis=0), 1.0)
    su = np.linalg.svd(ju, compute_uv=False)
    return PriorProjection(prior=th0, directions=L @ keep, dropped=L @ vt[3 - drop:].T[:, 0], singular_values=sv,
                           scale=L, condition_number=float(su[0] / su[-1]) if su[-1] > 0 else math.inf)


def _solve(jac, target, lower, upper) -> np.ndarray:
    scale = np.linalg.norm(jac, axis=0)
    scale[scale == 0] = 1.0
    sol = lsq_linear(jac / scale, target, bounds=(lower * scale, upper * scale), method="bvls")
    return sol.x / scale


def fit_power(p: MechParams, d: DrivenLoads, power_w, mask=None, *, theta0=None, max_iter: int = 20,
              hold: Hold | None = None, segment=None, whiten: bool = True) -> LinearFit:
    """Fit θ = (f, f1, κ) by bounded (feasible generalised) least squares on the measured power.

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
    segment : array_like of int, optional
        Segment of every row (default one segment): no AR(1) pair spans a gap.
    whiten : bool
        Refit with AR(1) errors (Prais–Winsten, ρ from the least-squares residuals); False: ordinary
        least squares.

    Notes
    -----
    Each step solves min ‖W (J Δ − (y − P(θ)))‖ with J = ∂P/∂θ for θ + Δ in the bounds; the
    residual is exactly affine in f1 and κ, so the steps converge in a few iterations. First W = I
    (ordinary least squares); then ρ is the lag-1 autocorrelation of its residuals and W the
    Prais–Winsten quasi-differencing with that ρ (two-step feasible GLS, :func:`prais_winsten`).
    """
    y = np.asarray(power_w, dtype=float)
    sel = np.ones(y.size, bool) if mask is None else np.asarray(mask, bool)
    seg = np.zeros(y.size, int) if segment is None else np.asarray(segment)
    hold = Hold(frozenset(), theta_of(p)) if hold is None else hold
    A, _ = hold.basis()
    lower, upper = hold.bounds()
    theta = np.clip(theta_of(p) if theta0 is None else np.asarray(theta0, float), THETA_LOWER, THETA_UPPER)
    u = np.clip(hold.free_of(theta), lower, upper)
    theta = hold.theta(u)
    it = 0
    rho = 0.0
    for stage in ("ols", "gls") if whiten else ("ols",):
        if stage == "gls":
            rho = ar1_coefficient((y - predicted_power_w(p, theta, d))[sel], seg[sel])
            if rho <= 0:
                break
        for _ in range(max_iter):
            if A.shape[1] == 0:
                break
            it += 1
            jac = regressors(p, theta, d) @ A
            pred = predicted_power_w(p, theta, d)
            new = _solve(prais_winsten(jac[sel], seg[sel], rho),
                         prais_winsten((y - pred + jac @ u)[sel], seg[sel], rho), lower, upper)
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
        if isinstance(hold, PriorProjection):
            vif[:] = np.nan  # u are directions, not components of θ: no per-parameter inflation
        else:
            for j, k in enumerate(free):
                vif[k] = vu[j]
            if "lambda" in hold.held and 1 in free:
                vif[2] = vu[free.index(1)]  # κ = λ₀ f1 moves with f1
    vif = np.where([k in hold.free() or (k == 2 and 1 in hold.free()) for k in range(3)], vif, np.nan)
    ss_tot = float(np.sum((y[sel] - y[sel].mean()) ** 2))
    r2 = 1.0 - float(np.sum(res[sel] ** 2)) / ss_tot if ss_tot > 0 else -math.inf
    return LinearFit(theta=theta, jacobian=jac, predicted_w=pred, residual_w=res, r2=r2, condition_number=cond,
                     vif=vif, singular_values=sv, iterations=it, hold=hold, ar1=rho)


@dataclass(frozen=True)
class Intervals:
    """Covariance and 95 % intervals of θ, and draws of θ for quantities derived from it.

    Attributes
    ----------
    theta : ndarray
        θ̂ [-].
    cov : ndarray, shape (3, 3)
        Covariance of θ̂ (zero rows and columns for held directions and for directions without a
        regressor) [-].
    ci_low, ci_high : ndarray
        θ̂ ∓ 1.96 √diag(cov) [-]; ∓∞ for a component without a regressor.
    replicates : ndarray, shape (B, 3)
        Draws θ* ~ N(θ̂, cov) (the held directions at the prior): the intervals of λ = κ/f1 and of
        the derived shares are their percentiles.
    lag1 : float
        Lag-1 autocorrelation of the residuals (before whitening) [-].
    ar1 : float
        ρ of the Prais–Winsten whitening [-].
    whitened_lag1 : float
        Lag-1 autocorrelation of the whitened residuals [-] (≈ 0 when AR(1) describes them).
    hac_lags : int
        Bartlett bandwidth of the Newey–West covariance (:func:`andrews_bandwidth`) [samples].
    """

    theta: np.ndarray
    cov: np.ndarray
    ci_low: np.ndarray
    ci_high: np.ndarray
    replicates: np.ndarray
    lag1: float
    ar1: float
    whitened_lag1: float
    hac_lags: int


def theta_intervals(fit: LinearFit, segment, mask, rng: np.random.Generator, n_draws: int = 400) -> Intervals:
    """Prewhitened HAC covariance of θ̂ and its 95 % intervals (Andrews & Monahan 1992) [-].

    Notes
    -----
    The fit linearised at θ̂, y − P(θ̂) + J θ̂ ≈ J θ (free directions of the fit's :class:`Hold`,
    unit-norm columns), is whitened with the fit's AR(1) ρ (:func:`prais_winsten`, within
    segments); statsmodels' OLS on it gives the Newey–West covariance with the Bartlett kernel,
    segments as panels (``cov_type="hac-panel"``, no lag spans a gap) and the bandwidth of
    :func:`andrews_bandwidth` from the whitened residuals' lag-1. Whitening removes the bulk of the
    serial correlation, the HAC step what AR(1) does not describe (spikes, model error after
    gaps). Intervals are θ̂ ± 1.96 se; the draws from N(θ̂, cov) carry the covariance to λ and the
    derived shares.

    References
    ----------
    Andrews, D. W. K., Monahan, J. C. (1992). An improved heteroskedasticity and autocorrelation
    consistent covariance matrix estimator. Econometrica 60(4), 953–966.
    Newey, W. K., West, K. D. (1987). A simple, positive semi-definite, heteroskedasticity and
    autocorrelation consistent covariance matrix. Econometrica 55(3), 703–708.
    """
    sel = np.asarray(mask, bool)
    n = fit.residual_w.size
    if sel.shape != (n,) or np.shape(segment) != (n,):
        raise ValueError(f"mask {sel.shape} and segment {np.shape(segment)} must have one entry per residual ({n})")
    res = fit.residual_w[sel]
    seg = np.asarray(segment)[sel]
    lag1 = lag1_autocorrelation(res, seg)
    hold = fit.hold if fit.hold is not None else Hold(frozenset(), fit.theta)
    A, _ = hold.basis()
    jac = fit.jacobian[sel] @ A
    cov = np.zeros((3, 3))
    if jac.shape[1] == 0:
        z = np.zeros(3)
        return Intervals(fit.theta, cov, fit.theta - z, fit.theta + z, np.tile(fit.theta, (n_draws, 1)), lag1,
                         fit.ar1, lag1, 0)
    u_hat = hold.free_of(fit.theta)
    scale = np.linalg.norm(jac, axis=0)
    live = scale > 1e-12 * max(1.0, float(scale.max()))  # a zero regressor (no coal at all): no information
    if not live.any():
        inf = np.where(np.abs(A).sum(axis=1) > 0, np.inf, 0.0)
        return Intervals(fit.theta, cov, fit.theta - inf, fit.theta + inf, np.tile(fit.theta, (n_draws, 1)), lag1,
                         fit.ar1, lag1, 0)
    scale = scale[live]
    xw = prais_winsten(jac[:, live] / scale, seg, fit.ar1)
    ew = prais_winsten(res, seg, fit.ar1)
    wl1 = lag1_autocorrelation(ew, seg)
    lags = andrews_bandwidth(wl1, ew.size)
    ols = sm.OLS(ew + xw @ (u_hat[live] * scale), xw).fit(cov_type="hac-panel",
                                                          cov_kwds={"groups": seg, "maxlags": lags})
    cov_u = np.zeros((live.size, live.size))
    cov_u[np.ix_(live, live)] = np.asarray(ols.cov_params()) / np.outer(scale, scale)
    cov = A @ cov_u @ A.T
    half = Z95 * np.sqrt(np.clip(np.diag(cov), 0.0, None))
    dead = np.abs(A[:, ~live]).sum(axis=1) > 0  # components of θ that move with a dead direction
    half[dead] = np.inf
    draws = rng.multivariate_normal(u_hat, cov_u, size=n_draws, method="eigh")
    _, b = hold.basis()
    reps = b + draws @ A.T
    return Intervals(fit.theta, cov, fit.theta - half, fit.theta + half, reps, lag1, fit.ar1, wl1, lags)
