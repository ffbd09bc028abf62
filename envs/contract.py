"""What jaxphase needs of an env beyond Brax's `Env` API, and of its rule-based demonstrator.

An env says how its episodes are scored with an `EpisodeMetrics` (the `episode_metrics` attribute): which
per-step metrics in `state.metrics` add up to an episode's score, which one marks success, which of the
resulting figures is the headline, and which way is better. The training loops sum these generically, so
no trainer knows PyFlags' or Fetch's metric names.

A demonstrator is a `Demonstrator`: `act(state, key) -> (env action, log q)`, its noisy play with the
behaviour log-probability of that action (temporal phasing's importance weights need it), and optionally
`label(state) -> env action`, the clean action that imitation targets in any state (a rule you can query;
None for a demonstrator that only acts). Both are pure and jittable on one (unbatched) state; the methods
vmap them. An env with a rule builds one with `make_demonstrator(**settings)`; in Python you can also pass
one to `jaxphase.make_train(cfg, env=..., demonstrator=...)`.

This module imports nothing of jaxphase (envs/ never does).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, Mapping

import jax.numpy as jnp

HEADLINES = ("episode_score", "episode_success", "step_success")


@dataclasses.dataclass(frozen=True)
class EpisodeMetrics:
    """How an env's episodes are scored.

    score: weights of per-step metrics (keys of `state.metrics`) whose weighted sum, added up over an episode,
      is its score; None: the env's reward (the episode score is then the undiscounted return).
    success: a per-step metric in [0, 1]; an episode succeeded if it ever reached 1, and its mean over the
      steps is the per-step success (None: the env has no notion of success; both read 0).
    headline: the figure that ranks runs and sets temporal phasing's threshold: "episode_score",
      "episode_success" or "step_success".
    higher_is_better: False for a cost (the loops then compare the negated headline).
    """

    score: Mapping[str, float] | None = None
    success: str | None = None
    headline: str = "episode_score"
    higher_is_better: bool = True

    def __post_init__(self):
        if self.headline not in HEADLINES:
            raise ValueError(f"EpisodeMetrics.headline={self.headline!r}: allowed values are {list(HEADLINES)}")
        if self.headline != "episode_score" and self.success is None:
            raise ValueError(f"EpisodeMetrics.headline={self.headline!r} needs a success metric (success=...)")

    def step_score(self, reward: Any, metrics: Mapping[str, Any]) -> Any:
        """This step's contribution to the episode score."""
        if self.score is None:
            return reward
        missing = [k for k in self.score if k not in metrics]
        if missing:
            raise KeyError(f"EpisodeMetrics.score names {missing}, which are not in the env's state.metrics "
                           f"(it has {sorted(metrics)})")
        total = jnp.zeros_like(reward)
        for key, weight in self.score.items():
            total = total + weight * metrics[key]
        return total

    def step_success(self, reward: Any, metrics: Mapping[str, Any]) -> Any:
        """This step's success (0 where the env has none)."""
        if self.success is None:
            return jnp.zeros_like(reward)
        if self.success not in metrics:
            raise KeyError(f"EpisodeMetrics.success={self.success!r} is not in the env's state.metrics "
                           f"(it has {sorted(metrics)})")
        return metrics[self.success].astype(jnp.result_type(reward))


@dataclasses.dataclass(frozen=True)
class Demonstrator:
    """A rule-based demonstrator, as every method of jaxphase reads it.

    act: (env state, key) -> (env action, log q): the demonstrator's (noisy) play on one state and the log
      behaviour probability (or density) of that action, in the env's action space.
    label: (env state) -> env action: the clean action imitation targets in any state (None: act-only, the
      paper's assumption; methods that label every step then refuse it).
    settings: the noise settings `act` was built with, for the record.
    """

    act: Callable
    label: Callable | None = None
    settings: Mapping[str, Any] = dataclasses.field(default_factory=dict)


def demonstrator_of(env: Any, **settings: Any) -> Demonstrator:
    """`env.make_demonstrator(**settings)`, with a one-line error for an env that has none."""
    make = getattr(env, "make_demonstrator", None)
    if make is None:
        raise TypeError(f"{type(env).__name__} has no demonstrator: give the env a make_demonstrator(**settings) "
                        f"method returning envs.contract.Demonstrator, or pass demonstrator= to make_train")
    return make(**settings)


def episode_metrics_of(env: Any) -> EpisodeMetrics:
    """The env's `episode_metrics`, with a one-line error for an env without the contract."""
    contract = getattr(env, "episode_metrics", None)
    if not isinstance(contract, EpisodeMetrics):
        raise TypeError(f"{type(env).__name__} does not declare how its episodes are scored: give it an attribute "
                        f"episode_metrics = envs.contract.EpisodeMetrics(...) (got {contract!r})")
    return contract
