"""V22: the fast evaluator (front tracking) with flight spill reproduces the dynamic model's pass energy to ≤ 0.1 % (docs/model.md §3.5, §12).

Reference: the project's dynamic path, :func:`scraperflow.coalflow.dynamic.dynamic_pass` (the
finite volumes of §3.5: Godunov, Δt = Δx/v_j, C = 1 shift plus spill correction, Δx = 0.25 m),
on the case study with the §3.5 example closure (β = 0.8, M* = 83 kg/m, δ = 100 kg/m:
M_e = 133 kg/m). Matrix: σ = ±1 × L_sh ∈ {0, 12} m, each with the Table-8 points of Lu et al.
(2025) and 20 random box points. The fast pass (front tracking) against an independent reference solver is in
tests/coalflow/test_fast_pass.py.
"""

import dataclasses

import numpy as np
import pytest

from scraperflow import cutting
from scraperflow.adapter import cut_params, mech_params
from scraperflow.coalflow.dynamic import dynamic_pass
from scraperflow.coalflow.transport import FlightSpill
from scraperflow.model import evaluate_params_batch
from scraperflow.params import TransportModel
from scraperflow.scenario import case_study
from scraperflow.verify import box_points

TOL = 1e-3  # V22
CLOSURE = FlightSpill(0.8, 83.0, 100.0)
CELLS = [(sigma, spacing) for sigma in (-1, 1) for spacing in (0.0, 12.0)]


def _params(sigma=-1, spacing=12.0, length_m=None):
    s = case_study()
    c = dataclasses.replace(cut_params(s), directions=(sigma,), drum_spacing_m=spacing,
                            transport_model=TransportModel.FLIGHT_SPILL, flight_spill=CLOSURE)
    p = mech_params(s)
    if length_m is not None:
        c, p = dataclasses.replace(c, length_m=length_m), dataclasses.replace(p, length_m=length_m)
    return c, p


def _rate(c, v_q):
    return float(cutting.mean_cutting_rate_kg_per_s(v_q, c.web_depth_m, c.mining_height_m, c.density_kg_per_m3,
                                                    c.recovery_rate))


def _dynamic_energy(c, p, sigma, point):
    v_q, v_j, n_d = np.asarray(point, dtype=float) / 60.0
    return float(dynamic_pass(c, p, sigma, v_q, v_j, n_d, _rate(c, v_q))[0].totals.energy_j[0])


@pytest.fixture(scope="module")
def dynamic_has_flight_spill():
    """The dynamic path honours flight spill: on a short face spill changes W by far more than V22's tolerance."""
    c, p = _params(-1, 12.0, length_m=60.0)
    point = (6.0, 40.0, 35.0)
    spill = _dynamic_energy(c, p, -1, point)
    const = _dynamic_energy(dataclasses.replace(c, transport_model=TransportModel.CONSTANT_RATIO), p, -1, point)
    assert abs(spill / const - 1) > 10 * TOL, "dynamic_pass ignores transport_model = flight_spill"


def _cell(sigma, spacing):
    """Both directions at the case study's drum spacing run in the suite; the two cells without drum
    spacing carry the ``matrix`` mark (deselected by default, run by CI: .ci/run)."""
    marks = [pytest.mark.slow] + ([pytest.mark.matrix] if spacing == 0 else [])
    return pytest.param(sigma, spacing, marks=marks, id=f"sigma{sigma:+d}-Lsh{spacing:g}")


@pytest.mark.parametrize("sigma, spacing", [_cell(s, sp) for s, sp in CELLS])
def test_v22_fast_matches_dynamic_energy(dynamic_has_flight_spill, sigma, spacing):
    c, p = _params(sigma, spacing)
    pts = box_points(np.random.default_rng(22 + CELLS.index((sigma, spacing))), 20)
    fast = evaluate_params_batch(c, p, *(pts / 60.0).T).energy_j
    dyn = np.array([_dynamic_energy(c, p, sigma, pt) for pt in pts])
    err = fast / dyn - 1.0
    assert len(pts) >= 24
    assert np.all(np.isfinite(err)) and np.max(np.abs(err)) <= TOL, err
