"""Write tests/golden/metrics/<run>.csv: a few iterations of every method on every env at smoke size, the
metrics.csv that `jaxphase train` writes (wall_s dropped, the one column that is not a result).

Written from the code before issue 39's redesign (commit 08416fa: `git worktree add /tmp/before 08416fa`, copy
this file to /tmp/before/tests/golden/, then `cd /tmp/before && python tests/golden/write_metrics.py` and copy the
files back); test_golden_metrics.py trains the same runs with today's code in a fresh process with the same clean
environment and compares the files. Rerun only when a change is meant to change numbers.

Both sides compile with GOLDEN_XLA_FLAGS, the test suite's fast-compile flags (LLVM at -O0), whatever the caller's
XLA_FLAGS: the 14 runs are almost all compile time (alone on 2 cores, 2026-12-25: 87 s, 96 s of CPU, at -O0
against 152 s, 221 s of CPU, at full optimisation). The fixtures were rewritten so from 08416fa that day; those written
at full optimisation, which today's code matched value for value on the CPU kind that wrote them, are in git
history (tests/golden/metrics at commit ba0e8ef). Rewritten again from 08416fa on 2026-12-25 (fourth session) when
the suite's flags gained XLA:CPU's FAST_COMPILE preset: it rounds floats in the last digits differently (with the
old fixtures, 2 of the 14 runs failed the check: a return 2e-7 apart, one demo state of 64 classified apart); the
earlier ones are at commit 06eb921.
"""

from __future__ import annotations

import csv
import io
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"
OUT = Path(__file__).with_name("metrics")

ON_POLICY = ["network.hidden=[16, 16]", "ppo.num_envs=4", "ppo.unroll_length=16", "ppo.num_minibatches=2",
             "ppo.update_epochs=1", "ppo.total_steps=192", "run.seeds=2", "run.chunk_iterations=3",
             "run.checkpoint_every=1", "run.eval_episodes=1"]
PYFLAGS = ["env.horizon=24", "temporal.window=2"]
REWARD = ["reward.disc_hidden=[8]", "reward.demo_episodes=2", "reward.disc_minibatches=2", "reward.disc_epochs=1",
          "reward.alpha=0.25", "reward.update_every=1"]
OFF_POLICY = ["offpolicy.hidden=[16, 16]", "offpolicy.num_envs=2", "offpolicy.updates=2", "offpolicy.batch_size=16",
              "offpolicy.buffer_size=512", "run.seeds=2", "run.chunk_iterations=2", "run.checkpoint_every=1",
              "run.eval_episodes=1"]
HER = ["her.demo_episodes=2", "her.demo_batch_size=8"]
SAIL = ["sail.demo_episodes=2", "sail.demo_buffer_size=128", "sail.teacher_batch_size=8", "sail.disc_hidden=[8]",
        "sail.disc_steps=1"]

# run name -> (preset, overrides): every method of jaxphase train on every env it ran on before the redesign
RUNS: dict[str, tuple[str, list[str]]] = {
    "ppo-pyflags": ("pyflags/ppo_cpu.yaml", ON_POLICY + PYFLAGS),
    "temporal-pyflags": ("pyflags/temporal_cpu.yaml", ON_POLICY + PYFLAGS + ["temporal.threshold=-100"]),
    "temporal-appendix-v2-pyflags": ("pyflags/temporal_v2_cpu.yaml", ON_POLICY + PYFLAGS + [
        "temporal.threshold=-100", "temporal.demo_loss=is", "temporal.bc_target=taken", "temporal.imitation_steps=demo",
        "temporal.imitation_coef=0.1", "temporal.demo_q=constant", "temporal.demo_noise_mode=per_step",
        "temporal.demo_jitter=0"]),
    "reward-pyflags": ("pyflags/reward_cpu.yaml", ON_POLICY + PYFLAGS + REWARD),
    "rnd-pyflags": ("pyflags/rnd_cpu.yaml", ON_POLICY + PYFLAGS),
    "her-demos-pyflags": ("pyflags/her_demos_cpu.yaml", OFF_POLICY + HER + ["env.horizon=24", "offpolicy.total_steps=96"]),
    "sail-pyflags": ("pyflags/sail_cpu.yaml", OFF_POLICY + SAIL + ["env.horizon=24", "offpolicy.total_steps=96"]),
    "ppo-pyflags-reach": ("pyflags-reach/ppo.yaml", ON_POLICY + ["env.horizon=24"]),
    "ppo-fetch-pick-and-place": ("fetch-pick-and-place/ppo_cpu.yaml", ON_POLICY),
    "reward-fetch-pick-and-place": ("fetch-pick-and-place/reward_cpu.yaml", ON_POLICY + REWARD),
    "rnd-fetch-pick-and-place": ("fetch-pick-and-place/rnd_cpu.yaml", ON_POLICY),
    "her-demos-fetch-pick-and-place": ("fetch-pick-and-place/her_demos_cpu.yaml", OFF_POLICY + HER + ["offpolicy.total_steps=200"]),
    "sail-fetch-pick-and-place": ("fetch-pick-and-place/sail_cpu.yaml", OFF_POLICY + SAIL + ["offpolicy.total_steps=200"]),
    "reward-fetch-slide": ("fetch-slide/reward_v2_cpu.yaml", ON_POLICY + REWARD),
}


# the preset folders' names at 08416fa, before issue 40 named them as their envs (for the writer run there)
FOLDERS_BEFORE = {"pyflags-reach": "pyflags_reach", "fetch-pick-and-place": "fetch_pick_and_place",
                  "fetch-slide": "fetch_slide"}
# XLA_FLAGS of every golden run, writer and check alike: tests/conftest.py's FAST_COMPILE_FLAGS (test_golden_metrics
# checks they are equal); envs.fetch adds its fusion flag to them on import
GOLDEN_XLA_FLAGS = "--xla_llvm_disable_expensive_passes=true --xla_backend_optimization_level=0 --xla_cpu_opt_preset=FAST_COMPILE"


def preset_path(preset: str) -> Path:
    path = CONFIGS / preset
    folder, _, rest = preset.partition("/")
    return path if path.exists() else CONFIGS / FOLDERS_BEFORE.get(folder, folder) / rest


def train(name: str, out: Path) -> str:
    """The run's metrics.csv as text, without wall_s."""
    from jaxphase.config import load_config
    from jaxphase.driver import run_training

    preset, overrides = RUNS[name]
    run_training(load_config(preset_path(preset), overrides), out / name, show_progress=False)
    with open(out / name / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    fields = [k for k in rows[0] if k != "wall_s"]
    text = io.StringIO()
    writer = csv.DictWriter(text, fields, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return text.getvalue()


def clean_env(environ: dict) -> dict:
    """The environment a golden run gets: GOLDEN_XLA_FLAGS instead of the caller's XLA flags, so every run
    compiles alike (a pytest worker may hold other tests' flags; XLA's float results differ in the last digits
    between them)."""
    env = {k: v for k, v in environ.items() if k not in ("XLA_FLAGS", "JAXPHASE_XLA_FLAGS", "JAXPHASE_CPU_DEVICES")}
    return {**env, "XLA_FLAGS": GOLDEN_XLA_FLAGS}


if __name__ == "__main__":
    # Run as a fresh process with clean_env() (set here too, for the writer run by hand): envs.fetch first, so
    # its XLA:CPU flag is set before anything computes, in the writer and in the check alike.
    import os

    kept = clean_env(dict(os.environ))
    os.environ.clear()
    os.environ.update(kept)
    sys.path.insert(0, str(ROOT))
    import envs.fetch  # noqa: F401

    args = sys.argv[1:]
    out = OUT
    if args[:1] == ["--out"]:
        out, args = Path(args[1]), args[2:]
    names = args or list(RUNS)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            (out / f"{name}.csv").write_text(train(name, Path(tmp)))
            print(f"{out / name}.csv", flush=True)
