"""Rule-based Fetch demonstrators (jittable functions of the flat observation) and their noisy variants.

Pick-and-place (../shared/spec/fetch.md): farther than 3 cm from the object, move toward a point 3 cm
above it with the gripper open; else, while the fingers are apart (mean finger
opening >= 0.03; each is 0.05 open and 0.024 closed on the 5 cm cube), move onto it and
close; else carry it by 6 x (goal - object) with the gripper closed. Gain 6 everywhere.

Slide: memoryless, so that it is a pure function of one observation. With u the unit vector from the
goal through the puck (xy) and `behind` = puck + 0.2 u: unless the grip is lined up behind the puck,
go to `behind` at table height + 3 cm (gain 10, 20 in z); lined up (within 8 cm of `behind`, or on the
line behind the puck), move onto the puck pressing down (gain 10); within 6 cm of the puck and lined up,
push through toward the goal with gain 2.

The stochastic variant is the PyFlags rule player's: each action dimension is replaced by U(-1, 1) with
probability eps, and with `jitter` > 0 the kept values get N(0, jitter^2) noise, so that the behaviour
policy has the density (1 - eps) N(rule, jitter^2) + eps / 2 per dimension.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

ACTION_LOW, ACTION_HIGH = -1.0, 1.0
GAIN = 6.0
APPROACH = 0.03


def _parts(obs: jax.Array):
    o = obs[..., 6:31]
    return o[..., 0:3], o[..., 3:6], obs[..., 3:6], o[..., 9:11]


def pick_and_place_rule(obs: jax.Array) -> jax.Array:
    """(..., 31) flat observation -> (..., 4) action in [-1, 1]."""
    grip, obj, goal, fingers = _parts(obs)
    above = obj.at[..., 2].add(APPROACH)
    far = jnp.linalg.norm(grip - obj, axis=-1, keepdims=True) > APPROACH
    apart = jnp.mean(fingers, -1, keepdims=True) >= 0.03  # per finger: 0.05 open, 0.024 on the cube
    move = jnp.where(far, GAIN * (above - grip), jnp.where(apart, GAIN * (obj - grip), GAIN * (goal - obj)))
    gripper = jnp.where(far, 1.0, -1.0)
    return jnp.clip(jnp.concatenate([move, gripper], -1), ACTION_LOW, ACTION_HIGH)


SLIDE_BEHIND = 0.2
SLIDE_LINED_UP = 0.08
SLIDE_CONTACT = 0.06
SLIDE_HOVER = 0.03
SLIDE_PRESS = -0.01


def slide_rule(obs: jax.Array) -> jax.Array:
    """(..., 31) flat observation -> (..., 4) action in [-1, 1] (the gripper is blocked in Slide)."""
    grip, puck, goal, _ = _parts(obs)
    away = (puck - goal)[..., :2]
    u = away / jnp.maximum(jnp.linalg.norm(away, axis=-1, keepdims=True), 1e-6)
    behind_xy = puck[..., :2] + SLIDE_BEHIND * u
    rel = grip[..., :2] - puck[..., :2]
    along = jnp.sum(rel * u, -1, keepdims=True)           # > 0: on the far side from the goal
    lateral = jnp.linalg.norm(rel - along * u, axis=-1, keepdims=True)
    near_behind = jnp.linalg.norm(grip[..., :2] - behind_xy, axis=-1, keepdims=True) < SLIDE_LINED_UP
    lined_up = near_behind | ((along > 0.0) & (lateral < 0.02))
    contact = lined_up & (jnp.linalg.norm(rel, axis=-1, keepdims=True) < SLIDE_CONTACT)

    hover_z = puck[..., 2:3] + SLIDE_HOVER
    go_behind = jnp.concatenate([10.0 * (behind_xy - grip[..., :2]), 20.0 * (hover_z - grip[..., 2:3])], -1)
    press_z = puck[..., 2:3] + SLIDE_PRESS
    onto = jnp.concatenate([10.0 * (puck[..., :2] - grip[..., :2]), 10.0 * (press_z - grip[..., 2:3])], -1)
    push = jnp.concatenate([2.0 * (goal[..., :2] - grip[..., :2]), 10.0 * (press_z - grip[..., 2:3])], -1)
    move = jnp.where(contact, push, jnp.where(lined_up, onto, go_behind))
    return jnp.clip(jnp.concatenate([move, jnp.zeros_like(move[..., :1])], -1), ACTION_LOW, ACTION_HIGH)


RULES = {"pick-and-place": pick_and_place_rule, "slide": slide_rule}


def noisy_action(rule: jax.Array, key: jax.Array, eps: float, jitter: float = 0.0, per_step: bool = False
                 ) -> tuple[jax.Array, jax.Array]:
    """The eps-noisy (and jittered) version of `rule` (4,) and its log-probability. `per_step`: one draw
    replaces the whole action (all four dims uniform) with probability eps, as PyFlags' per-step player."""
    k_mask, k_value, k_normal = jax.random.split(key, 3)
    replace = jax.random.uniform(k_mask, rule.shape) < eps
    if per_step:
        replace = jnp.broadcast_to(replace[..., :1], rule.shape)
    uniform = jax.random.uniform(k_value, rule.shape, rule.dtype, ACTION_LOW, ACTION_HIGH)
    kept = rule + jitter * jax.random.normal(k_normal, rule.shape, rule.dtype) if jitter > 0.0 else rule
    action = jnp.where(replace, uniform, kept)
    if per_step:
        return action, behaviour_log_prob_per_step(rule, action, eps, jitter)
    return action, behaviour_log_prob(rule, action, eps, jitter)


def behaviour_log_prob_per_step(rule: jax.Array, action: jax.Array, eps: float, jitter: float = 0.0) -> jax.Array:
    """log q(action | rule) of the per-step player: (1 - eps) at the rule (a point mass; with jitter > 0 the
    density prod_d N(action_d; rule_d, jitter^2)) plus eps times the uniform density (1/2)^4 inside [-1, 1]^4."""
    width = ACTION_HIGH - ACTION_LOW
    n = rule.shape[-1]
    log_uniform = jnp.log(eps) - n * jnp.log(width)
    if jitter <= 0.0:
        return jnp.where(jnp.all(action == rule, -1), jnp.log1p(-eps), log_uniform)
    z = (action - rule) / jitter
    log_gauss = jnp.log1p(-eps) + jnp.sum(-0.5 * z * z - jnp.log(jitter * jnp.sqrt(2.0 * jnp.pi)), -1)
    inside = jnp.all((action >= ACTION_LOW) & (action <= ACTION_HIGH), -1)
    return jnp.logaddexp(log_gauss, jnp.where(inside, log_uniform, -jnp.inf))


def behaviour_log_prob(rule: jax.Array, action: jax.Array, eps: float, jitter: float = 0.0) -> jax.Array:
    """log q(action | rule) summed over the 4 dims.

    jitter = 0: log(1 - eps) where the rule value was kept (a point mass), log(eps / 2) elsewhere.
    jitter > 0: log((1 - eps) N(action; rule, jitter^2) + eps / 2 [action in [-1, 1]]).
    """
    width = ACTION_HIGH - ACTION_LOW
    if jitter <= 0.0:
        per_dim = jnp.where(action == rule, jnp.log1p(-eps), jnp.log(eps / width))
    else:
        z = (action - rule) / jitter
        gauss = (1.0 - eps) * jnp.exp(-0.5 * z * z) / (jitter * jnp.sqrt(2.0 * jnp.pi))
        inside = (action >= ACTION_LOW) & (action <= ACTION_HIGH)
        per_dim = jnp.log(gauss + jnp.where(inside, eps / width, 0.0))
    return jnp.sum(per_dim, -1)


def demonstrator_action(task: str, obs: jax.Array, key: jax.Array, eps: float, jitter: float = 0.0,
                        per_step: bool = False) -> tuple[jax.Array, jax.Array]:
    """The stochastic demonstrator of `task` on one flat observation: (action (4,), log-prob ())."""
    return noisy_action(RULES[task](obs), key, eps, jitter, per_step)
