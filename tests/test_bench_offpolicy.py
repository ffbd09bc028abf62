"""`jaxphase bench offpolicy`: argument checks and the table, without training anything (no JAX run)."""

from __future__ import annotations

import pytest

from jaxphase.bench import offpolicy as bench
from jaxphase.cli import main


@pytest.mark.parametrize("steps", ["150", "100", "0", "-200", "abc", "1e4"])
def test_bad_steps_exit_2_with_one_line(steps, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["bench", "offpolicy", "--steps", steps])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--steps" in err and "Traceback" not in err


def test_steps_rules():
    assert bench.check_steps(10_000) is None and bench.check_steps(200) is None
    assert "multiple of 100" in bench.check_steps(250)
    assert "at least 200" in bench.check_steps(100)
    assert bench.steps_arg("10_000") == 10_000
    with pytest.raises(ValueError, match="steps"):
        bench.bench_offpolicy(steps=150, progress=None)
    # chunks of 10 iterations where they divide the run into >= 2, else the largest that does
    assert [bench.chunk_iterations(i) for i in (100, 20, 15, 10, 4, 3, 2)] == [10, 10, 5, 5, 2, 1, 1]


def test_flops_per_update_by_hand():
    actor = 2 * (31 * 256 + 256 * 256 * 2 + 256 * 4)
    critic = 2 * (35 * 256 + 256 * 256 * 2 + 256 * 1)
    assert bench.flops_per_update() == 256 * (4 * actor + 6 * critic) == 717_750_272


def _result(sb3: bool, profile: bool) -> dict:
    ours = {"sps": 300.0, "eval_success": 0.05, "train_success": 0.1, "compile_s": 5.0, "setup_s": 4.0}
    other = {"sps": 100.0, "eval_success": 0.0, "train_success": float("nan")}
    r = {"steps": 10_000, "eval_episodes": 20, "flops_per_update": bench.flops_per_update(), "ours": ours,
         "sb3": other if sb3 else None, "ours_vs_sb3_sps": 3.0 if sb3 else None}
    if profile:
        ours.update({"update_ms": 7.0, "rollout_ms": 80.0, "updates1_sps": 1200.0, "update_gflops": 102.5,
                     "update_peak_fraction": 0.75})
        r["jax_matmul_peak_gflops"] = 137.0
        if sb3:
            other.update({"update_ms": 12.0, "sample_ms": 3.0, "rollout_ms": 400.0, "update_gflops": 60.0,
                          "update_peak_fraction": 0.4})
            r["torch_matmul_peak_gflops"] = 150.0
    return r


def test_format_table_rows_ratio_and_missing_cells():
    text = bench.format_table(_result(sb3=True, profile=True))
    lines = text.splitlines()
    assert lines[2].split() == ["ours", "300", "0.05", "0.10", "7.00", "80"]
    assert lines[3].split() == ["sb3", "100", "0.00", "-", "12.00", "400"]  # NaN success (no episode) -> "-"
    assert "ours / sb3 SPS: 3.00x" in text and "75% of JAX's" in text and "40% of torch's" in text
    assert "HER sampling 3.00 ms of its 12.00 ms" in text
    bare = bench.format_table(_result(sb3=False, profile=False))
    assert bare.splitlines()[3].split() == ["sb3", "-", "-", "-", "-", "-"]
    assert "ours / sb3 SPS: -x" in bare and "GFLOP/s" not in bare
