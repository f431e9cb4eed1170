"""Transport closures of the coal on the chain: the flux f(M) of ∂M/∂t + ∂f(M)/∂x = q_s (docs/model.md §3.1, §3.5).

Two closures exist:

* ``constant_ratio`` (§3.1): f(M) = ξ v_j M, the coal moves at a fixed fraction ξ of the chain speed;
* ``flight_spill`` (§3.5): the flights carry what they hold at chain speed, the surcharge above
  the flight tops slides back over them,

      f(M) = v_j [M − (1 − β) G(M)],
      G(M) = 0 (M ≤ M*),  (M − M*)²/(2δ) (M* < M ≤ M* + δ),  M − M* − δ/2 (M > M* + δ).

f is increasing and concave, f′ ∈ [β v_j, v_j]. With β = ξ and M* = δ = 0 it is the
constant-ratio flux exactly. Pure functions of float64 arrays; no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scraperflow.params import SpillDispersion

#: Flight pitch of the DEM deck the spill law was fitted on [m] (docs/dem.md, "The case").
DEM_FLIGHT_PITCH_M = 1.0

#: Equal segments of φ_K over the spill onset [M*, M* + δ] (MODEL §3.6 accuracy: measured in
#: tests/coalflow/test_front_tracking.py, the cycle energy within 1e-4 of the finite volumes).
DEFAULT_ONSET_SEGMENTS = 16


@dataclass(frozen=True)
class FlightSpill:
    """The flight-spill closure (§3.5).

    Attributes
    ----------
    surcharge_speed_ratio : float
        β, speed of the surcharge above the flight tops as a fraction of v_j [-], 0 < β ≤ 1.
    flight_held_load_kg_per_m : float
        M*, the load the flights carry without spill [kg/m], ≥ 0.
    spill_transition_kg_per_m : float
        δ, width of the spill onset [kg/m], ≥ 0 (0: a kink at M*).
    dispersion : SpillDispersion
        ``none`` (the continuum closure) or ``compartment``: the finite volumes apply the spill
        between flight compartments of ``flight_pitch_m`` in the chain frame
        (:mod:`scraperflow.coalflow.compartments`); front tracking refuses it.
    flight_pitch_m : float
        Flight pitch p_f of the compartments [m] (default: the DEM deck's 1 m, on which the spill
        law was fitted; not a scenario key).
    flight_origin_m : float
        Position of one flight at t = 0 [m] (compartment phase).
    """

    surcharge_speed_ratio: float
    flight_held_load_kg_per_m: float
    spill_transition_kg_per_m: float = 0.0
    dispersion: SpillDispersion = SpillDispersion.NONE
    flight_pitch_m: float = DEM_FLIGHT_PITCH_M
    flight_origin_m: float = 0.0

    def __post_init__(self):
        b, m, d = self.surcharge_speed_ratio, self.flight_held_load_kg_per_m, self.spill_transition_kg_per_m
        if not (0.0 < b <= 1.0):
            raise ValueError(f"surcharge_speed_ratio β [-] must lie in (0, 1], got {b}")
        if not (m >= 0.0 and np.isfinite(m)):
            raise ValueError(f"flight_held_load_kg_per_m M* [kg/m] must be finite and >= 0, got {m}")
        if not (d >= 0.0 and np.isfinite(d)):
            raise ValueError(f"spill_transition_kg_per_m δ [kg/m] must be finite and >= 0, got {d}")
        object.__setattr__(self, "dispersion", SpillDispersion(self.dispersion))
        if not (np.isfinite(self.flight_pitch_m) and self.flight_pitch_m > 0 and np.isfinite(self.flight_origin_m)):
            raise ValueError(f"flight_pitch_m [m] must be finite and > 0 and flight_origin_m [m] finite, got "
                             f"{self.flight_pitch_m}, {self.flight_origin_m}")

    @classmethod
    def constant_ratio(cls, coal_velocity_ratio: float) -> "FlightSpill":
        """The constant-ratio model as a flight-spill closure: β = ξ, M* = δ = 0 (V20)."""
        return cls(float(coal_velocity_ratio), 0.0, 0.0)

    @property
    def is_linear(self) -> bool:
        """True when f(M) = β v_j M exactly: β = 1 (nothing slides back) or M* = δ = 0 (constant ratio ξ = β)."""
        return self.surcharge_speed_ratio == 1.0 or (
            self.flight_held_load_kg_per_m == 0.0 and self.spill_transition_kg_per_m == 0.0)

    @property
    def effective_held_load_kg_per_m(self) -> float:
        """M_e = M* + δ/2 [kg/m]: ξ(M) = β + (1 − β) M_e/M for M ≥ M* + δ."""
        return self.flight_held_load_kg_per_m + 0.5 * self.spill_transition_kg_per_m

    # ----------------------------------------------------------------------------------------
    def flux_shape(self, load_kg_per_m):
        """φ(M) = f(M)/v_j = M − (1 − β) G(M) [kg/m], the flux per unit chain speed (§3.6)."""
        m = np.asarray(load_kg_per_m, dtype=float)
        return m - (1.0 - self.surcharge_speed_ratio) * self.spill(m)

    def breakpoints(self, onset_segments: int = DEFAULT_ONSET_SEGMENTS) -> tuple[np.ndarray, np.ndarray, float]:
        """Breakpoints of the piecewise-linear interpolant φ_K of φ that front tracking solves (§3.6).

        Parameters
        ----------
        onset_segments : int
            K, equal segments over the spill onset [M*, M* + δ] (φ is quadratic there; equal
            spacing is the best placement for a constant second derivative, the L1 error of a
            fan falls as K⁻²). Ignored when δ = 0.

        Returns
        -------
        (m [kg/m], φ(m) [kg/m], slope beyond the last breakpoint [-])
            m_0 = 0 < m_1 < … < m_K. φ_K is exact below M* (slope 1) and beyond M* + δ (slope β):
            the constant ratio (M* = δ = 0) is one segment, exact.
        """
        if onset_segments < 1:
            raise ValueError(f"onset_segments must be >= 1, got {onset_segments}")
        ms, d = self.flight_held_load_kg_per_m, self.spill_transition_kg_per_m
        pts = [0.0]
        if ms > 0.0:
            pts.append(ms)
        if d > 0.0:
            pts.extend(ms + d * np.arange(1, onset_segments + 1) / onset_segments)
        m = np.array(pts, dtype=float)
        return m, np.asarray(self.flux_shape(m), dtype=float), float(self.surcharge_speed_ratio)

    def spill(self, load_kg_per_m):
        """G(M) [kg/m], the surcharge that slides back (per unit (1 − β) v_j).

        Notes
        -----
        G = 0 for M ≤ M*; (M − M*)²/(2δ) for M* < M ≤ M* + δ; M − M* − δ/2 beyond.
        """
        m = np.asarray(load_kg_per_m, dtype=float)
        ms, d = self.flight_held_load_kg_per_m, self.spill_transition_kg_per_m
        y = np.maximum(m - ms, 0.0)
        if d == 0.0:
            return y
        return np.where(y <= d, y * y / (2.0 * d), y - 0.5 * d)

    def spill_slope(self, load_kg_per_m):
        """G′(M) [-] ∈ [0, 1]."""
        m = np.asarray(load_kg_per_m, dtype=float)
        ms, d = self.flight_held_load_kg_per_m, self.spill_transition_kg_per_m
        y = np.maximum(m - ms, 0.0)
        if d == 0.0:
            return np.where(m > ms, 1.0, 0.0)
        return np.minimum(y / d, 1.0)

    def flux(self, load_kg_per_m, chain_speed_m_per_s):
        """f(M) = v_j [M − (1 − β) G(M)] [kg/s]."""
        m = np.asarray(load_kg_per_m, dtype=float)
        return np.asarray(chain_speed_m_per_s, dtype=float) * (m - (1.0 - self.surcharge_speed_ratio) * self.spill(m))

    def back_spill_flux(self, load_kg_per_m, chain_speed_m_per_s):
        """g(M) = v_j (1 − β) G(M) [kg/s], the coal that slides back across a flight."""
        return np.asarray(chain_speed_m_per_s, dtype=float) * (1.0 - self.surcharge_speed_ratio) * self.spill(load_kg_per_m)

    def characteristic_speed(self, load_kg_per_m, chain_speed_m_per_s):
        """f′(M) = v_j [1 − (1 − β) G′(M)] ∈ [β v_j, v_j] [m/s]."""
        return np.asarray(chain_speed_m_per_s, dtype=float) * (
            1.0 - (1.0 - self.surcharge_speed_ratio) * self.spill_slope(load_kg_per_m))

    def coal_speed(self, load_kg_per_m, chain_speed_m_per_s):
        """Mean coal speed v_c(M) = f(M)/M, v_c(0) = v_j [m/s]."""
        m = np.asarray(load_kg_per_m, dtype=float)
        v = np.asarray(chain_speed_m_per_s, dtype=float)
        f = self.flux(m, v)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(m > 0, f / np.where(m > 0, m, 1.0), v)

    def steady_load(self, mean_rate_kg_per_s, chain_speed_m_per_s, haulage_speed_m_per_s, direction: int):
        """Steady load behind a source moving at σ v_q: the root q of f(q) − σ v_q q = Q̄ [kg/m].

        Parameters
        ----------
        mean_rate_kg_per_s : array_like
            Q̄ [kg/s] (use w_up Q̄ between the drums).
        chain_speed_m_per_s, haulage_speed_m_per_s : array_like
            v_j, v_q [m/s].
        direction : int
            σ = ±1.

        Returns
        -------
        ndarray
            q [kg/m]; ``inf`` where no root exists: β v_j ≤ σ v_q and the load would have to rise
            above the maximum of f(q) − σ v_q q (the load behind the shearer grows without bound).

        Notes
        -----
        q = Q̄/(v_j − σv_q) if that is ≤ M*; q = (Q̄ − (1 − β) v_j M_e)/(β v_j − σ v_q) if that is
        ≥ M* + δ; in between the smaller root of v_j(1−β)y²/(2δ) − (v_j − σv_q) y + Q̄ − (v_j − σv_q)M* = 0,
        q = M* + y (§3.5). The root is unique because f′ − σ v_q ≥ β v_j − σ v_q > 0. When
        β v_j ≤ σ v_q, h(q) = f(q) − σ v_q q rises to a maximum and falls; the load behind the
        shearer is then the smallest root if Q̄ ≤ max h (the coal never spills enough to be
        overtaken), else there is none.
        """
        rate = np.asarray(mean_rate_kg_per_s, dtype=float)
        v_j = np.asarray(chain_speed_m_per_s, dtype=float)
        v_q = np.asarray(haulage_speed_m_per_s, dtype=float)
        beta, ms, d = self.surcharge_speed_ratio, self.flight_held_load_kg_per_m, self.spill_transition_kg_per_m
        b = v_j - direction * v_q  # slope of f(q) − σ v_q q below M*
        b_hi = beta * v_j - direction * v_q  # slope beyond M* + δ
        ok = b_hi > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            q_lo = rate / np.where(b > 0, b, 1.0)
            q_hi = (rate - (1.0 - beta) * v_j * self.effective_held_load_kg_per_m) / np.where(ok, b_hi, 1.0)
            if d > 0:
                a = v_j * (1.0 - beta) / (2.0 * d)
                c = rate - b * ms
                disc = b * b - 4.0 * a * c
                y = 2.0 * c / (b + np.sqrt(np.maximum(disc, 0.0)))
                q_mid = ms + y
                mid_ok = (disc >= 0) & (y <= d)
            else:
                q_mid = q_hi
                mid_ok = np.zeros(np.shape(q_hi), dtype=bool)
        low = (b > 0) & (q_lo <= ms)
        q = np.where(low, q_lo, np.where(ok & (q_hi >= ms + d), q_hi, q_mid))
        # without a finite slope beyond M* + δ (β v_j ≤ σ v_q) a root exists only below the top of h
        return np.where(ok, q, np.where(low, q_lo, np.where(mid_ok & (b > 0), q_mid, np.inf)))


@dataclass(frozen=True)
class TabulatedRatio:
    """A closure from a table: the coal speed ratio ξ_k = v_c/v_j measured at loads m_k (§3.6 "one closure object").

    φ(M) = f(M)/v_j is the piecewise-linear interpolant through (0, 0) and (m_k, ξ_k m_k), extended
    beyond the last load with the slope of the last segment. It must be increasing and concave
    (slopes decreasing, the first ≤ 1: no coal faster than the chain), the conditions every
    provider relies on.

    Attributes
    ----------
    loads_kg_per_m : tuple of float
        m_k [kg/m], ascending, > 0.
    speed_ratios : tuple of float
        ξ_k [-] in (0, 1].
    """

    loads_kg_per_m: tuple[float, ...]
    speed_ratios: tuple[float, ...]

    def __post_init__(self):
        m = np.asarray(self.loads_kg_per_m, dtype=float)
        xi = np.asarray(self.speed_ratios, dtype=float)
        if m.ndim != 1 or m.size < 1 or m.shape != xi.shape:
            raise ValueError("loads_kg_per_m [kg/m] and speed_ratios [-] must be 1-d of equal length >= 1")
        if not (np.all(np.isfinite(m)) and m[0] > 0 and np.all(np.diff(m) > 0)):
            raise ValueError(f"loads_kg_per_m [kg/m] must be finite, > 0 and ascending, got {m.tolist()}")
        if not (np.all(np.isfinite(xi)) and np.all(xi > 0) and np.all(xi <= 1)):
            raise ValueError(f"speed_ratios [-] must lie in (0, 1], got {xi.tolist()}")
        slopes = np.diff(np.r_[0.0, m * xi]) / np.diff(np.r_[0.0, m])
        if np.any(slopes <= 0) or np.any(np.diff(slopes) > 1e-12):
            raise ValueError(f"the tabulated flux φ = ξ M must be increasing and concave (segment slopes "
                             f"{np.round(slopes, 6).tolist()} must be positive and decreasing)")

    @property
    def _table(self):
        m = np.r_[0.0, np.asarray(self.loads_kg_per_m, dtype=float)]
        return m, m * np.r_[1.0, np.asarray(self.speed_ratios, dtype=float)]

    @property
    def surcharge_speed_ratio(self) -> float:
        """The slowest characteristic speed ratio min φ′ (that of the last segment) [-]."""
        m, p = self._table
        return float((p[-1] - p[-2]) / (m[-1] - m[-2]))

    @property
    def is_linear(self) -> bool:
        return False

    def flux_shape(self, load_kg_per_m):
        """φ(M) [kg/m]."""
        mm = np.asarray(load_kg_per_m, dtype=float)
        m, p = self._table
        return np.where(mm <= m[-1], np.interp(mm, m, p), p[-1] + self.surcharge_speed_ratio * (mm - m[-1]))

    def breakpoints(self, onset_segments: int = DEFAULT_ONSET_SEGMENTS) -> tuple[np.ndarray, np.ndarray, float]:
        """The table itself (φ is piecewise linear: exact); ``onset_segments`` is not used."""
        m, p = self._table
        return m.copy(), p.copy(), self.surcharge_speed_ratio

    def flux(self, load_kg_per_m, chain_speed_m_per_s):
        """f(M) = v_j φ(M) [kg/s]."""
        return np.asarray(chain_speed_m_per_s, dtype=float) * self.flux_shape(load_kg_per_m)

    def back_spill_shape(self, load_kg_per_m):
        """M − φ(M) [kg/m]: what slides back per unit chain travel (the finite volumes' spill term)."""
        mm = np.asarray(load_kg_per_m, dtype=float)
        return mm - self.flux_shape(mm)

    def steady_load(self, mean_rate_kg_per_s, chain_speed_m_per_s, haulage_speed_m_per_s, direction: int):
        """Root q of v_j φ(q) − σ v_q q = Q̄ [kg/m] (``inf`` where none: the slowest speed ≤ σ v_q)."""
        rate = np.asarray(mean_rate_kg_per_s, dtype=float)
        v_j = np.asarray(chain_speed_m_per_s, dtype=float)
        u = direction * np.asarray(haulage_speed_m_per_s, dtype=float) / v_j
        target = rate / v_j
        m, p = self._table
        rate, u, target = np.broadcast_arrays(rate, u, target)
        q = np.full(rate.shape, np.inf)
        done = np.zeros(rate.shape, dtype=bool)
        for k in range(m.size - 1):
            slope = (p[k + 1] - p[k]) / (m[k + 1] - m[k]) - u
            psi_hi = p[k + 1] - u * m[k + 1]
            hit = ~done & (target <= psi_hi) & (slope > 0)
            q = np.where(hit, m[k] + (target - (p[k] - u * m[k])) / np.where(slope > 0, slope, 1.0), q)
            done |= hit
        slope = self.surcharge_speed_ratio - u
        last = ~done & (slope > 0)
        q = np.where(last, m[-1] + (target - (p[-1] - u * m[-1])) / np.where(slope > 0, slope, 1.0), q)
        return q
