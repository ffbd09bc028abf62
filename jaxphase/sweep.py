"""`jaxphase sweep`: a grid of hyperparameters x seeds trained as one program (a nested vmap).

Each grid point is first checked as a config of its own (the preset, `--set` overrides, then `key=value` for
every swept key, through `config_from_dict`, so a bad value fails with the same one-line message as `--set`).
The program then builds PPO's loop (`make_train`) on a config whose swept fields hold the point's values as
tracers, vmapped over the points (outer) and over the seeds (inner): one compile, one jitted chunk for the
whole grid. Every point uses the same per-seed keys as `jaxphase train` (`split(PRNGKey(run.seed), seeds)`),
so point p's seed s is the single run of point p's config with that seed (tests/test_sweep.py).

Only float keys that the loop reads as numbers can vary inside jit (`sweepable_table`); keys that set array shapes
(network widths, num_envs, unroll_length, minibatches, the horizon, ...), choose code paths (strings, bools,
`temporal.reward_scale`) or act before the program (the demonstrations' settings, seeds) are refused with a
one-line message (`ConfigError`, exit code 2 from the CLI), as is a key whose value the loop turns into
Python control flow after all (caught while tracing, naming the key).

A sweep resumes as `jaxphase train --resume` does (`run_sweep(..., resume=True)`, `jaxphase sweep --resume`):
the whole (points, seeds) state is checkpointed every `run.checkpoint_every` chunks (`jaxphase.checkpoint`),
after that chunk's sweep.csv rows are on disk; a resumed sweep checks that config.yaml and grid.json match the
command, restores the newest checkpoint (its RNG keys included), drops the CSV rows past it and goes on, so its
rows and figures equal an unkilled sweep's except wall time (tests/test_sweep_resume.py).
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import json
import math
import os
import sys
import time
import typing
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import jax
import jax.numpy as jnp
import numpy as np
import yaml

from envs.contract import episode_metrics_of
from jaxphase import method_record
from jaxphase.runs import run_demonstrations, seed_keys
from jaxphase.config import ConfigError, TrainConfig, config_from_dict, config_to_dict

# The keys of PPO's loop that can vary inside one program, for every on-policy method; each method's record adds
# its own (`MethodRecord.sweepable`). Each is traced by tests/test_sweep.py under every method that allows it.
ON_POLICY_KEYS = ("ppo.learning_rate", "ppo.ent_coef", "ppo.clip_eps", "ppo.vf_coef", "ppo.gamma", "ppo.gae_lambda",
                  "ppo.max_grad_norm", "network.init_log_std")


def sweepable_table() -> dict[str, tuple[str, ...]]:
    """key -> the methods whose loop reads it as a number (the registered on-policy methods' records)."""
    table: dict[str, tuple[str, ...]] = {}
    for record in method_record.records():
        if record.trainer == "on_policy":
            for key in ON_POLICY_KEYS + tuple(record.sweepable):
                table[key] = table.get(key, ()) + (record.name,)
    return table


# Float keys that are not sweepable, and why (the rest of the refusals follow from the key's type).
_NOT_IN_JIT = {
    "temporal.reward_scale": "it decides whether the loop relabels rewards at all (1 = no relabelling)",
    "reward.disc_grad_penalty": "it decides whether the discriminator's loss has the penalty term at all (0 = off)",
    "temporal.demo_jitter": "0 switches the demonstrator to exact rule values (another behaviour density)",
    "reward.demo_noise": "the demonstrations are collected once, before the program",
    "reward.demo_jitter": "the demonstrations are collected once, before the program",
    "env.opponent_noise": "the env is built once, outside the program",
}


def sweepable_keys(method: str) -> list[str]:
    return [k for k, methods in sweepable_table().items() if method in methods]


def _allowed(method: str) -> str:
    return f"sweepable keys for method={method}: {', '.join(sweepable_keys(method))}"


def _field_type(key: str) -> Any:
    """The declared type of a dotted config key, or None when there is no such key."""
    node: Any = TrainConfig
    for part in key.split("."):
        if not (isinstance(node, type) and dataclasses.is_dataclass(node)):
            return None
        hints = typing.get_type_hints(node)
        if part not in {f.name for f in dataclasses.fields(node)}:
            return None
        node = hints[part]
    return node


def check_key(key: str, method: str) -> None:
    """Refuse `key` for a sweep of `method` with a one-line reason and the keys that are allowed."""
    table = sweepable_table()
    if key in table:
        if method not in table[key]:
            raise ConfigError(f"--grid {key}: has no effect with method={method}; {_allowed(method)}")
        return
    hint = _field_type(key)
    if hint is None or dataclasses.is_dataclass(hint):
        raise ConfigError(f"--grid {key}: unknown key; {_allowed(method)}")
    if key in _NOT_IN_JIT:
        why = _NOT_IN_JIT[key]
    elif hint is int or typing.get_origin(hint) is tuple:
        why = "an integer setting (array shapes, loop lengths, seeds or counts) that is fixed when the program is built"
    elif hint in (bool, str):
        why = "it chooses code paths when the program is built"
    else:
        why = "not one of the keys known to vary inside jit"
    raise ConfigError(f"--grid {key}: cannot vary inside one program ({why}); train it with separate `jaxphase "
                      f"train --set {key}=...` runs; {_allowed(method)}")


def parse_grid(texts: Sequence[str]) -> dict[str, list[float]]:
    """['ppo.learning_rate=1e-4,3e-4', 'ppo.ent_coef=0,0.01'] -> {key: [values]} (order kept)."""
    grid: dict[str, list[float]] = {}
    for text in texts:
        if "=" not in text:
            raise ConfigError(f"--grid {text!r}: expected key=v1,v2,..., e.g. --grid ppo.learning_rate=1e-4,3e-4")
        key, raw = (s.strip() for s in text.split("=", 1))
        if not key:
            raise ConfigError(f"--grid {text!r}: empty key; expected key=v1,v2,...")
        if key in grid:
            raise ConfigError(f"--grid {key}: given twice; list all its values in one --grid {key}=v1,v2,...")
        parts = [p.strip() for p in raw.split(",")]
        if not raw.strip() or any(not p for p in parts):
            raise ConfigError(f"--grid {key}={raw}: expected a comma-separated list of numbers, e.g. {key}=0.1,0.2")
        values = []
        for p in parts:
            try:
                v = float(p)
            except ValueError:
                raise ConfigError(f"--grid {key}: {p!r} is not a number; expected {key}=v1,v2,... with numbers") from None
            if not math.isfinite(v):
                raise ConfigError(f"--grid {key}: {p!r} is not a finite number")
            values.append(v)
        grid[key] = values
    if not grid:
        raise ConfigError("no --grid given; e.g. --grid ppo.learning_rate=1e-4,3e-4")
    return grid


def _text(v: float) -> str:
    return repr(float(v))


@dataclasses.dataclass(frozen=True)
class Grid:
    keys: tuple[str, ...]
    points: tuple[tuple[float, ...], ...]  # the Cartesian product, the last key varying fastest
    configs: tuple[TrainConfig, ...]  # each point's own config (checked, concrete)

    @property
    def values(self) -> np.ndarray:
        """(points, keys) float32: what the program reads."""
        return np.asarray(self.points, np.float32).reshape(len(self.points), len(self.keys))

    def label(self, p: int) -> str:
        """'learning_rate=0.0003, threshold=0.5' (the full key where two keys end alike)."""
        short = [k.split(".")[-1] for k in self.keys]
        names = [s if short.count(s) == 1 else k for s, k in zip(short, self.keys)]
        return ", ".join(f"{n}={v:g}" for n, v in zip(names, self.points[p]))


def make_grid(base: TrainConfig, grid: Mapping[str, Sequence[float]]) -> Grid:
    """Check every key (`check_key`) and every point's config (the normal config path), in order."""
    if method_record.is_off_policy(base.method):
        raise ConfigError(f"sweep: method={base.method} runs on the off-policy trainer, which the sweep does not "
                          f"support; methods: {', '.join(r.name for r in method_record.records() if r.trainer == 'on_policy')}")
    if base.run.devices > 1:
        raise ConfigError(f"run.devices={base.run.devices}: jaxphase sweep trains its points x seeds as one program "
                          f"on one device (its nested vmap is not sharded); allowed values: 0 or 1")
    if base.run.seed_batching != "vmap":
        raise ConfigError(f"run.seed_batching={base.run.seed_batching!r}: jaxphase sweep vmaps its seeds; "
                          f"allowed value: vmap")
    for key in grid:
        check_key(key, base.method)
    keys = tuple(grid)
    points = tuple(itertools.product(*(grid[k] for k in keys)))
    raw = config_to_dict(base)
    configs = []
    for point in points:
        try:
            configs.append(config_from_dict(raw, [f"{k}={_text(v)}" for k, v in zip(keys, point)]))
        except ConfigError as err:
            raise ConfigError(f"--grid {', '.join(f'{k}={v:g}' for k, v in zip(keys, point))}: {err}") from None
    return Grid(keys, points, tuple(configs))


def substitute(cfg: TrainConfig, values: Mapping[str, Any]) -> TrainConfig:
    """`cfg` with the dotted fields in `values` replaced (no checks: the values may be tracers)."""
    sections: dict[str, dict[str, Any]] = {}
    for key, v in values.items():
        section, name = key.split(".")
        sections.setdefault(section, {})[name] = v
    return dataclasses.replace(cfg, **{s: dataclasses.replace(getattr(cfg, s), **f) for s, f in sections.items()})


_TRACE_ERRORS = (jax.errors.ConcretizationTypeError, jax.errors.TracerArrayConversionError,
                 jax.errors.TracerIntegerConversionError)


@dataclasses.dataclass(frozen=True)
class Sweep:
    """The jittable pieces of a sweep. init(values (P, K), keys (S, 2)) -> state (P, S, ...);
    chunk(values, state, shared) -> (state, metrics (P, S, chunk_iterations))."""

    grid: Grid
    base: TrainConfig  # point 0's config: everything the points share
    init: Callable
    chunk: Callable
    shared: Any
    demonstrations: Any
    headline: str = "episode_score"  # the env's headline metric (envs.contract.EpisodeMetrics)


def make_sweep(grid: Grid, demonstrations: Any = None) -> Sweep:
    from jaxphase.onpolicy.train import make_train

    base = grid.configs[0]
    # Built once, concretely: the shapes, the demonstrations (reward phasing; none of their settings is
    # sweepable, so every point trains against these) and the shared arrays passed unbatched to the chunk.
    reference = make_train(base, demonstrations=demonstrations)
    demonstrations = reference.demonstrations

    def trainer(values: jax.Array):
        swept = {k: values[i] for i, k in enumerate(grid.keys)}
        return make_train(substitute(base, swept), demonstrations=demonstrations)

    def init(values: jax.Array, keys: jax.Array):
        # lax.map, as Trainer.init_seeds (jit(vmap(init)) hangs on XLA:CPU): points, then seeds.
        return jax.lax.map(lambda v: trainer(v).init_seeds(keys), values)

    def chunk(values: jax.Array, state, shared):
        def point(v, s):
            return jax.vmap(trainer(v).chunk_shared, in_axes=(0, None))(s, shared)

        return jax.vmap(point, in_axes=(0, 0))(values, state)

    return Sweep(grid, base, init, chunk, reference.algorithm.shared, demonstrations,
                 episode_metrics_of(reference.env).headline)


def compile_sweep(sweep: Sweep, values: jax.Array, keys: jax.Array):
    """(jitted init, compiled chunk). A swept key that the loop turns into Python control flow is refused
    while tracing, naming it (each key is then traced alone to find which)."""
    try:
        state = jax.eval_shape(sweep.init, values, keys)
        return jax.jit(sweep.init), jax.jit(sweep.chunk).lower(values, state, sweep.shared).compile()
    except _TRACE_ERRORS as err:
        culprit = None
        probes = []
        for i, key in enumerate(sweep.grid.keys):  # init alone first (cheap), then the chunk
            one = dataclasses.replace(sweep.grid, keys=(key,), points=tuple((p[i],) for p in sweep.grid.points))
            probes.append((key, make_sweep(one, sweep.demonstrations), jnp.asarray(one.values)))
        for stage in ("init", "chunk"):
            for key, probe, vals in probes:
                try:
                    state = jax.eval_shape(probe.init, vals, keys)
                    if stage == "chunk":
                        jax.eval_shape(probe.chunk, vals, state, probe.shared)
                except _TRACE_ERRORS:
                    culprit = key
                    break
            if culprit:
                break
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        name = culprit or ", ".join(sweep.grid.keys)
        raise ConfigError(f"--grid {name}: the training loop of method={sweep.base.method} uses it as a Python value "
                          f"(not inside jit), so it cannot vary inside one program ({type(err).__name__}: "
                          f"{first[:160]})") from None


@dataclasses.dataclass
class SweepResult:
    out: Path
    csv: Path
    plot: Path
    points: list[dict]  # per point: its values, and the final figures (mean and per seed)
    sps: float  # env steps/s over all points and seeds: the median chunk (compilation apart)
    compile_s: float  # tracing and compiling the chunk
    diverged: list[dict]


def _sweep_columns(grid: Grid, metric_keys: Sequence[str]) -> list[str]:
    from jaxphase.logs import COLUMNS

    skip = {"iteration", "env_steps", "seed", "wall_s"}
    metrics = [k for k in COLUMNS if k not in skip and k in metric_keys]
    metrics += sorted(k for k in metric_keys if k not in COLUMNS and k not in skip)
    return ["point", *grid.keys, "seed", "iteration", "env_steps", *metrics, "wall_s"]


def _nanmean(x) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.nanmean(x)) if np.any(~np.isnan(x)) else math.nan


def _latest_finished(values: np.ndarray, episodes: np.ndarray) -> float:
    """The value in the last iteration in which episodes finished (NaN if none did)."""
    rows = np.nonzero(episodes > 0)[0]
    return float(values[rows[-1]]) if len(rows) else math.nan


GRID_FILE = "grid.json"  # the grid a sweep in --out was started with, written before its first chunk (--resume)
_FIXED = ("point", "seed", "iteration", "env_steps", "wall_s")  # sweep.csv's columns that are not metrics


def _resume_identity(cfg: TrainConfig) -> dict:
    """What must match for a sweep to resume, as a nested dict: everything but how many checkpoints it keeps,
    how often it writes them and the device count (a sweep runs on one device)."""
    return config_to_dict(dataclasses.replace(cfg, run=dataclasses.replace(
        cfg.run, devices=0, keep_checkpoints=1, checkpoint_every=1)))


def _first_difference(a: Mapping, b: Mapping, prefix: str = "") -> tuple[str, Any, Any] | None:
    """(dotted key, a's value, b's value) of the first key where two nested dicts differ, or None."""
    missing = "<absent>"
    for key in list(a) + [k for k in b if k not in a]:
        x, y = a.get(key, missing), b.get(key, missing)
        if isinstance(x, Mapping) and isinstance(y, Mapping):
            found = _first_difference(x, y, f"{prefix}{key}.")
            if found:
                return found
        elif x != y:
            return f"{prefix}{key}", x, y
    return None


def _grid_text(grid: Mapping[str, Sequence[float]]) -> str:
    return " ".join(f"--grid {k}={','.join(_text(v) for v in vs)}" for k, vs in grid.items())


def _holds_sweep(out: Path) -> list[str]:
    """The files in `out` that a started sweep (or run) leaves there."""
    found = [name for name in ("sweep.csv", GRID_FILE) if (out / name).exists()]
    if (out / "checkpoints").is_dir() and any((out / "checkpoints").iterdir()):
        found.append("checkpoints/")
    return found


def check_resumable(out: Path, base: TrainConfig, grid_spec: Mapping[str, Sequence[float]]) -> None:
    """Refuse `--resume` in one line when `out` holds no sweep, or one of another config or grid."""
    missing = [name for name in ("config.yaml", GRID_FILE) if not (out / name).is_file()]
    if missing:
        raise ConfigError(f"--resume: {out} holds no sweep to resume (no {' or '.join(missing)}); run without "
                          f"--resume to start one")
    stored_path = out / "config.yaml"
    try:
        stored = config_from_dict(yaml.safe_load(stored_path.read_text()))
    except ConfigError as err:
        raise ConfigError(f"--resume: {stored_path}: {err}") from None
    diff = _first_difference(_resume_identity(stored), _resume_identity(base))
    if diff:
        key, was, now = diff
        raise ConfigError(f"--resume: the config differs from the one in {stored_path} at {key} (stored {was!r}, "
                          f"given {now!r}); resume with the same config, --set and --seeds")
    try:
        recorded = json.loads((out / GRID_FILE).read_text())["grid"]
        recorded = {str(k): [float(v) for v in vs] for k, vs in recorded.items()}
    except (ValueError, KeyError, TypeError, AttributeError) as err:
        raise ConfigError(f"--resume: {out / GRID_FILE} is not a sweep's grid record ({type(err).__name__})") from None
    given = {k: [float(v) for v in vs] for k, vs in grid_spec.items()}
    if list(recorded.items()) != list(given.items()):
        raise ConfigError(f"--resume: the grid differs from the one in {out / GRID_FILE} (stored "
                          f"{_grid_text(recorded)}, given {_grid_text(given)}); resume with the same --grid, in the "
                          f"same order")


def _keep_rows(path: Path, grid: Grid, seeds: int, iterations: int) -> tuple[list[str], dict[str, np.ndarray], float]:
    """Cut sweep.csv back to its rows up to `iterations` (those of the checkpoint a sweep resumes from; rows
    written after it are trained again). Returns the header, the kept metrics as (points, seeds, iterations)
    arrays and the kept rows' wall_s (the training time so far)."""
    expected = iterations * len(grid.points) * seeds
    try:
        with path.open(newline="") as f:
            reader = csv.DictReader(f)
            columns = list(reader.fieldnames or [])
            rows = list(itertools.islice(reader, expected))  # rows are written chunk by chunk, flushed before
            # the chunk's checkpoint: the rows up to it are the file's first ones, whole
    except FileNotFoundError:
        rows, columns = [], []
    def whole(row: dict) -> bool:
        if None in row or None in row.values():  # cut short, or run on
            return False
        try:
            return int(row["iteration"]) <= iterations
        except (KeyError, ValueError):
            return False

    complete = [r for r in rows if whole(r)]
    if len(complete) != expected:
        raise ConfigError(f"--resume: {path} holds {len(complete)} whole rows up to iteration {iterations} (the "
                          f"newest checkpoint's), not the {expected} written before it (points x seeds x "
                          f"iterations); start the sweep again in another --out")
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        writer.writerows(complete)
    tmp.replace(path)
    names = [c for c in columns if c not in _FIXED and c not in grid.keys]
    kept = {k: np.full((len(grid.points), seeds, iterations), np.nan) for k in names}
    for r in complete:
        p, s, i = int(r["point"]), int(r["seed"]), int(r["iteration"]) - 1
        for k in names:
            kept[k][p, s, i] = float(r[k]) if r[k] != "" else math.nan
    wall = max((float(r["wall_s"]) for r in complete if r.get("wall_s")), default=0.0)
    return columns, kept, wall


def _earlier_sps(out: Path) -> float:
    """The steps/s that a finished sweep's sweep.json recorded (a resume with no chunk left to train)."""
    try:
        return float(json.loads((out / "sweep.json").read_text())["sps"])
    except (OSError, ValueError, KeyError, TypeError):
        return math.nan


def run_sweep(base: TrainConfig, grid_spec: Mapping[str, Sequence[float]], out: str | Path, seeds: int | None = None,
              show_progress: bool = True, resume: bool = False) -> SweepResult:
    """Train every point of the grid x `seeds` (default run.seeds) as one program into `out`: config.yaml (the
    preset with --set, without the grid), grid.json (the grid), sweep.csv (a row per point, seed and iteration,
    appended chunk by chunk), checkpoints/ (the whole sweep's state, every run.checkpoint_every chunks),
    sweep.json (the grid and the final figures) and sweep.png (a curve per point, mean over seeds with the
    min..max band). `resume`: continue the sweep in `out` from its newest checkpoint (as `jaxphase train
    --resume`: the same config and grid, the rows past the checkpoint dropped); its metrics equal an unkilled
    sweep's, wall time apart."""
    from jaxphase.checkpoint import Checkpoints
    from jaxphase.driver import ProgressBar

    seeds = seeds or base.run.seeds
    base = dataclasses.replace(base, run=dataclasses.replace(base.run, seeds=seeds))  # as config.yaml records it
    grid = make_grid(base, grid_spec)
    out = Path(out)
    if resume:
        check_resumable(out, base, grid_spec)
    elif found := _holds_sweep(out):
        raise ConfigError(f"--out {out} already holds a sweep or run ({', '.join(found)}): add --resume to continue "
                          f"it, or choose another --out")
    say = (lambda msg: print(msg, file=sys.stderr)) if show_progress else (lambda msg: None)
    sweep = make_sweep(grid, run_demonstrations(base, out) if resume else None)
    cfg = sweep.base
    n_points = len(grid.points)
    values = jnp.asarray(grid.values)
    keys = seed_keys(cfg.run.seed, seeds)  # the driver's per-seed keys, every point
    say(f"sweep: {n_points} point(s) x {seeds} seed(s) of {cfg.method} on {cfg.env.name}, one program; compiling")
    t0 = time.perf_counter()
    init, chunk = compile_sweep(sweep, values, keys)
    compile_s = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(yaml.safe_dump(config_to_dict(base), sort_keys=False))
    (out / GRID_FILE).write_text(json.dumps({"grid": {k: [float(v) for v in vs] for k, vs in grid_spec.items()},
                                             "seeds": seeds}, indent=1))
    if method_record.get(cfg.method).saves_demonstrations and sweep.demonstrations is not None \
            and not (out / "demonstrations.npz").exists():
        from jaxphase.reward.demonstrations import save

        save(sweep.demonstrations, out / "demonstrations.npz")  # what every point's discriminator trains against
    per_chunk = cfg.run.chunk_iterations
    n_chunks = -(-cfg.iterations // per_chunk)
    batch = cfg.steps_per_iteration
    path = out / "sweep.csv"
    ckpts = Checkpoints(out / "checkpoints", keep=cfg.run.keep_checkpoints)
    done, kept, columns, wall_before = 0, {}, None, 0.0
    try:
        try:
            restored = ckpts.restore_latest(jax.eval_shape(sweep.init, values, keys), warn=say) if resume else None
        except ConfigError as err:  # a checkpoint of another state's structure (jaxphase.checkpoint): one line
            raise ConfigError(f"--resume: {err}") from None
        if restored is not None:
            done, state = restored
            state = jax.device_put(state)
            columns, kept, wall_before = _keep_rows(path, grid, seeds, done * per_chunk)
            print(f"resumed from checkpoint {done} ({done * per_chunk} iterations)", file=sys.stderr)
        else:
            state = init(values, keys)
    except BaseException:
        ckpts.close()
        raise
    bar = ProgressBar(n_chunks * per_chunk * batch * n_points * seeds, done * per_chunk * batch * n_points * seeds,
                      show_progress, desc="sweep")
    summary_key = sweep.headline
    history: dict[str, list[np.ndarray]] = {}
    start = time.perf_counter()
    times = []
    diverged: dict[tuple[int, int], int] = {}
    if "loss" in kept:  # the kept rows' diverged runs, as the killed sweep found them
        for p, s in zip(*np.nonzero((~np.isfinite(kept["loss"])).any(axis=-1))):
            diverged[(int(p), int(s))] = int(np.argmax(~np.isfinite(kept["loss"][p, s]))) + 1
    try:
        with path.open("a" if columns else "w", newline="") as f:
            writer = None if columns is None else csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
            for c in range(done, n_chunks):
                t0 = time.perf_counter()
                state, metrics = chunk(values, state, sweep.shared)
                metrics = jax.device_get(metrics)
                dt = time.perf_counter() - t0
                times.append(dt)
                if writer is None:
                    columns = _sweep_columns(grid, list(metrics))
                    writer = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
                    writer.writeheader()
                bad = ~np.isfinite(metrics["loss"])  # (P, S, iters)
                for p, s in zip(*np.nonzero(bad.any(axis=-1))):
                    if (p, s) not in diverged:
                        diverged[(int(p), int(s))] = c * per_chunk + int(np.argmax(bad[p, s])) + 1
                        say(f"point {p} ({grid.label(p)}) seed {s}: the loss is not finite from iteration "
                            f"{diverged[(int(p), int(s))]}; the other points go on")
                wall = round(wall_before + time.perf_counter() - start, 3)
                for j in range(per_chunk):
                    it = c * per_chunk + j + 1
                    for p in range(n_points):
                        fixed = {"point": p, **{k: v for k, v in zip(grid.keys, grid.points[p])}}
                        for s in range(seeds):
                            row = {k: float(metrics[k][p, s, j]) for k in columns if k in metrics}
                            writer.writerow({**fixed, "seed": s, "iteration": it, "env_steps": it * batch,
                                             "wall_s": wall, **row})
                f.flush()
                if (c + 1) % cfg.run.checkpoint_every == 0 or c + 1 == n_chunks:
                    os.fsync(f.fileno())  # the chunk's rows are on disk before the checkpoint that says so
                    ckpts.save(c + 1, state)
                for k, v in metrics.items():
                    history.setdefault(k, []).append(np.asarray(v))
                sps = per_chunk * batch * n_points * seeds / dt
                bar.update(per_chunk * batch * n_points * seeds, sps, _nanmean(metrics[summary_key][..., -1]),
                           _nanmean(metrics["episode_return"][..., -1]),
                           _nanmean(metrics["beta"][..., -1]) if "beta" in metrics else None)
    finally:
        bar.close()
        ckpts.close()

    nothing = np.full((n_points, seeds, done * per_chunk), np.nan)
    full = {k: np.concatenate([kept.get(k, nothing), *v], axis=-1) for k, v in history.items()} if history else kept
    steps = (np.arange(full["loss"].shape[-1]) + 1) * batch
    from jaxphase.plots import sweep_curves

    secondary = "beta" if method_record.get(cfg.method).phased and "beta" in full else None
    plot = sweep_curves(steps, full, [grid.label(p) for p in range(n_points)], out / "sweep.png", summary_key,
                        f"{cfg.env.name} / {method_record.display(cfg.method)}: sweep of {n_points} points x {seeds} seeds", secondary)
    points = []
    for p in range(n_points):
        per_seed = {k: [_latest_finished(full[k][p, s], full["episodes"][p, s]) for s in range(seeds)]
                    for k in ("episode_return", "episode_score", "episode_success")}
        points.append({"point": p, **dict(zip(grid.keys, grid.points[p])),
                       **{f"final_{k.removeprefix('episode_')}": _nanmean(v) for k, v in per_seed.items()},
                       "per_seed": per_seed})
    sps = float(np.median([per_chunk * batch * n_points * seeds / t for t in times])) if times else _earlier_sps(out)
    result = SweepResult(out, path, plot, points, sps, compile_s,
                         [{"point": p, "seed": s, "iteration": i} for (p, s), i in sorted(diverged.items())])
    (out / "sweep.json").write_text(json.dumps({
        "grid": {k: list(v) for k, v in grid_spec.items()}, "seeds": seeds, "method": cfg.method,
        "iterations": int(full["loss"].shape[-1]), "env_steps_per_seed": int(steps[-1]), "summary_key": summary_key,
        "sps": sps, "compile_s": round(compile_s, 1), "diverged": result.diverged, "points": points}, indent=1))
    return result


def format_points(result: SweepResult, keys: Sequence[str]) -> str:
    """One line per point: its values and the final figures (mean over seeds)."""
    lines = []
    for pt in result.points:
        vals = ", ".join(f"{k}={pt[k]:g}" for k in keys)
        lines.append(f"  point {pt['point']:>3} ({vals}): return {pt['final_return']:.3f}, score "
                     f"{pt['final_score']:.3f}, success {pt['final_success']:.3f}")
    return "\n".join(lines)
