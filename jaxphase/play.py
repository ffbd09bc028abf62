"""`jaxphase play`: one PyFlags match (blue rule player or random vs the red rule player), optional video."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from envs.pyflags import PyFlags, PyFlagsConfig
from envs.pyflags.render import save_rollout_video


@dataclasses.dataclass
class MatchResult:
    steps: int
    score: float
    blue_captures: int
    red_captures: int
    blue_deaths: int
    red_deaths: int
    seconds: float
    video: Path | None

    def summary(self) -> str:
        lines = [
            f"PyFlags match, {self.steps} steps in {self.seconds:.1f} s: score {self.score:+.0f} "
            f"(blue captures {self.blue_captures}, red captures {self.red_captures}; "
            f"deaths blue {self.blue_deaths}, red {self.red_deaths})"
        ]
        if self.video is not None:
            lines.append(f"video: {self.video}")
        return "\n".join(lines)


def play(blue: str = "rules", steps: int = 2000, seed: int = 0, eps: float = 0.0,
         video: str | None = None, frame_skip: int = 4) -> MatchResult:
    """Play one episode of `steps` steps under jit; returns the score and, if asked, writes a video."""
    env = PyFlags(PyFlagsConfig(horizon=steps))

    def episode(key):
        state = env.reset(key)

        def body(state, k):
            if blue == "rules":
                action, _ = env.demonstrator(state, k, eps)
            else:
                action = jax.random.uniform(k, (3,), minval=jnp.array([-1.0, 0.0, 0.0]), maxval=1.0)
            state = env.step(state, action)
            return state, (state.reward, state.pipeline_state)

        keys = jax.random.split(jax.random.fold_in(key, 1), steps)
        return jax.lax.scan(body, state, keys)[1]

    start = time.perf_counter()
    rewards, games = jax.jit(episode)(jax.random.PRNGKey(seed))
    rewards = np.asarray(rewards)
    captured = np.asarray(games.events.captured)
    hit = np.asarray(games.events.hit)
    out = None
    if video is not None:
        out = save_rollout_video(games, env.arena(), video, frame_skip=frame_skip)
    return MatchResult(
        steps=steps, score=float(rewards.sum()), blue_captures=int(captured[:, 0].sum()),
        red_captures=int(captured[:, 1].sum()), blue_deaths=int(hit[:, 0].sum()), red_deaths=int(hit[:, 1].sum()),
        seconds=time.perf_counter() - start, video=out,
    )
