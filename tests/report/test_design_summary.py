"""The report's design summary lists every out-of-limit value of every recognised run, once.

Every kind of limit (trough, installed power, chain strength, drum loading, lump window,
production) is driven over its limit on purpose, for an operating point (simulate, optimize)
and for a cycle, an optimize --cycle and a sweep run: dropping any one check from the summary,
or counting a value twice, turns a test here red.
"""

import copy
import json

import numpy as np
import pandas as pd
import pytest

from scraperflow.report.html import build_report, render_html
from scraperflow.report.runs import detect_kind
from scraperflow.report.summary import (LimitKind, cycle_checks, evaluate_points, optimize_cycle_checks,
                                        summary_section, sweep_checks)
from scraperflow.scenario import case_study, scenario_from_dict

KINDS = {  # the words of each kind in a warning line
    LimitKind.TROUGH: "peak load outside the loading zones",
    LimitKind.POWER: "power at the worst moment",
    LimitKind.CHAIN: "max chain tension",
    LimitKind.DRUM: "drum loading",
    LimitKind.LUMP: "lump-coal area",
    LimitKind.PRODUCTION: "production",
}


def tight_scenario(**limits):
    """The case study with 250 kW drives, 500 kN chains and a 5000 t/h production goal."""
    d = case_study().model_dump()
    d["drives"]["drive_rated_power_kw"] = 250.0
    d["conveyor"]["chain_breaking_load_kn"] = 500.0
    d["limits"]["production_goal_t_per_h"] = 5000.0
    d["limits"].update(limits)
    return scenario_from_dict(d)


def _count_agrees(sec):
    assert len(sec.warnings) == sum(t.flagged for t in sec.tables)


@pytest.mark.parametrize("kind", list(LimitKind))
def test_each_kind_of_limit_of_an_operating_point_is_in_the_summary(kind):
    sc = tight_scenario()
    pts = evaluate_points(sc, ["fast"], [[7, 40, 30]], source="test")  # every limit broken at once
    sec = summary_section(sc, pts, origin="")
    lines = [w for w in sec.warnings if KINDS[kind] in w]
    assert len(lines) == 1 and lines[0].startswith("fast:"), sec.warnings
    _count_agrees(sec)


def test_operating_point_values_and_limits_in_the_warning_lines():
    sc = tight_scenario()
    pts = evaluate_points(sc, ["fast"], [[7, 40, 30]], source="test")
    sec = summary_section(sc, pts, origin="")
    text = "\n".join(sec.warnings)
    assert "≤ 625 kW = 3 × 250 kW" in text  # N_d P_rated / k = 750 / 1.2
    assert "≤ 283 kN" in text  # n_c λ_u F_b / SF_min = 2 × 0.85 × 500 / 3
    assert "≤ q_max 394.1 kg/m" in text and "2500 … 10000 mm²" in text and "≥ 5000.0 t/h" in text
    assert len(sec.warnings) == 6


def test_lump_window_lower_bound_and_values_within_limits():
    sc = tight_scenario(sa_min_mm2=9000.0)
    sc = scenario_from_dict({**sc.model_dump(), "drives": case_study().drives.model_dump(),
                             "conveyor": case_study().conveyor.model_dump(),
                             "limits": {**sc.limits.model_dump(), "production_goal_t_per_h": None}})
    pts = evaluate_points(sc, ["slow"], [[2.8, 30, 50]], source="test")  # Sa 5888 mm² < 9000 mm²
    sec = summary_section(sc, pts, origin="")
    assert len(sec.warnings) == 1 and "lump-coal area Sa = 5888" in sec.warnings[0]
    _count_agrees(sec)


def test_the_safety_factor_restates_the_tension_check_and_is_not_counted_twice():
    sc = tight_scenario()
    sec = summary_section(sc, evaluate_points(sc, ["p"], [[6, 40, 35]], source="t"), origin="")
    rows = {r[0].text: r for r in sec.tables[2].rows}
    assert rows["max chain tension S_max [kN]"][1].flag == "over"
    assert rows["chain safety factor SF [-], the same check"][1].flag == ""
    assert sum("chain" in w for w in sec.warnings) == 1


# ------------------------------------------------------------------------------ cycle runs
@pytest.fixture(scope="module")
def cycle_doc(run_dirs):
    return json.loads((run_dirs["cycle"] / "summary.json").read_text())


def _drum_over(doc):
    doc = copy.deepcopy(doc)
    doc["stages"][0]["drum_capacity_kg_per_s"] = 0.5 * doc["stages"][0]["max_drum_rate_kg_per_s"]
    return doc


@pytest.mark.parametrize("kind", [LimitKind.TROUGH, LimitKind.POWER, LimitKind.CHAIN, LimitKind.DRUM,
                                  LimitKind.PRODUCTION])
def test_each_kind_of_limit_of_a_cycle_run_is_in_the_summary(cycle_doc, kind):
    sc = tight_scenario()
    checks = cycle_checks("cycle c", _drum_over(cycle_doc), sc)
    over = [c for c in checks if c.over]
    assert [c.kind for c in over].count(kind) == 1
    sec = summary_section(sc, [], origin="", run_checks=checks)
    assert len([w for w in sec.warnings if w.startswith("cycle c:")]) == len(over) == 5
    _count_agrees(sec)


def test_the_cycle_trough_overload_of_the_default_face_is_on_the_first_page(run_dirs):
    """`scraperflow cycle` on the default face overfills the trough 2.15 times: the summary says so."""
    rep = build_report([run_dirs["cycle"]], timestamp=False)
    lines = [w for w in rep.summary.warnings if "peak load, max over stages" in w]
    assert len(lines) == 1 and "2.15× q_max" in lines[0] and "cut to" in lines[0]
    _count_agrees(rep.summary)
    html = render_html(rep)
    first = html[html.index('id="summary"'):html.index("</section>", html.index('id="summary"'))]
    assert "2.15× q_max" in first and 'id="summary-runs"' in first


# ----------------------------------------------------------------------------- optimize --cycle
def _optimize_cycle_doc():
    point = {"sa_mm2": 15456.0, "production_t_per_h": 655.0, "peak_power_kw": 1254.0, "peak_load_kg_per_m": 846.3,
             "trough_capacity_kg_per_m": 394.1, "max_chain_tension_kn": 1437.0, "feasible": False}
    ok = {"sa_mm2": 9800.0, "production_t_per_h": 700.0, "peak_power_kw": 500.0, "peak_load_kg_per_m": 230.0,
          "trough_capacity_kg_per_m": 394.1, "max_chain_tension_kn": 250.0, "feasible": True}
    return {"kind": "scraperflow.optimize.cycle", "settings": {"production_goal_t_per_h": 680.0},
            "points": {"original": point, "B": ok}}


@pytest.mark.parametrize("kind", [LimitKind.TROUGH, LimitKind.POWER, LimitKind.CHAIN, LimitKind.LUMP,
                                  LimitKind.PRODUCTION])
def test_each_kind_of_limit_of_an_optimize_cycle_run_is_in_the_summary(kind):
    sc = tight_scenario()
    checks = optimize_cycle_checks("oc", _optimize_cycle_doc(), sc)
    assert [c.kind for c in checks if c.over and "original" in c.run].count(kind) == 1
    assert not [c for c in checks if c.over and "point B" in c.run]
    sec = summary_section(sc, [], origin="", run_checks=checks)
    assert len(sec.warnings) == 5
    _count_agrees(sec)


# ------------------------------------------------------------------------------------- sweeps
def _sweep_frame():
    return pd.DataFrame({"point_id": ["a", "b", "c"], "face.length_m": [200.0, 300.0, 340.0],
                         "peak_load_kg_per_m": [300.0, 500.0, 390.0], "peak_power_kw": [500.0, 700.0, 800.0],
                         "max_chain_tension_kn": [200.0, 250.0, 300.0], "drum_rate_kg_per_s": [100.0, 150.0, 200.0],
                         "drum_capacity_kg_per_s": [190.0, 190.0, 190.0], "coal_cut_kg": [1e6, 1e6, 1e6],
                         "pass_time_s": [3600.0, 3600.0, 3600.0], "status": ["ok", "ok", "ok"]})


@pytest.mark.parametrize("kind, n_over", [(LimitKind.TROUGH, 1), (LimitKind.POWER, 2), (LimitKind.CHAIN, 1),
                                          (LimitKind.DRUM, 1), (LimitKind.PRODUCTION, 3)])
def test_each_kind_of_limit_of_a_sweep_is_in_the_summary(kind, n_over):
    sc = tight_scenario()  # 625 kW, 283 kN, 5000 t/h
    checks = sweep_checks("sweep s", _sweep_frame(), {"parameters": {"face.length_m": {}}}, sc)
    (c,) = [c for c in checks if c.kind is kind]
    assert c.over and f"{n_over} of 3 points" in c.where
    sec = summary_section(sc, [], origin="", run_checks=checks)
    assert len(sec.warnings) == 5
    _count_agrees(sec)


def test_a_sweep_point_is_checked_against_its_own_scenario():
    """A sweep over the drive rating: 700 kW is within 3 × 400 kW / 1.2 but not 3 × 250 kW / 1.2."""
    frame = _sweep_frame().assign(**{"drives.drive_rated_power_kw": [250.0, 400.0, 400.0]})
    frame["peak_power_kw"] = [500.0, 700.0, 800.0]
    checks = sweep_checks("s", frame, {"parameters": {"drives.drive_rated_power_kw": {}}}, tight_scenario())
    (c,) = [c for c in checks if c.kind is LimitKind.POWER]
    assert not c.over and "0 of 3" in c.where and "varies with the inputs" in c.limit_text


def test_a_sweep_without_the_response_says_what_to_keep():
    frame = _sweep_frame().drop(columns=["max_chain_tension_kn"])
    checks = sweep_checks("s", frame, {"parameters": {}}, tight_scenario())
    (c,) = [c for c in checks if c.kind is LimitKind.CHAIN]
    assert c.over is None and "keep max_chain_tension_kn or g_ten" in c.limit_text


# ------------------------------------------------------------------------- the real folders
@pytest.fixture(scope="module")
def more_dirs(tmp_path_factory):
    from click.testing import CliRunner

    from scraperflow.cli import main

    base = tmp_path_factory.mktemp("more")
    out = {"optimize_cycle": base / "oc", "sweep": base / "sw"}
    r = CliRunner().invoke(main, ["-q", "optimize", "--cycle", "bidirectional", "--pop", "8", "--gens", "2",
                                  "--out", str(out["optimize_cycle"])])
    assert r.exit_code == 0, r.output
    spec = base / "spec.toml"
    spec.write_text('name = "s"\n[parameters."face.length_m"]\nlow = 200.0\nhigh = 500.0\nlevels = 4\n'
                    '[outputs]\nkeep = ["peak_load_kg_per_m", "peak_power_kw", "max_chain_tension_kn"]\n')
    r = CliRunner().invoke(main, ["-q", "sweep", str(spec), "--serial", "--no-figures", "--out", str(out["sweep"])])
    assert r.exit_code == 0, r.output
    return out


def test_optimize_cycle_and_sweep_folders_are_recognised_and_summarised(run_dirs, more_dirs):
    for kind, folder in more_dirs.items():
        assert detect_kind(folder)[0] == kind
    rep = build_report([run_dirs["simulate"], run_dirs["cycle"], more_dirs["optimize_cycle"], more_dirs["sweep"]],
                       timestamp=False)
    assert all(s.recognised for s in rep.sections)
    text = "\n".join(rep.summary.warnings)
    assert "simulate" in text and "cycle cycle" in text
    assert "optimize --cycle oc, point original" in text  # the original speeds overfill the trough
    assert "sweep sw: peak load outside the loading zones" in text  # every face of the sweep at the original speeds does
    _count_agrees(rep.summary)
    # the badges on the summary's tables add up to the count in its warning box
    html = render_html(rep)
    summary = html[html.index('id="summary"'):html.index("</section>", html.index('id="summary"'))]
    n = len(rep.summary.warnings)
    assert f"✖ {n} values outside their limits" in summary
    badges = [int(x) for x in __import__("re").findall(r"✖ (\d+) values? over limit", summary)]
    assert sum(badges) == n


def test_every_table_sits_in_a_box_that_scrolls(run_dirs):
    rep = build_report([run_dirs["cycle"]], timestamp=False)
    html = render_html(rep)
    assert html.count('<table data-table=') == html.count('<div class="scroll"')
    assert ".scroll { overflow-x: auto;" in html
    assert "th { background: var(--bg-alt); white-space: normal;" in html  # headers wrap, so the stage table fits
    assert np.isfinite(len(html))
