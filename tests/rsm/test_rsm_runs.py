"""Runs-file reader (scraperflow.rsm.runs)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from scraperflow.errors import RunsFileError
from scraperflow.rsm.runs import COLUMN_MAP, SPEED_FACTOR_NAMES, read_runs

PAPER = Path(__file__).resolve().parents[1] / "data" / "paper"


def test_reads_paper_table10_with_column_map():
    runs = read_runs(PAPER / "table10_bbd.csv", ["energy_j", "sa_mm2"])
    f = runs.frame
    assert list(f.columns) == ["run", *SPEED_FACTOR_NAMES, "energy_j", "sa_mm2"]
    assert f["run"].tolist() == list(range(1, 14))
    assert runs.source_columns["haulage_speed_m_per_min"] == "vq_m_per_min"
    assert runs.source_columns["energy_j"] == "e_1e9_j"
    # e_1e9_j is E/1e9 J: run 1 prints 4.17477 -> 4.17477e9 J
    assert runs.response("energy_j")[0] == pytest.approx(4.17477e9, rel=1e-12)
    assert runs.response("sa_mm2")[12] == pytest.approx(8981.45)
    np.testing.assert_allclose(runs.natural[5], [7, 65, 30])
    assert COLUMN_MAP["n_r_per_min"] == "drum_speed_r_per_min"


def test_canonical_names_comments_and_default_responses(tmp_path):
    p = tmp_path / "runs.csv"
    p.write_text(
        "# measured on face 12\n"
        " Haulage_Speed_m_per_min , chain_speed_m_per_min,drum_speed_r_per_min,energy_j,note\n"
        "\n"
        "2,30,40,4.1e9,1.5\n"
        "7,30,40,1.0e9,2\n",
        encoding="utf-8",
    )
    runs = read_runs(p)
    assert runs.response_columns == ("energy_j", "note")
    assert runs.frame["run"].tolist() == [1, 2]
    np.testing.assert_allclose(runs.response("energy_j"), [4.1e9, 1.0e9])
    with pytest.raises(RunsFileError, match="no response column 'sa_mm2'"):
        runs.response("sa_mm2")


BAD = {
    "missing factor": ("vq_m_per_min,vj_m_per_min,energy_j\n2,30,1\n", "drum_speed_r_per_min"),
    "missing response": ("vq_m_per_min,vj_m_per_min,n_r_per_min,sa_mm2\n2,30,40,1\n", "'energy_j'"),
    "non-numeric": ("vq_m_per_min,vj_m_per_min,n_r_per_min,energy_j\n2,fast,40,1\n",
                    "line 2, column 'chain_speed_m_per_min' \\(file column 'vj_m_per_min'\\)"),
    "empty cell": ("vq_m_per_min,vj_m_per_min,n_r_per_min,energy_j\n2,30,40,\n", "column 'energy_j'.*empty"),
    "infinite": ("vq_m_per_min,vj_m_per_min,n_r_per_min,energy_j\n2,30,inf,1\n", "drum_speed_r_per_min.*finite"),
    "duplicate run": ("run,vq_m_per_min,vj_m_per_min,n_r_per_min,energy_j\n1,2,30,40,1\n1,7,30,40,1\n",
                      "duplicate run: column 'run' has run 1 on lines 2 and 3"),
    "alias clash": ("vq_m_per_min,haulage_speed_m_per_min,vj_m_per_min,n_r_per_min,energy_j\n2,2,30,40,1\n",
                    "'vq_m_per_min' and 'haulage_speed_m_per_min'"),
    "repeated header": ("vq_m_per_min,vj_m_per_min,n_r_per_min,energy_j,energy_j\n2,30,40,1,1\n",
                        "'energy_j' appears more than once"),
    "ragged": ("vq_m_per_min,vj_m_per_min,n_r_per_min,energy_j\n2,30,40\n", "line 2: 3 fields"),
    "negative speed": ("vq_m_per_min,vj_m_per_min,n_r_per_min,energy_j\n-2,30,40,1\n",
                       "haulage_speed_m_per_min.*> 0"),
    "no runs": ("vq_m_per_min,vj_m_per_min,n_r_per_min,energy_j\n", "no runs"),
    "empty file": ("# only a comment\n", "empty"),
    "non-integer run": ("run,vq_m_per_min,vj_m_per_min,n_r_per_min,energy_j\n1.5,2,30,40,1\n", "integers"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_runs_files(tmp_path, case):
    text, pattern = BAD[case]
    p = tmp_path / "bad.csv"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(RunsFileError, match=pattern):
        read_runs(p, ["energy_j"])


def test_missing_file_and_invalid_arguments(tmp_path):
    with pytest.raises(RunsFileError, match="not found"):
        read_runs(tmp_path / "nope.csv")
    with pytest.raises(ValueError):
        read_runs(PAPER / "table10_bbd.csv", factor_columns=())
