"""The committed results in docs/results carry the fields that the issues name and that readers and checks use.

Each file is written by its command (docs/results.md names it); this test only reads them, so a result file
copied from an older run that lacks a column fails here instead of in a reader's script."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"
ASSUMPTIONS = {"act-only", "queryable rule", "none"}


def _load(name: str) -> dict:
    return json.loads((RESULTS / name).read_text())


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)


def test_pyflags_temporal_rows_name_their_assumption_and_scores():
    d = _load("pyflags-temporal.json")
    assert _finite(d["clean_rule_score"]) and _finite(d["clean_rule_score_se"])
    for name, row in d["methods"].items():
        assert row["assumes"] in ASSUMPTIONS, name
        for key in ("mean_training_score", "mean_training_score_se", "policy_score", "policy_score_se"):
            assert _finite(row[key]), (name, key)
    imitation = [n for n, r in d["methods"].items() if n.startswith("PPO") and r["assumes"] == "queryable rule"]
    assert imitation, "the row of PPO plus the imitation term starts with 'PPO'"


@pytest.mark.parametrize("task", ["pick-and-place", "slide"])
def test_fetch_reward_rows_carry_assumption_and_training_success(task):
    d = _load(f"fetch-reward-{task}.json")
    assert d["rows_pending"] == [] and {"BC + DAgger (warm start)", "BC"} <= set(d["methods"])
    for name, row in d["methods"].items():
        assert row["assumes"] in ASSUMPTIONS, name
        assert 0.0 <= row["mean_training_success"] <= 1.0, name
        assert 0.0 <= row["final_success"] <= 1.0 and len(row["final_success_per_seed"]) == d["seeds"], name


@pytest.mark.parametrize("task", ["pick-and-place", "slide"])
def test_fetch_temporal_rows_carry_policy_success_and_beta_1_seeds(task):
    d = _load(f"fetch-temporal-{task}.json")
    assert _finite(d["demonstrator_return"]) and _finite(d["demonstrator_return_se"])
    for name, row in d["rows"].items():
        assert 0.0 <= row["policy_step_success"] <= 1.0 and 0 <= row["seeds_at_beta_1"] <= d["seeds"], name
        assert 0.0 <= row["mean_training_success"] <= 1.0, name


def test_mountaincar_rows_carry_return_and_goal_rate():
    d = _load("mountaincar-temporal.json")
    assert _finite(d["demonstrator_return"]) and _finite(d["demonstrator_return_se"])
    for name, row in d["rows"].items():
        assert _finite(row["policy_return"]) and _finite(row["policy_return_se"]), name
        assert 0.0 <= row["policy_goal_rate"] <= 1.0, name
