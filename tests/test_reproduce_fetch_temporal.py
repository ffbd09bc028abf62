"""`jaxphase reproduce fetch-temporal` (issue 39: temporal phasing on Fetch, a cell the paper left empty) at smoke
size: both rows train, the policy alone and the demonstrators are measured, and the JSON has the named keys."""

from __future__ import annotations

import json

import numpy as np

from jaxphase.cli import main


def test_fetch_temporal_smoke_writes_its_rows_and_json(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["reproduce", "fetch-temporal", "--env", "pick-and-place", "--scale", "smoke", "--seeds", "2",
                 "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "fetch-temporal-pick-and-place-smoke.json").read_text())
    assert set(summary["rows"]) == {"TP V1", "PPO"}
    for name, row in summary["rows"].items():
        assert 0.0 <= row["policy_step_success"] <= 1.0 and len(row["policy_step_success_per_seed"]) == 2
        assert 0 <= row["seeds_at_beta_1"] <= 2 and np.isfinite(row["mean_training_success"])
    assert summary["rows"]["PPO"]["seeds_at_beta_1"] == 2  # no phasing: beta counts as 1
    assert summary["rows"]["TP V1"]["final_beta_per_seed"] == [0.0, 0.0]  # 3 updates: no window has passed yet
    assert 0.0 <= summary["demonstrator_step_success"] <= 1.0 and summary["demonstrator_return_se"] >= 0
    assert summary["rule_step_success"] > summary["demonstrator_step_success"] - 0.1
    assert main(["reproduce", "fetch-temporal", "--rows", "PPO", "--out", str(out)]) == 2
