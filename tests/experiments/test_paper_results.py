"""The committed reproduction (results/paper/): every table and the report regenerate from its raw records."""

from __future__ import annotations

import json
import pathlib
import shutil

import pytest

from uavsearch.experiments.reproduce.plan import TABLES
from uavsearch.experiments.reproduce.report import write_report
from uavsearch.experiments.reproduce.tables import write_tables

PAPER = pathlib.Path(__file__).resolve().parents[2] / "results" / "paper"


@pytest.mark.skipif(not (PAPER / "plan.json").exists(), reason="no reproduction is committed under results/paper")
def test_the_committed_tables_and_report_regenerate_from_the_committed_raw_records(tmp_path):
    out = tmp_path / "paper"
    shutil.copytree(PAPER / "raw", out / "raw")
    shutil.copy(PAPER / "plan.json", out / "plan.json")
    (out / "figures").mkdir()
    shutil.copy(PAPER / "figures" / "figures.json", out / "figures" / "figures.json")
    written = write_tables(out / "raw", out, list(TABLES))
    assert set(written) == {t for t in TABLES if (PAPER / f"{t}.md").exists()}
    for name in written:
        for ext in ("md", "csv"):
            assert (out / f"{name}.{ext}").read_text() == (PAPER / f"{name}.{ext}").read_text(), f"{name}.{ext}"
    assert write_report(out) == (PAPER / "README.md").read_text()
    for name in json.loads((out / "figures" / "figures.json").read_text()):  # every indexed figure is committed
        assert (PAPER / "figures" / name).exists(), name
