"""Bad scenario values through the newer commands (issue 20): cycle, optimize --cycle, optimize --robust,
calibrate, sweep and scenario show each exit 2 with one line naming the dotted field and its unit, no
traceback, no "internal error", and nothing written.

The cases are those of test_cli_bad_scenario_values.py (every numeric key of the schema, out of range,
non-finite or text), spread over the commands so that each command meets every kind of bad value and
every section: case k goes to command k mod 6.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from scraperflow.cli import main

from .test_cli_bad_scenario_values import CASES

ROOT = Path(__file__).resolve().parents[2]
LOG = ROOT / "examples" / "logs" / "shuttle_2passes.csv"
SWEEP = ROOT / "examples" / "sweep.toml"
ROBUST = ROOT / "examples" / "robust.toml"
COMMANDS = ("cycle", "optimize-cycle", "optimize-robust", "calibrate", "sweep", "scenario-show")


def _spec_with_base(example: Path, scenario: Path, dest: Path) -> Path:
    """The example spec with ``base_scenario`` set to the bad scenario file."""
    lines = example.read_text(encoding="utf-8").splitlines()
    out = []
    for line in lines:
        if line.lstrip().startswith("# base_scenario") or line.startswith("base_scenario"):
            continue
        out.append(line)
        if line.startswith("name ="):
            out.append(f'base_scenario = "{scenario.as_posix()}"')
    dest.write_text("\n".join(out) + "\n", encoding="utf-8")
    return dest


def _argv(command: str, scenario: Path, tmp: Path, out: Path) -> list[str]:
    if command == "cycle":
        return ["cycle", str(scenario), "--out", str(out)]
    if command == "optimize-cycle":
        return ["optimize", str(scenario), "--cycle", "bidirectional", "--out", str(out)]
    if command == "optimize-robust":
        return ["optimize", "--robust", str(_spec_with_base(ROBUST, scenario, tmp / "robust.toml")), "--out", str(out)]
    if command == "calibrate":
        return ["calibrate", str(LOG), str(scenario), "--out", str(out)]
    if command == "sweep":
        return ["sweep", str(_spec_with_base(SWEEP, scenario, tmp / "sweep.toml")), "--serial", "--out", str(out)]
    return ["scenario", "show", str(scenario)]


ROUTED = [(COMMANDS[k % len(COMMANDS)], *case) for k, case in enumerate(CASES)]


def test_there_are_enough_cases_for_every_newer_command():
    assert len(ROUTED) >= 150
    for cmd in COMMANDS:
        kinds = {kind for c, *_, kind in ROUTED if c == cmd}
        assert len([r for r in ROUTED if r[0] == cmd]) >= 25, cmd
        assert kinds >= {"nan", "text"} and ({"above", "below"} & kinds), (cmd, kinds)


@pytest.mark.parametrize("command,section,key,value,kind", ROUTED,
                         ids=[f"{r[0]}-{r[1]}.{r[2]}-{r[4]}" for r in ROUTED])
def test_bad_value_in_a_newer_command_exits_2_naming_field_and_unit(tmp_path, command, section, key, value, kind):
    text = value if isinstance(value, str) else repr(value)
    f = tmp_path / "bad.toml"
    f.write_text(f"schema_version = 2\n[{section}]\n{key} = {text}\n", encoding="utf-8")
    out = tmp_path / "out"
    res = CliRunner().invoke(main, _argv(command, f, tmp_path, out))
    assert res.exit_code == 2, (res.output, res.exception)
    lines = [ln for ln in res.output.strip().splitlines() if ln.strip()]
    assert lines, res.output
    msg = lines[0]
    assert f"{section}.{key}" in msg, msg
    assert "[" in msg and "]" in msg, msg  # the unit, in brackets
    assert "Traceback" not in res.output and "internal error" not in res.output.lower()
    assert not out.exists() or not any(out.iterdir())
