"""`<out>/README.md`: the reproduction's report, written from plan.json, the raw records, the tables and
the figures alone (no number in it is typed by hand).

It gives how each cell was made (status, training steps, the commits it trained at, wall-clock and
machine), every table, ours against the paper's figure by figure (the difference, and whether it is
better or worse for the task), and the figures.
"""

from __future__ import annotations

import json
import pathlib

from uavsearch.atomic import write_atomic

# (CSV metric, label, scale shown, higher is better)
VERDICT_METRICS = [("success_rate", "success %", True), ("collision_departure_rate", "collision/departure %", False),
                   ("task_time_mean", "task time s", False), ("search_time_mean", "search time s", False),
                   ("disappearance_time_mean", "disappearance time s", False)]  # fmt: skip
NOTES = """\
How to read this report:
- Ours are the mean ± sample standard deviation over the seeds each column names. One seed has no
  spread, and between seeds the success rate moves by several points, so a small difference from
  the paper on one seed says little.
- "reward" is the return under this package's default reading (the reward every learned column
  but "ngasac, paper's reward" trained on); "reward (paper's reading)" counts the same episodes'
  returns under the paper's reward as written.
  Neither is on the paper's scale (its returns are higher and far less spread than any reading of
  its equations that we found gives), so the reward rows are not compared below.
- Every learned column is trained from scratch under the defaults, as the paper trains, except
  "ngasac, paper's reward": NGASAC trained from scratch under the paper's reward as written
  (`--env-set reward=paper`), the reading whose shaping pays more for not finishing
  (`results/alignment/` shows it with scripted policies). The runs started from the heuristic
  planner, which match or beat it, are reported in `results/` beside this directory, not here.
- A cell the plan lists but that has no raw record is missing from its table: its training has not
  been run yet (see the cells table).

Why ours differ from the paper where they do (our reading of the evidence; the figures are in the
tables above and in `results/` beside this directory):
- Fewer collisions/departures: the default reading charges a collision or departure as much as a
  success pays, so every learner here avoids them more than the paper's do.
- Longer disappearance times, more losses per found episode and long focused searches: the learners
  lose the evader more often than the heuristic and spend long in focused search. Swapping the
  heuristic in for a learned policy during tracking alone closes most of the success gap, so the
  shortfall is in holding a fleeing evader in view, which needs full speed and teammates cutting
  ahead; the paper does not say how its policies manage it.
- Table 4 falls off away from S0: the policy trained on S0's fixed layout meets denser and other
  obstacles (S2, S3) and, in S4, a fourth searcher that reuses the first searcher's actor
  (searcher i uses actor i mod 3), a team the critic never trained with. The paper does not say
  how its 3-searcher policy flew four searchers.
- The family-trained NGASAC with the paper's critic, from scratch on the family's many worlds (two to
  six searchers, both evaders), falls below the S0-trained one, on S0 too: it searches long before a
  first find and loses the evader more often than the heuristic. That critic reads the team's
  observations and actions concatenated slot by slot, so on the family each slot and each team size
  is learnt apart. With the set critic (the third block: the same MHGAT critic reading each searcher
  apart, then averaging over those present) the same training, in under a sixth of the steps, beats
  the S0-trained policy on S1-S4, yet stays below the paper and the heuristic on every scenario, S5's
  static targets most, and still loses the evader more often than the heuristic. The same entity
  actor on the same family, started from the heuristic and anchored to it, flies S0-S4 close to the
  heuristic and beats it on the held-out worlds (`results/generalist/`), so the shortfall is in
  learning the task from scratch within the budget, not in what the actor can represent."""


def _cells(out: pathlib.Path) -> list[str]:
    """The cells table: each planned cell's status and provenance."""
    summary = json.loads((out / "plan.json").read_text())
    lines = ["| cell | status | train steps | trained at | train wall-clock | train machine | evaluated at |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for status in summary["cells"]:
        path = out / "raw" / f"{status['cell']}.json"
        if status["status"] != "done" or not path.exists():
            lines.append(f"| {status['cell']} | {status['status']} | | | | | |")
            continue
        record = json.loads(path.read_text())
        ident, meta = record["identity"], record["meta"]
        wall = f"{meta['train_wall_clock_s'] / 60:.0f} min" if meta.get("train_wall_clock_s") else "n/a"
        lines.append(f"| {status['cell']} | done | {ident['train_steps']} | {', '.join(ident.get('train_commits') or ['n/a'])} "
                     f"| {wall} | {meta.get('train_machine') or 'n/a'} | {meta['eval_commit']} |")  # fmt: skip
    return lines


def verdicts(rows: list[dict]) -> list[str]:
    """Ours against the paper's, per column and metric of a table's CSV rows (those with a paper value)."""
    lines = []
    for metric, label, higher in VERDICT_METRICS:
        for r in rows:
            if r["metric"] != metric or r["paper"] in ("", None) or r["mean"] in ("", None):
                continue
            diff = round(float(r["mean"]) - float(r["paper"]), 1) + 0.0  # as shown (+ 0.0: no "-0.0")
            better = diff > 0 if higher else diff < 0
            verdict = "equal" if diff == 0 else ("better" if better else "worse")  # equal to the shown 0.1
            seeds = f"{r['seeds']} seed{'s' if int(r['seeds']) != 1 else ''}" if r["seeds"] not in ("", None) else ""
            lines.append(f"| {r['setting']} | {r['column']} | {label} | {float(r['mean']):.1f} | {float(r['paper']):.1f} "
                         f"| {diff:+.1f} | {verdict} | {seeds} |")  # fmt: skip
    if not lines:
        return []
    return ["| setting | column | metric | ours | paper | ours − paper | for the task | seeds |",
            "|---|---|---|---|---|---|---|---|", *lines]


def _csv(path: pathlib.Path) -> list[dict]:
    """A table's CSV rows."""
    import csv

    with path.open() as f:
        return list(csv.DictReader(f))


def write_report(out: pathlib.Path) -> str:
    """Write out/README.md from what `reproduce` wrote under out; returns its text."""
    summary = json.loads((out / "plan.json").read_text())
    done = sum(s["status"] == "done" for s in summary["cells"])
    lines = ["# Reproducing the paper: Tables 3-5 and Figures 8-14", "",
             f"Written by `{summary['command']}` at {summary['commit']}: {done} of {len(summary['cells'])} planned cells evaluated "
             f"({summary['budget']['episodes']} episodes each, Table 4 {summary['budget']['table4_episodes']} per "
             f"scenario; the checkpoint chosen among each run's top candidates on {summary['budget']['select_episodes']} "
             "episodes of their own).", "", NOTES, "", "## Cells", "", *_cells(out)]  # fmt: skip
    for name in ("table3", "table4", "table5"):
        md, csv_path = out / f"{name}.md", out / f"{name}.csv"
        if not md.exists():
            continue
        lines += ["", f"## {name.replace('table', 'Table ')}", "", md.read_text().rstrip()]
        compared = verdicts(_csv(csv_path))
        if compared:
            lines += ["", "Ours against the paper:", "", *compared]
    index = out / "figures" / "figures.json"
    if index.exists():
        lines += ["", "## Figures", ""]
        for name, source in json.loads(index.read_text()).items():
            if name.endswith(".pdf"):
                continue
            lines += [f"- `figures/{name}` ({source}):", "", f"  ![{name}](figures/{name})", ""]
    text = "\n".join(lines).rstrip() + "\n"
    write_atomic(out / "README.md", text)
    return text
