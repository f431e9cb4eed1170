"""Verification case V8 over the settings matrix: fast evaluator against the dynamic model.

Front tracking (the fast pass, MODEL §3.6) and the finite volumes feed the same pass assembly;
V8 (docs/model.md §12) requires them to agree to ≤ 0.1 % in energy, peak power and maximum
chain tension over every combination of the settings that change the coal flow: profile
(``physical``: the DEM-calibrated flight spill, bed height; ``paper_faithful``: the constant
ratio ξ = 1, plate height), loss, clearance, travel direction and drum spacing. Cells with loss
are refused by the fast path by name (front tracking is exact only without loss), and the
dynamic model honours them. Used by the test ``tests/validation/test_fast_vs_dynamic_v8.py``
and the benchmark ``benchmarks/bench_v8_matrix.py``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from scraperflow.model import OperatingPoint, evaluate_batch, run_pass
from scraperflow.scenario import Scenario, apply_profile, case_study, scenario_from_dict

#: Table 8 of Lu et al. (2025): B, C, A and the original point (v_q [m/min], v_j [m/min], n [r/min]).
TABLE8_POINTS = np.array([[6.1, 31.0, 50.0], [7.0, 30.0, 41.6], [4.5, 32.0, 49.8], [6.0, 40.0, 35.0]])
#: The settings matrix of V8: name → values.
MATRIX: dict[str, tuple] = {
    "profile": ("physical", "paper_faithful"),
    "loss_coefficient_per_m": (0.0, 5e-4),
    "clearance": (False, True),
    "direction": ("against", "with"),
    "drum_spacing_m": (0.0, 12.0),
}


@dataclass(frozen=True)
class V8Cell:
    """Fast-vs-dynamic relative differences of one cell of the matrix (one value per point).

    Attributes
    ----------
    settings : dict
        The cell's values of :data:`MATRIX`.
    points : ndarray, shape (n, 3)
        (v_q [m/min], v_j [m/min], n [r/min]).
    energy, peak_power, max_tension : ndarray, shape (n,)
        fast/dynamic − 1 of W, max P and max S_max [-].
    """

    settings: dict
    points: np.ndarray
    energy: np.ndarray
    peak_power: np.ndarray
    max_tension: np.ndarray

    @property
    def worst(self) -> float:
        """Largest |relative difference| over the points and the three quantities [-]."""
        return float(max(np.abs(self.energy).max(), np.abs(self.peak_power).max(), np.abs(self.max_tension).max()))


def cell_scenario(profile: str, loss_coefficient_per_m: float, clearance: bool, direction: str,
                  drum_spacing_m: float, base: Scenario | None = None) -> Scenario:
    """The case study (or ``base``) with one cell's settings: ``physical`` keeps its flight spill,
    ``paper_faithful`` sets the constant ratio ξ = 1 with the plate height."""
    d = apply_profile(base or case_study(), profile).model_dump()
    d["coal"]["loss_coefficient_per_m"] = loss_coefficient_per_m
    d["numerics"]["clearance"] = clearance
    d["shearer"].update(direction=direction, drum_spacing_m=drum_spacing_m)
    return scenario_from_dict(d)


def box_points(rng: np.random.Generator, n: int) -> np.ndarray:
    """Table-8 points plus n uniform points of the default box (2–7, 30–100, 30–50)."""
    return np.vstack([TABLE8_POINTS, rng.uniform([2.0, 30.0, 30.0], [7.0, 100.0, 50.0], size=(n, 3))])


def compare_cell(scenario: Scenario, points: np.ndarray, settings: dict | None = None) -> V8Cell:
    """Fast evaluator against :func:`~scraperflow.model.run_pass` at ``points`` (input units)."""
    pts = np.asarray(points, dtype=float)
    fast = evaluate_batch(scenario, *(pts / 60.0).T)
    ref = [run_pass(scenario, OperatingPoint.from_input_units(*p)) for p in pts]
    return V8Cell(
        settings=dict(settings or {}), points=pts,
        energy=fast.energy_j / np.array([r.energy_j for r in ref]) - 1.0,
        peak_power=fast.peak_power_w / np.array([r.peak_power_w for r in ref]) - 1.0,
        max_tension=fast.max_chain_tension_n / np.array([r.max_chain_tension_n for r in ref]) - 1.0)


def matrix_cells() -> list[dict]:
    """Every combination of :data:`MATRIX`, as keyword dicts of :func:`cell_scenario`."""
    keys = list(MATRIX)
    return [dict(zip(keys, values)) for values in itertools.product(*MATRIX.values())]
