"""The PyFlags rule-based player: red's opponent and, mirrored, blue's demonstrator.

A pure function of the game state (jittable, vmappable). The stochastic variant replaces each action
dimension by a uniform value with probability eps, which gives it a behaviour log-probability for
importance sampling (docs/pyflags.md, "The rule player").
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from envs.pyflags.config import ENGAGE_RANGE, FIRE_RANGE, SLOW_RANGE, TURN_RATE
from envs.pyflags.dynamics import Arena, wrap_angle
from envs.pyflags.state import GameState

ACTION_LOW = (-1.0, 0.0, 0.0)
ACTION_HIGH = (1.0, 1.0, 1.0)


def rule_action(game: GameState, arena: Arena, tank: int) -> jax.Array:
    """Deterministic rule action (angular, linear, fire) of `tank` (0 blue, 1 red): a static index."""
    me, enemy = tank, 1 - tank
    pos = game.pos[me]
    to_enemy = game.pos[enemy] - pos
    enemy_dist = jnp.sqrt(jnp.sum(to_enemy * to_enemy))
    enemy_alive = game.alive[enemy]
    carrying = game.flag_carried[enemy]

    chase = enemy_alive & (enemy_dist < ENGAGE_RANGE)
    target = jnp.where(chase, game.pos[enemy], game.flag_pos[enemy])
    target = jnp.where(carrying, arena.base_centres[me], target)
    fire = ~carrying & enemy_alive & (enemy_dist < FIRE_RANGE) & (game.reload[me] == 0)

    d = target - pos
    dist = jnp.sqrt(jnp.sum(d * d))
    error = wrap_angle(jnp.arctan2(d[1], d[0]) - game.heading[me])
    angular = jnp.clip(error / TURN_RATE, -1.0, 1.0)
    linear = jnp.minimum(1.0, dist / SLOW_RANGE)
    action = jnp.stack([angular, linear, fire.astype(pos.dtype)])
    return jnp.where(game.alive[me], action, jnp.zeros_like(action))


def noisy_action(rule: jax.Array, mask_u: jax.Array, value_u: jax.Array, eps: float) -> tuple[jax.Array, jax.Array]:
    """Replace each dimension of `rule` (..., 3) by a uniform value where mask_u < eps.

    mask_u, value_u: uniforms in [0, 1) of the same shape. Returns (action, behaviour log-prob (...)).
    """
    low = jnp.asarray(ACTION_LOW, rule.dtype)
    high = jnp.asarray(ACTION_HIGH, rule.dtype)
    replacement = low + (high - low) * value_u
    replacement = replacement.at[..., 2].set((value_u[..., 2] >= 0.5).astype(rule.dtype))
    action = jnp.where(mask_u < eps, replacement, rule)
    return action, behaviour_log_prob(rule, action, eps)


def behaviour_log_prob(rule: jax.Array, action: jax.Array, eps: float) -> jax.Array:
    """log q(action) of the eps-noisy rule player whose rule action is `rule` (both (..., 3)).

    Continuous dims: log(1 - eps) where the rule value was kept, log(eps / width) where it was replaced
    (a density on the continuous part of the mixture). Fire: log(1 - eps/2) if equal, else log(eps/2).
    """
    width = jnp.asarray([2.0, 1.0], rule.dtype)
    kept = action[..., :2] == rule[..., :2]
    cont = jnp.where(kept, jnp.log1p(-eps), jnp.log(eps / width))
    same_fire = (action[..., 2] >= 0.5) == (rule[..., 2] >= 0.5)
    fire = jnp.where(same_fire, jnp.log1p(-eps / 2.0), jnp.log(eps / 2.0))
    return jnp.sum(cont, axis=-1) + fire


def demonstrator_action(
    game: GameState, arena: Arena, key: jax.Array, eps: float, tank: int = 0
) -> tuple[jax.Array, jax.Array]:
    """The stochastic demonstrator: rule action of `tank` with eps noise, and its behaviour log-prob."""
    k_mask, k_value = jax.random.split(key)
    rule = rule_action(game, arena, tank)
    mask_u = jax.random.uniform(k_mask, (3,), dtype=rule.dtype)
    value_u = jax.random.uniform(k_value, (3,), dtype=rule.dtype)
    return noisy_action(rule, mask_u, value_u, eps)
