"""PyFlags configuration and map loading (no JAX here: the reference env uses it too)."""

from __future__ import annotations

import dataclasses
import json
import math
from importlib import resources
from pathlib import Path

import numpy as np

TANK_RADIUS = 25.0
FLAG_SIZE = 25.0
TURN_RATE = math.radians(7.0)  # radians per unit of angular action
SPEED = 4.0  # px per step per unit of linear action
BULLET_SPEED = 10.0
MUZZLE_OFFSET = 25.0 + 3.0 + 4.0
ENGAGE_RANGE = 600.0  # the rule player chases the enemy tank inside this distance
FIRE_RANGE = 300.0  # and fires inside this one
SLOW_RANGE = 25.0  # and slows down in proportion to distance inside this one
FRAME_SIZE = 34
STACK = 4

DEFAULT_MAP = "default"

# Action conventions, as (low, high) of (angular, linear, fire). "appendix": the game's own (fire when
# >= 0.5); "unit": Brax's [-1, 1]^3, mapped to the game's by linear = (a + 1) / 2 and fire when a >= 0.
ACTION_BOUNDS = {
    "appendix": ((-1.0, 0.0, 0.0), (1.0, 1.0, 1.0)),
    "unit": ((-1.0, -1.0, -1.0), (1.0, 1.0, 1.0)),
}


@dataclasses.dataclass(frozen=True)
class PyFlagsConfig:
    """Game settings; defaults are the spec's (see docs/pyflags.md)."""

    horizon: int = 20480
    reload_steps: int = 100
    respawn_min: int = 100
    respawn_max: int = 200
    bullet_slots: int = 16
    opponent_noise: float = 0.0
    map_file: str = DEFAULT_MAP
    action_space: str = "appendix"

    def __post_init__(self) -> None:
        def need(ok: bool, field: str, allowed: str) -> None:
            if not ok:
                raise ValueError(
                    f"PyFlagsConfig.{field}={getattr(self, field)!r} is invalid: allowed {allowed}"
                )

        need(isinstance(self.horizon, int) and self.horizon >= 1, "horizon", "an integer >= 1")
        need(isinstance(self.reload_steps, int) and self.reload_steps >= 0, "reload_steps", "an integer >= 0")
        need(isinstance(self.respawn_min, int) and self.respawn_min >= 1, "respawn_min", "an integer >= 1")
        need(
            isinstance(self.respawn_max, int) and self.respawn_max >= self.respawn_min,
            "respawn_max",
            f"an integer >= respawn_min ({self.respawn_min})",
        )
        need(isinstance(self.bullet_slots, int) and self.bullet_slots >= 1, "bullet_slots", "an integer >= 1")
        need(0.0 <= float(self.opponent_noise) <= 1.0, "opponent_noise", "a number in [0, 1]")
        need(
            isinstance(self.action_space, str) and self.action_space in ACTION_BOUNDS,
            "action_space",
            " or ".join(repr(k) for k in ACTION_BOUNDS),
        )

    def simulated_slots(self, width: float, height: float) -> int:
        """Bullet slots the simulator needs: never more than can be in flight at once.

        A bullet fired at step t is out of the arena after at most floor(diagonal / speed) + 1 moves, so
        it holds its slot through the firing phases of steps t .. t + life - 1 with
        life = floor(diagonal / speed) + 2; a tank fires at most once per reload_steps + 1 steps, so at
        most ceil(life / (reload_steps + 1)) of its slots are busy at once. While that bound is below
        `bullet_slots` the ring buffer never overwrites a live bullet and a smaller ring plays the same
        game (same bullets, same order): it only saves work (2 slots instead of 16 by default).
        """
        life = math.floor(math.hypot(width, height) / BULLET_SPEED) + 2
        return min(self.bullet_slots, math.ceil(life / (self.reload_steps + 1)))


@dataclasses.dataclass(frozen=True)
class GameMap:
    """The parts of a map file the game uses, as float64 NumPy arrays."""

    width: float
    height: float
    obstacle_centres: np.ndarray  # (n, 2)
    obstacle_half: np.ndarray  # (n,)
    base_centres: np.ndarray  # (2, 2): blue, red
    base_half: np.ndarray  # (2,)


def load_map(map_file: str = DEFAULT_MAP) -> GameMap:
    """Read a map in the original PyFlags schema (only the first two players' bases are used)."""
    if map_file == DEFAULT_MAP:
        text = resources.files("envs.pyflags").joinpath("data/blocks.json").read_text()
    else:
        path = Path(map_file)
        if not path.is_file():
            raise ValueError(f"map_file={map_file!r} is not a file: give a JSON map path or {DEFAULT_MAP!r}")
        text = path.read_text()
    try:
        raw = json.loads(text)
        obstacles = raw["obstacles"]
        players = raw["players"][:2]
        if len(players) != 2:
            raise KeyError("players (need two)")
        return GameMap(
            width=float(raw["width"]),
            height=float(raw["height"]),
            obstacle_centres=np.array([[o["x"], o["y"]] for o in obstacles], dtype=np.float64).reshape(-1, 2),
            obstacle_half=np.array([o["size"] / 2.0 for o in obstacles], dtype=np.float64),
            base_centres=np.array([[p["base"]["x"], p["base"]["y"]] for p in players], dtype=np.float64),
            base_half=np.array([p["base"]["size"] / 2.0 for p in players], dtype=np.float64),
        )
    except (KeyError, TypeError, json.JSONDecodeError) as err:
        raise ValueError(f"map_file={map_file!r} does not follow the PyFlags map schema: missing {err}") from err
