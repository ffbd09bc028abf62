"""`pyflags-reach`: PyFlags without the opponent, with a dense reward; a sanity task for learners.

Red is removed for the whole episode (dead, never respawning, so it neither acts nor can be hit). Blue is
rewarded for progress toward the red flag, reward = (distance before - distance after) / 100 per step,
plus 1 when it takes the flag. Taking the flag ends the episode (a termination, `done` = 1): a success.
(Carrying it home is left out on purpose: with the flag the policy must switch targets, which PPO learns
on some seeds and not others within a test's budget; the full task is what temporal phasing is for.)

Blue starts at a uniform random point within 40 px (per axis) of its base centre. From the exact centre the
straight line to the red flag runs along the map's diagonal through the corners of two obstacles, where
the push-out sends a tank driving head-on straight back: a trap that has nothing to do with learning.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from envs.contract import EpisodeMetrics
from envs.pyflags import observation
from envs.pyflags.env import PyFlags, State

PROGRESS_SCALE = 100.0
NEVER = 2**30
START_SPREAD = 40.0


class PyFlagsReach(PyFlags):
    """Blue alone on the PyFlags map: drive to the red flag and take it (docs in the module)."""

    # ranked by the share of episodes that take the flag; the score stays PyFlags' captures difference
    episode_metrics = EpisodeMetrics(score={"blue_captures": 1.0, "red_captures": -1.0}, success="success",
                                     headline="episode_success")

    @property
    def observation_high(self) -> np.ndarray:
        """PyFlags' bound of 2, but red's respawn timer reads NEVER / respawn_max (red never comes back)."""
        high = np.full(self.observation_size, 2.0, np.float32)
        slot = observation.FRAME_LAYOUT.index("red_respawn")
        high[slot::self.frame_size] = np.float32(NEVER / self.config.respawn_max)
        return high

    @property
    def observation_low(self) -> np.ndarray:
        return -np.full(self.observation_size, 2.0, np.float32)

    def reset(self, rng: jax.Array) -> State:
        state = super().reset(rng)
        game = state.pipeline_state
        offset = jax.random.uniform(jax.random.fold_in(rng, 17), (2,), minval=-START_SPREAD, maxval=START_SPREAD)
        game = game.replace(
            pos=game.pos.at[0].add(offset.astype(game.pos.dtype)),
            alive=game.alive.at[1].set(False), respawn_timer=game.respawn_timer.at[1].set(NEVER),
        )
        frames = game.frames.at[-1].set(observation.frame(game, self.arena(), self.config))
        game = game.replace(frames=frames)
        metrics = {**state.metrics, "success": jnp.zeros_like(state.reward)}
        return state.replace(pipeline_state=game, obs=frames.reshape(-1), metrics=metrics)

    def opponent_action(self, game, arena) -> jax.Array:
        return jnp.zeros((3,), arena.size.dtype)

    def step(self, state: State, action: jax.Array) -> State:
        before = state.pipeline_state
        target = before.flag_pos[1]
        nxt = super().step(state, action)
        after = nxt.pipeline_state
        dist = lambda p: jnp.sqrt(jnp.sum((p - target) ** 2))
        progress = (dist(before.pos[0]) - dist(after.pos[0])) / PROGRESS_SCALE
        taken = after.events.picked_up[0].astype(nxt.reward.dtype)
        metrics = {**nxt.metrics, "success": taken}
        return nxt.replace(reward=progress + taken, done=jnp.maximum(state.done, taken), metrics=metrics)
