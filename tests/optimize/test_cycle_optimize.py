"""Production-aware cycle optimisation, the production goal, and the variables on a bound (issue 11)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from scraperflow.cli import main
from scraperflow.optimize.cycle_problem import (
    CycleProblem,
    production_goal_t_per_h,
    variable_names,
)
from scraperflow.optimize.cycle_run import RUN_JSON, optimize_cycle
from scraperflow.optimize.decision import BOUND_TOLERANCE, on_bounds
from scraperflow.optimize.run import optimize_speeds
from scraperflow.scenario import case_study, scenario_from_dict


def _with(**limits):
    d = case_study("constant_ratio").model_dump()
    d["limits"].update(limits)
    return scenario_from_dict(d)


def test_on_bounds_tolerance_and_sides():
    names = ("a", "b", "c", "d")
    lo, hi = np.array([0.0, 0.0, 10.0, 2.0]), np.array([10.0, 1.0, 20.0, 4.0])
    x = np.array([0.0 + 0.9 * BOUND_TOLERANCE * 10, 1.0, 15.0, 2.0 + 1.1 * BOUND_TOLERANCE * 2])
    assert on_bounds(x, lo, hi, names) == (("a", "lower"), ("b", "upper"))


def test_variables_per_stage_type():
    assert len(variable_names("bidirectional", "per_stage")) == 6
    assert len(variable_names("unidirectional", "per_stage")) == 7
    assert variable_names("bidirectional", "constant") == ("haulage_speed_m_per_min", "chain_speed_m_per_min",
                                                           "drum_speed_r_per_min")


def test_default_goal_is_the_cycle_production_at_the_scenario_speeds():
    sc = case_study("constant_ratio")
    goal = production_goal_t_per_h(sc, "bidirectional", "physical")
    # two webs of 1257.9 t over the cycle time at 6 m/min (snake at 0.3 v_q, 60 s reversals)
    assert goal == pytest.approx(2 * 1257.89664 / (13826.666666666666 / 3600), rel=1e-9)
    assert production_goal_t_per_h(sc, "bidirectional", "paper_faithful") is None
    assert production_goal_t_per_h(_with(production_goal_t_per_h=500.0), "bidirectional", "physical") == 500.0


def test_production_constraint_is_active():
    sc = case_study("constant_ratio")
    goal = production_goal_t_per_h(sc, "bidirectional")
    prob = CycleProblem(sc, "bidirectional", "per_stage", goal)
    slow = prob.evaluate_detailed([[3.0, 1.2, 45.0, 60.0, 50.0, 50.0]])
    j = prob.constraint_names.index("h5_production")
    assert slow.summary.production_t_per_h[0] < goal and slow.g[0, j] > 0 and slow.cv[0] > 0
    res = optimize_cycle(sc, "bidirectional", population_size=16, generations=6, seed=2)
    assert res.production_goal_t_per_h == pytest.approx(goal)
    assert np.all(res.front.summary.production_t_per_h >= goal * (1 - 1e-12))
    for label in ("A", "B", "C"):
        p = res.points[label]
        assert p.feasible and p.production_t_per_h >= goal * (1 - 1e-12)
        assert p.constraints["h5_production"] <= 0


def test_reported_bounds_are_the_variables_on_a_bound():
    d = case_study("constant_ratio").model_dump()
    d["optimization"]["drum_speed_bounds_r_per_min"] = [49.0, 50.0]  # a narrow box: n sits on a bound
    sc = scenario_from_dict(d)
    res = optimize_cycle(sc, "bidirectional", population_size=16, generations=6, seed=3)
    prob = CycleProblem(sc, "bidirectional", "per_stage", res.production_goal_t_per_h)
    for label in ("A", "B", "C"):
        p = res.points[label]
        x = np.array([p.variables[n] for n in prob.names])
        assert p.on_bounds == on_bounds(x, prob.xl, prob.xu, prob.names)
        for name, side in p.on_bounds:
            j = prob.names.index(name)
            edge = prob.xl[j] if side == "lower" else prob.xu[j]
            assert abs(x[j] - edge) <= BOUND_TOLERANCE * (prob.xu[j] - prob.xl[j])
    assert any(n == "drum_speed_r_per_min" for p in res.points.values() for n, _ in p.on_bounds)


def test_single_pass_production_min_is_h5():
    sc = _with(production_goal_t_per_h=1150.0)
    res = optimize_speeds(sc, population_size=12, generations=4, seed=1)
    assert "h5_production" in res.front.constraint_names
    assert np.all(res.front.extras["mean_inflow_t_per_h"] >= 1150.0 * (1 - 1e-12))
    for _, p in res.points.labelled():
        assert isinstance(p.on_bounds, tuple)


def test_cli_optimize_cycle_end_to_end(tmp_path):
    out = tmp_path / "o"
    # the default scenario: flight spill, on the coarse-grid fallback (seed 0 finds feasible cycles in 8 x 2)
    r = CliRunner().invoke(main, ["optimize", "--cycle", "bidirectional", "--pop", "8", "--gens", "2", "--seed", "0",
                                  "--out", str(out)])
    assert r.exit_code == 0, r.output
    doc = json.loads((out / RUN_JSON).read_text(encoding="utf-8"))
    assert doc["scenario"]["coal"]["transport_model"] == "flight_spill"
    assert doc["settings"]["cycle"] == "bidirectional" and len(doc["settings"]["variables"]) == 6
    assert doc["settings"]["production_goal_source"] == "scenario speeds"
    assert doc["settings"]["bound_tolerance_relative"] == BOUND_TOLERANCE
    for label in ("A", "B", "C", "original"):
        p = doc["points"][label]
        assert isinstance(p["on_bounds"], list)
        assert {"specific_energy_kwh_per_t", "production_t_per_h", "peak_load_kg_per_m", "stages"} <= set(p)
    assert "on bound" in r.output


@pytest.mark.parametrize("value", ["-5", "0", "nan", "inf", "30000", "abc"])
def test_cli_production_min_refuses_bad_values(tmp_path, value):
    for extra in ([], ["--cycle", "bidirectional"]):
        r = CliRunner().invoke(main, ["optimize", *extra, "--production-min", value, "--pop", "8", "--gens", "1",
                                      "--out", str(tmp_path / "o")])
        assert r.exit_code == 2, (value, extra, r.output)
        assert "--production-min" in r.output


def test_cli_cycle_refuses_checkpoint(tmp_path):
    r = CliRunner().invoke(main, ["optimize", "--cycle", "unidirectional", "--checkpoint", str(tmp_path / "c.npz"),
                                  "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "--checkpoint" in r.output


# ---------------------------------------------------------------------------------------------
# the optimised-breakpoints schedule (its parameters are decision variables)
# ---------------------------------------------------------------------------------------------
def test_breakpoint_variables_and_bounds():
    names = variable_names("bidirectional", "breakpoints")
    assert names[-2:] == ("cut_chain_end_speed_m_per_min", "cut_breakpoint_fraction") and len(names) == 8
    assert len(variable_names("unidirectional", "breakpoints")) == 9
    prob = CycleProblem(case_study("constant_ratio"), "bidirectional", "breakpoints", None)
    j = prob.names.index("cut_breakpoint_fraction")
    assert (prob.xl[j], prob.xu[j]) == (0.0, 1.0)
    x = 0.5 * (prob.xl + prob.xu)
    from scraperflow.optimize.cycle_problem import type_speeds

    sp = type_speeds(x[None], prob.names, prob.scenario)  # the fraction is taken as is, the speeds from m/min
    assert sp.cut_breakpoint_fraction[0] == x[j] == 0.5
    assert sp.cut_chain_end_m_per_s[0] == x[prob.names.index("cut_chain_end_speed_m_per_min")] / 60.0
    x[j] = 0.0  # a fraction may be 0, a speed may not
    prob.evaluate_detailed(x[None])
    x[j] = 1.2
    with pytest.raises(Exception, match="cut_breakpoint_fraction"):
        prob.evaluate_detailed(x[None])


def test_breakpoint_optimum_meets_production_and_capacity_on_the_dynamic_cycle():
    from scraperflow.adapter import cut_params, mech_params
    from scraperflow.cycle.dynamic import run_cycle
    from scraperflow.cycle.fast_builtin import (
        chain_schedule,
        cycle_settings,
        stages_with_speeds,
        template,
    )
    from scraperflow.optimize.cycle_problem import type_speeds

    sc = case_study("constant_ratio")
    res = optimize_cycle(sc, "bidirectional", mode="breakpoints", population_size=16, generations=6, seed=2)
    goal = res.production_goal_t_per_h
    g = dict(zip(res.front.constraint_names, res.front.g.T))
    assert np.all(g["h5_production"] <= 0) and np.all(g["g_cap"] <= 0)
    assert np.all(res.front.summary.production_t_per_h >= goal * (1 - 1e-12))
    c, p = cut_params(sc), mech_params(sc)
    stages, roles = template("bidirectional", c.length_m, cycle_settings(sc))
    for label in ("A", "B", "C"):
        pt = res.points[label]
        assert pt.feasible and pt.constraints["h5_production"] <= 0 and pt.constraints["g_cap"] <= 0
        assert pt.on_bounds == on_bounds([pt.variables[n] for n in res.front.variable_names],
                                         *_box_of(sc, res.front.variable_names), res.front.variable_names)
    # the minimum-energy point checked on the finite volumes, periodic state (this cycle ends empty)
    pt = res.points["C"]
    sp = type_speeds([[pt.variables[n] for n in res.front.variable_names]], res.front.variable_names, sc)
    st = stages_with_speeds(stages, roles, sp, 0)
    dyn = run_cycle(st, chain_schedule(st, roles, sp, sc.cycle.chain_acceleration_m_per_s2, 0), c, p, None)
    coal_t = sum(s.coal_cut_kg for s in dyn.stages) / 1e3
    hours = sum(s.duration_s for s in dyn.stages) / 3600
    assert coal_t / hours >= goal * (1 - 1e-9)
    assert max(s.peak_load_kg_per_m for s in dyn.stages) <= p.trough_capacity_kg_per_m * (1 + 1e-3)
    assert abs(sum(s.energy_j for s in dyn.stages) / (pt.energy_kwh * 3.6e6) - 1) <= 1e-3


def _box_of(sc, names):
    from scraperflow.optimize.cycle_problem import variable_bounds

    return variable_bounds(sc, names)


def test_breakpoint_fraction_on_a_bound_is_reported():
    from scraperflow.optimize.cycle_run import CyclePoint

    sc = case_study("constant_ratio")
    prob = CycleProblem(sc, "bidirectional", "breakpoints", None)
    x = 0.5 * (prob.xl + prob.xu)
    x[prob.names.index("cut_breakpoint_fraction")] = 1.0
    ev = prob.evaluate_detailed(x[None])
    pt = CyclePoint.from_evaluation(ev, 0, (prob.xl, prob.xu))
    assert ("cut_breakpoint_fraction", "upper") in pt.on_bounds


def test_cli_optimize_cycle_breakpoints_end_to_end(tmp_path):
    out = tmp_path / "o"
    scen = tmp_path / "cr.toml"  # the constant-ratio closed form keeps this CLI test fast (flight spill: the test above)
    scen.write_text('[coal]\ntransport_model = "constant_ratio"\n')
    r = CliRunner().invoke(main, ["optimize", str(scen), "--cycle", "bidirectional", "--cycle-speeds", "breakpoints",
                                  "--pop", "8", "--gens", "2", "--seed", "1", "--out", str(out)])
    assert r.exit_code == 0, r.output
    doc = json.loads((out / RUN_JSON).read_text(encoding="utf-8"))
    assert doc["settings"]["cycle_speeds"] == "breakpoints"
    assert doc["settings"]["variables"][-2:] == ["cut_chain_end_speed_m_per_min", "cut_breakpoint_fraction"]
    assert doc["settings"]["bounds"]["cut_breakpoint_fraction"] == [0.0, 1.0]
    for label in ("A", "B", "C"):
        assert set(doc["points"][label]["variables"]) == set(doc["settings"]["variables"])
        assert isinstance(doc["points"][label]["on_bounds"], list)
    assert "cut break" in r.output
