"""PyFlags as a Brax `Env`: blue is the agent, red is the rule player running inside `step`."""

from __future__ import annotations

import contextlib
import io

import jax
import jax.numpy as jnp
import numpy as np

# brax imports mujoco.mjx, which prints "Failed to import warp" on stdout when the optional GPU package
# warp is absent (always, on CPU); keep that line out of our users' output.
with contextlib.redirect_stdout(io.StringIO()):
    from brax.envs.base import Env, State
    from brax.envs.wrappers import training as brax_training

from envs import brax_compat
from envs.contract import Demonstrator, EpisodeMetrics
from envs.pyflags import dynamics, observation, rules
from envs.pyflags.config import ACTION_BOUNDS, STACK, PyFlagsConfig, load_map
from envs.pyflags.state import GameState

brax_compat.install()  # Brax's own trainers call jax.device_put_replicated (gone in jax 0.10)


class PyFlags(Env):
    """Two-tank capture the flag (docs/pyflags.md). Observation 136 floats, action (angular, linear, fire).

    Like Brax's own envs the raw env never sets `done`; `info["truncation"]` turns 1 at the horizon and
    `wrap_for_training` applies the time limit with Brax's wrappers.
    """

    # the game score: blue's captures minus red's, summed over the episode (envs.contract)
    episode_metrics = EpisodeMetrics(score={"blue_captures": 1.0, "red_captures": -1.0})

    def __init__(self, config: PyFlagsConfig | None = None):
        self.config = config or PyFlagsConfig()
        self.game_map = load_map(self.config.map_file)
        self.frame_size = 26 + 2 * self.game_map.obstacle_centres.shape[0]

    # --- Brax Env API -------------------------------------------------------------------------
    @property
    def observation_size(self) -> int:
        return STACK * self.frame_size

    @property
    def action_size(self) -> int:
        return 3

    @property
    def action_low(self) -> np.ndarray:
        """(3,) float32 lower bounds of `step`'s action in `config.action_space`."""
        return np.asarray(ACTION_BOUNDS[self.config.action_space][0], np.float32)

    @property
    def action_high(self) -> np.ndarray:
        """(3,) float32 upper bounds of `step`'s action in `config.action_space`."""
        return np.asarray(ACTION_BOUNDS[self.config.action_space][1], np.float32)

    # Every observation feature is bounded: relative positions by the arena's diagonal (sqrt 2 < 2), the rest by 1.
    observation_low = -2.0
    observation_high = 2.0

    @property
    def backend(self) -> str:
        return "jax"

    @property
    def horizon(self) -> int:
        return self.config.horizon

    def arena(self) -> dynamics.Arena:
        """The map as jnp arrays (call inside the traced function)."""
        return dynamics.make_arena(self.game_map)

    def reset(self, rng: jax.Array) -> State:
        arena = self.arena()
        game = dynamics.initial_game(rng, arena, self.config, self.frame_size, STACK)
        game = game.replace(frames=observation.push_frame(game.frames, observation.frame(game, arena, self.config)))
        zero = jnp.zeros((), arena.size.dtype)
        metrics = {"blue_captures": zero, "red_captures": zero}
        return State(game, game.frames.reshape(-1), zero, zero, metrics, {"truncation": zero})

    def step(self, state: State, action: jax.Array) -> State:
        arena = self.arena()
        game: GameState = state.pipeline_state
        red = self.opponent_action(game, arena)
        actions = jnp.stack([self.game_action(action.astype(red.dtype)), red])
        draws = dynamics.step_draws(game.key, game.t, self.config)
        game, reward = dynamics.step_game(game, actions, draws, arena, self.config)
        game = game.replace(frames=observation.push_frame(game.frames, observation.frame(game, arena, self.config)))
        f = reward.dtype
        # Keep metric keys that wrappers added (Brax's trainers put their own there).
        metrics = {**state.metrics, "blue_captures": game.events.captured[0].astype(f),
                   "red_captures": game.events.captured[1].astype(f)}
        truncation = (game.t >= self.config.horizon).astype(f)
        info = {**state.info, "truncation": truncation}
        return state.replace(
            pipeline_state=game, obs=game.frames.reshape(-1), reward=reward, metrics=metrics, info=info
        )

    def render(self, state: State, size: int = 400) -> jax.Array:
        """(size, size, 3) uint8 top view of the state (jit/vmap-able)."""
        from envs.pyflags.render import render

        return render(state.pipeline_state, self.arena(), size)

    @property
    def reward_range(self) -> tuple[float, float]:
        """The per-step reward's bounds: -1 (red captures) to +1 (blue captures)."""
        return (-1.0, 1.0)

    def game_action(self, action: jax.Array) -> jax.Array:
        """Blue's action in `config.action_space` -> the game's (angular, linear, fire) convention."""
        return dynamics.unit_to_appendix(action) if self.config.action_space == "unit" else action

    # --- players ------------------------------------------------------------------------------
    def opponent_action(self, game: GameState, arena: dynamics.Arena) -> jax.Array:
        """Red's action: the rule player, with `config.opponent_noise` when it is above 0."""
        if self.config.opponent_noise > 0.0:
            key = jax.random.fold_in(jax.random.fold_in(game.key, game.t), 0x0BAD)
            action, _ = rules.demonstrator_action(game, arena, key, self.config.opponent_noise, tank=1)
            return action
        return rules.rule_action(game, arena, tank=1)

    def demonstrator(self, state: State, key: jax.Array, eps: float = 0.2, jitter: float = 0.0,
                     per_step: bool = False) -> tuple[jax.Array, jax.Array]:
        """Blue's stochastic rule-player action and its behaviour log-probability (see `rules.noisy_action`;
        `per_step`: one noise draw for the whole action, as in the authors' code)."""
        return rules.demonstrator_action(state.pipeline_state, self.arena(), key, eps, tank=0, jitter=jitter,
                                         per_step=per_step)

    def rule_action(self, state: State) -> jax.Array:
        """Blue's deterministic rule-player action."""
        return rules.rule_action(state.pipeline_state, self.arena(), tank=0)

    def rule_intent(self, state: State) -> jax.Array:
        """Blue's rule action with fire = 1 also while reloading, where the game ignores it: the same play."""
        return rules.rule_action(state.pipeline_state, self.arena(), tank=0, hold_while_reloading=False)

    LABELS = ("rule", "rule_intent")
    Q_FORMS = ("density", "constant")

    def make_demonstrator(self, noise: float = 0.2, jitter: float = 0.0, per_step: bool = False,
                          label: str = "rule", q: str = "density") -> Demonstrator:
        """Blue's rule player as an `envs.contract.Demonstrator`: `act` plays `demonstrator` with these noise
        settings; `label` is the clean `rule_action` ("rule") or `rule_intent` ("rule_intent"). `q`: "density"
        (the behaviour log-probability of the action taken) or "constant" (the authors' stored constants,
        `rules.constant_log_q`, given here in the env's action space)."""
        if label not in self.LABELS:
            raise ValueError(f"PyFlags demonstrator label={label!r}: allowed values are {list(self.LABELS)}")
        if q not in self.Q_FORMS:
            raise ValueError(f"PyFlags demonstrator q={q!r}: allowed values are {list(self.Q_FORMS)}")
        # the constants are the authors' in the policy's unit space: the env space's log q is theirs less
        # sum log(half width) of the continuous dims
        log_half_width = float(np.sum(np.log(0.5 * (self.action_high[:2] - self.action_low[:2]))))

        def act(state: State, key: jax.Array) -> tuple[jax.Array, jax.Array]:
            action, log_q = self.demonstrator(state, key, noise, jitter, per_step)
            if q == "constant":
                log_q = rules.constant_log_q(self.rule_action(state), action, noise) - log_half_width
            return action, log_q

        clean = self.rule_action if label == "rule" else self.rule_intent
        return Demonstrator(act=act, label=clean, settings={"noise": noise, "jitter": jitter, "per_step": per_step,
                                                           "label": label, "q": q})


def wrap_for_training(env: PyFlags, episode_length: int | None = None) -> Env:
    """Brax's training wrappers (vmap, time limit at the horizon, auto-reset)."""
    return brax_training.wrap(env, episode_length=episode_length or env.horizon)
