"""Training logs: a CSV file (one row per iteration and seed) and TensorBoard scalars (mean over seeds)."""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

import numpy as np

COLUMNS = ("iteration", "env_steps", "seed", "episode_return", "episode_score", "episode_success", "episodes",
           "loss", "pg_loss", "v_loss", "entropy", "approx_kl", "grad_norm", "beta", "w_r", "window_score",
           "phase_episodes", "rl_fraction", "is_loss", "demo_log_rho", "step_success", "target_reward", "w",
           "dense_reward", "blended_reward", "disc_loss", "disc_acc_policy", "disc_acc_demo", "disc_active",
           "learning_rate", "ent_coef", "imitation_loss", "rule_distance", "fire_gap", "disc_grad_penalty",
           "imitation_scale",
           # the off-policy learners (jaxphase.offpolicy)
           "critic_loss", "actor_loss", "bc_loss", "q_filter_kept", "q_mean", "target_mean", "teacher_entered",
           "teacher_episodes", "teacher_mean_return",
           # RND (jaxphase.rnd)
           "int_reward", "int_reward_normalised", "int_return_std", "predictor_loss", "v_loss_ext", "v_loss_int",
           # seconds of training since the run began, summed over the processes that trained it (--resume)
           "wall_s")


def summary_writer_class() -> type:
    """tensorboardX's SummaryWriter, imported without torch. tensorboardX imports torch whenever it is installed
    (the dev extra installs it, for Stable-Baselines3) only to accept torch tensors; we log Python floats, and
    the import costs every training process about 2 s (`python -X importtime`). Where torch is already imported
    (a user's SB3 session) tensorboardX sees it as usual."""
    if "tensorboardX" in sys.modules or "torch" in sys.modules:
        from tensorboardX import SummaryWriter
        return SummaryWriter
    sys.modules["torch"] = None  # `import torch` raises ImportError while this is set
    try:
        from tensorboardX import SummaryWriter
    finally:
        del sys.modules["torch"]
    return SummaryWriter


class RunLog:
    def __init__(self, out: Path, resume: bool, extra_columns: tuple[str, ...] = ()):
        """`extra_columns`: metrics of a method of your own (`MethodRecord.log_metrics`), logged before wall_s."""
        self.columns = COLUMNS[:-1] + tuple(c for c in extra_columns if c not in COLUMNS) + COLUMNS[-1:]
        self.path = out / "metrics.csv"
        fresh = not (resume and self.path.exists())
        self._file = self.path.open("w" if fresh else "a", newline="")
        self._csv = csv.DictWriter(self._file, fieldnames=self.columns)
        if fresh:
            self._csv.writeheader()
        self._tb = summary_writer_class()(str(out / "tb"))

    def truncate_after(self, iteration: int) -> float:
        """Drop rows past `iteration` (written after the checkpoint we resume from); returns the kept rows'
        `wall_s`, the training time so far, which the resumed process adds its own to."""
        self._file.close()
        rows = [r for r in csv.DictReader(self.path.open()) if int(r["iteration"]) <= iteration]
        with self.path.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=self.columns)
            w.writeheader()
            w.writerows(rows)
        self._file = self.path.open("a", newline="")
        self._csv = csv.DictWriter(self._file, fieldnames=self.columns)
        return max((float(r["wall_s"]) for r in rows if r.get("wall_s")), default=0.0)

    def write(self, first_iteration: int, batch: int, metrics: dict, wall_s: float) -> None:
        """metrics: arrays of shape (seeds, iterations)."""
        seeds, iters = np.shape(metrics["loss"])
        for j in range(iters):
            it = first_iteration + j + 1
            for s in range(seeds):
                row = {k: float(metrics[k][s, j]) for k in self.columns if k in metrics}
                self._csv.writerow({"iteration": it, "env_steps": it * batch, "seed": s, "wall_s": round(wall_s, 3),
                                    **row})
            for k in ("episode_return", "episode_score", "episode_success", "loss", "entropy", "approx_kl", "beta",
                      "w_r", "rl_fraction", "is_loss", "demo_log_rho", "rule_distance", "step_success", "dense_reward", "disc_loss",
                      "disc_acc_policy", "disc_acc_demo", "learning_rate"):
                if k not in metrics:
                    continue
                v = np.nanmean(metrics[k][:, j]) if not np.all(np.isnan(metrics[k][:, j])) else math.nan
                if not math.isnan(v):
                    self._tb.add_scalar(k, v, it * batch)
        self._file.flush()
        self._tb.flush()

    def close(self) -> None:
        self._file.close()
        self._tb.close()


def read_metrics(path: Path) -> dict[str, np.ndarray]:
    rows = list(csv.DictReader(Path(path).open()))
    # Columns a run of an older version did not write read as NaN.
    if not rows:
        return {}
    # and the columns a method of your own added (after ours, before wall_s)
    columns = COLUMNS + tuple(k for k in rows[0] if k not in COLUMNS)
    return {k: np.array([float(r[k]) if r.get(k) not in ("", None) else np.nan for r in rows]) for k in columns}
