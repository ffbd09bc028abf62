"""The Fetch env's API, demonstrators, configuration errors and rendering (MuJoCo C backend: cheap)."""

from __future__ import annotations

import numpy as np
import pytest

import envs.fetch  # noqa: F401
import jax
import jax.numpy as jnp
import mujoco

from envs.fetch import rules
from envs.fetch.config import FetchConfig
from envs.fetch.env import Fetch, default_backend
from envs.fetch.observation import FLAT_SIZE, unflatten


@pytest.fixture(scope="module")
def pick():
    return Fetch(FetchConfig(task="pick-and-place", backend="mujoco"))


def test_brax_api_and_wrappers(pick):
    from brax.envs.wrappers import training as brax_training

    assert pick.observation_size == FLAT_SIZE == 31 and pick.action_size == 4
    assert default_backend() == "mujoco"  # CPU
    env = brax_training.wrap(pick, episode_length=pick.horizon)
    state = jax.jit(env.reset)(jax.random.split(jax.random.PRNGKey(0), 3))
    step = jax.jit(env.step)
    dones = []
    for _ in range(pick.horizon + 2):
        state = step(state, jnp.zeros((3, 4)))
        dones.append(np.asarray(state.done))
    dones = np.stack(dones)
    # the time limit ends every episode at step 50 and the auto-reset starts the next one
    assert dones[pick.horizon - 1].all() and not dones[: pick.horizon - 1].any() and not dones[pick.horizon:].any()
    assert np.asarray(state.obs).shape == (3, 31) and np.isfinite(np.asarray(state.obs)).all()


def test_observation_dict_layout(pick):
    state = jax.jit(pick.reset)(jax.random.PRNGKey(1))
    d = pick.observation_dict(state)
    assert {k: v.shape for k, v in d.items()} == {"achieved_goal": (3,), "desired_goal": (3,), "observation": (25,)}
    np.testing.assert_array_equal(d["achieved_goal"], d["observation"][3:6])  # achieved goal = object position
    np.testing.assert_array_equal(d["desired_goal"], state.pipeline_state.goal)
    # gymnasium's own flatten of its Dict space gives our flat view
    import gymnasium as gym
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    space = gym.make("FetchPickAndPlace-v4").observation_space
    np.testing.assert_array_equal(gym.spaces.flatten(space, {k: np.asarray(v) for k, v in d.items()}),
                                  np.asarray(state.obs))


def test_same_seed_same_rollout_and_state_is_a_plain_pytree(pick):
    def run(key):
        state = jax.vmap(pick.reset)(jax.random.split(key, 4))

        def body(state, k):
            a, _ = jax.vmap(lambda s, kk: pick.demonstrator(s, kk, 0.2, 0.1))(state, jax.random.split(k, 4))
            state = jax.vmap(pick.step)(state, a)
            return state, state.obs

        return jax.lax.scan(body, state, jax.random.split(key, 10))

    run = jax.jit(run)
    s1, o1 = run(jax.random.PRNGKey(3))
    s2, o2 = run(jax.random.PRNGKey(3))
    np.testing.assert_array_equal(np.asarray(o1), np.asarray(o2))
    # the physics lives in the state as arrays: flatten + rebuild (as a checkpoint does) steps identically
    leaves, tree = jax.tree.flatten(s1)
    rebuilt = jax.tree.unflatten(tree, [np.asarray(x) for x in leaves])
    step = jax.jit(jax.vmap(pick.step))
    np.testing.assert_array_equal(np.asarray(step(s1, jnp.ones((4, 4))).obs), np.asarray(step(rebuilt, jnp.ones((4, 4))).obs))


def test_nested_vmap_over_seeds_and_envs(pick):
    keys = jax.random.split(jax.random.PRNGKey(0), 6).reshape(2, 3, 2)
    states = jax.jit(jax.vmap(jax.vmap(pick.reset)))(keys)
    nxt = jax.jit(jax.vmap(jax.vmap(pick.step)))(states, jnp.ones((2, 3, 4)))
    flat = jax.jit(jax.vmap(pick.step))(jax.tree.map(lambda x: x.reshape(6, *x.shape[2:]), states), jnp.ones((6, 4)))
    np.testing.assert_array_equal(np.asarray(nxt.obs).reshape(6, -1), np.asarray(flat.obs))


def test_compute_reward_is_vectorised_and_follows_the_form(pick):
    a = jnp.zeros((5, 7, 3))
    b = jnp.zeros((5, 7, 3)).at[:, :3, 0].set(0.2)
    r = jax.jit(pick.compute_reward)(a, b)
    assert r.shape == (5, 7)
    np.testing.assert_array_equal(np.asarray(r[:, :3]), -1.0)
    np.testing.assert_array_equal(np.asarray(r[:, 3:]), 0.0)
    paper = Fetch(FetchConfig(task="pick-and-place", backend="mujoco", reward_form="paper"))
    np.testing.assert_array_equal(np.asarray(paper.compute_reward(a, b)), np.asarray(r) + 1.0)


def test_noisy_demonstrator_log_prob_is_the_mixture_density():
    rule = jnp.asarray([0.3, -0.95, 1.0, -1.0])
    eps, jitter = 0.2, 0.1
    keys = jax.random.split(jax.random.PRNGKey(0), 4000)
    actions, logp = jax.vmap(lambda k: rules.noisy_action(rule, k, eps, jitter))(keys)
    a, r = np.asarray(actions, np.float64), np.asarray(rule, np.float64)
    gauss = (1 - eps) * np.exp(-0.5 * ((a - r) / jitter) ** 2) / (jitter * np.sqrt(2 * np.pi))
    uniform = np.where(np.abs(a) <= 1.0, eps / 2.0, 0.0)
    np.testing.assert_allclose(np.asarray(logp), np.log(gauss + uniform).sum(-1), rtol=1e-5, atol=1e-5)
    # the replaced share of each dimension is eps (within 5 binomial standard errors)
    # (far from the rule value only a uniform draw lands: its share there is eps x the uniform's mass there)
    far = np.abs(a - r) > 5 * jitter
    outside = 2.0 - (np.minimum(1.0, r + 5 * jitter) - np.maximum(-1.0, r - 5 * jitter))
    expected = eps * outside / 2.0
    se = np.sqrt(expected * (1 - expected) / len(keys))
    assert np.all(np.abs(far.mean(0) - expected) < 5 * se), (far.mean(0), expected)
    # eps = 0 and no jitter: exactly the rule, log-prob 0
    a0, lp0 = rules.noisy_action(rule, keys[0], 0.0, 0.0)
    np.testing.assert_array_equal(np.asarray(a0), np.asarray(rule))
    assert float(lp0) == 0.0
    # point-mass form: log(1 - eps) kept, log(eps / 2) replaced
    lp = rules.behaviour_log_prob(rule, rule.at[0].set(0.5), eps, 0.0)
    np.testing.assert_allclose(float(lp), 3 * np.log(1 - eps) + np.log(eps / 2), rtol=1e-6)


def test_pick_rule_phases():
    def flat(grip, obj, goal, fingers):
        o = np.zeros(25, np.float32)
        o[0:3], o[3:6], o[9:11] = grip, obj, fingers
        return jnp.asarray(np.concatenate([obj, goal, o]).astype(np.float32))

    obj, goal = np.array([1.3, 0.8, 0.425]), np.array([1.2, 0.7, 0.6])
    far = np.asarray(rules.pick_and_place_rule(flat(obj + [0.1, 0, 0.1], obj, goal, [0.05, 0.05])))
    assert far[3] == 1.0 and far[0] < 0 and far[2] < 0           # go above it, gripper opening
    at = np.asarray(rules.pick_and_place_rule(flat(obj + [0, 0, 0.01], obj, goal, [0.05, 0.05])))
    assert at[3] == -1.0 and at[2] < 0                            # move onto it and close
    carry = np.asarray(rules.pick_and_place_rule(flat(obj, obj, goal, [0.024, 0.024])))
    np.testing.assert_allclose(carry[:3], np.clip(6 * (goal - obj), -1, 1), rtol=1e-6)
    assert carry[3] == -1.0


@pytest.mark.parametrize("field,value,allowed", [("task", "push", "pick-and-place"), ("backend", "warp", "mujoco"),
                                                 ("reward_form", "dense", "gymnasium"),
                                                 ("mjx_precision", "float16", "float64")])
def test_config_errors_name_the_field_and_allowed_values(field, value, allowed):
    with pytest.raises(ValueError, match=rf"{field}=.*{value}.*{allowed}"):
        FetchConfig(**{field: value})
    with pytest.raises(ValueError, match="horizon"):
        FetchConfig(horizon=0)


def test_render_frame(pick):
    from envs.fetch.render import RenderingUnavailable

    state = jax.jit(pick.reset)(jax.random.PRNGKey(0))
    try:
        frame = pick.render(state, 96, 80)
    except RenderingUnavailable as err:
        pytest.skip(str(err))
    assert frame.shape == (80, 96, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # a scene, not a blank image


def test_ppo_trains_on_fetch_with_finite_losses(tmp_path):
    """The PPO trainer runs on the Fetch env (C backend, flat observation) and logs success."""
    import csv

    from jaxphase.config import load_config
    from jaxphase.driver import run_training

    cfg = load_config("configs/fetch-pick-and-place/ppo_smoke.yaml",
                      ["ppo.total_steps=6400", "run.seeds=1", "run.chunk_iterations=1"])
    result = run_training(cfg, tmp_path, show_progress=False)
    assert result.env_steps == 6400 and result.iterations == 2
    rows = list(csv.DictReader(open(tmp_path / "metrics.csv")))
    assert len(rows) == 2
    for row in rows:
        for key in ("loss", "pg_loss", "v_loss", "entropy"):
            assert np.isfinite(float(row[key])), (key, row[key])
        assert float(row["episodes"]) == 64  # 64 envs x 50 steps: every env finished one episode
        assert 0.0 <= float(row["episode_success"]) <= 1.0


def test_mjx_chunked_batching_under_nested_vmap():
    """MJX's batching rule (lax.map over chunks, padded) gives the flat vmap's result under vmap(vmap(.))."""
    env = Fetch(FetchConfig(task="pick-and-place", backend="mjx", mjx_chunk=2))  # inner batch 3: two chunks, padded
    physics, goal = jax.jit(jax.vmap(env.initial_physics))(jax.random.split(jax.random.PRNGKey(0), 6))
    grid = jax.tree.map(lambda x: x.reshape(2, 3, *x.shape[1:]), physics)
    nested = jax.jit(jax.vmap(jax.vmap(env.state_from_physics)))(grid, goal.reshape(2, 3, 3))
    flat = jax.jit(jax.vmap(env.state_from_physics))(physics, goal)
    np.testing.assert_array_equal(np.asarray(nested.obs).reshape(6, -1), np.asarray(flat.obs))
    assert np.isfinite(np.asarray(flat.obs)).all() and np.abs(np.asarray(flat.obs)).max() > 0.1


def test_mjx_precision_reaches_the_physics():
    """`mjx_precision`: "auto" is float64 on CPU; the float64 MJX kinematics round to MuJoCo C's float32
    observation (C computes in float64 too), float32 MJX is off by float32 rounding; the state stays float32."""
    c = Fetch(FetchConfig(task="pick-and-place", backend="mujoco"))
    physics, goal = jax.jit(jax.vmap(c.initial_physics))(jax.random.split(jax.random.PRNGKey(3), 8))
    physics = physics.replace(qvel=physics.qvel + 0.3)  # velocities reach the observation through the Jacobians
    obs = {}
    for precision in ("auto", "float32", "float64"):
        env = Fetch(FetchConfig(task="pick-and-place", backend="mjx", mjx_precision=precision))
        state = jax.jit(jax.vmap(env.state_from_physics))(physics, goal)
        assert state.obs.dtype == jnp.float32 and state.pipeline_state.physics.qpos.dtype == jnp.float32
        obs[precision] = np.asarray(state.obs)
    auto = Fetch(FetchConfig(task="pick-and-place", backend="mjx")).physics.precision
    assert auto == ("float64" if jax.default_backend() == "cpu" else "float32")
    theirs = np.asarray(jax.jit(jax.vmap(c.state_from_physics))(physics, goal).obs)
    gap64, gap32 = (np.abs(obs[p] - theirs).max() for p in ("float64", "float32"))
    print(f"MJX vs MuJoCo C observation: float64 {gap64:.1e}, float32 {gap32:.1e}")
    np.testing.assert_array_equal(obs["auto"], obs[auto])
    # float32 physics rounds further from C (by more than 1e-7 at full optimisation, by one float32 step, 6e-8, at
    # the suite's LLVM -O0): the precision reaches the physics either way
    assert gap64 <= 1e-7 and gap32 > gap64, (gap64, gap32)


def _colliding_pairs(model) -> set[frozenset[str]]:
    """Geom pairs that MuJoCo's contype/conaffinity rule lets collide (not within one body, not both static)."""
    name = lambda g: mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or mujoco.mj_id2name(
        model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g])
    active = [g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]]
    pairs = set()
    for i, a in enumerate(active):
        for b in active[i + 1:]:
            if model.geom_bodyid[a] == model.geom_bodyid[b]:
                continue
            if model.body_weldid[model.geom_bodyid[a]] == 0 and model.body_weldid[model.geom_bodyid[b]] == 0:
                continue
            ct, ca = model.geom_contype, model.geom_conaffinity
            if (ct[a] & ca[b]) or (ct[b] & ca[a]):
                pairs.add(frozenset((name(a), name(b))))
    return pairs


def test_model_edits_let_exactly_the_intended_geom_pairs_collide():
    """model.py edits 3 and 7: which contacts each simplified model can make."""
    from envs.fetch.model import build_model

    fingers = ("robot0:r_gripper_finger_link", "robot0:l_gripper_finger_link")
    pairs = lambda table: {frozenset((f, other)) for f in fingers for other in ("object0", table)}  # noqa: E731
    assert _colliding_pairs(build_model("pick-and-place")) == pairs("table0") | {
        frozenset(("table0", "object0")), frozenset(("floor0", "object0"))}
    # Slide: the puck (gymnasium's cylinder) and the fingers on the table-top plane; the table box meets nothing
    slide = build_model("slide")
    assert _colliding_pairs(slide) == pairs("table0_top") | {frozenset(("table0_top", "object0"))}
    # edit 1: the fingers keep gymnasium's 1 mm margin in Slide only; nothing else has one
    margins = {slide.geom(g).name: float(slide.geom_margin[g]) for g in range(slide.ngeom) if slide.geom_margin[g]}
    assert margins == {f: 0.001 for f in fingers}
    assert not build_model("pick-and-place").geom_margin.any()
