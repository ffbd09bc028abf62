"""Task phasing on your own env (issue 39): the env contract, the demonstrator protocol, entry points, the
gymnax and Brax adapters, and their one-line errors. `point_env` (beside this file) is a user's env and
controller that imports nothing of jaxphase."""

from __future__ import annotations

import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import yaml

from envs.adapters import BraxTask, GymnaxEnv
from envs.contract import Demonstrator, EpisodeMetrics, demonstrator_of, episode_metrics_of
from jaxphase.cli import main
from jaxphase.config import ConfigError, config_from_dict, config_to_dict, load_config
from jaxphase.onpolicy.train import make_train
from point_env import PointEnv

ROOT = Path(__file__).resolve().parents[1]

TINY_PPO = {"num_envs": 4, "unroll_length": 32, "num_minibatches": 2, "update_epochs": 1, "total_steps": 128 * 2}


def _cfg(method: str = "temporal", env: dict | None = None, **sections) -> object:
    raw = {"method": method, "env": env or {"entry_point": "point_env:make_env"}, "network": {"hidden": [16, 16]},
           "ppo": dict(TINY_PPO), "run": {"seeds": 1, "chunk_iterations": 1, "checkpoint_every": 1}}
    for name, values in sections.items():
        raw.setdefault(name, {}).update(values)
    return config_from_dict(raw)


# --- the contract ---------------------------------------------------------------------------------------
def test_episode_metrics_sum_the_declared_metrics_by_hand():
    contract = EpisodeMetrics(score={"a": 2.0, "b": -1.0}, success="ok", headline="episode_success")
    metrics = {"a": jnp.asarray([1.0, 0.0]), "b": jnp.asarray([3.0, 1.0]), "ok": jnp.asarray([True, False])}
    np.testing.assert_array_equal(contract.step_score(jnp.zeros(2), metrics), [-1.0, -1.0])
    np.testing.assert_array_equal(contract.step_success(jnp.zeros(2), metrics), [1.0, 0.0])
    plain = EpisodeMetrics()  # no score metric: the reward; no success: 0
    np.testing.assert_array_equal(plain.step_score(jnp.asarray([0.5, 2.0]), {}), [0.5, 2.0])
    np.testing.assert_array_equal(plain.step_success(jnp.asarray([0.5, 2.0]), {}), [0.0, 0.0])
    with pytest.raises(KeyError, match="not in the env's state.metrics"):
        contract.step_score(jnp.zeros(2), {"a": jnp.zeros(2)})
    with pytest.raises(ValueError, match="headline='best'"):
        EpisodeMetrics(headline="best")
    with pytest.raises(ValueError, match="needs a success metric"):
        EpisodeMetrics(headline="step_success")


def test_our_envs_declare_the_contract_and_a_demonstrator():
    from envs.fetch.env import Fetch
    from envs.pyflags import PyFlags, PyFlagsReach

    assert PyFlags.episode_metrics.score == {"blue_captures": 1.0, "red_captures": -1.0}
    assert PyFlagsReach.episode_metrics.headline == "episode_success"
    assert Fetch.episode_metrics.headline == "step_success" and Fetch.episode_metrics.success == "step_success"
    env = PyFlags()
    state = env.reset(jax.random.PRNGKey(0))
    d = demonstrator_of(env, noise=0.0, label="rule_intent")
    np.testing.assert_array_equal(d.label(state), env.rule_intent(state))
    np.testing.assert_array_equal(d.act(state, jax.random.PRNGKey(1))[0], env.rule_action(state))  # no noise
    with pytest.raises(ValueError, match="label='best'"):
        env.make_demonstrator(label="best")


def test_the_rollout_scores_an_own_env_by_its_contract():
    """Point env: the episode score is the number of steps at the goal, summed by the loop from the
    declared metric (no PyFlags name): the logged score equals a hand count over the same rollout."""
    cfg = _cfg("ppo", ppo={"unroll_length": 64})
    tr = make_train(cfg)
    state = tr.init(jax.random.PRNGKey(0))
    from jaxphase.ppo.rollout import make_rollout, policy_behaviour
    from brax.envs.wrappers import training as brax_training

    env = brax_training.EpisodeWrapper(tr.env, episode_length=tr.env.horizon, action_repeat=1)
    policy = lambda model, obs: tr.apply(model, obs)[:3]
    value = lambda model, obs: tr.apply(model, obs)[3]
    rollout = make_rollout(env, policy_behaviour(policy, tr.action_spec), value, 4, 64, 0.99)
    model = (state.params, state.obs_stats)
    *_, tr_, finished = jax.jit(rollout)(model, state.env_state, state.episodes, state.schedule, jax.random.PRNGKey(3))
    hits = np.asarray(tr_["env_reward"] > -0.1, float)  # the env's at_goal: distance < 0.1 = reward > -0.1
    done = np.asarray(finished["done"])
    assert done[31].all() and done[63].all()  # horizon 32
    np.testing.assert_allclose(np.asarray(finished["score"])[31], hits[:32].sum(0), atol=1e-6)
    np.testing.assert_allclose(np.asarray(finished["score"])[63], hits[32:].sum(0), atol=1e-6)
    np.testing.assert_array_equal(np.asarray(finished["success"])[31], hits[:32].max(0))


# --- your env in: YAML and Python -----------------------------------------------------------------------
def test_yaml_entry_point_trains_temporal_phasing_through_the_cli(tmp_path, capsys):
    """`jaxphase train` on `env: {entry_point: ...}`: the user's controller shares control (beta rises past
    a threshold the team meets), kwargs reach the env, and the stored config names the entry point."""
    raw = config_to_dict(_cfg("temporal", env={"entry_point": "point_env:make_env", "gain": 3.0},
                              temporal={"window": 2, "threshold": -1000.0, "alpha": 0.25}))
    path = tmp_path / "point.yaml"
    path.write_text(yaml.safe_dump(raw))
    assert main(["train", str(path), "--out", str(tmp_path / "run"), "--quiet"]) == 0
    stored = yaml.safe_load((tmp_path / "run" / "config.yaml").read_text())
    assert stored["env"]["entry_point"] == "point_env:make_env" and stored["env"]["kwargs"] == {"gain": 3.0}
    from jaxphase.logs import read_metrics

    m = read_metrics(tmp_path / "run" / "metrics.csv")
    assert m["beta"][-1] > 0.0 and np.all(np.isfinite(m["episode_score"]))
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["demonstrator_score"] is not None  # the controller's score, on the env's own contract


def test_python_make_train_with_your_env_and_an_act_only_demonstrator():
    env = PointEnv()
    given = env.make_demonstrator(noise=0.1)
    act_only = Demonstrator(act=given.act)
    cfg = _cfg("temporal", temporal={"bc_target": "taken"})
    tr = make_train(cfg, env=env, demonstrator=act_only)
    assert tr.demonstrator is act_only and "rule" not in tr.algorithm.data_keys
    state, metrics = jax.jit(tr.iteration)(tr.init(jax.random.PRNGKey(0)))
    assert float(metrics["rl_fraction"]) == 0.0  # beta 0: the demonstrator took every step
    with pytest.raises(ConfigError, match="has no label"):
        make_train(_cfg("temporal", temporal={"bc_target": "rule"}), env=env, demonstrator=act_only)


def test_reward_phasing_collects_its_demonstrations_from_your_controller():
    cfg = _cfg("reward", reward={"demo_episodes": 3, "disc_hidden": [8], "disc_minibatches": 1})
    tr = make_train(cfg)
    assert tr.demonstrations.episodes == 3 and tr.demonstrations.obs.shape == (3 * 32, 4)
    _, metrics = jax.jit(tr.iteration)(tr.init(jax.random.PRNGKey(0)))
    assert np.isfinite(float(metrics["dense_reward"]))


def test_reward_phasing_in_python_collects_from_the_demonstrator_you_pass():
    """make_train(cfg, env=..., demonstrator=...) with method reward: the demonstrations are the given
    demonstrator's play (here a constant action, 0.5 in env units = 0.5 in the unit stored space), with its log q."""
    fixed = Demonstrator(act=lambda s, k: (jnp.full((2,), 0.5), jnp.asarray(-1.25)))
    cfg = _cfg("reward", env={"entry_point": "point_env:make_env"},
               reward={"demo_episodes": 2, "disc_hidden": [8], "disc_minibatches": 1})
    tr = make_train(cfg, env=PointEnv(horizon=8), demonstrator=fixed)
    np.testing.assert_array_equal(tr.demonstrations.action, np.full((16, 2), 0.5, np.float32))
    np.testing.assert_array_equal(tr.demonstrations.log_prob, np.full((16,), -1.25, np.float32))
    pos, next_pos = tr.demonstrations.obs[:, :2], tr.demonstrations.next_obs[:, :2]
    np.testing.assert_allclose(next_pos, np.clip(pos + 0.05, -1.0, 1.0), atol=1e-6)  # the env moved by 0.1 x 0.5


@pytest.mark.parametrize("env, match", [
    ({"entry_point": "no_such_module:make_env"}, "does not import"),
    ({"entry_point": "point_env"}, "expected 'package.module:function'"),
    ({"entry_point": "point_env:nothing"}, "has no callable 'nothing'"),
    ({"entry_point": "point_env:make_env_without_contract"}, "does not declare how its episodes are scored"),
    ({"entry_point": "point_env:make_env", "speed": 2}, "unexpected keyword argument 'speed'"),
    ({"entry_point": "point_env:make_env", "horizon": 50}, "has its own horizon 32"),
    ({"brax": "no_such_env"}, "not a Brax env"),
    ({"gymnax": "NoSuchEnv-v0"}, "env.gymnax='NoSuchEnv-v0'"),
])
def test_bad_envs_are_one_line_errors(env, match):
    with pytest.raises(ConfigError, match=match) as err:
        make_train(_cfg("ppo", env=env))
    assert "\n" not in str(err.value)


def test_a_demonstrator_of_the_wrong_action_shape_is_refused():
    env = PointEnv()
    wrong = Demonstrator(act=lambda s, k: (jnp.zeros(3), jnp.zeros(())))
    with pytest.raises(ConfigError, match=r"demonstrator.act gives actions of shape \(3,\), the env's actions have "
                                          r"shape \(2,\)"):
        make_train(_cfg("temporal", temporal={"bc_target": "taken"}), env=env, demonstrator=wrong)


def test_cli_exit_code_2_for_an_entry_point_that_does_not_import(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"method": "ppo", "env": {"entry_point": "no_such_module:make_env"}}))
    assert main(["train", str(path), "--out", str(tmp_path / "run"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not import" in err[0]


@pytest.mark.parametrize("task", ["pick_and_place", "slide"])
def test_temporal_phasing_runs_on_fetch_with_the_per_step_demonstrator(task):
    """What temporal phasing needs of Fetch: a per-step noise draw (one draw for the whole action: either the
    rule's action or four uniform values, with its log q) and the episode score (steps at the goal)."""
    from envs.fetch.rules import behaviour_log_prob_per_step, noisy_action

    rule = jnp.asarray([0.5, -0.25, 0.0, 1.0])
    actions, log_q = jax.vmap(lambda k: noisy_action(rule, k, 0.3, per_step=True))(
        jax.random.split(jax.random.PRNGKey(0), 2000))
    kept = np.all(np.asarray(actions) == np.asarray(rule), -1)
    assert abs(kept.mean() - 0.7) < 0.05 and np.all(np.any(np.asarray(actions)[~kept] != np.asarray(rule), -1))
    np.testing.assert_allclose(np.asarray(log_q)[kept], np.log(0.7), rtol=1e-6)
    np.testing.assert_allclose(np.asarray(log_q)[~kept], np.log(0.3) - 4 * np.log(2.0), rtol=1e-6)
    jittered = behaviour_log_prob_per_step(rule, rule - 0.01, 0.3, jitter=0.1)  # all four inside [-1, 1]
    want = np.log(0.7 * np.prod([np.exp(-0.5 * 0.01) / (0.1 * np.sqrt(2 * np.pi))] * 4) + 0.3 / 16)
    np.testing.assert_allclose(float(jittered), want, rtol=1e-5)
    # the preset of TP V1 on Fetch from scratch (the matrix the paper left empty), at smoke size
    cfg = load_config(ROOT / "configs" / f"fetch_{task}" / "temporal_cpu.yaml",
                      ["env.horizon=8", "env.backend=mujoco", "network.hidden=[8]", "ppo.num_envs=2",
                       "ppo.unroll_length=8", "ppo.num_minibatches=1", "ppo.update_epochs=1", "ppo.total_steps=16",
                       "run.seeds=1", "run.chunk_iterations=1"])
    assert cfg.temporal.demo_noise_mode == "per_step" and cfg.env.reward_form == "paper"
    tr = make_train(cfg)
    _, metrics = jax.jit(tr.iteration)(tr.init(jax.random.PRNGKey(0)))
    assert float(metrics["rl_fraction"]) == 0.0 and np.isfinite(float(metrics["imitation_loss"]))
    assert float(metrics["episodes"]) == 2.0 and np.isfinite(float(metrics["episode_score"]))


# --- the adapters -----------------------------------------------------------------------------------------
def test_gymnax_adapter_steps_as_gymnax_does():
    """Parity: GymnaxEnv's reset and step give gymnax's own reset_env / step_env values for the same keys,
    and the time limit is left to the EpisodeWrapper (Pendulum: 200 steps, never terminates)."""
    import gymnax

    env = GymnaxEnv("Pendulum-v1")
    ref, params = gymnax.make("Pendulum-v1")
    assert env.horizon == 200 and env.action_size == 1 and env.observation_size == 3
    assert tuple(env.action_low) == (-2.0,) and tuple(env.action_high) == (2.0,)
    s = env.reset(jax.random.PRNGKey(0))
    obs, gs = ref.reset_env(jax.random.split(jax.random.PRNGKey(0))[0], params)
    np.testing.assert_array_equal(s.obs, obs)
    step, ref_step = jax.jit(env.step), jax.jit(ref.step_env)  # both compiled: XLA fuses alike, values agree
    key = s.pipeline_state[1]
    for i in range(5):
        a = jnp.asarray([1.5 * np.sin(i)], jnp.float32)
        k_step, key = jax.random.split(key)
        obs, gs, reward, done, _ = ref_step(k_step, gs, a, params)
        s = step(s, a)
        np.testing.assert_allclose(s.obs, obs, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(float(s.reward), float(reward), rtol=1e-6)
        assert float(s.done) == 0.0
    cart = GymnaxEnv("CartPole-v1")
    assert cart.action_size == 1 and cart.binary_actions == 1  # Discrete(2): one binary dim


def test_ppo_trains_on_a_gymnax_env_from_yaml():
    cfg = _cfg("ppo", env={"gymnax": "MountainCarContinuous-v0"})
    assert cfg.env.name == "gymnax:MountainCarContinuous-v0"
    tr = make_train(cfg)
    assert tr.env.horizon == 999 and tr.action_spec.n_continuous == 1
    _, metrics = jax.jit(tr.iteration)(tr.init(jax.random.PRNGKey(0)))
    assert np.isfinite(float(metrics["loss"]))


def test_ppo_learns_on_a_brax_env():
    """Brax's own `fast` env (reward = position; a positive action accelerates): PPO's mean action turns
    positive and the return rises within a few iterations. The adapter adds the horizon and the contract."""
    env = BraxTask("fast", horizon=16)
    assert env.horizon == 16 and isinstance(episode_metrics_of(env), EpisodeMetrics)
    cfg = _cfg("ppo", env={"brax": "fast", "horizon": 16}, ppo={"num_envs": 8, "unroll_length": 16,
                                                                   "update_epochs": 4, "learning_rate": 0.003})
    tr = make_train(cfg)
    it = jax.jit(tr.iteration)
    state = tr.init(jax.random.PRNGKey(0))
    returns = []
    for _ in range(12):
        state, m = it(state)
        returns.append(float(m["episode_return"]))
    assert np.mean(returns[-3:]) > np.mean(returns[:3])
    means = tr.apply((state.params, state.obs_stats), jnp.zeros((1, 2)))[0]
    assert float(means[0, 0]) > 0.0
