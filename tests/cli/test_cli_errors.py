"""No traceback reaches a user: internal errors, usage errors, simulate's figure options and the
unstable FTFS scheme."""

import json
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from scraperflow.cli import main

SMALL = "[face]\nlength_m = 100.0\n[numerics]\noutput_interval_s = 20.0\n"


@pytest.fixture()
def small(tmp_path):
    p = tmp_path / "small.toml"
    p.write_text(SMALL)
    return p


def _lines(output: str) -> list[str]:
    return [ln for ln in output.splitlines() if ln.strip()]


# --------------------------------------------------------------------------------------------
# the last line of defence
# --------------------------------------------------------------------------------------------
def _boom(*args, **kwargs):
    raise ZeroDivisionError("the model divided by zero")


@pytest.mark.parametrize("verbose", [False, True])
def test_internal_error_is_one_line_exit_1_and_writes_nothing(tmp_path, monkeypatch, verbose):
    import scraperflow.model

    monkeypatch.setattr(scraperflow.model, "run_pass", _boom)
    out = tmp_path / "out"
    argv = (["--verbose"] if verbose else []) + ["simulate", "--out", str(out)]
    r = CliRunner().invoke(main, argv)
    assert r.exit_code == 1
    last = _lines(r.output)[-1]
    assert last.startswith("internal error: ZeroDivisionError: the model divided by zero — this is a bug; "
                           "please report it with the command line")
    assert ("Traceback (most recent call last)" in r.output) is verbose
    if not verbose:
        assert len(_lines(r.output)) == 1
    crash = Path(re.search(r"traceback in (\S+)", last).group(1))
    try:
        text = crash.read_text()
        assert "ZeroDivisionError" in text and "simulate --out" in text and text.startswith("# scraperflow ")
    finally:
        crash.unlink()
    assert not out.exists() and list(tmp_path.iterdir()) == []


def _wrapped_sigterm(*args, **kwargs):
    import signal

    from scraperflow.interrupts import Interrupted

    try:
        raise Interrupted(signal.SIGTERM)
    except Interrupted as err:  # as a library does when the signal lands in code it wraps
        raise RuntimeError("Error calling __set_name__ on 'cached_property' instance") from err


def test_a_signal_wrapped_in_a_library_error_is_an_interruption_not_a_crash(tmp_path, monkeypatch):
    import scraperflow.model

    monkeypatch.setattr(scraperflow.model, "run_pass", _wrapped_sigterm)
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["simulate", "--out", str(out)])
    assert r.exit_code == 143, r.output
    assert _lines(r.output)[-1] == ("error: interrupted by SIGTERM: the staged outputs were removed and nothing "
                                    "was published")
    assert "internal error" not in r.output and not out.exists()


def test_verbose_on_the_command_too(tmp_path, monkeypatch):
    import scraperflow.model

    monkeypatch.setattr(scraperflow.model, "run_pass", _boom)
    r = CliRunner().invoke(main, ["simulate", "--verbose", "--out", str(tmp_path / "o")])
    assert r.exit_code == 1 and "Traceback (most recent call last)" in r.output
    Path(re.search(r"traceback in (\S+)", r.output).group(1)).unlink()


@pytest.mark.parametrize("argv,text", [
    (["simulate", "--no-such-option"], "No such option"),
    (["simulate", "--profile", "nonsense"], "--profile"),
    (["dem", "read"], "Missing argument 'CASE_DIR'"),
    (["validate"], "Missing argument"),
    (["optimize", "--pop", "ten"], "--pop"),
    (["scenario", "export"], "Missing argument 'FILE'"),
    (["nosuchcommand"], "No such command"),
])
def test_usage_errors_are_one_line_exit_2(tmp_path, monkeypatch, argv, text):
    monkeypatch.chdir(tmp_path)
    r = CliRunner().invoke(main, argv)
    assert r.exit_code == 2, r.output
    lines = _lines(r.output)
    assert len(lines) == 1 and lines[0].startswith("error: ") and text in lines[0], r.output
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------------------------
# simulate's figure options
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("option,unit,value,text", [
    ("--profile-time", "s", "1e9", "must lie within the pass [0, 3400] s"),
    ("--profile-time", "s", "3401", "must lie within the pass [0, 3400] s"),
    ("--profile-time", "s", "1e300", "must lie within the pass"),
    ("--profile-time", "s", "nan", "finite"),
    ("--profile-time", "s", "inf", "finite"),
    ("--profile-time", "s", "-1", ">= 0 s"),
    ("--position", "m", "341", "within the face [0, 340] m"),
    ("--position", "m", "1e300", "within the face"),
    ("--position", "m", "nan", "finite"),
    ("--position", "m", "-inf", "finite"),
    ("--position", "m", "-0.5", ">= 0 m"),
])
def test_simulate_figure_options(tmp_path, monkeypatch, option, unit, value, text):
    import scraperflow.model

    monkeypatch.setattr(scraperflow.model, "run_pass", _boom)  # refused before the pass is computed
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["simulate", option, value, "--out", str(out)])
    assert r.exit_code == 2, r.output
    lines = _lines(r.output)
    assert len(lines) == 1 and f"{option} [{unit}]:" in lines[0] and text in lines[0], r.output
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("option,field", [
    ("--haulage-speed", "speeds.haulage_speed_m_per_min [m/min]"),
    ("--chain-speed", "speeds.chain_speed_m_per_min [m/min]"),
    ("--drum-speed", "speeds.drum_speed_r_per_min [r/min]"),
])
@pytest.mark.parametrize("value", ["nan", "-1", "1e300"])
def test_simulate_speed_errors_name_the_option_and_the_field(tmp_path, option, field, value):
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["simulate", option, value, "--out", str(out)])
    assert r.exit_code == 2
    assert r.output.startswith(f"error: {option}: {field}"), r.output
    assert not out.exists()


def test_paper_ftfs_still_writes_its_outputs(tmp_path):
    scen = tmp_path / "ftfs.toml"
    # the paper's scheme exists for the constant-ratio flux only: refused by name with the default flight spill
    scen.write_text('[face]\nlength_m = 100.0\n[numerics]\nscheme = "paper_ftfs"\n')
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["simulate", str(scen), "--out", str(out)])
    assert r.exit_code == 2 and r.output.startswith("error: numerics.scheme") and not out.exists(), r.output
    scen.write_text('[face]\nlength_m = 100.0\n[coal]\ntransport_model = "constant_ratio"\n'
                    '[numerics]\nscheme = "paper_ftfs"\n')
    r = CliRunner().invoke(main, ["simulate", str(scen), "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "paper_ftfs" in r.output and "unstable" in r.output and "Traceback" not in r.output
    for name in ("summary.json", "timeseries.csv", "load_map.npz", "load_map.png", "load_at_positions.png",
                 "power.png", "scraperflow.log"):
        assert (out / name).stat().st_size > 0, name
    doc = json.loads((out / "summary.json").read_text())
    assert doc["result"]["energy_j"] is None  # NaN written as null, not as invalid JSON
    with np.load(out / "load_map.npz") as z:
        assert not np.isfinite(z["load_kg_per_m_against"]).all()  # the data files are not "repaired"


def test_ftfs_figure_titles_say_what_was_hidden(tmp_path):
    from scraperflow.model import OperatingPoint, run_pass
    from scraperflow.report import simulate_figures as sf
    from scraperflow.scenario import scenario_from_dict

    sc = scenario_from_dict({"face": {"length_m": 100.0}, "coal": {"transport_model": "constant_ratio"},
                             "numerics": {"scheme": "paper_ftfs"}})
    with np.errstate(all="ignore"):
        result = run_pass(sc, OperatingPoint.from_scenario(sc))
    titles = []
    real_savefig = sf.plt.Figure.savefig

    def capture(fig, path, **kw):
        titles.extend(ax.get_title() for ax in fig.axes)
        return real_savefig(fig, path, **kw)

    sf.plt.Figure.savefig = capture
    try:
        sf.plot_load_map(result, tmp_path / "a.png", profile_times_s=[60.0])
        sf.plot_power(result, tmp_path / "b.png")
    finally:
        sf.plt.Figure.savefig = real_savefig
    assert any("not finite (not drawn)" in t for t in titles), titles
    assert any("clipped at" in t for t in titles), titles
