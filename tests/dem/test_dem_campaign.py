"""DEM campaign: plan reading, restartable tasks (interrupted and killed), serial == LocalCluster,
and the analysis, with the 1-D model as a cheap stand-in for LIGGGHTS (tests/dem/conftest.py);
one real CI-plan run with LIGGGHTS (marker ``dem``)."""

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from scraperflow.cli import main
from scraperflow.dem.analysis import analyse, protocol_frame, write_report
from scraperflow.dem.campaign import (TASK_FILE, CampaignError, estimated_particle_steps, execute, is_finished,
                                      load_plan, plan_from_dict, run_task, with_overrides)

SRC = Path(__file__).resolve().parents[2] / "src"


def small_plan():
    return with_overrides(load_plan("ci"), duration_s=30.0)


def test_builtin_plans_read_and_expand_seed_replicates():
    ci = load_plan("ci")
    assert [r.name for r in ci.runs] == ["T1", "T2", "T3", "H", "H-seed2", "H-seed3"]
    assert [r.role for r in ci.runs].count("seed-replicate") == 2 and not ci.tests_physics
    grp = ci.replicate_groups()
    assert list(grp) == ["H"] and [r.case.seed for r in grp["H"]] == [15485863, 32452843, 49979687]
    assert all(r.case.particle_radius_m == 0.14 for r in ci.runs)
    assert ci.run("T2").case.source_start_m == pytest.approx(0.9 + 1.0 + 0.08 * 40.0)  # against the chain
    full = load_plan("heldout-r0.05")
    roles = [r.role for r in full.by_role("training")]
    assert len(roles) >= 3 and full.tests_physics
    loads = [r.case.expected_load_kg_per_m() for r in full.by_role("training")]
    assert min(loads) <= 150 and max(loads) >= 480
    speeds = [r.case.chain_speed_m_per_s for r in full.by_role("training")]
    assert min(speeds) <= 0.5 and max(speeds) >= 1.7
    assert {r.case.direction for r in full.by_role("training")} == {1, -1}
    held = {r.name: r.case for r in full.by_role("held-out")}
    assert set(held) == {"H-heavy", "H-light", "H-stop", "H-step"}
    assert held["H-heavy"].expected_load_kg_per_m() == pytest.approx(480, rel=0.03)
    assert held["H-light"].expected_load_kg_per_m() <= 120
    assert held["H-stop"].feed_end_s == 30.0 and held["H-stop"].feed_rate_after_kg_per_s == 0.0
    assert held["H-step"].feed_rate_after_kg_per_s == 150.0
    assert len(full.replicate_groups()["H-heavy"]) == 3
    assert all(r.case.particle_radius_m == 0.05 for r in full.runs)
    assert estimated_particle_steps(full.run("H-heavy").case) > 10 * estimated_particle_steps(ci.run("H").case)


@pytest.mark.parametrize("name, radius_m", [("size-r0.07", 0.07), ("size-r0.04", 0.04)])
def test_particle_size_plans_repeat_the_heldout_training_runs_at_another_radius(name, radius_m):
    """β against d/h_f (MODEL §3.5 calibration step 4): the same operating points, another radius."""
    size, full = load_plan(name), load_plan("heldout-r0.05")
    assert size.tests_physics and {r.role for r in size.runs} == {"training"}
    assert all(r.case.particle_radius_m == radius_m for r in size.runs)
    ref = {r.name: r.case for r in full.by_role("training")}
    keys = ("chain_speed_m_per_s", "haulage_speed_m_per_s", "direction", "feed_rate_kg_per_s", "length_m")
    for r in size.runs:
        assert {k: getattr(r.case, k) for k in keys} == {k: getattr(ref[r.name], k) for k in keys}
    assert max(r.case.expected_load_kg_per_m() for r in size.runs) >= 480  # spans the held-out loads


@pytest.mark.parametrize("bad, match", [
    ({"runs": []}, "no runs"),
    ({"runs": [{"name": "a", "role": "training"}, {"name": "a", "role": "training"}]}, "duplicate"),
    ({"runs": [{"name": "a", "role": "test"}]}, "role"),
    ({"runs": [{"name": "a/b", "role": "training"}]}, "plain"),
    ({"runs": [{"name": "a", "role": "training", "chain_speed": 1.0}]}, "unknown case field"),
    ({"runs": [{"name": "a", "role": "training", "seeds": [1, 2]}]}, "seeds"),
    ({"runs": [{"name": "a", "role": "training", "duration_s": -1.0}]}, "duration_s"),
    ({"runs": [{"name": "a", "role": "training"}], "n_procs": 0}, "n_procs"),
    ({"runs": [{"name": "a", "role": "training"}], "extra": 1}, "unknown key"),
])
def test_bad_plans_are_refused_by_name(bad, match):
    with pytest.raises(CampaignError, match=match):
        plan_from_dict({"defaults": {"particle_radius_m": 0.14}, **bad})
    with pytest.raises(CampaignError, match="neither a plan file"):
        load_plan("no-such-plan")


def test_an_interrupted_task_is_redone_and_no_finished_task_is(tmp_path, model_case_folder):
    plan = small_plan()
    calls = []

    def failing(case, folder, n_procs):
        calls.append(case.name)
        if case.name == "T3":
            (Path(folder) / "post").mkdir(parents=True)
            (Path(folder) / "post" / "partial.txt").write_text("half a run")
            raise KeyboardInterrupt  # the campaign is stopped in the middle of a task
        model_case_folder(case, folder, n_procs)

    with pytest.raises(KeyboardInterrupt):
        execute(plan, tmp_path, runner=failing)
    assert calls == ["T1", "T2", "T3"]
    runs = tmp_path / "runs"
    assert sorted(p.name for p in runs.iterdir()) == [".T3.staging", "T1", "T2"]
    assert is_finished(runs / "T1", plan.run("T1").task_hash(1)) and not (runs / "T3").exists()
    calls.clear()

    def counting(case, folder, n_procs):
        calls.append(case.name)
        model_case_folder(case, folder, n_procs)

    rec = execute(plan, tmp_path, runner=counting)
    assert calls == ["T3", "H", "H-seed2", "H-seed3"]          # T1, T2 were finished: never redone
    assert [r.status for r in rec] == ["skipped"] * 2 + ["done"] * 4
    assert not (runs / ".T3.staging").exists() and not (runs / "T3" / "post" / "partial.txt").exists()
    calls.clear()
    assert [r.status for r in execute(plan, tmp_path, runner=counting)] == ["skipped"] * 6 and calls == []
    # a changed plan entry (another seed) is a different task: redone
    changed = with_overrides(plan, seed=104729)
    run_task(changed.run("T1"), tmp_path, 1, counting)
    assert calls == ["T1"]


def test_a_killed_campaign_restarts_without_redoing_finished_tasks(tmp_path):
    """SIGKILL in the middle of the second task, then a rerun: the first task is not redone."""
    script = tmp_path / "campaign.py"
    log = tmp_path / "calls.txt"
    script.write_text(textwrap.dedent(f"""
        import sys, time
        from pathlib import Path
        from scraperflow.dem.campaign import execute, load_plan, with_overrides

        def runner(case, folder, n_procs):
            with open({str(log)!r}, "a") as fh:
                fh.write(case.name + "\\n")
            Path(folder).mkdir(parents=True, exist_ok=True)
            (Path(folder) / "result.txt").write_text(case.name)
            if case.name == "T2" and sys.argv[1] == "slow":
                time.sleep(60)

        plan = with_overrides(load_plan("ci"), duration_s=30.0)
        execute(plan, {str(tmp_path / "camp")!r}, runner=runner)
    """))
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    proc = subprocess.Popen([sys.executable, str(script), "slow"], env=env, start_new_session=True)
    staging = tmp_path / "camp" / "runs" / ".T2.staging" / "result.txt"
    t0 = time.monotonic()
    while not staging.exists() and time.monotonic() - t0 < 60 and proc.poll() is None:
        time.sleep(0.05)
    assert staging.exists(), "the second task never started"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert (tmp_path / "camp" / "runs" / "T1" / TASK_FILE).is_file()
    assert not (tmp_path / "camp" / "runs" / "T2").exists()
    subprocess.run([sys.executable, str(script), "fast"], env=env, check=True, timeout=120)
    assert log.read_text().split() == ["T1", "T2", "T2", "T3", "H", "H-seed2", "H-seed3"]


def test_serial_and_local_cluster_give_the_same_campaign(tmp_path, model_case_folder):
    plan = small_plan()
    a = execute(plan, tmp_path / "serial", runner=model_case_folder)
    b = execute(plan, tmp_path / "dask", runner=model_case_folder, executor="dask", workers=2)
    strip = lambda recs: [{k: v for k, v in r.to_dict().items() if k not in ("wall_time_s", "folder")}  # noqa: E731
                          for r in recs]
    assert strip(a) == strip(b)
    ra, rb = analyse(plan, tmp_path / "serial"), analyse(plan, tmp_path / "dask")
    pd.testing.assert_frame_equal(protocol_frame(ra), protocol_frame(rb))
    assert ra.payload["calibration_constant_ratio"]["xi"] == rb.payload["calibration_constant_ratio"]["xi"]
    # the report: both models side by side, the floor from H's seeds
    assert set(ra.tables) == {"H"} and {"constant_ratio", "flight_spill"} <= set(ra.tables["H"])
    assert not any("not available" in n for n in ra.notes)
    assert any("pipeline, not the physics" in n for n in ra.notes)
    assert ra.payload["noise_floor"]["case"] == "H"
    rows = {r.statistic: r for r in ra.tables["H"]["constant_ratio"]}
    assert rows["arrival50"].floor is not None and rows["arrival50"].floor > 0
    out = write_report(ra, tmp_path / "serial", a)
    doc = json.loads((out / "campaign.json").read_text())
    assert doc["plan"] == "ci" and len(doc["tasks"]) == 6 and doc["package"] == "scraperflow"
    assert set(pd.read_csv(out / "protocol.csv", comment="#")["statistic"]) >= {"plateau", "w1", "ncurve_vertical"}


def test_tasks_go_to_the_scheduler_address_when_given(tmp_path, model_case_folder, monkeypatch):
    import dask.distributed
    from dask.distributed import LocalCluster

    plan = with_overrides(load_plan("ci"), duration_s=30.0)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        def no_local_cluster(*a, **k):
            raise AssertionError("a LocalCluster was started although a scheduler address was given")

        monkeypatch.setattr(dask.distributed, "LocalCluster", no_local_cluster)
        rec = execute(plan, tmp_path, runner=model_case_folder, scheduler=cluster.scheduler_address, executor="dask")
        assert [r.status for r in rec] == ["done"] * 6
    assert all((tmp_path / "runs" / r.name / TASK_FILE).is_file() for r in plan.runs)


def test_analysis_refuses_an_unfinished_campaign(tmp_path):
    with pytest.raises(CampaignError, match="has not finished"):
        analyse(small_plan(), tmp_path)


def test_campaign_cli(tmp_path, monkeypatch, model_case_folder):
    import scraperflow.dem.campaign as camp

    monkeypatch.setattr(camp, "liggghts_runner", model_case_folder)
    plan = tmp_path / "plan.toml"
    text = (camp.BUILTIN_PLANS["ci"]).read_text().replace("duration_s = 40.0", "duration_s = 30.0")
    plan.write_text(text)
    out = tmp_path / "camp"
    r = CliRunner().invoke(main, ["dem", "campaign", str(plan), "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "tasks: 6 run, 0 already finished" in r.output and "protocol, held-out run H" in r.output
    assert "tests the pipeline, not the physics" in r.output and "campaign wall time" in r.output
    r = CliRunner().invoke(main, ["dem", "campaign", str(plan), "--out", str(out)])
    assert r.exit_code == 0 and "tasks: 0 run, 6 already finished (skipped)" in r.output
    r = CliRunner().invoke(main, ["dem", "campaign", "-q", str(plan), "--out", str(out)])
    assert r.exit_code == 0 and r.output == "", r.output  # -q: errors only (tests/cli/test_cli_quiet.py)
    r = CliRunner().invoke(main, ["dem", "campaign", "nonesuch", "--out", str(tmp_path / "x")])
    assert r.exit_code == 2 and "PLAN" in r.output
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "keep.txt").write_text("not ours")
    r = CliRunner().invoke(main, ["dem", "campaign", str(plan), "--out", str(tmp_path / "foreign")])
    assert r.exit_code == 2 and "--out" in r.output


@pytest.mark.dem
@pytest.mark.skipif(shutil.which("liggghts") is None, reason="LIGGGHTS ('liggghts') is not installed")
def test_ci_plan_with_liggghts(tmp_path):
    """The CI plan with the real engine, shortened to 20 s physical per run (pipeline, not physics)."""
    plan = with_overrides(load_plan("ci"), duration_s=20.0)
    t0 = time.perf_counter()
    rec = execute(plan, tmp_path)
    wall = time.perf_counter() - t0
    print(f"\nCI campaign (6 runs x 20 s, r = 0.14 m, 1 process each): {wall:.1f} s")
    assert [r.status for r in rec] == ["done"] * 6
    rep = analyse(plan, tmp_path)
    assert "constant_ratio" in rep.tables["H"]
    assert all(r.statistic for r in rep.tables["H"]["constant_ratio"])
    assert [r.status for r in execute(plan, tmp_path)] == ["skipped"] * 6


def test_fresh_training_plan_is_new_and_spans_the_heldout_set():
    """Issue 22: new seeds and new operating points, loads ≈ 120 to ≥ 500 kg/m, v_j 0.5–1.7 m/s, both ways."""
    fresh, old = load_plan("training-r0.05-fresh"), load_plan("heldout-r0.05")
    assert fresh.tests_physics and {r.role for r in fresh.runs} == {"training"}
    used_seeds = {r.case.seed for r in old.runs} | {r.case.seed for p in ("ci", "size-r0.07", "size-r0.04")
                                                     for r in load_plan(p).runs}
    assert not used_seeds & {r.case.seed for r in fresh.runs}
    assert len({r.case.seed for r in fresh.runs}) == len(fresh.runs)
    point = lambda c: (c.chain_speed_m_per_s, c.haulage_speed_m_per_s, c.direction, c.feed_rate_kg_per_s)  # noqa: E731
    assert not {point(r.case) for r in old.runs} & {point(r.case) for r in fresh.runs}
    loads = [r.case.expected_load_kg_per_m() for r in fresh.runs]
    assert min(loads) <= 150 and max(loads) >= 500
    speeds = [r.case.chain_speed_m_per_s for r in fresh.runs]
    assert min(speeds) <= 0.55 and max(speeds) >= 1.7
    assert {r.case.direction for r in fresh.runs} == {1, -1}
    assert all(r.case.particle_radius_m == 0.05 and r.case.passage_planes_m() for r in fresh.runs)


def test_only_and_training_from_another_campaign(tmp_path, monkeypatch, model_case_folder):
    """--only runs a subset (no analysis); --training-from calibrates on another campaign's training runs."""
    import scraperflow.dem.campaign as camp

    monkeypatch.setattr(camp, "liggghts_runner", model_case_folder)
    plan = tmp_path / "plan.toml"
    plan.write_text((camp.BUILTIN_PLANS["ci"]).read_text().replace("duration_s = 40.0", "duration_s = 30.0"))
    train, held = tmp_path / "train", tmp_path / "held"
    r = CliRunner().invoke(main, ["dem", "campaign", str(plan), "--out", str(train), "--only", "T1,T2,T3"])
    assert r.exit_code == 0, r.output
    assert "tasks: 3 run" in r.output and "analysis skipped" in r.output
    assert sorted(p.name for p in (train / "runs").iterdir()) == ["T1", "T2", "T3"]
    r = CliRunner().invoke(main, ["dem", "campaign", str(plan), "--out", str(held), "--training-from", str(train)])
    assert r.exit_code == 0, r.output
    assert "tasks: 3 run" in r.output  # the held-out run and its two seeds only
    assert sorted(p.name for p in (held / "runs").iterdir()) == ["H", "H-seed2", "H-seed3"]
    doc = json.loads((held / "analysis" / "campaign.json").read_text())
    assert doc["training_folder"] == str(train) and doc["training"] == ["T1", "T2", "T3"]
    frame = pd.read_csv(held / "analysis" / "protocol.csv", comment="#")
    assert set(frame.model) == {"constant_ratio", "flight_spill", "flight_spill_compartment"}
    a = frame[frame.model == "flight_spill"].set_index("statistic").error
    b = frame[frame.model == "flight_spill_compartment"].set_index("statistic").error
    assert (a != b).any()  # the compartment variant is a different model, with the same fitted law
    r = CliRunner().invoke(main, ["dem", "campaign", str(plan), "--out", str(held), "--only", "H,nonesuch"])
    assert r.exit_code == 2 and "nonesuch" in r.output
    r = CliRunner().invoke(main, ["dem", "campaign", str(plan), "--out", str(held), "--training-from",
                                  str(tmp_path)])
    assert r.exit_code == 2 and "--training-from" in r.output
