"""experiments/paper.py holds exactly the numbers of SPEC.md's paper tables (Tables 3, 4 and 5).

tests/data/spec_paper_tables.md is SPEC.md's block of those tables; where SPEC.md is at hand
(../shared/SPEC.md beside the checkout) the copy must still be its text.
"""

import pathlib

import pytest

from uavsearch.experiments import paper

COPY = pathlib.Path(__file__).parents[1] / "data" / "spec_paper_tables.md"
SPEC = pathlib.Path(__file__).parents[3] / "shared" / "SPEC.md"
NAMES = {"reward": "reward", "success %": "success", "task time s": "task_time",
         "collision-departure %": "collision_departure", "search time s": "search_time",
         "disappearance s": "disappearance_time"}  # fmt: skip


def _tables() -> dict[str, list[list[str]]]:
    """Each markdown table of the copy by its first header cell, as rows of cells (header row first)."""
    tables, current = {}, None
    for line in COPY.read_text().splitlines():
        if not line.startswith("|"):
            current = None
            continue
        cells = [c.strip() for c in line.strip("|").split("|")]
        if set("".join(cells)) <= {"-"}:
            continue
        if current is None:
            current = tables.setdefault(cells[0].split(" (")[0], [])
        current.append(cells)
    return tables


def _value(cell: str):
    """'52.03±4.93' -> (52.03, 4.93); '77.4' -> (77.4, None); '—' -> None."""
    if cell == "—":
        return None
    mean, _, std = cell.partition("±")
    return float(mean), float(std) if std else None


def _check(column: dict, rows: list[list[str]], j: int, prefix: str = ""):
    """Every row of table column j against paper.py's column (a missing value must be missing there too)."""
    for row in rows[1:]:
        label = row[0].removeprefix(prefix)
        if prefix and not row[0].startswith(prefix):
            continue
        expected = _value(row[j])
        assert column.get(NAMES[label]) == expected, (row[0], rows[0][j], column.get(NAMES[label]), expected)


def test_the_copy_is_specs_text():
    if not SPEC.exists():
        pytest.skip(f"{SPEC} is not beside this checkout")
    assert COPY.read_text().strip() in SPEC.read_text()


def test_table3_both_evaders_every_metric():
    rows = _tables()["Table 3"]
    for j, name in enumerate(rows[0][1:], 1):
        for evader in ("random", "evasive"):
            column = paper.table3(name.lower(), evader)
            assert len(column) == 6
            _check(column, rows, j, f"{evader}: ")
            assert paper.reported(name.lower(), evader) == column


def test_table4_every_scenario():
    rows = _tables()["Table 4"]
    for j, scenario in enumerate(rows[0][1:], 1):
        _check(paper.table4(scenario), rows, j)
    assert paper.table4("S5").get("reward") is None and paper.table4("S5")["success"] == (90.0, None)


def test_table5_every_variant():
    rows = _tables()["Table 5"]
    names = {"NGASAC": "ngasac", "Ablation 1": "ablation1", "Ablation 2": "ablation2", "MASAC": "masac"}
    for j, name in enumerate(rows[0][1:], 1):
        _check(paper.table5(names[name]), rows, j)
    assert paper.reported("ablation1", "evasive") == paper.table5("ablation1") and paper.reported("ablation1", "random") == {}
