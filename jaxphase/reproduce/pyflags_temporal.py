"""`jaxphase reproduce pyflags-temporal`: Figures A.2 and A.3 of the paper, at CPU or paper scale.

Trains temporal phasing V1, V2, V3 (the presets' default TP), the appendix-faithful V1, the authors'-code
V1, V1 without IS, V1 with the fixed-step schedule, plain PPO and the paper's baselines (HER with
demonstrations on DDPG, SAIL on TD3, RND on PPO) (each a preset in configs/pyflags/, seeds
as one vmap, through the same driver as `jaxphase train`, so every run has its logs and checkpoints and
`--resume` continues an interrupted reproduction), measures the demonstrator on the same protocol, and
writes one figure (game score and beta against episodes, mean and spread over seeds) and a JSON summary.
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

import jax
import jax.numpy as jnp
import numpy as np

from jaxphase.config import ConfigError, TrainConfig, load_config
from jaxphase.evaluate import demonstrator_score, game_score
from jaxphase.logs import read_metrics

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "pyflags"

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
    "HER+demos": "her_demos",
    "SAIL": "sail",
    "RND": "rnd",
}
BASELINES = ("HER+demos", "SAIL", "RND")
OFFPOLICY = ("HER+demos", "SAIL")
SCALES = ("cpu", "paper", "smoke", "demo")
# The methods each scale trains. At paper scale the TP presets are the appendix's, so "TP V1" is it.
SCALE_METHODS = {"cpu": tuple(METHODS), "smoke": tuple(METHODS), "demo": ("TP V1", "PPO"),
                 "paper": tuple(m for m in METHODS if m != "TP V1 appendix")}
# smoke: seconds per method, to check the pipeline (tests use it); not a result.
SMOKE = ["env.horizon=64", "network.hidden=[16, 16]", "ppo.num_envs=4", "ppo.unroll_length=32",
         "ppo.num_minibatches=2", "ppo.update_epochs=1", "ppo.total_steps=768", "temporal.window=2",
         "temporal.fixed_interval=3", "run.chunk_iterations=3", "run.checkpoint_every=2"]
# the off-policy baselines' smoke sizes (the PPO keys above do not reach them)
SMOKE_OFFPOLICY = ["env.horizon=64", "offpolicy.hidden=[16, 16]", "offpolicy.num_envs=2", "offpolicy.updates=2",
                   "offpolicy.batch_size=32", "offpolicy.buffer_size=1024", "offpolicy.total_steps=384",
                   "run.chunk_iterations=3", "run.checkpoint_every=2"]
SMOKE_DEMOS = {"HER+demos": ["her.demo_episodes=2", "her.demo_batch_size=8"],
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


def method_config(method: str, scale: str, seeds: int) -> TrainConfig:
    if scale == "smoke" and method in OFFPOLICY:
        return load_config(preset(method, scale), [f"run.seeds={seeds}"] + SMOKE_OFFPOLICY + SMOKE_DEMOS[method])
    overrides = [f"run.seeds={seeds}"] + {"smoke": SMOKE, "demo": DEMO}.get(scale, [])
    return load_config(preset(method, scale), overrides)


# --- measuring ------------------------------------------------------------------------------------------
def policy_score(run: Path, cfg: TrainConfig, episodes: int, seed: int = 54321) -> list[float]:
    """Each seed's final policy alone (beta = 1, actions sampled as in training) on the same protocol."""
    return [float(x) for x in policy_episode_scores(run, cfg, episodes, seed).mean(axis=1)]


ACTION_MODES = ("sampled", "mean", "mean-steering", "mean-fire", "mean-steering-rule-fire", "rule-steering-mean-fire")


def policy_episode_scores(run: Path, cfg: TrainConfig, episodes: int, seed: int = 54321,
                          actions: str = "sampled") -> np.ndarray:
    """(seeds, episodes) game scores of each seed's final policy alone (beta = 1). `actions`: "sampled" as in
    training (the reported score), "mean" the most likely action, "mean-steering" / "mean-fire" the most likely
    value of those dims and the others sampled (where the policy's noise costs), and the most likely action
    with the rule player's fire or steering put in (which of the policy's decisions costs most; PyFlags only;
    benchmarks/policy_noise.py)."""
    if actions not in ACTION_MODES:
        raise ValueError(f"actions must be one of {', '.join(ACTION_MODES)}, got {actions!r}")
    from jaxphase import distributions
    from jaxphase.checkpoint import Checkpoints
    from jaxphase.driver import make_trainer

    trainer = make_trainer(cfg)
    like = jax.eval_shape(trainer.init_seeds, jax.random.split(jax.random.PRNGKey(0), cfg.run.seeds))
    _, state = Checkpoints(run / "checkpoints").restore_latest(like)
    env, spec = trainer.env, trainer.action_spec
    offpolicy = hasattr(trainer, "act")  # the off-policy learners' actor is deterministic: played as it is

    def episode(model, key):
        def act(s, k):
            if offpolicy:
                return trainer.act(model, s.obs)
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

    keys = jax.random.split(jax.random.PRNGKey(seed), episodes)
    models = state if offpolicy else (state.params, state.obs_stats)
    per_seed = jax.jit(jax.vmap(lambda m: jax.vmap(lambda k: episode(m, k))(keys)))(models)
    return np.asarray(per_seed, dtype=float)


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
def figure(curves: dict[str, list[dict]], demo: float, out: Path, title: str, bins: int = 60) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    total = max(c["episodes"][-1] for cs in curves.values() for c in cs)
    edges = np.linspace(0, total, bins + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    panels = [("Figure A.2: variants", ["TP V1", "TP V2", "TP V3", "PPO"]),
              ("Figure A.3: ablations", ["TP V1", "TP V1 appendix", "TP V1 authors", "TP no IS", "TP fixed step",
                                         "PPO"]),
              ("baselines", ["TP V1", "HER+demos", "SAIL", "RND", "PPO"])]
    panels = [(name, ms) for name, ms in panels if any(m in curves for m in ms if m not in ("TP V1", "PPO"))
              or name.startswith("Figure A.2")]
    fig, axes = plt.subplots(2, len(panels), figsize=(max(6 * len(panels), 9), 7.5), sharex=True, squeeze=False)
    colours = {"TP V1": "C0", "TP V2": "C1", "TP V3": "C2", "TP no IS": "C3", "TP fixed step": "C4", "PPO": "C7",
               "TP V1 appendix": "C5", "TP V1 authors": "C6", "HER+demos": "C8", "SAIL": "C9", "RND": "tab:brown"}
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
                ax.plot(centres, mean, color=colours[m], label=f"{m} ({len(grid)} seeds)")
                ax.fill_between(centres, lo, hi, color=colours[m], alpha=0.15)
            if key == "score":
                ax.axhline(demo, color="k", ls="--", lw=1, label=f"demonstrator ({demo:+.2f})")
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
                               rows: tuple[str, ...] | None = None) -> Reproduction:
    """Every method of the scale (or those named in `rows`) one after the other in this process, then the
    demonstrator on the same protocol, the figure and the JSON."""
    from jaxphase.driver import run_training

    if scale not in SCALES:
        raise ConfigError(f"--scale {scale!r}: allowed {', '.join(SCALES)}")
    if rows is not None and not rows:
        raise ConfigError(f"--rows: name at least one of {', '.join(SCALE_METHODS[scale])}")
    unknown = [r for r in (rows or ()) if r not in SCALE_METHODS[scale]]
    if unknown:
        raise ConfigError(f"--rows {unknown[0]!r}: allowed at --scale {scale}: {', '.join(SCALE_METHODS[scale])}")
    out = Path(out or f"runs/reproduce-pyflags-temporal-{scale}")
    results = Path(results) if results is not None else out
    results.mkdir(parents=True, exist_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    eval_episodes = eval_episodes or {"smoke": 16, "demo": 64}.get(scale, 256)
    say = (lambda msg: print(msg, file=sys.stderr, flush=True)) if show_progress else (lambda msg: None)
    # every preset checked before any training
    configs = {m: method_config(m, scale, seeds) for m in SCALE_METHODS[scale] if rows is None or m in rows}
    if not resume:  # fail now, not after an hour of training the methods before it
        refuse_existing_runs(out, [METHODS[m] for m in configs])
    start = time.perf_counter()
    curves, methods = {}, {}
    for i, (m, cfg) in enumerate(configs.items()):
        run = out / METHODS[m]
        say(f"[{i + 1}/{len(configs)}] {m}: {preset(m, scale).name}, {cfg.iterations * cfg.steps_per_iteration:,} steps x {seeds} seeds "
            f"-> {run}")
        t0 = time.perf_counter()
        resuming = resume and (run / "checkpoints").is_dir()
        result = run_training(cfg, run, resume=resuming, show_progress=show_progress)
        metrics = read_metrics(run / "metrics.csv")
        curves[m] = episode_curves(metrics)
        finals = [final_window(c) for c in curves[m]]
        betas = [float(c["beta"][-1]) for c in curves[m]]
        alone_scores = policy_episode_scores(run, cfg, eval_episodes)
        alone = [float(x) for x in alone_scores.mean(axis=1)]
        imitation = {k: tail_mean(metrics, k) for k in ("demo_log_rho", "rule_distance", "fire_gap", "entropy")}
        methods[m] = {
            "final_score": float(np.nanmean(finals)), "final_score_per_seed": finals,
            "final_beta": float(np.mean(betas)), "final_beta_per_seed": betas,
            "seeds_at_beta_1": int(sum(b >= 1.0 for b in betas)),
            "policy_score": float(np.mean(alone)), "policy_score_se": standard_error(alone_scores),
            "policy_score_seed_se": seed_standard_error(alone),
            "policy_score_per_seed": alone,
            **{f"{k}_per_seed": v for k, v in imitation.items()},
            **{k: _nanmean(v) for k, v in imitation.items()},
            "episodes_per_seed": [int(c["episodes"][-1]) for c in curves[m]],
            "env_steps_per_seed": result.env_steps, "wall_s": round(time.perf_counter() - t0, 1),
            "paper_final_score": PAPER.get(m), "preset": str(preset(m, scale).relative_to(CONFIGS.parent.parent)),
        }
        say(f"    final score {methods[m]['final_score']:+.3f} (last 10% of training episodes), final beta "
            f"{methods[m]['final_beta']:.2f}, policy alone {methods[m]['policy_score']:+.3f} "
            f"+- {methods[m]['policy_score_se']:.3f}, {methods[m]['wall_s']:.0f} s")
    demo_cfg = configs.get("TP V1") or method_config("TP V1", scale, seeds)  # every method plays the same env
    demo_mean, demo_se = demonstrator_score(demo_cfg, eval_episodes * 4)
    say(f"demonstrator (eps {demo_cfg.temporal.demo_noise} rule player) on the same protocol: {demo_mean:+.3f} "
        f"+- {demo_se:.3f} over {eval_episodes * 4} episodes")
    summary = {
        "command": f"jaxphase reproduce pyflags-temporal --scale {scale} --seeds {seeds}"
                   + (f" --rows {','.join(configs)}" if len(configs) < len(SCALE_METHODS[scale]) else ""),
        "scale": scale, "seeds": seeds, "horizon": demo_cfg.env.horizon,
        "opponent_noise": demo_cfg.env.opponent_noise,
        "demonstrator_score": demo_mean, "demonstrator_score_se": demo_se,
        "demonstrator_episodes": eval_episodes * 4, "policy_eval_episodes_per_seed": eval_episodes,
        "methods": methods,
        "wall_s": round(time.perf_counter() - start, 1),
        "machine": f"{platform.machine()}, {jax.device_count()} {jax.devices()[0].platform} device(s), "
                   f"{_cores()} cores, jax {jax.__version__}",
        "definitions": {
            "final_score": "mean game score (captures - conceded) per episode over each seed's last 10% of training "
                           "episodes (mixed control where beta < 1), then the mean over seeds",
            "final_beta": "beta at the end of training, mean over seeds",
            "policy_score": "the final policy alone (beta = 1, sampled actions) over policy_eval_episodes_per_seed "
                            "episodes of the same protocol, mean over seeds",
            "policy_score_se": "standard error of policy_score from the evaluation episodes (the seeds' policies "
                               "taken as given): sqrt(sum over seeds of var / episodes) / seeds",
            "policy_score_seed_se": "standard error of policy_score from the spread of the seeds' means "
                                    "(std over seeds, ddof 1, / sqrt(seeds)): the training variation",
            "demo_log_rho": "mean log(pi / q) on demonstrator steps over the last 10% of the iterations that had "
                            "demonstrator steps",
            "rule_distance": "mean |policy mean action - rule action| (angular, linear; env units) over all steps of "
                             "the last 10% of iterations",
            "fire_gap": "mean |P(fire) - rule fire| over the same steps",
            "demonstrator_score": "the eps-noisy rule player as blue on the same protocol",
        },
    }
    stem = "pyflags-temporal" if scale in ("cpu", "paper") else f"pyflags-temporal-{scale}"
    fig = figure(curves, demo_mean, results / f"{stem}.png",
                 f"PyFlags temporal phasing, {scale} scale, horizon {demo_cfg.env.horizon}")
    path = results / f"{stem}.json"
    path.write_text(json.dumps(summary, indent=1))
    return Reproduction(summary, fig, path)


def _nanmean(values) -> float:
    v = np.asarray(values, dtype=float)
    return float(np.nanmean(v)) if np.any(~np.isnan(v)) else math.nan


def _cores() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def format_summary(summary: dict) -> str:
    lines = [f"{'method':<15} {'final score':>12} {'final beta':>11} {'at beta 1':>10} {'policy alone':>20} "
             f"{'log pi/q':>9} {'rule dist':>10} {'paper (H 20480)':>16}"]
    for m, r in summary["methods"].items():
        paper = f"{r['paper_final_score']:+.1f}" if r["paper_final_score"] is not None else "-"
        alone = f"{r['policy_score']:+.3f} +- {r['policy_score_se']:.3f}"
        lines.append(f"{m:<15} {r['final_score']:>+12.3f} {r['final_beta']:>11.2f} "
                     f"{r['seeds_at_beta_1']:>5}/{summary['seeds']:<4} {alone:>20} {r['demo_log_rho']:>9.2f} "
                     f"{r['rule_distance']:>10.3f} {paper:>16}")
    lines.append(f"demonstrator    {summary['demonstrator_score']:>+12.3f}  (+- {summary['demonstrator_score_se']:.3f})"
                 f"{'':>52} {'~0':>16}")
    return "\n".join(lines)



