"""The profiles of issue 41 time the code that trains, not a copy: `bench ppo --profile` times the trainer's own
rollout and SGD functions (composed, they are one iteration, to float rounding: two programs fuse apart), and `bench env pyflags --profile`
builds env.step up from parts whose sum is env.step exactly."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from envs.pyflags import PyFlags, PyFlagsConfig
from jaxphase.bench.env import PROFILE_PARTS, partial_step
from jaxphase.cli import main
from jaxphase.config import config_from_dict
from jaxphase.onpolicy.train import make_train
from jaxphase.ppo.losses import gae


def test_rollout_then_sgd_is_one_iteration():
    cfg = config_from_dict({"env": {"name": "pyflags", "horizon": 16}, "network": {"hidden": [8], "shared": False},
                            "ppo": {"total_steps": 64, "num_envs": 2, "unroll_length": 8, "num_minibatches": 2,
                                    "update_epochs": 2, "normalize_observations": True}})
    trainer = make_train(cfg)
    p = cfg.ppo

    def by_phases(state):
        rng, k_roll, k_upd = jax.random.split(state.rng, 3)
        model = (state.params, state.obs_stats)
        env_state, _, _, tr, _ = trainer.rollout(model, state.env_state, state.episodes, state.schedule, k_roll)
        value = lambda obs: trainer.apply(model, obs)[3]
        adv, target = gae(tr["reward"], value(tr["obs"]), tr["done"], value(env_state.obs), p.gamma, p.gae_lambda)
        stats = state.obs_stats.update(tr["obs"])
        data = {"obs": tr["obs"], "action": tr["action"], "log_prob": tr["log_prob"], "advantage": adv,
                "target": target}
        data = jax.tree.map(lambda x: x.reshape((p.batch_size,) + x.shape[2:]), data)
        params, _, _ = trainer.sgd(state.params, state.opt_state, stats, state.schedule, data,
                                   trainer.epoch_permutations(k_upd))
        return params

    state = trainer.init(jax.random.PRNGKey(0))
    want = jax.jit(trainer.iteration)(state)[0].params
    got = jax.jit(by_phases)(state)
    for a, b in zip(jax.tree.leaves(want), jax.tree.leaves(got)):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-6, atol=1e-7)


def test_the_env_profiles_last_step_is_env_step_exactly():
    env = PyFlags(PyFlagsConfig(horizon=40))
    state = jax.vmap(env.reset)(jax.random.split(jax.random.PRNGKey(3), 8))
    actions = jax.random.uniform(jax.random.PRNGKey(4), (30, 8, 3), minval=-1.0, maxval=1.0).at[..., 1:].set(0.7)
    full = partial_step(env, PROFILE_PARTS)

    def run(step):
        def body(s, a):
            s = jax.vmap(step)(s, a)
            return s, (s.obs, s.reward)
        return jax.lax.scan(body, state, actions)[1]

    want, got = jax.jit(lambda: run(env.step))(), jax.jit(lambda: run(full))()
    for a, b in zip(want, got):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    # the earlier rows leave parts out: physics alone does not move the observation
    obs = jax.jit(lambda: run(partial_step(env, PROFILE_PARTS[:1])))()[0]
    assert bool(jnp.all(obs == state.obs[None]))


def test_the_env_profile_is_refused_for_fetch(capsys):
    assert main(["bench", "env", "fetch-slide", "--profile"]) == 2
    err = capsys.readouterr().err
    assert "--profile applies to pyflags only" in err and "Traceback" not in err


def test_rounds_are_refused_with_the_profile(capsys):
    assert main(["bench", "ppo", "--profile", "--rounds", "3"]) == 2
    err = capsys.readouterr().err
    assert "--rounds applies to the trainers' comparison" in err and "Traceback" not in err


def test_rounds_run_ours_and_brax_in_turns_and_pair_their_ratios(monkeypatch):
    """bench ppo --rounds: ours, Brax, ours, Brax, ... and ours / Brax the median of each round's own ratio."""
    from jaxphase.bench import ppo

    calls, speeds = [], iter([100.0, 50.0, 90.0, 100.0, 120.0, 60.0])  # rounds: 2.0x, 0.9x, 2.0x

    def trainer(name):
        def run(task, steps, *args):
            calls.append(name)
            return {"sps": next(speeds), "return": 0.0, "compile_s": 1.0}
        return run

    monkeypatch.setattr(ppo, "_ours", trainer("ours"))
    monkeypatch.setattr(ppo, "_brax", trainer("brax"))
    monkeypatch.setattr(ppo, "_sb3", lambda *a: None)
    r = ppo._bench_env("pyflags-reach", 1, 1, 8, (4,), 2, 2, 1, 1, lambda _m: None, rounds=3)
    assert calls == ["ours", "brax"] * 3
    assert r["ours_vs_brax_rounds"] == [2.0, 0.9, 2.0] and r["ours_vs_brax_sps"] == 2.0
    assert r["ours_sps"] == 100.0 and r["brax_sps"] == 60.0  # the medians of each trainer's rounds
