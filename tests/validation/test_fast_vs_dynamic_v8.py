"""V8: the fast evaluator reproduces the dynamic finite-volume model to ≤ 0.1 % (docs/model.md §3.4, §12).

Reference: run_pass (upwind FV, CFL = 1, Δx = 0.25 m), checked here to be converged in Δx.
Matrix: profile × loss × clearance × direction × drum spacing (32 cells), each with the
Table-8 points of Lu et al. (2025) and 20 random box points; W, peak power and maximum chain
tension within 0.1 %.
"""

import numpy as np
import pytest

from scraperflow.fast import evaluate_batch
from scraperflow.model import OperatingPoint, run_pass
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


def _in_half_fraction(cell) -> bool:
    """The 8 cells of a 2^(5−2) fraction (generators D = AB, E = AC, resolution III): every level of every
    setting appears 4 times. These run in the suite; the other 24 carry the ``matrix`` mark, which
    the default run deselects and CI runs after it (``pytest -m matrix``, .ci/run)."""
    a = 1 if cell["profile"] == "physical" else -1
    b = 1 if cell["loss_coefficient_per_m"] > 0 else -1
    c = 1 if cell["clearance"] else -1
    d = 1 if cell["direction"] == "with" else -1
    e = 1 if cell["drum_spacing_m"] > 0 else -1
    return d == a * b and e == a * c


def _param(cell):
    marks = [pytest.mark.slow] + ([] if _in_half_fraction(cell) else [pytest.mark.matrix])
    return pytest.param(cell, marks=marks, id="-".join(str(v) for v in cell.values()))


@pytest.mark.parametrize("cell", [_param(c) for c in CELLS])
def test_v8_matrix_cell(cell):
    rng = np.random.default_rng(8 + CELLS.index(cell))
    res = compare_cell(cell_scenario(**cell), box_points(rng, 20), cell)
    assert len(res.points) >= 24
    for name in ("energy", "peak_power", "max_tension"):
        err = getattr(res, name)
        assert np.all(np.isfinite(err)) and np.max(np.abs(err)) <= TOL, (name, err)


def test_matrix_covers_every_setting_that_changes_the_flow():
    assert len(CELLS) == 32
    for key in ("profile", "loss_coefficient_per_m", "clearance", "direction", "drum_spacing_m"):
        assert len({c[key] for c in CELLS}) == 2
    # the suite's sample: 8 cells, each level of each setting 4 times, and every pair of levels of the
    # flow settings (loss × clearance, loss × direction, …) at least once
    half = [c for c in CELLS if _in_half_fraction(c)]
    assert len(half) == 8
    for key in ("profile", "loss_coefficient_per_m", "clearance", "direction", "drum_spacing_m"):
        assert sorted(sum(1 for c in half if c[key] == v) for v in {c[key] for c in CELLS}) == [4, 4]


def test_loss_and_clearance_change_the_energy_so_the_matrix_can_fail():
    """Were the fast path to ignore loss or clearance again, its energy would miss by far more than V8."""
    base = evaluate_batch(cell_scenario("physical", 0.0, False, "against", 12.0), *(TABLE8_POINTS / 60).T).energy_j
    loss = evaluate_batch(cell_scenario("physical", 5e-4, False, "against", 12.0), *(TABLE8_POINTS / 60).T).energy_j
    clear = evaluate_batch(cell_scenario("physical", 0.0, True, "against", 12.0), *(TABLE8_POINTS / 60).T).energy_j
    assert np.all(np.abs(loss / base - 1) > 10 * TOL)
    assert np.all(clear / base - 1 > 10 * TOL)


def test_v8_checks_agree_with_dynamic_model():
    s = _scenario()
    p = TABLE8_POINTS[3]
    b = evaluate_batch(s, p[0] / 60, p[1] / 60, p[2] / 60)
    r = run_pass(s, OperatingPoint.from_input_units(*p))
    assert b.constraints.g_cap[0] == pytest.approx(r.constraints.g_cap, rel=1e-12)
    assert b.constraints.g_drum[0] == pytest.approx(r.constraints.g_drum, rel=1e-12)
    assert b.constraints.g_pow[0] == pytest.approx(r.constraints.g_pow, abs=1e-3)
    assert b.constraints.g_ten[0] == pytest.approx(r.constraints.g_ten, abs=1e-3)
