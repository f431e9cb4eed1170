"""Box–Behnken designs in coded and natural units, and their responses from the model.

The design is built by :func:`pyDOE3.bbdesign` and reordered into the standard order of
docs/model.md §9.1 (Design-Expert's order: factor pairs in lexicographic order, the first
factor of each pair varying fastest, then the centre runs).

Coded and natural units are related by ``natural = centre + half_range · coded`` with
``centre = (low + high)/2`` and ``half_range = (high − low)/2`` of each :class:`Factor`.

References
----------
Box G.E.P., Behnken D.W. (1960), Some new three level designs for the study of quantitative
variables, *Technometrics* 2(4), 455–475.
"""

from __future__ import annotations

import importlib
import math
import re
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pandas as pd
from pyDOE3 import bbdesign

from scraperflow.errors import InfeasibleSpeedError, RunsFileError, ScenarioError
from scraperflow.adapter import lump_params
from scraperflow.lump import lump_area_m2
from scraperflow.scenario import unit_of

#: Letters used as coded factor names (Design-Expert skips "I").
FACTOR_CODES = "ABCDEFGHJKLMNOPQRSTUVWXYZ"

#: Canonical names of the three speed factors, in the order A, B, C [m/min, m/min, r/min].
SPEED_FACTOR_NAMES = ("haulage_speed_m_per_min", "chain_speed_m_per_min", "drum_speed_r_per_min")

#: Symbol and plain-language label of each speed factor.
SPEED_FACTOR_META: dict[str, tuple[str, str]] = {
    "haulage_speed_m_per_min": ("v_q", "haulage speed"),
    "chain_speed_m_per_min": ("v_j", "chain speed"),
    "drum_speed_r_per_min": ("n", "drum speed"),
}

#: Smallest and largest number of factors of a response-surface analysis of runs.
MIN_FACTORS, MAX_FACTORS = 2, 6

#: Response computed by :mod:`scraperflow.lump` (the other model responses come from
#: :func:`scraperflow.model.evaluate_batch`).
LUMP_RESPONSE = "sa_mm2"

#: Suffixes of the BatchResult fields that echo the input speeds (not responses).
_INPUT_SUFFIXES = ("_m_per_s", "_r_per_s")

_UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_kwh_per_t", "kWh/t"),
    ("_kg_per_s", "kg/s"),
    ("_kg_per_m", "kg/m"),
    ("_r_per_s", "r/s"),
    ("_m_per_min", "m/min"),
    ("_r_per_min", "r/min"),
    ("_m_per_s", "m/s"),
    ("_mm2", "mm²"),
    ("_kwh", "kWh"),
    ("_kg", "kg"),
    ("_j", "J"),
    ("_w", "W"),
    ("_n", "N"),
    ("_s", "s"),
    ("_m", "m"),
)


def response_unit(name: str) -> str:
    """Unit of a response or factor from its name suffix, e.g. ``"energy_j"`` -> ``"J"``.

    Parameters
    ----------
    name : str
        Canonical column name carrying its unit as a suffix.

    Returns
    -------
    str
        The unit, or ``"-"`` when the name has no known unit suffix.
    """
    if not isinstance(name, str) or not name:
        raise ValueError("name must be a non-empty string")
    for suffix, unit in _UNIT_SUFFIXES:
        if name.endswith(suffix):
            return unit
    return "-"


def factor_unit(name: str) -> str:
    """Unit of a factor column from its name suffix, e.g. ``"time_min"`` -> ``"min"``.

    The suffixes of the scenario keys (:func:`scraperflow.scenario.unit_of`) come first, then
    those of the responses (:func:`response_unit`); ``"-"`` when neither knows the suffix.
    """
    unit = unit_of(name)
    return unit if unit != "-" else response_unit(name)


def _base_name(name: str) -> str:
    # the name without its unit suffix: the shortest tail that carries the whole unit
    unit = factor_unit(name)
    if unit == "-":
        return name
    parts = name.split("_")
    for i in range(len(parts) - 1, 0, -1):
        if factor_unit("x_" + "_".join(parts[i:])) == unit:
            return "_".join(parts[:i])
    return name


_MATH_SYMBOL = re.compile(r"^[A-Za-z]+(_[A-Za-z0-9]+)?$")


@dataclass(frozen=True)
class Factor:
    """One design factor with its range in natural units.

    Parameters
    ----------
    name : str
        Canonical column name with unit suffix, e.g. ``"haulage_speed_m_per_min"``.
    code : str
        Coded name (``"A"``, ``"B"``, …).
    symbol : str
        Short symbol for equations and labels (``"v_q"``).
    label : str
        Plain-language label (``"haulage speed"``).
    unit : str
        Unit of the natural values (``"m/min"``).
    low, high : float
        Natural values at coded −1 and +1 [unit].
    """

    name: str
    code: str
    symbol: str
    label: str
    unit: str
    low: float
    high: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low < self.high):
            raise ValueError(f"factor {self.name}: need finite low < high [{self.unit}], got {self.low}, {self.high}")

    @property
    def center(self) -> float:
        """Natural value at coded 0 [unit]."""
        return 0.5 * (self.low + self.high)

    @property
    def half_range(self) -> float:
        """Natural change per coded unit [unit]."""
        return 0.5 * (self.high - self.low)

    @property
    def axis_label(self) -> str:
        """Axis label with unit, e.g. ``"A: haulage speed $v_q$ [m/min]"``.

        The symbol is typeset (mathtext) only when it is a short symbol distinct from the
        label (``v_q``); a factor named after its column (``temperature``) gets the label alone.
        """
        label = self.label.replace("$", r"\$")
        if _MATH_SYMBOL.match(self.symbol) and self.symbol != self.label.replace(" ", "_"):
            return f"{self.code}: {label} ${self.symbol}$ [{self.unit}]"
        return f"{self.code}: {label} [{self.unit}]"

    @property
    def coding_text(self) -> str:
        """The coding as an equation, e.g. ``"A = (haulage_speed_m_per_min − 4.5)/2.5"``."""
        return f"{self.code} = ({self.name} − {self.center:g})/{self.half_range:g}"


def factors_from_scenario(scenario, names: Sequence[str] = SPEED_FACTOR_NAMES) -> tuple[Factor, ...]:
    """The three speed factors with the scenario's optimisation bounds as coded ±1.

    Parameters
    ----------
    scenario : scraperflow.scenario.Scenario
        Ranges from ``scenario.optimization.haulage_speed_bounds_m_per_min`` [m/min],
        ``chain_speed_bounds_m_per_min`` [m/min] and ``drum_speed_bounds_r_per_min`` [r/min].
    names : sequence of str
        The speed names in the order of the codes A, B, C (default haulage, chain, drum speed:
        A = v_q, B = v_j, C = n); any order of :data:`SPEED_FACTOR_NAMES`.

    Returns
    -------
    tuple of Factor
        Defaults: v_q 2/4.5/7 m/min, v_j 30/65/100 m/min, n 30/40/50 r/min.
    """
    names = tuple(names)
    if sorted(names) != sorted(SPEED_FACTOR_NAMES):
        raise ValueError(f"names must be an ordering of {SPEED_FACTOR_NAMES}, got {names}")
    opt = getattr(scenario, "optimization", None)
    if opt is None:
        raise ScenarioError("optimization", "scenario has no optimization section (factor ranges)")
    bounds = {
        "haulage_speed_m_per_min": opt.haulage_speed_bounds_m_per_min,
        "chain_speed_m_per_min": opt.chain_speed_bounds_m_per_min,
        "drum_speed_r_per_min": opt.drum_speed_bounds_r_per_min,
    }
    out = []
    for code, name in zip(FACTOR_CODES, names):
        symbol, label = SPEED_FACTOR_META[name]
        lo, hi = bounds[name]
        out.append(Factor(name, code, symbol, label, factor_unit(name), float(lo), float(hi)))
    return tuple(out)


@dataclass(frozen=True)
class CentralComposite:
    """The runs of a central composite design: 2^k (or fractional) factorial points, 2k axial points, centres.

    Attributes
    ----------
    alpha : float
        Axial distance in factorial units, the same for every factor (√2 for a rotatable
        two-factor design, 1 for a face-centred one) [-].
    half_ranges : tuple of float
        Distance of the factorial points from the centre, per factor [factor units].
    n_factorial, n_axial, n_center : int
        Runs of each kind [-].
    """

    alpha: float
    half_ranges: tuple[float, ...]
    n_factorial: int
    n_axial: int
    n_center: int


def central_composite(natural, *, rel_tol: float = 1e-6) -> CentralComposite | None:
    """The central composite design the runs form, or None.

    The runs form a CCD when, about the centre (max + min)/2 of each factor, every run is a
    centre point (all factors at the centre), an axial point (one factor off the centre) or a
    factorial point (every factor off the centre); every factor's factorial points lie at the
    same distance h_j on both sides, its axial points at a_j on both sides, and α = a_j/h_j is
    the same for every factor. Designs of other kinds (Box–Behnken, factorials without axial
    points, irregular runs) give None.

    Parameters
    ----------
    natural : array_like, shape (n, k), k ≥ 2
        The runs' factor values [factor units].
    rel_tol : float
        Tolerance relative to each factor's half-range [-] (levels typed to 9 decimals pass).
    """
    u = np.atleast_2d(np.asarray(natural, dtype=float))
    if u.ndim != 2 or u.shape[1] < 2 or not np.all(np.isfinite(u)):
        return None
    lo, hi = u.min(axis=0), u.max(axis=0)
    if not np.all(hi > lo):
        return None
    centre, span = 0.5 * (lo + hi), 0.5 * (hi - lo)
    d = (u - centre) / span  # axial points at ±1 here, if any
    off = np.abs(d) > rel_tol
    n_off = off.sum(axis=1)
    k = u.shape[1]
    fact, axial, cent = n_off == k, n_off == 1, n_off == 0
    if not np.all(fact | axial | cent) or not fact.any() or not axial.any():
        return None
    h = np.abs(d[fact])  # factorial distance of each factor, in units of the span
    if not np.allclose(h, h[0], rtol=0, atol=rel_tol) or not (np.any(d[fact] > 0, axis=0).all()
                                                               and np.any(d[fact] < 0, axis=0).all()):
        return None
    h0 = h[0]
    alpha = []
    for j in range(k):
        a = d[axial & off[:, j], j]
        if a.size == 0 or not (np.any(a > 0) and np.any(a < 0)) or not np.allclose(np.abs(a), 1.0, atol=rel_tol):
            return None
        alpha.append(1.0 / h0[j])
    if not np.allclose(alpha, alpha[0], rtol=rel_tol * 10):
        return None
    return CentralComposite(float(np.mean(alpha)), tuple(float(x) for x in h0 * span), int(fact.sum()),
                            int(axial.sum()), int(cent.sum()))


def factors_from_runs(names: Sequence[str], natural, *, coding: str = "runs") -> tuple[Factor, ...]:
    """Factors coded from the runs' own levels.

    ``coding = "runs"``: when the runs form a central composite design
    (:func:`central_composite`), the factorial points at ±1 and the axial points at ±α (the
    convention of Montgomery and Design-Expert); otherwise centre = (max + min)/2 and
    half-range = (max − min)/2. ``coding = "extremes"``: always the latter, so a CCD's axial
    points are at ±1 and its factorial points at ±1/α.

    Parameters
    ----------
    names : sequence of str
        Factor column names, in the order of the codes A, B, C, … (Design-Expert skips I).
        The unit comes from the name suffix (:func:`factor_unit`); the speed names of
        :data:`SPEED_FACTOR_NAMES` keep their symbols v_q, v_j, n.
    natural : array_like, shape (n, k)
        The runs' factor values [factor units].

    coding : {"runs", "extremes"}

    Returns
    -------
    tuple of Factor
        Factor j has low and high at coded −1 and +1: the factorial levels of a CCD, else the
        minimum and maximum of column j.

    Raises
    ------
    RunsFileError
        A factor column with a single level (it cannot be coded or estimated).
    """
    if coding not in ("runs", "extremes"):
        raise ValueError(f"coding must be 'runs' or 'extremes', got {coding!r}")
    names = tuple(names)
    u = np.atleast_2d(np.asarray(natural, dtype=float))
    if not names or len(set(names)) != len(names):
        raise ValueError(f"names must be unique and non-empty, got {names}")
    if len(names) > len(FACTOR_CODES):
        raise ValueError(f"at most {len(FACTOR_CODES)} factors, got {len(names)}")
    if u.ndim != 2 or u.shape[1] != len(names) or u.shape[0] == 0:
        raise ValueError(f"natural must have shape (n >= 1, {len(names)}), got {u.shape}")
    if not np.all(np.isfinite(u)):
        raise ValueError("natural values must be finite")
    ccd = central_composite(u) if coding == "runs" else None
    out = []
    for j, (code, name) in enumerate(zip(FACTOR_CODES, names)):
        lo, hi = float(u[:, j].min()), float(u[:, j].max())
        unit = factor_unit(name)
        if ccd is not None:  # factorial points at ±1, axial at ±α
            c = 0.5 * (lo + hi)
            lo, hi = c - ccd.half_ranges[j], c + ccd.half_ranges[j]
        if not lo < hi:
            raise RunsFileError(
                f"factor column '{name}' is constant ({lo:g}{'' if unit == '-' else ' ' + unit} in every run), so it cannot be "
                f"coded or estimated; leave it out with --ignore {name}"
            )
        if name in SPEED_FACTOR_META:
            symbol, label = SPEED_FACTOR_META[name]
        else:
            symbol = _base_name(name)
            label = symbol.replace("_", " ")
        out.append(Factor(name, code, symbol, label, unit, lo, hi))
    return tuple(out)


def _check_factors(factors: Sequence[Factor]) -> tuple[Factor, ...]:
    factors = tuple(factors)
    if not factors or not all(isinstance(f, Factor) for f in factors):
        raise ValueError("factors must be a non-empty sequence of Factor")
    names = [f.name for f in factors]
    if len(set(names)) != len(names):
        raise ValueError(f"factor names must be unique, got {names}")
    return factors


def to_coded(factors: Sequence[Factor], natural) -> np.ndarray:
    """Natural values -> coded values, column by column.

    Parameters
    ----------
    factors : sequence of Factor
        k factors.
    natural : array_like, shape (n, k) or (k,)
        Natural values [factor units].

    Returns
    -------
    numpy.ndarray
        Coded values, same shape.

    Notes
    -----
    x = (u − c)/h with c = (low + high)/2, h = (high − low)/2.
    """
    factors = _check_factors(factors)
    u = np.asarray(natural, dtype=float)
    if u.shape[-1:] != (len(factors),):
        raise ValueError(f"natural values need {len(factors)} columns, got shape {u.shape}")
    c = np.array([f.center for f in factors])
    h = np.array([f.half_range for f in factors])
    return (u - c) / h


def to_natural(factors: Sequence[Factor], coded) -> np.ndarray:
    """Coded values -> natural values (u = c + h x), column by column.

    Parameters
    ----------
    factors : sequence of Factor
        k factors.
    coded : array_like, shape (n, k) or (k,)
        Coded values [-].

    Returns
    -------
    numpy.ndarray
        Natural values [factor units], same shape.
    """
    factors = _check_factors(factors)
    x = np.asarray(coded, dtype=float)
    if x.shape[-1:] != (len(factors),):
        raise ValueError(f"coded values need {len(factors)} columns, got shape {x.shape}")
    c = np.array([f.center for f in factors])
    h = np.array([f.half_range for f in factors])
    return c + h * x


def box_behnken(n_factors: int, center_points: int = 1) -> np.ndarray:
    """Coded Box–Behnken design in standard order.

    Parameters
    ----------
    n_factors : int
        Number of factors k ≥ 3.
    center_points : int
        Number of centre runs n0 ≥ 0.

    Returns
    -------
    numpy.ndarray, shape (2k(k−1) + n0, k)
        Coded levels in {−1, 0, +1}. Edge-midpoint runs first, grouped by factor pair
        (pairs in lexicographic order; within a pair (−,−), (+,−), (−,+), (+,+), the first
        factor varying fastest), then the centre runs. For k = 3 this is the order of
        docs/model.md §9.1 and the paper's Table 10.

    Notes
    -----
    Built with :func:`pyDOE3.bbdesign`, whose pair blocks vary the *first* factor slowest;
    the rows are re-sorted here.
    """
    if isinstance(n_factors, bool) or not isinstance(n_factors, (int, np.integer)) or n_factors < 3:
        raise ValueError(f"n_factors must be an integer >= 3, got {n_factors!r}")
    if isinstance(center_points, bool) or not isinstance(center_points, (int, np.integer)) or center_points < 0:
        raise ValueError(f"center_points must be an integer >= 0, got {center_points!r}")
    raw = np.asarray(bbdesign(int(n_factors), center=int(center_points)), dtype=float)
    centre = np.all(raw == 0.0, axis=1)
    edges = raw[~centre]

    def key(row: np.ndarray):
        idx = tuple(int(i) for i in np.flatnonzero(row))
        # pair block first, then the levels with the first varied factor fastest
        return (len(idx), idx, tuple(float(row[i]) for i in reversed(idx)))

    order = sorted(range(len(edges)), key=lambda i: key(edges[i]))
    n0 = int(center_points)
    return np.vstack([edges[order], np.zeros((n0, n_factors))])


@dataclass(frozen=True, eq=False)
class Design:
    """Runs of an experiment in coded units with their factors.

    Parameters
    ----------
    factors : tuple of Factor
        The k factors (coded names A, B, …).
    coded : numpy.ndarray, shape (n, k)
        Coded factor levels [-].
    """

    factors: tuple[Factor, ...]
    coded: np.ndarray

    def __post_init__(self) -> None:
        factors = _check_factors(self.factors)
        coded = np.array(self.coded, dtype=float)
        if coded.ndim != 2 or coded.shape[1] != len(factors) or coded.shape[0] == 0:
            raise ValueError(f"coded must have shape (n >= 1, {len(factors)}), got {coded.shape}")
        if not np.all(np.isfinite(coded)):
            raise ValueError("coded levels must be finite")
        coded.setflags(write=False)
        object.__setattr__(self, "factors", factors)
        object.__setattr__(self, "coded", coded)

    @classmethod
    def from_natural(cls, factors: Sequence[Factor], natural) -> "Design":
        """Design from natural factor values [factor units], shape (n, k)."""
        return cls(tuple(factors), to_coded(factors, np.atleast_2d(np.asarray(natural, dtype=float))))

    @property
    def natural(self) -> np.ndarray:
        """Natural factor values [factor units], shape (n, k)."""
        return to_natural(self.factors, self.coded)

    @property
    def n_runs(self) -> int:
        """Number of runs n."""
        return int(self.coded.shape[0])

    def to_frame(self) -> pd.DataFrame:
        """Table with ``run``, the natural columns (canonical names) and coded columns."""
        data: dict[str, np.ndarray] = {"run": np.arange(1, self.n_runs + 1)}
        nat = self.natural
        for j, f in enumerate(self.factors):
            data[f.name] = nat[:, j]
        for j, f in enumerate(self.factors):
            data[f"{f.code}_coded"] = self.coded[:, j]
        return pd.DataFrame(data)


def box_behnken_design(factors: Sequence[Factor], center_points: int = 1) -> Design:
    """Box–Behnken :class:`Design` of the given factors in standard order.

    Parameters
    ----------
    factors : sequence of Factor
        k ≥ 3 factors (see :func:`factors_from_scenario`).
    center_points : int
        Number of centre runs n0 ≥ 0 (default 1, as the paper's Table 10).

    Returns
    -------
    Design
        2k(k−1) + n0 runs; ``design.natural`` gives the natural units.
    """
    factors = _check_factors(factors)
    return Design(factors, box_behnken(len(factors), center_points))


# --------------------------------------------------------------------------------------------
# responses from the model
# --------------------------------------------------------------------------------------------
def _fast_module():
    return importlib.import_module("scraperflow.model")


def response_names() -> tuple[str, ...]:
    """Names of the responses :func:`evaluate_design` can compute.

    Returns
    -------
    tuple of str
        ``"sa_mm2"`` (lump-coal area [mm²]) and the fields of
        :class:`scraperflow.model.BatchResult` (``energy_j`` [J], ``mean_power_w`` [W], …)
        when the fast evaluator is installed.
    """
    fast = _fast_module()
    return (LUMP_RESPONSE, *(_batch_responses(fast) if fast is not None else ()))


def _batch_responses(fast) -> list[str]:
    # every scalar response of the pass summary (the echoed input speeds excluded)
    return [name for name in fast.BatchResult.response_names() if name != LUMP_RESPONSE]


def evaluate_design(scenario, design: Design, responses: Sequence[str]) -> dict[str, np.ndarray]:
    """Evaluate model responses at the runs of a speed design.

    Parameters
    ----------
    scenario : scraperflow.scenario.Scenario
        The conveyor and face.
    design : Design
        Runs whose factors are the three speeds of :data:`SPEED_FACTOR_NAMES`
        (haulage [m/min], chain [m/min], drum [r/min]), in any order.
    responses : sequence of str
        Response names from :func:`response_names`.

    Returns
    -------
    dict of str to numpy.ndarray
        One float array of length ``design.n_runs`` per response, in the unit of its
        name suffix (``sa_mm2`` [mm²], ``energy_j`` [J], …).

    Raises
    ------
    ScenarioError
        Unknown response name, or a model response while :func:`scraperflow.model.evaluate_batch` is absent.
    InfeasibleSpeedError
        A response is not finite at some run.

    Notes
    -----
    Speeds are converted to SI at this edge: v [m/s] = v [m/min]/60, n [r/s] = n [r/min]/60;
    Sa [mm²] = 10⁶ Sa [m²].
    """
    if not isinstance(design, Design):
        raise ValueError("design must be a Design")
    responses = list(responses)
    if not responses:
        raise ValueError("responses must name at least one response")
    names = [f.name for f in design.factors]
    if sorted(names) != sorted(SPEED_FACTOR_NAMES):
        raise ValueError(f"design factors must be {SPEED_FACTOR_NAMES}, got {tuple(names)}")
    nat = design.natural
    col = {name: nat[:, names.index(name)] for name in SPEED_FACTOR_NAMES}
    vq = col["haulage_speed_m_per_min"] / 60.0
    vj = col["chain_speed_m_per_min"] / 60.0
    n = col["drum_speed_r_per_min"] / 60.0
    if np.any(vq <= 0) or np.any(vj <= 0) or np.any(n <= 0):
        raise InfeasibleSpeedError("design speeds must be > 0 [m/min, r/min]")

    out: dict[str, np.ndarray] = {}
    batch = None
    for name in responses:
        if name == LUMP_RESPONSE:
            values = np.asarray(lump_area_m2(lump_params(scenario), vq, n), dtype=float) * 1e6
        else:
            fast = _fast_module()
            if fast is None:
                raise ScenarioError(
                    "--response",
                    f"response {name!r} needs the fast evaluator scraperflow.model.evaluate_batch, which is not "
                    f"installed; use --response {LUMP_RESPONSE} or --runs FILE",
                )
            valid = _batch_responses(fast)
            if name not in valid:
                raise ScenarioError(
                    "--response", f"unknown response {name!r}; choose one of {', '.join([LUMP_RESPONSE, *valid])}"
                )
            if batch is None:
                batch = fast.evaluate_batch(scenario, vq, vj, n)
            values = np.asarray(batch.response(name), dtype=float)
            if values.shape != vq.shape:
                raise ScenarioError("--response", f"response {name!r} is not a scalar per run (shape {values.shape})")
        if not np.all(np.isfinite(values)):
            bad = int(np.flatnonzero(~np.isfinite(values))[0])
            raise InfeasibleSpeedError(
                f"response {name} [{response_unit(name)}] is not finite at run {bad + 1} "
                f"(v_q {col['haulage_speed_m_per_min'][bad]:g} m/min, v_j {col['chain_speed_m_per_min'][bad]:g} m/min, "
                f"n {col['drum_speed_r_per_min'][bad]:g} r/min)"
            )
        out[name] = values
    return out
