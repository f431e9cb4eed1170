"""A real Dask cluster: a scheduler and two worker processes on 127.0.0.1 (free ports).

The sweep's rows on the cluster equal the serial run and the LocalCluster run row for row;
a worker killed (SIGKILL) mid-sweep loses no point and duplicates none: the scheduler re-runs
the lost worker's tasks on the survivor, and tasks are pure, so the re-run gives the same rows.
"""

import os
import signal
import socket
import subprocess
import sys
import time

import pandas as pd
import pytest

from scraperflow.scenario import case_study
from scraperflow.sweep.run import evaluate_design, open_client
from scraperflow.sweep.spec import sweep_spec_from_dict

PASS_SPEC = {"parameters": {"face.length_m": {"low": 200.0, "high": 500.0, "levels": 6},
                            "face.inclination_deg": {"low": -20.0, "high": 10.0, "levels": 4},
                            "speeds.chain_speed_m_per_min": {"low": 35.0, "high": 70.0, "levels": 3}},
             "execution": {"batch_size": 7}}
#: 24 small optimisations, one task each: long enough (about 2 s) to kill a worker in the middle.
OPT_SPEC = {"parameters": {"face.length_m": {"low": 200.0, "high": 500.0, "levels": 24}},
            "run": {"kind": "optimize", "population_size": 10, "generations": 12, "seed": 3},
            "outputs": {"keep": ["specific_energy_kwh_per_t", "peak_power_kw"]}}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_workers(address: str, n: int, timeout: float = 60.0) -> None:
    from distributed import Client

    with Client(address, timeout="30s") as client:
        client.wait_for_workers(n, timeout=timeout)


@pytest.fixture(scope="module")
def cluster():
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "DASK_LOGGING__DISTRIBUTED": "error",
           "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False"}  # as open_client sets for its own workers
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port",
                               str(port), "--no-dashboard"], **quiet)]
    workers = []
    try:
        for k in range(2):
            workers.append(subprocess.Popen(
                [sys.executable, "-m", "dask", "worker", address, "--host", "127.0.0.1", "--nthreads", "1",
                 "--no-nanny", "--no-dashboard", "--name", f"w{k}", "--death-timeout", "60"], **quiet))
        procs += workers
        _wait_for_workers(address, 2)
        yield address, workers
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        deadline = time.monotonic() + 5.0  # a graceful close, then SIGKILL: teardown stays short
        for p in procs:
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_cluster_rows_equal_local_cluster_and_serial(cluster, tmp_path):
    address, _ = cluster
    spec = sweep_spec_from_dict(PASS_SPEC)
    serial, _ = evaluate_design(spec, case_study("constant_ratio"), tmp_path / "serial")
    with open_client(address) as client:
        remote, stats = evaluate_design(spec, case_study("constant_ratio"), tmp_path / "remote", client=client)
    assert stats["n_tasks"] == 11
    with open_client(None, n_workers=2) as client:
        local, _ = evaluate_design(spec, case_study("constant_ratio"), tmp_path / "local", client=client)
    assert len(serial) == 72 and (serial.status == "error").sum() == 18  # −20° is beyond arctan(0.35)
    pd.testing.assert_frame_equal(remote, serial)
    pd.testing.assert_frame_equal(local, serial)


def test_robust_sample_on_the_cluster_equals_serial(cluster):
    """The robust problem's Dask evaluator (scattered scenario chunks) gives the serial arrays exactly."""
    import numpy as np

    from scraperflow.optimize.robust import DaskSampleEvaluator, RobustSpec, SerialSampleEvaluator, draw_sample
    from scraperflow.optimize.robust import sample_scenarios

    address, _ = cluster
    spec = RobustSpec.model_validate({"uncertain": {"face.inclination_deg": {"low": -5.0, "high": 10.0},
                                                    "coal.coal_velocity_ratio": {"low": 0.85, "high": 1.0}},
                                      "sample": {"size": 12}})
    scenarios = sample_scenarios(case_study("constant_ratio"), list(spec.uncertain), draw_sample(spec, np.random.default_rng(0)))
    x = np.array([[3.0, 40.0, 40.0], [5.0, 60.0, 45.0], [6.0, 35.0, 35.0]])
    serial = SerialSampleEvaluator(scenarios, "energy_j")(x)
    with open_client(address) as client:
        remote = DaskSampleEvaluator(client, scenarios, "energy_j", n_chunks=2)(x)
    for a, b in zip(serial, remote):
        np.testing.assert_array_equal(a, b)


def test_killed_worker_loses_and_duplicates_no_point(cluster, tmp_path):
    address, workers = cluster
    spec = sweep_spec_from_dict(OPT_SPEC)
    killed_at = []

    def kill_one(done, total):
        if done >= 3 and not killed_at:
            os.kill(workers[0].pid, signal.SIGKILL)
            killed_at.append(done)

    t0 = time.perf_counter()
    with open_client(address) as client:
        frame, stats = evaluate_design(spec, case_study("constant_ratio"), tmp_path / "remote", client=client, on_progress=kill_one)
        survivors = len(client.scheduler_info()["workers"])
    assert killed_at and killed_at[0] < 24, "the worker must die mid-sweep"
    assert workers[0].wait(timeout=10) == -signal.SIGKILL and survivors == 1
    assert len(frame) == 24 and frame.point_id.is_unique and (frame.status == "ok").all()
    serial, _ = evaluate_design(spec, case_study("constant_ratio"), tmp_path / "serial")
    pd.testing.assert_frame_equal(frame, serial)
    assert time.perf_counter() - t0 < 60
