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

from jaxphase import distributions
from jaxphase.checkpoint import Checkpoints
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
    env, spec, horizon = trainer.env, trainer.action_spec, env_horizon(trainer)
    offpolicy = hasattr(trainer, "act")

    def act(obs, k):
        if offpolicy:
            return trainer.act(model, obs)
        means, log_std, logits, _ = trainer.apply(model, obs)
        action = (distributions.sample(k, means, log_std, logits) if sample
                  else distributions.mode(means, log_std, logits))
        return distributions.to_env(action, spec)

    def episode(key):
        s = env.reset(key)

        def body(carry, k):
            s, done = carry
            nxt = env.step(s, act(s.obs, k))
            alive = 1.0 - done
            m, zero = nxt.metrics, jnp.zeros(())
            out = (nxt.reward * alive, (m.get("blue_captures", zero) - m.get("red_captures", zero)) * alive,
                   m.get("step_success", m.get("success", zero)) * alive, nxt.pipeline_state)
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
    from jaxphase.driver import run_demonstrations

    from jaxphase.driver import make_trainer

    trainer = make_trainer(cfg, demonstrations=run_demonstrations(cfg, run))
    like = jax.eval_shape(trainer.init_seeds, jax.random.split(jax.random.PRNGKey(0), cfg.run.seeds))
    restored = Checkpoints(run / "checkpoints").restore_latest(like)
    if restored is None:
        raise EvalError(f"{run}: no checkpoint to evaluate")
    step, state = restored
    seed0 = lambda tree: jax.tree.map(lambda x: x[0], tree)
    model = seed0(state) if hasattr(trainer, "act") else seed0((state.params, state.obs_stats))
    result = evaluate_policy(trainer, model, episodes, seed, video, sample)
    result.checkpoint = step
    return result


def env_horizon(trainer) -> int:
    """The episode length of the trainer's env (Fetch's 50, not PyFlags' default in the config)."""
    return int(getattr(trainer.env, "horizon", trainer.config.env.horizon))


def game_score(env, act, horizon: int, key: jax.Array) -> jax.Array:
    """Captures minus conceded over one `horizon`-step episode of `env` with blue playing
    `act(state, key) -> env action` (jittable, vmappable over keys)."""
    k_reset, k_play = jax.random.split(key)

    def body(s, k):
        nxt = env.step(s, act(s, k))
        return nxt, nxt.metrics["blue_captures"] - nxt.metrics["red_captures"]

    _, score = jax.lax.scan(body, env.reset(k_reset), jax.random.split(k_play, horizon))
    return score.sum()


def demonstrator_score(cfg: TrainConfig, episodes: int, seed: int = 12345) -> tuple[float, float]:
    """Mean and standard error of the game score of the eps-noisy rule player (the demonstrator) as blue,
    over `episodes` episodes of the training protocol (same env, horizon, opponent and noise)."""
    t = cfg.temporal
    return _player_score(cfg, lambda env: lambda s, k: env.demonstrator(s, k, t.demo_noise, t.demo_jitter)[0],
                         episodes, seed)


def rule_score(cfg: TrainConfig, episodes: int, seed: int = 12345) -> tuple[float, float]:
    """Mean and standard error of the game score of the clean rule player (no noise) as blue on the training
    protocol: the level a policy must pass to do better than the rule it learned from."""
    return _player_score(cfg, lambda env: lambda s, _: env.rule_action(s), episodes, seed)


def _player_score(cfg: TrainConfig, player, episodes: int, seed: int) -> tuple[float, float]:
    """Mean and standard error of the game score of `player(env)` (a jittable act(state, key)) as blue."""
    env, _ = make_env(cfg.env)
    act = player(env)
    keys = jax.random.split(jax.random.PRNGKey(seed), episodes)
    scores = np.asarray(jax.jit(jax.vmap(lambda k: game_score(env, act, cfg.env.horizon, k)))(keys))
    return float(scores.mean()), float(scores.std(ddof=1) / math.sqrt(episodes))
