"""The PyFlags env as a library: Brax API, vmap, the rule player and demonstrator, gymnasium checks."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from gymnasium.utils.env_checker import check_env

from envs.pyflags import PyFlags, PyFlagsConfig, noisy_action, rules
from envs.pyflags.reference import ReferencePyFlags, noisy_rule_action


def test_brax_api_and_vmap_over_many_envs():
    env = PyFlags(PyFlagsConfig(horizon=100))
    assert env.observation_size == 136 and env.action_size == 3 and env.backend == "jax"
    keys = jax.random.split(jax.random.PRNGKey(0), 2048)
    states = jax.jit(jax.vmap(env.reset))(keys)
    assert states.obs.shape == (2048, 136)
    step = jax.jit(jax.vmap(env.step))
    actions = jax.random.uniform(jax.random.PRNGKey(1), (2048, 3))
    s2 = step(states, actions)
    assert s2.obs.shape == (2048, 136) and s2.reward.shape == (2048,)
    # The stack: the newest frame is last, the first step shifts the reset frame one place back.
    np.testing.assert_array_equal(s2.obs[:, 68:102], states.obs[:, 102:136])
    assert (states.obs[:, :102] == 0).all()
    # Same seed, same result, bit for bit.
    again = step(jax.jit(jax.vmap(env.reset))(keys), actions)
    np.testing.assert_array_equal(np.asarray(again.obs), np.asarray(s2.obs))


def test_rule_player_agrees_with_reference_and_its_noise_has_the_stated_log_prob():
    rng = np.random.default_rng(0)
    rule = np.stack([rng.uniform(-1, 1, 500), rng.uniform(0, 1, 500), rng.integers(0, 2, 500)], -1).astype(np.float64)
    mask_u, value_u = rng.random((500, 3)), rng.random((500, 3))
    with jax.enable_x64(True):
        a, logp = jax.device_get(noisy_action(jnp.asarray(rule), jnp.asarray(mask_u), jnp.asarray(value_u), 0.2))
    for n in range(500):
        ref_a, ref_logp = noisy_rule_action(rule[n], mask_u[n], value_u[n], 0.2)
        np.testing.assert_allclose(a[n], ref_a, atol=1e-12)
        np.testing.assert_allclose(logp[n], ref_logp, atol=1e-12)
    # Replacement frequency is eps per dimension (binomial: 3 sigma over 3,000 draws).
    env = PyFlags()
    state = env.reset(jax.random.PRNGKey(3))
    det = env.rule_action(state)
    acts, _ = jax.vmap(lambda k: env.demonstrator(state, k, 0.2))(jax.random.split(jax.random.PRNGKey(4), 3000))
    changed = np.asarray(acts[:, :2] != det[:2]).mean(axis=0)
    assert np.all(np.abs(changed - 0.2) < 3 * np.sqrt(0.2 * 0.8 / 3000))


def test_demonstrator_eps_zero_is_the_rule_player():
    env = PyFlags()
    state = env.reset(jax.random.PRNGKey(5))
    a, logp = env.demonstrator(state, jax.random.PRNGKey(6), 0.0)
    np.testing.assert_array_equal(a, env.rule_action(state))
    assert float(logp) == 0.0


def test_reference_env_passes_gymnasium_checker():
    env = ReferencePyFlags(PyFlagsConfig(horizon=200))
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    assert obs.shape == (136,) and obs.dtype == np.float32
    for _ in range(200):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
    assert trunc and not term


def test_rule_player_vs_itself_mirrored_scores_about_zero():
    """Blue and red both play the rule player (eps = 0.2 each), 64 episodes of 4,096 steps.

    The map is point-symmetric about (400, 400) and the step treats both tanks alike, so with both sides
    playing the same stochastic policy the score distribution is symmetric about 0. The test allows 4
    standard errors of the 64-episode mean (a false alarm below 1e-4) and asks for captures to happen,
    so a zero cannot come from a game where nothing happens.
    """
    cfg = PyFlagsConfig(horizon=4096, opponent_noise=0.2)
    env = PyFlags(cfg)

    def episode(key):
        state = env.reset(key)

        def body(state, k):
            action, _ = env.demonstrator(state, k, 0.2)
            state = env.step(state, action)
            return state, (state.reward, state.pipeline_state.events.captured)

        _, (r, cap) = jax.lax.scan(body, state, jax.random.split(jax.random.fold_in(key, 1), cfg.horizon))
        return r.sum(), cap.sum()

    scores, captures = jax.device_get(jax.jit(jax.vmap(episode))(jax.random.split(jax.random.PRNGKey(11), 64)))
    se = max(scores.std(ddof=1), 1.0) / np.sqrt(len(scores))
    print(f"rule vs rule: mean {scores.mean():+.3f} (se {se:.3f}), captures {captures.sum()}")
    assert captures.sum() >= 20
    assert abs(scores.mean()) <= 4 * se


def test_rule_intent_fires_through_the_reload_and_otherwise_is_the_rule_action():
    """The `bc_target: rule_intent` label: fire = 1 whenever the rule would fire with a loaded gun (enemy alive,
    in range, no flag carried), whatever the reload; steering is the rule's, unchanged."""
    env = PyFlags()
    base = env.reset(jax.random.PRNGKey(7))
    game = base.pipeline_state
    near = game.pos.at[1].set(game.pos[0] + jnp.array([40.0, 0.0]))  # well inside FIRE_RANGE
    cases = {  # (reload of blue, blue carries red's flag, red alive) -> (rule fire, intent fire)
        (0, False, True): (1.0, 1.0),
        (37, False, True): (0.0, 1.0),
        (37, True, True): (0.0, 0.0),
        (37, False, False): (0.0, 0.0),
    }
    for (reload, carrying, alive), (rule_fire, intent_fire) in cases.items():
        g = game.replace(pos=near, reload=game.reload.at[0].set(reload),
                         flag_carried=game.flag_carried.at[1].set(carrying), alive=game.alive.at[1].set(alive))
        s = base.replace(pipeline_state=g)
        rule, intent = np.asarray(env.rule_action(s)), np.asarray(env.rule_intent(s))
        assert rule[2] == rule_fire and intent[2] == intent_fire, (reload, carrying, alive, rule, intent)
        np.testing.assert_array_equal(intent[:2], rule[:2])
