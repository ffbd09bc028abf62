"""The gymnasium views of the JAX envs: registered ids, `check_env`, gymnasium 1.x autoreset, SB3's PPO."""

from __future__ import annotations

import gymnasium as gym
import jax
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs  # noqa: F401  (registers the ids)
from envs.gymnasium_bridge import JaxVectorEnv
from envs.pyflags import PyFlagsConfig, PyFlagsReach
from envs.registration import DEPRECATED_IDS, JAX_ENVS, REFERENCE_ENVS
from jaxphase.bench.sb3_logging import without_log_folder


def test_every_env_has_a_registered_id():
    for env_id in [*JAX_ENVS, *REFERENCE_ENVS]:
        assert env_id in gym.registry
    assert gym.spec("jaxphase/pyflags-v0").vector_entry_point == "envs.registration:make_vector"
    assert sorted(JAX_ENVS) == ["jaxphase/fetch-pick-and-place-v0", "jaxphase/fetch-slide-v0", "jaxphase/pyflags-reach-v0",
                                "jaxphase/pyflags-v0"]
    assert all(env_id == f"jaxphase/{name}-v0" for env_id, name in JAX_ENVS.items())  # derived from the env name


@pytest.mark.parametrize("old_id", sorted(DEPRECATED_IDS))
def test_the_ids_of_earlier_releases_still_make_the_env_and_warn(old_id):
    """One release of grace: the CamelCase ids make the same env as today's id, with a DeprecationWarning."""
    kwargs = {"backend": "mujoco"} if "Fetch" in old_id else {"horizon": 4}
    with pytest.warns(DeprecationWarning, match=DEPRECATED_IDS[old_id]):
        env = gym.make(old_id, **kwargs)
    new = gym.make(DEPRECATED_IDS[old_id], **kwargs)
    assert type(env.unwrapped) is type(new.unwrapped) and env.observation_space == new.observation_space
    env.close()
    new.close()
    if "Reference" not in old_id and "Fetch" not in old_id:
        with pytest.warns(DeprecationWarning):
            gym.make_vec(old_id, num_envs=2, horizon=4).close()


@pytest.mark.parametrize("env_id,kwargs", [
    ("jaxphase/pyflags-v0", {"horizon": 16}),
    ("jaxphase/pyflags-reach-v0", {"horizon": 16}),
    ("jaxphase/fetch-pick-and-place-v0", {"backend": "mujoco"}),
    ("jaxphase/pyflags-reference-v0", {"horizon": 16}),
])
def test_check_env_passes_on_the_gymnasium_views(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    again, _ = env.reset(seed=3)
    for k in (obs if isinstance(obs, dict) else [None]):  # Fetch: the goal env's Dict observation
        np.testing.assert_array_equal(obs[k] if k else obs, again[k] if k else again)
    assert env.observation_space.contains(obs)
    env.close()


@pytest.fixture(scope="module")
def reach_vec():
    """pyflags-reach with a 5-step horizon: every episode is truncated on its 5th step."""
    return gym.make_vec("jaxphase/pyflags-reach-v0", num_envs=3, horizon=5)


def test_make_vec_returns_one_jitted_batch_with_gymnasium_metadata(reach_vec):
    assert isinstance(reach_vec, JaxVectorEnv)
    assert reach_vec.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    assert reach_vec.observation_space.shape == (3, PyFlagsReach(PyFlagsConfig()).observation_size)
    assert reach_vec.action_space.shape == (3, 3)
    with pytest.raises(ValueError, match="expected"):
        reach_vec.reset(seed=0)
        reach_vec.step(np.zeros((3, 2), np.float32))


def test_next_step_autoreset_matches_gymnasium_1x(reach_vec):
    """Steps 1-5 play the episode (truncated on 5); step 6 ignores the action and returns the reset
    observation with reward 0 and neither flag; step 7 is the new episode's first step."""
    obs0, _ = reach_vec.reset(seed=7)
    full = np.tile(np.asarray([0.0, 1.0, 0.0], np.float32), (3, 1))
    for t in range(1, 6):
        obs, reward, terminated, truncated, _ = reach_vec.step(full)
        assert not terminated.any()
        assert truncated.all() == (t == 5) and truncated.any() == (t == 5)
        assert (reward != 0).all()  # full speed toward the flag moves the tank every step
    obs, reward, terminated, truncated, _ = reach_vec.step(full)
    assert (reward == 0).all() and not terminated.any() and not truncated.any()
    assert (np.asarray(reach_vec._state.pipeline_state.t) == 0).all()
    assert not np.array_equal(obs, obs0)  # a fresh draw of the start, not the first episode's
    obs, reward, *_ = reach_vec.step(full)
    assert (np.asarray(reach_vec._state.pipeline_state.t) == 1).all() and (reward != 0).all()


def test_same_step_autoreset_returns_the_reset_obs_and_the_final_one_in_info():
    env = PyFlagsReach(PyFlagsConfig(horizon=4))
    venv = JaxVectorEnv(env, 2, autoreset_mode="same_step")
    venv.reset(seed=0)
    full = np.tile(np.asarray([0.0, 1.0, 0.0], np.float32), (2, 1))
    for _ in range(3):
        _, _, _, _, info = venv.step(full)
        assert "final_obs" not in info
    before = venv._state
    obs, reward, terminated, truncated, info = venv.step(full)
    assert truncated.all() and info["_final_obs"].all()
    direct = jax.vmap(env.step)(before, full)
    np.testing.assert_allclose(info["final_obs"], np.asarray(direct.obs), rtol=1e-6, atol=1e-6)  # another program
    np.testing.assert_allclose(reward, np.asarray(direct.reward), rtol=1e-6, atol=1e-6)
    assert (np.asarray(venv._state.pipeline_state.t) == 0).all()
    np.testing.assert_array_equal(obs, np.asarray(venv._state.obs))


def test_sb3_ppo_runs_on_the_vector_view():
    sb3 = pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import VecMonitor

    from envs.sb3 import SB3VecEnv

    venv = VecMonitor(SB3VecEnv.from_name("pyflags-reach", num_envs=4, horizon=16))
    model = sb3.PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=2, seed=0, verbose=0,
                    policy_kwargs={"net_arch": [32, 32]})
    without_log_folder(model)  # SB3 makes an empty /tmp/SB3-<date> folder otherwise
    model.learn(total_timesteps=4 * 32 * 3)
    assert model.num_timesteps == 4 * 32 * 3
    lengths = [e["l"] for e in model.ep_info_buffer]
    assert lengths and all(1 <= n <= 16 for n in lengths)  # episodes end (taken flag or horizon) and reset
    assert model.policy.action_space.shape == (3,)


def test_sb3_adapter_reports_the_terminal_observation_and_the_time_limit():
    from envs.sb3 import SB3VecEnv

    env = PyFlagsReach(PyFlagsConfig(horizon=3))
    venv = SB3VecEnv(env, 2)
    venv.reset()
    full = np.tile(np.asarray([0.0, 1.0, 0.0], np.float32), (2, 1))
    for _ in range(2):
        _, _, dones, infos = venv.step(full)
        assert not dones.any() and "terminal_observation" not in infos[0]
    before = venv.venv._state
    obs, _, dones, infos = venv.step(full)
    assert dones.all() and all(i["TimeLimit.truncated"] for i in infos)
    direct = jax.vmap(env.step)(before, full)
    np.testing.assert_allclose(np.stack([i["terminal_observation"] for i in infos]), np.asarray(direct.obs),
                               rtol=1e-6, atol=1e-6)
    assert not np.array_equal(obs, np.asarray(direct.obs))


# --- Fetch as a drop-in for gymnasium-robotics (issue 39) ------------------------------------------------
@pytest.fixture(scope="module")
def fetch_goal_env():
    return gym.make("jaxphase/fetch-pick-and-place-v0", backend="mujoco")


def test_fetch_ids_give_the_goal_env_interface(fetch_goal_env):
    """A Dict observation (observation 25, achieved_goal 3, desired_goal 3) as gymnasium-robotics', the same
    values as the flat view's, `info["is_success"]`, and compute_reward on batches equal to the step's reward."""
    env = fetch_goal_env
    assert isinstance(env.observation_space, gym.spaces.Dict)
    assert {k: s.shape for k, s in env.observation_space.spaces.items()} == {
        "observation": (25,), "achieved_goal": (3,), "desired_goal": (3,)}
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=5)
    flat = gym.make("jaxphase/fetch-pick-and-place-v0", backend="mujoco", flat=True)
    flat_obs, _ = flat.reset(seed=5)
    assert flat.observation_space.shape == (31,)
    np.testing.assert_array_equal(np.concatenate([obs["achieved_goal"], obs["desired_goal"], obs["observation"]]),
                                  flat_obs)
    rewards, achieved, desired = [], [], []
    for t in range(3):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert "is_success" in info and info["is_success"] in (0.0, 1.0)
        rewards.append(reward)
        achieved.append(obs["achieved_goal"])
        desired.append(obs["desired_goal"])
    batch = env.unwrapped.compute_reward(np.stack(achieved), np.stack(desired), [{}] * 3)
    assert batch.shape == (3,) and batch.dtype == np.float32
    np.testing.assert_array_equal(batch, np.asarray(rewards, np.float32))
    far = env.unwrapped.compute_reward(np.zeros((2, 4, 3)), np.ones((2, 4, 3)), None)
    np.testing.assert_array_equal(far, -np.ones((2, 4), np.float32))  # gymnasium's -1 away from the goal
    assert env.unwrapped.compute_reward(desired[0], desired[0], {}) == 0.0


def test_fetch_vector_env_gives_dict_observations():
    venv = gym.make_vec("jaxphase/fetch-pick-and-place-v0", num_envs=2, backend="mujoco")
    obs, _ = venv.reset(seed=0)
    assert obs["observation"].shape == (2, 25) and obs["desired_goal"].shape == (2, 3)
    assert venv.observation_space["achieved_goal"].shape == (2, 3)
    assert venv.compute_reward(obs["achieved_goal"], obs["desired_goal"]).shape == (2,)


def test_sb3_ddpg_with_her_replay_buffer_trains_on_our_fetch(fetch_goal_env):
    """SB3's HerReplayBuffer needs the Dict observation and compute_reward: what most people train Fetch with."""
    from stable_baselines3 import DDPG, HerReplayBuffer

    model = DDPG("MultiInputPolicy", fetch_goal_env, replay_buffer_class=HerReplayBuffer,
                 replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
                 learning_starts=100, batch_size=32, buffer_size=2000, policy_kwargs={"net_arch": [32, 32]},
                 train_freq=50, gradient_steps=4, seed=0, verbose=0)
    without_log_folder(model)
    model.learn(total_timesteps=200)
    assert model.replay_buffer.size() > 0 and model.num_timesteps == 200
    sample = model.replay_buffer.sample(16)
    assert set(sample.observations) == {"observation", "achieved_goal", "desired_goal"}
    assert np.isin(sample.rewards.cpu().numpy(), [-1.0, 0.0]).all()


def test_bench_sb3_her_measures_both_envs_side_by_side(monkeypatch, tmp_path):
    import tempfile

    from jaxphase.bench import sb3_her

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where SB3 would make its log folders

    monkeypatch.setattr(sb3_her, "SETTINGS", {**sb3_her.SETTINGS, "buffer_size": 2000, "learning_starts": 50,
                                              "batch_size": 16, "policy_kwargs": {"net_arch": [16]}})
    result = sb3_her.bench_sb3_her(steps=60, progress=None)
    assert result["ours"]["steps"] == result["gymnasium_robotics"]["steps"] == 60
    assert result["ratio"] == pytest.approx(result["ours"]["steps_per_s"] / result["gymnasium_robotics"]["steps_per_s"])
    assert "ratio ours / gymnasium-robotics" in sb3_her.format_table(result)
    assert not list(tmp_path.glob("SB3-*"))  # the bench leaves no empty SB3-<date> folders behind (torch's own cache
    # folder may appear there: torch makes it on first import)
