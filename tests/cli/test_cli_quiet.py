"""``-q``/``--quiet`` on every command (issue 20): accepted on the group and on the command, and
the run prints nothing at all (errors only), while it still writes its outputs.

A new command without a case here fails :func:`test_every_command_has_a_quiet_case`.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from scraperflow.cli import main

DATA = Path(__file__).resolve().parents[1] / "data"
FACE = "[face]\nlength_m = 160.0\nsnake_length_m = 30.0\n[numerics]\ngrid_dx_m = 0.45\n"
SHORT_CYCLE = "schema_version = 2\n[face]\nlength_m = 120.0\nsnake_length_m = 20.0\n"
SWEEP = ('name = "q"\n[parameters."face.length_m"]\nlow = 200.0\nhigh = 300.0\nlevels = 3\n'
         '[outputs]\nkeep = ["specific_energy_kwh_per_t", "g_cap"]\n')
ROBUST = ('name = "q"\n[uncertain."face.inclination_deg"]\ndistribution = "normal"\nmean = 6.0\nsd = 3.0\n'
          'low = -5.0\nhigh = 15.0\n[sample]\nsize = 8\nseed = 2\n[objective]\nstatistic = "quantile"\nq = 0.9\n'
          'response = "specific_energy_kwh_per_t"\n[optimizer]\npopulation_size = 8\ngenerations = 2\n')

#: command -> (its argv with {tmp}, {case}, {log}, {run} placeholders, the file or folder it writes)
CASES = {
    "scenario export": (["scenario", "export", "{tmp}/x.toml"], "x.toml"),
    "simulate": (["simulate", "{tmp}/face.toml", "--out", "{tmp}/o"], "o/summary.json"),
    "cycle": (["cycle", "{tmp}/cycle.toml", "--out", "{tmp}/o"], "o/summary.json"),
    "optimize": (["optimize", "--pop", "4", "--gens", "1", "--out", "{tmp}/o"], "o"),
    "optimize --cycle": (["optimize", "{tmp}/cr.toml", "--cycle", "bidirectional", "--pop", "8", "--gens", "1",
                          "--out", "{tmp}/o"], "o"),
    "optimize --robust": (["optimize", "--robust", "{tmp}/robust.toml", "--out", "{tmp}/o"], "o/robust_run.json"),
    "rsm": (["rsm", "--out", "{tmp}/o"], "o"),
    "dem read": (["dem", "read", "{case}", "--out", "{tmp}/o"], "o"),
    "validate": (["validate", "{case}", "--whole-run", "--no-figures", "--out", "{tmp}/o"], "o/table4.csv"),
    "report": (["report", "{run}", "--out", "{tmp}/r.html"], "r.html"),
    "report --reproduce": (["report", "--reproduce", "--out", "{tmp}/r.html", "--markdown", "{tmp}/r.md"], "r.md"),
    "calibrate --synthesize": (["calibrate", "--synthesize", "{tmp}/syn.csv", "{tmp}/face.toml"], "syn.csv"),
    "calibrate": (["calibrate", "{log}", "{tmp}/face.toml", "--bootstrap", "50", "--no-figures", "--out",
                   "{tmp}/o"], "o/calibration.json"),
    "sweep": (["sweep", "{tmp}/sweep.toml", "--serial", "--no-figures", "--out", "{tmp}/o"], "o/results.parquet"),
}
#: commands whose quiet run is tested elsewhere, and why
ELSEWHERE = {
    "dem run": "needs LIGGGHTS: test_dem_run_is_quiet below (skipped without it)",
    "dem campaign": "needs the model stand-in of tests/dem/conftest.py: tests/dem/test_dem_campaign.py::test_campaign_cli",
    "scenario show": "prints the scenario as its product: test_scenario_show_prints_only_the_scenario",
    "serve": "a server: its -q runs (--make-cert, and serving until SIGTERM) in tests/live/test_cli_live.py",
    "replay": "needs a running server: its -q run in tests/live/test_cli_live.py::test_serve_replay_sigterm",
}


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("q-inputs")
    (d / "face.toml").write_text(FACE)
    (d / "cycle.toml").write_text(SHORT_CYCLE)
    (d / "cr.toml").write_text('[coal]\ntransport_model = "constant_ratio"\n')
    (d / "sweep.toml").write_text(SWEEP)
    (d / "robust.toml").write_text(ROBUST)
    shutil.copytree(DATA / "dem" / "sample_case", d / "case")
    r = CliRunner().invoke(main, ["calibrate", "--synthesize", str(d / "log.csv"), str(d / "face.toml")])
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(main, ["validate", str(d / "case"), "--whole-run", "--no-figures", "--out", str(d / "run")])
    assert r.exit_code == 0, r.output  # a run folder for the report
    return d


def _leaf_commands(cmd: click.Command, path=()):
    if isinstance(cmd, click.Group):
        for name, sub in cmd.commands.items():
            yield from _leaf_commands(sub, (*path, name))
    else:
        yield " ".join(path), cmd


def test_every_command_has_a_quiet_case():
    names = {name.split(" --")[0] for name in CASES}
    for name, cmd in _leaf_commands(main):
        assert {"quiet", "verbose"} <= {p.name for p in cmd.params}, f"{name} lacks -q/-v"
        assert name in names or name in ELSEWHERE, f"{name}: add a -q case to tests/cli/test_cli_quiet.py"


@pytest.mark.parametrize("where", ["command", "group"])
@pytest.mark.parametrize("name", list(CASES))
def test_quiet_prints_nothing_and_still_writes(name, where, inputs, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv, written = CASES[name]
    argv = [a.format(tmp=tmp_path, case=inputs / "case", log=inputs / "log.csv", run=inputs / "run") for a in argv]
    for f in ("face.toml", "cycle.toml", "cr.toml", "sweep.toml", "robust.toml"):
        shutil.copy(inputs / f, tmp_path / f)
    if where == "command":  # after the command's name (and its subcommand's), before the arguments
        depth = 2 if argv[0] in ("scenario", "dem") else 1
        argv = [*argv[:depth], "-q", *argv[depth:]]
    else:
        argv = ["-q", *argv]
    r = CliRunner().invoke(main, argv)
    assert r.exit_code == 0, r.output
    assert r.output == "", f"{name} -q printed {len(r.output.splitlines())} line(s):\n{r.output}"
    assert (tmp_path / written).exists()


def test_quiet_is_accepted_after_the_arguments_too(inputs, tmp_path):
    r = CliRunner().invoke(main, ["sweep", str(inputs / "sweep.toml"), "--serial", "--no-figures",
                                  "--out", str(tmp_path / "o"), "-q"])
    assert r.exit_code == 0 and r.output == ""


def test_without_quiet_the_same_commands_talk(inputs, tmp_path):
    """The check above can fail: without -q these commands print their summaries."""
    for argv in (["sweep", str(inputs / "sweep.toml"), "--serial", "--no-figures", "--out", str(tmp_path / "s")],
                 ["report", str(inputs / "run"), "--out", str(tmp_path / "r.html")]):
        r = CliRunner().invoke(main, argv)
        assert r.exit_code == 0 and r.output.count("\n") >= 1, r.output


def test_scenario_show_prints_only_the_scenario():
    plain = CliRunner().invoke(main, ["scenario", "show"])
    quiet = CliRunner().invoke(main, ["scenario", "show", "-q"])
    assert quiet.exit_code == 0 and quiet.output == plain.output and "\nschema_version = " in quiet.output


def test_quiet_keeps_the_one_line_error():
    r = CliRunner().invoke(main, ["sweep", "-q", "no-such-spec.toml", "--serial"])
    assert r.exit_code == 2 and r.output.startswith("error: ") and r.output.count("\n") == 1, r.output


@pytest.mark.dem
@pytest.mark.skipif(shutil.which("liggghts") is None, reason="needs the LIGGGHTS DEM engine")
def test_dem_run_is_quiet(tmp_path):
    out = tmp_path / "c"
    r = CliRunner().invoke(main, ["dem", "run", "-q", "--duration", "4", "--length", "10", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert r.output == "" and out.is_dir()


def test_command_modules_print_only_through_the_ui_module():
    """The class of the bug: a command that made its own rich Console or echoed on stdout ignored -q."""
    import re

    src = Path(__file__).resolve().parents[2] / "src" / "scraperflow" / "cli"
    for path in sorted(src.glob("*.py")):
        if path.name == "_ui.py":
            continue
        text = path.read_text(encoding="utf-8")
        assert not re.search(r"(?<![\w.])Console\(", text), f"{path.name}: use _ui.console(), which honours -q"
        for m in re.finditer(r"click\.echo\((.*)", text):
            line = m.group(1)
            # errors; a command's product (scenario show's TOML, serve --hash-password's hash), marked so
            ok = "err=True" in line or "error" in line or "scenario_to_toml" in line or "# product" in line
            assert ok, f"{path.name}: click.echo({line} — use _ui.echo() (or _ui.info() for a note)"
