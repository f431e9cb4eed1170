"""V19: the steady load behind the shearer with flight spill, in every branch of G (docs/model.md §3.5, §12).

Source: MODEL.md §3.5 "Steady load behind the shearer": q is the root of f(q) − σ v_q q = Q̄,
q = Q̄/(v_j − σ v_q) if that is ≤ M*; q = (Q̄ − (1 − β) v_j M_e)/(β v_j − σ v_q) if that is
≥ M* + δ; the root of a quadratic in between; w_up Q̄ between the drums. Case-study original point
(6, 40, 35), σ = −1, β 0.8, M_e = ρ_b b_p h_f = 133 kg/m: q = 556.16 kg/m (483 at ξ = 1).
Measured through dynamic_pass (the finite volumes of a whole pass) at mid-pass, 3 m clear of the
drums and the head; tolerance of V19: mean 1e-4 rel, 0.5 % pointwise.
"""

import dataclasses

import math

import numpy as np
import pytest

from scraperflow import cutting
from scraperflow.adapter import cut_params, mech_params
from scraperflow.coalflow.dynamic import dynamic_pass
from scraperflow.coalflow.transport import FlightSpill
from scraperflow.model import run_pass
from scraperflow.scenario import case_study, scenario_from_dict

L = 340.0
VQ, VJ, N = 6.0 / 60.0, 40.0 / 60.0, 35.0 / 60.0


def _scenario(model="flight_spill"):
    data = case_study().model_dump()
    data["coal"]["transport_model"] = model
    if model == "constant_ratio":
        data["coal"].update(surcharge_speed_ratio=None, flight_held_load_kg_per_m=None, spill_transition_kg_per_m=None)
    return scenario_from_dict(data)


SCENARIO = _scenario()
CUT, MECH = cut_params(SCENARIO), mech_params(SCENARIO)
RATE = float(cutting.mean_cutting_rate_kg_per_s(VQ, CUT.web_depth_m, CUT.mining_height_m, CUT.density_kg_per_m3,
                                                CUT.recovery_rate))
# (σ, branch, closure): q below M*, inside the onset (M*, M* + δ), beyond M* + δ (the scenario default)
CASES = [(-1, "below", FlightSpill(0.8, 600.0, 100.0)), (-1, "onset", FlightSpill(0.8, 400.0, 200.0)),
         (-1, "beyond", CUT.flight_spill), (1, "below", FlightSpill(0.8, 700.0, 50.0)),
         (1, "onset", FlightSpill(0.8, 550.0, 200.0)), (1, "beyond", CUT.flight_spill)]


def _branch(closure, q):
    ms, d = closure.flight_held_load_kg_per_m, closure.spill_transition_kg_per_m
    return "below" if q <= ms else ("onset" if q < ms + d else "beyond")


def _plateaus(sigma, closure, spacing, cfl):
    c = dataclasses.replace(CUT, flight_spill=closure, drum_spacing_m=spacing, directions=(sigma,), cfl=cfl)
    _, flow = dynamic_pass(c, MECH, sigma, VQ, VJ, N, RATE)
    k = int(np.argmin(np.abs(flow.frames_t_s - 0.5 * L / VQ)))
    m, t = flow.frames_kg_per_m[k], flow.frames_t_s[k]
    x = flow.grid.centres_m
    xs = (0.0 if sigma == 1 else L) + sigma * VQ * t
    lead, trail = xs + sigma * spacing / 2, xs - sigma * spacing / 2
    margin = 3.0
    if sigma == -1:  # downstream of both drums: from the rear drum to the head
        behind, between = (x > trail + margin) & (x < L - margin), (x > lead + margin) & (x < trail - margin)
    else:  # the coal runs ahead of the shearer (the front left the face long ago)
        behind, between = (x > lead + margin) & (x < L - margin), (x > trail + margin) & (x < lead - margin)
    return m, behind, between, flow


@pytest.mark.parametrize("spacing", [0.0, 12.0])
@pytest.mark.parametrize("sigma,branch,closure", CASES, ids=[f"{c[0]:+d}-{c[1]}" for c in CASES])
def test_v19_steady_load_in_every_branch(sigma, branch, closure, spacing):
    q = float(closure.steady_load(RATE, VJ, VQ, sigma))
    assert _branch(closure, q) == branch
    assert float(closure.flux(q, VJ)) - sigma * VQ * q == pytest.approx(RATE, rel=1e-12)  # it is the root
    m, behind, between, flow = _plateaus(sigma, closure, spacing, 1.0)
    assert behind.sum() > 500
    err = m[behind] / q - 1.0
    assert abs(err.mean()) <= 1e-4 and np.max(np.abs(err)) <= 5e-3, (err.mean(), np.abs(err).max())
    if spacing > 0:
        q_up = float(closure.steady_load(0.5 * RATE, VJ, VQ, sigma))  # w_up Q̄, w_up = 0.5
        np.testing.assert_allclose(m[between], q_up, rtol=5e-3)
    assert np.max(np.abs(flow.mass_balance_residual_kg)) <= 1e-12 * flow.inflow_kg[-1]


@pytest.mark.parametrize("sigma", [-1, 1])
def test_v19_steady_load_at_cfl_half(sigma):
    closure = CUT.flight_spill
    q = float(closure.steady_load(RATE, VJ, VQ, sigma))
    m, behind, _, _ = _plateaus(sigma, closure, 12.0, 0.5)
    err = m[behind] / q - 1.0
    assert abs(err.mean()) <= 1e-4 and np.max(np.abs(err)) <= 5e-3


def test_v19_case_study_steady_load_through_run_pass():
    """The case study: 563.87 kg/m with the calibrated flight spill against 482.57 kg/m at ξ = 1, and the
    MODEL §3.5 example (β = 0.8, M_e = 133 kg/m: 556.16 kg/m)."""
    r = run_pass(SCENARIO)
    assert r.steady_load_kg_per_m == pytest.approx(563.87, abs=0.01)
    assert run_pass(_scenario("constant_ratio")).steady_load_kg_per_m == pytest.approx(482.57, abs=0.01)
    plateau = r.passes[0].flow.frames_kg_per_m
    assert np.isclose(plateau, 563.87, rtol=1e-4).sum() > 10000  # frames carry the plateau
    data = SCENARIO.model_dump()
    delta = 0.5 * 950 * math.tan(math.radians(20.0))  # the surcharge heap, 172.9 kg/m
    data["coal"].update(surcharge_speed_ratio=0.8, spill_transition_kg_per_m=delta,
                        flight_held_load_kg_per_m=133.0 - delta / 2)
    example = cut_params(scenario_from_dict(data)).flight_spill
    assert example.steady_load(RATE, 40 / 60, 6 / 60, -1) == pytest.approx(556.16, abs=0.01)
