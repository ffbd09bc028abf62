"""`jaxphase eval RUN`: restore the newest checkpoint of a run and play episodes with its policy; and the
demonstrator's score on a training protocol, the line a phasing run's policy must pass."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import yaml

from envs.contract import demonstrator_of, episode_metrics_of
from jaxphase.config import ConfigError, TrainConfig, config_from_dict
from jaxphase.envs_registry import make_env


class EvalError(ValueError):
    pass


@dataclasses.dataclass
class EvalResult:
    episodes: int
    mean_return: float
    std_return: float
    mean_score: float
    success: float
    checkpoint: int | None = None
    video: Path | None = None
    sampled: bool = False

    def __str__(self) -> str:
        where = f"checkpoint {self.checkpoint}, " if self.checkpoint is not None else ""
        how = "sampled actions" if self.sampled else "deterministic policy"
        text = (f"{where}{self.episodes} episodes ({how}, seed 0 of the run): return "
                f"{self.mean_return:.3f} +- {self.std_return:.3f}, game score {self.mean_score:+.3f}, "
                f"success {self.success:.3f}")
        return text + (f"\nvideo: {self.video}" if self.video is not None else "")


def evaluate_policy(trainer, model, episodes: int = 8, seed: int = 0, video: str | None = None,
                    sample: bool = False) -> EvalResult:
    """Play `episodes` full episodes with the policy `model` = (params, obs_stats): its mode, or with `sample`
    actions drawn as in training (what a phased policy's scores in docs/results.md are measured with). For
    an off-policy run (`jaxphase.offpolicy`) `model` is its seed's train state and the actor is deterministic."""
    env, horizon = trainer.env, env_horizon(trainer)
    contract = episode_metrics_of(env)

    def act(obs, k):
        return trainer.act_with(model, obs, k, sample)

    def episode(key):
        s = env.reset(key)

        def body(carry, k):
            s, done = carry
            nxt = env.step(s, act(s.obs, k))
            alive = 1.0 - done
            m = nxt.metrics
            out = (nxt.reward * alive, contract.step_score(nxt.reward, m) * alive,
                   contract.step_success(nxt.reward, m) * alive, nxt.pipeline_state)
            return (nxt, jnp.maximum(done, nxt.done)), out

        _, (r, score, success, games) = jax.lax.scan(body, (s, jnp.zeros(())),
                                                     jax.random.split(jax.random.fold_in(key, 1), horizon))
        return r.sum(), score.sum(), success.max(), games

    keys = jax.random.split(jax.random.PRNGKey(seed), episodes)
    returns, scores, successes, games = jax.jit(jax.vmap(episode))(keys)
    out = None
    if video is not None:
        from envs.pyflags.render import save_rollout_video

        out = save_rollout_video(jax.tree.map(lambda x: x[0], games), env.arena(), video)
    return EvalResult(episodes, float(np.mean(returns)), float(np.std(returns)), float(np.mean(scores)),
                      float(np.mean(successes)), video=out, sampled=sample)


def evaluate(run: str | Path, episodes: int = 8, seed: int = 0, video: str | None = None,
             sample: bool = False) -> EvalResult:
    """Restore the newest checkpoint of a run directory and evaluate seed 0's policy."""
    run = Path(run)
    cfg_path = run / "config.yaml"
    if not cfg_path.is_file():
        raise EvalError(f"{run}: not a run directory (no config.yaml); give the --out of `jaxphase train`")
    try:
        cfg = config_from_dict(yaml.safe_load(cfg_path.read_text()))
    except ConfigError as err:
        raise EvalError(f"{cfg_path}: {err}") from None
    from jaxphase.checkpoint import CheckpointFormatError
    from jaxphase.runs import make_trainer, restore_latest, run_demonstrations

    try:  # e.g. a demo file or a plugin that the run's config names and that is gone
        trainer = make_trainer(cfg, demonstrations=run_demonstrations(cfg, run))
    except ConfigError as err:
        raise EvalError(f"{cfg_path}: {err}") from None
    try:
        restored = restore_latest(run, cfg, trainer)
    except CheckpointFormatError as err:  # its structure differs from what its config builds now: one line
        raise EvalError(str(err)) from None
    if restored is None:
        raise EvalError(f"{run}: no checkpoint to evaluate")
    step, state = restored
    seed0 = lambda tree: jax.tree.map(lambda x: x[0], tree)
    model = seed0(trainer.policy_model(state))
    result = evaluate_policy(trainer, model, episodes, seed, video, sample)
    result.checkpoint = step
    return result


def env_horizon(trainer) -> int:
    """The episode length of the trainer's env (Fetch's 50, not PyFlags' default in the config)."""
    return int(getattr(trainer.env, "horizon", trainer.config.env.horizon))


def game_score(env, act, horizon: int, key: jax.Array) -> jax.Array:
    """The episode score (the env's `EpisodeMetrics`: PyFlags' captures minus conceded) over one
    `horizon`-step episode of `env` played by `act(state, key) -> env action` (jittable, vmappable over keys)."""
    k_reset, k_play = jax.random.split(key)
    contract = episode_metrics_of(env)

    def body(s, k):
        nxt = env.step(s, act(s, k))
        return nxt, contract.step_score(nxt.reward, nxt.metrics)

    _, score = jax.lax.scan(body, env.reset(k_reset), jax.random.split(k_play, horizon))
    return score.sum()


def demonstrator_score(cfg: TrainConfig, episodes: int, seed: int = 12345, env=None,
                       demonstrator=None) -> tuple[float, float]:
    """Mean and standard error of the episode score of the eps-noisy rule player (the demonstrator; PyFlags:
    as blue) over `episodes` episodes of the training protocol (same env, horizon, opponent and noise).
    `env`, `demonstrator`: a trainer's own (default: the env `cfg.env` names and its demonstrator)."""
    t = cfg.temporal
    given = (lambda _: _act_only(demonstrator)) if demonstrator is not None else None
    per_step = t.demo_noise_mode == "per_step"  # the player temporal phasing mixes with (Fetch's presets: per step)
    return _player_score(cfg, given or (lambda e: _act_only(demonstrator_of(e, noise=t.demo_noise, jitter=t.demo_jitter,
                                                                            per_step=per_step))),
                         episodes, seed, env)


def _act_only(demonstrator):
    return lambda s, k: demonstrator.act(s, k)[0]


def _label_only(demonstrator):
    return lambda s, _: demonstrator.label(s)


def rule_score(cfg: TrainConfig, episodes: int, seed: int = 12345) -> tuple[float, float]:
    """Mean and standard error of the game score of the clean rule player (no noise) as blue on the training
    protocol: the level a policy must pass to do better than the rule it learned from."""
    return _player_score(cfg, lambda env: _label_only(demonstrator_of(env, noise=0.0, label="rule")), episodes, seed)


def _player_score(cfg: TrainConfig, player, episodes: int, seed: int, env=None) -> tuple[float, float]:
    """Mean and standard error of the episode score of `player(env)` (a jittable act(state, key))."""
    if env is None:
        env, _ = make_env(cfg.env)
    act = player(env)
    keys = jax.random.split(jax.random.PRNGKey(seed), episodes)
    scores = np.asarray(jax.jit(jax.vmap(lambda k: game_score(env, act, env.horizon, k)))(keys))
    return float(scores.mean()), float(scores.std(ddof=1) / math.sqrt(episodes))
