"""The load-following schedule's parameters as decision variables (issue 11, item 3; MODEL §14 (b)).

``optimize --cycle ... --cycle-speeds load-following``: the haulage and drum speeds per stage type
plus the target fill ψ_t and the minimum chain speed v_min; every stage's chain speed follows from
the candidate's load-following schedule. Checked against the one-candidate closed form
(``cycle.fast.evaluate_schedule``, ≤ 1e-9) and the dynamic cycle (finite volumes, ≤ 0.1 %: V24).
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

from scraperflow.adapter import cut_params, mech_params
from scraperflow.cli import main
from scraperflow.cycle.evaluate import evaluate_schedule
from scraperflow.cycle.fast_builtin import (
    cycle_settings,
    evaluate_cycle_batch,
    stages_with_speeds,
    template,
)
from scraperflow.cycle.schedule import load_following_schedule
from scraperflow.cycle.setup import load_following_settings
from scraperflow.optimize.cycle_problem import (
    CycleProblem,
    type_speeds,
    variable_bounds,
    variable_names,
)
from scraperflow.optimize.cycle_run import RUN_JSON, CyclePoint, optimize_cycle
from scraperflow.scenario import case_study, scenario_from_dict

SC = case_study("constant_ratio")
C, P = cut_params(SC), mech_params(SC)
LF = "load_following"
#: candidates (cut v_q, snake v_q, n, [cleanup v_q,] ψ_t, v_min) in input units; the last has v_min = v_max
BIDI = [[4.5, 2.5, 45.0, 0.7, 30.0], [5.5, 1.5, 40.0, 0.95, 45.0], [3.0, 3.0, 50.0, 0.5, 100.0]]
UNI = [[5.0, 2.0, 45.0, 12.0, 0.8, 35.0], [3.5, 1.2, 35.0, 6.0, 1.0, 60.0]]


def _scenario(**optimization):
    d = case_study("constant_ratio").model_dump()
    d["optimization"].update(optimization)
    return scenario_from_dict(d)


def test_variables_and_bounds():
    assert variable_names("bidirectional", LF) == ("cut_haulage_speed_m_per_min", "snake_haulage_speed_m_per_min",
                                                   "drum_speed_r_per_min", "target_fill", "chain_speed_min_m_per_min")
    uni = variable_names("unidirectional", LF)
    assert len(uni) == 6 and uni[3] == "cleanup_haulage_speed_m_per_min"
    lo, hi = variable_bounds(SC, variable_names("bidirectional", LF))
    assert (lo[3], hi[3]) == (0.5, 1.0)  # optimization.target_fill_bounds default
    assert (lo[4], hi[4]) == tuple(SC.optimization.chain_speed_bounds_m_per_min)
    sc = _scenario(target_fill_bounds=[0.6, 0.95], chain_speed_bounds_m_per_min=[25.0, 80.0])
    prob = CycleProblem(sc, "bidirectional", LF, None)
    assert list(prob.xl[3:]) == [0.6, 25.0] and list(prob.xu[3:]) == [0.95, 80.0]
    sp = type_speeds([BIDI[0]], prob.names, sc)  # ψ_t taken as is, v_min from m/min
    assert sp.target_fill[0] == 0.7 and sp.chain_speed_min_m_per_s[0] == 30.0 / 60.0
    assert sp.has_load_following and not sp.has_breakpoints


@pytest.mark.parametrize("bounds", [[0.5, 1.2], [0.9, 0.6], [0.0, 1.0], [-0.1, 0.5]])
def test_bad_target_fill_bounds_name_the_key(bounds):
    with pytest.raises(Exception, match="target_fill_bounds"):
        _scenario(target_fill_bounds=bounds)


def test_v_min_above_v_max_is_refused():
    sc = _scenario(chain_speed_bounds_m_per_min=[30.0, 120.0])  # cycle.chain_speed_max_m_per_min = 100
    with pytest.raises(Exception, match="chain_speed_bounds_m_per_min.*chain_speed_max_m_per_min"):
        CycleProblem(sc, "bidirectional", LF, None)
    CycleProblem(sc, "bidirectional", "per_stage", None)  # only the load-following v_min is bounded by v_max


def test_out_of_range_target_fill_is_refused_by_name():
    prob = CycleProblem(SC, "bidirectional", LF, None)
    for bad in (0.0, 1.2):
        x = np.array([BIDI[0]])
        x[0, 3] = bad
        with pytest.raises(Exception, match=r"target_fill \[-\]"):
            prob.evaluate_detailed(x)


def _one_candidate(cycle, row):
    """The candidate's stages and schedule built without the batch path (its own LoadFollowing)."""
    names = variable_names(cycle, LF)
    sp = type_speeds([row], names, SC)
    stages, roles = template(cycle, C.length_m, cycle_settings(SC))
    st = stages_with_speeds(stages, roles, sp, 0)
    lf = replace(load_following_settings(SC), target_fill=row[names.index("target_fill")],
                 chain_speed_min_m_per_s=row[names.index("chain_speed_min_m_per_min")] / 60.0)
    return st, load_following_schedule(st, C, lf)


@pytest.mark.parametrize(("cycle", "rows"), [("bidirectional", BIDI), ("unidirectional", UNI)])
def test_batch_equals_the_one_candidate_schedule(cycle, rows):
    names = variable_names(cycle, LF)
    summary, _, _ = evaluate_cycle_batch(SC, cycle, type_speeds(rows, names, SC))
    for i, row in enumerate(rows):
        st, sched = _one_candidate(cycle, row)
        one = evaluate_schedule(C, P, st, sched)
        for f in ("energy_j", "no_load_energy_j", "coal_cut_kg", "production_t_per_h", "peak_load_kg_per_m",
                  "peak_power_w", "max_chain_tension_n"):
            assert getattr(summary, f)[i] == pytest.approx(getattr(one, f)[0], rel=1e-9, abs=0), f
        for g in ("g_cap", "g_pow", "g_ten"):
            assert summary.response(g)[i] == pytest.approx(one.response(g)[0], rel=1e-9, abs=1e-12), g
    assert len(set(summary.energy_j)) == len(rows)


def test_target_fill_sets_the_steady_load_of_the_cuts():
    # the chain follows the coal: in a full-web cut the steady load behind the shearer is ψ_t q_max
    prob = CycleProblem(SC, "bidirectional", LF, None)
    x = np.array([BIDI[0], BIDI[0]])
    x[1, 3] = 0.9
    ev = prob.evaluate_detailed(x)
    q_max = P.trough_capacity_kg_per_m
    cuts = [st for st in ev.summary.stages if str(st.kind) == "cut"]
    assert len(cuts) == 2
    for st in cuts:
        np.testing.assert_allclose(st.steady_load_kg_per_m / q_max, [0.7, 0.9], rtol=1e-9)
    assert ev.summary.energy_j[1] < ev.summary.energy_j[0]  # a fuller trough: a slower chain


@pytest.mark.parametrize(("cycle", "row"), [("bidirectional", BIDI[0]), ("bidirectional", BIDI[1]),
                                            ("unidirectional", UNI[0])])
def test_batch_equals_the_dynamic_cycle(cycle, row):
    from scraperflow.cycle.dynamic import run_cycle

    summary, _, _ = evaluate_cycle_batch(SC, cycle, type_speeds([row], variable_names(cycle, LF), SC))
    st, sched = _one_candidate(cycle, row)
    m0 = run_cycle(st, sched, C, P, None, assemble=False).final_kg_per_m  # the periodic state of the batch
    dyn = run_cycle(st, sched, C, P, m0)
    e_dyn = sum(s.energy_j for s in dyn.stages)
    assert abs(summary.energy_j[0] / e_dyn - 1) <= 1e-3  # V24
    assert sum(s.coal_cut_kg for s in dyn.stages) == pytest.approx(summary.coal_cut_kg[0], rel=1e-12)


def test_on_bounds_lists_the_schedule_parameters():
    prob = CycleProblem(SC, "bidirectional", LF, None)
    x = np.array([[4.5, 2.5, 45.0, 1.0, 30.0]])
    pt = CyclePoint.from_evaluation(prob.evaluate_detailed(x), 0, (prob.xl, prob.xu))
    assert ("target_fill", "upper") in pt.on_bounds and ("chain_speed_min_m_per_min", "lower") in pt.on_bounds
    assert pt.variables["target_fill"] == 1.0


def test_small_optimisation_meets_the_production_goal():
    res = optimize_cycle(SC, "unidirectional", mode=LF, population_size=16, generations=4, seed=3)
    goal = res.production_goal_t_per_h
    assert res.front.variable_names == variable_names("unidirectional", LF)
    assert np.all(res.front.summary.production_t_per_h >= goal * (1 - 1e-12))
    for label in ("A", "B", "C"):
        p = res.points[label]
        assert p.feasible and p.constraints["g_cap"] <= 0 and 0.5 <= p.variables["target_fill"] <= 1.0
    again = optimize_cycle(SC, "unidirectional", mode=LF, population_size=16, generations=4, seed=3)
    np.testing.assert_array_equal(again.front.x, res.front.x)  # same seed, same result


def test_cli_load_following_end_to_end(tmp_path):
    out = tmp_path / "o"
    scen = tmp_path / "cr.toml"  # the constant-ratio closed form keeps this CLI test fast (flight spill: test_cycle_optimize)
    scen.write_text('[coal]\ntransport_model = "constant_ratio"\n')
    r = CliRunner().invoke(main, ["optimize", str(scen), "--cycle", "bidirectional", "--cycle-speeds", "load-following",
                                  "--pop", "16", "--gens", "5", "--seed", "1", "--out", str(out)])
    assert r.exit_code == 0, r.output
    doc = json.loads((out / RUN_JSON).read_text(encoding="utf-8"))
    s = doc["settings"]
    assert s["cycle_speeds"] == LF and s["variables"] == list(variable_names("bidirectional", LF))
    assert s["variable_units"]["target_fill"] == "-" and s["variable_units"]["chain_speed_min_m_per_min"] == "m/min"
    assert s["bounds"]["target_fill"] == [0.5, 1.0] and s["bounds"]["chain_speed_min_m_per_min"] == [30.0, 100.0]
    assert s["load_following_fixed"]["chain_speed_max_m_per_min"] == 100.0
    for label in ("A", "B", "C"):
        assert set(doc["points"][label]["variables"]) == set(s["variables"])
        assert isinstance(doc["points"][label]["on_bounds"], list)
    import pandas as pd

    front = pd.read_csv(out / "cycle_front.csv", comment="#")
    assert {"target_fill", "chain_speed_min_m_per_min"} <= set(front.columns)
    assert "target_fill [-]" in (out / "cycle_front.csv").read_text(encoding="utf-8")
    assert "ψ_t" in r.output and "v_min" in r.output
