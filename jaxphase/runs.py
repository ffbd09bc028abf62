"""Run directories and the per-seed keys: the low module that the driver, evaluation, stages and the
reproductions share, so that none of them imports another to read a run.

A run directory (`jaxphase train --out`) holds `config.yaml`, `checkpoints/` and, for reward phasing, the
`demonstrations.npz` its discriminator trained against. Every seed's key is `split(PRNGKey(run.seed), seeds)`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Protocol

import jax
import yaml

from jaxphase import method_record
from jaxphase.config import ConfigError, TrainConfig, config_from_dict


class Trainer(Protocol):
    """What the driver, evaluation, stages and the reproductions use of a trainer: the one type both loops
    give (`jaxphase.onpolicy.train.Trainer` for PPO's loop, `jaxphase.offpolicy.train.OffPolicyTrainer`), so no
    caller tells them apart."""

    config: Any
    env: Any  # the env the loop steps (Brax's EpisodeWrapper around yours for PPO's loop)
    action_spec: Any
    algorithm: Any  # `.shared`: the arrays every seed reads (demonstrations), passed to chunk_shared once
    demonstrations: Any
    stochastic_policy: bool  # a distribution (sampled or its mode) or a deterministic actor
    init_seeds: Callable  # (per-seed keys) -> batched train state
    chunk_shared: Callable  # (state, shared) -> (state, metrics (iterations, ...)): run.chunk_iterations of them

    def policy_model(self, state: Any) -> Any:
        """What acting reads of a (batched or one seed's) train state."""

    def act_with(self, model: Any, obs: Any, key: Any, sample: bool = False) -> Any:
        """The trained policy's env action on `obs`: the one way to act with a trained policy."""


def seed_keys(seed: int, seeds: int) -> jax.Array:
    """The per-seed keys of a run: `split(PRNGKey(run.seed), run.seeds)`, the same in train, sweep and eval."""
    return jax.random.split(jax.random.PRNGKey(seed), seeds)


def read_config(run: str | Path) -> TrainConfig:
    """A run directory's stored config (ConfigError naming the file where it is missing or invalid)."""
    path = Path(run) / "config.yaml"
    if not path.is_file():
        raise ConfigError(f"{run}: not a run directory (no config.yaml); give the --out of `jaxphase train`")
    try:
        return config_from_dict(yaml.safe_load(path.read_text()))
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}") from None


def run_demonstrations(cfg: TrainConfig, out: str | Path):
    """The demonstrations a reward-phasing run in `out` trained against (None: not such a run, or none saved)."""
    path = Path(out) / "demonstrations.npz"
    if not method_record.get(cfg.method).saves_demonstrations or not path.is_file():
        return None
    from jaxphase.reward.demonstrations import load

    return load(path, cfg.env.name)


def make_trainer(cfg: TrainConfig, demonstrations: Any = None, env: Any = None, demonstrator: Any = None) -> Trainer:
    """The trainer of `cfg.method`'s record: PPO's loop (on_policy: ppo, temporal, reward, rnd) or the record's
    own (off_policy: her_demos, sail). Both give init_seeds / chunk_shared / algorithm.shared, which is all the
    driver uses. `env`, `demonstrator`: your own (`jaxphase.onpolicy.train.make_train`; PPO's loop only)."""
    record = method_record.get(cfg.method)
    if record.trainer == "off_policy":
        if env is not None or demonstrator is not None:
            raise ConfigError(f"method={cfg.method}: your own env or demonstrator is not available for the "
                              f"off-policy trainer yet; use method ppo, temporal or reward")
        return record.build(cfg)
    from jaxphase.onpolicy.train import make_train

    return make_train(cfg, demonstrations=demonstrations, env=env, demonstrator=demonstrator)


def restore_latest(run: str | Path, cfg: TrainConfig, trainer: Any) -> tuple[int, Any] | None:
    """(step, batched train state) of the run's newest valid checkpoint, shaped as `trainer` builds it, or None."""
    from jaxphase.checkpoint import Checkpoints

    like = jax.eval_shape(trainer.init_seeds, seed_keys(0, cfg.run.seeds))
    ckpts = Checkpoints(Path(run) / "checkpoints")
    try:
        return ckpts.restore_latest(like)
    finally:
        ckpts.close()
