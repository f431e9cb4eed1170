"""Runner: engine discovery, failure reporting and the case folder, with a stand-in engine.

The stand-in ``liggghts`` is a shell script on PATH: it answers ``-h`` and either fails with
a LIGGGHTS-style ERROR line or copies the committed sample outputs into the case folder.
The real engine is exercised by tests/dem/test_dem_ci.py.
"""

import json
import os
import stat
import time
from pathlib import Path

import pytest

from scraperflow.dem.deck import DemCase
from scraperflow.dem.readers import read_case
from scraperflow.dem.runner import INSTALL_HINT, Engine, error_line, find_engine, run_case
from scraperflow.errors import DemError

DATA = Path(__file__).resolve().parents[1] / "data" / "dem"


def _sample_case() -> DemCase:
    return DemCase.from_dict(json.loads((DATA / "sample_case" / "manifest.json").read_text())["case"])


def _fake_engine(tmp_path: Path, body: str) -> Path:
    bindir = tmp_path / "bin"
    bindir.mkdir()
    exe = bindir / "liggghts"
    exe.write_text("#!/bin/sh\nif [ \"$1\" = \"-h\" ]; then echo 'LIGGGHTS (Version fake 0.0)'; exit 0; fi\n" + body)
    exe.chmod(exe.stat().st_mode | stat.S_IEXEC)
    return bindir


def test_missing_engine(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(DemError, match="not found on PATH") as err:
        find_engine()
    assert INSTALL_HINT in str(err.value)


def test_engine_command():
    serial = Engine("/x/liggghts", None, 1, "v")
    assert serial.command() == ["/x/liggghts", "-in", "in.conveyor", "-echo", "none", "-log", "log.liggghts"]
    par = Engine("/x/liggghts", "/nonexistent/mpirun", 2, "v").command()
    assert par[0] == "/nonexistent/mpirun" and par[par.index("-np") + 1] == "2" and par[-6:] == serial.command()[1:]


def test_error_line():
    log = "LIGGGHTS (Version)\nfix m1 ...\nERROR: Illegal fix mesh/surface command (fix_mesh.cpp:123)\nmore\n"
    assert error_line("", log) == "ERROR: Illegal fix mesh/surface command (fix_mesh.cpp:123)"
    assert error_line("ERROR on proc 0: Lost atoms", log) == "ERROR on proc 0: Lost atoms"
    assert error_line("all good") is None


def test_failed_run_reports_the_error_line(monkeypatch, tmp_path):
    bindir = _fake_engine(tmp_path, "echo 'ERROR: Dynamic regions are not supported as insertion region' "
                                    "| tee log.liggghts\nexit 1\n")
    monkeypatch.setenv("PATH", f"{bindir}{os.pathsep}{os.environ['PATH']}")
    folder = tmp_path / "case"
    with pytest.raises(DemError, match="exit code 1.*Dynamic regions are not supported"):
        run_case(_sample_case(), folder, n_procs=1, progress=False)
    man = json.loads((folder / "manifest.json").read_text())
    assert man["status"] == "failed" and "Dynamic regions" in man["error"]
    assert (folder / "in.conveyor").is_file() and (folder / "meshes" / "pan.stl").is_file()
    with pytest.raises(DemError, match="not empty"):
        run_case(_sample_case(), folder, n_procs=1, progress=False)


def test_successful_run_leaves_a_case_folder(monkeypatch, tmp_path):
    src = DATA / "sample_case" / "post"
    bindir = _fake_engine(tmp_path, f"cp {src}/* post/\necho 'SFPROGRESS 8 8 4.0'\necho ok > log.liggghts\nexit 0\n")
    monkeypatch.setenv("PATH", f"{bindir}{os.pathsep}{os.environ['PATH']}")
    folder = tmp_path / "case"
    run = run_case(_sample_case(), folder, n_procs=1, progress=True, scenario={"name": "x"})
    man = json.loads((folder / "manifest.json").read_text())
    assert man["status"] == "completed" and man["package"] == "scraperflow" and man["package_version"]
    assert man["engine"]["version"] == "LIGGGHTS (Version fake 0.0)"
    assert DemCase.from_dict(man["case"]) == _sample_case() and man["scenario"] == {"name": "x"}
    assert man["mass_balance"]["error"] < 1e-9
    assert len(man["deck_sha256"]) == 64
    assert "liggghts -in in.conveyor" in (folder / "run.sh").read_text()
    assert "SFPROGRESS" in (folder / "screen.txt").read_text()
    assert run.mass_balance().inserted_kg == pytest.approx(218.802)
    assert read_case(folder).case == _sample_case()
    run_case(_sample_case(), folder, n_procs=1, progress=False, overwrite=True)  # re-run in place


def test_time_limit_holds_for_a_silent_engine(monkeypatch, tmp_path):
    bindir = _fake_engine(tmp_path, "sleep 30\nexit 0\n")
    monkeypatch.setenv("PATH", f"{bindir}{os.pathsep}{os.environ['PATH']}")
    t0 = time.monotonic()
    with pytest.raises(DemError, match="time limit of 2 s"):
        run_case(_sample_case(), tmp_path / "case", n_procs=1, progress=False, timeout_s=2.0)
    assert time.monotonic() - t0 < 15.0
