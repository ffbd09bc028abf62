"""`jaxphase reproduce fetch-reward`: Figures A.4 and A.5 of the paper, at CPU or paper scale.

Trains reward phasing V1 (constant), V2 (random) and plain PPO on the sparse target reward (presets in
configs/fetch_<task>/, seeds as one vmap, through the same driver as `jaxphase train`, so each run keeps
its logs, checkpoints and demonstrations and `--resume` continues), measures the rule player's per-step
success on the same protocol, and writes a figure (per-step success and beta against training steps,
mean and min..max over seeds) and a JSON summary.
"""

from __future__ import annotations

import json
import math
import platform
import sys
import time
from pathlib import Path
from typing import Callable

import jax
import numpy as np

from jaxphase.config import ConfigError, TrainConfig, load_config
from jaxphase.logs import read_metrics
from jaxphase.reproduce import Reproduction, _cores, refuse_existing_runs

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
TASKS = ("pick-and-place", "slide")
SCALES = ("cpu", "paper", "smoke")
METHODS = {"RP V1": "reward", "RP V2": "reward_v2", "PPO": "ppo"}  # method -> preset stem ("_cpu" added)
# smoke: seconds per method, to check the pipeline (tests use it); not a result.
SMOKE = ["network.hidden=[16, 16]", "ppo.num_envs=4", "ppo.unroll_length=16", "ppo.num_minibatches=2",
         "ppo.update_epochs=1", "ppo.total_steps=384", "run.chunk_iterations=3", "run.checkpoint_every=2"]
SMOKE_REWARD = ["reward.disc_hidden=[16, 16]", "reward.demo_episodes=2", "reward.disc_minibatches=2",
                "reward.disc_epochs=1", "reward.alpha=0.25", "reward.update_every=1", "reward.late_alpha=0.25"]
# The paper's end values (Figures A.4, A.5) and its rule players' per-step success (spec).
PAPER = {"pick-and-place": {"RP V1": 0.75, "RP V2": 0.035, "demonstrator": 0.36},
         "slide": {"RP V1": 0.23, "RP V2": 0.12, "demonstrator": 0.115}}


def preset(task: str, method: str, scale: str) -> Path:
    stem = METHODS[method] + ("" if scale == "paper" else "_cpu")
    return CONFIGS / f"fetch_{task.replace('-', '_')}" / f"{stem}.yaml"


def method_config(task: str, method: str, scale: str, seeds: int) -> TrainConfig:
    overrides = [f"run.seeds={seeds}"]
    if scale == "smoke":
        overrides += SMOKE + (SMOKE_REWARD if METHODS[method] != "ppo" else [])
    return load_config(preset(task, method, scale), overrides)


def demonstrator_success(cfg: TrainConfig, episodes: int, seed: int = 12345) -> dict:
    """The rule player's per-step and final success on the training protocol (env, horizon, reward form)."""
    from jaxphase.envs_registry import make_env
    from jaxphase.reward.demonstrations import collect

    env, spec = make_env(cfg.env)
    d = collect(env, spec, cfg.env.name, episodes, env.horizon, jax.random.PRNGKey(seed), cfg.reward.demo_noise,
                cfg.reward.demo_jitter)
    per_episode = d.success.reshape(episodes, -1)
    return {"step_success": float(per_episode.mean()),
            "step_success_se": float(per_episode.mean(1).std(ddof=1) / math.sqrt(episodes)),
            "final_success": float(per_episode[:, -1].mean()), "episodes": episodes}


def _floor_success(cfg: TrainConfig, episodes: int, seed: int, action: Callable) -> float:
    """Per-step success of `action(key, size)` played at every step on the training protocol: one jitted vmap
    over episodes of a scan over the horizon."""
    from jaxphase.envs_registry import make_env

    env, spec = make_env(cfg.env)

    def episode(k):
        def step(s, k_step):
            nxt = env.step(s, action(k_step, spec.size))
            return nxt, nxt.metrics["success"]

        # Every floor starts from the same states: env.reset(k).
        return jax.lax.scan(step, env.reset(k), jax.random.split(jax.random.fold_in(k, 1), env.horizon))[1]

    keys = jax.random.split(jax.random.PRNGKey(seed), episodes)
    return float(np.mean(np.asarray(jax.jit(jax.vmap(episode))(keys), np.float64)))


def idle_success(cfg: TrainConfig, episodes: int, seed: int = 12345) -> float:
    """Per-step success of the policy that never moves (zero actions) on the same protocol: the floor that
    episodes whose goal already lies within 5 cm of the object give without any skill."""
    return _floor_success(cfg, episodes, seed, lambda key, size: jax.numpy.zeros((size,)))


def random_success(cfg: TrainConfig, episodes: int, seed: int = 12345) -> float:
    """Per-step success of uniformly random actions in [-1, 1] on the same protocol: what flailing alone gives
    (a high-entropy policy's actions end up near this once the env clips them)."""
    return _floor_success(cfg, episodes, seed,
                          lambda key, size: jax.random.uniform(key, (size,), minval=-1.0, maxval=1.0))


def step_curves(metrics: dict) -> list[dict]:
    """Per seed, ordered by iteration: env steps, per-step success, beta (1 for plain PPO: no phasing)."""
    out = []
    for s in np.unique(metrics["seed"]):
        rows = metrics["seed"] == s
        order = np.argsort(metrics["iteration"][rows])
        beta = metrics["beta"][rows][order]
        out.append({"steps": metrics["env_steps"][rows][order], "success": metrics["step_success"][rows][order],
                    "beta": np.where(np.isnan(beta), 1.0, beta),
                    "disc_acc_policy": metrics["disc_acc_policy"][rows][order],
                    "disc_acc_demo": metrics["disc_acc_demo"][rows][order],
                    "entropy": metrics["entropy"][rows][order]})
    return out


def _last_accuracies(curves: list[dict]) -> list[float] | None:
    """The discriminator's accuracy on policy and demo data in its last training update (mean over seeds)."""
    pairs = []
    for c in curves:
        ok = np.flatnonzero(np.isfinite(c["disc_acc_policy"]))
        if ok.size:
            pairs.append((c["disc_acc_policy"][ok[-1]], c["disc_acc_demo"][ok[-1]]))
    return [float(np.mean([p[0] for p in pairs])), float(np.mean([p[1] for p in pairs]))] if pairs else None


def final_window(curve: dict, fraction: float = 0.1) -> float:
    """Mean per-step success over a seed's last `fraction` of training iterations."""
    n = max(1, int(round(fraction * len(curve["success"]))))
    return float(np.mean(curve["success"][-n:]))


def smooth(x: np.ndarray, k: int) -> np.ndarray:
    """Trailing mean over the last k points."""
    c = np.cumsum(np.insert(np.asarray(x, float), 0, 0.0))
    idx = np.arange(1, len(x) + 1)
    lo = np.maximum(0, idx - k)
    return (c[idx] - c[lo]) / (idx - lo)


def figure(curves: dict[str, list[dict]], demo: float, out: Path, title: str, idle: float | None = None,
           flail: float | None = None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"RP V1": "C0", "RP V2": "C1", "PPO": "C7"}
    fig, (ax, bx, ex) = plt.subplots(3, 1, figsize=(8, 9.5), sharex=True, gridspec_kw={"height_ratios": [2, 1, 1]})
    for m, cs in curves.items():
        n = min(len(c["steps"]) for c in cs)
        steps = cs[0]["steps"][:n]
        k = max(1, n // 30)
        grid = np.array([smooth(c["success"][:n], k) for c in cs])
        ax.plot(steps, grid.mean(0), color=colours.get(m), label=f"{m} ({len(cs)} seeds)")
        ax.fill_between(steps, grid.min(0), grid.max(0), color=colours.get(m), alpha=0.15)
        beta = np.array([c["beta"][:n] for c in cs])
        bx.plot(steps, beta.mean(0), color=colours.get(m), label=m)
        ent = np.array([c["entropy"][:n] for c in cs])
        ex.plot(steps, ent.mean(0), color=colours.get(m), label=m)
    ax.axhline(demo, color="k", ls="--", lw=1, label=f"rule player ({demo:.3f})")
    if idle is not None:
        ax.axhline(idle, color="k", ls=":", lw=1, label=f"zero actions ({idle:.3f})")
    if flail is not None:
        ax.axhline(flail, color="C3", ls=":", lw=1, label=f"uniform random actions ({flail:.3f})")
    ax.set_ylabel(f"per-step success (trailing mean)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    bx.set_ylabel("beta (1 - dense weight)")
    bx.set_ylim(-0.05, 1.05)
    bx.grid(alpha=0.3)
    ex.set_ylabel("policy entropy (nats)")
    ex.set_xlabel("training env steps (per seed)")
    ex.grid(alpha=0.3)
    ex.legend(fontsize=8)
    fig.suptitle("lines: mean over seeds; bands: min..max", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def reproduce_fetch_reward(task: str = "pick-and-place", scale: str = "cpu", seeds: int = 2,
                           out: str | Path | None = None, results: str | Path | None = None, resume: bool = False,
                           demo_episodes: int | None = None, show_progress: bool = True) -> Reproduction:
    from jaxphase.driver import run_training

    if task not in TASKS:
        raise ConfigError(f"--env {task!r}: allowed {', '.join(TASKS)}")
    out = Path(out or f"runs/reproduce-fetch-reward-{task}-{scale}")
    results = Path(results) if results is not None else out
    results.mkdir(parents=True, exist_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    demo_episodes = demo_episodes or (8 if scale == "smoke" else 512)
    say = (lambda msg: print(msg, file=sys.stderr, flush=True)) if show_progress else (lambda msg: None)
    configs = {m: method_config(task, m, scale, seeds) for m in METHODS}  # every preset checked first
    if not resume:
        refuse_existing_runs(out, METHODS.values())
    start = time.perf_counter()
    curves, methods = {}, {}
    for i, (m, cfg) in enumerate(configs.items()):
        run = out / METHODS[m]
        say(f"[{i + 1}/{len(configs)}] {m}: {preset(task, m, scale).name}, {cfg.ppo.total_steps:,} steps x {seeds} "
            f"seeds -> {run}")
        t0 = time.perf_counter()
        result = run_training(cfg, run, resume=resume and (run / "checkpoints").is_dir(), show_progress=show_progress)
        metrics = read_metrics(run / "metrics.csv")
        curves[m] = step_curves(metrics)
        finals = [final_window(c) for c in curves[m]]
        methods[m] = {
            "final_success": float(np.mean(finals)), "final_success_per_seed": finals,
            "final_episode_success": result.final_success,
            "final_beta": float(np.mean([c["beta"][-1] for c in curves[m]])),
            "entropy_start_end": [float(np.mean([c["entropy"][0] for c in curves[m]])),
                                  float(np.mean([c["entropy"][-1] for c in curves[m]]))],
            "disc_acc_policy_demo_last_active": _last_accuracies(curves[m]),
            "peak_success": float(np.mean([np.max(smooth(c["success"], max(1, len(c["success"]) // 30)))
                                           for c in curves[m]])),
            "env_steps_per_seed": result.env_steps, "wall_s": round(time.perf_counter() - t0, 1),
            # from the log: the training's own wall time, also when this call only resumed a finished run
            "train_wall_s": round(float(np.nanmax(metrics["wall_s"])), 1),
            "paper_final_success": PAPER[task].get(m),
            "preset": str(preset(task, m, scale).relative_to(CONFIGS.parent)),
        }
        say(f"    final per-step success {methods[m]['final_success']:.3f} (last 10% of updates), final beta "
            f"{methods[m]['final_beta']:.2f}, trained in {methods[m]['train_wall_s']:.0f} s")
    demo = demonstrator_success(configs["RP V1"], demo_episodes)
    say(f"rule player on the same protocol: per-step success {demo['step_success']:.3f} +- "
        f"{demo['step_success_se']:.3f}, final-step success {demo['final_success']:.3f} ({demo_episodes} episodes)")
    idle = idle_success(configs["RP V1"], demo_episodes)
    say(f"zero actions on the same protocol: per-step success {idle:.3f}")
    flail = random_success(configs["RP V1"], demo_episodes)
    say(f"uniform random actions on the same protocol: per-step success {flail:.3f}")
    v1 = configs["RP V1"]
    summary = {
        "command": f"jaxphase reproduce fetch-reward --env {task} --scale {scale} --seeds {seeds}",
        "env": f"fetch-{task}", "scale": scale, "seeds": seeds, "horizon": 50,
        "backend": v1.env.backend, "reward_form": v1.env.reward_form,
        "demonstrator_success": demo["step_success"], "demonstrator_success_se": demo["step_success_se"],
        "demonstrator_final_success": demo["final_success"], "demonstrator_episodes": demo_episodes,
        "paper_demonstrator_success": PAPER[task]["demonstrator"], "idle_success": idle,
        "random_success": flail, "methods": methods, "wall_s": round(time.perf_counter() - start, 1),
        "train_wall_s": round(sum(r["train_wall_s"] for r in methods.values()), 1),
        "machine": f"{platform.machine()}, {jax.device_count()} {jax.devices()[0].platform} device(s), "
                   f"{_cores()} cores, jax {jax.__version__}",
        "definitions": {
            "final_success": "mean per-step success (share of training steps with the object within 5 cm of the "
                             "goal) over each seed's last 10% of PPO updates, then the mean over seeds",
            "peak_success": "the highest trailing mean (1/30 of the run) of per-step success, mean over seeds",
            "wall_s": "this call's wall time (a --resume of finished runs only re-measures the rule player and the "
                      "floors)",
            "train_wall_s": "the methods' training wall time, from their logs",
            "final_beta": "beta at the end of training (1 = the sparse task alone; plain PPO counts as 1)",
            "idle_success": "per-step success of zero actions (nothing moves) over demonstrator_episodes episodes",
            "random_success": "per-step success of uniformly random actions in [-1, 1] over demonstrator_episodes "
                              "episodes",
            "demonstrator_success": "per-step success of the rule player (demo_noise of the V1 preset) over "
                                    "demonstrator_episodes episodes of the same env and horizon",
        },
    }
    stem = f"fetch-reward-{task}" + ("-smoke" if scale == "smoke" else "")
    title = f"Fetch{'PickAndPlace' if task == 'pick-and-place' else 'Slide'} reward phasing, {scale} scale"
    fig = figure(curves, demo["step_success"], results / f"{stem}.png", title, idle, flail)
    path = results / f"{stem}.json"
    path.write_text(json.dumps(summary, indent=1))
    return Reproduction(summary, fig, path)


def format_summary(summary: dict) -> str:
    lines = [f"{'method':<8} {'final success':>14} {'peak':>7} {'final beta':>11} {'paper':>7} {'train s':>8}"]
    for m, r in summary["methods"].items():
        paper = f"{r['paper_final_success']:.3f}" if r["paper_final_success"] is not None else "-"
        lines.append(f"{m:<8} {r['final_success']:>14.3f} {r['peak_success']:>7.3f} {r['final_beta']:>11.2f} "
                     f"{paper:>7} {r['train_wall_s']:>8.0f}")
    lines.append(f"{'rule':<8} {summary['demonstrator_success']:>14.3f} {'':>7} {'':>11} "
                 f"{summary['paper_demonstrator_success']:>7.3f}")
    lines.append(f"{'zero act':<8} {summary['idle_success']:>14.3f}")
    if "random_success" in summary:
        lines.append(f"{'random':<8} {summary['random_success']:>14.3f}")
    return "\n".join(lines)
