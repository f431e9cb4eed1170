"""The live advisory model: the load state advanced by telemetry, and the advice (MODEL §16).

Pure: no I/O, no clock. Each good telemetry sample closes one piece of the shearer path, from the
previous good sample to this one, in **event time** (the samples' source timestamps): the
shearer moved from x_{k−1} to x_k (σ and v_q = |Δx|/Δt from the two positions), the chain ran at
the speed reported at t_{k−1} (zero-order hold: a drive runs at its last set speed until the next
report). The piece (a :class:`~scraperflow.coalflow.path.Piece`, full web ω = 1) is solved exactly
by the front-tracking load provider (:class:`~scraperflow.coalflow.front_tracking.FrontTracking`, the
one path model of every command) from the state the last piece left, with the one pass assembly. A
replay at any speed therefore gives the same numbers as real time.

A sample with the chain stopped (v_j = 0) is good: the load stands still while the chain stands,
and the shearer may not cut meanwhile (refused as implausible). A negative chain speed (the chain
in reverse, AFCState REVERSE) is good: the provider solves the reversed piece by the mirror rule
(:mod:`~scraperflow.coalflow.reversal`); the load runs toward the tail, the coal carried past the
tail leaves the conveyor (``Advice.past_tail_t``), and the load-following target holds no new coal
(the shearer's coal runs back, not to the head).

A sample that is out of order, stale, non-finite or off the face is refused with a Bad
:class:`InputStatus` and the state is held: the next good sample continues from the last good one.
A position jump (faster than the machine can haul) is refused too, with the state held, but the
next piece starts from the jumped-to sample (the path in between is unknown; re-anchoring keeps one
glitch from refusing every later sample). A piece the model cannot solve (cutting with a chain too
slow to carry the coal off) is refused likewise.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from scraperflow.coalflow.front_tracking import FrontLoad, FrontTracking
from scraperflow.coalflow.path import Piece
from scraperflow.cycle.schedule import LoadFollowing, required_chain_speed_m_per_s
from scraperflow.errors import InfeasibleSpeedError
from scraperflow.params import CutParams, MechParams
from scraperflow.passmodel import run_checks
from scraperflow.units import J_PER_KWH, KG_PER_T


class InputStatus(Enum):
    """Quality of the last telemetry sample (the OPC UA status the server sets on the inputs)."""

    GOOD = "good"
    #: no sample yet (the first sample only sets the start)
    WAITING = "waiting"
    OUT_OF_ORDER = "out_of_order"
    STALE = "stale"
    NON_FINITE = "non_finite"
    OFF_FACE = "off_face"
    #: the path between two samples cannot be: a position jump faster than the machine can haul, or
    #: cutting with a chain too slow to carry the coal away (no steady load, MODEL §3.3c)
    IMPLAUSIBLE = "implausible"
    #: the model failed on the sample (a bug; the state is held and the server keeps serving)
    MODEL_ERROR = "model_error"
    #: a VFD frequency or motor current whose conversion needs a scenario key that is not set
    MISSING_SCENARIO_KEY = "missing_scenario_key"

    @property
    def is_bad(self) -> bool:
        return self not in (InputStatus.GOOD, InputStatus.WAITING)


@dataclass(frozen=True)
class Sample:
    """One telemetry sample (SI).

    Attributes
    ----------
    time_s : float
        Source timestamp [s] (any epoch; only differences matter).
    shearer_position_m : float
        x_s [m], 0 at the tail, L at the head.
    chain_speed_m_per_s : float
        v_j [m/s].
    power_w : float, optional
        Measured electrical input power of all drives [W] (None: not measured).
    drum_speed_r_per_s : float, optional
        n [r/s] (None: the scenario's), for the drum check.
    """

    time_s: float
    shearer_position_m: float
    chain_speed_m_per_s: float
    power_w: float | None = None
    drum_speed_r_per_s: float | None = None


@dataclass(frozen=True)
class AdvisorSettings:
    """Settings of the advisor (SI).

    Attributes
    ----------
    load_following : LoadFollowing
        ψ_t, q_max, a_max, [v_min, v_max] of the load-following schedule (MODEL §14).
    drum_speed_r_per_s : float
        n [r/s] when the telemetry gives none.
    stale_limit_s : float
        A sample older than this against the caller's clock is stale [s].
    position_tolerance_m : float
        Positions in [−tol, L + tol] are on the face (clipped to [0, L]) [m].
    residual_window_s : float
        Length of the moving mean of the power residual [s].
    residual_band_w : float
        Alarm when |moving mean of the residual| exceeds this [W] (the calibration's band).
    grid_dx_m : float
        Spacing of the reported load profile M(x) [m].
    max_haulage_speed_m_per_s : float
        Two positions further apart than this × their time step are a jump, not a path [m/s]
        (default the machine limit of MODEL §6.1, 30.4 m/min).
    """

    load_following: LoadFollowing
    drum_speed_r_per_s: float
    stale_limit_s: float = 30.0
    position_tolerance_m: float = 0.5
    residual_window_s: float = 60.0
    residual_band_w: float = 100e3
    grid_dx_m: float = 1.0
    max_haulage_speed_m_per_s: float = 30.4 / 60.0

    def __post_init__(self):
        for name in ("stale_limit_s", "residual_window_s", "residual_band_w", "grid_dx_m", "drum_speed_r_per_s",
                     "max_haulage_speed_m_per_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0, got {v}")
        if not (math.isfinite(self.position_tolerance_m) and self.position_tolerance_m >= 0):
            raise ValueError(f"position_tolerance_m [m] must be finite and >= 0, got {self.position_tolerance_m}")


@dataclass(frozen=True)
class Advice:
    """The advice after one sample (SI unless the name says otherwise).

    Attributes
    ----------
    time_s : float
        Event time of the state [s] (the last good sample).
    status : InputStatus
        Quality of the sample just offered (Bad: refused, the state held).
    grid_m : ndarray
        Points of the load profile [m].
    load_kg_per_m : ndarray
        M(x) at ``grid_m`` [kg/m].
    coal_on_conveyor_t : float
        ∫M dx [t].
    trough_utilisation_pct : float
        max_x M / q_max [%].
    recommended_chain_speed_m_per_s : float
        The load-following speed (§14): target max(v_need, hold), ramped down at ≤ a_max [m/s].
    target_chain_speed_m_per_s : float
        The target before the ramp limit [m/s].
    predicted_power_w : float
        P_el = F_z v_j/η at the state's time, all drives [W].
    pass_energy_kwh : float
        W = ∫k_E P_el dt since the pass started [kWh].
    pass_coal_t : float
        Coal cut since the pass started [t].
    specific_energy_kwh_per_t : float
        pass energy / pass coal [kWh/t] (NaN before any coal).
    pass_direction : int
        σ of the current pass (0 before the shearer moved).
    residual_w, residual_mean_w : float
        Measured − predicted power, and its moving mean [W] (NaN without measured power).
    residual_alarm : bool
        |moving mean| > the band.
    constraints : dict
        g_cap, g_pow, g_ten, g_drum of the last piece (g ≤ 0 satisfied) [-].
    warnings : tuple of str
        One line per exceeded check.
    past_tail_t : float
        Coal a reversed chain carried past the tail since the start [t] (it leaves the conveyor there:
        there is no discharge at the tail).
    """

    time_s: float
    status: InputStatus
    grid_m: np.ndarray
    load_kg_per_m: np.ndarray
    coal_on_conveyor_t: float
    trough_utilisation_pct: float
    recommended_chain_speed_m_per_s: float
    target_chain_speed_m_per_s: float
    predicted_power_w: float
    pass_energy_kwh: float
    pass_coal_t: float
    specific_energy_kwh_per_t: float
    pass_direction: int
    residual_w: float
    residual_mean_w: float
    residual_alarm: bool
    constraints: dict = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    past_tail_t: float = 0.0


class _HoldWindows:
    """The hold windows of the load-following schedule, (t_clear, v) with v falling as t_clear rises.

    A window (t_clear, v) keeps the target ≥ v until t_clear (coal loaded at speed v is still on
    the conveyor). A window dominated by a later, faster one is dropped, so the list stays short.
    """

    def __init__(self):
        self.items: deque[tuple[float, float]] = deque()

    def add(self, t_clear: float, v: float) -> None:
        while self.items and self.items[-1][0] <= t_clear and self.items[-1][1] <= v:
            self.items.pop()
        if not self.items or self.items[-1][1] > v:
            self.items.append((t_clear, v))

    def expire(self, now: float) -> list[tuple[float, float]]:
        """Drop and return the windows that ended at or before ``now``."""
        out = []
        while self.items and self.items[0][0] <= now:
            out.append(self.items.popleft())
        return out

    def speed(self) -> float:
        return self.items[0][1] if self.items else -math.inf


class Advisor:
    """The live model of one face: feed :meth:`step` samples, read the :class:`Advice` it returns.

    Parameters
    ----------
    cut, mech : CutParams, MechParams
        The face (a calibrated scenario's parameters are used as given).
    settings : AdvisorSettings

    Raises
    ------
    UnsupportedSettingError
        A setting front tracking cannot honour (loss, plate lateral height, pulsation).
    """

    def __init__(self, cut: CutParams, mech: MechParams, settings: AdvisorSettings):
        self.provider = FrontTracking(cut, mech)  # refuses, by name, what front tracking cannot honour
        self.c, self.p, self.s = cut, mech, settings
        L = float(cut.length_m)
        self.length_m = L
        n = max(1, int(math.ceil(L / settings.grid_dx_m)))
        self.grid_m = (np.arange(n) + 0.5) * (L / n)
        self.per_m = cut.web_depth_m * cut.mining_height_m * cut.density_kg_per_m3 * cut.recovery_rate
        self.web_knots = ((0.0, 1.0), (L, 1.0))
        self.state = FrontLoad.empty(1, L)
        self._past_tail_kg = 0.0
        self._last: Sample | None = None
        self._last_x = math.nan
        self._direction = 0  # last direction of travel (0: never moved)
        self._pass_direction = 0
        self._pass_energy_j = 0.0
        self._pass_coal_kg = 0.0
        self._power_w = math.nan
        self._holds = _HoldWindows()
        self._rec = settings.load_following.chain_speed_min_m_per_s
        self._target = self._rec
        self._residuals: deque[tuple[float, float]] = deque()
        self._residual_sum = 0.0
        self._residual = math.nan
        self._constraints: dict = {}
        self._warnings: tuple[str, ...] = ()
        self.last_advice = self._advice(InputStatus.WAITING, math.nan)

    # ------------------------------------------------------------------------------------------
    def validate(self, sample: Sample, now_s: float | None = None) -> InputStatus:
        """The status of ``sample`` against the state, without changing it."""
        vals = [sample.time_s, sample.shearer_position_m, sample.chain_speed_m_per_s]
        vals += [v for v in (sample.power_w, sample.drum_speed_r_per_s) if v is not None]
        if not all(math.isfinite(float(v)) for v in vals):
            return InputStatus.NON_FINITE
        if sample.drum_speed_r_per_s is not None and sample.drum_speed_r_per_s <= 0:
            return InputStatus.NON_FINITE
        tol = self.s.position_tolerance_m
        if not (-tol <= sample.shearer_position_m <= self.length_m + tol):
            return InputStatus.OFF_FACE
        if self._last is not None and sample.time_s <= self._last.time_s:
            return InputStatus.OUT_OF_ORDER
        if now_s is not None and now_s - sample.time_s > self.s.stale_limit_s:
            return InputStatus.STALE
        return InputStatus.GOOD

    def step(self, sample: Sample, now_s: float | None = None) -> Advice:
        """Advance the state to ``sample.time_s`` and return the advice.

        Parameters
        ----------
        sample : Sample
        now_s : float, optional
            The receiver's clock on the same epoch as the timestamps [s], only for the staleness
            check (the model itself never reads a clock).

        Returns
        -------
        Advice
            With a Bad status (and the previous state) when the sample is refused.
        """
        status = self.validate(sample, now_s)
        if status.is_bad:
            return self._refuse(status)
        x = min(max(float(sample.shearer_position_m), 0.0), self.length_m)
        prev = self._last
        if prev is None:
            self._last, self._last_x = sample, x
            self.last_advice = self._advice(InputStatus.GOOD, sample.time_s)
            return self.last_advice
        if abs(x - self._last_x) > self.s.max_haulage_speed_m_per_s * (sample.time_s - prev.time_s):
            # the path in between is unknown: the state is held and the next piece starts here
            self._last, self._last_x = sample, x
            return self._refuse(InputStatus.IMPLAUSIBLE)
        try:
            self._advance(prev, self._last_x, sample, x)
        except InfeasibleSpeedError:
            return self._refuse(InputStatus.IMPLAUSIBLE)
        self._last, self._last_x = sample, x
        if sample.power_w is not None:
            self._add_residual(sample.time_s, float(sample.power_w) - self._power_w)
        self.last_advice = self._advice(InputStatus.GOOD, sample.time_s)
        return self.last_advice

    def _refuse(self, status: InputStatus) -> Advice:
        self.last_advice = replace_status(self.last_advice, status)
        return self.last_advice

    # ------------------------------------------------------------------------------------------
    def _advance(self, prev: Sample, x0: float, now: Sample, x1: float) -> None:
        c, p, lf = self.c, self.p, self.s.load_following
        dt = float(now.time_s - prev.time_s)
        dx = x1 - x0
        moving = abs(dx) > 1e-9
        direction = (1 if dx > 0 else -1) if moving else self._direction
        sigma = direction if direction != 0 else -1
        v_q = abs(dx) / dt if moving else 0.0
        v_j = float(prev.chain_speed_m_per_s)
        if v_j == 0.0:
            self._hold_stopped(dt, moving)
            return
        # solve first: a piece the model refuses (InfeasibleSpeedError) leaves every counter as it was;
        # piece-local time (epoch timestamps, ~1.8e9 s, would cost the quadrature weights 7 digits)
        pc = Piece.of(sigma, x0, v_q, v_j, dt, 0.0, web_knots=self.web_knots if moving else ())
        res = self.provider.piece(self.state, pc)  # v_j < 0: the mirror rule (coalflow.reversal)
        d = res.assembled
        self.state = res.end_state
        self._past_tail_kg += float(res.past_tail_kg[0])
        if moving:
            if sigma != self._pass_direction:  # a new pass starts when the shearer runs the other way
                self._pass_direction = sigma
                self._pass_energy_j = 0.0
                self._pass_coal_kg = 0.0
            self._direction = sigma
        self._pass_energy_j += float(d.totals.energy_j[0])
        self._pass_coal_kg += float(res.cut_kg[0])
        self._power_w = float(d.electrical_power_w[0, -1])
        # §6.4 checks of the piece
        n_d = now.drum_speed_r_per_s if now.drum_speed_r_per_s is not None else self.s.drum_speed_r_per_s
        rate = self.per_m * v_q
        # the one aggregate of the checks of a run (passmodel.run_checks), as every command builds them
        chk = run_checks(c, p, (sigma,), rate, abs(v_j), v_q, n_d, res.peak_load_kg_per_m,
                         d.totals.peak_electrical_power_w, d.totals.max_chain_tension_n)
        g = chk.constraints.as_dict()
        self._constraints = g
        self._warnings = tuple(_WARNING[k].format(g=v) for k, v in g.items() if v > 0)
        # load-following target (§14): v_need while loading, held while that coal is on the conveyor
        t1 = float(now.time_s)
        if moving and v_j > 0:
            need = float(required_chain_speed_m_per_s(c.closure, rate, v_q, sigma, lf.target_load_kg_per_m,
                                                      v_low=lf.chain_speed_min_m_per_s,
                                                      v_high=lf.chain_speed_max_m_per_s))
            x_last = min(max(x1 - c.drum_spacing_m / 2 - c.zone_width_m / 2, 0.0), self.length_m)
            self._holds.add(t1 + (self.length_m - x_last) / (c.closure.surcharge_speed_ratio * need), need)
        a = lf.chain_acceleration_m_per_s2
        # the ramp envelope, causal part: max_s≤t [v*(s) − a (t − s)]
        env = self._rec - a * dt
        for t_clear, v in self._holds.expire(t1):
            env = max(env, v - a * (t1 - t_clear))
        self._target = max(lf.chain_speed_min_m_per_s, self._holds.speed())
        self._rec = max(self._target, env)

    def _hold_stopped(self, dt: float, moving: bool) -> None:
        """A piece with the chain stopped (v_j = 0): nothing moves and no power is drawn.

        Cutting with the chain stopped has no solution (the coal cannot be carried off): refused
        as implausible, state held. Otherwise the load stands still, so the hold windows of the
        load-following target move on by the stop's duration (the coal is still on the conveyor).
        """
        if moving:
            raise InfeasibleSpeedError("the shearer moved while the chain stood (v_j = 0)")
        self._holds.items = deque((t + dt, v) for t, v in self._holds.items)
        self._power_w = 0.0

    def _add_residual(self, t: float, r: float) -> None:
        self._residual = r
        self._residuals.append((t, r))
        self._residual_sum += r
        while self._residuals and self._residuals[0][0] < t - self.s.residual_window_s:
            self._residual_sum -= self._residuals.popleft()[1]

    def _advice(self, status: InputStatus, t: float) -> Advice:
        load = self.state.on_cells(self.grid_m)[0]
        mass = float(self.state.mass_kg()[0])
        q_max = self.p.trough_capacity_kg_per_m
        n_res = len(self._residuals)
        mean = self._residual_sum / n_res if n_res else math.nan
        coal_t = self._pass_coal_kg / KG_PER_T
        e_kwh = self._pass_energy_j / J_PER_KWH
        alarm = bool(n_res and abs(mean) > self.s.residual_band_w)
        warnings = self._warnings + (("power residual: moving mean outside the calibration band",) if alarm else ())
        return Advice(
            time_s=float(t), status=status, grid_m=self.grid_m, load_kg_per_m=load,
            coal_on_conveyor_t=mass / KG_PER_T, trough_utilisation_pct=100.0 * float(np.max(load, initial=0.0)) / q_max,
            recommended_chain_speed_m_per_s=self._rec, target_chain_speed_m_per_s=self._target,
            predicted_power_w=self._power_w, pass_energy_kwh=e_kwh, pass_coal_t=coal_t,
            specific_energy_kwh_per_t=e_kwh / coal_t if coal_t > 0 else math.nan,
            pass_direction=self._pass_direction, residual_w=self._residual, residual_mean_w=mean,
            residual_alarm=alarm, constraints=dict(self._constraints), warnings=warnings,
            past_tail_t=self._past_tail_kg / KG_PER_T)


_WARNING = {
    "g_cap": "trough capacity: peak load outside the loading zones exceeds q_max (g_cap = {g:.3f})",
    "g_pow": "installed power: k·P_el exceeds the rated drive power (g_pow = {g:.3f})",
    "g_ten": "chain strength: tension above the safety-factor limit (g_ten = {g:.3f})",
    "g_drum": "drum loading: drum rate above the vane capacity (g_drum = {g:.3f})",
}


def replace_status(advice: Advice, status: InputStatus) -> Advice:
    """The same advice with another input status (a refused sample holds the state)."""
    from dataclasses import replace

    return replace(advice, status=status)


def advisor_for(scenario, **settings) -> Advisor:
    """An :class:`Advisor` for a scenario (``scraperflow calibrate``'s calibrated one as given).

    ``settings`` override the fields of :class:`AdvisorSettings` other than ``load_following``
    (the scenario's ``[cycle]`` settings, :func:`~scraperflow.cycle.setup.load_following_settings`)
    and ``drum_speed_r_per_s`` (the scenario's).
    """
    from scraperflow.adapter import cut_params, mech_params
    from scraperflow.cycle.setup import load_following_settings

    s = AdvisorSettings(load_following=load_following_settings(scenario),
                        drum_speed_r_per_s=scenario.speeds.drum_speed_r_per_min / 60.0, **settings)
    return Advisor(cut_params(scenario), mech_params(scenario), s)
