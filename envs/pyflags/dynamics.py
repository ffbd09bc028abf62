"""One PyFlags time step as a pure function: actions -> moves -> collisions -> bullets -> deaths -> flags.

The order of operations is fixed by docs/pyflags.md, which the reference env follows too.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from envs.pyflags import geometry
from envs.pyflags.config import (
    BULLET_SPEED,
    MUZZLE_OFFSET,
    SPEED,
    TANK_RADIUS,
    FLAG_SIZE,
    TURN_RATE,
    GameMap,
    PyFlagsConfig,
)
from envs.pyflags.state import Events, GameState


@struct.dataclass
class Arena:
    """The static map as jnp arrays (built at trace time so the dtype follows jax_enable_x64)."""

    obstacle_centres: jax.Array  # (n, 2)
    obstacle_lo: jax.Array  # (n, 2)
    obstacle_hi: jax.Array  # (n, 2)
    base_centres: jax.Array  # (2, 2)
    base_lo: jax.Array  # (2, 2)
    base_hi: jax.Array  # (2, 2)
    size: jax.Array  # (2,) width, height
    # Obstacle bounds as Python floats ((lo_x, lo_y), (hi_x, hi_y)): compile-time constants for bullets.
    boxes: tuple = struct.field(pytree_node=False, default=())
    boxes_size: tuple = struct.field(pytree_node=False, default=(800.0, 800.0))


def make_arena(game_map: GameMap) -> Arena:
    f = jnp.zeros(()).dtype
    oc = jnp.asarray(game_map.obstacle_centres, f)
    oh = jnp.asarray(game_map.obstacle_half, f)[:, None]
    bc = jnp.asarray(game_map.base_centres, f)
    bh = jnp.asarray(game_map.base_half, f)[:, None]
    lo = game_map.obstacle_centres - game_map.obstacle_half[:, None]
    hi = game_map.obstacle_centres + game_map.obstacle_half[:, None]
    boxes = tuple(((float(a[0]), float(a[1])), (float(b[0]), float(b[1]))) for a, b in zip(lo, hi))
    size = jnp.asarray([game_map.width, game_map.height], f)
    return Arena(oc, oc - oh, oc + oh, bc, bc - bh, bc + bh, size, boxes, (game_map.width, game_map.height))


@struct.dataclass
class StepDraws:
    """The random numbers one step may use (drawn every step, used on deaths and respawns)."""

    respawn_delay: jax.Array  # (2,) int32 in [respawn_min, respawn_max]
    respawn_heading: jax.Array  # (2,) in [-pi, pi)


def bullet_slots(arena: Arena, cfg: PyFlagsConfig) -> int:
    """Slots the simulator allocates per tank (config.simulated_slots: same game, less work)."""
    return cfg.simulated_slots(float(arena.boxes_size[0]), float(arena.boxes_size[1]))


def wrap_angle(x: jax.Array) -> jax.Array:
    return jnp.mod(x + jnp.pi, 2.0 * jnp.pi) - jnp.pi


def reset_headings(key: jax.Array) -> jax.Array:
    """Spawn headings of both tanks at reset."""
    return jax.random.uniform(key, (2,), minval=-jnp.pi, maxval=jnp.pi)


def step_draws(episode_key: jax.Array, t: jax.Array, cfg: PyFlagsConfig) -> StepDraws:
    """Draws for step t of an episode: a pure function of (episode key, t), so it can be replayed.

    One block of four random words a step: two give the respawn delays (by modulo; the bias is below
    1e-7 for ranges of a few hundred), two the respawn headings (24-bit uniform in [-pi, pi)).
    """
    bits = jax.random.bits(jax.random.fold_in(episode_key, t), (4,), jnp.uint32)
    span = cfg.respawn_max - cfg.respawn_min + 1
    delay = (cfg.respawn_min + (bits[:2] % jnp.uint32(span))).astype(jnp.int32)
    f = jnp.zeros(()).dtype
    unit = (bits[2:] >> 8).astype(f) * (1.0 / (1 << 24))
    return StepDraws(delay, (2.0 * unit - 1.0) * jnp.pi)


def sanitize_actions(actions: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """(..., 3) raw actions -> angular in [-1, 1], linear in [0, 1], fire bool. NaN counts as 0."""
    a = jnp.where(jnp.isnan(actions), 0.0, actions)
    return jnp.clip(a[..., 0], -1.0, 1.0), jnp.clip(a[..., 1], 0.0, 1.0), a[..., 2] >= 0.5


def unit_to_appendix(action: jax.Array) -> jax.Array:
    """(..., 3) action in Brax's [-1, 1]^3 -> the game's (angular, linear, fire) convention.

    NaN counts as 0 and values are clipped to [-1, 1] first; then linear = (a + 1) / 2, fire = 1 where a >= 0.
    """
    a = jnp.clip(jnp.where(jnp.isnan(action), 0.0, action), -1.0, 1.0)
    linear = (a[..., 1] + 1.0) * 0.5
    fire = jnp.where(a[..., 2] >= 0.0, 1.0, 0.0).astype(a.dtype)
    return jnp.stack([a[..., 0], linear, fire], axis=-1)


def appendix_to_unit(action: jax.Array) -> jax.Array:
    """(..., 3) action in the game's convention -> Brax's [-1, 1]^3 (the inverse of `unit_to_appendix` on
    its image): angular as is, linear 2 l - 1, fire +1 where fire >= 0.5 else -1."""
    a = jnp.where(jnp.isnan(action), 0.0, action)
    fire = jnp.where(a[..., 2] >= 0.5, 1.0, -1.0).astype(a.dtype)
    return jnp.stack([jnp.clip(a[..., 0], -1.0, 1.0), 2.0 * jnp.clip(a[..., 1], 0.0, 1.0) - 1.0, fire], axis=-1)


def initial_game(key: jax.Array, arena: Arena, cfg: PyFlagsConfig, frame_size: int, stack: int) -> GameState:
    """Both tanks at their base centres with random headings; flags at home; no bullets."""
    episode_key, heading_key = jax.random.split(key)
    f = arena.size.dtype
    s = bullet_slots(arena, cfg)
    return GameState(
        pos=arena.base_centres,
        heading=reset_headings(heading_key).astype(f),
        alive=jnp.ones((2,), bool),
        respawn_timer=jnp.zeros((2,), jnp.int32),
        reload=jnp.zeros((2,), jnp.int32),
        ghost=jnp.zeros((2,), bool),
        velocity=jnp.zeros((2, 2), f),
        flag_pos=arena.base_centres,
        flag_carried=jnp.zeros((2,), bool),
        bullet_pos=jnp.zeros((2, s, 2), f),
        bullet_vel=jnp.zeros((2, s, 2), f),
        bullet_active=jnp.zeros((2, s), bool),
        next_slot=jnp.zeros((2,), jnp.int32),
        t=jnp.zeros((), jnp.int32),
        key=episode_key,
        frames=jnp.zeros((stack, frame_size), f),
        events=Events.none(),
    )


def _move(game: GameState, angular: jax.Array, linear: jax.Array) -> GameState:
    alive = game.alive
    angular = jnp.where(alive, angular, 0.0)
    linear = jnp.where(alive, linear, 0.0)
    heading = jnp.where(alive, wrap_angle(game.heading + TURN_RATE * angular), game.heading)
    direction = jnp.stack([jnp.cos(heading), jnp.sin(heading)], axis=-1)
    pos = game.pos + (SPEED * linear)[:, None] * direction
    return game.replace(pos=pos, heading=heading, velocity=jnp.stack([angular, linear], axis=-1))


def _overlap(pos: jax.Array) -> jax.Array:
    """True where the two tanks' circles overlap (centres closer than two radii)."""
    d = pos[1] - pos[0]
    return jnp.sum(d * d) < (2.0 * TANK_RADIUS) ** 2


def _solid(game: GameState) -> jax.Array:
    """True when tank-tank contacts apply: both tanks alive and neither a ghost."""
    return game.alive[0] & game.alive[1] & ~game.ghost[0] & ~game.ghost[1]


def _contact(pos: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Unit normal from tank 0 to tank 1 (+x when the centres coincide) and the penetration depth (>= 0)."""
    delta = pos[1] - pos[0]
    dist = jnp.sqrt(jnp.sum(delta * delta))
    normal = jnp.where(dist > 0.0, delta / jnp.where(dist > 0.0, dist, 1.0), jnp.array([1.0, 0.0], delta.dtype))
    return normal, jnp.maximum(2.0 * TANK_RADIUS - dist, 0.0)


def _push_apart(pos: jax.Array, normal: jax.Array, distance: jax.Array) -> jax.Array:
    """Move each tank `distance` away from the other along `normal` (from tank 0 to tank 1)."""
    shift = distance * normal
    return pos + jnp.stack([-shift, shift])


def _tank_tank(game: GameState) -> GameState:
    normal, depth = _contact(game.pos)
    pos = _push_apart(game.pos, normal, jnp.where(_solid(game), 0.5 * depth, 0.0))
    ghost = game.ghost & game.alive[::-1] & _overlap(pos)
    return game.replace(pos=pos, ghost=ghost)


def _static_push_out(pos: jax.Array, arena: Arena) -> jax.Array:
    """Every centre out of each obstacle in map order, then clamped inside the walls."""
    for k in range(arena.obstacle_lo.shape[0]):
        pos = geometry.push_circle_out_of_box(pos, TANK_RADIUS, arena.obstacle_lo[k], arena.obstacle_hi[k])
    return jnp.clip(pos, TANK_RADIUS, arena.size - TANK_RADIUS)


def _push_out_static(game: GameState, arena: Arena) -> GameState:
    return game.replace(pos=jnp.where(game.alive[:, None], _static_push_out(game.pos, arena), game.pos))


def _separate_pinned(game: GameState, arena: Arena) -> GameState:
    """Step 3b: tanks that still overlap after the static push-out (one was pinned) are parted once more.

    Each moves the whole remaining penetration away from the other, then is pushed out again: what pins
    a tank sends it back, so the free one takes the full depth and, with one of them pinned, they end at
    contact distance or more (docs/pyflags.md, step 3b).
    """
    normal, depth = _contact(game.pos)
    parted = _static_push_out(_push_apart(game.pos, normal, depth), arena)
    return game.replace(pos=jnp.where(_solid(game) & (depth > 0.0), parted, game.pos))


def _fire(game: GameState, fire: jax.Array, cfg: PyFlagsConfig) -> tuple[GameState, jax.Array]:
    fired = game.alive & fire & (game.reload == 0)
    direction = jnp.stack([jnp.cos(game.heading), jnp.sin(game.heading)], axis=-1)
    slots = game.bullet_active.shape[-1]
    slot = (jnp.arange(slots)[None, :] == game.next_slot[:, None]) & fired[:, None]
    bullet_pos = jnp.where(slot[..., None], (game.pos + MUZZLE_OFFSET * direction)[:, None, :], game.bullet_pos)
    bullet_vel = jnp.where(slot[..., None], (BULLET_SPEED * direction)[:, None, :], game.bullet_vel)
    game = game.replace(
        bullet_pos=bullet_pos,
        bullet_vel=bullet_vel,
        bullet_active=game.bullet_active | slot,
        next_slot=jnp.where(fired, (game.next_slot + 1) % slots, game.next_slot),
        reload=jnp.where(fired, cfg.reload_steps, jnp.maximum(game.reload - 1, 0)).astype(jnp.int32),
    )
    return game, fired


def _bullets(game: GameState, arena: Arena, boxes: tuple) -> tuple[GameState, jax.Array]:
    sx, sy = game.bullet_pos[..., 0], game.bullet_pos[..., 1]  # (2, S) each
    vx, vy = game.bullet_vel[..., 0], game.bullet_vel[..., 1]
    obstacle_alpha = jnp.full(sx.shape, jnp.inf, sx.dtype)
    for lo, hi in boxes:
        obstacle_alpha = jnp.minimum(obstacle_alpha, geometry.segment_box_alpha(sx, sy, vx, vy, lo, hi))
    tank_alpha = [
        jnp.where(game.alive[k], geometry.segment_circle_alpha(sx, sy, vx, vy, game.pos[k, 0], game.pos[k, 1], TANK_RADIUS), jnp.inf)
        for k in range(2)
    ]
    active = game.bullet_active
    first_tank = jnp.minimum(tank_alpha[0], tank_alpha[1])
    # One small int8 outcome per bullet (0 flies on, 1 obstacle, 2 blue hit, 3 red hit, 4 both), materialised
    # once so that XLA does not recompute the segment tests in each consumer.
    hit_blue = tank_alpha[0] < obstacle_alpha
    hit_red = tank_alpha[1] < obstacle_alpha
    blue_first = hit_blue & (tank_alpha[0] <= first_tank)
    red_first = hit_red & (tank_alpha[1] <= first_tank)
    stopped = jnp.minimum(obstacle_alpha, first_tank) <= 1.0
    outcome = jnp.where(
        active & stopped,
        jnp.where(blue_first, jnp.where(red_first, 4, 2), jnp.where(red_first, 3, 1)),
        0,
    ).astype(jnp.int8)
    outcome = jax.lax.optimization_barrier(outcome)
    mx, my = sx + vx, sy + vy
    outside = (mx < 0.0) | (mx > arena.size[0]) | (my < 0.0) | (my > arena.size[1])
    moved = jnp.where(active[..., None], jnp.stack([mx, my], axis=-1), game.bullet_pos)
    game = game.replace(bullet_pos=moved, bullet_active=active & (outcome == 0) & ~outside)
    hit = jnp.stack([jnp.any((outcome == 2) | (outcome == 4)), jnp.any(outcome >= 3)])
    return game, hit


def _death_and_respawn(game: GameState, hit: jax.Array, draws: StepDraws, arena: Arena) -> tuple[GameState, Events]:
    was_dead = ~game.alive
    hit = hit & game.alive
    timer = jnp.where(was_dead, game.respawn_timer - 1, game.respawn_timer)
    respawned = was_dead & (timer <= 0)
    timer = jnp.where(hit, draws.respawn_delay, jnp.where(respawned, 0, timer)).astype(jnp.int32)
    carrying = game.flag_carried[::-1]  # tank i carries flag 1 - i
    dropped = hit & carrying
    flag_of_tank = dropped[::-1]  # flag c dropped by tank 1 - c
    flag_pos = jnp.where(flag_of_tank[:, None], game.pos[::-1], game.flag_pos)
    game = game.replace(
        alive=(game.alive & ~hit) | respawned,
        respawn_timer=timer,
        ghost=jnp.where(hit, False, game.ghost),
        pos=jnp.where(respawned[:, None], arena.base_centres, game.pos),
        heading=jnp.where(respawned, draws.respawn_heading.astype(game.heading.dtype), game.heading),
        velocity=jnp.where(respawned[:, None], 0.0, game.velocity),
        flag_pos=flag_pos,
        flag_carried=game.flag_carried & ~flag_of_tank,
    )
    # A respawned tank is a ghost only if it lands on the other, live, tank.
    game = game.replace(ghost=game.ghost | (respawned & game.alive[::-1] & _overlap(game.pos)))
    return game, Events(
        fired=jnp.zeros((2,), bool), hit=hit, respawned=respawned, picked_up=jnp.zeros((2,), bool),
        dropped=dropped, captured=jnp.zeros((2,), bool),
    )


def _flags(game: GameState, arena: Arena) -> tuple[GameState, jax.Array, jax.Array]:
    carrier_pos = game.pos[::-1]  # flag c's carrier is tank 1 - c
    flag_pos = jnp.where(game.flag_carried[:, None], carrier_pos, game.flag_pos)
    half = 0.5 * FLAG_SIZE
    touches = geometry.circle_overlaps_box(carrier_pos, TANK_RADIUS, flag_pos - half, flag_pos + half)
    alive_carrier = game.alive[::-1]
    pick = alive_carrier & ~game.flag_carried & touches  # indexed by flag
    flag_pos = jnp.where(pick[:, None], carrier_pos, flag_pos)
    carried = game.flag_carried | pick

    at_home = geometry.circle_overlaps_box(game.pos, TANK_RADIUS, arena.base_lo, arena.base_hi)  # by tank
    captured = game.alive & carried[::-1] & at_home  # by tank
    returned = captured[::-1]  # by flag
    flag_pos = jnp.where(returned[:, None], arena.base_centres, flag_pos)
    game = game.replace(flag_pos=flag_pos, flag_carried=carried & ~returned)
    return game, pick[::-1], captured


# step_game's parts in order, by the profile's groups (`jaxphase bench env pyflags --profile`)
STEP_PARTS = {"physics": ("move", "fire", "death_and_respawn", "flags"),
              "collisions": ("tank_tank", "push_out_static", "separate_pinned", "bullets")}


def step_game(
    game: GameState, actions: jax.Array, draws: StepDraws, arena: Arena, cfg: PyFlagsConfig,
    skip: frozenset = frozenset(),
) -> tuple[GameState, jax.Array]:
    """Advance the game one step. actions: (2, 3) raw (angular, linear, fire) of blue and red.

    Returns the new state (frames untouched) and blue's reward (+1 per blue capture, -1 per red one).
    `skip` names parts (STEP_PARTS) to leave out, for the env profile only: the game is then not PyFlags.
    """
    angular, linear, fire = sanitize_actions(actions)
    none = jnp.zeros((2,), bool)
    if "move" not in skip:
        game = _move(game, angular, linear)
    if "tank_tank" not in skip:
        game = _tank_tank(game)
    if "push_out_static" not in skip:
        game = _push_out_static(game, arena)
    if "separate_pinned" not in skip:
        game = _separate_pinned(game, arena)
    game, fired = (game, none) if "fire" in skip else _fire(game, fire, cfg)
    game, hit = (game, none) if "bullets" in skip else _bullets(game, arena, arena.boxes)
    if "death_and_respawn" in skip:
        events = Events.none()
    else:
        game, events = _death_and_respawn(game, hit, draws, arena)
    game, picked_up, captured = (game, none, none) if "flags" in skip else _flags(game, arena)
    reward = captured[0].astype(arena.size.dtype) - captured[1].astype(arena.size.dtype)
    events = events.replace(fired=fired, picked_up=picked_up, captured=captured)
    return game.replace(t=game.t + 1, events=events), reward
