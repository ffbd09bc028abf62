"""The README's results table, built from the committed results in docs/results/*.json.

    python docs/readme_table.py            # print the table
    python docs/readme_table.py --write    # rewrite the block between the markers in README.md

Every number in the table is read from a JSON file (or computed from its per-seed values: the standard
errors and the differences), so a rerun that rewrites a JSON changes the table with it, and
tests/test_readme.py fails until the README is rewritten. Standard library only: no JAX import.

Each row below names its file, its row in that file, what is measured, and the row it is compared with.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import statistics
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
README = ROOT / "README.md"
BEGIN, END = "<!-- results-table:begin -->", "<!-- results-table:end -->"

# What a row needs of the demonstrator, by the `assumes` field of the committed JSONs (their "definitions"
# say the same at length). Temporal phasing's act-only rows use the demonstrator's actions as it plays;
# reward phasing's use recorded demonstrations.
ASSUMES = {
    ("temporal", "queryable rule"): "a rule to query in any state",
    ("temporal", "act-only"): "its actions as it plays (the paper's assumption)",
    ("reward", "queryable rule"): "a rule to query (the DAgger warm start)",
    ("reward", "act-only"): "recorded demonstrations (the paper's assumption)",
    ("temporal", "none"): "nothing",
    ("reward", "none"): "nothing",
}
# mountaincar-temporal.json predates the `assumes` field; its TP V1 is our default TP, with BC toward the
# clean rule's action on every step (examples/mountaincar_temporal.py: bc_target "rule"). A row's own field
# wins once the file carries one.
ASSUMES_FALLBACK = {("mountaincar-temporal.json", "TP V1"): "queryable rule"}

MEASURES = {
    "policy": "policy alone",
    "training": "mean over training",
    "final": "last 10% of training",
}

# file kind -> where the rows are, each measure's key (its per-seed list is key + "_per_seed"), the paper's
# key, the demonstrator's keys (noisy demonstrator, clean rule) and the number format.
KINDS = {
    "pyflags": dict(rows="methods", policy="policy_score", training="mean_training_score",
                    paper="paper_final_score", demo="demonstrator_score", demo_se="demonstrator_score_se",
                    rule="clean_rule_score", fmt="+.3f", paper_fmt="+g", method="temporal"),
    "fetch-temporal": dict(rows="rows", policy="policy_step_success", training="mean_training_success",
                           paper=None, demo="demonstrator_step_success", demo_se=None,
                           rule="rule_step_success", fmt=".3f", paper_fmt="g", method="temporal"),
    "fetch-reward": dict(rows="methods", final="final_success", training="mean_training_success",
                         paper="paper_final_success", demo="demonstrator_success", demo_se="demonstrator_success_se",
                         rule=None, paper_demo="paper_demonstrator_success", fmt=".3f", paper_fmt="g",
                         method="reward"),
    "mountaincar": dict(rows="rows", policy="policy_return", paper=None, demo="demonstrator_return",
                        demo_se="demonstrator_return_se", rule=None, fmt=".1f", paper_fmt="g", method="temporal"),
}

DEMONSTRATOR = "demonstrator"  # a comparison with the noisy demonstrator itself, not another row

# The table's rows, in order: (file, kind, env, row, measure, label, compared row, its label).
ROWS = [
    ("pyflags-temporal.json", "pyflags", "`pyflags`", "TP V1", "policy",
     "TP V1, our default (+ BC toward the rule on every step)", "PPO + BC", "PPO + the same BC term, no curriculum"),
    ("pyflags-temporal.json", "pyflags", "`pyflags`", "TP V1", "training",
     "TP V1, our default", "PPO + BC", "PPO + the same BC term, no curriculum"),
    ("pyflags-temporal.json", "pyflags", "`pyflags`", "TP act-only", "policy",
     "TP, BC on the demonstrator's own steps", "BC then PPO", "BC on its steps, then PPO, no curriculum"),
    ("pyflags-temporal.json", "pyflags", "`pyflags`", "TP V1 appendix", "policy",
     "TP V1 as the appendix states it", "PPO", "PPO from scratch"),
    ("fetch-temporal-pick-and-place.json", "fetch-temporal", "`fetch-pick-and-place`", "TP V1", "policy",
     "TP V1, our default", "PPO + BC", "PPO + the same BC term, no curriculum"),
    ("fetch-temporal-pick-and-place.json", "fetch-temporal", "`fetch-pick-and-place`", "TP V1", "training",
     "TP V1, our default", "PPO + BC", "PPO + the same BC term, no curriculum"),
    ("fetch-temporal-pick-and-place.json", "fetch-temporal", "`fetch-pick-and-place`", "TP act-only", "policy",
     "TP, BC on the demonstrator's own steps", DEMONSTRATOR, "the demonstrator it learned from"),
    ("fetch-reward-pick-and-place.json", "fetch-reward", "`fetch-pick-and-place`", "RP V1", "final",
     "RP V1 from a BC + DAgger warm start", "PPO (warm start)", "PPO from the same warm start"),
    ("fetch-reward-pick-and-place.json", "fetch-reward", "`fetch-pick-and-place`", "RP V1 appendix", "final",
     "RP V1 as the appendix states it, from scratch", "PPO", "PPO from scratch"),
    ("fetch-reward-slide.json", "fetch-reward", "`fetch-slide`", "RP V1", "final",
     "RP V1 from a BC + DAgger warm start", "PPO (warm start)", "PPO from the same warm start"),
    ("mountaincar-temporal.json", "mountaincar", "MountainCar (your own env, `examples/`)", "TP V1", "policy",
     "TP V1, our default", "PPO", "PPO from scratch"),
]

NOTES = (
    "Measured: *policy alone*, the trained policy playing by itself after training (PyFlags: game score per "
    "{pyflags_horizon}-step episode, captures minus conceded; Fetch: per-step success, the share of steps with the "
    "object at the goal; MountainCar: episode return); *mean over training*, the mean over every training episode, "
    "the cost of learning; *last 10% of training*, the training per-step success at the end. "
    "± is the standard error over seeds; *difference* is ours minus the compared row, ± the standard error of "
    "the difference, and it says **above** or **below** only beyond 2 s.e. Each env's first line names the "
    "noisy demonstrator that temporal phasing mixes with and the clean rule it is a noisy copy of, or for reward "
    "phasing the rule player that records the demonstrations (in brackets the paper's). "
    "*Paper*: the end of the paper's curves (Figures A.2, A.4, A.5); "
    "where it shows none, —; the paper trains each variant from scratch on the demonstrator's actions alone, "
    "so its number stands beside each of our rows of that variant. † The paper's PyFlags games are twenty "
    "times longer and its score is their sum: compare signs only. Built by `python docs/readme_table.py --write` from "
    "{files}; commands and full tables: [docs/results.md](docs/results.md)."
)


def load(name: str) -> dict:
    return json.loads((RESULTS / name).read_text())


def _se(values: list[float]) -> float:
    return statistics.stdev(values) / math.sqrt(len(values)) if len(values) > 1 else 0.0


def _steps(doc: dict, row: dict) -> int | None:
    for key in ("env_steps_per_seed", "on_policy_steps_per_seed", "steps_per_seed"):
        if isinstance(row.get(key), (int, float)):
            return int(row[key])
        if isinstance(doc.get(key), (int, float)):
            return int(doc[key])
    found = re.search(r"--steps (\d+)", doc.get("command", ""))
    return int(found.group(1)) if found else None


def _millions(steps: int) -> str:
    return f"{steps / 1e6:.1f}M" if steps >= 1_000_000 else f"{round(steps / 1e3)}k"


def _fmt(value: float, spec: str) -> str:
    """format(), with a zero that rounds from below printed without its minus ("-0.000" -> "+0.000")."""
    text = format(value, spec)
    return format(0.0, spec) if float(text) == 0.0 else text


def measure(doc: dict, kind: str, row: str, what: str) -> tuple[float, float, int]:
    """A row's mean (as the JSON gives it), its standard error over seeds (from the per-seed values) and the
    number of seeds."""
    spec = KINDS[kind]
    entry = doc[spec["rows"]][row]
    key = spec[what]
    per_seed = entry[f"{key}_per_seed"]
    return entry[key], _se(per_seed), len(per_seed)


def demonstrator(doc: dict, kind: str) -> tuple[float, float]:
    spec = KINDS[kind]
    se = doc.get(spec["demo_se"]) if spec.get("demo_se") else None
    return doc[spec["demo"]], (se or 0.0)


def _group(doc: dict, kind: str, env: str, entry: dict, seeds: int) -> str:
    """The row that opens an env's rows: seeds, env steps per seed and the demonstrator's score."""
    spec, fmt = KINDS[kind], KINDS[kind]["fmt"]
    steps = _steps(doc, entry)
    phasing = "reward phasing" if kind == "fetch-reward" else "temporal phasing"
    text = f"**{env}**, {phasing}: {seeds} seeds" + (f" × {_millions(steps)} env steps each" if steps else "")
    demo = _fmt(doc[spec["demo"]], fmt)
    if kind == "fetch-reward":
        text += f"; rule player {demo}"
    else:
        text += f"; demonstrator {demo}"
    if spec.get("rule"):
        text += f", clean rule {_fmt(doc[spec['rule']], fmt)}"
    if spec.get("paper_demo") and doc.get(spec["paper_demo"]) is not None:
        text += f" (paper {format(doc[spec['paper_demo']], spec['paper_fmt'])})"
    return text


def paper_value(doc: dict, kind: str, row: str) -> float | None:
    """The paper's number for a row, as its JSON gives it. The paper trains each variant once, from scratch on
    the demonstrator's actions; a JSON that sets its value beside our row of that variant ("RP V1") and not
    beside our appendix-faithful one ("RP V1 appendix") lends it to the latter too."""
    spec = KINDS[kind]
    if not spec.get("paper"):
        return None
    rows = doc[spec["rows"]]
    value = rows[row].get(spec["paper"])
    if value is None and row.endswith(" appendix"):
        value = rows.get(row.removesuffix(" appendix"), {}).get(spec["paper"])
    return value


def build_rows() -> list[list[str]]:
    """The table's rows: a group row (first cell only) before each file's rows, then one row per ROWS entry."""
    table, last = [], None
    for name, kind, env, row, what, label, versus, versus_label in ROWS:
        doc, spec = load(name), KINDS[kind]
        entry = doc[spec["rows"]][row]
        fmt, plain = spec["fmt"], spec["fmt"].lstrip("+")
        mean, se, seeds = measure(doc, kind, row, what)
        if name != last:
            table.append([_group(doc, kind, env, entry, seeds)] + [""] * (len(HEAD) - 1))
            last = name
        assumes = entry.get("assumes") or ASSUMES_FALLBACK[(name, row)]
        paper = paper_value(doc, kind, row) if what != "training" else None
        paper_text = "—" if paper is None else format(paper, spec["paper_fmt"])
        paper_text += " †" if paper is not None and kind == "pyflags" else ""
        if versus == DEMONSTRATOR:
            other, other_se = demonstrator(doc, kind)
        else:
            other, other_se, _ = measure(doc, kind, versus, what)
        diff, diff_se = mean - other, math.hypot(se, other_se)
        diff_text = _fmt(diff, fmt if fmt.startswith("+") else "+" + fmt)
        if diff_se > 0 and abs(diff) >= 2 * diff_se:
            word = "**above**" if diff > 0 else "**below**"
        elif float(diff_text) == 0.0:
            word = "level"
        else:
            word = ("higher" if diff > 0 else "lower") + ", within 2 s.e."
        table.append([
            label, ASSUMES[(spec["method"], assumes)], MEASURES[what],
            f"**{_fmt(mean, fmt)}** ± {format(se, plain)}", paper_text,
            f"{versus_label}: {_fmt(other, fmt)}", f"{diff_text} ± {format(diff_se, plain)}: {word}",
        ])
    return table


HEAD = ["method", "needs of the demonstrator", "measured", "ours", "paper", "compared with", "difference"]


def table() -> str:
    """The Markdown block that goes between the markers (the markers excluded)."""
    lines = ["| " + " | ".join(HEAD) + " |", "|" + "---|" * len(HEAD)]
    lines += ["| " + " | ".join(cells) + " |" for cells in build_rows()]
    files = ", ".join(f"`docs/results/{n}`" for n in dict.fromkeys(r[0] for r in ROWS))
    notes = NOTES.format(pyflags_horizon=f"{load('pyflags-temporal.json')['horizon']:,}", files=files)
    notes = textwrap.fill(notes, width=110, break_long_words=False, break_on_hyphens=False)
    return "\n".join(lines) + "\n\n" + notes


def block(readme: str) -> str:
    """The text between the markers of `readme` (ValueError if they are missing)."""
    start, end = readme.index(BEGIN) + len(BEGIN), readme.index(END)
    return readme[start:end].strip("\n")


def write(path: Path = README) -> bool:
    text = path.read_text()
    start, end = text.index(BEGIN) + len(BEGIN), text.index(END)
    new = text[:start] + "\n" + table() + "\n" + text[end:]
    if new != text:
        path.write_text(new)
    return new != text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="rewrite the block between the markers in README.md")
    args = parser.parse_args(argv)
    if args.write:
        print("README.md rewritten" if write() else "README.md already current")
    else:
        print(table())
    return 0


if __name__ == "__main__":
    sys.exit(main())
