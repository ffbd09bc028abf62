"""Tank-tank collision rules in both simulators: no overlap when a tank is pinned, ghosts only while overlapping.

Each scenario is a hand-built state and explicit actions for both tanks, played by the JAX simulator and by
the pymunk reference env with the same draws.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from envs.pyflags import PyFlags, PyFlagsConfig
from envs.pyflags import dynamics
from envs.pyflags.reference import ReferencePyFlags
from pyflags_support import JaxDrawSource

CFG = PyFlagsConfig(horizon=1000)
ENV = PyFlags(CFG)
KEY = jax.random.PRNGKey(0)
T = 80  # every scenario runs this many steps, so one compiled program serves them all
CONTACT = 50.0  # two tank radii
TOL = 1e-3
DRIVE = [0.0, 1.0, 0.0]
IDLE = [0.0, 0.0, 0.0]
SIMULATORS = ("jax", "reference")


@functools.lru_cache(maxsize=None)
def _jax_runner():
    def run(game, actions):
        arena = ENV.arena()

        def body(game, a):
            game, _ = dynamics.step_game(game, a, dynamics.step_draws(game.key, game.t, CFG), arena, CFG)
            return game, {"pos": game.pos, "ghost": game.ghost, "alive": game.alive,
                          "respawned": game.events.respawned}

        return jax.lax.scan(body, game, actions)[1]

    return jax.jit(run)


def _play_jax(fields: dict, actions: np.ndarray) -> dict[str, np.ndarray]:
    with jax.enable_x64(True):  # float64, so that both simulators land on the same positions to 1e-9 px
        game = ENV.reset(KEY).pipeline_state
        game = game.replace(**{k: jnp.asarray(v, dtype=getattr(game, k).dtype) for k, v in fields.items()})
        return jax.device_get(_jax_runner()(game, actions))


def _play_reference(fields: dict, actions: np.ndarray) -> dict[str, np.ndarray]:
    env = ReferencePyFlags(CFG)
    env.reset(options={"draws": JaxDrawSource(KEY, CFG, T)})
    env.set_state(fields)
    records = []
    for t in range(T):
        env.opponent_action = lambda t=t: actions[t, 1]
        info = env.step(actions[t, 0])[-1]
        records.append({"pos": env.pos.copy(), "ghost": env.ghost.copy(), "alive": env.alive.copy(),
                        "respawned": info["respawned"].copy()})
    return {k: np.stack([r[k] for r in records]) for k in records[0]}


def play(simulator: str, blue, red, **fields) -> dict[str, np.ndarray]:
    """T steps with constant actions from a reset state with `fields` replaced; per-step records."""
    actions = np.broadcast_to(np.asarray([blue, red], np.float64), (T, 2, 3)).copy()
    return (_play_jax if simulator == "jax" else _play_reference)(fields, actions)


def gap(records: dict[str, np.ndarray]) -> np.ndarray:
    return np.linalg.norm(records["pos"][:, 1] - records["pos"][:, 0], axis=-1)


def assert_static_constraints(pos: np.ndarray) -> None:
    """Every tank inside the walls and out of every obstacle (within TOL)."""
    assert ((pos >= 25.0 - TOL) & (pos <= 775.0 + TOL)).all()
    m = ENV.game_map
    for centre, half in zip(m.obstacle_centres, m.obstacle_half):
        d = np.maximum(np.abs(pos - centre) - half, 0.0)
        assert (np.hypot(d[..., 0], d[..., 1]) >= 25.0 - TOL).all()


# One tank pinned against a wall, an obstacle face, a wall corner or an obstacle corner; the other drives
# into it (head-on or obliquely), the pinned one idle or pushing back into what pins it.
PINNED = {
    "red_on_right_wall": dict(pos=[[720.0, 400.0], [775.0, 400.0]], heading=[0.0, 0.0], red=IDLE),
    "red_drives_into_wall": dict(pos=[[720.0, 400.0], [770.0 - 1.0, 400.0]], heading=[0.0, 0.0], red=DRIVE),
    "oblique_on_wall": dict(pos=[[720.0, 380.0], [775.0, 400.0]], heading=[0.35, 0.0], red=IDLE),
    "red_on_obstacle_face": dict(pos=[[410.0, 300.0], [350.0, 300.0]], heading=[np.pi, 0.0], red=IDLE),
    "blue_on_left_wall": dict(pos=[[25.0, 600.0], [80.0, 600.0]], heading=[np.pi, np.pi], red=DRIVE, blue=IDLE),
    "red_in_wall_corner": dict(pos=[[90.0, 90.0], [25.0, 25.0]], heading=[-0.75 * np.pi, 0.0], red=IDLE),
    "red_on_obstacle_corner": dict(
        pos=[[580.0, 420.0], [525.0 + 25.0 / np.sqrt(2.0), 475.0 - 25.0 / np.sqrt(2.0)]],
        heading=[0.75 * np.pi, 0.0], red=IDLE,
    ),
}


@pytest.mark.parametrize("name", sorted(PINNED))
@pytest.mark.parametrize("simulator", SIMULATORS)
def test_pinned_tank_is_never_overlapped(simulator, name):
    s = dict(PINNED[name])
    blue, red = s.pop("blue", DRIVE), s.pop("red")
    records = play(simulator, blue, red, **s)
    g = gap(records)
    assert g.min() < CONTACT + 1.0, "the scenario must bring the tanks into contact"
    assert g.min() >= CONTACT - TOL, f"overlap of {CONTACT - g.min():.3f} px at step {int(g.argmin())}"
    assert_static_constraints(records["pos"])


@pytest.mark.parametrize("simulator", SIMULATORS)
def test_tank_respawning_clear_of_the_other_is_solid_at_once(simulator):
    # Red respawns at its base (740, 740) on step 0 while blue, driving south, is 52 px away: no ghost.
    records = play(simulator, DRIVE, IDLE, pos=[[740.0, 684.0], [600.0, 600.0]], heading=[0.5 * np.pi, 0.0],
                   alive=[True, False], respawn_timer=[0, 1])
    assert records["respawned"][0, 1] and records["alive"][0, 1]
    np.testing.assert_allclose(gap(records)[0], 52.0, atol=1e-9)
    assert not records["ghost"][:, 1].any()
    # On step 1 blue would overlap it by 2 px: both are pushed 1 px apart instead.
    np.testing.assert_allclose(records["pos"][1], [[740.0, 691.0], [740.0, 741.0]], atol=1e-9)
    g = gap(records)
    assert g.min() >= CONTACT - TOL  # blue keeps pushing red, until red is pinned on the south wall
    np.testing.assert_allclose(records["pos"][-1, 1], [740.0, 775.0], atol=1e-9)


@pytest.mark.parametrize("simulator", SIMULATORS)
def test_tank_respawning_onto_the_other_is_a_ghost_while_they_overlap(simulator):
    # Blue is 36 px from red's base when red respawns: red is a ghost and blue drives through it unpushed.
    records = play(simulator, DRIVE, IDLE, pos=[[740.0, 700.0], [600.0, 600.0]], heading=[0.5 * np.pi, 0.0],
                   alive=[True, False], respawn_timer=[0, 1])
    assert records["respawned"][0, 1] and records["ghost"][0, 1]
    np.testing.assert_allclose(records["pos"][:, 1], np.broadcast_to([740.0, 740.0], (T, 2)), atol=1e-9)
    np.testing.assert_allclose(records["pos"][9, 0], [740.0, 740.0], atol=1e-9)  # right through its centre
    assert records["ghost"][:, 1].all()  # blue stops on the wall at y = 775, still overlapping
