"""Reference PyFlags: a NumPy + pymunk `gymnasium.Env`, the parity oracle of the JAX simulator.

It follows `docs/pyflags.md` line by line, in float64, with plain Python control flow, so that each rule
can be read off the code. pymunk answers the geometric questions (circle/box and circle/circle contact
sets, segment queries, point queries); the JAX simulator answers them in closed form, and
`tests/test_pyflags_parity.py` holds the two to the same trajectories.

Random draws are injected (`DrawSource`), so a parity test can feed this env exactly the numbers the JAX
env drew from `fold_in(episode_key, t)`. Tank 0 is blue (the agent), tank 1 is red (the rule player run
inside `step`); flag c belongs to colour c, and `flag_carried[c]` means tank 1 - c carries it.
"""

from __future__ import annotations

import math
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np
import pymunk

from envs.pyflags.config import (
    ACTION_BOUNDS,
    BULLET_SPEED,
    ENGAGE_RANGE,
    FIRE_RANGE,
    FLAG_SIZE,
    MUZZLE_OFFSET,
    SLOW_RANGE,
    SPEED,
    STACK,
    TANK_RADIUS,
    TURN_RATE,
    GameMap,
    PyFlagsConfig,
    load_map,
)

OBS_SCALE = 800.0  # docs/pyflags.md: positions in the observation are divided by 800
WALL_THICKNESS = 1000.0  # the wall boxes reach this far past the arena on every side
EVENTS = ("fired", "hit", "respawned", "picked_up", "dropped", "captured")
STATE_FIELDS = (
    "pos", "heading", "alive", "respawn_timer", "reload", "ghost", "velocity", "flag_pos", "flag_carried",
    "bullet_pos", "bullet_vel", "bullet_active", "next_slot", "t", "frames",
)  # fmt: skip


# --- random draws ------------------------------------------------------------------------------
@runtime_checkable
class DrawSource(Protocol):
    """Where an episode's random numbers come from (the JAX env's draws, in parity tests)."""

    def reset_headings(self) -> np.ndarray:
        """(2,) spawn headings in [-pi, pi)."""
        ...

    def step_draws(self, t: int) -> tuple[np.ndarray, np.ndarray]:
        """Step t's respawn_delay (2,) ints in [respawn_min, respawn_max] and respawn_heading (2,)."""
        ...


class NumpyDrawSource:
    """The default source: draws from a NumPy generator, in call order."""

    def __init__(self, rng: np.random.Generator, config: PyFlagsConfig):
        self.rng = rng
        self.config = config

    def reset_headings(self) -> np.ndarray:
        return self.rng.uniform(-math.pi, math.pi, size=2)

    def step_draws(self, t: int) -> tuple[np.ndarray, np.ndarray]:
        delay = self.rng.integers(self.config.respawn_min, self.config.respawn_max, size=2, endpoint=True)
        return delay, self.rng.uniform(-math.pi, math.pi, size=2)


# --- small pure helpers ------------------------------------------------------------------------
def wrap_angle(x: float) -> float:
    """wrap(x) = (x + pi) mod 2pi - pi, with the floored mod of NumPy and JAX."""
    return float(np.mod(x + math.pi, 2.0 * math.pi) - math.pi)


def unit(angle: float) -> np.ndarray:
    return np.array([math.cos(angle), math.sin(angle)])


def sanitize_action(action: Any, action_space: str = "appendix") -> tuple[float, float, bool]:
    """Raw (angular, linear, fire) -> NaN to 0, angular in [-1, 1], linear in [0, 1], fire = value >= 0.5.

    action_space "unit": the action is in [-1, 1]^3 (clipped there), linear = (a + 1) / 2, fire = a >= 0.
    """
    a = np.asarray(action, dtype=np.float64).reshape(-1)
    if a.shape != (3,):
        raise ValueError(f"a PyFlags action has 3 values (angular, linear, fire), got shape {np.shape(action)}")
    a = np.where(np.isnan(a), 0.0, a)
    if action_space == "unit":
        a = np.clip(a, -1.0, 1.0)
        a = np.array([a[0], (a[1] + 1.0) / 2.0, float(a[2] >= 0.0)])
    return float(np.clip(a[0], -1.0, 1.0)), float(np.clip(a[1], 0.0, 1.0)), bool(a[2] >= 0.5)


# --- the rule player ---------------------------------------------------------------------------
def rule_policy(
    pos: np.ndarray,
    heading: np.ndarray,
    alive: np.ndarray,
    reload: np.ndarray,
    flag_pos: np.ndarray,
    flag_carried: np.ndarray,
    base_centres: np.ndarray,
    i: int,
) -> np.ndarray:
    """Deterministic rule action (angular, linear, fire) of tank i, from explicit state arrays."""
    if not alive[i]:
        return np.zeros(3)
    j = 1 - i
    fire = 0.0
    if flag_carried[j]:  # i carries the enemy flag home, without firing
        target = base_centres[i]
    else:
        target = flag_pos[j]
        if alive[j]:
            enemy_dist = float(np.hypot(*(pos[j] - pos[i])))
            if enemy_dist < ENGAGE_RANGE:
                target = pos[j]
            if enemy_dist < FIRE_RANGE and reload[i] == 0:
                fire = 1.0
    d = target - pos[i]
    angular = float(np.clip(wrap_angle(math.atan2(d[1], d[0]) - heading[i]) / TURN_RATE, -1.0, 1.0))
    linear = min(1.0, float(np.hypot(d[0], d[1])) / SLOW_RANGE)
    return np.array([angular, linear, fire])


def rule_action(env: "ReferencePyFlags", i: int) -> np.ndarray:
    """Deterministic rule action of tank i in the env's current state."""
    return rule_policy(
        env.pos, env.heading, env.alive, env.reload, env.flag_pos, env.flag_carried, env.game_map.base_centres, i
    )


def noisy_rule_action(
    rule: np.ndarray, mask_u: np.ndarray, value_u: np.ndarray, eps: float
) -> tuple[np.ndarray, float]:
    """The eps-noisy rule player: replace dimension k where mask_u[k] < eps by a uniform value.

    mask_u, value_u: (3,) uniforms in [0, 1). Replacements: angular 2u - 1, linear u, fire float(u >= 0.5).
    Returns the action and its behaviour log-probability (docs/pyflags.md, "Stochastic demonstrator").
    """
    rule = np.asarray(rule, dtype=np.float64)
    replace = np.asarray(mask_u) < eps
    value = np.asarray(value_u, dtype=np.float64)
    replacement = np.array([2.0 * value[0] - 1.0, value[1], float(value[2] >= 0.5)])
    action = np.where(replace, replacement, rule)
    logp = 0.0
    for k, width in ((0, 2.0), (1, 1.0)):
        logp += math.log(eps / width) if replace[k] else math.log1p(-eps)
    same_fire = (action[2] >= 0.5) == (rule[2] >= 0.5)
    logp += math.log1p(-eps / 2.0) if same_fire else math.log(eps / 2.0)
    return action, logp


# --- pymunk geometry ---------------------------------------------------------------------------
def _contact(a: pymunk.Shape, b: pymunk.Shape) -> tuple[np.ndarray, float] | None:
    """Contact normal (a -> b) and deepest signed distance (< 0: penetration) of two shapes, or None.

    This is `a.shapes_collide(b)` without its bug: pymunk 7.4 raises AssertionError when the shapes do
    not touch (a contact set of 0 points), so the chipmunk call it wraps is made here directly.
    """
    points = pymunk.cp.cpShapesCollide(a._shape, b._shape)
    if points.count == 0:
        return None
    distance = min(points.points[k].distance for k in range(points.count))
    return np.array([points.normal.x, points.normal.y]), float(distance)


class PymunkArena:
    """A pymunk space holding the map (static boxes) and the moving things (kinematic bodies).

    Nothing is simulated: bodies are placed where the game state says and the shapes are queried.
    Every placement reindexes the body, since pymunk caches a shape's transform and bounding box.
    """

    def __init__(self, game_map: GameMap):
        self.space = pymunk.Space()
        m = game_map
        w, h, t = m.width, m.height, WALL_THICKNESS
        self.obstacles = [self._box(c, 2.0 * s, static=True) for c, s in zip(m.obstacle_centres, m.obstacle_half)]
        # Thick walls that overlap at the corners: pushing a circle out of them clamps it to [25, size - 25].
        self.walls = [
            self._box((-t / 2, h / 2), (t, h + 2 * t), static=True),
            self._box((w + t / 2, h / 2), (t, h + 2 * t), static=True),
            self._box((w / 2, -t / 2), (w + 2 * t, t), static=True),
            self._box((w / 2, h + t / 2), (w + 2 * t, t), static=True),
        ]
        self.bases = [self._box(c, 2.0 * s, static=True) for c, s in zip(m.base_centres, m.base_half)]
        self.flags = [self._box(c, FLAG_SIZE, static=False) for c in m.base_centres]
        self.tanks = []
        for centre in m.base_centres:
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            body.position = tuple(centre)
            shape = pymunk.Circle(body, TANK_RADIUS)
            self.space.add(body, shape)
            self.tanks.append(shape)

    def _box(self, centre: Any, size: Any, static: bool) -> pymunk.Poly:
        body = pymunk.Body(body_type=pymunk.Body.STATIC if static else pymunk.Body.KINEMATIC)
        body.position = (float(centre[0]), float(centre[1]))
        side = (float(size), float(size)) if np.isscalar(size) else (float(size[0]), float(size[1]))
        shape = pymunk.Poly.create_box(body, side, 0.0)
        self.space.add(body, shape)
        return shape

    def place(self, shape: pymunk.Shape, xy: np.ndarray) -> None:
        shape.body.position = (float(xy[0]), float(xy[1]))
        self.space.reindex_shapes_for_body(shape.body)

    def push_apart(self, pos: np.ndarray, share: float = 0.5) -> np.ndarray:
        """Tank-tank: each tank moves `share` of the penetration away from the other along the centre line
        (coincident centres: along x)."""
        for i in range(2):
            self.place(self.tanks[i], pos[i])
        hit = _contact(self.tanks[0], self.tanks[1])
        if hit is None or hit[1] >= 0.0:
            return pos
        normal, distance = hit
        shift = share * distance * normal  # distance < 0: tank 0 moves away from tank 1
        return np.stack([pos[0] + shift, pos[1] - shift])

    def tanks_overlap(self, pos: np.ndarray) -> bool:
        for i in range(2):
            self.place(self.tanks[i], pos[i])
        hit = _contact(self.tanks[0], self.tanks[1])
        return hit is not None and hit[1] < 0.0

    def push_out_static(self, i: int, xy: np.ndarray) -> np.ndarray:
        """Tank i out of each obstacle in map order (minimum translation), then out of the walls."""
        tank = self.tanks[i]
        for box in (*self.obstacles, *self.walls):
            self.place(tank, xy)
            hit = _contact(tank, box)
            if hit is None:
                continue
            normal, distance = hit
            if normal @ normal == 0.0:
                # chipmunk's degenerate answer for a centre exactly at the box centre is normal (0, 0),
                # distance 0; the point query still names a nearest face (its gradient points out of it).
                info = box.point_query((float(xy[0]), float(xy[1])))
                xy = xy + np.array(info.gradient) * (TANK_RADIUS - info.distance)
            elif distance < 0.0:
                xy = xy + normal * distance  # normal points into the box, distance is negative
        return xy

    def bullet_hits(
        self, start: np.ndarray, end: np.ndarray, live: np.ndarray, pos: np.ndarray
    ) -> tuple[bool, list[int]]:
        """The first things segment start -> end meets: (stopped, tanks met). A start inside counts at 0.

        pymunk reports a start inside (or on) a shape as a hit at alpha 0 (cpShapeSegmentQuery point-queries
        the start first). Ties: an obstacle at the same alpha as a tank stops the bullet first; tanks
        met at the same alpha are all hit.
        """
        a, b = (float(start[0]), float(start[1])), (float(end[0]), float(end[1]))
        queries = (box.segment_query(a, b, 0.0) for box in self.obstacles)
        obstacle_alpha = min((q.alpha for q in queries if q is not None), default=math.inf)
        tank_alpha = []
        for k in range(2):
            q = None
            if live[k]:
                self.place(self.tanks[k], pos[k])
                q = self.tanks[k].segment_query(a, b, 0.0)
            tank_alpha.append(q.alpha if q is not None else math.inf)
        first_tank = min(tank_alpha)
        if min(obstacle_alpha, first_tank) > 1.0:
            return False, []
        if obstacle_alpha <= first_tank:
            return True, []
        return True, [k for k in range(2) if tank_alpha[k] == first_tank]

    def overlaps_square(self, square: pymunk.Poly, centre: np.ndarray) -> bool:
        """Circle (radius 25) at centre vs a square: closest-point distance < 25 (negative inside)."""
        return square.point_query((float(centre[0]), float(centre[1]))).distance < TANK_RADIUS


# --- observation -------------------------------------------------------------------------------
def observation_frame(env: "ReferencePyFlags") -> np.ndarray:
    """One frame of blue's view (layout: docs/pyflags.md, "Observation"), float64."""
    p, h = env.pos[0], env.heading[0]
    c, s = math.cos(h), math.sin(h)

    def rel(q: np.ndarray) -> np.ndarray:
        d = (np.asarray(q) - p) / OBS_SCALE
        return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1).reshape(-1)

    red_alive = bool(env.alive[1])
    dh = env.heading[1] - h
    red = np.concatenate([rel(env.pos[1]), [math.cos(dh), math.sin(dh)]]) if red_alive else np.zeros(4)
    cfg = env.config
    return np.concatenate(
        [
            rel(env.game_map.obstacle_centres),
            rel(env.game_map.base_centres),
            rel(env.flag_pos[0]), [float(env.flag_carried[0])],
            rel(env.flag_pos[1]), [float(env.flag_carried[1])],
            red, [float(red_alive)],
            env.velocity[0],
            [c, s], p / OBS_SCALE, [float(env.alive[0])],
            env.reload / max(cfg.reload_steps, 1),
            env.respawn_timer / cfg.respawn_max,
        ]
    )  # fmt: skip


# --- the env -----------------------------------------------------------------------------------
class ReferencePyFlags(gym.Env):
    """PyFlags for gymnasium: blue acts, red is the rule player. Observation 4 x 34 floats, oldest first."""

    metadata = {"render_modes": []}

    def __init__(self, config: PyFlagsConfig | None = None, render_mode: str | None = None):
        if render_mode is not None:
            raise ValueError(f"render_mode={render_mode!r} is not supported: the reference env has no renderer")
        self.config = config or PyFlagsConfig()
        self.game_map = load_map(self.config.map_file)
        self.arena = PymunkArena(self.game_map)
        self.frame_size = 26 + 2 * len(self.game_map.obstacle_centres)  # 34 with the map's four obstacles
        # Every feature is bounded: relative positions by the diagonal (sqrt 2 < 2), the rest by 1.
        self.observation_space = gym.spaces.Box(-2.0, 2.0, (STACK * self.frame_size,), np.float32)
        low, high = ACTION_BOUNDS[self.config.action_space]
        self.action_space = gym.spaces.Box(np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32)
        self.draws: DrawSource | None = None
        self._set_initial_state(np.zeros(2))

    # --- gymnasium API ------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        options = options or {}
        draws = options.get("draws")
        if draws is None:
            draws = NumpyDrawSource(self.np_random, self.config)
        elif not isinstance(draws, DrawSource):
            raise TypeError(f"options['draws'] must implement DrawSource (reset_headings, step_draws), got {draws!r}")
        self.draws = draws
        self._set_initial_state(np.asarray(draws.reset_headings(), dtype=np.float64))
        return self.observation(), self._no_events()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self.draws is None:
            raise RuntimeError("call reset() before step()")
        delay, respawn_heading = self.draws.step_draws(self.t)
        actions = [sanitize_action(action, self.config.action_space), sanitize_action(self.opponent_action())]
        events = self._no_events()
        was_dead = ~self.alive

        fire = self._move(actions)  # 1
        self._tank_tank()  # 2
        self._push_out_static()  # 3
        self._separate_pinned()  # 3b
        self._fire(fire, events)  # 4
        hit = self._bullets()  # 5
        self._death_and_respawn(hit, was_dead, delay, respawn_heading, events)  # 6
        self._flags(events)  # 7
        reward = self._capture(events)  # 8
        self.t += 1  # 9

        self.frames = np.concatenate([self.frames[1:], observation_frame(self)[None]])
        return self.observation(), reward, False, self.t >= self.config.horizon, events

    def observation(self) -> np.ndarray:
        return self.frames.reshape(-1).astype(np.float32)

    # --- players ------------------------------------------------------------------------------
    def opponent_action(self) -> np.ndarray:
        """Red's action on the state before the step: the rule player, noisy when opponent_noise > 0."""
        rule = rule_action(self, 1)
        eps = float(self.config.opponent_noise)
        if eps > 0.0:
            mask_u, value_u = self.np_random.random(3), self.np_random.random(3)
            rule, _ = noisy_rule_action(rule, mask_u, value_u, eps)
        return rule

    # --- state --------------------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """A copy of the public state (STATE_FIELDS)."""
        return {k: np.copy(getattr(self, k)) if k != "t" else self.t for k in STATE_FIELDS}

    def set_state(self, state: dict[str, Any]) -> None:
        """Overwrite any of the public state fields (e.g. with a JAX state converted to NumPy)."""
        for k, v in state.items():
            if k not in STATE_FIELDS:
                raise KeyError(f"{k!r} is not a state field; fields: {STATE_FIELDS}")
            old = getattr(self, k)
            setattr(self, k, int(v) if k == "t" else np.array(v, dtype=old.dtype).reshape(old.shape))

    def _set_initial_state(self, headings: np.ndarray) -> None:
        s = self.config.bullet_slots
        bases = self.game_map.base_centres
        self.pos = bases.copy()
        self.heading = headings.astype(np.float64).reshape(2)
        self.alive = np.ones(2, bool)
        self.respawn_timer = np.zeros(2, np.int64)
        self.reload = np.zeros(2, np.int64)
        self.ghost = np.zeros(2, bool)
        self.velocity = np.zeros((2, 2))
        self.flag_pos = bases.copy()
        self.flag_carried = np.zeros(2, bool)
        self.bullet_pos = np.zeros((2, s, 2))
        self.bullet_vel = np.zeros((2, s, 2))
        self.bullet_active = np.zeros((2, s), bool)
        self.next_slot = np.zeros(2, np.int64)
        self.t = 0
        self.frames = np.zeros((STACK, self.frame_size))
        self.frames[-1] = observation_frame(self)

    @staticmethod
    def _no_events() -> dict[str, np.ndarray]:
        return {k: np.zeros(2, bool) for k in EVENTS}

    # --- the step, in the order of docs/pyflags.md --------------------------------------------
    def _move(self, actions: list[tuple[float, float, bool]]) -> list[bool]:
        fire = []
        for i, (angular, linear, shoot) in enumerate(actions):
            if not self.alive[i]:
                angular, linear, shoot = 0.0, 0.0, False
            else:
                self.heading[i] = wrap_angle(self.heading[i] + TURN_RATE * angular)
                self.pos[i] = self.pos[i] + SPEED * linear * unit(self.heading[i])
            self.velocity[i] = (angular, linear)
            fire.append(shoot)
        return fire

    def _tank_tank(self) -> None:
        if self.alive.all() and not self.ghost.any():
            self.pos = self.arena.push_apart(self.pos)
        overlap = self.arena.tanks_overlap(self.pos)
        for i in range(2):
            self.ghost[i] = bool(self.ghost[i] and self.alive[1 - i] and overlap)

    def _push_out_static(self) -> None:
        for i in range(2):
            if self.alive[i]:
                self.pos[i] = self.arena.push_out_static(i, self.pos[i])

    def _separate_pinned(self) -> None:
        """Tanks still overlapping after the push-out (one is pinned) each move the whole remaining
        penetration apart and are pushed out again: the pinned one comes back, the free one makes room."""
        if not (self.alive.all() and not self.ghost.any()) or not self.arena.tanks_overlap(self.pos):
            return
        pos = self.arena.push_apart(self.pos, share=1.0)
        self.pos = np.stack([self.arena.push_out_static(i, pos[i]) for i in range(2)])

    def _fire(self, fire: list[bool], events: dict[str, np.ndarray]) -> None:
        for i in range(2):
            if self.alive[i] and fire[i] and self.reload[i] == 0:
                slot = self.next_slot[i]
                direction = unit(self.heading[i])
                self.bullet_pos[i, slot] = self.pos[i] + MUZZLE_OFFSET * direction
                self.bullet_vel[i, slot] = BULLET_SPEED * direction
                self.bullet_active[i, slot] = True
                self.next_slot[i] = (slot + 1) % self.config.bullet_slots
                self.reload[i] = self.config.reload_steps
                events["fired"][i] = True
            else:
                self.reload[i] = max(self.reload[i] - 1, 0)

    def _bullets(self) -> np.ndarray:
        hit = np.zeros(2, bool)
        size = np.array([self.game_map.width, self.game_map.height])
        for i, s in zip(*np.nonzero(self.bullet_active)):
            start = self.bullet_pos[i, s]
            end = start + self.bullet_vel[i, s]
            stopped, tanks = self.arena.bullet_hits(start, end, self.alive, self.pos)
            hit[tanks] = True
            if stopped:
                self.bullet_active[i, s] = False  # removed where it was: it does not move
                continue
            self.bullet_pos[i, s] = end
            if np.any((end < 0.0) | (end > size)):
                self.bullet_active[i, s] = False
        return hit

    def _death_and_respawn(
        self, hit: np.ndarray, was_dead: np.ndarray, delay: np.ndarray, heading: np.ndarray, events: dict
    ) -> None:
        for i in range(2):
            if self.alive[i] and hit[i]:
                self.alive[i] = False
                self.respawn_timer[i] = int(delay[i])
                self.ghost[i] = False
                events["hit"][i] = True
                if self.flag_carried[1 - i]:
                    self.flag_carried[1 - i] = False
                    self.flag_pos[1 - i] = self.pos[i]
                    events["dropped"][i] = True
            elif was_dead[i]:
                self.respawn_timer[i] -= 1
                if self.respawn_timer[i] <= 0:
                    self.respawn_timer[i] = 0
                    self.alive[i] = True
                    self.pos[i] = self.game_map.base_centres[i]
                    self.heading[i] = float(heading[i])
                    events["respawned"][i] = True
        for i in np.nonzero(events["respawned"])[0]:  # a ghost only if it lands on the other, live, tank
            self.ghost[i] = bool(self.alive[1 - i] and self.arena.tanks_overlap(self.pos))

    def _flags(self, events: dict[str, np.ndarray]) -> None:
        for c in range(2):
            if self.flag_carried[c]:
                self.flag_pos[c] = self.pos[1 - c]
        for i in range(2):
            enemy_flag = 1 - i
            if not self.alive[i] or self.flag_carried[enemy_flag]:
                continue
            square = self.arena.flags[enemy_flag]
            self.arena.place(square, self.flag_pos[enemy_flag])
            if self.arena.overlaps_square(square, self.pos[i]):
                self.flag_carried[enemy_flag] = True
                self.flag_pos[enemy_flag] = self.pos[i]
                events["picked_up"][i] = True

    def _capture(self, events: dict[str, np.ndarray]) -> float:
        reward = 0.0
        for i in range(2):
            enemy_flag = 1 - i
            home = self.arena.overlaps_square(self.arena.bases[i], self.pos[i])
            if self.alive[i] and self.flag_carried[enemy_flag] and home:
                reward += 1.0 if i == 0 else -1.0
                self.flag_carried[enemy_flag] = False
                self.flag_pos[enemy_flag] = self.game_map.base_centres[enemy_flag]
                events["captured"][i] = True
        return reward
