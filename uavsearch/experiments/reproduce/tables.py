"""Tables 3, 4 and 5 from the plan's raw records, ours beside the paper's, as markdown and CSV.

Every number comes from `raw/*.json` (nothing is evaluated here), so a test can regenerate the
committed tables from the committed raw records. Ours: the mean ± sample standard deviation over
seeds of each seed's evaluation, with how many seeds each column has; the success rate also as
the IQM over seeds with its stratified-bootstrap 95% interval (`stats.py`), and the probability
that NGASAC's run beats each other algorithm's on success.
"""

from __future__ import annotations

import csv
import io
import json
import pathlib

from uavsearch.atomic import write_atomic
from uavsearch.experiments import paper
from uavsearch.experiments.reproduce import stats
from uavsearch.experiments.reproduce.plan import EVADERS, MIXED, TABLE3_ALGOS, TABLE4_SCENARIOS, TABLE5_ALGOS, Cell

# (row label, our metric key, the paper's metric name or None, scale: 100 for rates in %)
ROWS = [("reward", "reward_mean", None, 1.0), ("reward (paper's reading)", "paper_reward_mean", "reward", 1.0),
        ("success %", "success_rate", "success", 100.0), ("task time s", "task_time_mean", "task_time", 1.0),
        ("collision/departure %", "collision_departure_rate", "collision_departure", 100.0),
        ("search time s", "search_time_mean", "search_time", 1.0),
        ("disappearance time s", "disappearance_time_mean", "disappearance_time", 1.0),
        ("focused time s", "focused_time_mean", None, 1.0),
        ("losses per found episode", "losses_per_found_episode", None, 1.0)]  # fmt: skip
CSV_FIELDS = ("table", "setting", "column", "metric", "unit", "seeds", "mean", "sd", "iqm", "ci_low", "ci_high", "paper")


def _load(raw: pathlib.Path, name: str) -> dict | None:
    """A raw record by file stem, or None."""
    path = raw / f"{name}.json"
    return json.loads(path.read_text()) if path.exists() else None


def seed_records(raw: pathlib.Path, algo: str, evader: str, reading: str = "default", suffix: str = "",
                 critic: str = "joint") -> list[dict]:  # fmt: skip
    """The raw records of every seed of (algo, evader, reading, critic) present, in seed order (`suffix`:
    "_table4" for the Table 4 records)."""
    found = []
    for path in raw.glob("*.json"):
        record = json.loads(path.read_text())
        identity = record["identity"]
        fields = identity.get("cell") or identity.get("of", {}).get("cell")
        cell = Cell(**fields) if fields else None  # a record made before a field existed: its default
        if cell and path.stem == cell.name + suffix and (cell.algo, cell.evader, cell.reading, cell.critic) == (
                algo, evader, reading, critic):  # fmt: skip
            found.append((cell.seed, record))
    return [r for _, r in sorted(found, key=lambda x: x[0])]


class Column:
    """One column of ours: the per-seed metrics of a cell group, or a fixed policy's one evaluation (`seeded=False`)."""

    def __init__(self, label: str, per_seed: list[dict], paper_values: dict | None = None, seeded: bool = True):
        self.label, self.per_seed, self.paper, self.seeded = label, per_seed, paper_values or {}, seeded

    @property
    def head(self) -> str:
        """The column's heading: ours, with its seed count when it has seeds."""
        n = len(self.per_seed)
        return f"{self.label} (ours, {n} seed{'s' if n != 1 else ''})" if self.seeded else f"{self.label} (ours)"

    def values(self, key: str) -> list[float]:
        """The metric over seeds (those that have it)."""
        return [m[key] for m in self.per_seed if m.get(key) is not None]

    def cell(self, key: str, scale: float) -> str:
        """'mean ± sd' over seeds ('n/a' without a value)."""
        v = self.values(key)
        if not v:
            return "n/a"
        mean, sd = stats.mean_sd(v)
        digits = 1 if scale == 100.0 else 2
        return f"{scale * mean:.{digits}f}" + (f" ± {scale * sd:.{digits}f}" if sd is not None else "")

    def iqm(self, key: str, scale: float) -> str:
        """'IQM [low, high]' over seeds."""
        v = self.values(key)
        if not v:
            return "n/a"
        point, lo, hi = stats.iqm_ci(v)
        return f"{scale * point:.1f} [{scale * lo:.1f}, {scale * hi:.1f}]"

    def paper_cell(self, name: str | None) -> str:
        """The paper's value of a row ('—' where it gives none)."""
        if name is None or name not in self.paper:
            return "—"
        v, s = self.paper[name]
        return f"{v}" + (f" ± {s}" if s is not None else "")


def _markdown(title: str, columns: list[Column], with_paper: list[bool]) -> list[str]:
    """A table: rows are metrics; each column of ours is followed by the paper's where it has one."""
    heads = []
    for c, p in zip(columns, with_paper):
        heads.append(c.head)
        heads += [f"{c.label} (paper)"] if p else []
    lines = [f"| {title} | " + " | ".join(heads) + " |", "|---" * (len(heads) + 1) + "|"]
    for label, key, paper_name, scale in ROWS:
        cells = []
        for c, p in zip(columns, with_paper):
            cells.append(c.cell(key, scale))
            cells += [c.paper_cell(paper_name)] if p else []
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    cells = []
    for c, p in zip(columns, with_paper):
        cells.append(c.iqm("success_rate", 100.0) if len(c.per_seed) > 1 else "—")
        cells += [""] if p else []
    lines.append("| success % IQM [95% CI] | " + " | ".join(cells) + " |")
    return lines


def _csv_rows(table: str, setting: str, columns: list[Column]) -> list[dict]:
    """Every figure of every column as a CSV row, in the tables' units (rates in %, like the paper's)."""
    rows = []
    for c in columns:
        for label, key, paper_name, scale in ROWS:
            v = c.values(key)
            if not v:
                continue
            mean, sd = stats.mean_sd(v)
            iqm, lo, hi = stats.iqm_ci(v) if key == "success_rate" and len(v) > 1 else (None, None, None)
            ref = c.paper.get(paper_name) if paper_name else None
            scaled = lambda x: None if x is None else scale * x  # noqa: E731
            rows.append({"table": table, "setting": setting, "column": c.label, "metric": key,
                         "unit": "%" if scale == 100.0 else ("s" if "time" in key else ""),
                         "seeds": len(v) if c.seeded else None, "mean": scaled(mean), "sd": scaled(sd),
                         "iqm": scaled(iqm), "ci_low": scaled(lo), "ci_high": scaled(hi),
                         "paper": ref[0] if ref else None})  # fmt: skip
    return rows


def _improvement(columns: list[Column]) -> str:
    """'P(NGASAC > X)' on success for every other column of several seeds."""
    first, parts = columns[0], []
    for c in columns[1:]:
        if len(first.per_seed) > 1 and len(c.per_seed) > 1:
            p, lo, hi = stats.probability_of_improvement(first.values("success_rate"), c.values("success_rate"))
            parts.append(f"{c.label} {p:.2f} [{lo:.2f}, {hi:.2f}]")
    return f"P({first.label}'s run succeeds more than the other's) [95% CI]: " + "; ".join(parts) if parts else ""


def _results(records: list[dict], scenario: str | None = None) -> list[dict]:
    """Each record's metrics (on a Table 4 scenario if given)."""
    return [r["scenarios"][scenario] if scenario else r["results"] for r in records]


def table3(raw: pathlib.Path) -> tuple[str, list[dict]]:
    """Table 3: every algorithm, the paper's-reading NGASAC and the heuristic, per evader."""
    lines, rows = [], []
    for evader in EVADERS:
        columns = [Column(a, _results(seed_records(raw, a, evader)), paper.table3(a, evader)) for a in TABLE3_ALGOS]
        columns = [c for c in columns if c.per_seed]
        if not columns:
            continue
        with_paper = [True] * len(columns)
        literal = seed_records(raw, "ngasac", evader, "paper")
        if literal:
            columns.append(Column("ngasac, paper's reward", _results(literal)))
            with_paper.append(False)
        heuristic = _load(raw, f"heuristic_{evader}")
        if heuristic:
            columns.append(Column("heuristic", [heuristic["scenarios"]["S0"]], seeded=False))
            with_paper.append(False)
        lines += [f"### Table 3, {evader} evader (S0)", ""] + _markdown("metric", columns, with_paper)
        improvement = _improvement(columns)
        lines += ["", improvement, ""] if improvement else [""]
        rows += _csv_rows("table3", evader, columns)
    return "\n".join(lines), rows


def table4(raw: pathlib.Path) -> tuple[str, list[dict]]:
    """Table 4: the evasive-trained NGASAC on S0-S5 beside the heuristic on the same episodes, and the
    family-trained NGASAC (never trained on S0-S5), with the paper's critic and with the set critic,
    likewise when their records exist."""
    heuristic = _load(raw, "heuristic_evasive_table4")
    blocks = [("the evasive-trained NGASAC", "evasive", "ours", "joint"),
              ("the family-trained NGASAC", MIXED, "family", "joint"),
              ("the family-trained NGASAC with the set critic (`--set-critic`)", MIXED, "family, set critic", "set")]  # fmt: skip
    texts, rows = [], []
    for title, evader, label, critic in blocks:
        records = seed_records(raw, "ngasac", evader, suffix="_table4", critic=critic)
        if records:
            text, block_rows = _table4_block(title, label, records, heuristic)
            texts.append(text)
            rows += block_rows
    return "\n\n".join(texts), rows


def _table4_block(title: str, label: str, records: list[dict], heuristic: dict | None) -> tuple[str, list[dict]]:
    """One trained policy's Table 4: per scenario, ours (`label`, over seeds), the paper's and the heuristic's."""
    lines = [f"### Table 4, {title} on each scenario (evasive evader)", ""]
    seeds = f"{len(records)} seed{'s' if len(records) != 1 else ''}"
    heads = " | ".join(f"{s} ({label}, {seeds}) | {s} (paper) | {s} heuristic" for s in TABLE4_SCENARIOS)
    lines += [f"| metric | {heads} |", "|---" * (3 * len(TABLE4_SCENARIOS) + 1) + "|"]
    rows = []
    columns = {s: Column(f"{s} ({label})" if label != "ours" else s, _results(records, s), paper.table4(s))
               for s in TABLE4_SCENARIOS}  # fmt: skip
    baselines = {s: Column(f"{s} heuristic", [heuristic["scenarios"][s]] if heuristic else [], seeded=False)
                 for s in TABLE4_SCENARIOS}  # fmt: skip
    for row_label, key, paper_name, scale in ROWS:
        cells = [f"{columns[s].cell(key, scale)} | {columns[s].paper_cell(paper_name)} | {baselines[s].cell(key, scale)}"
                 for s in TABLE4_SCENARIOS]  # fmt: skip
        lines.append(f"| {row_label} | " + " | ".join(cells) + " |")
    for s in TABLE4_SCENARIOS:
        rows += _csv_rows("table4", s, [columns[s], baselines[s]] if label == "ours" else [columns[s]])
    episodes = records[0]["identity"]["table4_episodes"]
    lines += ["", f"{episodes} episodes per scenario and seed (evaluation seed 0), the same episodes for the heuristic."]
    return "\n".join(lines), rows


def table5(raw: pathlib.Path) -> tuple[str, list[dict]]:
    """Table 5: NGASAC, its two ablations and MASAC against the evasive evader."""
    columns = [Column(a, _results(seed_records(raw, a, "evasive")), paper.table5(a)) for a in TABLE5_ALGOS]
    columns = [c for c in columns if c.per_seed]
    if not columns:
        return "", []
    lines = ["### Table 5, ablations (S0, evasive evader)", ""] + _markdown("metric", columns, [True] * len(columns))
    improvement = _improvement(columns)
    return "\n".join(lines + (["", improvement] if improvement else [])), _csv_rows("table5", "evasive", columns)


TABLES = {"table3": table3, "table4": table4, "table5": table5}


def write_tables(raw: pathlib.Path, out: pathlib.Path, which: list[str]) -> dict[str, str]:
    """Write <table>.md and <table>.csv under out for each table in `which`; returns the markdown texts."""
    texts = {}
    for name in which:
        text, rows = TABLES[name](raw)
        if not text:
            continue
        buf = io.StringIO()
        writer = csv.DictWriter(buf, CSV_FIELDS)
        writer.writeheader()
        writer.writerows(rows)
        write_atomic(out / f"{name}.md", text + "\n")
        write_atomic(out / f"{name}.csv", buf.getvalue())
        texts[name] = text
    return texts
