"""`jaxphase reproduce fetch-temporal` (issue 39: temporal phasing on Fetch, a cell the paper left empty) at smoke
size: every row trains (TP V1, PPO + BC, TP act-only, PPO), the policy alone and the demonstrators are measured,
and the JSON has the named keys; the curriculum's effect is the hand-computed difference."""

from __future__ import annotations

import json

import numpy as np

from jaxphase.cli import main
from jaxphase.reproduce.fetch_temporal import curriculum_effect


def test_fetch_temporal_smoke_writes_its_rows_and_json(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["reproduce", "fetch-temporal", "--env", "fetch-pick-and-place", "--scale", "smoke", "--seeds", "2",
                 "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "fetch-temporal-pick-and-place-smoke.json").read_text())
    assert list(summary["rows"]) == ["TP V1", "PPO + BC", "TP act-only", "PPO"]
    assert {n: r["assumes"] for n, r in summary["rows"].items()} == {
        "TP V1": "queryable rule", "PPO + BC": "queryable rule", "TP act-only": "act-only", "PPO": "none"}
    for name, row in summary["rows"].items():
        assert 0.0 <= row["policy_step_success"] <= 1.0 and len(row["policy_step_success_per_seed"]) == 2
        assert 0 <= row["seeds_at_beta_1"] <= 2 and np.isfinite(row["mean_training_success"])
    assert summary["rows"]["PPO"]["seeds_at_beta_1"] == 2  # no phasing: beta counts as 1
    assert summary["rows"]["PPO + BC"]["final_beta_per_seed"] == [1.0, 1.0]  # beta 1 from the first step
    for tp in ("TP V1", "TP act-only"):  # 3 updates: no window has passed yet
        assert summary["rows"][tp]["final_beta_per_seed"] == [0.0, 0.0]
    assert summary["curriculum_effect"] == curriculum_effect(summary["rows"]["TP V1"], summary["rows"]["PPO + BC"])
    assert 0.0 <= summary["demonstrator_step_success"] <= 1.0 and summary["demonstrator_return_se"] >= 0
    assert summary["rule_step_success"] > summary["demonstrator_step_success"] - 0.1
    assert main(["reproduce", "fetch-temporal", "--rows", "PPO", "--out", str(out)]) == 2


def test_curriculum_effect_is_the_difference_with_its_standard_error():
    tp = {"policy_step_success": 0.5, "policy_step_success_per_seed": [0.4, 0.6],
          "mean_training_success": 0.3, "mean_training_success_per_seed": [0.3, 0.3]}
    bc = {"policy_step_success": 0.45, "policy_step_success_per_seed": [0.45, 0.45],
          "mean_training_success": 0.1, "mean_training_success_per_seed": [0.0, 0.2]}
    e = curriculum_effect(tp, bc)
    # s.e. of two seeds [a, b] is |a - b| / 2; the difference's s.e. is the root of the sum of squares
    assert np.isclose(e["policy_step_success"], 0.05) and np.isclose(e["policy_step_success_se"], 0.1)
    assert np.isclose(e["mean_training_success"], 0.2) and np.isclose(e["mean_training_success_se"], 0.1)
