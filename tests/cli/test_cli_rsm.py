"""``scraperflow rsm`` through click's CliRunner."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from scraperflow import SCHEMA_VERSION
from scraperflow.cli import main

PAPER = Path(__file__).resolve().parents[1] / "data" / "paper"
HEADER = "haulage_speed_m_per_min,chain_speed_m_per_min,drum_speed_r_per_min,energy_j"
EXPECTED_FILES = {
    "design.csv", "anova.csv", "anova.json", "coefficients.csv", "coefficients.json",
    "surface_AB.png", "surface_AC.png", "surface_BC.png", "predicted_vs_actual.png", "pareto.png", "scraperflow.log",
}


def _rows(n=13):
    pts = [(2, 30, 40), (7, 30, 40), (2, 100, 40), (7, 100, 40), (2, 65, 30), (7, 65, 30), (2, 65, 50),
           (7, 65, 50), (4.5, 30, 30), (4.5, 100, 30), (4.5, 30, 50), (4.5, 100, 50), (4.5, 65, 40)]
    return [f"{a},{b},{c},{1e9 * (1 + 0.01 * i)}" for i, (a, b, c) in enumerate(pts[:n])]


def _csv(*lines):
    return "\n".join(lines) + "\n"


# case -> (file text, extra CLI args, text the message must contain)
BAD_CASES = {
    "missing factor column": (_csv("vq_m_per_min,vj_m_per_min,energy_j", "2,30,1e9"),
                              ["--factors", "vq_m_per_min,vj_m_per_min,n_r_per_min"],
                              "--factors: no column 'n_r_per_min'"),
    "missing response column": (_csv("vq_m_per_min,vj_m_per_min,n_r_per_min,sa_mm2", "2,30,40,6000"), [],
                                "'energy_j'"),
    "non-numeric cell": (_csv(HEADER, *_rows(12), "4.5,sixty-five,40,1e9"), [],
                         "column 'chain_speed_m_per_min'"),
    "empty cell": (_csv(HEADER, *_rows(12), "4.5,65,,1e9"), [], "column 'drum_speed_r_per_min'"),
    "duplicate run": (_csv("run," + HEADER, *[f"{i + 1},{r}" for i, r in enumerate(_rows(12))], f"5,{_rows()[12]}"),
                      [], "duplicate run: column 'run' has run 5"),
    "too few runs": (_csv(HEADER, *_rows(9)), ["--model", "quadratic"], "too few runs"),
    "alias and canonical column": (_csv("vq_m_per_min," + HEADER, *[f"2,{r}" for r in _rows()]), [],
                                   "'haulage_speed_m_per_min'"),
    "non-positive speed": (_csv(HEADER, *_rows(12), "0,65,40,1e9"), [], "haulage_speed_m_per_min"),
    "ragged row": (_csv(HEADER, *_rows(12), "4.5,65,40"), [], "line 14"),
    "constant factor": (_csv(HEADER, *[",".join(r.split(",")[:2] + ["40", r.split(",")[3]]) for r in _rows()]),
                        ["--model", "linear"], "factor column 'drum_speed_r_per_min' is constant (40 r/min"),
    "log of negative response": (_csv(HEADER, *_rows(12), "4.5,65,40,-1"), ["--transform", "log"], "energy_j"),
    "empty file": ("", [], "empty"),
    # columns are never dropped silently, and the factor count is 2 to 6
    "unlisted column": (_csv(HEADER + ",operator", *[r + ",ann" for r in _rows()]),
                        ["--factors", "haulage_speed_m_per_min,chain_speed_m_per_min,drum_speed_r_per_min"],
                        "column(s) 'operator' neither a factor (--factors)"),
    "text column taken as a factor": (_csv(HEADER + ",operator", *[r + ",ann" for r in _rows()]), [],
                                      "leave it out with --ignore operator"),
    "second response taken as a factor": (_csv(HEADER + ",sa_mm2", *[r + ",6000" for r in _rows()]), [],
                                          "column 'sa_mm2' is a response of the model"),
    "unknown ignored column": (_csv(HEADER, *_rows()), ["--ignore", "operator"], "--ignore: no column 'operator'"),
    "empty name in --factors": (_csv(HEADER, *_rows()), ["--factors", "haulage_speed_m_per_min,,x"],
                                "--factors: empty column name"),
    "NaN cell": (_csv(HEADER, *_rows(12), "4.5,65,nan,1e9"), [], "column 'drum_speed_r_per_min': 'nan' is not a finite"),
    "duplicate column name": (_csv(HEADER + ",Energy_J", *[r + ",1" for r in _rows()]), [],
                              "column 'energy_j' appears more than once"),
    "one factor": (_csv("temperature,y", "1,2", "2,3", "3,5"), ["--response", "y"], "1 factor column(s) ('temperature')"),
    "seven factors": (_csv("a,b,c,d,e,f,g,y", "1,2,3,4,5,6,7,8", "2,3,4,5,6,7,8,9"), ["--response", "y"],
                      "7 factor column(s)"),
    "constant response": (_csv(HEADER, *[",".join(r.split(",")[:3] + ["2e9"]) for r in _rows()]), [],
                          "response 'energy_j' is constant (2e+09 J in every run)"),
    "bounds coding of other factors": (_csv("time_min,feed_mm,y", "1,2,3", "2,3,4", "3,4,6", "1,4,5"),
                                       ["--response", "y", "--coding", "bounds", "--model", "linear"],
                                       "--coding bounds: the scenario's bounds code only the three speed factors"),
    "fewer runs than terms, 4 factors": (_csv("a,b,c,d,y", *[f"{i},{i * i % 7},{i % 3},{i % 5},{i}" for i in range(12)]),
                                         ["--response", "y"], "too few runs for the quadratic model of y: its 15 terms"),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_runs_file_exits_2_and_writes_nothing(tmp_path, case):
    text, extra, needle = BAD_CASES[case]
    runs = tmp_path / "runs.csv"
    runs.write_text(text, encoding="utf-8")
    out = tmp_path / "results" / "rsm"
    res = CliRunner().invoke(main, ["rsm", "--runs", str(runs), "--out", str(out), *extra])
    assert res.exit_code == 2, res.output
    assert needle in res.output, res.output
    assert "error:" in res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs.csv"]  # no output folder, no stray file


def test_missing_runs_file_exits_2(tmp_path):
    res = CliRunner().invoke(main, ["rsm", "--runs", str(tmp_path / "nope.csv"), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "not found" in res.output
    assert not (tmp_path / "o").exists()


def test_bad_options_exit_2(tmp_path):
    for args in (["--model", "cubic"], ["--transform", "cube"], ["--center-points", "0"]):
        res = CliRunner().invoke(main, ["rsm", "--out", str(tmp_path / "o"), *args])
        assert res.exit_code == 2, args
    assert not (tmp_path / "o").exists()


def test_paper_table10_reproduces_table11(tmp_path):
    runs = tmp_path / "table10_bbd.csv"
    shutil.copy(PAPER / "table10_bbd.csv", runs)
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["rsm", "--runs", str(runs), "--ignore", "sa_mm2", "--transform", "sqrt",
                                    "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "Coding (runs)" in res.output and "Ignored columns (--ignore): sa_mm2" in res.output
    assert "Type III" in res.output and "Cor Total" in res.output and "R²" in res.output
    assert {p.name for p in out.iterdir()} == EXPECTED_FILES
    with open(out / "anova.csv", encoding="utf-8") as fh:
        rows = {r["source"]: r for r in csv.DictReader(line for line in fh if not line.startswith("#"))}
    assert float(rows["A^2"]["sum_of_squares"]) == pytest.approx(2.632e8, rel=5e-4)
    assert float(rows["Model"]["f_value"]) == pytest.approx(117.41, abs=0.02)
    doc = json.loads((out / "anova.json").read_text())
    assert doc["schema_version"] == SCHEMA_VERSION and doc["ss_type"] == "III" and doc["transform"] == "sqrt"
    assert doc["statistics"]["leverage_one_runs"] == [13]
    # Table 10 spans the case-study bounds, so its own levels give the same coding
    assert doc["coding"] == "runs" and doc["ignored_columns"] == ["sa_mm2"]
    assert [(f["code"], f["center"], f["half_range"]) for f in doc["factors"]] == [
        ("A", 4.5, 2.5), ("B", 65.0, 35.0), ("C", 40.0, 10.0)]
    coef = json.loads((out / "coefficients.json").read_text())
    assert coef["coded"][1]["term"] == "A"
    assert coef["coded"][1]["coefficient"] == pytest.approx(-22823.7, abs=0.1)
    assert coef["natural"][1]["term"] == "v_q"
    design = (out / "design.csv").read_text().splitlines()
    assert design[0].startswith("# scraperflow ") and f"schema_version {SCHEMA_VERSION}" in design[0]
    assert design[2].startswith("run,haulage_speed_m_per_min")
    assert len(design) == 3 + 13


def test_model_path_sa_with_replicated_centres(tmp_path):
    out = tmp_path / "sa"
    res = CliRunner().invoke(main, ["rsm", "--response", "sa_mm2", "--model", "2fi", "--transform", "sqrt",
                                    "--center-points", "3", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "Lack of Fit" in res.output and "Pure Error" in res.output
    doc = json.loads((out / "anova.json").read_text())
    sources = [r["source"] for r in doc["rows"]]
    assert sources[-3:] == ["Lack of Fit", "Pure Error", "Cor Total"]
    assert doc["rows"][-1]["df"] == 14  # 15 runs
    assert (out / "pareto.png").stat().st_size > 1000


def test_model_path_energy_default_response(tmp_path):
    pytest.importorskip("scraperflow.model")
    out = tmp_path / "e"
    res = CliRunner().invoke(main, ["rsm", "--transform", "boxcox", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "Box–Cox λ" in res.output
    doc = json.loads((out / "anova.json").read_text())
    assert doc["response"] == "energy_j" and doc["response_unit"] == "J"
    assert doc["boxcox_lambda"] is not None
    assert doc["source"].startswith("model")


def test_model_path_unknown_response_exits_2(tmp_path):
    res = CliRunner().invoke(main, ["rsm", "--response", "colour_j", "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and "colour_j" in res.output
    assert not (tmp_path / "o").exists()


def test_cli_choices_match_the_library():
    """The thin command module repeats the model/transform choices to avoid importing statsmodels."""
    from scraperflow.cli import rsm as cli_rsm
    from scraperflow.rsm import fit

    assert tuple(cli_rsm.MODELS) == tuple(fit.MODELS) and tuple(cli_rsm.TRANSFORMS) == tuple(fit.TRANSFORMS)
    from scraperflow.cli import _rsm_run

    assert tuple(cli_rsm.CODINGS) == tuple(_rsm_run.CODINGS)


def test_paper_table10_needs_the_other_response_ignored(tmp_path):
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["rsm", "--runs", str(PAPER / "table10_bbd.csv"), "--out", str(out)])
    assert res.exit_code == 2
    assert "column 'sa_mm2' is a response of the model, not a factor; leave it out with --ignore sa_mm2" in res.output
    assert not out.exists()
    # Table 12 the other way round: e_1e9_j is left out, sa_mm2 is the response
    res = CliRunner().invoke(main, ["rsm", "--runs", str(PAPER / "table10_bbd.csv"), "--response", "sa_mm2",
                                    "--ignore", "e_1e9_j", "--model", "2fi", "--transform", "sqrt", "--out", str(out)])
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "anova.json").read_text())
    assert doc["rows"][0]["f_value"] == pytest.approx(38.30, abs=0.02)


def test_factors_and_ignore_need_runs(tmp_path):
    for args in (["--factors", "a,b"], ["--ignore", "a"]):
        res = CliRunner().invoke(main, ["rsm", "--response", "sa_mm2", "--out", str(tmp_path / "o"), *args])
        assert res.exit_code == 2, args
        assert f"error: {args[0]}: only with --runs FILE" in res.output
    assert not (tmp_path / "o").exists()


def _bbd4_file(path, k=4, center=5):
    """A k-factor Box–Behnken design under arbitrary column names, the response depending on every factor."""
    from scraperflow.rsm.design import box_behnken

    import numpy as np

    coded = box_behnken(k, center)
    names = ["time_min", "pressure_kn", "temperature", "feed_mm", "angle_deg", "ratio"][:k]
    centre = np.array([10.0, 2.0, 150.0, 0.5, 30.0, 1.0])[:k]
    half = np.array([5.0, 1.0, 25.0, 0.25, 10.0, 0.5])[:k]
    nat = centre + half * coded
    rng = np.random.default_rng(29)
    y = 60 + coded @ np.arange(1.0, k + 1) + 3 * coded[:, 0] * coded[:, k - 1] + 2 * coded[:, k - 1] ** 2 \
        + rng.normal(0, 0.5, coded.shape[0])
    lines = ["run," + ",".join(names) + ",yield,operator"]
    lines += [f"{i + 1}," + ",".join(f"{v:g}" for v in row) + f",{yy:.4f},op{i % 3}" for i, (row, yy) in enumerate(zip(nat, y))]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return names


def test_four_factor_box_behnken_keeps_every_factor(tmp_path):
    """The issue: 29 runs of a 4-factor BBD: residual df 14 (not 19), pure error from the 5 centres only."""
    runs = tmp_path / "bbd4.csv"
    names = _bbd4_file(runs)
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["rsm", "--runs", str(runs), "--response", "yield", "--ignore", "operator",
                                    "--out", str(out)])
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "anova.json").read_text())
    rows = {r["source"]: r for r in doc["rows"]}
    assert rows["Residual"]["df"] == 14 and rows["Pure Error"]["df"] == 4 and rows["Lack of Fit"]["df"] == 10
    assert rows["Cor Total"]["df"] == 28 and "D^2" in rows and "CD" in rows
    assert doc["statistics"]["r_squared"] > 0.98
    assert [f["name"] for f in doc["factors"]] == names
    assert [f["unit"] for f in doc["factors"]] == ["min", "kN", "-", "mm"]
    assert doc["coding"] == "runs" and doc["factors"][2]["center"] == 150.0 and doc["factors"][2]["half_range"] == 25.0
    assert "A = (time_min − 10)/5 [min]" in res.output
    pngs = {p.name for p in out.glob("surface_*.png")}
    assert pngs == {f"surface_{a}{b}.png" for a, b in ("AB", "AC", "AD", "BC", "BD", "CD")}
    assert doc["surface_pairs"] == ["AB", "AC", "AD", "BC", "BD", "CD"]
    coef = json.loads((out / "coefficients.json").read_text())
    assert [c["term"] for c in coef["natural"]][:5] == ["Intercept", "time", "pressure", "temperature", "feed"]
    # leaving the fourth factor out is possible, but only on request, and it changes the analysis
    res = CliRunner().invoke(main, ["rsm", "--runs", str(runs), "--response", "yield", "--ignore", "operator,feed_mm",
                                    "--out", str(tmp_path / "out3")])
    assert res.exit_code == 0, res.output
    doc3 = json.loads((tmp_path / "out3" / "anova.json").read_text())
    assert {r["source"]: r["df"] for r in doc3["rows"]}["Residual"] == 19
    assert doc3["ignored_columns"] == ["operator", "feed_mm"]


def test_six_factors_draw_the_six_strongest_surfaces(tmp_path):
    runs = tmp_path / "bbd6.csv"
    _bbd4_file(runs, k=6, center=3)
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["rsm", "--runs", str(runs), "--response", "yield", "--ignore", "operator",
                                    "--model", "2fi", "--out", str(out)])
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "anova.json").read_text())
    assert len(doc["surface_pairs"]) == 6 and "AF" in doc["surface_pairs"]  # the A·F interaction is the strongest
    assert {p.name for p in out.glob("surface_*.png")} == {f"surface_{p}.png" for p in doc["surface_pairs"]}
    assert "the 6 strongest of 15 factor pairs" in res.output


def test_explicit_factor_order_and_bounds_coding(tmp_path):
    runs = tmp_path / "runs.csv"
    runs.write_text(_csv(HEADER, *_rows()), encoding="utf-8")
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["rsm", "--runs", str(runs), "--factors",
                                    "drum_speed_r_per_min,haulage_speed_m_per_min,chain_speed_m_per_min",
                                    "--coding", "bounds", "--model", "linear", "--out", str(out)])
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "anova.json").read_text())
    assert doc["coding"] == "bounds"
    assert [(f["code"], f["name"]) for f in doc["factors"]][0] == ("A", "drum_speed_r_per_min")
    assert "Coding (bounds): factors coded from the scenario's optimisation bounds" in res.output
