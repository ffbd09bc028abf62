"""One test per PyFlags rule, from hand-built states, driving both tanks with explicit actions."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from envs.pyflags import PyFlags, PyFlagsConfig, wrap_for_training
from envs.pyflags import dynamics

CFG = PyFlagsConfig(horizon=1000)
ENV = PyFlags(CFG)
T = 250  # every scenario runs this many steps, so one compiled program serves them all
IDLE = np.zeros(3, np.float32)


@functools.lru_cache(maxsize=None)
def _runner():
    def run(game, actions):
        arena = ENV.arena()

        def body(game, a):
            draws = dynamics.step_draws(game.key, game.t, CFG)
            game, reward = dynamics.step_game(game, a, draws, arena, CFG)
            return game, (game, reward)

        return jax.lax.scan(body, game, actions)[1]

    return jax.jit(run)


def start(**fields) -> dynamics.GameState:
    """A reset state with the given fields replaced (NumPy values are fine)."""
    game = ENV.reset(jax.random.PRNGKey(0)).pipeline_state
    return game.replace(**{k: jnp.asarray(v, dtype=getattr(game, k).dtype) for k, v in fields.items()})


def play(game, blue=IDLE, red=IDLE):
    """Run T steps with constant (or per-step (T, 3)) actions; returns (states stacked over time, rewards)."""
    blue = np.broadcast_to(np.asarray(blue, np.float32), (T, 3))
    red = np.broadcast_to(np.asarray(red, np.float32), (T, 3))
    states, rewards = _runner()(game, np.stack([blue, red], axis=1))
    return jax.device_get(states), np.asarray(rewards)


def box_distance(p, centre, half=25.0):
    d = np.maximum(np.abs(np.asarray(p) - centre) - half, 0.0)
    return np.hypot(d[..., 0], d[..., 1])


def test_tank_stays_outside_obstacles_and_walls():
    # Blue drives east into the obstacle centred at (300, 300); red drives west into the wall.
    game = start(pos=[[200.0, 300.0], [100.0, 600.0]], heading=[0.0, np.pi])
    s, _ = play(game, blue=[0.0, 1.0, 0.0], red=[0.0, 1.0, 0.0])
    assert box_distance(s.pos[:, 0], (300.0, 300.0)).min() >= 25.0 - 1e-4
    np.testing.assert_allclose(s.pos[-1, 0], [250.0, 300.0], atol=1e-4)  # flush against the face
    assert s.pos[:, 1, 0].min() >= 25.0 - 1e-6
    np.testing.assert_allclose(s.pos[-1, 1], [25.0, 600.0], atol=1e-4)
    # Sliding along the wall while turning keeps it inside the arena.
    s, _ = play(start(pos=[[400.0, 40.0], [600.0, 600.0]], heading=[-1.0, 0.0]), blue=[0.3, 1.0, 0.0])
    assert (s.pos[:, 0] >= 25.0 - 1e-4).all() and (s.pos[:, 0] <= 775.0 + 1e-4).all()


def test_tanks_never_overlap_except_a_ghost():
    game = start(pos=[[380.0, 400.0], [420.0, 400.0]], heading=[0.0, np.pi])  # overlapping by 10 px
    s, _ = play(game, blue=[0.0, 1.0, 0.0], red=[0.0, 1.0, 0.0])  # and pushing into each other
    gap = np.linalg.norm(s.pos[:, 1] - s.pos[:, 0], axis=-1)
    assert gap.min() >= 50.0 - 1e-3
    # A ghost passes through: no push while it overlaps, and it stops being a ghost once clear.
    ghost = start(pos=[[380.0, 400.0], [420.0, 400.0]], heading=[0.0, 0.0], ghost=[False, True])
    s, _ = play(ghost, blue=IDLE, red=[0.0, 1.0, 0.0])
    gap = np.linalg.norm(s.pos[:, 1] - s.pos[:, 0], axis=-1)
    np.testing.assert_allclose(gap[:2], [44.0, 48.0], atol=1e-4)  # red moved 4 px a step, blue untouched
    assert s.ghost[0, 1] and not s.ghost[3, 1]  # 52 px apart at step 3: no longer a ghost
    np.testing.assert_allclose(s.pos[:, 0], np.broadcast_to([380.0, 400.0], s.pos[:, 0].shape), atol=1e-5)


def test_bullet_kills_at_range_and_is_stopped_by_obstacles():
    # 290 px apart on a clear row (y = 400): the bullet flies 258 px from the muzzle and kills.
    game = start(pos=[[100.0, 400.0], [390.0, 400.0]], heading=[0.0, 0.0])
    fire_once = np.zeros((T, 3), np.float32)
    fire_once[0, 2] = 1.0
    s, _ = play(game, blue=fire_once)
    hit_steps = np.nonzero(s.events.hit[:, 1])[0]
    assert s.events.fired[0, 0] and len(hit_steps) == 1
    assert hit_steps[0] == 23  # muzzle at 132, red's edge at 365: 233 px at 10 px a step
    assert not s.alive[hit_steps[0], 1] and not s.bullet_active[hit_steps[0], 0].any()
    # Same shot along y = 300: the obstacle at (300, 300) is in the way, red behind it survives.
    game = start(pos=[[100.0, 300.0], [400.0, 300.0]], heading=[0.0, 0.0])
    s, _ = play(game, blue=fire_once)
    assert not s.events.hit.any() and s.alive.all()
    gone = np.nonzero(~s.bullet_active[:, 0].any(axis=-1))[0][0]
    assert gone == 14  # the bullet reaches the face x = 275 during step 14 (132 + 14 * 10 > 275)


def test_reload_blocks_firing_for_exactly_100_steps():
    game = start(pos=[[400.0, 100.0], [700.0, 700.0]], heading=[0.0, 0.0])
    s, _ = play(game, blue=[0.0, 0.0, 1.0])  # holds fire down the whole time
    fired = np.nonzero(s.events.fired[:, 0])[0]
    np.testing.assert_array_equal(fired, [0, 101, 202])  # blocked on steps 1..100 and 102..201
    assert s.reload[0, 0] == 100 and s.reload[100, 0] == 0 and s.reload[99, 0] == 1


def test_respawn_100_to_200_steps_after_death_at_own_base():
    delays = []
    for seed in range(6):
        game = start(pos=[[100.0, 400.0], [390.0, 400.0]], heading=[0.0, 0.0], key=jax.random.PRNGKey(seed))
        fire_once = np.zeros((T, 3), np.float32)
        fire_once[0, 2] = 1.0
        s, _ = play(game, blue=fire_once)
        died = int(np.nonzero(s.events.hit[:, 1])[0][0])
        back = int(np.nonzero(s.events.respawned[:, 1])[0][0])
        draw = int(dynamics.step_draws(game.key, died, CFG).respawn_delay[1])
        assert back - died == draw and 100 <= draw <= 200
        np.testing.assert_allclose(s.pos[back, 1], [740.0, 740.0])
        assert s.alive[back, 1] and not s.alive[back - 1, 1]
        assert not s.ghost[back, 1]  # blue is far from red's base: no ghost (tests/test_pyflags_collisions.py)
        delays.append(draw)
    # The delay draw itself covers exactly the integers 100..200.
    keys = jax.random.split(jax.random.PRNGKey(1), 20000)
    all_delays = np.asarray(jax.vmap(lambda k: dynamics.step_draws(k, 0, CFG).respawn_delay)(keys)).ravel()
    assert all_delays.min() == 100 and all_delays.max() == 200 and len(np.unique(all_delays)) == 101


def test_dead_carrier_drops_the_flag_where_it_died():
    # Red carries blue's flag at (390, 400); blue shoots it.
    game = start(
        pos=[[100.0, 400.0], [390.0, 400.0]], heading=[0.0, np.pi / 2],
        flag_carried=[True, False], flag_pos=[[390.0, 400.0], [740.0, 740.0]],
    )
    fire_once = np.zeros((T, 3), np.float32)
    fire_once[0, 2] = 1.0
    s, _ = play(game, blue=fire_once)
    died = int(np.nonzero(s.events.hit[:, 1])[0][0])
    assert s.events.dropped[died, 1] and not s.flag_carried[died, 0]
    np.testing.assert_allclose(s.flag_pos[died:, 0], np.broadcast_to(s.pos[died, 1], s.flag_pos[died:, 0].shape))
    # Blue can drive over its own dropped flag without picking it up: it stays on the ground.
    game = start(pos=[[300.0, 400.0], [700.0, 700.0]], heading=[0.0, 0.0], flag_pos=[[350.0, 400.0], [740.0, 740.0]])
    s, _ = play(game, blue=[0.0, 1.0, 0.0])
    assert not s.flag_carried.any() and not s.events.picked_up.any()
    np.testing.assert_allclose(s.flag_pos[-1, 0], [350.0, 400.0])


def test_capture_scores_and_returns_the_flag():
    # Blue carries red's flag home (base 10..110): +1, flag back at red's base.
    game = start(pos=[[200.0, 60.0], [600.0, 600.0]], heading=[np.pi, 0.0], flag_carried=[False, True],
                 flag_pos=[[60.0, 60.0], [200.0, 60.0]])
    s, rewards = play(game, blue=[0.0, 1.0, 0.0])
    step = int(np.nonzero(rewards)[0][0])
    assert rewards[step] == 1.0 and rewards.sum() == 1.0 and s.events.captured[step, 0]
    assert step == 16  # centre reaches x < 135 (base edge 110 + radius 25) at 200 - 4 * 17 = 132
    np.testing.assert_allclose(s.flag_pos[step, 1], [740.0, 740.0])
    assert not s.flag_carried[step:].any()
    # Red carries blue's flag home: -1.
    game = start(pos=[[200.0, 200.0], [600.0, 740.0]], heading=[0.0, 0.0], flag_carried=[True, False],
                 flag_pos=[[600.0, 740.0], [740.0, 740.0]])
    s, rewards = play(game, red=[0.0, 1.0, 0.0])
    assert rewards.min() == -1.0 and rewards.sum() == -1.0
    np.testing.assert_allclose(s.flag_pos[-1, 0], [60.0, 60.0])


def test_pickup_needs_the_enemy_flag_and_a_live_tank():
    game = start(pos=[[700.0, 740.0], [300.0, 100.0]], heading=[0.0, 0.0])
    s, _ = play(game, blue=[0.0, 1.0, 0.0])  # drives east over red's flag at (740, 740)
    step = int(np.nonzero(s.events.picked_up[:, 0])[0][0])
    assert s.flag_carried[step, 1] and step == 0  # 27.5 px from the square, 23.5 after one 4 px move
    np.testing.assert_allclose(s.flag_pos[step, 1], s.pos[step, 0])


def test_horizon_is_a_time_limit_under_brax_wrappers():
    env = wrap_for_training(PyFlags(PyFlagsConfig(horizon=30)))
    state = env.reset(jax.random.split(jax.random.PRNGKey(0), 3))
    step = jax.jit(env.step)
    for t in range(30):
        state = step(state, jnp.zeros((3, 3)))
        assert (state.done == (t == 29)).all()
    assert (state.info["truncation"] == 1).all()  # a time-out, bootstrapped by Brax's PPO
    assert (state.pipeline_state.t == 0).all()  # auto-reset happened
