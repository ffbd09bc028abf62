"""`jaxphase reproduce pyflags-temporal`: what the curriculum adds, and Figures A.2 and A.3 of the paper.

By default (CPU scale) it trains the rows of `CURRICULUM`, labelled by what they assume of the demonstrator
(`assumes`: act-only, queryable rule, none; the table groups them so), each TP row beside PPO with the same
imitation term (`COMPARISON`); `--rows all` adds
the paper's variants V2, V3, the authors'-code V1, V1 without IS, V1 with the fixed-step schedule and the
baselines HER + demos and SAIL. Each row is a preset in configs/pyflags/, seeds as one vmap, through the same
driver as `jaxphase train`, so every run has its logs and checkpoints and `--resume` continues an interrupted
reproduction. It measures the demonstrator and the clean rule player on the same protocol, each row's policy
alone at the end and at points on the way (from its checkpoints), the training-time columns (the mean score
over all training episodes, the share below the demonstrator, the steps until the policy alone reaches it),
the issue's targets with their standard errors, and writes one figure, a JSON summary and a Markdown table
(under runs/ unless `--results` says otherwise: `jaxphase.reproduce.outputs`).
The `demo` scale is `make run`'s: TP V1 against PPO, short, for a first look.
"""

from __future__ import annotations

import dataclasses
import json
import math
import platform
import sys
import time
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from jaxphase import method_record
from jaxphase.config import ConfigError, TrainConfig, load_config, load_preset
from jaxphase.evaluate import demonstrator_score, game_score
from jaxphase.logs import read_metrics
from jaxphase.reproduce.outputs import output_dirs, refuse_overwrite

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "pyflags"

HER_DEMOS = method_record.display("her_demos")  # the row of method her_demos: "HER + demos"
# --rows spellings of earlier releases -> today's row names (one release, with a deprecation line)
DEPRECATED_ROWS = {"HER+demos": HER_DEMOS}
# method -> preset stem; the CPU scale adds "_cpu" (PPO at CPU scale: ppo_temporal_cpu.yaml).
METHODS = {
    "TP V1": "temporal",
    "TP V2": "temporal_v2",
    "TP V3": "temporal_v3",
    "TP V1 appendix": "temporal_appendix",
    "TP V1 authors": "temporal_authors",
    "TP no IS": "temporal_no_is",
    "TP fixed step": "temporal_fixed_step",
    "PPO": "ppo",
    HER_DEMOS: "her_demos",
    "SAIL": "sail",
    "RND": "rnd",
    # What the curriculum adds (docs/results.md): rows by what they assume of the demonstrator; CPU presets only.
    "TP act-only": "temporal_act_only",
    "BC then PPO": "bc_ppo",
    "PPO + BC": "ppo_bc",
    "DAgger": "dagger",
    "TP V1 anneal": "temporal_anneal",
    "PPO + BC anneal": "ppo_bc_anneal",
    "TP V1 filtered BC": "temporal_filtered",
    "PPO + filtered BC": "ppo_filtered_bc",
    # Reward phasing on PyFlags, a cell the paper left empty: `--rows "RP V1,PPO"` (not a default row).
    "RP V1": "reward_temporal",
}
BASELINES = (HER_DEMOS, "SAIL", "RND")
# What each row needs of the demonstrator: only its actions while it plays (and q: the paper's assumption),
# a rule that labels any state the policy visits, or nothing.
ACT_ONLY, QUERYABLE, NONE = "act-only", "queryable rule", "none"
CPU_ONLY = ("TP act-only", "BC then PPO", "PPO + BC", "DAgger", "TP V1 anneal", "PPO + BC anneal",
            "TP V1 filtered BC", "PPO + filtered BC", "RP V1")
# The default rows at CPU scale: grouped by what they assume (issue 38), then the rows of the imitation terms
# that step aside, each with its PPO comparison row. `--rows all` adds the paper's variants and baselines.
CURRICULUM = ("TP act-only", "BC then PPO", "TP V1 appendix", "TP V1", "PPO + BC", "DAgger", "PPO", "RND",
              "TP V1 anneal", "PPO + BC anneal", "TP V1 filtered BC", "PPO + filtered BC")
# Each TP row and the row without phasing that has the same imitation term (the curriculum's own effect).
COMPARISON = {"TP V1": "PPO + BC", "TP V1 anneal": "PPO + BC anneal", "TP V1 filtered BC": "PPO + filtered BC"}
SCALES = ("cpu", "paper", "smoke", "demo")
# The methods each scale can train. At paper scale the TP presets are the appendix's, so "TP V1" is it.
SCALE_METHODS = {"cpu": tuple(METHODS), "smoke": tuple(METHODS), "demo": ("TP V1", "PPO"),
                 "paper": tuple(m for m in METHODS if m != "TP V1 appendix" and m not in CPU_ONLY)}
DEFAULT_ROWS = {"cpu": CURRICULUM, "smoke": CURRICULUM, "demo": ("TP V1", "PPO"), "paper": SCALE_METHODS["paper"]}
# smoke: seconds per method, to check the pipeline (tests use it); not a result.
SMOKE = ["env.horizon=64", "network.hidden=[16, 16]", "ppo.num_envs=4", "ppo.unroll_length=32",
         "ppo.num_minibatches=2", "ppo.update_epochs=1", "ppo.total_steps=768", "temporal.window=2",
         "temporal.fixed_interval=3", "run.chunk_iterations=3", "run.checkpoint_every=2"]
# the off-policy baselines' smoke sizes (the PPO keys above do not reach them)
SMOKE_OFFPOLICY = ["env.horizon=64", "offpolicy.hidden=[16, 16]", "offpolicy.num_envs=2", "offpolicy.updates=2",
                   "offpolicy.batch_size=32", "offpolicy.buffer_size=1024", "offpolicy.total_steps=384",
                   "run.chunk_iterations=3", "run.checkpoint_every=2"]
SMOKE_PRETRAIN = ["reward.demo_episodes=2", "pretrain.bc_steps=4", "pretrain.value_steps=4", "pretrain.batch_size=32"]
SMOKE_DEMOS = {HER_DEMOS: ["her.demo_episodes=2", "her.demo_batch_size=8"],
               "SAIL": ["sail.demo_episodes=2", "sail.demo_buffer_size=128", "sail.teacher_batch_size=8",
                        "sail.disc_hidden=[8]", "sail.disc_steps=1"]}
# demo (`make run`): the CPU presets, shorter; a few minutes on 2 cores, compilation included.
DEMO = ["ppo.total_steps=1_200_000", "run.chunk_iterations=10", "run.checkpoint_every=4"]
# The paper's end values (Figures A.2, A.3), for 20,480-step episodes: not comparable in size with shorter ones.
# The paper's V1 (1.6) is the reference of every V1 row: ours, the appendix-faithful and the authors'-code one.
PAPER = {"TP V1": 1.6, "TP V2": -1.3, "TP V3": -2.5, "TP V1 appendix": 1.6, "TP V1 authors": 1.6, "TP no IS": -3.8,
         "TP fixed step": -3.1}


def preset(method: str, scale: str) -> Path:
    stem = METHODS[method]
    if scale != "paper":
        stem = {"PPO": "ppo_temporal_cpu", "RND": "rnd_temporal_cpu"}.get(method, f"{stem}_cpu")
    return CONFIGS / f"{stem}.yaml"


def off_policy(method: str, scale: str) -> bool:
    """Whether a row's preset trains with the off-policy loop (its method record's trainer kind)."""
    return method_record.is_off_policy(load_preset(preset(method, scale))[0].get("method", TrainConfig.method))


def method_config(method: str, scale: str, seeds: int) -> TrainConfig:
    offpolicy = off_policy(method, scale)
    if scale == "smoke" and offpolicy:
        return load_config(preset(method, scale), [f"run.seeds={seeds}"] + SMOKE_OFFPOLICY + SMOKE_DEMOS[method])
    overrides = [f"run.seeds={seeds}"] + {"smoke": SMOKE, "demo": DEMO}.get(scale, [])
    if scale == "smoke" and method in ("BC then PPO", "RP V1"):
        overrides += SMOKE_PRETRAIN
    if scale != "paper" and not offpolicy:
        # every checkpoint kept (a few MB each here): the policy alone is measured at points on the way
        # (`policy_scores_over_training`). Not for the off-policy rows, whose state holds the replay (163 MB a
        # seed), nor at paper scale (1,465 checkpoints a run): there only the last few are kept and measured.
        overrides = overrides + ["run.keep_checkpoints=1000"]
    return load_config(preset(method, scale), overrides)


def assumes(cfg: TrainConfig) -> str:
    """What a row's config needs of the demonstrator: a rule label on states the policy visits (an imitation
    term toward the rule, or DAgger), only its actions (demonstrator steps, recorded demonstrations), or
    nothing. Read from the config, so a row's label follows its preset (the paper's TP is act-only, ours is not)."""
    record = method_record.get(cfg.method)
    if record.assumes is not None:  # the method's own answer (temporal phasing's imitation options, HER, SAIL)
        return record.assumes(cfg)
    if cfg.pretrain.dagger_rounds > 0:
        return QUERYABLE
    return ACT_ONLY if cfg.pretrain.enabled else NONE


# --- measuring ------------------------------------------------------------------------------------------
def policy_score(run: Path, cfg: TrainConfig, episodes: int, seed: int = 54321) -> list[float]:
    """Each seed's final policy alone (beta = 1, actions sampled as in training) on the same protocol."""
    return [float(x) for x in policy_episode_scores(run, cfg, episodes, seed).mean(axis=1)]


ACTION_MODES = ("sampled", "mean", "mean-steering", "mean-fire", "mean-steering-rule-fire", "rule-steering-mean-fire")


def policy_episode_scores(run: Path, cfg: TrainConfig, episodes: int, seed: int = 54321,
                          actions: str = "sampled", trainer: Any = None) -> np.ndarray:
    """(seeds, episodes) game scores of each seed's final policy alone (beta = 1). `actions`: "sampled" as in
    training (the reported score), "mean" the most likely action, "mean-steering" / "mean-fire" the most likely
    value of those dims and the others sampled (where the policy's noise costs), and the most likely action
    with the rule player's fire or steering put in (which of the policy's decisions costs most; PyFlags only;
    benchmarks/policy_noise.py). `trainer`: the run's `make_trainer(cfg)` where the caller has one."""
    evaluator = PolicyEvaluator(cfg, episodes, seed, actions, trainer)
    return evaluator.scores(evaluator.restore(run))


class PolicyEvaluator:
    """Each seed's policy alone (beta = 1) on `episodes` episodes of the training protocol, from a run's
    checkpoints: compiled once, then applied to any checkpoint of the run (`restore(run, step)`). `trainer`:
    `make_trainer(cfg)`, made here when not given (one trainer can serve several evaluators of a run)."""

    def __init__(self, cfg: TrainConfig, episodes: int, seed: int = 54321, actions: str = "sampled",
                 trainer: Any = None):
        if actions not in ACTION_MODES:
            raise ValueError(f"actions must be one of {', '.join(ACTION_MODES)}, got {actions!r}")
        from jaxphase.runs import make_trainer, seed_keys

        self.cfg = cfg
        self.trainer = trainer = make_trainer(cfg) if trainer is None else trainer
        self.like = jax.eval_shape(trainer.init_seeds, seed_keys(0, cfg.run.seeds))
        self.offpolicy = not trainer.stochastic_policy  # the off-policy learners' actor: played as it is
        keys = jax.random.split(jax.random.PRNGKey(seed), episodes)
        episode = _policy_episode(trainer, cfg, actions, self.offpolicy)
        self._scores = jax.jit(jax.vmap(lambda m: jax.vmap(lambda k: episode(m, k))(keys)))

    def restore(self, run: Path, step: int | None = None):
        """The batched train state of checkpoint `step` of `run` (the newest when None)."""
        from jaxphase.checkpoint import Checkpoints

        ckpts = Checkpoints(Path(run) / "checkpoints", keep=1000)
        try:
            if step is None:
                restored = ckpts.restore_latest(self.like)
                if restored is None:
                    raise ConfigError(f"{run}: no checkpoint to evaluate")
                return restored[1]
            return ckpts.restore(step, self.like)
        finally:
            ckpts.close()

    def scores(self, state) -> np.ndarray:
        models = self.trainer.policy_model(state)
        return np.asarray(self._scores(models), dtype=float)


def _policy_episode(trainer, cfg: TrainConfig, actions: str, offpolicy: bool):
    from jaxphase import distributions

    env, spec = trainer.env, trainer.action_spec

    def episode(model, key):
        def act(s, k):
            if offpolicy:
                return trainer.act_with(model, s.obs, k)
            means, log_std, logits, _ = trainer.apply(model, s.obs)[:4]
            drawn = distributions.sample(k, means, log_std, logits)
            steering = np.arange(drawn.shape[-1]) < means.shape[-1]
            if actions in ("mean", "mean-steering", "mean-fire"):
                use_mode = {"mean": np.ones_like(steering), "mean-steering": steering, "mean-fire": ~steering}[actions]
                drawn = jnp.where(use_mode, distributions.mode(means, log_std, logits), drawn)
            played = distributions.to_env(drawn, spec)
            if actions.startswith("mean-steering-rule") or actions.startswith("rule-steering"):
                best = distributions.to_env(distributions.mode(means, log_std, logits), spec)
                rule = env.rule_action(s)
                played = jnp.where(steering, best, rule) if actions.startswith("mean") else jnp.where(steering, rule, best)
            return played

        return game_score(env, act, cfg.env.horizon, key)

    return episode


def evaluation_points(steps: list[int], points: int) -> list[int]:
    """Up to `points` checkpoint steps spread evenly over `steps` (sorted), the last always among them."""
    if len(steps) <= points:
        return list(steps)
    idx = np.unique(np.round(np.linspace(0, len(steps) - 1, points)).astype(int))
    return [steps[i] for i in idx]


def policy_scores_over_training(run: Path, cfg: TrainConfig, episodes: int, points: int = 8,
                                seed: int = 54321, trainer: Any = None) -> dict:
    """The policy alone at up to `points` checkpoints on the way (checkpoint 0 is a warm start where the run
    has one): {"env_steps": [...], "score_per_seed": [[...] per point]}."""
    from jaxphase.checkpoint import Checkpoints

    ckpts = Checkpoints(Path(run) / "checkpoints", keep=1000)
    steps = ckpts.steps()
    ckpts.close()
    evaluator = PolicyEvaluator(cfg, episodes, seed, trainer=trainer)
    per_chunk = cfg.run.chunk_iterations * cfg.steps_per_iteration  # the driver trains whole chunks
    chosen = evaluation_points(steps, points)
    scores = [evaluator.scores(evaluator.restore(run, c)).mean(axis=1).tolist() for c in chosen]
    return {"env_steps": [c * per_chunk for c in chosen], "score_per_seed": scores}


def steps_to_level(curve: dict, level: float) -> list[int | None]:
    """Per seed: the env steps of the first point where the policy alone scored >= `level` (None: never)."""
    n_seeds = len(curve["score_per_seed"][0]) if curve["score_per_seed"] else 0
    out = []
    for s in range(n_seeds):
        hit = [step for step, sc in zip(curve["env_steps"], curve["score_per_seed"]) if sc[s] >= level]
        out.append(int(hit[0]) if hit else None)
    return out


def median_steps(per_seed: list[int | None]) -> float | None:
    """The median over seeds with "never" counted as infinitely late (None when half or more never got there)."""
    if not per_seed:
        return None
    v = np.sort([math.inf if x is None else float(x) for x in per_seed])
    m = float(np.median(v))
    return None if math.isinf(m) or math.isnan(m) else m


def training_score(curve: dict) -> float:
    """A seed's mean game score over all its training episodes (episode-weighted): the cost of learning."""
    w = curve["count"]
    return float(np.sum(curve["score"] * w) / w.sum()) if w.sum() > 0 else math.nan


def share_below(curve: dict, level: float, window: int = 50) -> float:
    """The share of a seed's training episodes that fell in windows (consecutive iterations, about `window`
    episodes each: the phase schedule's window) whose mean score was below `level`."""
    w = curve["count"]
    if w.sum() <= 0:
        return math.nan
    before = np.cumsum(w) - w
    block = np.floor(before / window).astype(int)
    below = 0.0
    for b in np.unique(block):
        sel = block == b
        if w[sel].sum() > 0 and np.sum(curve["score"][sel] * w[sel]) / w[sel].sum() < level:
            below += w[sel].sum()
    return float(below / w.sum())


def seed_standard_error(per_seed: list[float]) -> float:
    """The standard error of the mean over seeds from the spread of the seeds' means (training variation)."""
    v = np.asarray(per_seed, dtype=float)
    return float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else math.nan


def standard_error(scores: np.ndarray) -> float:
    """The standard error of the mean over seeds of per-seed means from the episodes' spread alone
    (evaluation noise, the seeds taken as given): sqrt(sum_s var_s / n_s) / n_seeds."""
    scores = np.asarray(scores, dtype=float)
    n = scores.shape[1]
    return float(np.sqrt(np.sum(scores.var(axis=1, ddof=1) / n)) / scores.shape[0]) if n > 1 else math.nan


def window_mean(metrics: dict, key: str, fraction: float = 0.1, head: bool = False) -> list[float]:
    """Per seed: the mean of `key` over the first (`head`) or last `fraction` of the iterations where it is
    defined (not NaN; demo_log_rho, say, is NaN once beta = 1 leaves no demonstrator step, the discriminator's
    metrics on iterations without an update)."""
    out = []
    for s in np.unique(metrics["seed"]):
        rows = (metrics["seed"] == s) & ~np.isnan(metrics[key])
        if not rows.any():
            out.append(math.nan)
            continue
        v = metrics[key][rows][np.argsort(metrics["iteration"][rows], kind="stable")]
        n = max(1, int(round(fraction * len(v))))
        out.append(float((v[:n] if head else v[-n:]).mean()))
    return out


def tail_mean(metrics: dict, key: str, fraction: float = 0.1) -> list[float]:
    """Per seed: the mean of `key` over the last `fraction` of the iterations where it is defined."""
    return window_mean(metrics, key, fraction)


def episode_curves(metrics: dict) -> list[dict]:
    """Per seed: cumulative episodes, and per iteration the mean score, beta and episode count."""
    out = []
    for s in np.unique(metrics["seed"]):
        rows = metrics["seed"] == s
        order = np.argsort(metrics["iteration"][rows])
        n = np.nan_to_num(metrics["episodes"][rows][order])
        beta = metrics["beta"][rows][order]
        out.append({"episodes": np.cumsum(n), "count": n, "score": np.nan_to_num(metrics["episode_score"][rows][order]),
                    "beta": np.where(np.isnan(beta), 1.0, beta)})  # PPO: the policy always acts
    return out


def binned(curve: dict, edges: np.ndarray, key: str) -> np.ndarray:
    """Episode-weighted mean of `key` (score) or last value (beta) in each bin of cumulative episodes."""
    idx = np.clip(np.searchsorted(edges, curve["episodes"], side="right") - 1, 0, len(edges) - 2)
    values = np.full(len(edges) - 1, np.nan)
    for b in range(len(edges) - 1):
        sel = idx == b
        if key == "score":
            w = curve["count"][sel]
            if w.sum() > 0:
                values[b] = np.sum(curve["score"][sel] * w) / w.sum()
        elif sel.any():
            values[b] = curve[key][sel][-1]
    if key == "beta":  # carry beta through bins in which no iteration ended
        for b in range(1, len(values)):
            values[b] = values[b - 1] if np.isnan(values[b]) else values[b]
    return values


def final_window(curve: dict, fraction: float = 0.1) -> float:
    """Mean game score of the last `fraction` of a seed's training episodes (what the figure ends on)."""
    total = curve["episodes"][-1]
    sel = curve["episodes"] > (1.0 - fraction) * total
    w = curve["count"][sel]
    return float(np.sum(curve["score"][sel] * w) / w.sum()) if w.sum() > 0 else math.nan


# --- the figure -----------------------------------------------------------------------------------------
def figure(curves: dict[str, list[dict]], demo: float, out: Path, title: str, bins: int = 60,
           rule: float | None = None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    total = max(c["episodes"][-1] for cs in curves.values() for c in cs)
    edges = np.linspace(0, total, bins + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    panels = [("act-only rows, and none", ["TP act-only", "BC then PPO", "TP V1 appendix", "PPO", "RND"]),
              ("queryable rule rows", ["TP V1", "PPO + BC", "DAgger", "PPO"]),
              ("imitation that steps aside", ["TP V1 anneal", "PPO + BC anneal", "TP V1 filtered BC",
                                              "PPO + filtered BC"]),
              ("Figure A.2: variants", ["TP V1", "TP V2", "TP V3", "PPO"]),
              ("Figure A.3: ablations", ["TP V1", "TP V1 appendix", "TP V1 authors", "TP no IS", "TP fixed step",
                                         "PPO"]),
              ("baselines", ["TP V1", HER_DEMOS, "SAIL", "RND", "PPO"])]
    # a panel is drawn when a row of its own is present (not only rows that other panels show too)
    shared = {"TP V1", "PPO", "TP V1 appendix", "RND"}
    panels = [(name, ms) for name, ms in panels if any(m in curves for m in ms if m not in shared)
              or (name.startswith("act-only") and any(m in curves for m in ("TP V1 appendix", "RND")))]
    panels = panels or [("Figure A.2: variants", ["TP V1", "PPO"])]
    fig, axes = plt.subplots(2, len(panels), figsize=(max(5.5 * len(panels), 9), 7.5), sharex=True, squeeze=False)
    colours = {"TP V1": "C0", "TP V2": "C1", "TP V3": "C2", "TP no IS": "C3", "TP fixed step": "C4", "PPO": "C7",
               "TP V1 appendix": "C5", "TP V1 authors": "C6", HER_DEMOS: "C8", "SAIL": "C9", "RND": "darkgoldenrod",
               "TP act-only": "C1", "BC then PPO": "C2", "PPO + BC": "C3", "DAgger": "C4", "TP V1 anneal": "C0",
               "PPO + BC anneal": "C3", "TP V1 filtered BC": "C2", "PPO + filtered BC": "C1"}
    styles = {"TP V1 anneal": "-", "PPO + BC anneal": "-", "TP V1 filtered BC": "--", "PPO + filtered BC": "--"}
    for col, (name, methods) in enumerate(panels):
        for row, key in enumerate(("score", "beta")):
            ax = axes[row, col]
            for m in methods:
                if m not in curves:
                    continue
                grid = np.array([binned(c, edges, key) for c in curves[m]])
                with np.errstate(all="ignore"):
                    import warnings

                    warnings.simplefilter("ignore", RuntimeWarning)
                    mean, lo, hi = np.nanmean(grid, 0), np.nanmin(grid, 0), np.nanmax(grid, 0)
                ax.plot(centres, mean, color=colours[m], ls=styles.get(m, "-"), label=f"{m} ({len(grid)} seeds)")
                ax.fill_between(centres, lo, hi, color=colours[m], alpha=0.15)
            if key == "score":
                ax.axhline(demo, color="k", ls="--", lw=1, label=f"demonstrator ({demo:+.2f})")
                if rule is not None:
                    ax.axhline(rule, color="k", ls=":", lw=1, label=f"clean rule ({rule:+.2f})")
                ax.set_ylabel("game score per episode")
                ax.set_title(name)
            else:
                ax.set_ylabel("beta (RL share)")
                ax.set_ylim(-0.05, 1.05)
                ax.set_xlabel("training episodes (per seed)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8, loc="best")
    fig.suptitle(title + "  (lines: mean over seeds; bands: min..max)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


# --- the command ----------------------------------------------------------------------------------------
def refuse_existing_runs(out: Path, run_names) -> None:
    """A ConfigError if any of the reproduction's runs under `out` already has checkpoints (use --resume)."""
    for name in run_names:
        ckpts = out / name / "checkpoints"
        if ckpts.is_dir() and any(ckpts.iterdir()):
            raise ConfigError(f"--out {out} already holds runs of this reproduction ({name}/): add --resume "
                              f"to continue them, or choose another --out")


@dataclasses.dataclass
class Reproduction:
    summary: dict
    figure: Path
    json: Path


def reproduce_pyflags_temporal(scale: str = "cpu", seeds: int = 4, out: str | Path | None = None,
                               results: str | Path | None = None, resume: bool = False,
                               eval_episodes: int | None = None, show_progress: bool = True,
                               rows: tuple[str, ...] | None = None, force: bool = False) -> Reproduction:
    """The scale's default rows (or those named in `rows`; ("all",) for every method of the scale) one after
    the other in this process, measured against the demonstrator and the clean rule on the same protocol,
    then the figure, the JSON and the table (in `results`, default `out`, default under runs/; a committed
    file there is refused before any training unless `force`)."""
    from jaxphase.driver import run_training
    from jaxphase.evaluate import rule_score
    from jaxphase.runs import make_trainer, run_demonstrations

    if scale not in SCALES:
        raise ConfigError(f"--scale {scale!r}: allowed {', '.join(SCALES)}")
    if rows is not None and not rows:
        raise ConfigError(f"--rows: name at least one of {', '.join(SCALE_METHODS[scale])}, or all")
    if rows is not None and "all" in rows:
        if len(rows) > 1:
            raise ConfigError(f"--rows: 'all' stands alone (every row), got {','.join(rows)}")
        rows = SCALE_METHODS[scale]
    unknown = [r for r in (rows or ()) if r not in SCALE_METHODS[scale]]
    if unknown:
        raise ConfigError(f"--rows {unknown[0]!r}: allowed at --scale {scale}: {', '.join(SCALE_METHODS[scale])}, "
                          f"or all")
    chosen = rows if rows is not None else DEFAULT_ROWS[scale]
    out, results = output_dirs("pyflags-temporal", scale, out, results)
    stem = "pyflags-temporal" if scale in ("cpu", "paper") else f"pyflags-temporal-{scale}"
    eval_episodes = eval_episodes or {"smoke": 16, "demo": 64}.get(scale, 256)
    point_episodes = {"smoke": 4, "demo": 16}.get(scale, 64)
    points = 3 if scale == "smoke" else 8
    say = (lambda msg: print(msg, file=sys.stderr, flush=True)) if show_progress else (lambda msg: None)
    # every preset checked before any training or any directory
    configs = {m: method_config(m, scale, seeds) for m in SCALE_METHODS[scale] if m in chosen}
    if not resume:  # fail now, not after an hour of training the methods before it
        refuse_existing_runs(out, [METHODS[m] for m in configs])
    refuse_overwrite([results / f"{stem}{ext}" for ext in (".json", ".png", ".md")], force)
    results.mkdir(parents=True, exist_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    protocol = configs.get("TP V1") or method_config("TP V1", scale, seeds)  # every method plays the same env
    demo_mean, demo_se = demonstrator_score(protocol, eval_episodes * 4)
    rule_mean, rule_se = rule_score(protocol, eval_episodes * 4)
    say(f"on the training protocol, {eval_episodes * 4} episodes each: demonstrator (eps "
        f"{protocol.temporal.demo_noise} rule player) {demo_mean:+.3f} +- {demo_se:.3f}, clean rule player "
        f"{rule_mean:+.3f} +- {rule_se:.3f}")
    curves, methods = {}, {}
    for i, (m, cfg) in enumerate(configs.items()):
        run = out / METHODS[m]
        say(f"[{i + 1}/{len(configs)}] {m} ({assumes(cfg)}): {preset(m, scale).name}, "
            f"{cfg.iterations * cfg.steps_per_iteration:,} steps x {seeds} seeds -> {run}")
        t0 = time.perf_counter()
        resuming = resume and (run / "checkpoints").is_dir()
        result = run_training(cfg, run, resume=resuming, show_progress=show_progress)
        train_s = time.perf_counter() - t0
        metrics = read_metrics(run / "metrics.csv")
        curves[m] = episode_curves(metrics)
        finals = [final_window(c) for c in curves[m]]
        betas = [float(c["beta"][-1]) for c in curves[m]]
        # one trainer for both measurements (its demonstrations, where it has any, are the run's own)
        trainer = make_trainer(cfg, demonstrations=run_demonstrations(cfg, run))
        alone_scores = policy_episode_scores(run, cfg, eval_episodes, trainer=trainer)
        alone = [float(x) for x in alone_scores.mean(axis=1)]
        on_the_way = policy_scores_over_training(run, cfg, point_episodes, points, trainer=trainer)
        reach = steps_to_level(on_the_way, demo_mean)
        training = [training_score(c) for c in curves[m]]
        below = [share_below(c, demo_mean, protocol.temporal.window) for c in curves[m]]
        imitation = {k: tail_mean(metrics, k) for k in ("demo_log_rho", "rule_distance", "fire_gap", "entropy")}
        methods[m] = {
            "assumes": assumes(cfg),
            "final_score": float(np.nanmean(finals)), "final_score_per_seed": finals,
            "final_beta": float(np.mean(betas)), "final_beta_per_seed": betas,
            "seeds_at_beta_1": int(sum(b >= 1.0 for b in betas)),
            "policy_score": float(np.mean(alone)), "policy_score_se": standard_error(alone_scores),
            "policy_score_seed_se": seed_standard_error(alone),
            "policy_score_per_seed": alone,
            "mean_training_score": _nanmean(training), "mean_training_score_se": seed_standard_error(training),
            "mean_training_score_per_seed": training,
            "below_demonstrator_share": _nanmean(below), "below_demonstrator_share_per_seed": below,
            "steps_to_demonstrator": median_steps(reach), "steps_to_demonstrator_per_seed": reach,
            "policy_score_on_the_way": on_the_way,
            **{f"{k}_per_seed": v for k, v in imitation.items()},
            **{k: _nanmean(v) for k, v in imitation.items()},
            "episodes_per_seed": [int(c["episodes"][-1]) for c in curves[m]],
            "env_steps_per_seed": result.env_steps, "train_s": round(train_s, 1),
            "wall_s": round(time.perf_counter() - t0, 1),
            "paper_final_score": PAPER.get(m), "preset": str(preset(m, scale).relative_to(CONFIGS.parent.parent)),
        }
        r = methods[m]
        say(f"    policy alone {r['policy_score']:+.3f} +- {r['policy_score_se']:.3f}, mean training score "
            f"{r['mean_training_score']:+.3f} +- {r['mean_training_score_se']:.3f}, "
            f"{r['below_demonstrator_share']:.0%} of training episodes below the demonstrator, final beta "
            f"{r['final_beta']:.2f}, {r['wall_s']:.0f} s")
    every = len(configs) == len(SCALE_METHODS[scale])
    default = tuple(configs) == tuple(m for m in SCALE_METHODS[scale] if m in DEFAULT_ROWS[scale])
    summary = {
        "command": f"jaxphase reproduce pyflags-temporal --scale {scale} --seeds {seeds}"
                   + ("" if default else " --rows all" if every else f" --rows {','.join(configs)}"),
        "scale": scale, "seeds": seeds, "horizon": protocol.env.horizon,
        "opponent_noise": protocol.env.opponent_noise,
        "demonstrator_score": demo_mean, "demonstrator_score_se": demo_se,
        "clean_rule_score": rule_mean, "clean_rule_score_se": rule_se,
        "demonstrator_episodes": eval_episodes * 4, "policy_eval_episodes_per_seed": eval_episodes,
        "policy_on_the_way_episodes_per_seed": point_episodes,
        "methods": methods,
        "wall_s": round(time.perf_counter() - start, 1),
        "machine": f"{platform.machine()}, {jax.device_count()} {jax.devices()[0].platform} device(s), "
                   f"{cpu_cores()} cores, jax {jax.__version__}",
        "definitions": DEFINITIONS,
    }
    summary["targets"] = targets(summary)
    fig = figure(curves, demo_mean, results / f"{stem}.png",
                 f"PyFlags temporal phasing, {scale} scale, horizon {protocol.env.horizon}", rule=rule_mean)
    path = results / f"{stem}.json"
    path.write_text(json.dumps(summary, indent=1))
    (results / f"{stem}.md").write_text(markdown_table(summary) + "\n")
    return Reproduction(summary, fig, path)


def markdown_table(summary: dict) -> str:
    """The summary as the Markdown table of docs/results.md: a row per method, grouped by what it assumes."""
    def seeds(values, spec="+.2f"):
        return ", ".join("never" if v is None else format(v, spec) for v in values)

    def millions(v):
        return "never" if v is None else f"{v / 1e6:.2f}M"

    lines = ["| method | assumes | policy alone +- s.e. (per seed) | mean training score +- s.e. (per seed) | "
             "training episodes below the demonstrator | env steps until the policy alone reaches the demonstrator "
             "(per seed) | final beta | preset |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    order = {ACT_ONLY: 0, QUERYABLE: 1, NONE: 2}
    for m, r in sorted(summary["methods"].items(), key=lambda kv: order[kv[1]["assumes"]]):
        lines.append(
            f"| {m} | {r['assumes']} | **{r['policy_score']:+.3f}** +- {r['policy_score_se']:.3f} "
            f"({seeds(r['policy_score_per_seed'])}) | **{r['mean_training_score']:+.3f}** +- "
            f"{r['mean_training_score_se']:.3f} ({seeds(r['mean_training_score_per_seed'], '+.3f')}) | "
            f"{r['below_demonstrator_share']:.0%} | {millions(r['steps_to_demonstrator'])} "
            f"({', '.join(millions(x) for x in r['steps_to_demonstrator_per_seed'])}) | {r['final_beta']:.2f} | "
            f"`{Path(r['preset']).name}` |")
    lines.append(f"| demonstrator | | **{summary['demonstrator_score']:+.3f}** +- {summary['demonstrator_score_se']:.3f} "
                 f"| | | | | |")
    lines.append(f"| clean rule player | | **{summary['clean_rule_score']:+.3f}** +- "
                 f"{summary['clean_rule_score_se']:.3f} | | | | | |")
    return "\n".join(lines)


DEFINITIONS = {
    "assumes": "what the row needs of the demonstrator: 'act-only' (its actions while it plays, and q: the paper's "
               "assumption), 'queryable rule' (a clean rule action in any state the policy visits) or 'none'",
    "final_score": "mean game score (captures - conceded) per episode over each seed's last 10% of training "
                   "episodes (mixed control where beta < 1), then the mean over seeds",
    "final_beta": "beta at the end of training, mean over seeds",
    "policy_score": "the final policy alone (beta = 1, sampled actions) over policy_eval_episodes_per_seed "
                    "episodes of the same protocol, mean over seeds",
    "policy_score_se": "standard error of policy_score from the evaluation episodes (the seeds' policies "
                       "taken as given): sqrt(sum over seeds of var / episodes) / seeds",
    "policy_score_seed_se": "standard error of policy_score from the spread of the seeds' means "
                            "(std over seeds, ddof 1, / sqrt(seeds)): the training variation",
    "mean_training_score": "mean game score over all of a seed's training episodes (episode-weighted; mixed "
                           "control where beta < 1): the cost of learning; mean over seeds, _se from the seeds' "
                           "spread (std, ddof 1, / sqrt(seeds))",
    "below_demonstrator_share": "share of a seed's training episodes in windows of consecutive iterations of "
                                "about 50 episodes (the phase window) whose mean score is below "
                                "demonstrator_score; mean over seeds",
    "steps_to_demonstrator": "env steps until the policy alone (policy_on_the_way_episodes_per_seed episodes at "
                             "each of up to 8 checkpoints spread over training; checkpoint 0 is the warm start "
                             "where a row has one) first scores >= demonstrator_score: median over seeds, never "
                             "counted as infinitely late (null when half the seeds or more never do)",
    "policy_score_on_the_way": "those checkpoints' env steps and per-seed scores",
    "demo_log_rho": "mean log(pi / q) on demonstrator steps over the last 10% of the iterations that had "
                    "demonstrator steps",
    "rule_distance": "mean |policy mean action - rule action| (angular, linear; env units) over all steps of "
                     "the last 10% of iterations",
    "fire_gap": "mean |P(fire) - rule fire| over the same steps",
    "demonstrator_score": "the eps-noisy rule player as blue on the same protocol",
    "clean_rule_score": "the rule player without noise as blue on the same protocol",
    "targets": "issue 38's targets, each with its numbers: a difference and the standard error of the "
               "difference sqrt(se_a^2 + se_b^2), a policy score's s.e. being the larger of policy_score_se "
               "(episodes) and policy_score_seed_se (seeds); 'met' when the difference exceeds 2 of them. The "
               "curriculum target also needs TP V1's mean training score >= demonstrator_score; a 'beyond the "
               "rule' target also needs the row above its PPO comparison row (the nested 'versus' entry); "
               "act-only: the policy within 1 s.e. of the demonstrator, or above",
}


def _difference(a: float, se_a: float, b: float, se_b: float, k: float = 2.0) -> dict:
    se = math.sqrt(se_a ** 2 + se_b ** 2)
    diff = a - b
    return {"difference": diff, "se": se, "met": bool(np.isfinite(diff) and diff > k * se)}


def _policy_se(row: dict) -> float:
    """A row's policy score s.e. for comparing methods: the larger of the episodes' and the seeds' (training)."""
    return float(np.nanmax([row["policy_score_se"], row.get("policy_score_seed_se", math.nan)]))


def targets(summary: dict) -> dict:
    """Issue 38's PyFlags targets, computed from the rows present (a target whose rows are absent is left out)."""
    rows, out = summary["methods"], {}
    demo, rule = summary["demonstrator_score"], summary["clean_rule_score"]
    if "TP V1" in rows and "PPO + BC" in rows:
        tp, ppo = rows["TP V1"], rows["PPO + BC"]
        d = _difference(tp["mean_training_score"], tp["mean_training_score_se"], ppo["mean_training_score"],
                        ppo["mean_training_score_se"])
        d["met"] = bool(d["met"] and tp["mean_training_score"] >= demo)
        out["curriculum: TP V1's mean training score >= the demonstrator's and above PPO + BC's"] = d
    for tp_name, ppo_name in COMPARISON.items():
        if tp_name not in rows:
            continue
        tp = rows[tp_name]
        beyond = _difference(tp["policy_score"], _policy_se(tp), rule, summary["clean_rule_score_se"])
        if ppo_name in rows:
            ppo = rows[ppo_name]
            versus = _difference(tp["policy_score"], _policy_se(tp), ppo["policy_score"], _policy_se(ppo))
            beyond = {**beyond, f"versus {ppo_name}": versus, "met": bool(beyond["met"] and versus["met"])}
        out[f"beyond the rule: {tp_name}'s policy alone above the clean rule"] = beyond
    if "TP act-only" in rows:
        tp = rows["TP act-only"]
        diff = tp["policy_score"] - demo
        se = _policy_se(tp)
        out["act-only: TP act-only's policy alone within 1 s.e. of the demonstrator or above"] = {
            "difference": diff, "se": se, "met": bool(np.isfinite(diff) and diff >= -se)}
    return out


def _nanmean(values) -> float:
    v = np.asarray(values, dtype=float)
    return float(np.nanmean(v)) if np.any(~np.isnan(v)) else math.nan


def cpu_cores() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def format_summary(summary: dict) -> str:
    lines = [f"{'method':<18} {'assumes':<15} {'policy alone':>16} {'mean train':>16} {'below demo':>10} "
             f"{'steps to demo':>13} {'final beta':>10} {'paper (H 20480)':>15}"]
    for m, r in summary["methods"].items():
        paper = f"{r['paper_final_score']:+.1f}" if r["paper_final_score"] is not None else "-"
        alone = f"{r['policy_score']:+.3f} +- {r['policy_score_se']:.3f}"
        train = f"{r['mean_training_score']:+.3f} +- {r['mean_training_score_se']:.3f}"
        reach = "never" if r["steps_to_demonstrator"] is None else f"{r['steps_to_demonstrator'] / 1e6:.2f}M"
        lines.append(f"{m:<18} {r['assumes']:<15} {alone:>16} {train:>16} {r['below_demonstrator_share']:>10.0%} "
                     f"{reach:>13} {r['final_beta']:>10.2f} {paper:>15}")
    lines.append(f"{'demonstrator':<34} {summary['demonstrator_score']:>+8.3f} +- {summary['demonstrator_score_se']:.3f}")
    lines.append(f"{'clean rule player':<34} {summary['clean_rule_score']:>+8.3f} +- {summary['clean_rule_score_se']:.3f}")
    for name, t in summary.get("targets", {}).items():
        lines.append(f"target {'met' if t['met'] else 'missed'}: {name} ({t['difference']:+.3f}, s.e. {t['se']:.3f})")
    return "\n".join(lines)
