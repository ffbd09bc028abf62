"""`jaxphase reproduce fetch-reward`: Figures A.4 and A.5 of the paper, at CPU or paper scale.

Trains reward phasing V1 (constant), V2 (random), plain PPO and the paper's baselines (HER with
demonstrations on DDPG, SAIL on TD3, RND on PPO) on the sparse target reward (presets in
configs/fetch-<task>/, seeds as one vmap, through the same driver as `jaxphase train`, so each run keeps
its logs, checkpoints and demonstrations and `--resume` continues), measures the rule player's per-step
success on the same protocol, and writes a figure (per-step success and beta against training steps,
mean and min..max over seeds), a JSON summary and a Markdown table (under runs/ unless `--results` says
otherwise: `jaxphase.reproduce.outputs`). The env is named as everywhere (`fetch-pick-and-place`,
`fetch-slide`); the results keep their file names (`fetch-reward-pick-and-place.json`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import platform
import sys
import time
from pathlib import Path
from typing import Callable

import jax
import numpy as np

from jaxphase import method_record
from jaxphase.config import ConfigError, TrainConfig, load_config, load_preset
from jaxphase.logs import read_metrics
from jaxphase.reproduce.outputs import output_dirs, refuse_overwrite
from jaxphase.reproduce.pyflags_temporal import ACT_ONLY, HER_DEMOS, NONE, QUERYABLE, Reproduction, cpu_cores, assumes, \
    refuse_existing_runs

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
ENVS = ("fetch-pick-and-place", "fetch-slide")
TASKS = tuple(e.removeprefix("fetch-") for e in ENVS)  # the short form: results' file stems, FetchConfig.task
SCALES = ("cpu", "paper", "smoke")
# The paper's three presets per task (Figures A.4, A.5): method -> preset stem ("_cpu" added at CPU scale)
PAPER_PRESETS = {"RP V1": "reward", "RP V2": "reward_v2", "PPO": "ppo"}
PRETRAIN_OFF = ["pretrain.bc_steps=0", "pretrain.value_steps=0", "pretrain.dagger_rounds=0"]
CHAIN = (1.0, 0.55)  # the authors' earlier stages' w_init; the last stage starts at the preset's w_init


@dataclasses.dataclass(frozen=True)
class Stage:
    """One training run of the reproduction: a preset stem, overrides, and the run it starts from."""

    run: str  # directory under --out
    stem: str  # preset stem in configs/fetch-<task>/ ("_cpu" added at CPU scale)
    overrides: tuple[str, ...] = ()
    init_from: str | None = None  # another stage's run directory, or WARM_START
    steps_share: int = 1  # the stage trains total_steps / steps_share (the chain's stages split one budget)


WARM_START = "warm-start"


def methods(task: str) -> dict[str, tuple[Stage, ...]]:
    """The rows that train, each a chain of stages (one stage except the authors' chain)."""
    last_w = 0.15 if task == "pick-and-place" else 0.25
    n = len(CHAIN) + 1
    chain, previous = [], None
    for i, w in enumerate(CHAIN + (last_w,)):
        name = f"authors-chain-{i + 1}-w{w:.2f}"
        chain.append(Stage(name, "reward_authors", (f"reward.w_init={w}",), previous, n))
        previous = name
    return {
        "RP V1": (Stage("rp-v1-warm", "reward_warm", tuple(PRETRAIN_OFF), WARM_START),),
        "RP V2": (Stage("rp-v2-warm", "reward_warm", tuple(PRETRAIN_OFF + ["reward.variant=random"]), WARM_START),),
        "PPO (warm start)": (Stage("ppo-warm", "reward_warm", tuple(PRETRAIN_OFF + ["method=ppo"]), WARM_START),),
        "RP V1 appendix": (Stage("rp-v1-appendix", "reward"),),
        "PPO": (Stage("ppo", "ppo"),),
        "authors' chain": tuple(chain),
        HER_DEMOS: (Stage("her_demos", "her_demos"),),
        "SAIL": (Stage("sail", "sail"),),
        "RND": (Stage("rnd", "rnd"),),
    }


def off_policy(path: Path) -> bool:
    """Whether a preset's method trains with the off-policy loop (its record's trainer kind, not its name)."""
    return method_record.is_off_policy(load_preset(path)[0].get("method", TrainConfig.method))


# The rows a call trains when --rows is not given: issue 21's comparison. The baselines (HER + demos, SAIL, RND)
# train with --rows all or by name; with them a CPU-scale call takes about 3 hours instead of under 90 minutes.
DEFAULT_ROWS = ("RP V1", "RP V2", "PPO (warm start)", "RP V1 appendix", "PPO", "authors' chain")
# The on-policy rows' budget per seed at CPU scale (the *_cpu.yaml presets say 614,400): at 307,200 the default
# rows fit 90 minutes on 2 cores (docs/results.md); --steps 614400 is the 2026-12-21 run.
CPU_STEPS = 307_200


# The rows that only pretrain (no RL): the shared warm start's policy (BC then DAgger, which queries the rule in
# the states the clone visits) and plain BC on the recorded demonstrations (act-only: dagger_rounds 0).
WARM_ROW, BC_ROW = "BC + DAgger (warm start)", "BC"
BC_ONLY = "bc-only"  # the plain-BC pretraining's run directory under --out
METHODS = tuple(methods("pick-and-place")) + (WARM_ROW, BC_ROW)
# How much each assumption asks of the demonstrator: a row assumes the most that any of its stages does.
STRENGTH = {NONE: 0, ACT_ONLY: 1, QUERYABLE: 2}


def row_assumes(stages: tuple[Stage, ...], configs: dict[str, TrainConfig], warm_cfg: TrainConfig) -> str:
    """What a row needs of the demonstrator, read from its stages' configs and, for a row that starts from the
    shared warm start, from the warm start's config too (its DAgger rounds label the clone's states with the
    rule, so every warm row assumes a queryable rule although its own config turns pretraining off)."""
    labels = [assumes(configs[st.run]) for st in stages]
    if any(st.init_from == WARM_START for st in stages):
        labels.append(assumes(warm_cfg))
    return max(labels, key=STRENGTH.__getitem__)


# smoke: seconds per method, to check the pipeline (tests use it); not a result.
SMOKE = ["network.hidden=[16, 16]", "ppo.num_envs=4", "ppo.unroll_length=16", "ppo.num_minibatches=2",
         "ppo.update_epochs=1", "ppo.total_steps=384", "run.chunk_iterations=3", "run.checkpoint_every=2"]
SMOKE_REWARD = ["reward.disc_hidden=[16, 16]", "reward.demo_episodes=4", "reward.disc_minibatches=2",
                "reward.disc_epochs=1", "reward.alpha=0.25", "reward.update_every=1", "reward.late_alpha=0.25"]
SMOKE_PRETRAIN = ["pretrain.bc_steps=20", "pretrain.value_steps=20", "pretrain.batch_size=64",
                  "pretrain.dagger_rounds=1", "pretrain.dagger_episodes=2", "pretrain.dagger_steps=10"]
SMOKE_OFFPOLICY = ["offpolicy.hidden=[16, 16]", "offpolicy.num_envs=2", "offpolicy.updates=2", "offpolicy.batch_size=32",
                   "offpolicy.buffer_size=1000", "offpolicy.total_steps=300", "run.chunk_iterations=3",
                   "run.checkpoint_every=2"]
SMOKE_DEMOS = {"her_demos": ["her.demo_episodes=2", "her.demo_batch_size=8"],
               "sail": ["sail.demo_episodes=2", "sail.demo_buffer_size=200", "sail.teacher_batch_size=8",
                        "sail.disc_hidden=[8]", "sail.disc_steps=1"]}
# The paper's end values (Figures A.4, A.5) and its rule players' per-step success (spec).
PAPER = {"pick-and-place": {"RP V1": 0.75, "RP V2": 0.035, "demonstrator": 0.36},
         "slide": {"RP V1": 0.23, "RP V2": 0.12, "demonstrator": 0.115}}


def fetch_task(env: str) -> str:
    """The task of a Fetch env name ("fetch-slide" -> "slide"); the short form passes through (this module's
    functions take either). A ConfigError naming --env and the allowed names otherwise."""
    task = env.removeprefix("fetch-")
    if task not in TASKS:
        raise ConfigError(f"--env {env!r}: allowed {', '.join(ENVS)}")
    return task


def preset_path(task: str, stem: str, scale: str) -> Path:
    return CONFIGS / f"fetch-{task}" / f"{stem}{'' if scale == 'paper' else '_cpu'}.yaml"


def preset(task: str, method: str, scale: str) -> Path:
    """The paper's preset of `method` (RP V1, RP V2 or PPO)."""
    return preset_path(task, PAPER_PRESETS[method], scale)


def default_steps(scale: str) -> int | None:
    """The on-policy rows' budget per seed when --steps is not given (None: the presets' own)."""
    return CPU_STEPS if scale == "cpu" else None


def stage_config(task: str, stage: Stage, scale: str, seeds: int, steps: int | None = None) -> TrainConfig:
    """The stage's preset with its overrides; `steps` replaces an on-policy row's ppo.total_steps (the chain's
    stages split it); the off-policy rows keep their presets' budgets."""
    path = preset_path(task, stage.stem, scale)
    overrides = [f"run.seeds={seeds}"]
    offpolicy = off_policy(path)
    if scale == "smoke" and offpolicy:
        overrides += SMOKE_OFFPOLICY + SMOKE_DEMOS[stage.stem]
    elif scale == "smoke":
        overrides += SMOKE + SMOKE_REWARD + (SMOKE_PRETRAIN if stage.stem == "reward_warm" else [])
    overrides += list(stage.overrides)
    if steps is not None and not offpolicy:
        overrides.append(f"ppo.total_steps={steps}")
    cfg = load_config(path, overrides)
    if stage.steps_share > 1:
        cfg = load_config(path, overrides + [f"ppo.total_steps={max(cfg.ppo.batch_size, cfg.ppo.total_steps // stage.steps_share)}"])
    return cfg


def warm_start_config(task: str, scale: str, seeds: int) -> TrainConfig:
    overrides = [f"run.seeds={seeds}"] + (SMOKE + SMOKE_REWARD + SMOKE_PRETRAIN if scale == "smoke" else [])
    return load_config(preset_path(task, "reward_warm", scale), overrides)


def method_config(task: str, method: str, scale: str, seeds: int, steps: int | None = None) -> TrainConfig:
    """The config of a one-stage row (the first stage of the chain)."""
    return stage_config(task, methods(task)[method][0], scale, seeds, steps)


def select_rows(task: str, rows: tuple[str, ...] | None) -> dict[str, tuple[Stage, ...]]:
    """The rows to train, in the figure's order: `rows` by name, ("all",) for every row, None for DEFAULT_ROWS."""
    all_rows = methods(task)
    if rows is not None and not rows:
        raise ConfigError(f"--rows: name at least one of {', '.join(all_rows)}, or all")
    wanted = DEFAULT_ROWS if rows is None else tuple(all_rows) if tuple(rows) == ("all",) else rows
    unknown = sorted(set(wanted) - set(all_rows) - {WARM_ROW, BC_ROW})
    if unknown:
        raise ConfigError(f"--rows {unknown[0]!r}: allowed {', '.join(METHODS)}, or all")
    return {m: st for m, st in all_rows.items() if m in wanted}


def policy_step_success(run: Path, episodes: int, seed: int = 12345, sample: bool = True) -> list[float]:
    """Per seed, the per-step success of a run's newest policy on its training protocol (actions sampled as in
    training, or the mean), over `episodes` episodes of one jitted vmap."""
    from jaxphase.onpolicy.train import make_train
    from jaxphase.runs import run_demonstrations
    from jaxphase.stages import load_run

    cfg, state, _ = load_run(run)
    trainer = make_train(cfg, demonstrations=run_demonstrations(cfg, run))
    env, spec = trainer.env, trainer.action_spec
    from jaxphase import distributions
    from jaxphase.networks import ActorCritic

    def one_seed(model):
        def episode(k):
            def step(s, k_step):
                x = model[1].normalize(s.obs) if cfg.ppo.normalize_observations else s.obs
                means, log_std, logits = trainer.network.apply(model[0], x, method=ActorCritic.policy)
                a = distributions.sample(k_step, means, log_std, logits) if sample else \
                    distributions.mode(means, log_std, logits)
                nxt = env.step(s, distributions.to_env(a, spec))
                return nxt, nxt.metrics["step_success"]

            return jax.lax.scan(step, env.reset(k), jax.random.split(jax.random.fold_in(k, 1), env.horizon))[1]

        return jax.vmap(episode)(jax.random.split(jax.random.PRNGKey(seed), episodes)).mean()

    models = (state.params, state.obs_stats)
    return [float(x) for x in np.asarray(jax.jit(lambda m: jax.lax.map(one_seed, m))(models))]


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
            return nxt, nxt.metrics["step_success"]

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


def mean_training_success(curves: list[dict]) -> list[float]:
    """Per seed: the mean per-step success over all of its training updates (a chain's stages joined): the
    success its training episodes had, the cost of learning."""
    return [float(np.nanmean(c["success"])) for c in curves]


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


def rule_level_columns(curves: list[dict], level: float, k: int = 10) -> dict:
    """The training-time columns of issue 38 against the rule player's per-step success `level`: per seed, the
    share of training updates (each the same number of episodes) whose per-step success was below it, and the
    env steps until the trailing mean over `k` updates first reached it (None: never; the median counts never
    as infinitely late)."""
    from jaxphase.reproduce.pyflags_temporal import median_steps

    below = [float(np.mean(np.asarray(c["success"]) < level)) for c in curves]
    reach = []
    for c in curves:
        hit = np.flatnonzero(smooth(c["success"], k) >= level)
        reach.append(int(c["steps"][hit[0]]) if hit.size else None)
    return {"below_rule_share": float(np.mean(below)), "below_rule_share_per_seed": below,
            "steps_to_rule": median_steps(reach), "steps_to_rule_per_seed": reach}


def smooth(x: np.ndarray, k: int) -> np.ndarray:
    """Trailing mean over the last k points."""
    c = np.cumsum(np.insert(np.asarray(x, float), 0, 0.0))
    idx = np.arange(1, len(x) + 1)
    lo = np.maximum(0, idx - k)
    return (c[idx] - c[lo]) / (idx - lo)


# One colour per row, none shared with another row or with the floors' lines (C3: random actions; black: the rule
# player, zero actions; the BC line takes its warm-start rows' C2)
COLOURS = {"RP V1": "C0", "RP V2": "C1", "PPO": "C7", "PPO (warm start)": "C2", "RP V1 appendix": "C4",
           "authors' chain": "C5", HER_DEMOS: "C8", "SAIL": "C9", "RND": "C6"}


def figure(curves: dict[str, list[dict]], demo: float, out: Path, title: str, idle: float | None = None,
           flail: float | None = None, bc: float | None = None, bc_only: float | None = None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = COLOURS
    fig, (ax, bx, ex) = plt.subplots(3, 1, figsize=(9, 10), sharex=True, gridspec_kw={"height_ratios": [2, 1, 1]})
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
    if bc is not None:
        ax.axhline(bc, color="C2", ls="-.", lw=1, label=f"{WARM_ROW} ({bc:.3f})")
    if bc_only is not None:
        ax.axhline(bc_only, color="C4", ls="-.", lw=1, label=f"{BC_ROW}, recorded demonstrations ({bc_only:.3f})")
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


def _chain_curves(stage_curves: list[list[dict]]) -> list[dict]:
    """Per seed, the stages' curves joined end to end (each stage's steps offset by the ones before it)."""
    out = []
    for per_stage in zip(*stage_curves):
        offset, parts = 0, []
        for c in per_stage:
            parts.append({**c, "steps": c["steps"] + offset})
            offset += int(c["steps"][-1])
        out.append({k: np.concatenate([p[k] for p in parts]) for k in parts[0]})
    return out


def spread_check(per_seed: dict[str, list[float]], method: str, others: tuple[str, ...]) -> dict:
    """Whether `method` beats each of `others` by more than the seed spread: its worst seed above their best."""
    mine = per_seed.get(method)
    out = {}
    for o in others:
        if mine is None or o not in per_seed:
            continue
        out[o] = bool(min(mine) > max(per_seed[o]))
    return out


def reproduce_fetch_reward(env: str = "fetch-pick-and-place", scale: str = "cpu", seeds: int = 2,
                           out: str | Path | None = None, results: str | Path | None = None, resume: bool = False,
                           demo_episodes: int | None = None, show_progress: bool = True,
                           rows: tuple[str, ...] | None = None, steps: int | None = None,
                           force: bool = False) -> Reproduction:
    """The comparison's rows (`rows`: names, ("all",), or None for DEFAULT_ROWS; the two pretrain-only rows and the
    warm start always), one after the other in this process, the on-policy rows at `steps` env steps per seed
    (default: CPU_STEPS at CPU scale, the presets' budgets otherwise): the shared warm start (`jaxphase
    pretrain`: BC, value pretraining, DAgger) and its policy as the row "BC + DAgger (warm start)", plain BC on
    the same recorded demonstrations (row "BC", act-only), the floors, then RP V1, RP V2 and PPO from the warm
    start (`--init-from`), the appendix-faithful RP V1 and PPO from scratch, the authors' chain of stages and
    the baselines. Every row carries `assumes` and `mean_training_success`. The figure and JSON are rewritten
    after each row (`rows_pending` lists those still to train), so a stopped run keeps what it finished. `env`:
    fetch-pick-and-place or fetch-slide (or the short task). They go to `results` (default `out`, default under
    runs/); a committed file there is refused before any training unless `force`."""
    from jaxphase.driver import run_pretrain, run_training

    task = fetch_task(env)
    if scale not in SCALES:
        raise ConfigError(f"--scale {scale!r}: allowed {', '.join(SCALES)}")
    all_rows = methods(task)
    rows = select_rows(task, rows)
    steps_given = steps
    steps = default_steps(scale) if steps is None else steps
    warm_cfg = warm_start_config(task, scale, seeds)
    least = warm_cfg.ppo.batch_size * len(all_rows["authors' chain"])  # a PPO batch per stage of the chain
    if steps is not None and steps < least:
        raise ConfigError(f"--steps {steps}: allowed {least:,} or more (one PPO batch of {warm_cfg.ppo.batch_size:,} "
                          f"per stage of the authors' chain)")
    out, results = output_dirs("fetch-reward", scale, out, results, task)
    stem = f"fetch-reward-{task}" + ("-smoke" if scale == "smoke" else "")  # the committed results' names
    demo_episodes = demo_episodes or (8 if scale == "smoke" else 512)
    eval_episodes = 4 if scale == "smoke" else 256
    say = (lambda msg: print(msg, file=sys.stderr, flush=True)) if show_progress else (lambda msg: None)
    configs = {st.run: stage_config(task, st, scale, seeds, steps) for stages in rows.values() for st in stages}
    if not resume:
        refuse_existing_runs(out, [WARM_START, BC_ONLY] + list(configs))
    refuse_overwrite([results / f"{stem}{ext}" for ext in (".json", ".png", ".md")], force)
    results.mkdir(parents=True, exist_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    n_jobs = 2 + len(configs)  # the warm start, plain BC, then the rows' stages
    job = 2
    warm_dir = out / WARM_START
    if resume and (warm_dir / "pretrain.json").is_file() and (warm_dir / "checkpoints").is_dir():
        warm = json.loads((warm_dir / "pretrain.json").read_text())
        say(f"[1/{n_jobs}] warm start: kept {warm_dir}")
    else:
        say(f"[1/{n_jobs}] warm start: behaviour cloning + value pretraining + {warm_cfg.pretrain.dagger_rounds} "
            f"DAgger rounds on {warm_cfg.reward.demo_episodes} demonstration episodes x {seeds} seeds -> {warm_dir}")
        warm = run_pretrain(warm_cfg, warm_dir, show_progress=show_progress)
    bc_row = pretrained_row(warm_dir, warm, warm_cfg, eval_episodes, task, scale)
    bc_sampled = bc_row["final_success_per_seed"]
    say(f"{WARM_ROW}: per-step success {bc_row['final_success']:.3f} sampled, "
        f"{bc_row['mode_success']:.3f} with the mean action ({eval_episodes} episodes per seed)")
    bc_dir = out / BC_ONLY
    bc_cfg = dataclasses.replace(warm_cfg, pretrain=dataclasses.replace(warm_cfg.pretrain, dagger_rounds=0))
    if resume and (bc_dir / "pretrain.json").is_file() and (bc_dir / "checkpoints").is_dir():
        bc_only = json.loads((bc_dir / "pretrain.json").read_text())
    else:
        say(f"[2/{n_jobs}] plain BC on the same {bc_cfg.reward.demo_episodes} recorded episodes (no DAgger) -> {bc_dir}")
        bc_only = run_pretrain(bc_cfg, bc_dir, show_progress=show_progress)
    plain_row = pretrained_row(bc_dir, bc_only, bc_cfg, eval_episodes, task, scale)
    say(f"{BC_ROW}: per-step success {plain_row['final_success']:.3f} sampled, {plain_row['mode_success']:.3f} "
        f"with the mean action")
    v1 = stage_config(task, all_rows["RP V1 appendix"][0], scale, seeds)
    demo = demonstrator_success(v1, demo_episodes)
    rule_level = demo["step_success"]  # the level the training-time columns compare with
    say(f"rule player on the same protocol: per-step success {demo['step_success']:.3f} +- "
        f"{demo['step_success_se']:.3f}, final-step success {demo['final_success']:.3f} ({demo_episodes} episodes)")
    idle = idle_success(v1, demo_episodes)
    flail = random_success(v1, demo_episodes)
    say(f"zero actions / uniform random actions on the same protocol: per-step success {idle:.3f} / {flail:.3f}")
    curves, methods_out, per_seed = {}, {}, {}

    def write(done: tuple[str, ...]) -> Reproduction:
        """The figure and JSON of the rows done so far (after each row, so a stopped run keeps them)."""
        ordered = {**{m: methods_out[m] for m in rows if m in done}, WARM_ROW: bc_row, BC_ROW: plain_row}
        summary = {
            "command": f"jaxphase reproduce fetch-reward --env fetch-{task} --scale {scale} --seeds {seeds}"
                       + (f" --steps {steps_given}" if steps_given is not None else "")
                       + ("" if tuple(rows) == DEFAULT_ROWS else " --rows all" if len(rows) == len(all_rows)
                          else f" --rows {','.join(rows)}"),
            "on_policy_steps_per_seed": steps,
            "env": f"fetch-{task}", "scale": scale, "seeds": seeds, "horizon": 50,
            "backend": v1.env.backend, "reward_form": v1.env.reward_form,
            "demonstrator_success": demo["step_success"], "demonstrator_success_se": demo["step_success_se"],
            "demonstrator_final_success": demo["final_success"], "demonstrator_episodes": demo_episodes,
            "paper_demonstrator_success": PAPER[task]["demonstrator"], "idle_success": idle,
            "random_success": flail, "methods": ordered,
            "rp_v1_beats_by_more_than_the_seed_spread": spread_check({**per_seed, WARM_ROW: bc_sampled}, "RP V1",
                                                                     ("RP V2", "PPO (warm start)", WARM_ROW, "PPO")),
            "wall_s": round(time.perf_counter() - start, 1),
            "train_wall_s": round(sum(r["train_wall_s"] for r in ordered.values()), 1),
            "rows_pending": [m for m in rows if m not in done],
            "machine": f"{platform.machine()}, {jax.device_count()} {jax.devices()[0].platform} device(s), "
                       f"{cpu_cores()} cores, jax {jax.__version__}",
            "definitions": {
                "final_success": "mean per-step success (share of training steps with the object within 5 cm of the "
                                 "goal) over each seed's last 10% of PPO updates (the chain: of its last stage), then "
                                 "the mean over seeds; the pretrain-only rows (BC + DAgger, the warm start; BC, "
                                 "plain cloning of the recorded demonstrations): their policy, actions sampled as "
                                 "in training, eval_episodes episodes per seed",
                "assumes": "what the row needs of the demonstrator: 'act-only' (recorded demonstrations), "
                           "'queryable rule' (the rule's action in states the policy visits: DAgger, so every row "
                           "from the warm start) or 'none'",
                "mean_training_success": "mean per-step success over all of a seed's training updates (a chain's "
                                         "stages joined), mean over seeds: the cost of learning; BC + DAgger: the "
                                         "clone's measured play before each DAgger round and after the last; BC: "
                                         "its final_success (it plays no episode while it learns)",
                "below_rule_share": "share of a seed's training updates whose per-step success was below the rule "
                                    "player's (demonstrator_success), mean over seeds",
                "steps_to_rule": "env steps until a seed's training per-step success (trailing mean over 10 "
                                 "updates) first reached the rule player's; the median over seeds, never counted as "
                                 "infinitely late (None: half or more never did)",
                "seed_spread": "max - min of final_success over seeds",
                "final_episode_success": "episode success (the object at the goal on an episode's last step) of each "
                                         "seed's last logged iteration, mean over seeds: that iteration's few "
                                         "episodes only (HER + demos and SAIL: 2 or 4 per seed), so coarse and noisy",
                "rp_v1_beats_by_more_than_the_seed_spread": "per other row: RP V1's worst seed above that row's best",
                "peak_success": "the highest trailing mean (1/30 of the run) of per-step success, mean over seeds",
                "wall_s": "this call's wall time (a --resume of finished runs only re-measures the floors)",
                "train_wall_s": "the rows' training wall time, from their logs (the pretrain-only rows: their "
                                "pretraining's)",
                "rows_pending": "the rows asked for that have not finished training yet (empty once the call ends); "
                                "the same command with --resume continues them",
                "final_beta": "beta at the end of training (1 = the sparse task alone; plain PPO counts as 1)",
                "idle_success": "per-step success of zero actions (nothing moves) over demonstrator_episodes episodes",
                "random_success": "per-step success of uniformly random actions in [-1, 1] over demonstrator_episodes "
                                  "episodes",
                "demonstrator_success": "per-step success of the rule player over demonstrator_episodes episodes of the "
                                        "same env and horizon",
            },
        }
        title = f"fetch-{task} reward phasing, {scale} scale"
        fig = figure(curves, demo["step_success"], results / f"{stem}.png", title, idle, flail,
                     bc=bc_row["final_success"], bc_only=plain_row["final_success"])
        path = results / f"{stem}.json"
        path.write_text(json.dumps(summary, indent=1))
        (results / f"{stem}.md").write_text(markdown_table(summary) + "\n")
        return Reproduction(summary, fig, path)

    rep = None
    for m, stages in rows.items():
        stage_curves, wall, train_wall, result, metrics = [], 0.0, 0.0, None, None
        for st in stages:
            job += 1
            run, cfg = out / st.run, configs[st.run]
            init = None if st.init_from is None else out / st.init_from
            say(f"[{job}/{n_jobs}] {m}: {preset_path(task, st.stem, scale).name} {' '.join(st.overrides)}, "
                f"{cfg.iterations * cfg.steps_per_iteration:,} steps x {seeds} seeds{f' from {init.name}' if init else ''} -> {run}")
            t0 = time.perf_counter()
            continuing = resume and (run / "checkpoints").is_dir() and any((run / "checkpoints").iterdir())
            result = run_training(cfg, run, resume=continuing, show_progress=show_progress,
                                  init_from=None if continuing else init)
            metrics = read_metrics(run / "metrics.csv")
            stage_curves.append(step_curves(metrics))
            wall += time.perf_counter() - t0
            train_wall += float(np.nanmax(metrics["wall_s"]))
        curves[m] = _chain_curves(stage_curves) if len(stages) > 1 else stage_curves[0]
        last = stage_curves[-1]  # the final window: the last stage's last 10%
        finals = [final_window(c) for c in last]
        per_seed[m] = finals
        training = mean_training_success(curves[m])
        methods_out[m] = {
            "assumes": row_assumes(stages, configs, warm_cfg),
            "final_success": float(np.mean(finals)), "final_success_per_seed": finals,
            "mean_training_success": float(np.mean(training)), "mean_training_success_per_seed": training,
            **rule_level_columns(curves[m], rule_level),
            "seed_spread": float(np.max(finals) - np.min(finals)),
            "final_episode_success": result.final_success,
            "final_beta": float(np.mean([c["beta"][-1] for c in last])),
            "entropy_start_end": [float(np.mean([c["entropy"][0] for c in curves[m]])),
                                  float(np.mean([c["entropy"][-1] for c in curves[m]]))],
            "disc_acc_policy_demo_last_active": _last_accuracies(curves[m]),
            "peak_success": float(np.mean([np.max(smooth(c["success"], max(1, len(c["success"]) // 30)))
                                           for c in curves[m]])),
            "env_steps_per_seed": int(sum(configs[st.run].iterations * configs[st.run].steps_per_iteration
                                          for st in stages)),
            "wall_s": round(wall, 1), "train_wall_s": round(train_wall, 1),
            "paper_final_success": PAPER[task].get(m),
            "presets": [str(preset_path(task, st.stem, scale).relative_to(CONFIGS.parent)) for st in stages],
            "overrides": [list(st.overrides) for st in stages],
            "init_from": [st.init_from for st in stages],
        }
        say(f"    final per-step success {methods_out[m]['final_success']:.3f} (seeds "
            f"{', '.join(f'{x:.3f}' for x in finals)}; last 10% of the last stage's updates), final beta "
            f"{methods_out[m]['final_beta']:.2f}, trained in {train_wall:.0f} s")
        rep = write(done=tuple(methods_out))
        say(f"    figure and summary so far ({len(methods_out)} of {len(rows)} rows): {rep.figure}, {rep.json}")
    return rep or write(done=())


def pretrained_row(run: Path, pretrain: dict, cfg: TrainConfig, eval_episodes: int, task: str, scale: str) -> dict:
    """A row for a policy that only pretrained (no RL): its sampled and mean-action success, and the cost of
    learning as `mean_training_success` defines it."""
    sampled = policy_step_success(run, eval_episodes, sample=True)
    mode = policy_step_success(run, eval_episodes, sample=False)
    rounds = pretrain.get("dagger_step_success_per_seed")  # per seed: the clone's play before each round, and after
    training = [float(np.mean(r)) for r in rounds] if rounds else list(sampled)
    return {
        "assumes": assumes(cfg),
        "final_success": float(np.mean(sampled)), "final_success_per_seed": sampled,
        "seed_spread": float(np.max(sampled) - np.min(sampled)),
        "mean_training_success": float(np.mean(training)), "mean_training_success_per_seed": training,
        "mode_success": float(np.mean(mode)), "mode_success_per_seed": mode, "eval_episodes": eval_episodes,
        "pretrain": {k: v for k, v in pretrain.items() if not k.endswith("_per_seed") or k.startswith("dagger")},
        "paper_final_success": None, "train_wall_s": pretrain.get("wall_s", math.nan),
        "presets": [str(preset_path(task, "reward_warm", scale).relative_to(CONFIGS.parent))],
        "overrides": [[] if cfg.pretrain.dagger_rounds else ["pretrain.dagger_rounds=0"]],
    }


def markdown_table(summary: dict) -> str:
    """The summary as the Markdown table of docs/results.md: a row per method with what it assumes, its final
    and mean training per-step success (per seed), its updates below the rule player and its steps to reach it."""
    def seeds(values, spec=".3f"):
        return ", ".join(format(v, spec) for v in values)

    def steps(values):
        return ", ".join("never" if v is None else f"{v:,}" for v in values)

    lines = ["| row | assumes | final per-step success (seeds) | mean training success (seeds) | updates below the "
             "rule player | env steps to the rule player's level (seeds) |", "| --- | --- | --- | --- | --- | --- |"]
    for m, r in summary["methods"].items():
        below, reach = "-", "-"
        if "below_rule_share" in r:
            below = f"{r['below_rule_share']:.0%} ({seeds(r['below_rule_share_per_seed'], '.0%')})"
            reach = steps(r["steps_to_rule_per_seed"])
        lines.append(f"| {m} | {r['assumes']} | **{r['final_success']:.3f}** ({seeds(r['final_success_per_seed'])}) "
                     f"| **{r['mean_training_success']:.3f}** ({seeds(r['mean_training_success_per_seed'])}) | "
                     f"{below} | {reach} |")
    lines.append(f"| rule player | | **{summary['demonstrator_success']:.3f}** +- "
                 f"{summary['demonstrator_success_se']:.3f} | | | |")
    lines.append(f"| zero actions / uniform random actions | | **{summary['idle_success']:.3f}** / "
                 f"**{summary['random_success']:.3f}** | | | |")
    return "\n".join(lines)


def format_summary(summary: dict) -> str:
    lines = [f"{'method':<24} {'assumes':<15} {'final success':>14} {'per seed':>16} {'mean train':>11} {'peak':>7} "
             f"{'final beta':>11} {'paper':>7} {'train s':>8}"]
    for m, r in summary["methods"].items():
        paper = f"{r['paper_final_success']:.3f}" if r.get("paper_final_success") is not None else "-"
        seeds = ", ".join(f"{x:.3f}" for x in r["final_success_per_seed"])
        peak = f"{r['peak_success']:.3f}" if "peak_success" in r else "-"
        beta = f"{r['final_beta']:.2f}" if "final_beta" in r else "-"
        train = f"{r['mean_training_success']:.3f}" if "mean_training_success" in r else "-"
        lines.append(f"{m:<24} {r.get('assumes', '-'):<15} {r['final_success']:>14.3f} {seeds:>16} {train:>11} "
                     f"{peak:>7} {beta:>11} {paper:>7} {r['train_wall_s']:>8.0f}")
    lines.append(f"{'rule player':<40} {summary['demonstrator_success']:>14.3f} {'':>16} {'':>11} {'':>7} {'':>11} "
                 f"{summary['paper_demonstrator_success']:>7.3f}")
    lines.append(f"{'zero actions':<40} {summary['idle_success']:>14.3f}")
    lines.append(f"{'random actions':<40} {summary['random_success']:>14.3f}")
    checks = summary.get("rp_v1_beats_by_more_than_the_seed_spread", {})
    if checks:
        lines.append("RP V1 above, by more than the seed spread: " +
                     ", ".join(f"{k} {'yes' if v else 'no'}" for k, v in checks.items()))
    return "\n".join(lines)
