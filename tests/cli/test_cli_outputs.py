"""Output locations that cannot work: every command exits 2, names --out (or FILE) and the
reason in one line, and writes nothing — before any computation.

Also the one output convention: ``./scraperflow-out/<command>/`` by default.
"""

import os
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from scraperflow import io
from scraperflow.cli import main

DATA = Path(__file__).resolve().parents[1] / "data" / "dem"


@pytest.fixture()
def case_dir(tmp_path):
    dest = tmp_path / "inputs" / "sample_case"
    shutil.copytree(DATA / "sample_case", dest)
    return dest


def _argv(command: str, case: Path, out: str) -> list[str]:
    """The command line of ``command`` with its output location ``out``."""
    return {
        "simulate": ["simulate", "--out", out],
        "optimize": ["optimize", "--pop", "4", "--gens", "1", "--out", out],
        "rsm": ["rsm", "--out", out],
        "dem run": ["dem", "run", "--duration", "4", "--out", out],
        "dem read": ["dem", "read", str(case), "--out", out],
        "validate": ["validate", str(case), "--whole-run", "--out", out],
        "scenario export": ["scenario", "export", out],
    }[command]


COMMANDS = ["simulate", "optimize", "rsm", "dem run", "dem read", "validate", "scenario export"]


def _name(command: str) -> tuple[str, str]:
    return ("FILE", "[file]") if command == "scenario export" else ("--out", "[folder]")


def _listing(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def _one_error_line(output: str) -> str:
    lines = [ln for ln in output.splitlines() if ln.strip()]
    assert len(lines) == 1, output
    assert lines[0].startswith("error: ") and "Traceback" not in output
    return lines[0]


def _assert_refused(tmp_path, command, out, reason, monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = _listing(tmp_path)
    r = CliRunner().invoke(main, _argv(command, tmp_path / "inputs" / "sample_case", str(out)))
    assert r.exit_code == 2, r.output
    line = _one_error_line(r.output)
    name, kind = _name(command)
    assert f"{name} {kind}:" in line and reason in line, line
    assert _listing(tmp_path) == before  # nothing written: no output, no staging, no default folder


@pytest.mark.parametrize("command", COMMANDS)
def test_out_under_proc(tmp_path, case_dir, monkeypatch, command):
    _assert_refused(tmp_path, command, "/proc/scraperflow-test/x", "lies in /proc, a virtual filesystem", monkeypatch)
    assert not Path("/proc/scraperflow-test").exists()


@pytest.mark.parametrize("command", COMMANDS)
def test_out_below_an_existing_file(tmp_path, case_dir, monkeypatch, command):
    (tmp_path / "afile").write_text("x")
    _assert_refused(tmp_path, command, tmp_path / "afile" / "sub" / "x", "which is a file, not a folder", monkeypatch)


@pytest.mark.parametrize("command", [c for c in COMMANDS if c != "scenario export"])
def test_out_naming_an_existing_file(tmp_path, case_dir, monkeypatch, command):
    (tmp_path / "afile").write_text("keep me")
    _assert_refused(tmp_path, command, tmp_path / "afile", "is an existing file, not a folder", monkeypatch)
    assert (tmp_path / "afile").read_text() == "keep me"


def test_export_file_naming_an_existing_folder(tmp_path, case_dir, monkeypatch):
    (tmp_path / "adir").mkdir()
    _assert_refused(tmp_path, "scenario export", tmp_path / "adir", "is an existing folder, not a file", monkeypatch)


@pytest.mark.parametrize("command", COMMANDS)
def test_out_in_an_unwritable_folder(tmp_path, case_dir, monkeypatch, command):
    ro = tmp_path / "readonly"
    ro.mkdir()
    real = io._writable
    monkeypatch.setattr(io, "_writable", lambda p: False if Path(p) == ro else real(p))  # root ignores modes
    _assert_refused(tmp_path, command, ro / "x", f"the folder {ro} is not writable", monkeypatch)


@pytest.mark.parametrize("command", [c for c in COMMANDS if c != "scenario export"])
def test_out_is_a_folder_scraperflow_did_not_write(tmp_path, case_dir, monkeypatch, command):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    _assert_refused(tmp_path, command, mine, "is not a scraperflow output folder", monkeypatch)
    assert (mine / "thesis.tex").read_text() == "precious"


@pytest.mark.parametrize("command", [c for c in COMMANDS if c != "scenario export"])
def test_out_is_the_current_folder(tmp_path, case_dir, monkeypatch, command):
    (tmp_path / io.LOG_FILE).write_text("# an earlier run\n")  # even a scraperflow folder: it holds the cwd
    _assert_refused(tmp_path, command, ".", "is the current folder or holds it", monkeypatch)


@pytest.mark.parametrize("command", ["dem read", "validate"])
def test_out_holding_the_input_case(tmp_path, case_dir, monkeypatch, command):
    (tmp_path / "inputs" / io.LOG_FILE).write_text("# looks like an output folder\n")
    _assert_refused(tmp_path, command, tmp_path / "inputs", "holds the input", monkeypatch)


def test_rsm_out_holding_the_runs_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "res"
    out.mkdir()
    (out / io.LOG_FILE).write_text("# earlier\n")
    (out / "runs.csv").write_text("haulage_speed_m_per_min,chain_speed_m_per_min,drum_speed_r_per_min,energy_j\n")
    r = CliRunner().invoke(main, ["rsm", "--runs", str(out / "runs.csv"), "--out", str(out)])
    assert r.exit_code == 2 and "--out [folder]:" in r.output and "holds the input" in r.output
    assert sorted(p.name for p in out.iterdir()) == ["runs.csv", io.LOG_FILE]


NOBODY = 65534
CHILD_TIMEOUT_S = 60.0


def _invoke_as(uid: int, gid: int, cwd: Path, argv: list[str]) -> dict:
    """Run ``scraperflow argv`` in a child forked from this (already imported) process, as uid:gid.

    The child drops root with setgroups/setgid/setuid and runs the CLI in-process through
    CliRunner, so it reads no file of the checkout: the test passes in a checkout only its owner
    can read (a 0700 home or temporary folder), where a subprocess run as 'nobody' could not even
    import scraperflow. Its exit code and output come back through a pipe as JSON.
    """
    import json
    import traceback

    rfd, wfd = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: never returns into pytest
        os.close(rfd)
        try:
            os.chdir(cwd)
            os.setgroups([])
            os.setgid(gid)
            os.setuid(uid)
            os.environ["HOME"] = str(cwd)
            r = CliRunner().invoke(main, argv)
            out = {"uid": os.geteuid(), "exit_code": r.exit_code, "stdout": r.stdout, "stderr": r.stderr,
                   "exception": None if r.exception is None or isinstance(r.exception, SystemExit)
                   else "".join(traceback.format_exception(r.exception))}
        except BaseException:  # noqa: BLE001 - reported to the parent
            out = {"uid": os.geteuid(), "exit_code": None, "stdout": "", "stderr": "",
                   "exception": traceback.format_exc()}
        with os.fdopen(wfd, "w") as f:
            f.write(json.dumps(out))
        os._exit(0)
    os.close(wfd)
    import select
    import signal
    import time

    deadline, chunks = time.monotonic() + CHILD_TIMEOUT_S, []
    with os.fdopen(rfd, "rb") as f:
        while True:  # a child that hangs (a lock held by another thread at fork time) fails the test
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([f], [], [], left)[0]:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                pytest.fail(f"the child run as uid {uid} did not finish within {CHILD_TIMEOUT_S:g} s")
            chunk = os.read(f.fileno(), 65536)
            if not chunk:
                break
            chunks.append(chunk)
    os.waitpid(pid, 0)
    return json.loads(b"".join(chunks).decode())


def _traversable_temp_folder() -> str:
    """A temporary folder whose every ancestor 'others' may traverse ($TMPDIR may be a 0700 one)."""
    import stat
    import tempfile

    for cand in (tempfile.gettempdir(), "/tmp", "/var/tmp", "/dev/shm"):
        p = Path(cand).resolve()
        if p.is_dir() and all(q.stat().st_mode & stat.S_IXOTH for q in (p, *p.parents)):
            return str(p)
    pytest.fail("no temporary folder that 'nobody' can traverse: set TMPDIR to one")


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0,
                    reason="drops root to 'nobody': needs root")
def test_really_unwritable_folder_as_an_unprivileged_user():
    """The modes, not a stand-in: run as 'nobody' (from root) against a 0555 folder."""
    import tempfile

    parent = _traversable_temp_folder()
    base = Path(tempfile.mkdtemp(prefix="sf-ro-", dir=parent))
    try:
        base.chmod(0o711)  # 'nobody' may traverse it, not list it
        ro = base / "ro"
        ro.mkdir(mode=0o555)
        ro.chmod(0o555)
        # import here what the command imports lazily, so the child need not read the checkout
        warm = CliRunner().invoke(main, ["scenario", "export", str(base / "warm.toml")])
        assert warm.exit_code == 0, warm.output
        (base / "warm.toml").unlink()
        r = _invoke_as(NOBODY, NOBODY, base, ["scenario", "export", str(ro / "x.toml")])
        assert r["exception"] is None, r["exception"]
        assert r["uid"] == NOBODY
        assert r["exit_code"] == 2, r
        err = r["stderr"].strip()
        assert err.count("\n") == 0 and "FILE [file]:" in err and "is not writable" in err, err
        assert list(ro.iterdir()) == []
    finally:
        shutil.rmtree(base, ignore_errors=True)


# --------------------------------------------------------------------------------------------
# one convention for the default output folder
# --------------------------------------------------------------------------------------------
def test_validate_default_output_is_scraperflow_out_validate(tmp_path, case_dir, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = CliRunner().invoke(main, ["validate", str(case_dir), "--whole-run", "--no-figures"])
    assert r.exit_code == 0, r.output
    out = tmp_path / "scraperflow-out" / "validate"
    assert (out / "table4.csv").is_file() and (out / io.LOG_FILE).is_file()
    assert not (tmp_path / "validation").exists()


def test_dem_read_default_output_is_per_case(tmp_path, case_dir, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = CliRunner().invoke(main, ["dem", "read", str(case_dir)])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "scraperflow-out" / "dem-read" / "sample_case" / "profiles.csv").is_file()
    assert not (case_dir / "analysis").exists()  # the case folder is input only
