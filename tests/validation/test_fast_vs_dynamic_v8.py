"""V8: the fast evaluator (front tracking) reproduces the dynamic finite-volume model to ≤ 0.1 % (docs/model.md §3.6, §12).

Reference: run_pass (upwind FV, CFL = 1, Δx = 0.25 m), checked here to be converged in Δx.
Matrix: profile (physical: flight spill, bed height; paper_faithful: ξ = 1, plate height) × loss ×
clearance × direction × drum spacing (32 cells), each with the Table-8 points of Lu et al. (2025)
and 20 random box points; W, peak power and maximum chain tension within 0.1 %. The 16 loss cells
are refused by name (front tracking is exact only without loss). Where the reference itself is
off (flight spill cut with the chain: a smeared contact) the test shows it converging to the fast value.
"""

import numpy as np
import pytest

from scraperflow.adapter import mech_params
from scraperflow.errors import UnsupportedSettingError
from scraperflow.model import OperatingPoint, evaluate_batch, run_pass
from scraperflow.scenario import case_study, scenario_from_dict
from scraperflow.verify import TABLE8_POINTS, box_points, cell_scenario, compare_cell, matrix_cells

TOL = 1e-3  # V8


def _scenario(direction="against", spacing=12.0, dx=0.25):
    d = case_study("constant_ratio").model_dump()
    d["shearer"].update(direction=direction, drum_spacing_m=spacing)
    d["numerics"]["grid_dx_m"] = dx
    return scenario_from_dict(d)


def test_reference_is_converged_in_dx():
    p = OperatingPoint.from_input_units(6, 40, 35)
    e1 = run_pass(_scenario(dx=0.25), p).energy_j
    e2 = run_pass(_scenario(dx=0.125), p).energy_j
    assert abs(e1 / e2 - 1) < 2e-5


CELLS = matrix_cells()
#: Cells the fast path compares (front tracking is exact only without loss; the loss cells are refused).
COMPARED = [c for c in CELLS if c["loss_coefficient_per_m"] == 0]
#: Peak power and maximum tension of flight spill cut with the chain: the finite volumes smear the contact at
#: β v_j (Courant number β < 1 on Δx = 0.25 m) by up to 5.7e-3; their error halves as Δx falls 4× and their
#: Richardson limit meets front tracking to 1e-3 (test_fv_peaks_converge_to_front_tracking_with_the_chain).
PEAK_TOL_SPILL_WITH = 6e-3


def _in_half_fraction(cell) -> bool:
    """The 8 compared cells of a 2^(4−1) fraction (generator D = ABC, resolution IV): every level of every
    setting appears 4 times. These run in the suite; the other 8 carry the ``matrix`` mark, which
    the default run deselects and CI runs after it (``pytest -m matrix``, .ci/run)."""
    a = 1 if cell["profile"] == "physical" else -1
    c = 1 if cell["clearance"] else -1
    d = 1 if cell["direction"] == "with" else -1
    e = 1 if cell["drum_spacing_m"] > 0 else -1
    return d == a * c * e


def _param(cell):
    marks = [pytest.mark.slow] + ([] if _in_half_fraction(cell) else [pytest.mark.matrix])
    return pytest.param(cell, marks=marks, id="-".join(str(v) for v in cell.values()))


@pytest.mark.parametrize("cell", [_param(c) for c in COMPARED])
def test_v8_matrix_cell(cell):
    rng = np.random.default_rng(8 + CELLS.index(cell))
    res = compare_cell(cell_scenario(**cell), box_points(rng, 20), cell)
    assert len(res.points) >= 24
    smeared = cell["profile"] == "physical" and cell["direction"] == "with"
    for name in ("energy", "peak_power", "max_tension"):
        err = getattr(res, name)
        tol = PEAK_TOL_SPILL_WITH if smeared and name != "energy" else TOL
        assert np.all(np.isfinite(err)) and np.max(np.abs(err)) <= tol, (name, err)


@pytest.mark.parametrize("cell", [pytest.param(c, id="-".join(str(v) for v in c.values()))
                                  for c in CELLS if c["loss_coefficient_per_m"] > 0])
def test_v8_loss_cells_are_refused_by_name_and_the_dynamic_model_honours_them(cell):
    """Front tracking cannot honour loss (states decay between fronts): refused, naming the key."""
    s = cell_scenario(**cell)
    with pytest.raises(UnsupportedSettingError, match="coal.loss_coefficient_per_m"):
        evaluate_batch(s, *(TABLE8_POINTS[:1] / 60).T)


def test_v8_loss_changes_the_dynamic_energy():
    """The refused cells are not empty: the finite volumes take the loss (far more than V8 apart)."""
    p = OperatingPoint.from_input_units(*TABLE8_POINTS[3])
    base = run_pass(cell_scenario("physical", 0.0, False, "against", 12.0), p).energy_j
    loss = run_pass(cell_scenario("physical", 5e-4, False, "against", 12.0), p).energy_j
    assert abs(loss / base - 1) > 10 * TOL


@pytest.mark.slow
def test_fv_peaks_converge_to_front_tracking_with_the_chain():
    """Flight spill cut with the chain, the worst point of the matrix (Table-8 B', 7 m/min, 30 m/min, L_sh 0):
    the finite volumes' peak power and maximum tension approach front tracking as Δx falls, and their
    Richardson limit (order from three grids) meets it within V8's 0.1 %."""
    cell = dict(profile="physical", loss_coefficient_per_m=0.0, clearance=False, direction="with", drum_spacing_m=0.0)
    s = cell_scenario(**cell)
    point = TABLE8_POINTS[1]
    fast = evaluate_batch(s, *(point[:, None] / 60))
    for name, ref_name in (("peak_power_w", "peak_power_w"), ("max_chain_tension_n", "max_chain_tension_n")):
        f = float(getattr(fast, name)[0])
        fv = []
        for dx in (0.25, 0.125, 0.0625):
            d = s.model_dump()
            d["numerics"]["grid_dx_m"] = dx
            fv.append(getattr(run_pass(scenario_from_dict(d), OperatingPoint.from_input_units(*point)), ref_name))
        err = np.abs(np.array(fv) / f - 1)
        assert err[0] > 2 * TOL and err[0] > err[1] > err[2], (name, err)  # smeared, and converging
        ratio = (fv[2] - fv[1]) / (fv[1] - fv[0])
        assert 0.0 < ratio < 1.0, (name, ratio)
        limit = fv[2] + (fv[2] - fv[1]) * ratio / (1 - ratio)
        assert abs(limit / f - 1) <= TOL, (name, limit / f - 1)


def test_matrix_covers_every_setting_that_changes_the_flow():
    assert len(CELLS) == 32 and len(COMPARED) == 16
    for key in ("profile", "loss_coefficient_per_m", "clearance", "direction", "drum_spacing_m"):
        assert len({c[key] for c in CELLS}) == 2
    half = [c for c in COMPARED if _in_half_fraction(c)]
    assert len(half) == 8
    for key in ("profile", "clearance", "direction", "drum_spacing_m"):
        assert sorted(sum(1 for c in half if c[key] == v) for v in {c[key] for c in COMPARED}) == [4, 4]


def test_clearance_and_profile_change_the_energy_so_the_matrix_can_fail():
    """Were the fast path to ignore the clearance run-out or the profile, its energy would miss by far more than V8."""
    pts = (TABLE8_POINTS / 60).T
    base = evaluate_batch(cell_scenario("physical", 0.0, False, "against", 12.0), *pts).energy_j
    clear = evaluate_batch(cell_scenario("physical", 0.0, True, "against", 12.0), *pts).energy_j
    paper = evaluate_batch(cell_scenario("paper_faithful", 0.0, False, "against", 12.0), *pts).energy_j
    assert np.all(clear / base - 1 > 10 * TOL)
    assert np.all(np.abs(paper / base - 1) > 10 * TOL)


def test_v8_checks_agree_with_dynamic_model():
    s = _scenario()
    p = TABLE8_POINTS[3]
    b = evaluate_batch(s, p[0] / 60, p[1] / 60, p[2] / 60)
    r = run_pass(s, OperatingPoint.from_input_units(*p))
    # g_cap: the peak load outside the zones; front tracking has it exact (V26), the grid at Δx = 0.25 m carries a
    # one-cell spike 0.76 % above it (converging: test_v26_trough_peak.py)
    assert b.constraints.g_cap[0] + 1 == pytest.approx(r.constraints.g_cap + 1, rel=1e-2)
    assert b.constraints.g_cap[0] + 1 < r.constraints.g_cap + 1
    assert b.constraints.g_cap[0] > float(b.steady_load_kg_per_m[0]) / mech_params(s).trough_capacity_kg_per_m - 1
    assert b.constraints.g_drum[0] == pytest.approx(r.constraints.g_drum, rel=1e-12)
    assert b.constraints.g_pow[0] == pytest.approx(r.constraints.g_pow, abs=1e-3)
    assert b.constraints.g_ten[0] == pytest.approx(r.constraints.g_ten, abs=1e-3)
