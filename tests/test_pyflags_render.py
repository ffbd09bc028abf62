"""Rendering shows what is in the state: team colours where the tanks are, bullets, flags, obstacles."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from envs.pyflags import PyFlags
from envs.pyflags import render as R


def test_render_draws_the_objects_where_they_are():
    env = PyFlags()
    game = env.reset(jax.random.PRNGKey(0)).pipeline_state
    game = game.replace(
        pos=jnp.array([[200.0, 600.0], [600.0, 200.0]]),
        heading=jnp.array([0.0, 0.0]),  # barrels point to +x
        bullet_active=game.bullet_active.at[0, 0].set(True),
        bullet_pos=game.bullet_pos.at[0, 0].set(jnp.array([400.0, 100.0])),
    )
    img = np.asarray(jax.jit(lambda g: R.render(g, env.arena(), size=400))(game))
    assert img.shape == (400, 400, 3) and img.dtype == np.uint8
    at = lambda x, y: tuple(img[int(y / 2), int(x / 2)])  # map px -> image px at size 400
    assert at(190, 600) == R.TEAM[0] and at(600, 210) == R.TEAM[1] and at(225, 600) == R.BARREL
    assert at(400, 100) == R.BULLET
    assert at(300, 300) == R.OBSTACLE and at(60, 60) == R.FLAG[0] and at(740, 740) == R.FLAG[1]
    assert at(30, 30) == R.BASE[0] and at(400, 700) == R.GRASS
    # A dead tank is not drawn.
    dead = np.asarray(R.render(game.replace(alive=jnp.array([False, True])), env.arena(), size=400))
    assert tuple(dead[300, 95]) == R.GRASS and tuple(dead[100, 295]) == R.TEAM[1]
