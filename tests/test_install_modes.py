"""Reproducible installs (issue 20): the lock of tested versions, the floors, and the three
install modes of scripts/test.sh (locked by default, --latest, --min-deps).

scripts/test.sh is run for real on a copy of itself, with stand-ins on PATH for liggghts and
chromium (so nothing is installed) and a stand-in Python whose venv's python logs its arguments
instead of running pip or pytest.
"""

import os
import re
import shutil
import subprocess
import tomllib
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def _requirements() -> list[Requirement]:
    proj = PYPROJECT["project"]
    return [Requirement(r) for r in [*proj["dependencies"], *proj["optional-dependencies"]["test"]]]


def _pins(name: str) -> dict[str, Version]:
    out = {}
    for line in (ROOT / "constraints" / name).read_text(encoding="utf-8").splitlines():
        line = line.split("#")[0].strip()
        if line:
            pkg, _, ver = line.partition("==")
            assert ver, f"constraints/{name}: {line!r} is not a pin"
            out[canonicalize_name(pkg)] = Version(ver.split(";")[0].strip())
    return out


def test_the_lock_pins_every_direct_dependency_within_pyproject():
    pins = _pins("locked.txt")
    for req in _requirements():
        name = canonicalize_name(req.name)
        assert name in pins, f"constraints/locked.txt does not pin {req.name}: regenerate it"
        assert req.specifier.contains(pins[name], prereleases=True), f"{req.name} {pins[name]} not in {req}"
    for extra_of in ("distributed", "llvmlite"):  # dask[distributed]; numba's compiler
        assert extra_of in pins


def test_the_lock_names_the_command_that_makes_it():
    head = (ROOT / "constraints" / "locked.txt").read_text(encoding="utf-8").split("\n", 12)[:12]
    assert any("uv pip compile pyproject.toml --extra test" in ln for ln in head)


def test_the_minimum_pins_are_the_floors_of_pyproject():
    pins = _pins("minimum.txt")
    for req in _requirements():
        floors = [Version(s.version) for s in req.specifier if s.operator == ">="]
        assert floors, f"{req} has no floor"
        assert pins.get(canonicalize_name(req.name)) == floors[0], f"constraints/minimum.txt: {req.name}"


@pytest.fixture()
def fake_repo(tmp_path):
    """A copy of scripts/test.sh and constraints/, with stand-ins for every program it runs."""
    repo = tmp_path / "repo"
    (repo / "scripts").mkdir(parents=True)
    shutil.copy2(ROOT / "scripts" / "test.sh", repo / "scripts" / "test.sh")
    shutil.copytree(ROOT / "constraints", repo / "constraints")
    bin_ = tmp_path / "bin"
    bin_.mkdir()
    log = tmp_path / "calls.log"
    for tool in ("liggghts", "chromium"):
        (bin_ / tool).write_text("#!/bin/sh\nexit 0\n")
    venv_python = f'#!/bin/sh\necho "$0 $*" >> {log}\n'
    (bin_ / "python3").write_text(  # "python3 -m venv DIR" makes DIR/bin/python, a logger
        "#!/bin/sh\n"
        '[ "$1" = "-m" ] && [ "$2" = "venv" ] || exit 3\n'
        f'mkdir -p "$3/bin" && cat > "$3/bin/python" <<\'EOF\'\n{venv_python}EOF\n'
        'chmod +x "$3/bin/python"\n')
    for f in bin_.iterdir():
        f.chmod(0o755)
    env = {k: v for k, v in os.environ.items() if not k.startswith("SCRAPERFLOW_")}
    env.update(PATH=f"{bin_}:{os.environ['PATH']}", PYTHON=str(bin_ / "python3"))
    return repo, env, log


def _run(fake_repo, *args, **env):
    repo, base_env, log = fake_repo
    r = subprocess.run(["bash", str(repo / "scripts" / "test.sh"), *args], capture_output=True, text=True,
                       env={**base_env, **env}, timeout=60)
    calls = [c.removeprefix(f"{repo}/") for c in (log.read_text().splitlines() if log.exists() else [])]
    installs = [c for c in calls if " -m pip install " in c and "--upgrade pip" not in c]
    tests = [c for c in calls if " -m pytest " in c]
    return r, installs, tests


@pytest.mark.parametrize("args, env, venv, pip_args", [
    ((), {}, ".venv", "-q -c constraints/locked.txt -e .[test]"),
    (("--latest",), {}, ".venv-latest", "-q --upgrade --upgrade-strategy eager -e .[test]"),
    ((), {"SCRAPERFLOW_LATEST": "1"}, ".venv-latest", "-q --upgrade --upgrade-strategy eager -e .[test]"),
    (("--min-deps",), {}, ".venv-min", "-q -c constraints/minimum.txt -e .[test]"),
    ((), {"SCRAPERFLOW_MIN_DEPS": "1"}, ".venv-min", "-q -c constraints/minimum.txt -e .[test]"),
])
def test_test_sh_installs_the_versions_of_its_mode(fake_repo, args, env, venv, pip_args):
    r, installs, tests = _run(fake_repo, *args, "-k", "x", **env)
    assert r.returncode == 0, r.stderr
    assert (fake_repo[0] / venv / "bin" / "python").is_file()
    assert installs == [f"{venv}/bin/python -m pip install {pip_args}"], installs
    assert tests == [f"{venv}/bin/python -m pytest -q -k x"]  # the mode's argument is not pytest's


def test_test_sh_without_a_lock_installs_unconstrained(fake_repo):
    (fake_repo[0] / "constraints" / "locked.txt").unlink()
    r, installs, _ = _run(fake_repo)
    assert r.returncode == 0, r.stderr
    assert installs and re.search(r"pip install -q -e \.\[test\]$", installs[0]), installs


def test_test_sh_refuses_two_modes(fake_repo):
    r, installs, tests = _run(fake_repo, "--latest", SCRAPERFLOW_MIN_DEPS="1")
    assert r.returncode == 2 and "--min-deps" in r.stderr and "--latest" in r.stderr
    assert installs == tests == []
