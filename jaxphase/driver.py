"""The outer training loop: jitted chunks of iterations (vmapped over seeds), with logs, progress,
checkpoints, a NaN guard and a learning-curve plot between chunks."""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import jax
import numpy as np
import yaml

from envs.contract import episode_metrics_of
from jaxphase.checkpoint import CheckpointFormatError, Checkpoints
from jaxphase import method_record
from jaxphase.config import ConfigError, TrainConfig, config_from_dict, config_to_dict
from jaxphase.logs import RunLog, read_metrics
from jaxphase.plots import learning_curve
from jaxphase.onpolicy.train import make_train
from jaxphase.runs import make_trainer, run_demonstrations, seed_keys  # noqa: F401 (make_trainer: the driver's API too)


class TrainingDiverged(RuntimeError):
    """The loss became NaN or infinite; the last good checkpoint is kept."""


@dataclasses.dataclass
class RunResult:
    out: Path
    iterations: int
    env_steps: int
    final_return: float
    final_score: float
    final_success: float
    plot: Path
    sps: float
    per_seed: dict
    demonstrator_score: float | None = None  # temporal phasing: the demonstrator on the same protocol


def run_training(cfg: TrainConfig, out: str | Path, resume: bool = False, show_progress: bool = True,
                 init_from: str | Path | None = None, env=None, demonstrator=None) -> RunResult | None:
    """Train `cfg` into `out` (config, logs, checkpoints, plot, summary). `init_from`: a run directory whose
    newest train state this run starts from (`jaxphase.stages`); with a `pretrain:` block the warm start on
    the demonstrations runs first (`jaxphase.pretrain`). Either way the starting state is checkpoint 0, so a
    `resume` never repeats them. The run is split over `cfg.run.devices` devices (`jaxphase.sharding`), and
    over several processes when the environment starts `jax.distributed` (`jaxphase.multihost`): there
    process 0 writes everything and returns the result, the others return None. `env`, `demonstrator`: your
    own Brax-API env and `envs.contract.Demonstrator` (Python only: the run's config.yaml cannot name them, so
    `jaxphase evaluate` and `--resume` from the command line need an `env.entry_point` instead)."""
    from jaxphase import multihost, sharding

    multihost.initialize()
    primary = multihost.is_primary()  # process 0 writes every file; the others train their shards
    out = Path(out)
    stored = out / "config.yaml"
    has_checkpoints = (out / "checkpoints").is_dir() and any((out / "checkpoints").iterdir())
    if not resume and has_checkpoints:
        raise ConfigError(f"--out {out} already holds a run with checkpoints: add --resume to continue it, "
                          f"or choose another --out")
    if resume and stored.exists():
        previous = config_from_dict(yaml.safe_load(stored.read_text()))
        if _identity(previous) != _identity(cfg):
            raise ConfigError(f"--resume: the config differs from the one in {stored}; resume with the same config")
    if init_from is not None and method_record.is_off_policy(cfg.method):
        raise ConfigError(f"--init-from: not available for method={cfg.method} (it starts from its demonstration "
                          f"buffer); train it from scratch")
    if init_from is not None and not (resume and has_checkpoints):
        # a source it cannot start from is refused before any work (demonstrations, compiles); a resumed run with
        # checkpoints does not read its source again
        from jaxphase.stages import check_init_from

        check_init_from(cfg, init_from)
    mesh = sharding.make_mesh(cfg)
    if primary:
        out.mkdir(parents=True, exist_ok=True)
        stored.write_text(yaml.safe_dump(config_to_dict(cfg), sort_keys=False))
    say = (lambda msg: print(msg, file=sys.stderr)) if show_progress and primary else (lambda msg: None)
    if mesh.devices > 1:
        say(f"training on {mesh.describe()}")

    trainer = make_trainer(cfg, demonstrations=run_demonstrations(cfg, out) if resume else None, env=env,
                           demonstrator=demonstrator)
    if primary and trainer.demonstrations is not None and not (out / "demonstrations.npz").exists():
        from jaxphase.reward.demonstrations import save

        save(trainer.demonstrations, out / "demonstrations.npz")  # what the discriminator was trained against
    # as NumPy: the same host value on every process, which jit places by the shardings below
    keys = np.asarray(seed_keys(cfg.run.seed, cfg.run.seeds))
    state_sharding = mesh.state_sharding(jax.eval_shape(trainer.init_seeds, keys))
    state = jax.jit(trainer.init_seeds, out_shardings=state_sharding)(keys)
    # One copy of the shared arrays (reward phasing's demonstrations) for all seeds, not one per seed.
    shared = sharding.put(trainer.algorithm.shared, jax.tree.map(lambda _: mesh.replicated, trainer.algorithm.shared))
    chunk = mesh.over_seeds(trainer.chunk_shared, state_sharding, cfg.run.seed_batching)
    ckpts = Checkpoints(out / "checkpoints", keep=cfg.run.keep_checkpoints)
    log = RunLog(out, resume, method_record.get(cfg.method).log_metrics) if primary else None

    done_chunks, restored, wall_before = 0, None, 0.0
    if resume:
        try:
            # its notes (a damaged checkpoint skipped, a migrated format) print as "resumed from" does, --quiet too
            restored = ckpts.restore_latest(state, warn=(lambda msg: print(msg, file=sys.stderr)) if primary
                                            else (lambda msg: None))
        except CheckpointFormatError as err:  # a structure that differs: one line, no fall back (exit 2)
            ckpts.close()
            if log is not None:
                log.close()
            raise CheckpointFormatError(f"--resume: {err}") from None
        if restored is not None:
            done_chunks, host_state = restored
            state = sharding.put(host_state, state_sharding)
            if primary:
                print(f"resumed from checkpoint {done_chunks} ({done_chunks * cfg.run.chunk_iterations} iterations)",
                      file=sys.stderr)
        if log is not None:
            wall_before = log.truncate_after(done_chunks * cfg.run.chunk_iterations)
    if not resume or restored is None:
        state = prepare_start(cfg, trainer, state, out, init_from, say)
        state = jax.device_put(state, state_sharding)
        if init_from is not None or cfg.pretrain.enabled:
            _save(ckpts, 0, state, primary)

    per_chunk = cfg.run.chunk_iterations
    n_chunks = -(-cfg.iterations // per_chunk)
    batch = cfg.steps_per_iteration
    total = n_chunks * per_chunk * batch
    bar = ProgressBar(total, done_chunks * per_chunk * batch, show_progress and primary)
    key = episode_metrics_of(trainer.env).headline
    start = time.perf_counter()
    sps = math.nan
    try:
        for c in range(done_chunks, n_chunks):
            t0 = time.perf_counter()
            state, metrics = chunk(state, shared)
            metrics = sharding.gather(metrics)
            dt = time.perf_counter() - t0
            if not np.all(np.isfinite(metrics["loss"])):
                last = ckpts.steps()
                where = f"checkpoint {last[-1]} in {ckpts.directory}" if last else "no checkpoint yet"
                raise TrainingDiverged(
                    f"training diverged: the loss is not finite in chunk {c + 1} (iterations "
                    f"{c * per_chunk + 1}..{(c + 1) * per_chunk}); kept the last good {where}"
                )
            if log is not None:
                log.write(c * per_chunk, batch, metrics, wall_before + time.perf_counter() - start)
            sps = per_chunk * batch * cfg.run.seeds / dt
            bar.update(per_chunk * batch, sps, _nanmean(metrics[key][:, -1]), _nanmean(metrics["episode_return"][:, -1]),
                       _nanmean(metrics["beta"][:, -1]) if "beta" in metrics else None)
            if (c + 1) % cfg.run.checkpoint_every == 0 or c + 1 == n_chunks:
                _save(ckpts, c + 1, state, primary)
    finally:
        bar.close()
        if log is not None:
            log.close()
        ckpts.close()
    if not primary:
        return None

    metrics = read_metrics(out / "metrics.csv")
    title = f"{cfg.env.name} / {method_record.display(cfg.method)}: {_label(key)}"
    demo = None
    record = method_record.get(cfg.method)
    if record.reports_demonstrator:  # the line the policy must pass, measured on the training protocol
        from jaxphase.evaluate import demonstrator_score

        demo = demonstrator_score(cfg, episodes=16 * cfg.run.eval_episodes, env=trainer.env,
                                  demonstrator=trainer.demonstrator)[0]
    plot = learning_curve(metrics, out / "learning_curve.png", key, title,
                          secondary="beta" if record.phased else
                          # HER's Fetch target is the episode's final success; the first panel is per step
                          "episode_success" if record.trainer == "off_policy" and key == "step_success" else None,
                          reference=None if demo is None else (demo, f"demonstrator ({demo:+.2f})"))
    result = RunResult(out, int(metrics["iteration"].max()), int(metrics["env_steps"].max()),
                       latest_finished(metrics, "episode_return"), latest_finished(metrics, "episode_score"),
                       latest_finished(metrics, "episode_success"), plot, sps,
                       {k: latest_finished_per_seed(metrics, k) for k in ("episode_return", "episode_score", "episode_success")
                        + (("beta",) if record.phased else ())},
                       demo)
    (out / "summary.json").write_text(json.dumps({k: str(v) if isinstance(v, Path) else v
                                                  for k, v in dataclasses.asdict(result).items()}, indent=1))
    return result


def _identity(cfg: TrainConfig) -> TrainConfig:
    """What must match for a run to resume: everything but how it is laid out over devices and how many
    checkpoints it keeps."""
    return dataclasses.replace(cfg, run=dataclasses.replace(cfg.run, devices=0, seed_batching="vmap",
                                                            keep_checkpoints=0))


def _save(ckpts: Checkpoints, step: int, state, primary: bool) -> None:
    """Checkpoint `step`: every process takes part in the gather, process 0 writes plain NumPy (loadable on
    any device count)."""
    from jaxphase.sharding import gather

    host_state = gather(state)
    if primary:
        ckpts.save(step, host_state)


def prepare_start(cfg: TrainConfig, trainer, state, out: Path, init_from: str | Path | None, say) -> object:
    """The fresh batched `state` with `init_from`'s carried parts, then pretrained when `cfg.pretrain` asks;
    notes in out/init_from.json and out/pretrain.json."""
    if init_from is not None:
        from jaxphase.stages import initialise_from

        state, note = initialise_from(state, cfg, init_from)
        if jax.process_index() == 0:
            (out / "init_from.json").write_text(json.dumps(note, indent=1))
        say(f"starting from {init_from} (checkpoint {note['checkpoint']}, {note['method']}): {', '.join(note['taken'])}")
    if cfg.pretrain.enabled:
        from jaxphase.pretrain import pretrain_seeds

        demos = trainer.demonstrations if trainer.demonstrations is not None else pretrain_demonstrations(cfg, trainer)
        t0 = time.perf_counter()
        state, summary = pretrain_seeds(trainer, state, demos, cfg.pretrain, cfg.run.seed)
        summary["wall_s"] = round(time.perf_counter() - t0, 1)
        if jax.process_index() == 0:
            (out / "pretrain.json").write_text(json.dumps(summary, indent=1))
        say(f"pretrained on {demos.episodes} demonstration episodes in {summary['wall_s']:.0f} s: held-out action "
            f"MSE {summary['heldout_action_mse_before']:.4f} -> {summary['heldout_action_mse_after']:.4f}, value MSE "
            f"{summary['heldout_value_mse_before']:.3f} -> {summary['heldout_value_mse_after']:.3f}")
    return state


def pretrain_demonstrations(cfg: TrainConfig, trainer):
    """The demonstrations a non-reward run pretrains on (`reward.demo_file`, else collected)."""
    from jaxphase.onpolicy.train import demonstrations_for

    return demonstrations_for(cfg, trainer.env, trainer.action_spec)


def run_pretrain(cfg: TrainConfig, out: str | Path, show_progress: bool = True) -> dict:
    """`jaxphase pretrain`: a run directory holding only the warm start (checkpoint 0), for `--init-from`."""
    if not cfg.pretrain.enabled:
        raise ConfigError("pretrain: pretrain.bc_steps and pretrain.value_steps are both 0; set at least one, e.g. "
                          "--set pretrain.bc_steps=2000")
    out = Path(out)
    if (out / "checkpoints").is_dir() and any((out / "checkpoints").iterdir()):
        raise ConfigError(f"--out {out} already holds a run with checkpoints; choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(yaml.safe_dump(config_to_dict(cfg), sort_keys=False))
    trainer = make_train(cfg)
    if trainer.demonstrations is not None:
        from jaxphase.reward.demonstrations import save

        save(trainer.demonstrations, out / "demonstrations.npz")
    say = (lambda msg: print(msg, file=sys.stderr)) if show_progress else (lambda msg: None)
    state = jax.jit(trainer.init_seeds)(seed_keys(cfg.run.seed, cfg.run.seeds))
    state = prepare_start(cfg, trainer, state, out, None, say)
    ckpts = Checkpoints(out / "checkpoints", keep=cfg.run.keep_checkpoints)
    try:
        ckpts.save(0, state)
    finally:
        ckpts.close()
    return json.loads((out / "pretrain.json").read_text())


def latest_finished_per_seed(metrics: dict, key: str) -> list[float]:
    """Each seed's value in its last iteration in which episodes finished (NaN for a seed where none did)."""
    values = []
    for seed in np.unique(metrics["seed"]):
        rows = (metrics["seed"] == seed) & (metrics["episodes"] > 0)
        values.append(float(metrics[key][rows][np.argmax(metrics["iteration"][rows])]) if rows.any() else math.nan)
    return values


def latest_finished(metrics: dict, key: str) -> float:
    """Mean over seeds of `latest_finished_per_seed`."""
    return _nanmean(latest_finished_per_seed(metrics, key))


def _label(key: str) -> str:
    return {"episode_success": "success rate", "episode_score": "game score", "step_success": "per-step success"}.get(key, key)


def _nanmean(x) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.nanmean(x)) if np.any(~np.isnan(x)) else math.nan


class ProgressBar:
    """A tqdm bar over env steps showing SPS and the latest episode figures (ETA comes from tqdm)."""

    def __init__(self, total: int, initial: int, enabled: bool, desc: str = "train"):
        self.bar = None
        self.last = (math.nan, math.nan)
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=initial, unit="step", unit_scale=True, file=sys.stderr,
                            dynamic_ncols=True, desc=desc)

    def update(self, steps: int, sps: float, headline: float, ret: float, beta: float | None = None) -> None:
        # Episodes end only every few chunks on long horizons: show the latest finished ones.
        self.last = (headline if not math.isnan(headline) else self.last[0], ret if not math.isnan(ret) else self.last[1])
        if self.bar is not None:
            phase = "" if beta is None else f" | beta {beta:.2f}"
            self.bar.set_postfix_str(f"SPS {sps:,.0f} | score/success {self.last[0]:.3f} | return {self.last[1]:.2f}{phase}")
            self.bar.update(steps)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
