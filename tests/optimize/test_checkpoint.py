"""Checkpoint and resume of the ARSBX loop: a run killed at any generation and resumed gives a
front byte-identical to the uninterrupted run with the same seed."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from scraperflow.errors import InputError
from scraperflow.optimize.checkpoint import CheckpointError, CheckpointPlan
from scraperflow.optimize.run import optimize_speeds
from scraperflow.scenario import case_study

N, G, SEED = 20, 12, 4


class _Stop(Exception):
    pass


def _run(**kw):
    return optimize_speeds(case_study(), population_size=N, generations=G, seed=SEED, **kw)


@pytest.fixture(scope="module")
def reference():
    return _run()


@pytest.mark.parametrize("kill_at,every", [(1, 1), (5, 2), (7, 3), (11, 4), (12, 5)])
def test_killed_and_resumed_run_equals_the_uninterrupted_one(tmp_path, reference, kill_at, every):
    plan = CheckpointPlan(tmp_path / "run.ckpt.npz", every=every)

    def stop(gen, total):
        if gen == kill_at:
            raise _Stop

    with pytest.raises(_Stop):
        _run(checkpoint=plan, on_generation=stop)
    resumed = _run(checkpoint=plan, resume=plan.path)
    for key in ("x", "f", "cv", "tags", "front_no", "crowding"):
        assert np.array_equal(resumed.population[key], reference.population[key]), key
    assert np.array_equal(resumed.front.x, reference.front.x)
    assert np.array_equal(resumed.hypervolume, reference.hypervolume)
    assert resumed.front.x.tobytes() == reference.front.x.tobytes()


def test_resume_of_a_finished_run_reproduces_it(tmp_path, reference):
    plan = CheckpointPlan(tmp_path / "done.npz", every=100)
    _run(checkpoint=plan)
    again = _run(resume=plan.path)
    assert np.array_equal(again.front.x, reference.front.x)


def test_resume_with_other_settings_is_refused(tmp_path):
    plan = CheckpointPlan(tmp_path / "a.npz", every=2)
    _run(checkpoint=plan)
    with pytest.raises(CheckpointError, match="another run"):
        optimize_speeds(case_study(), population_size=N, generations=G, seed=SEED + 1, resume=plan.path)
    (tmp_path / "junk.npz").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="not a scraperflow checkpoint"):
        _run(resume=tmp_path / "junk.npz")
    with pytest.raises(CheckpointError, match="no checkpoint file"):
        _run(resume=tmp_path / "missing.npz")


def test_stock_nsga2_refuses_checkpoints_by_name(tmp_path):
    with pytest.raises(InputError, match="--checkpoint/--resume"):
        optimize_speeds(case_study(), algorithm="nsga2", population_size=N, generations=G,
                        checkpoint=CheckpointPlan(tmp_path / "x.npz"))


def test_cli_run_killed_by_sigkill_resumes_to_the_same_front(tmp_path):
    """A real process, killed with SIGKILL mid-run, resumed from its last checkpoint."""
    exe = Path(sys.executable).with_name("scraperflow")
    env = {**os.environ, "MPLBACKEND": "Agg"}
    common = ["optimize", "--pop", "40", "--gens", "60", "--seed", "9"]
    ref = subprocess.run([str(exe), *common, "--out", str(tmp_path / "ref")], env=env, capture_output=True, text=True)
    assert ref.returncode == 0, ref.stderr
    ck = tmp_path / "run.npz"
    proc = subprocess.Popen([str(exe), *common, "--checkpoint", str(ck), "--checkpoint-every", "1",
                             "--out", str(tmp_path / "killed")], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    t0 = time.time()
    while not ck.exists() and time.time() - t0 < 60:
        time.sleep(0.05)
    time.sleep(0.3)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert ck.exists()
    res = subprocess.run([str(exe), *common, "--resume", str(ck), "--checkpoint", str(ck), "--out",
                          str(tmp_path / "resumed")], env=env, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    a = (tmp_path / "ref" / "pareto_front.csv").read_bytes()
    b = (tmp_path / "resumed" / "pareto_front.csv").read_bytes()
    assert a == b


# ------------------------------------------------------------------ --resume FILE takes the run's settings
def _cli(*args):
    from click.testing import CliRunner

    from scraperflow.cli import main

    return CliRunner().invoke(main, ["-q", "optimize", *map(str, args)])


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A run with non-default settings and a scenario file, checkpointed, and its outputs."""
    tmp = tmp_path_factory.mktemp("saved")
    sc = tmp / "face.toml"
    sc.write_text('schema_version = 2\n[face]\nlength_m = 300.0\n')
    ck = tmp / "run.npz"
    r = _cli(sc, "--pop", 12, "--gens", 6, "--seed", 3, "--profile", "paper_faithful", "--checkpoint", ck,
             "--checkpoint-every", 2, "--out", tmp / "ref")
    assert r.exit_code == 0, r.output
    return tmp, sc, ck


def test_resume_alone_takes_every_setting_from_the_checkpoint(saved):
    tmp, sc, ck = saved
    r = _cli("--resume", ck, "--out", tmp / "again")
    assert r.exit_code == 0, r.output
    assert (tmp / "again" / "pareto_front.csv").read_bytes() == (tmp / "ref" / "pareto_front.csv").read_bytes()
    import json

    doc = json.loads((tmp / "again" / "optimize_run.json").read_text())
    assert doc["profile"] == "paper_faithful" and doc["scenario_source"] == str(sc)
    assert doc["settings"]["population_size"] == 12 and doc["settings"]["seed"] == 3


def test_resume_with_the_same_settings_typed_again_is_accepted(saved):
    tmp, sc, ck = saved
    r = _cli(sc, "--pop", 12, "--gens", 6, "--seed", 3, "--profile", "paper_faithful", "--resume", ck,
             "--out", tmp / "typed")
    assert r.exit_code == 0, r.output


@pytest.mark.parametrize("args, needle", [
    (["--seed", 4], "--seed 4 here, 3 in the checkpoint"),
    (["--pop", 16], "--pop 16 here, 12 in the checkpoint"),
    (["--gens", 8], "--gens 8 here, 6 in the checkpoint"),
    (["--profile", "physical"], "--profile 'physical' here, 'paper_faithful' in the checkpoint"),
    (["--algorithm", "sbx_only"], "--algorithm 'sbx_only' here, 'arsbx' in the checkpoint"),
])
def test_a_typed_setting_that_differs_is_named_with_both_values(saved, args, needle):
    tmp, sc, ck = saved
    r = _cli("--resume", ck, *args, "--out", tmp / "x")
    assert r.exit_code == 2 and needle in r.output, r.output
    assert len(r.output.strip().splitlines()) == 1


def test_a_scenario_file_that_differs_is_named_by_key(saved):
    tmp, sc, ck = saved
    other = tmp / "other.toml"
    other.write_text('schema_version = 2\n[face]\nlength_m = 320.0\n')
    r = _cli(other, "--resume", ck, "--out", tmp / "y")
    assert r.exit_code == 2 and "face.length_m 320.0 here, 300.0 in the checkpoint" in r.output, r.output


def test_library_refusal_names_the_setting_that_differs(tmp_path):
    plan = CheckpointPlan(tmp_path / "a.npz", every=2)
    _run(checkpoint=plan)
    with pytest.raises(CheckpointError, match=r"optimization.seed 5 here, 4 in the checkpoint"):
        optimize_speeds(case_study(), population_size=N, generations=G, seed=SEED + 1, resume=plan.path)


def test_a_checkpoint_without_its_settings_says_what_to_type(tmp_path):
    """Checkpoints of earlier versions did not record the run: resuming them alone is refused by name."""
    import json

    plan = CheckpointPlan(tmp_path / "a.npz", every=2)
    _run(checkpoint=plan)
    with np.load(plan.path) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays.pop("meta")))
    meta.pop("run"), meta.pop("settings")
    old = tmp_path / "old.npz"
    with open(old, "wb") as fh:
        np.savez(fh, meta=np.array(json.dumps(meta)), **arrays)
    r = _cli("--resume", old, "--out", tmp_path / "o")
    assert r.exit_code == 2 and "did not record the run's settings" in r.output and "--seed" in r.output
    again = _run(resume=old)  # typed again, as before, it still resumes
    assert again.front.x.size
