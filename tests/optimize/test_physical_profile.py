"""End-to-end runs on the physical model (quasi-steady fast evaluator, docs/model.md §3.4, §10)."""

import moocore
import numpy as np
import pytest

from scraperflow.optimize.problem import evaluate_speeds
from scraperflow.adapter import mech_params
from scraperflow.optimize.run import optimize_speeds
from scraperflow.scenario import apply_profile, case_study

fast = pytest.importorskip("scraperflow.model")


@pytest.fixture(scope="module")
def physical():
    return optimize_speeds(case_study(), seed=4)


def _check_points(res):
    fr, d = res.front, res.decision
    sa, e = fr.sa_mm2, fr.energy_j
    assert d.index_a == np.lexsort((e, sa))[0] and sa[d.index_a] == sa.min()
    assert d.index_c == np.lexsort((sa, e))[0] and e[d.index_c] == e.min()
    dist = np.hypot((e - e.min()) / (e.max() - e.min()), (sa - sa.min()) / (sa.max() - sa.min()))
    assert dist[d.index_b] == pytest.approx(dist.min(), abs=1e-15)
    for p, idx in ((res.points.a, d.index_a), (res.points.b, d.index_b), (res.points.c, d.index_c)):
        assert p.energy_j == e[idx] and p.feasible


def test_physical_front_feasible_nondominated_and_points(physical):
    res = physical
    assert res.front.constraint_names == ("h6_sa_min", "h6_sa_max", "g_cap", "g_pow", "g_ten")
    # every reported point satisfies every active constraint (re-evaluated independently)
    again = evaluate_speeds(res.scenario, res.front.x)
    assert np.all(again.g <= 0)
    assert np.all(res.front.g <= 0)
    assert moocore.is_nondominated(res.front.f, keep_weakly=True).all()
    _check_points(res)
    # the original point (6, 40, 35) overfills the trough (564 kg/m > 394 kg/m) and exceeds Sa_max
    assert set(res.points.original.violated) == {"h6_sa_max", "g_cap"}
    assert res.points.original.energy_j == pytest.approx(2.722e9, rel=0.01)  # V15′ anchor (flight spill)


def test_physical_front_respects_the_trough_capacity_and_is_plausible(physical):
    res = physical
    sc = res.scenario
    ref = fast.evaluate_batch(sc, *(res.front.x.T / 60.0))
    q_max = mech_params(sc).trough_capacity_kg_per_m
    assert q_max == pytest.approx(394.1, abs=0.05)  # docs/model.md §11
    # g_cap checks the peak load outside the loading zones (docs/model.md §6.4), above q_σ
    assert np.all(ref.peak_load_kg_per_m <= q_max * (1 + 1e-9))
    assert ref.peak_load_kg_per_m.max() > 0.97 * q_max  # the capacity constraint is active on the front
    assert np.all(ref.steady_load_kg_per_m < ref.peak_load_kg_per_m)
    kwh_t = res.front.extras["specific_energy_kwh_per_t"]
    assert np.all((kwh_t > 0.3) & (kwh_t < 1.5))  # V16 band
    hv = res.hypervolume
    assert hv[-1] > hv[0] and hv[-1] >= 0.999 * hv.max()  # converged (crowding truncation may dip it slightly)


def test_paper_faithful_profile_runs_without_physical_constraints():
    sc = apply_profile(case_study(), "paper_faithful")
    res = optimize_speeds(sc, generations=60, seed=1)
    assert res.parameters.name == "arsbx_paper_table7"
    assert res.front.constraint_names == ("h6_sa_min", "h6_sa_max")
    assert np.all(res.front.g <= 0)
    _check_points(res)
    assert res.points.original.violated == ("h6_sa_max",)
