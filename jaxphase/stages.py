"""Chained stages: start a run from another run's train state (`jaxphase train CONFIG --init-from RUN_DIR`).

The new run takes from the source's newest checkpoint everything a continuation needs: the network
parameters, the optimiser state (with the new config's learning rate), the observation statistics, the env
states, the episode sums and the RNG, and, when both runs are reward phasing, the discriminator and its
optimiser state. The phasing schedule (reward phasing's phase counters, temporal phasing's beta) and the
iteration and step counters start afresh from the new config, e.g. at its `reward.w_init`. So a run of
N + M iterations equals N iterations, then M more with `--init-from`, when the schedule does not move.
The authors' chain (w = 1, then 0.55, then 0.15) is three runs joined this way.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import yaml

from jaxphase import method_record
from jaxphase.config import ConfigError, TrainConfig, config_from_dict

CARRIED = ("params", "opt_state", "obs_stats", "env_state", "episodes", "rng")


def load_run(run: str | Path) -> tuple[TrainConfig, Any, int]:
    """(config, batched train state, checkpoint step) of a run directory's newest valid checkpoint."""
    from jaxphase.checkpoint import CheckpointFormatError
    from jaxphase.onpolicy.train import make_train
    from jaxphase.runs import restore_latest, run_demonstrations

    run = Path(run)
    cfg = run_config(run)
    trainer = make_train(cfg, demonstrations=run_demonstrations(cfg, run))
    try:
        restored = restore_latest(run, cfg, trainer)
    except CheckpointFormatError as err:  # its structure differs from what its config builds now: one line
        raise CheckpointFormatError(f"--init-from {str(run)!r}: {err}") from None
    if restored is None:
        raise ConfigError(f"--init-from {str(run)!r}: no checkpoint in {run / 'checkpoints'}")
    step, state = restored
    return cfg, state, step


def run_config(run: str | Path) -> TrainConfig:
    """The config a run directory was trained with (its config.yaml); ConfigError in one line if it has none."""
    run = Path(run)
    cfg_path = run / "config.yaml"
    if not cfg_path.is_file():
        raise ConfigError(f"--init-from {str(run)!r}: not a run directory (no config.yaml); give the --out of "
                          f"`jaxphase train` or `jaxphase pretrain`")
    try:
        return config_from_dict(yaml.safe_load(cfg_path.read_text()))
    except ConfigError as err:
        raise ConfigError(f"--init-from {cfg_path}: {err}") from None


def check_init_from(cfg: TrainConfig, run: str | Path) -> None:
    """Refuse an --init-from source that `cfg` cannot start from (no run there, another env, network, method
    head, env count or seed count), from its config alone: before the new run builds or compiles anything."""
    _check_compatible(run_config(run), cfg, Path(run))


def _check_compatible(src: TrainConfig, dst: TrainConfig, run: Path) -> None:
    if src.env.name != dst.env.name:
        raise ConfigError(f"--init-from {str(run)!r}: trained on env {src.env.name!r}, this config's env.name is "
                          f"{dst.env.name!r}")
    if src.network != dst.network:
        raise ConfigError(f"--init-from {str(run)!r}: its network ({src.network}) differs from this config's "
                          f"({dst.network}); the parameters cannot be carried over")
    src_record, dst_record = method_record.get(src.method), method_record.get(dst.method)
    if src_record.intrinsic_value != dst_record.intrinsic_value:
        with_head = ", ".join(r.name for r in method_record.records() if r.intrinsic_value)
        raise ConfigError(f"--init-from {str(run)!r}: method {src.method} there, {dst.method} here: one network has "
                          f"an intrinsic value head ({with_head}) and the other not; the "
                          f"parameters cannot be carried over")
    if src.ppo.num_envs != dst.ppo.num_envs:
        raise ConfigError(f"--init-from {str(run)!r}: ppo.num_envs {src.ppo.num_envs} there, {dst.ppo.num_envs} "
                          f"here; the env states cannot be carried over")
    if src.run.seeds != dst.run.seeds and src.run.seeds != 1:
        raise ConfigError(f"--init-from {str(run)!r}: {src.run.seeds} seeds there, run.seeds={dst.run.seeds} here "
                          f"(allowed: the same count, or a 1-seed source given to every seed)")
    if src.method == dst.method and dst_record.check_init_from is not None:
        differs = dst_record.check_init_from(src, dst)
        if differs:
            raise ConfigError(f"--init-from {str(run)!r}: {differs}")


def initialise_from(state: Any, cfg: TrainConfig, run: str | Path) -> tuple[Any, dict]:
    """`state` (the new run's fresh, batched train state) with the carried parts of `run`'s newest checkpoint;
    and a note of what was taken (for the run directory's `init_from.json`)."""
    from jaxphase.onpolicy.train import with_learning_rate

    run = Path(run)
    src_cfg, src, step = load_run(run)
    _check_compatible(src_cfg, cfg, run)
    seeds = cfg.run.seeds
    if src_cfg.run.seeds != seeds:  # one source seed for all
        src = jax.tree.map(lambda x: jnp.broadcast_to(x[:1], (seeds,) + x.shape[1:]), src)
    carried = {name: getattr(src, name) for name in CARRIED}
    lr = jnp.full((seeds,), cfg.ppo.learning_rate, jnp.float32)
    carried["opt_state"] = jax.vmap(with_learning_rate)(carried["opt_state"], lr)
    new = state.replace(**carried)
    taken = list(CARRIED)
    carried_schedule = method_record.get(cfg.method).carried_schedule if src_cfg.method == cfg.method else ()
    if carried_schedule:  # e.g. reward phasing's discriminator, trained in the earlier stage
        new = new.replace(schedule=new.schedule.replace(**{k: getattr(src.schedule, k) for k in carried_schedule}))
        taken += list(carried_schedule)
    # dtypes and shapes exactly as a fresh state's, so the jitted chunk is the same program
    new = jax.tree.map(lambda a, b: jnp.asarray(a, dtype=np.asarray(b).dtype).reshape(np.shape(b)), new, state)
    return new, {"init_from": str(run), "checkpoint": step, "method": src_cfg.method, "taken": taken,
                 "source_seeds": src_cfg.run.seeds}
