"""`jaxphase sweep`: a 2 x 2 grid x 2 seeds in one program equals the 8 single runs; the CSV; refusals.

The sweep runs once (a module fixture, through the CLI) on a tiny temporal-phasing config whose episodes end
every 48 steps and whose schedule window is 2 episodes, so the swept threshold moves beta within the run.
"""

from __future__ import annotations

import csv
import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import yaml

from jaxphase import sweep as sweep_mod
from jaxphase.cli import main
from jaxphase.config import ConfigError, config_from_dict, config_to_dict
from jaxphase.onpolicy.train import make_train

TINY = {
    "method": "temporal",
    "env": {"name": "pyflags", "horizon": 48, "opponent_noise": 0.2},
    "network": {"hidden": [16, 16]},
    "ppo": {"num_envs": 4, "unroll_length": 48, "num_minibatches": 2, "update_epochs": 1, "total_steps": 3 * 192},
    "temporal": {"window": 2, "demo_jitter": 0.1},
    "run": {"seeds": 2, "chunk_iterations": 3},
}
# The threshold is read by the chunk (the schedule), the learning rate by init (optax.inject_hyperparams keeps
# it in the optimiser state, where the chunk reads it).
GRID = {"ppo.learning_rate": [3e-4, 3e-3], "temporal.threshold": [-0.5, 0.5]}
ARGV_GRID = ["--grid", "ppo.learning_rate=3e-4,3e-3", "--grid", "temporal.threshold=-0.5,0.5"]


@pytest.fixture(scope="module")
def preset(tmp_path_factory):
    path = tmp_path_factory.mktemp("preset") / "tiny_temporal.yaml"
    path.write_text(yaml.safe_dump(TINY))
    return path


@pytest.fixture(scope="module")
def swept(preset, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    assert main(["sweep", str(preset), *ARGV_GRID, "--out", str(out), "--quiet"]) == 0
    return out


def _rows(out):
    return list(csv.DictReader((out / "sweep.csv").open()))


_PROGRAMS: dict[str, object] = {}  # StableHLO text -> its compiled executable


def _compiled(lowered):
    """`lowered.compile()`, reusing the executable of an identical program (the single runs of two points that
    differ only in a value one of the programs does not read lower to the same text: the learning rate is
    not in the chunk, the threshold not in init). Halves the test's compile time; the program is the same."""
    text = lowered.as_text()
    if text not in _PROGRAMS:
        _PROGRAMS[text] = lowered.compile()
    return _PROGRAMS[text]


def _single_run(point: dict) -> dict:
    """The driver's way for one config (run.seeds = 2): init_seeds on split(PRNGKey(seed), seeds), then the
    jitted vmap of chunk_shared; metrics (seeds, iterations)."""
    raw = {**TINY, **{s: dict(TINY.get(s, {})) for s in ("ppo", "temporal")}}
    for key, v in point.items():
        section, name = key.split(".")
        raw[section][name] = v
    cfg = config_from_dict(raw)
    trainer = make_train(cfg)
    keys = jax.random.split(jax.random.PRNGKey(cfg.run.seed), cfg.run.seeds)
    state = _compiled(jax.jit(trainer.init_seeds).lower(keys))(keys)
    shared = trainer.algorithm.shared
    chunk = _compiled(jax.jit(jax.vmap(trainer.chunk_shared, in_axes=(0, None))).lower(state, shared))
    out = []
    for _ in range(-(-cfg.iterations // cfg.run.chunk_iterations)):
        state, m = chunk(state, shared)
        out.append(jax.device_get(m))
    return {k: np.concatenate([m[k] for m in out], axis=1) for k in out[0]}


def test_sweep_of_2x2_points_x_2_seeds_equals_the_8_single_runs(swept):
    """Each (point, seed) of the sweep against the single run of the point's config with that seed. Not
    bit-identical on XLA:CPU (the single run's values are constants that XLA folds, the sweep's are float32
    inputs under one more vmap): measured, 500 of the 528 compared values were equal and the rest (losses,
    gradient norm) within 3e-5 relative; so within float tolerance, and the discrete schedule (beta, episode
    counts, the RL share) exactly."""
    rows = _rows(swept)
    points = sorted({int(r["point"]) for r in rows})
    assert len(points) == 4
    compared = 0
    for p in points:
        mine = [r for r in rows if int(r["point"]) == p]
        point = {k: float(mine[0][k]) for k in GRID}
        single = _single_run(point)
        for r in mine:
            s, it = int(r["seed"]), int(r["iteration"]) - 1
            for k, v in single.items():
                want, got = float(v[s, it]), float(r[k])
                if k in ("beta", "episodes", "phase_episodes", "rl_fraction"):
                    assert got == want or (np.isnan(got) and np.isnan(want)), (p, s, it, k, got, want)
                else:
                    np.testing.assert_allclose(got, want, rtol=1e-3, atol=1e-5, err_msg=f"point {p} seed {s} iter {it} {k}")
            compared += 1
    assert compared == 4 * 2 * 3
    assert len(_PROGRAMS) == 4  # two inits (by learning rate), two chunks (by threshold)
    # The grid does something: the threshold separates beta (0.5 never passes, -0.5 always does).
    assert all(float(r["beta"]) == 0.0 for r in rows if float(r["temporal.threshold"]) == 0.5)
    assert all(float(r["beta"]) > 0.0 for r in rows if float(r["temporal.threshold"]) == -0.5 and r["iteration"] == "3")


def test_csv_has_a_row_per_point_seed_iteration_and_the_named_columns(swept):
    rows = _rows(swept)
    header = list(rows[0])
    assert header[:5] == ["point", "ppo.learning_rate", "temporal.threshold", "seed", "iteration"]
    assert header[5] == "env_steps" and header[-1] == "wall_s"
    for k in ("episode_return", "episode_score", "loss", "beta", "w_r", "entropy"):
        assert k in header
    assert len(rows) == 4 * 2 * 3
    assert {(int(r["point"]), int(r["seed"]), int(r["iteration"])) for r in rows} == {
        (p, s, i) for p in range(4) for s in range(2) for i in (1, 2, 3)}
    assert {(float(r["ppo.learning_rate"]), float(r["temporal.threshold"])) for r in rows} == {
        (a, b) for a in GRID["ppo.learning_rate"] for b in GRID["temporal.threshold"]}
    assert {int(r["env_steps"]) for r in rows} == {192, 384, 576}
    assert (swept / "sweep.png").stat().st_size > 10_000
    assert config_from_dict(yaml.safe_load((swept / "config.yaml").read_text())) == config_from_dict(TINY)
    summary = json.loads((swept / "sweep.json").read_text())
    assert summary["grid"] == GRID and len(summary["points"]) == 4 and summary["diverged"] == []


SHAPE_KEYS = ["ppo.num_envs", "ppo.unroll_length", "ppo.num_minibatches", "network.hidden", "env.horizon",
              "run.seed", "run.chunk_iterations", "temporal.window"]


@pytest.mark.parametrize("key", SHAPE_KEYS)
def test_a_shape_key_is_refused_with_exit_2_and_one_line(preset, key, tmp_path, capsys):
    assert main(["sweep", str(preset), "--grid", f"{key}=4,8", "--out", str(tmp_path / "x"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and key in err and "cannot vary inside one program" in err
    assert "ppo.learning_rate" in err  # the allowed keys are listed
    assert not (tmp_path / "x").exists()


BAD_GRIDS = [
    (["--grid", "ppo.learning_rate"], "ppo.learning_rate"),  # no values
    (["--grid", "ppo.learning_rate="], "ppo.learning_rate"),
    (["--grid", "ppo.learning_rate=1e-4,,3e-4"], "ppo.learning_rate"),
    (["--grid", "ppo.learning_rate=1e-4,fast"], "'fast' is not a number"),
    (["--grid", "=1,2"], "empty key"),
    (["--grid", "ppo.ent_coef=0.1", "--grid", "ppo.ent_coef=0.2"], "given twice"),
    (["--grid", "ppo.learnin_rate=1e-4"], "unknown key"),
    (["--grid", "ppo.learning_rate=1e-4,2"], "ppo.learning_rate=2.0 is out of range"),  # the config's own check
    (["--grid", "temporal.w_r_init=0.5"], "temporal.w_r_init"),  # the cross-check against w_r_max
    (["--grid", "temporal.mixing=1,2"], "chooses code paths"),
    (["--grid", "temporal.reward_scale=1,100"], "relabels"),
    (["--grid", "reward.alpha=0.1,0.2"], "has no effect with method=temporal"),
    ([], "no --grid"),
    (["--grid", "ppo.ent_coef=0.1", "--set", "run.devices=2"], "run.devices=2: jaxphase sweep"),
    (["--grid", "ppo.ent_coef=0.1", "--set", "run.seed_batching=map"], "allowed value: vmap"),
]


@pytest.mark.parametrize("argv,needle", BAD_GRIDS)
def test_bad_grid_exits_2_with_a_named_one_line_message(preset, argv, needle, tmp_path, capsys):
    assert main(["sweep", str(preset), *argv, "--out", str(tmp_path / "x"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err and "Traceback" not in err, err


def test_an_offpolicy_method_is_refused():
    cfg = config_from_dict({"method": "sail", "env": {"name": "pyflags", "action_space": "unit"}})
    with pytest.raises(ConfigError, match="off-policy trainer"):
        sweep_mod.make_grid(cfg, {"ppo.learning_rate": [1e-4]})


def test_a_key_the_loop_uses_as_a_python_value_is_refused_while_tracing(monkeypatch):
    """A key outside the allow-list that reaches Python control flow: ConcretizationTypeError, named."""
    table = {**sweep_mod.sweepable_table(), "temporal.reward_scale": ("temporal",)}
    monkeypatch.setattr(sweep_mod, "sweepable_table", lambda: table)
    grid = sweep_mod.make_grid(config_from_dict(TINY), {"ppo.ent_coef": [0.01], "temporal.reward_scale": [1.0, 100.0]})
    sweep = sweep_mod.make_sweep(grid)
    with pytest.raises(ConfigError, match=r"--grid temporal.reward_scale: .*Python value"):
        sweep_mod.compile_sweep(sweep, jnp.asarray(grid.values), jax.random.split(jax.random.PRNGKey(0), 2))


TRACE_BASE = {
    "ppo": config_from_dict({**TINY, "method": "ppo"}),
    "temporal": config_from_dict(TINY),
    "rnd": config_from_dict({**TINY, "method": "rnd"}),
    "reward": config_from_dict({**TINY, "method": "reward"}),
}


def _placeholder_demonstrations(m: int = 48):
    """Zero demonstrations of PyFlags' shapes: enough to trace reward phasing without collecting any."""
    from jaxphase.reward.demonstrations import Demonstrations

    z = lambda *shape: np.zeros(shape, np.float32)
    return Demonstrations("pyflags", z(m, 136), z(m, 3), z(m, 136), z(m), z(m), z(m), z(m), 1)


@pytest.mark.parametrize("method", list(TRACE_BASE))
def test_every_allowed_key_traces_under_its_methods(method):
    """All of a method's sweepable keys swept at once (each at its preset's value) trace through init and the
    chunk; the chunk's outputs have a (points, seeds, iterations) lead."""
    base = TRACE_BASE[method]
    keys = sweep_mod.sweepable_keys(method)
    assert keys and all(method in sweep_mod.sweepable_table()[k] for k in keys)
    grid = sweep_mod.make_grid(base, {k: [float(getattr(getattr(base, k.split(".")[0]), k.split(".")[1]))] for k in keys})
    sweep = sweep_mod.make_sweep(grid, _placeholder_demonstrations() if method == "reward" else None)
    values = jnp.asarray(grid.values)
    seeds = jax.random.split(jax.random.PRNGKey(0), 2)
    state = jax.eval_shape(sweep.init, values, seeds)
    _, metrics = jax.eval_shape(sweep.chunk, values, state, sweep.shared)
    assert metrics["loss"].shape == (1, 2, base.run.chunk_iterations)


def test_substitute_replaces_only_the_named_fields():
    cfg = config_from_dict(TINY)
    new = sweep_mod.substitute(cfg, {"ppo.ent_coef": 0.5, "temporal.alpha": 0.25})
    assert new.ppo.ent_coef == 0.5 and new.temporal.alpha == 0.25
    assert dataclasses.replace(new, ppo=cfg.ppo, temporal=cfg.temporal) == cfg
    assert config_to_dict(new)["ppo"]["clip_eps"] == cfg.ppo.clip_eps


def test_bench_grid_has_the_asked_number_of_valid_points():
    from jaxphase.bench.sweep import bench_grid

    cfg = config_from_dict(TINY)
    for points, shape in ((16, (4, 4)), (6, (2, 3)), (7, (1, 7)), (1, (1, 1))):
        grid = bench_grid(cfg, points)
        assert tuple(len(v) for v in grid.values()) == shape
        assert len(sweep_mod.make_grid(cfg, grid).points) == points
