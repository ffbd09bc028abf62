"""RND (`method: rnd`): the predictor learns, seen states earn less bonus than new ones, the two GAEs (intrinsic
non-episodic, extrinsic episodic) by hand, a frozen target, exact resume from a checkpoint, and config errors."""

from __future__ import annotations

import shutil
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest
import yaml

from jaxphase.checkpoint import Checkpoints
from jaxphase.cli import main
from jaxphase.config import ConfigError, NetworkConfig, config_from_dict
from jaxphase.networks import ActorCritic
from jaxphase.normalization import RunningStats
from jaxphase.onpolicy.train import make_train
from jaxphase.rnd import bonus
from jaxphase.rnd.networks import FeatureNet

TINY = {
    "method": "rnd",
    "env": {"name": "pyflags-reach", "horizon": 48},
    "network": {"hidden": [16], "shared": True},
    "ppo": {"total_steps": 8 * 16 * 3, "num_envs": 8, "unroll_length": 16, "num_minibatches": 2, "update_epochs": 2},
    "rnd": {"hidden": [8, 8], "features": 4},
    "run": {"seeds": 2, "chunk_iterations": 1, "checkpoint_every": 1, "keep_checkpoints": 5},
}
CFG = config_from_dict(TINY)


# --- the predictor and the bonus ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def trained_predictor():
    """A 2 x 32 tanh / 16-feature predictor trained on 32 states seen again and again."""
    net = FeatureNet((32, 32), "tanh", 16)
    k_seen, k_new, k_target, k_pred, k_train = jax.random.split(jax.random.PRNGKey(0), 5)
    seen = jax.random.normal(k_seen, (32, 6))
    new = jax.random.normal(k_new, (256, 6))
    target = net.init(k_target, seen[0])
    predictor = net.init(k_pred, seen[0])
    optimizer = optax.adam(1e-3)
    train = jax.jit(lambda prm, st, key: bonus.train_predictor(net, optimizer, prm, st, target, seen, key, epochs=1000,
                                                               minibatches=2, proportion=0.25))
    trained, _, mean_loss = train(predictor, optimizer.init(predictor), k_train)
    return net, target, predictor, trained, seen, new, float(mean_loss)


def test_predictor_loss_falls_on_repeated_states(trained_predictor):
    net, target, before, after, seen, _, mean_loss = trained_predictor
    ones = jnp.ones(seen.shape[0])
    loss_before = float(bonus.predictor_loss(before, net, target, seen, ones))
    loss_after = float(bonus.predictor_loss(after, net, target, seen, ones))
    assert loss_after < 0.1 * loss_before, (loss_before, loss_after)
    assert np.isfinite(mean_loss)
    # The loss is the MSE over the kept samples only.
    mask = jnp.zeros(seen.shape[0]).at[:3].set(1.0)
    err = np.mean((np.asarray(net.apply(after, seen[:3])) - np.asarray(net.apply(target, seen[:3]))) ** 2)
    np.testing.assert_allclose(float(bonus.predictor_loss(after, net, target, seen, mask)), err, rtol=1e-5)


def test_often_seen_states_earn_less_intrinsic_reward_than_new_ones(trained_predictor):
    net, target, before, after, seen, new, _ = trained_predictor
    r_seen = np.asarray(bonus.prediction_error(net, after, target, seen))
    r_new = np.asarray(bonus.prediction_error(net, after, target, new))
    assert r_seen.mean() < 0.5 * r_new.mean(), (r_seen.mean(), r_new.mean())
    # Before training the two sets looked alike to the predictor.
    r0_seen = np.asarray(bonus.prediction_error(net, before, target, seen)).mean()
    r0_new = np.asarray(bonus.prediction_error(net, before, target, new)).mean()
    assert 0.5 < r0_seen / r0_new < 2.0
    # The reward is the squared error summed over the 16 features.
    f = np.asarray(net.apply(after, seen)) - np.asarray(net.apply(target, seen))
    np.testing.assert_allclose(r_seen, (f ** 2).sum(-1), rtol=1e-5)


# --- the two GAEs by hand ------------------------------------------------------------------------------------
def _gae_numpy(rewards, values, dones, last, gamma, lam):
    T, N = rewards.shape
    adv = np.zeros((T, N))
    for n in range(N):
        acc = 0.0
        for t in reversed(range(T)):
            nxt = last[n] if t == T - 1 else values[t + 1, n]
            nd = 1.0 - dones[t, n]
            delta = rewards[t, n] + gamma * nd * nxt - values[t, n]
            acc = delta + gamma * lam * nd * acc
            adv[t, n] = acc
    return adv


def test_intrinsic_gae_ignores_done_and_extrinsic_gae_does_not():
    rng = np.random.default_rng(0)
    T, N = 4, 2
    r_ext = rng.normal(size=(T, N)).astype(np.float32)
    r_int = rng.uniform(size=(T, N)).astype(np.float32)
    values = rng.normal(size=(T, N, 2)).astype(np.float32)
    last = rng.normal(size=(N, 2)).astype(np.float32)
    done = np.array([[0, 0], [1, 0], [0, 0], [0, 1]], np.float32)
    gamma, gamma_int, lam = 0.98, 0.9, 0.95
    adv, target, a_ext, a_int = bonus.combined_advantages(r_ext, r_int, done, values, last, gamma, gamma_int, lam,
                                                          2.0, 1.0)
    want_ext = _gae_numpy(r_ext, values[..., 0], done, last[:, 0], gamma, lam)
    want_int = _gae_numpy(r_int, values[..., 1], np.zeros_like(done), last[:, 1], gamma_int, lam)
    np.testing.assert_allclose(np.asarray(a_ext), want_ext, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(np.asarray(a_int), want_int, rtol=1e-5, atol=1e-6)
    # done matters: the intrinsic GAE computed episodically would differ, the extrinsic one non-episodically too.
    episodic_int = _gae_numpy(r_int, values[..., 1], done, last[:, 1], gamma_int, lam)
    assert np.abs(episodic_int - want_int).max() > 1e-2
    non_episodic_ext = _gae_numpy(r_ext, values[..., 0], np.zeros_like(done), last[:, 0], gamma, lam)
    assert np.abs(non_episodic_ext - want_ext).max() > 1e-2
    np.testing.assert_allclose(np.asarray(adv), 2.0 * want_ext + 1.0 * want_int, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(np.asarray(target), np.stack([want_ext, want_int], -1) + values, rtol=1e-5, atol=1e-6)


def test_intrinsic_reward_is_divided_by_the_std_of_returns_carried_across_rollouts():
    rng = np.random.default_rng(1)
    raw = [rng.uniform(size=(4, 2)).astype(np.float32) for _ in range(2)]
    acc, stats, seen = jnp.zeros(2), RunningStats.create(1), []
    acc_np = np.zeros(2)
    for r in raw:
        reward, acc, stats = bonus.normalised_reward(jnp.asarray(r), acc, stats, 0.9)
        for row in r:  # never reset: the discounted sum runs on across rollouts and episode ends
            acc_np = 0.9 * acc_np + row
            seen.append(acc_np.copy())
        np.testing.assert_allclose(np.asarray(reward), r / np.sqrt(np.var(np.ravel(seen), ddof=1) + 1e-8), rtol=1e-5)
    np.testing.assert_allclose(np.asarray(acc), acc_np, rtol=1e-6)


# --- the network ---------------------------------------------------------------------------------------------
def test_the_intrinsic_head_exists_only_for_rnd_and_adds_one_value():
    obs = jnp.zeros((5, 7))
    for shared in (True, False):
        cfg = NetworkConfig(hidden=(8,), shared=shared)
        plain = jax.eval_shape(ActorCritic(cfg, 2, 1).init, jax.random.PRNGKey(0), obs)
        two = ActorCritic(cfg, 2, 1, intrinsic_value=True)
        params = two.init(jax.random.PRNGKey(0), obs)
        assert "int_value_head" not in plain["params"]
        assert set(params["params"]) == set(plain["params"]) | {"int_value_head"}
        out = two.apply(params, obs)
        assert out[3].shape == (5, 2) and two.apply(params, obs, method=ActorCritic.values).shape == (5, 2)
        np.testing.assert_array_equal(np.asarray(two.apply(params, obs, method=ActorCritic.value)),
                                      np.asarray(out[3][:, 0]))


# --- training: a frozen target and exact resume ----------------------------------------------------------------
@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The driver's program (jit(vmap(chunk_shared)), 2 seeds, one iteration per chunk) run 3 chunks straight,
    a checkpoint after each; then the first checkpoint restored from disk and run 2 more chunks."""
    trainer = make_train(CFG)
    chunk = jax.jit(jax.vmap(trainer.chunk_shared, in_axes=(0, None)))
    shared = trainer.algorithm.shared
    fresh = jax.jit(trainer.init_seeds)(jax.random.split(jax.random.PRNGKey(CFG.run.seed), CFG.run.seeds))
    directory = tmp_path_factory.mktemp("rnd") / "checkpoints"
    ckpts = Checkpoints(directory, keep=5)
    state, straight_metrics = fresh, []
    for step in (1, 2, 3):
        state, metrics = chunk(state, shared)
        straight_metrics.append(jax.device_get(metrics))
        ckpts.save(step, state)
    ckpts.close()
    for step in (2, 3):
        shutil.rmtree(directory / str(step))
    ckpts = Checkpoints(directory)
    restored_step, after_one = ckpts.restore_latest(jax.eval_shape(trainer.init_seeds, jax.random.split(
        jax.random.PRNGKey(0), CFG.run.seeds)))
    ckpts.close()
    resumed, resumed_metrics = after_one, []
    for _ in (2, 3):
        resumed, metrics = chunk(resumed, shared)
        resumed_metrics.append(jax.device_get(metrics))
    return {"fresh": fresh, "after_one": after_one, "restored_step": restored_step, "straight": state,
            "resumed": resumed, "straight_metrics": straight_metrics, "resumed_metrics": resumed_metrics}


def test_target_network_never_changes_while_the_predictor_trains(runs):
    fresh, after_one = runs["fresh"], runs["after_one"]
    assert runs["restored_step"] == 1
    for state in (after_one, runs["straight"]):
        for x, y in zip(jax.tree.leaves(fresh.schedule.target_params), jax.tree.leaves(state.schedule.target_params)):
            np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    # The predictor, the policy and the running statistics did move in the one iteration.
    for name, a, b in (("predictor", fresh.schedule.predictor_params, after_one.schedule.predictor_params),
                       ("policy", fresh.params, after_one.params),
                       ("obs_stats", fresh.schedule.obs_stats, after_one.schedule.obs_stats),
                       ("return_stats", fresh.schedule.return_stats, after_one.schedule.return_stats)):
        assert any(not np.array_equal(np.asarray(x), np.asarray(y))
                   for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b))), name
    np.testing.assert_array_equal(np.asarray(after_one.schedule.obs_stats.count), CFG.ppo.batch_size)
    # The predictor's optimiser holds the predictor's parameters alone (Adam: count, mu, nu), not the target's.
    n_pred = len(jax.tree.leaves(fresh.schedule.predictor_params))
    assert len(jax.tree.leaves(fresh.schedule.predictor_opt_state)) == 2 * n_pred + 1


def test_n_plus_m_iterations_equal_n_then_m_from_a_checkpoint(runs):
    a, b = runs["straight"], runs["resumed"]
    leaves_a, leaves_b = jax.tree.leaves(a), jax.tree.leaves(b)
    assert len(leaves_a) == len(leaves_b) and int(a.iteration[0]) == int(b.iteration[0]) == 3
    for x, y in zip(leaves_a, leaves_b):  # everything: policy, predictor, target, statistics, env states, rng
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    for ma, mb in zip(runs["straight_metrics"][1:], runs["resumed_metrics"]):
        assert set(ma) == set(mb)
        for k in ma:
            np.testing.assert_array_equal(ma[k], mb[k], err_msg=k)
    m = runs["straight_metrics"][-1]
    assert np.all(m["int_reward"] > 0) and np.all(np.isfinite(m["predictor_loss"])) and np.all(np.isfinite(m["loss"]))


# --- config errors -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("key,value,needle", [
    ("update_proportion", 0.0, "rnd.update_proportion=0.0 is out of range: allowed a number in (0, 1]"),
    ("gamma_int", 1.0, "rnd.gamma_int=1.0 is out of range"),
    ("int_coef", -1.0, "rnd.int_coef=-1.0 is out of range"),
    ("hidden", [], "rnd.hidden=() is out of range"),
    ("activation", "sigmoid", "rnd.activation='sigmoid' is out of range"),
    ("features", 0, "rnd.features=0 is out of range"),
    ("learning_rate", "fast", "rnd.learning_rate: expected a number"),
    ("proportion", 0.5, "unknown key rnd.proportion"),
])
def test_bad_rnd_values_name_the_key_and_the_cli_exits_2(tmp_path, capsys, key, value, needle):
    raw = {"method": "rnd", "env": {"name": "pyflags-reach"}, "rnd": {key: value}}
    with pytest.raises(ConfigError) as err:
        config_from_dict(raw)
    assert needle in str(err.value)
    path = tmp_path / "rnd.yaml"
    path.write_text(yaml.safe_dump(raw))
    assert main(["train", str(path)]) == 2
    out = capsys.readouterr().err.strip()
    assert len(out.splitlines()) == 1 and needle in out and "Traceback" not in out


def test_init_from_between_rnd_and_another_method_is_refused():
    from jaxphase.stages import _check_compatible

    rnd, ppo = CFG, config_from_dict({**TINY, "method": "ppo"})
    for src, dst in ((ppo, rnd), (rnd, ppo)):
        with pytest.raises(ConfigError, match="intrinsic value head"):
            _check_compatible(src, dst, Path("some-run"))
    _check_compatible(rnd, rnd, Path("some-run"))
