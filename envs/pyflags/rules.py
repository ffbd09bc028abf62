"""The PyFlags rule-based player: red's opponent and, mirrored, blue's demonstrator.

A pure function of the game state (jittable, vmappable). The stochastic variant replaces each action
dimension by a uniform value with probability eps, which gives it a behaviour log-probability for
importance sampling (docs/pyflags.md, "The rule player"). With `jitter` > 0 the kept continuous values
also get Gaussian noise of that standard deviation, so that the behaviour distribution has a density
everywhere (a mixture (1 - eps) N(rule, jitter^2) + eps U(low, high)) instead of a point mass at the rule
value; `jitter` = 0 is the plain eps-noisy player. `per_step` draws the noise once for the whole action
(with probability eps every dimension is uniform), as the authors' released code does; the default draws
it per dimension, as the appendix describes.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from envs.pyflags.config import ENGAGE_RANGE, FIRE_RANGE, SLOW_RANGE, TURN_RATE
from envs.pyflags.dynamics import Arena, wrap_angle
from envs.pyflags.state import GameState

ACTION_LOW = (-1.0, 0.0, 0.0)
ACTION_HIGH = (1.0, 1.0, 1.0)


def rule_action(game: GameState, arena: Arena, tank: int, hold_while_reloading: bool = True) -> jax.Array:
    """Deterministic rule action (angular, linear, fire) of `tank` (0 blue, 1 red): a static index.

    `hold_while_reloading=False` gives the same play with fire = 1 also while the gun reloads (the game
    ignores fire then): a label without the one-step spike at reload 0, for imitation (`bc_target: rule_intent`).
    """
    me, enemy = tank, 1 - tank
    pos = game.pos[me]
    to_enemy = game.pos[enemy] - pos
    enemy_dist = jnp.sqrt(jnp.sum(to_enemy * to_enemy))
    enemy_alive = game.alive[enemy]
    carrying = game.flag_carried[enemy]

    chase = enemy_alive & (enemy_dist < ENGAGE_RANGE)
    target = jnp.where(chase, game.pos[enemy], game.flag_pos[enemy])
    target = jnp.where(carrying, arena.base_centres[me], target)
    fire = ~carrying & enemy_alive & (enemy_dist < FIRE_RANGE) & ((game.reload[me] == 0) | (not hold_while_reloading))

    d = target - pos
    dist = jnp.sqrt(jnp.sum(d * d))
    error = wrap_angle(jnp.arctan2(d[1], d[0]) - game.heading[me])
    angular = jnp.clip(error / TURN_RATE, -1.0, 1.0)
    linear = jnp.minimum(1.0, dist / SLOW_RANGE)
    action = jnp.stack([angular, linear, fire.astype(pos.dtype)])
    return jnp.where(game.alive[me], action, jnp.zeros_like(action))


def noisy_action(rule: jax.Array, mask_u: jax.Array, value_u: jax.Array, eps: float, jitter: float = 0.0,
                 normal: jax.Array | None = None, per_step: bool = False) -> tuple[jax.Array, jax.Array]:
    """Replace each dimension of `rule` (..., 3) by a uniform value where mask_u < eps.

    mask_u, value_u: uniforms in [0, 1) of the same shape; with jitter > 0, `normal` (standard normals of
    the same shape) moves the kept continuous values by jitter x normal. `per_step`: the first mask value
    decides for all three dimensions. Returns (action, log-prob (...)).
    """
    if per_step:
        mask_u = jnp.broadcast_to(mask_u[..., :1], mask_u.shape)
    low = jnp.asarray(ACTION_LOW, rule.dtype)
    high = jnp.asarray(ACTION_HIGH, rule.dtype)
    replacement = low + (high - low) * value_u
    replacement = replacement.at[..., 2].set((value_u[..., 2] >= 0.5).astype(rule.dtype))
    kept = rule if jitter <= 0.0 else rule.at[..., :2].add(jitter * normal[..., :2])
    action = jnp.where(mask_u < eps, replacement, kept)
    if per_step:
        return action, behaviour_log_prob_per_step(rule, action, eps, jitter)
    return action, behaviour_log_prob(rule, action, eps, jitter)


def behaviour_log_prob(rule: jax.Array, action: jax.Array, eps: float, jitter: float = 0.0) -> jax.Array:
    """log q(action) of the eps-noisy rule player whose rule action is `rule` (both (..., 3)).

    jitter = 0, continuous dims: log(1 - eps) where the rule value was kept, log(eps / width) where it was
    replaced (a probability for the point mass, a density for the uniform part). jitter > 0: the density
    log((1 - eps) N(action; rule, jitter^2) + eps / width [action inside the bounds]).
    Fire: log(1 - eps/2) if equal to the rule's, else log(eps/2).
    """
    width = jnp.asarray([2.0, 1.0], rule.dtype)
    a, r = action[..., :2], rule[..., :2]
    if jitter <= 0.0:
        cont = jnp.where(a == r, jnp.log1p(-eps), jnp.log(eps / width))
    else:
        low, high = jnp.asarray(ACTION_LOW[:2], rule.dtype), jnp.asarray(ACTION_HIGH[:2], rule.dtype)
        z = (a - r) / jitter
        gauss = (1.0 - eps) * jnp.exp(-0.5 * z * z) / (jitter * jnp.sqrt(2.0 * jnp.pi))
        uniform = jnp.where((a >= low) & (a <= high), eps / width, 0.0)
        cont = jnp.log(gauss + uniform)
    same_fire = (action[..., 2] >= 0.5) == (rule[..., 2] >= 0.5)
    fire = jnp.where(same_fire, jnp.log1p(-eps / 2.0), jnp.log(eps / 2.0))
    return jnp.sum(cont, axis=-1) + fire


def behaviour_log_prob_per_step(rule: jax.Array, action: jax.Array, eps: float, jitter: float = 0.0) -> jax.Array:
    """log q(action) of the player whose whole action is uniform with probability eps (one draw per step).

    jitter > 0: the density log((1 - eps) N(cont; rule, jitter^2) [fire = rule] + eps U(cont) / 2).
    jitter = 0, as `behaviour_log_prob` does per dimension: log(1 - eps) (the point mass's probability) where
    the action is the rule's, else the uniform's density log(eps / 2 / width), width = 2 x 1 (angular, linear).
    """
    width = 2.0  # the continuous box's volume: [-1, 1] x [0, 1]
    a, r = action[..., :2], rule[..., :2]
    low, high = jnp.asarray(ACTION_LOW[:2], rule.dtype), jnp.asarray(ACTION_HIGH[:2], rule.dtype)
    inside = jnp.all((a >= low) & (a <= high), axis=-1)
    uniform = jnp.where(inside, eps / width * 0.5, 0.0)
    same_fire = (action[..., 2] >= 0.5) == (rule[..., 2] >= 0.5)
    if jitter <= 0.0:
        is_rule = jnp.all(a == r, axis=-1) & same_fire
        return jnp.where(is_rule, jnp.log1p(-eps), jnp.log(uniform))
    z = (a - r) / jitter
    gauss = jnp.prod(jnp.exp(-0.5 * z * z) / (jitter * jnp.sqrt(2.0 * jnp.pi)), axis=-1)
    return jnp.log((1.0 - eps) * gauss * same_fire + uniform)


def constant_log_q(rule: jax.Array, action: jax.Array, eps: float) -> jax.Array:
    """The authors' stored behaviour log-probability (a constant, not a density): 3 log(1 - eps) for the rule
    action, 3 log(eps / 2) for a uniform one (eps = 0.2: q = 0.512 and 0.001). For the per-step player
    with no jitter, whose action is either the rule's or uniform in every dimension (told apart within 1e-6,
    so that a rule action computed by another call, possibly fused differently by XLA, still matches; a
    uniform value lands that close with probability about 1e-6)."""
    is_rule = jnp.all(jnp.abs(action[..., :2] - rule[..., :2]) <= 1e-6, axis=-1)
    return jnp.where(is_rule, 3.0 * jnp.log1p(-eps), 3.0 * jnp.log(eps / 2.0))


def demonstrator_action(
    game: GameState, arena: Arena, key: jax.Array, eps: float, tank: int = 0, jitter: float = 0.0,
    per_step: bool = False,
) -> tuple[jax.Array, jax.Array]:
    """The stochastic demonstrator: rule action of `tank` with eps noise (and jitter), and its log-prob."""
    k_mask, k_value = jax.random.split(key)
    rule = rule_action(game, arena, tank)
    mask_u = jax.random.uniform(k_mask, (3,), dtype=rule.dtype)
    value_u = jax.random.uniform(k_value, (3,), dtype=rule.dtype)
    normal = None if jitter <= 0.0 else jax.random.normal(jax.random.fold_in(key, 3), (3,), dtype=rule.dtype)
    return noisy_action(rule, mask_u, value_u, eps, jitter, normal, per_step)
