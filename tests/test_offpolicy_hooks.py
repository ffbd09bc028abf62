"""The off-policy methods' hooks alone (`jaxphase.offpolicy.hooks`), each checked against a hand computation
without building the loop: HER + demos' Q-filtered BC term, SAIL's shaped reward, target smoothing and delay."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxphase.config import load_config
from jaxphase.offpolicy.hooks import her_demos_hooks, sail_hooks
from jaxphase.reward import discriminator as disc_lib


def _cfg(name: str, *overrides: str):
    return load_config(f"configs/fetch-pick-and-place/{name}.yaml", list(overrides))


def test_her_demos_term_clones_only_demonstration_samples_the_critic_prefers():
    cfg = _cfg("her_demos_cpu", "her.q_filter=true", "her.rl_coef=0.5", "her.bc_coef=2.0")
    hooks = her_demos_hooks(cfg, raw_env=None)
    assert hooks.n_critics == 1 and hooks.relabel_goals and hooks.demo_batch == cfg.her.demo_batch_size
    n_agent = 1  # one agent sample first, then three demonstration samples
    pi = jnp.array([[9.0, 9.0], [0.0, 0.0], [1.0, 1.0], [0.5, 0.0]])
    batch = {"action": jnp.array([[5.0, 5.0], [1.0, 0.0], [0.0, 0.0], [0.5, 2.0]])}
    q_pi = jnp.array([0.0, 1.0, 1.0, 1.0])
    critic = lambda obs, act: (jnp.array([2.0, 0.0, 3.0]),)  # Q(s, a_demo): above Q(pi) on samples 1 and 3
    loss, (bc, kept) = hooks.demo_term(jnp.float32(4.0), pi, q_pi, batch, critic, jnp.zeros((4, 3)), n_agent)
    # kept: demo samples 1 (||(0,0)-(1,0)||^2 = 1) and 3 (||(0.5,0)-(0.5,2)||^2 = 4); sample 2 filtered out
    assert np.isclose(float(bc), 5.0) and np.isclose(float(kept), 2 / 3)
    assert np.isclose(float(loss), 0.5 * 4.0 + 2.0 * 5.0)
    unfiltered = her_demos_hooks(_cfg("her_demos_cpu", "her.q_filter=false"), raw_env=None)
    _, (bc_all, kept_all) = unfiltered.demo_term(jnp.float32(0.0), pi, q_pi, batch, critic, jnp.zeros((4, 3)), 1)
    assert np.isclose(float(bc_all), 1.0 + 2.0 + 4.0) and float(kept_all) == 1.0
    assert her_demos_hooks(_cfg("her_demos_cpu", "her.demo_batch_size=0"), raw_env=None).demo_term is None


def test_sail_adds_the_discriminator_logit_smooths_targets_and_delays_the_actor():
    cfg = _cfg("sail_cpu", "sail.disc_coef=0.5", "offpolicy.policy_delay=3", "offpolicy.target_noise=0.2",
               "offpolicy.target_noise_clip=0.3")
    hooks = sail_hooks(cfg, raw_env=None)
    assert hooks.n_critics == 2 and hooks.targets_with_actor and hooks.teacher_batch == cfg.sail.teacher_batch_size
    obs, act = jnp.zeros((3, 5)), jnp.zeros((3, 4))  # a state stand-in: the hook reads only state.disc[0]
    d = disc_lib.Discriminator("gail", cfg.sail.disc_hidden)
    params = d.init(jax.random.PRNGKey(1), {"obs": obs[0], "action": act[0]}, jnp.zeros(()))
    state = type("S", (), {"disc": (params, None)})()
    batch = {"action": act + 0.1, "reward": jnp.array([0.0, -1.0, 1.0])}
    logit = d.apply(params, {"obs": obs + 1.0, "action": batch["action"]}, jnp.zeros(()))
    got = hooks.shaped_reward(state, batch, obs + 1.0)
    np.testing.assert_allclose(got, batch["reward"] + 0.5 * logit, rtol=1e-6)
    a = jnp.zeros((4096, 4))
    smoothed = hooks.target_action(a, jax.random.PRNGKey(2))
    noise = np.asarray(smoothed - a)
    assert np.abs(noise).max() <= 0.3 + 1e-6 and 0.15 < noise.std() < 0.2  # N(0, 0.2^2) clipped at 0.3
    moves = [bool(hooks.actor_steps(type("S", (), {"updates": jnp.int32(u)})())) for u in range(7)]
    assert moves == [True, False, False, True, False, False, True]
    assert sail_hooks(_cfg("sail_cpu", "sail.disc_coef=0"), raw_env=None).shaped_reward is None
