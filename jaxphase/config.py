"""Typed, frozen training configuration, loaded from YAML presets in `configs/` with `--set` overrides.

Every key is checked: unknown keys, wrong types and out-of-range values raise `ConfigError` with a message
naming the key and what is allowed. The CLI turns that into one line and exit code 2.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import sys
import typing
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import yaml

from envs.pyflags.config import PyFlagsConfig, load_map
from jaxphase import method_record

_GAME = PyFlagsConfig()  # the game's defaults are defined once, there
ENV_NAMES = ("pyflags", "pyflags-reach", "fetch-pick-and-place", "fetch-slide")
PYFLAGS_ACTION_SPACES = ("appendix", "unit")  # as envs.pyflags.config.ACTION_BOUNDS
FETCH_BACKENDS = ("auto", "mujoco", "mjx")  # as envs.fetch.config.BACKENDS (not imported: it loads mujoco)
FETCH_REWARD_FORMS = ("gymnasium", "paper")
ACTIVATIONS = ("tanh", "relu")
MINIBATCH_LAYOUTS = ("batch_major", "features_major")  # ppo.minibatch_layout: obs (mb, obs_size) or (obs_size, mb)
HER_RELABELS = ("future", "none")  # her.relabel: HER's "future" strategy, or no relabelling (PyFlags: no goal)
MIXINGS = ("step", "block", "prefix")  # temporal phasing V1, V2, V3
SCHEDULES = ("dynamic", "fixed")
# The authors' released code as named options (docs/temporal_phasing.md, the authors' code), each with the appendix's value first
BETA_UPDATES = ("add", "double")  # beta <- beta + alpha, or the authors' beta <- 2 beta + alpha
PASS_BARS = ("threshold", "running_mean")  # window score >= threshold, or >= max(threshold, mean of earlier windows)
DEMO_NOISE_MODES = ("per_dim", "per_step")  # eps noise drawn per action dimension, or once for the whole action
DEMO_QS = ("density", "constant")  # the stored behaviour probability: the noisy player's, or the authors' constants
Z_FORMS = ("appendix", "authors")  # Z over demonstrator steps, or the mask inside the clip (+ L_RL / batch size)
# temporal.demo_loss: the objective on demonstrator steps (jaxphase.temporal.imitation)
DEMO_LOSSES = ("is", "sil", "awr", "dapg", "bc", "filtered_bc")
# imitate the action the noisy demonstrator took, its clean rule action, or that action with fire = 1 also while
# the gun reloads (the same play: the game ignores fire then; a label without the step at reload 0)
BC_TARGETS = ("taken", "rule", "rule_intent")
SEED_BATCHINGS = ("vmap", "map")  # run.seed_batching: seeds vmapped, or each alone in the one-seed program
IMITATION_LOG_STDS = ("learned", "fixed")  # the imitation term trains the policy's log-std too, or not
# which steps the imitation term covers: the demonstrator's, or every step (the RL policy's labelled with the
# rule action, as DAgger does: needs bc_target rule)
IMITATION_STEPS = ("demo", "all")
IMITATION_DECAYS = ("none", "after_beta_1")  # temporal.imitation_decay: the coefficient held, or annealed at beta 1
# the IS term's w_r log Z: maximised as in guided policy search (loss - w_r log Z), or the spec's literal + w_r log Z
LOG_Z_SIGN = {"maximise": -1.0, "minimise": 1.0}  # the sign of w_r log Z in the loss
LOG_Z_SIGNS = tuple(LOG_Z_SIGN)
REWARD_VARIANTS = ("constant", "random")  # reward phasing V1, V2
DISCRIMINATORS = ("airl", "gail")
# when the discriminator trains on a rollout: after the PPO update (ours), or before its reward labels that
# rollout (the authors' code)
DISC_UPDATES = ("after_ppo", "before_reward")
# reward.dense_until: the dense reward phased out by the schedule (the appendix), or also stopped for good once a
# rollout's mean env reward per step reaches dense_until_level (kept only until the sparse reward appears)
DENSE_UNTIL = ("schedule", "target_reward")
IRL_REWARDS = ("softplus", "logit", "shaping")  # reward.irl_reward: jaxphase.reward.discriminator.dense_reward
DEMONSTRATOR_ENVS = ("pyflags", "fetch-pick-and-place", "fetch-slide")  # the envs with a rule demonstrator
ENV_SOURCES = ("entry_point", "gymnax", "brax")  # env: keys that bring your own env instead of a name
DAGGER_KEEPS = ("last", "best")  # pretrain.dagger_keep: the last DAgger round's parameters, or the best clone's


class _Lazy:
    """A rule's message computed when it is shown (the registered methods are known only then)."""

    def __init__(self, make: Callable[[], str]):
        self.make = make

    def __str__(self) -> str:
        return self.make()

    __format__ = lambda self, spec: format(str(self), spec)


class ConfigError(ValueError):
    """A configuration problem, with the offending key in the message."""


class Rule(typing.NamedTuple):
    """A key's check, what it allows in words (the error message and docs/config.md say it), and, for a choice
    set, a function returning the choices (so that the check and the docs read the same tuple)."""

    check: Callable[[Any], bool]
    allowed: Any  # str, or _Lazy when the choices are known only later
    choices: Callable[[], tuple[str, ...]] | None = None


def _one_of(choices: Sequence[str] | Callable[[], Sequence[str]]) -> Rule:
    """The rule of a choice set: a tuple, or a function giving one (the registered methods)."""
    get = (lambda: tuple(choices())) if callable(choices) else (lambda: tuple(choices))
    return Rule(lambda v: v in get(), _Lazy(lambda: f"one of {', '.join(get())}"), get)


def _positive(x: Any) -> bool:
    return x > 0


def _rules(**rules: Rule | tuple[Callable[[Any], bool], str]) -> dict[str, Rule]:
    return {k: r if isinstance(r, Rule) else Rule(*r) for k, r in rules.items()}


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """Which environment and its settings (PyFlags fields as in `envs.pyflags.PyFlagsConfig`; the Fetch envs
    read `horizon` (default 50 for them when left at PyFlags' default), `backend` and `reward_form`)."""

    name: str = "pyflags"
    # Your own env (exactly one, instead of a name above; docs/extending.md): a "package.module:function" that
    # returns a Brax-API env with the envs.contract attributes, a gymnax id, or a Brax env name
    # (brax.envs.get_environment). The section's other keys go to that call as keyword arguments (`kwargs`).
    entry_point: str = ""
    gymnax: str = ""
    brax: str = ""
    kwargs: tuple[tuple[str, Any], ...] = ()
    horizon: int = _GAME.horizon
    reload_steps: int = _GAME.reload_steps
    respawn_min: int = _GAME.respawn_min
    respawn_max: int = _GAME.respawn_max
    opponent_noise: float = _GAME.opponent_noise
    map_file: str = _GAME.map_file
    backend: str = "auto"
    reward_form: str = "gymnasium"
    action_space: str = "appendix"  # PyFlags: "appendix" ([-1,1] x [0,1] x fire >= 0.5) or "unit" (Brax's [-1,1]^3)

    @property
    def source(self) -> str:
        """Where the env comes from: "entry_point", "gymnax", "brax", or "" (one of ENV_NAMES)."""
        return next((k for k in ENV_SOURCES if getattr(self, k)), "")

    @property
    def kwargs_dict(self) -> dict[str, Any]:
        return {k: _thaw(v) for k, v in self.kwargs}

    HELP: typing.ClassVar[dict[str, str]] = dict(
        name="the env: one of ours, or a label for your own (default \"<source>:<value>\")",
        entry_point="your own env: \"package.module:function\" (or \"file.py:function\") returning a Brax-API env with "
                    "the envs.contract attributes; the section's other keys are its keyword arguments",
        gymnax="your own env: a gymnax id",
        brax="your own env: a Brax env name (brax.envs.get_environment)",
        kwargs="your own env's keyword arguments (the section's keys that are not EnvConfig's join them)",
        horizon="steps per episode (the Fetch envs take 50 when it is left at PyFlags' default)",
        reload_steps="PyFlags: steps a gun reloads after a shot",
        respawn_min="PyFlags: the shortest delay (steps) before a destroyed tank respawns",
        respawn_max="PyFlags: the longest respawn delay (steps)",
        opponent_noise="PyFlags: the red rule player's action noise (0: the clean rule)",
        map_file="PyFlags: a map JSON file, or \"default\"",
        backend="Fetch: auto (MuJoCo C on CPU, MJX on an accelerator), mujoco or mjx",
        reward_form="Fetch: gymnasium (-1/0 per step) or paper (0/1)",
        action_space="PyFlags: appendix ([-1,1] x [0,1] x fire >= 0.5) or unit (Brax's [-1,1]^3)",
    )

    RULES: typing.ClassVar[dict[str, Rule]] = _rules(
        action_space=_one_of(PYFLAGS_ACTION_SPACES),
        horizon=(_positive, "an integer >= 1"),
        reload_steps=(lambda v: v >= 0, "an integer >= 0"),
        respawn_min=(_positive, "an integer >= 1"),
        respawn_max=(_positive, "an integer >= respawn_min"),
        opponent_noise=(lambda v: 0.0 <= v <= 1.0, "a number in [0, 1]"),
        backend=_one_of(FETCH_BACKENDS),
        reward_form=_one_of(FETCH_REWARD_FORMS),
    )


@dataclasses.dataclass(frozen=True)
class NetworkConfig:
    """MLP widths and activation; `shared` puts actor and critic on one trunk (the appendix's setting)."""

    hidden: tuple[int, ...] = (512, 512)
    activation: str = "tanh"
    shared: bool = True
    init_log_std: float = -0.5

    HELP: typing.ClassVar[dict[str, str]] = dict(
        hidden="the MLP's hidden widths",
        activation="the hidden layers' activation",
        shared="actor and critic on one trunk (the appendix's setting)",
        init_log_std="the policy's initial log-std (continuous actions)",
    )

    RULES: typing.ClassVar[dict[str, Rule]] = _rules(
        hidden=(lambda v: len(v) >= 1 and all(w >= 1 for w in v), "a non-empty list of integers >= 1"),
        activation=_one_of(ACTIVATIONS),
        init_log_std=(lambda v: -5.0 <= v <= 2.0, "a number in [-5, 2]"),
    )


@dataclasses.dataclass(frozen=True)
class PPOConfig:
    """PPO: one iteration collects num_envs x unroll_length transitions, then update_epochs passes."""

    total_steps: int = 1_000_000
    num_envs: int = 64
    unroll_length: int = 320
    num_minibatches: int = 4
    update_epochs: int = 4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    learning_rate: float = 3e-4
    clip_eps: float = 0.2
    ent_coef: float = 0.005
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5
    normalize_advantage: bool = True
    normalize_observations: bool = True
    minibatch_layout: str = "batch_major"

    HELP: typing.ClassVar[dict[str, str]] = dict(
        total_steps="env steps per seed of the whole run",
        num_envs="envs stepped in parallel per seed",
        unroll_length="steps each env plays per iteration (the batch is num_envs x unroll_length)",
        num_minibatches="minibatches per epoch",
        update_epochs="passes over the batch per iteration",
        gamma="discount",
        gae_lambda="GAE's lambda",
        learning_rate="Adam's learning rate",
        clip_eps="PPO's clipping range",
        ent_coef="weight of the entropy bonus",
        vf_coef="weight of the value loss",
        max_grad_norm="the gradient's global norm is clipped to this",
        normalize_advantage="advantages standardised per minibatch",
        normalize_observations="observations normalised by their running mean and std",
        minibatch_layout="how the SGD holds a minibatch's observations: batch_major (minibatch, obs_size); "
                         "features_major (obs_size, minibatch), each layer kernel^T @ x: the same arithmetic, floats "
                         "apart in the last digits, and on XLA:CPU no faster in the whole SGD "
                         "(benchmarks/pilots/minibatch_layout.py)",
    )

    RULES: typing.ClassVar[dict[str, Rule]] = _rules(
        total_steps=(_positive, "an integer >= 1"),
        num_envs=(_positive, "an integer >= 1"),
        unroll_length=(_positive, "an integer >= 1"),
        num_minibatches=(_positive, "an integer >= 1 dividing num_envs x unroll_length"),
        update_epochs=(_positive, "an integer >= 1"),
        gamma=(lambda v: 0.0 <= v <= 1.0, "a number in [0, 1]"),
        gae_lambda=(lambda v: 0.0 <= v <= 1.0, "a number in [0, 1]"),
        learning_rate=(lambda v: 0.0 < v < 1.0, "a number in (0, 1)"),
        clip_eps=(lambda v: 0.0 < v < 1.0, "a number in (0, 1)"),
        ent_coef=(lambda v: v >= 0.0, "a number >= 0"),
        vf_coef=(lambda v: v >= 0.0, "a number >= 0"),
        max_grad_norm=(_positive, "a number > 0"),
        minibatch_layout=_one_of(MINIBATCH_LAYOUTS),
    )

    @property
    def batch_size(self) -> int:
        return self.num_envs * self.unroll_length


@dataclasses.dataclass(frozen=True)
class TemporalConfig:
    """Temporal phasing (`method: temporal`); see docs/temporal_phasing.md and the paper's appendix.

    mixing: who acts per step ("step", V1: RL with probability beta), per block of `block_steps` steps
    ("block", V2) or for an episode prefix of beta x horizon steps ("prefix", V3).
    schedule: "dynamic" (after every `window` finished episodes, beta += alpha if their mean game score is
    >= threshold) or "fixed" (beta += alpha every `fixed_interval` episodes).
    The authors' code (docs/temporal_phasing.md, the authors' code), one switch each: beta_update "double" (beta <- 2 beta +
    alpha), free_first_window (the first window passes), pass_bar "running_mean" (score >= max(threshold, mean
    of all earlier windows)), demo_noise_mode "per_step" (one noise draw for the whole action), demo_q
    "constant" (q = (1 - eps)^3 or (eps / 2)^3), z_form "authors" (the mask inside Z's clip, L_RL over the
    minibatch), reward_scale (100: +-100 per capture), w_r_adapt false (w_r stays at w_r_init).
    demo_loss: the objective on demonstrator steps: "is" (the appendix's IS term alone) or the IS term plus
    an imitation term of weight imitation_coef on `bc_target` actions: "sil" (log-likelihood where A > 0),
    "awr" (weighted by min(exp(A / awr_temperature), awr_max_weight)), "dapg" (weight 1 - beta), "bc" (weight
    1), each over the demonstrator's steps, "filtered_bc" (weight 0 on the RL policy's own steps whose action had
    a positive advantage; needs imitation_steps "all"); bc_target "taken" (the noisy demonstrator's action), "rule" (the
    clean rule action) or "rule_intent" (that action with fire = 1 also while the gun reloads, where the game
    ignores fire: the same play without the one-step fire spike); imitation_log_std "fixed" keeps the term off
    the log-std; imitation_steps "all" applies it to the RL policy's steps too, labelled with the rule action
    (DAgger).
    log_z: the regulariser w_r log Z of the IS term is "maximise"d (the loss has - w_r log Z: guided policy
    search's objective, which keeps the policy's mass on the demonstrator's actions) or "minimise"d (the
    spec's literal + w_r log Z, kept as an ablation); docs/temporal_phasing.md says why the first is default.
    """

    mixing: str = "step"
    block_steps: int = 4
    demo_noise: float = 0.2
    demo_jitter: float = 0.0
    importance_sampling: bool = True
    schedule: str = "dynamic"
    beta_init: float = 0.0
    alpha: float = 0.1
    window: int = 50
    threshold: float = 0.0
    fixed_interval: int = 1000
    w_r_init: float = 1e-3
    w_r_min: float = 1e-6
    w_r_max: float = 1e-2
    log_z: str = "maximise"
    # The authors' code (docs/temporal_phasing.md, "The authors' code as options"); defaults = the appendix.
    beta_update: str = "add"
    free_first_window: bool = False
    pass_bar: str = "threshold"
    demo_noise_mode: str = "per_dim"
    demo_q: str = "density"
    z_form: str = "appendix"
    reward_scale: float = 1.0
    w_r_adapt: bool = True
    # Imitation on demonstrator steps (docs/temporal_phasing.md, "Imitation that does not vanish").
    demo_loss: str = "is"
    imitation_coef: float = 0.1
    awr_temperature: float = 1.0
    awr_max_weight: float = 20.0
    bc_target: str = "taken"
    imitation_log_std: str = "learned"
    imitation_steps: str = "demo"
    # Beyond the rule (docs/temporal_phasing.md, "Imitation that steps aside"): "after_beta_1" anneals the
    # imitation coefficient linearly to imitation_coef x imitation_decay_floor over imitation_decay_iterations
    # iterations once beta is 1; demo_loss "filtered_bc" drops the label on the RL steps whose own action
    # had a positive advantage. pg_coef scales the policy-gradient terms (L_RL + L_IS): 0 is DAgger alone.
    imitation_decay: str = "none"
    imitation_decay_iterations: int = 250
    imitation_decay_floor: float = 0.0
    pg_coef: float = 1.0

    HELP: typing.ClassVar[dict[str, str]] = dict(
        mixing="who acts: step (V1: the RL policy with probability beta), block (V2: per block of block_steps) or "
               "prefix (V3: the RL policy for beta x horizon steps of an episode, the demonstrator after)",
        block_steps="steps per block (mixing block)",
        demo_noise="eps, the demonstrator's action noise",
        demo_jitter="std of the Gaussian around the demonstrator's kept continuous values",
        importance_sampling="train on the demonstrator's steps with the IS term (false: its gradient is off)",
        schedule="dynamic (after every window finished episodes, beta += alpha if their mean score >= threshold) "
                 "or fixed (beta += alpha every fixed_interval episodes)",
        beta_init="beta at the start (the RL policy's share)",
        alpha="beta's step",
        window="finished episodes per window (dynamic schedule)",
        threshold="the window's mean headline score that passes (dynamic schedule)",
        fixed_interval="episodes between beta's steps (fixed schedule)",
        w_r_init="the IS regulariser's weight w_r at the start",
        w_r_min="w_r's lower bound",
        w_r_max="w_r's upper bound",
        log_z="w_r log Z is maximised (loss - w_r log Z: guided policy search's objective) or minimised (the "
              "spec's literal + w_r log Z, an ablation)",
        beta_update="add (beta <- beta + alpha) or double (the authors' code: beta <- 2 beta + alpha)",
        free_first_window="the first window passes (the authors' code)",
        pass_bar="threshold (window score >= threshold) or running_mean (>= max(threshold, mean of the earlier "
                 "windows), the authors' code)",
        demo_noise_mode="per_dim (a noise draw per action dimension) or per_step (one for the whole action, the "
                        "authors' code)",
        demo_q="the stored behaviour probability: density (the noisy player's) or constant (the authors' (1 - eps)^3 "
               "or (eps / 2)^3; needs demo_noise_mode per_step and demo_jitter 0)",
        z_form="appendix (Z over demonstrator steps) or authors (the mask inside Z's clip, L_RL over the minibatch)",
        reward_scale="the env's reward times this (the authors' code: 100, +-100 per capture)",
        w_r_adapt="w_r adapts within [w_r_min, w_r_max] (false: it stays at w_r_init, the authors' code)",
        demo_loss="the objective on demonstrator steps: is (the IS term alone), or the IS term plus an imitation "
                  "term of weight imitation_coef: sil (where A > 0), awr, dapg (weight 1 - beta), bc, filtered_bc "
                  "(needs imitation_steps all)",
        imitation_coef="weight of the imitation term",
        awr_temperature="awr: the weight is min(exp(A / awr_temperature), awr_max_weight)",
        awr_max_weight="awr: the weight's cap",
        bc_target="what the imitation term imitates: taken (the noisy demonstrator's action), rule (the clean rule "
                  "action) or rule_intent (that action with fire = 1 also while the gun reloads)",
        imitation_log_std="learned (the imitation term trains the log-std too) or fixed (it does not)",
        imitation_steps="demo (the demonstrator's steps) or all (the RL policy's too, labelled with the rule action: "
                        "DAgger; needs bc_target rule or rule_intent)",
        imitation_decay="none (imitation_coef held) or after_beta_1 (annealed linearly once beta is 1)",
        imitation_decay_iterations="iterations of the anneal after beta 1",
        imitation_decay_floor="where the anneal ends",
        pg_coef="scale of the policy-gradient terms L_RL + L_IS",
    )

    RULES: typing.ClassVar[dict[str, Rule]] = _rules(
        mixing=_one_of(MIXINGS),
        block_steps=(_positive, "an integer >= 1"),
        demo_noise=(lambda v: 0.0 < v <= 1.0, "a number in (0, 1] (the behaviour probability needs noise)"),
        demo_jitter=(lambda v: 0.0 <= v <= 1.0, "a number in [0, 1] (0: kept rule values exact)"),
        schedule=_one_of(SCHEDULES),
        beta_init=(lambda v: 0.0 <= v <= 1.0, "a number in [0, 1]"),
        alpha=(lambda v: 0.0 < v <= 1.0, "a number in (0, 1]"),
        window=(_positive, "an integer >= 1 (episodes)"),
        fixed_interval=(_positive, "an integer >= 1 (episodes)"),
        w_r_init=(_positive, "a number > 0"),
        w_r_min=(_positive, "a number > 0"),
        w_r_max=(_positive, "a number > 0"),
        log_z=_one_of(LOG_Z_SIGNS),
        beta_update=_one_of(BETA_UPDATES),
        pass_bar=_one_of(PASS_BARS),
        demo_noise_mode=_one_of(DEMO_NOISE_MODES),
        demo_q=_one_of(DEMO_QS),
        z_form=_one_of(Z_FORMS),
        reward_scale=(_positive, "a number > 0"),
        demo_loss=_one_of(DEMO_LOSSES),
        imitation_coef=(lambda v: v >= 0.0, "a number >= 0"),
        awr_temperature=(_positive, "a number > 0"),
        awr_max_weight=(_positive, "a number > 0"),
        bc_target=_one_of(BC_TARGETS),
        imitation_log_std=_one_of(IMITATION_LOG_STDS),
        imitation_steps=_one_of(IMITATION_STEPS),
        imitation_decay=_one_of(IMITATION_DECAYS),
        imitation_decay_iterations=(_positive, "an integer >= 1 (iterations)"),
        imitation_decay_floor=(lambda v: 0.0 <= v <= 1.0, "a number in [0, 1] (a share of imitation_coef)"),
        pg_coef=(lambda v: 0.0 <= v <= 1.0, "a number in [0, 1] (0: no policy gradient, DAgger alone)"),
    )


@dataclasses.dataclass(frozen=True)
class RewardConfig:
    """Reward phasing (`method: reward`); see docs/reward_phasing.md and the paper's appendix.

    The dense reward r_IRL of a discriminator (AIRL, state-only, or GAIL) trained against `demo_episodes`
    episodes of the rule demonstrator is blended into the target reward with weight w = 1 - beta
    ("constant", V1) or given at full weight with probability w ("random", V2). beta grows by `alpha` every
    `update_every` PPO updates (iterations); from `late_beta` on (when `late_phase`), alpha, the learning
    rate and the entropy coefficient take their `late_*` values. At beta = 1 the discriminator stops training.
    `demo_file`: demonstrations saved by `jaxphase demos` ("" = collect them when training starts).
    `irl_reward`: the dense reward taken from the discriminator: "softplus" (-log(1 - D), the spec's), "logit"
    (log D - log(1 - D)) or "shaping" (AIRL's f(s, s') alone, without the -log pi entropy term).
    `dense_until`: "schedule" (the appendix) or "target_reward": beta also jumps to 1 for good after the first
    update whose rollout's mean env reward per step reached `dense_until_level` (docs/reward_phasing.md).
    """

    variant: str = "constant"
    discriminator: str = "airl"
    irl_reward: str = "softplus"
    disc_hidden: tuple[int, ...] = (128, 128)
    disc_learning_rate: float = 3e-4
    disc_epochs: int = 1
    disc_minibatches: int = 4
    demo_episodes: int = 50
    demo_file: str = ""
    demo_noise: float = 0.0
    demo_jitter: float = 0.0
    alpha: float = 0.015
    update_every: int = 200
    late_phase: bool = True
    late_beta: float = 0.75
    late_alpha: float = 0.001
    late_learning_rate: float = 7e-5
    late_ent_coef: float = 0.001
    # The phase a run starts in (1 = the appendix's beta = 0). The authors' released Fetch runs start at
    # 0.15 (P&P) / 0.25 (Slide), the last stage of a chain (docs/reward_phasing.md, "Chained stages").
    w_init: float = 1.0
    # Discriminator options (docs/reward_phasing.md, "A discriminator that does not win"); 0 = off.
    disc_grad_penalty: float = 0.0  # coef of E_demo ||d logit / d (s, s')||^2 (R1 on the demonstrations)
    disc_label_smoothing: float = 0.0  # targets 1 - eps (demo) and eps (policy) in the logistic loss
    disc_replay: int = 0  # past rollouts kept; the policy side of each step is drawn from them and the current one
    disc_update: str = "after_ppo"
    dense_until: str = "schedule"
    # the rollout's mean env reward per step that stops the dense reward (env.reward_form paper: per-step success)
    dense_until_level: float = 0.1

    HELP: typing.ClassVar[dict[str, str]] = dict(
        variant="constant (V1: r_IRL blended with weight w = 1 - beta) or random (V2: r_IRL at full weight with "
                "probability w)",
        discriminator="airl (state-only) or gail",
        irl_reward="the dense reward from the discriminator: softplus (-log(1 - D), the spec's), logit "
                   "(log D - log(1 - D)) or shaping (AIRL's f(s, s') alone, without the -log pi term)",
        disc_hidden="the discriminator's hidden widths",
        disc_learning_rate="the discriminator's Adam learning rate",
        disc_epochs="discriminator passes per PPO update",
        disc_minibatches="discriminator minibatches per pass",
        demo_episodes="episodes of the rule demonstrator the discriminator trains against",
        demo_file="demonstrations saved by `jaxphase demos` (\"\": collected when training starts)",
        demo_noise="the demonstrator's action noise",
        demo_jitter="std of the Gaussian around the demonstrator's kept continuous values",
        alpha="beta's step every update_every PPO updates",
        update_every="PPO updates (iterations) between beta's steps",
        late_phase="from late_beta on, alpha, the learning rate and the entropy coefficient take their late_* values",
        late_beta="beta where the late phase starts",
        late_alpha="alpha in the late phase",
        late_learning_rate="PPO's learning rate in the late phase",
        late_ent_coef="PPO's entropy coefficient in the late phase",
        w_init="the dense reward's weight at the start (1: the appendix's beta = 0; the authors' Fetch runs start "
               "at 0.15 for pick-and-place, 0.25 for slide)",
        disc_grad_penalty="coefficient of E_demo ||d logit / d (s, s')||^2 (R1 on the demonstrations)",
        disc_label_smoothing="eps: the logistic loss's targets are 1 - eps (demo) and eps (policy)",
        disc_replay="past rollouts kept; each step's policy side is drawn from them and the current one",
        disc_update="when the discriminator trains on a rollout: after_ppo (after the PPO update) or before_reward "
                    "(before its reward labels that rollout, the authors' code)",
        dense_until="schedule (the dense reward is phased out by the schedule, the appendix) or target_reward (also "
                    "stopped for good once a rollout's mean env reward per step reaches dense_until_level)",
        dense_until_level="the rollout's mean env reward per step that stops the dense reward (env.reward_form "
                          "paper: per-step success)",
    )

    RULES: typing.ClassVar[dict[str, Rule]] = _rules(
        variant=_one_of(REWARD_VARIANTS),
        discriminator=_one_of(DISCRIMINATORS),
        irl_reward=_one_of(IRL_REWARDS),
        disc_hidden=(lambda v: len(v) >= 1 and all(w >= 1 for w in v), "a non-empty list of integers >= 1"),
        disc_learning_rate=(lambda v: 0.0 < v < 1.0, "a number in (0, 1)"),
        disc_epochs=(_positive, "an integer >= 1"),
        disc_minibatches=(_positive, "an integer >= 1 dividing num_envs x unroll_length"),
        demo_episodes=(_positive, "an integer >= 1"),
        demo_noise=(lambda v: 0.0 <= v <= 1.0, "a number in [0, 1] (0: the rule player itself)"),
        demo_jitter=(lambda v: 0.0 <= v <= 1.0, "a number in [0, 1]"),
        alpha=(lambda v: 0.0 < v <= 1.0, "a number in (0, 1]"),
        update_every=(_positive, "an integer >= 1 (PPO updates)"),
        late_beta=(lambda v: 0.0 <= v <= 1.0, "a number in [0, 1]"),
        late_alpha=(lambda v: 0.0 < v <= 1.0, "a number in (0, 1]"),
        late_learning_rate=(lambda v: 0.0 < v < 1.0, "a number in (0, 1)"),
        late_ent_coef=(lambda v: v >= 0.0, "a number >= 0"),
        w_init=(lambda v: 0.0 <= v <= 1.0, "a number in [0, 1] (the dense weight at the start; 1 = beta 0)"),
        disc_grad_penalty=(lambda v: v >= 0.0, "a number >= 0 (0: off)"),
        disc_label_smoothing=(lambda v: 0.0 <= v < 0.5, "a number in [0, 0.5) (0: off)"),
        disc_replay=(lambda v: 0 <= v <= 1024, "an integer in [0, 1024] (past rollouts; 0: off)"),
        disc_update=_one_of(DISC_UPDATES),
        dense_until=_one_of(DENSE_UNTIL),
        dense_until_level=(math.isfinite, "a finite number (the mean env reward per step that stops the dense reward)"),
    )


@dataclasses.dataclass(frozen=True)
class RNDConfig:
    """Random Network Distillation (Burda et al. 2019) on PPO (`method: rnd`); see docs/baselines.md.

    A predictor network (`hidden`, `activation`, `features` outputs; appendix A.2: 2 x 32 tanh, 16) learns to
    match a fixed, randomly initialised target network of the same shape on the next observations, normalised
    with their own running mean/std and clipped to [-obs_clip, obs_clip]. The intrinsic reward is the squared
    prediction error, divided by the running std of its discounted returns (`gamma_int`, never reset at an
    episode's end). PPO's advantage is ext_coef x A_ext + int_coef x A_int: an episodic GAE of the env's reward
    (ppo.gamma) and a non-episodic one of the intrinsic reward (gamma_int), over two value heads on the shared
    trunk. After the PPO update the predictor takes ppo.update_epochs passes of ppo.num_minibatches minibatches
    (Adam, `learning_rate`), each sample kept with probability `update_proportion`.
    """

    hidden: tuple[int, ...] = (32, 32)
    activation: str = "tanh"
    features: int = 16
    learning_rate: float = 3e-4
    update_proportion: float = 0.25
    ext_coef: float = 2.0
    int_coef: float = 1.0
    gamma_int: float = 0.99
    obs_clip: float = 5.0

    HELP: typing.ClassVar[dict[str, str]] = dict(
        hidden="hidden widths of the predictor and the fixed random target (appendix A.2: 2 x 32)",
        activation="their hidden activation",
        features="their output features",
        learning_rate="the predictor's Adam learning rate",
        update_proportion="the share of each minibatch the predictor trains on",
        ext_coef="weight of the extrinsic advantage",
        int_coef="weight of the intrinsic advantage",
        gamma_int="discount of the intrinsic return",
        obs_clip="the normalised next observations are clipped to [-obs_clip, obs_clip]",
    )

    RULES: typing.ClassVar[dict[str, Rule]] = _rules(
        hidden=(lambda v: len(v) >= 1 and all(w >= 1 for w in v), "a non-empty list of integers >= 1"),
        activation=_one_of(ACTIVATIONS),
        features=(_positive, "an integer >= 1"),
        learning_rate=(lambda v: 0.0 < v < 1.0, "a number in (0, 1)"),
        update_proportion=(lambda v: 0.0 < v <= 1.0, "a number in (0, 1] (the share of each minibatch kept)"),
        ext_coef=(lambda v: v >= 0.0, "a number >= 0"),
        int_coef=(lambda v: v >= 0.0, "a number >= 0 (0: PPO on the extrinsic advantage alone)"),
        gamma_int=(lambda v: 0.0 <= v < 1.0, "a number in [0, 1) (the intrinsic return is never reset)"),
        obs_clip=(_positive, "a number > 0"),
    )


@dataclasses.dataclass(frozen=True)
class PretrainConfig:
    """A warm start on the demonstrations before RL (`jaxphase pretrain`, or this block in a train config).

    Behaviour cloning: `bc_steps` Adam steps on minibatches of `batch_size` demonstration transitions,
    maximising the policy's log-likelihood of the demonstrator's stored action with the log-std held at
    `log_std` (so it is the means' squared error, and the binary dims' cross-entropy), then the log-std set
    to `log_std`. Value pretraining: `value_steps` steps regressing the critic on the demonstrations'
    discounted returns of the target reward (gamma = ppo.gamma; returns to go, truncated at the time limit).
    `holdout`: the share of demonstration episodes kept out of training, on which the action error is
    reported. Observation statistics start from the demonstrations' observations. 0 steps: off.
    """

    bc_steps: int = 0
    value_steps: int = 0
    batch_size: int = 1024
    learning_rate: float = 1e-3
    log_std: float = -1.0
    holdout: float = 0.1
    # DAgger (Ross et al. 2011) on top of BC: `dagger_rounds` times, play `dagger_episodes` episodes with the
    # cloned policy's mean action, label the states it visits with the clean rule action (the demonstrator is
    # a jittable rule, so it can be asked anywhere), add them to the data and take `dagger_steps` more steps.
    dagger_rounds: int = 0
    dagger_episodes: int = 256
    dagger_steps: int = 1000
    # Which DAgger parameters RL starts from: the last round's (DAgger as written) or those whose clone played best
    # among the measured ones (after BC, after each round), by the per-step success of its mean action in the
    # episodes it played (the P&P reproduction of 2026-12-17: the last round is not always the best, seed 1 0.36 -> 0.11).
    dagger_keep: str = "last"

    HELP: typing.ClassVar[dict[str, str]] = dict(
        bc_steps="behaviour-cloning Adam steps",
        value_steps="steps regressing the critic on the demonstrations' discounted returns",
        batch_size="demonstration transitions per step",
        learning_rate="Adam's learning rate",
        log_std="the log-std held during behaviour cloning, and set after it",
        holdout="the share of demonstration episodes kept out of training (the action error is reported on them)",
        dagger_rounds="DAgger rounds after behaviour cloning",
        dagger_episodes="episodes the cloned policy plays per round (its states labelled with the rule action)",
        dagger_steps="more Adam steps per round",
        dagger_keep="which parameters RL starts from: last (the last round's) or best (the clone that played best "
                    "among the measured ones, by per-step success)",
    )

    RULES: typing.ClassVar[dict[str, Rule]] = _rules(
        bc_steps=(lambda v: v >= 0, "an integer >= 0 (0: no behaviour cloning)"),
        value_steps=(lambda v: v >= 0, "an integer >= 0 (0: no value pretraining)"),
        batch_size=(_positive, "an integer >= 1"),
        learning_rate=(lambda v: 0.0 < v < 1.0, "a number in (0, 1)"),
        log_std=(lambda v: -5.0 <= v <= 2.0, "a number in [-5, 2]"),
        holdout=(lambda v: 0.0 <= v < 1.0, "a number in [0, 1)"),
        dagger_rounds=(lambda v: 0 <= v <= 100, "an integer in [0, 100] (0: off)"),
        dagger_episodes=(_positive, "an integer >= 1"),
        dagger_steps=(_positive, "an integer >= 1"),
        dagger_keep=_one_of(DAGGER_KEEPS),
    )

    @property
    def enabled(self) -> bool:
        return self.bc_steps > 0 or self.value_steps > 0


@dataclasses.dataclass(frozen=True)
class OffPolicyConfig:
    """The off-policy learners (`method: her_demos` = DDPG, `method: sail` = TD3); see docs/baselines.md.

    One iteration plays `num_envs` whole episodes (env.horizon steps each) with the deterministic actor plus
    Gaussian noise of std `noise_eps` (and a uniform random action with probability `random_eps`), stores
    them in a replay of `buffer_size` transitions, then takes `updates` gradient steps on minibatches of
    `batch_size` (HER's cycle: rollouts, then n_batches updates). Targets are Polyak-averaged with `polyak`
    (target <- polyak target + (1 - polyak) online). `action_l2`: HER's penalty on the actor's squared
    action. `clip_return`: the critic's target is clipped to the return's range [r_min, r_max] / (1 - gamma)
    of the env's reward (HER's clip_return). TD3 only: `policy_delay`, `target_noise`, `target_noise_clip`.
    """

    total_steps: int = 1_000_000
    num_envs: int = 2
    updates: int = 40
    batch_size: int = 256
    buffer_size: int = 1_000_000
    gamma: float = 0.98
    polyak: float = 0.95
    actor_learning_rate: float = 1e-3
    critic_learning_rate: float = 1e-3
    hidden: tuple[int, ...] = (256, 256, 256)
    activation: str = "relu"
    action_l2: float = 1.0
    noise_eps: float = 0.2
    random_eps: float = 0.3
    clip_return: bool = True
    normalize_observations: bool = True
    policy_delay: int = 2
    target_noise: float = 0.2
    target_noise_clip: float = 0.5

    HELP: typing.ClassVar[dict[str, str]] = dict(
        total_steps="env steps per seed of the whole run",
        num_envs="whole episodes played per iteration",
        updates="gradient steps per iteration",
        batch_size="transitions per minibatch",
        buffer_size="the replay's capacity (transitions)",
        gamma="discount",
        polyak="target <- polyak target + (1 - polyak) online",
        actor_learning_rate="the actor's Adam learning rate",
        critic_learning_rate="the critic's Adam learning rate",
        hidden="the actor's and the critic's hidden widths",
        activation="their hidden activation",
        action_l2="HER's penalty on the actor's squared action",
        noise_eps="std of the Gaussian noise on the deterministic actor's action",
        random_eps="probability of a uniform random action instead",
        clip_return="the critic's target is clipped to the return's range [r_min, r_max] / (1 - gamma)",
        normalize_observations="observations normalised by their running mean and std",
        policy_delay="TD3: critic updates per actor update",
        target_noise="TD3: std of the target policy's smoothing noise",
        target_noise_clip="TD3: that noise is clipped to [-target_noise_clip, target_noise_clip]",
    )

    RULES: typing.ClassVar[dict[str, Rule]] = _rules(
        total_steps=(_positive, "an integer >= 1"),
        num_envs=(_positive, "an integer >= 1 (episodes per iteration)"),
        updates=(_positive, "an integer >= 1 (gradient steps per iteration)"),
        batch_size=(_positive, "an integer >= 1"),
        buffer_size=(_positive, "an integer >= 1 (transitions)"),
        gamma=(lambda v: 0.0 <= v < 1.0, "a number in [0, 1)"),
        polyak=(lambda v: 0.0 <= v < 1.0, "a number in [0, 1)"),
        actor_learning_rate=(lambda v: 0.0 < v < 1.0, "a number in (0, 1)"),
        critic_learning_rate=(lambda v: 0.0 < v < 1.0, "a number in (0, 1)"),
        hidden=(lambda v: len(v) >= 1 and all(w >= 1 for w in v), "a non-empty list of integers >= 1"),
        activation=_one_of(ACTIVATIONS),
        action_l2=(lambda v: v >= 0.0, "a number >= 0"),
        noise_eps=(lambda v: v >= 0.0, "a number >= 0"),
        random_eps=(lambda v: 0.0 <= v <= 1.0, "a number in [0, 1]"),
        policy_delay=(_positive, "an integer >= 1"),
        target_noise=(lambda v: v >= 0.0, "a number >= 0"),
        target_noise_clip=(lambda v: v >= 0.0, "a number >= 0"),
    )


@dataclasses.dataclass(frozen=True)
class HERConfig:
    """HER with demonstrations (Nair et al. 2018) on DDPG (`method: her_demos`).

    `relabel`: "future" (each sampled transition gets, with probability 1 - 1/(1 + k), the goal achieved at
    a later step of its episode, and its reward recomputed by the env's `compute_reward`) or "none" (envs
    without goals: PyFlags). `demo_episodes` episodes of the rule demonstrator fill a separate buffer;
    every update adds `demo_batch_size` of its transitions to the batch. The actor's loss is
    `rl_coef` x (-Q(s, pi(s))) + `bc_coef` x sum over demonstration samples of ||pi(s) - a_demo||^2, the
    latter only where Q(s, a_demo) > Q(s, pi(s)) when `q_filter` (Nair's Q-filter).
    """

    relabel: str = "future"
    k: int = 4
    demo_episodes: int = 100
    demo_batch_size: int = 128
    demo_noise: float = 0.0
    rl_coef: float = 0.001
    bc_coef: float = 0.0078
    q_filter: bool = True

    HELP: typing.ClassVar[dict[str, str]] = dict(
        relabel="future (a sampled transition gets, with probability 1 - 1/(1 + k), a goal achieved later in its "
                "episode) or none (envs without goals: PyFlags)",
        k="relabelled goals per original one",
        demo_episodes="episodes of the rule demonstrator in the separate demonstration buffer",
        demo_batch_size="demonstration transitions added to every batch",
        demo_noise="the demonstrator's action noise",
        rl_coef="weight of -Q(s, pi(s)) in the actor's loss",
        bc_coef="weight of the sum of ||pi(s) - a_demo||^2 over the batch's demonstration samples",
        q_filter="the BC term only where Q(s, a_demo) > Q(s, pi(s)) (Nair's Q-filter)",
    )

    RULES: typing.ClassVar[dict[str, Rule]] = _rules(
        relabel=_one_of(HER_RELABELS),
        k=(lambda v: v >= 0, "an integer >= 0 (relabelled : original goals; 0: none relabelled)"),
        demo_episodes=(_positive, "an integer >= 1"),
        demo_batch_size=(lambda v: v >= 0, "an integer >= 0 (0: no demonstrations in the batch)"),
        demo_noise=(lambda v: 0.0 <= v <= 1.0, "a number in [0, 1]"),
        rl_coef=(lambda v: v >= 0.0, "a number >= 0"),
        bc_coef=(lambda v: v >= 0.0, "a number >= 0"),
    )


@dataclasses.dataclass(frozen=True)
class SAILConfig:
    """SAIL (Zhu et al. 2022) on TD3 (`method: sail`).

    The teacher buffer holds up to `demo_buffer_size` transitions (whole episodes) and starts with
    `demo_episodes` episodes of the rule demonstrator. After every iteration each agent episode whose return
    beats the worst teacher episode's enters it (a free slot first, then in place of the worst): the
    self-adaptive part. A GAIL discriminator of (s, a) (`disc_hidden`, `disc_learning_rate`, `disc_steps`
    steps per iteration on offpolicy.batch_size teacher and agent samples) tells teacher from agent; TD3
    trains on the env's reward plus `disc_coef` x its logit (log D - log(1 - D)), on batches that hold
    `teacher_batch_size` teacher samples.
    """

    demo_episodes: int = 50
    demo_buffer_size: int = 50_000
    teacher_batch_size: int = 64
    demo_noise: float = 0.0
    disc_coef: float = 0.1
    disc_hidden: tuple[int, ...] = (128, 128)
    disc_learning_rate: float = 3e-4
    disc_steps: int = 5

    HELP: typing.ClassVar[dict[str, str]] = dict(
        demo_episodes="episodes of the rule demonstrator the teacher buffer starts with",
        demo_buffer_size="the teacher buffer's capacity (transitions, whole episodes)",
        teacher_batch_size="teacher samples in every TD3 batch",
        demo_noise="the demonstrator's action noise",
        disc_coef="TD3's reward is the env's plus disc_coef x the discriminator's logit",
        disc_hidden="the discriminator's hidden widths",
        disc_learning_rate="the discriminator's Adam learning rate",
        disc_steps="discriminator steps per iteration",
    )

    RULES: typing.ClassVar[dict[str, Rule]] = _rules(
        demo_episodes=(_positive, "an integer >= 1"),
        demo_buffer_size=(_positive, "an integer >= 1 (transitions)"),
        teacher_batch_size=(lambda v: v >= 0, "an integer >= 0 (0: the teacher only shapes the reward)"),
        demo_noise=(lambda v: 0.0 <= v <= 1.0, "a number in [0, 1]"),
        disc_coef=(lambda v: v >= 0.0, "a number >= 0 (0: TD3 on the env's reward alone)"),
        disc_hidden=(lambda v: len(v) >= 1 and all(w >= 1 for w in v), "a non-empty list of integers >= 1"),
        disc_learning_rate=(lambda v: 0.0 < v < 1.0, "a number in (0, 1)"),
        disc_steps=(lambda v: v >= 0, "an integer >= 0"),
    )

    def teacher_episodes(self, horizon: int) -> int:
        """Slots of the teacher buffer: demo_buffer_size in episodes, and at least the demonstrations."""
        return max(self.demo_episodes, self.demo_buffer_size // horizon)


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """Seeds, logging and checkpoint cadence."""

    seed: int = 0
    seeds: int = 1
    chunk_iterations: int = 5
    checkpoint_every: int = 1
    keep_checkpoints: int = 3
    eval_episodes: int = 8
    # JAX devices the run is split over (jaxphase.sharding): 0 = all local devices, reduced to a count that
    # fits the seeds and env batch. Not part of the run's identity: a checkpoint resumes on any count.
    devices: int = 0
    # How a device runs its seeds: "vmap" (all at once, one batched program: the fastest) or "map" (one after
    # the other, the program of one seed: the same seed gives the same bits on any device count). Layout only,
    # like `devices`: a run resumes under either.
    seed_batching: str = "vmap"

    HELP: typing.ClassVar[dict[str, str]] = dict(
        seed="the run's seed (every seed's key is split from it)",
        seeds="seeds trained side by side",
        chunk_iterations="iterations per compiled chunk (logs and progress between chunks)",
        checkpoint_every="chunks between checkpoints",
        keep_checkpoints="the newest checkpoints kept",
        eval_episodes="the demonstrator's score on the training protocol is measured over 16 x eval_episodes "
                      "episodes",
        devices="JAX devices the run is split over (reduced to a count that fits); not part of the run's "
                "identity: a checkpoint resumes on any count",
        seed_batching="vmap (a device's seeds in one batched program: the fastest) or map (one after the other: "
                      "the same bits on any device count); not part of the run's identity",
    )

    RULES: typing.ClassVar[dict[str, Rule]] = _rules(
        seed=(lambda v: 0 <= v < 2**31, "an integer in [0, 2**31)"),
        devices=(lambda v: v >= 0, "an integer >= 0 (0: all local devices)"),
        seed_batching=_one_of(SEED_BATCHINGS),
        seeds=(_positive, "an integer >= 1"),
        chunk_iterations=(_positive, "an integer >= 1"),
        checkpoint_every=(_positive, "an integer >= 1 (chunks)"),
        keep_checkpoints=(_positive, "an integer >= 1"),
        eval_episodes=(_positive, "an integer >= 1"),
    )


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    """A whole training run."""

    method: str = "ppo"  # a registered method (jaxphase.method_record): ppo, temporal, reward, rnd, her_demos, sail
    # modules imported before the config is checked, which register methods of your own (docs/extending.md)
    plugins: tuple[str, ...] = ()
    env: EnvConfig = EnvConfig()
    network: NetworkConfig = NetworkConfig()
    ppo: PPOConfig = PPOConfig()
    temporal: TemporalConfig = TemporalConfig()
    reward: RewardConfig = RewardConfig()
    rnd: RNDConfig = RNDConfig()
    pretrain: PretrainConfig = PretrainConfig()
    offpolicy: OffPolicyConfig = OffPolicyConfig()
    her: HERConfig = HERConfig()
    sail: SAILConfig = SAILConfig()
    run: RunConfig = RunConfig()

    HELP: typing.ClassVar[dict[str, str]] = dict(
        method="a registered method (jaxphase.method_record)",
        plugins="modules imported before the config is checked, which register methods of your own "
                "(docs/extending.md)",
    )

    RULES: typing.ClassVar[dict[str, Rule]] = _rules(
        method=_one_of(method_record.names))

    @property
    def steps_per_iteration(self) -> int:
        """Env steps collected per iteration (per seed): PPO's batch, or the off-policy episodes."""
        if method_record.is_off_policy(self.method):
            return self.offpolicy.num_envs * self.env_horizon
        return self.ppo.batch_size

    @property
    def env_horizon(self) -> int:
        """The episode length the env runs with (the Fetch envs' 50 when env.horizon is left at PyFlags')."""
        if self.env.name.startswith("fetch-") and self.env.horizon == _GAME.horizon:
            return 50
        return self.env.horizon

    @property
    def iterations(self) -> int:
        total = self.offpolicy.total_steps if method_record.is_off_policy(self.method) else self.ppo.total_steps
        return max(1, total // self.steps_per_iteration)


def _shown(text: str) -> str:
    """A key as typed, or its repr when it holds a newline or another unprintable character (one line)."""
    return text if text.isprintable() else repr(text)


# The trainer computes in float32 and counts in int32: a number past their range is inf there, or overflows.
FLOAT32_MAX = 3.4028234663852886e38
_FLOAT32_RANGE = "finite, |x| <= 3.4e38 (float32)"
INT_BITS = {"total_steps": 62}  # Python-side counts; every other integer reaches the trainer as an int32


def _size_problem(key: str, value: Any) -> str:
    """"" if every number in `value` fits the trainer's float32 / int32 (total_steps: 63-bit), else what fits."""
    for x in value if isinstance(value, tuple) else (value,):
        if isinstance(x, float) and not (math.isfinite(x) and abs(x) <= FLOAT32_MAX):
            return _FLOAT32_RANGE
        bits = INT_BITS.get(key.rsplit(".", 1)[-1], 31)
        if isinstance(x, int) and not isinstance(x, bool) and not -2**bits <= x < 2**bits:
            return f"in [-2**{bits}, 2**{bits}) ({'int32' if bits == 31 else f'{bits + 1}-bit'})"
    return ""


def _coerce(key: str, value: Any, hint: Any) -> Any:
    """Check `value` against the field's type hint; ints are accepted for floats, lists for tuples."""
    origin = typing.get_origin(hint)
    if key.endswith("env.kwargs") or key == "kwargs":  # built by _env_section
        return value
    if origin is tuple and typing.get_args(hint)[:1] == (str,):
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
            raise ConfigError(f"{key}: expected a list of strings, got {value!r}")
        return tuple(value)
    if origin is tuple:
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            raise ConfigError(f"{key}: expected a list of integers, got {value!r}")
        return tuple(value)
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        if isinstance(value, int) and abs(value) > FLOAT32_MAX:  # float() of a huge integer overflows
            raise ConfigError(f"{key}={value} is out of range: allowed a number, {_FLOAT32_RANGE}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    raise AssertionError(hint)


def _build(cls: type, raw: Any, prefix: str) -> Any:
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{prefix or 'config'}: expected a mapping of keys, got {raw!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    if cls is EnvConfig:
        raw = _env_section(raw, prefix, fields)
    unknown = sorted(set(raw) - set(fields), key=str)  # YAML keys may be numbers, null or booleans too
    if unknown:
        where = f"{prefix}." if prefix else ""
        raise ConfigError(f"unknown key {_shown(f'{where}{unknown[0]}')}; allowed keys: {', '.join(fields)}")
    values = {}
    for name, value in raw.items():
        key = f"{prefix}.{name}" if prefix else name
        hint = hints[name]
        if dataclasses.is_dataclass(hint):
            values[name] = _build(hint, value, key)
            continue
        value = _coerce(key, value, hint)
        rule = cls.RULES.get(name)
        size = _size_problem(key, value)
        if size or (rule is not None and not rule[0](value)):
            allowed = ", ".join(str(a) for a in (rule[1] if rule is not None else "a number", size) if str(a))
            raise ConfigError(f"{key}={value!r} is out of range: allowed {allowed}")
        values[name] = value
    return cls(**values)


def _env_section(raw: Mapping[str, Any], prefix: str, fields: Mapping[str, Any]) -> dict[str, Any]:
    """With your own env (`entry_point`, `gymnax` or `brax`), the section's keys that are not EnvConfig's are
    that env's keyword arguments; its name defaults to "<source>:<value>"."""
    raw = dict(raw)
    sources = [k for k in ENV_SOURCES if raw.get(k)]
    if len(sources) > 1:
        raise ConfigError(f"{prefix}: give one of {', '.join(ENV_SOURCES)}, got {', '.join(sources)}")
    if not sources:
        if raw.get("kwargs"):
            raise ConfigError(f"{prefix}.kwargs: keyword arguments are for your own env; give one of "
                              f"{', '.join(ENV_SOURCES)}")
        raw.pop("kwargs", None)
        return raw
    kwargs = raw.pop("kwargs", None) or {}
    if isinstance(kwargs, (list, tuple)):  # the stored form: [[key, value], ...]
        try:
            kwargs = dict(kwargs)
        except (TypeError, ValueError):  # not pairs, or an unhashable key
            raise ConfigError(f"{prefix}.kwargs: expected a mapping of keyword arguments, got {kwargs!r}") from None
    if not isinstance(kwargs, Mapping):
        raise ConfigError(f"{prefix}.kwargs: expected a mapping of keyword arguments, got {kwargs!r}")
    kwargs = {**kwargs, **{k: raw.pop(k) for k in list(raw) if k not in fields}}
    named = next((k for k in kwargs if not isinstance(k, str)), None)
    if named is not None:
        raise ConfigError(f"{prefix}.kwargs: keyword names are strings, got {named!r}")
    try:
        raw["kwargs"] = tuple((k, _freeze(v)) for k, v in sorted(kwargs.items()))
    except RecursionError:
        raise ConfigError(f"{prefix}.kwargs: a value contains itself (a YAML alias inside its own anchor)") from None
    raw.setdefault("name", raw[sources[0]] if sources[0] == "entry_point" else f"{sources[0]}:{raw[sources[0]]}")
    return raw


class _Pairs(tuple):
    """A mapping frozen to its sorted (key, value) pairs: never equal to a frozen list (a plain tuple)."""

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _Pairs) and tuple.__eq__(self, other)

    def __ne__(self, other: object) -> bool:
        return not self == other

    def __hash__(self) -> int:
        return hash((_Pairs, tuple(self)))


def _freeze(value: Any) -> Any:
    """A YAML value made hashable (lists -> tuples, mappings -> sorted pairs), so that a config stays hashable."""
    if isinstance(value, Mapping):  # keys sorted by their text: YAML keys may mix strings, numbers and null
        return _Pairs((k, _freeze(v)) for k, v in sorted(value.items(), key=lambda kv: (str(kv[0]), repr(kv[0]))))
    if isinstance(value, (list, tuple)):
        return tuple(_freeze(v) for v in value)
    return value


def _thaw(value: Any) -> Any:
    if isinstance(value, _Pairs):
        return {k: _thaw(v) for k, v in value}
    if isinstance(value, tuple):
        return [_thaw(v) for v in value]
    return value


# Rules that _check_cross applies because they depend on another key (docs/config.md lists them with RULES)
CROSS_RULES: dict[str, Rule] = {"env.name": _one_of(ENV_NAMES)}  # without env.entry_point, gymnax or brax


def _check_cross(cfg: TrainConfig) -> TrainConfig:
    if not cfg.env.source and not CROSS_RULES["env.name"].check(cfg.env.name):
        raise ConfigError(f"env.name={cfg.env.name!r} is out of range: allowed {CROSS_RULES['env.name'].allowed} (or "
                          f"bring your own env with env.entry_point, env.gymnax or env.brax)")
    if cfg.env.respawn_max < cfg.env.respawn_min:
        raise ConfigError(f"env.respawn_max={cfg.env.respawn_max} is out of range: allowed an integer >= "
                          f"env.respawn_min ({cfg.env.respawn_min})")
    if cfg.ppo.batch_size % cfg.ppo.num_minibatches:
        raise ConfigError(f"ppo.num_minibatches={cfg.ppo.num_minibatches} must divide num_envs x unroll_length "
                          f"= {cfg.ppo.batch_size}")
    t = cfg.temporal
    if not t.w_r_min <= t.w_r_init <= t.w_r_max:
        raise ConfigError(f"temporal.w_r_init={t.w_r_init} is out of range: allowed a number in [temporal.w_r_min, "
                          f"temporal.w_r_max] = [{t.w_r_min}, {t.w_r_max}]")
    if t.demo_q == "constant" and (t.demo_noise_mode != "per_step" or t.demo_jitter > 0.0):
        raise ConfigError(f"temporal.demo_q='constant' (the authors' stored q) needs temporal.demo_noise_mode="
                          f"'per_step' and temporal.demo_jitter=0, got {t.demo_noise_mode!r} and {t.demo_jitter}")
    if t.imitation_steps == "all" and t.bc_target == "taken":
        raise ConfigError(f"temporal.imitation_steps='all' labels the RL policy's steps with the rule action: it "
                          f"needs temporal.bc_target 'rule' or 'rule_intent', got {t.bc_target!r}")
    if t.pg_coef == 0.0 and (t.demo_loss == "is" or t.imitation_coef == 0.0):
        raise ConfigError("temporal.pg_coef=0 leaves the policy no loss: it needs an imitation term (temporal.demo_loss "
                          f"bc, dapg, sil, awr or filtered_bc with temporal.imitation_coef > 0), got demo_loss="
                          f"{t.demo_loss!r}, imitation_coef={t.imitation_coef}")
    if t.demo_loss == "filtered_bc" and t.imitation_steps != "all":
        raise ConfigError("temporal.demo_loss='filtered_bc' filters the label on the RL policy's own steps: it needs "
                          f"temporal.imitation_steps 'all' (on 'demo' it is plain bc), got {t.imitation_steps!r}")
    if t.pg_coef == 0.0 and t.imitation_steps != "all":
        raise ConfigError("temporal.pg_coef=0 (DAgger alone) needs temporal.imitation_steps 'all': once the policy "
                          f"acts alone no demonstrator step is left to imitate, got {t.imitation_steps!r}")
    if t.demo_loss == "filtered_bc" and t.bc_target == "taken":
        raise ConfigError("temporal.demo_loss='filtered_bc' filters a rule label by the policy's own advantage: it "
                          f"needs temporal.bc_target 'rule' or 'rule_intent', got {t.bc_target!r}")
    record = method_record.get(cfg.method)
    on_policy_demonstrator = record.needs_demonstrator and record.trainer == "on_policy"
    if on_policy_demonstrator and cfg.env.action_space != "appendix" and cfg.env.name.startswith("pyflags"):
        raise ConfigError(f"env.action_space={cfg.env.action_space!r}: method={cfg.method} needs 'appendix' (the rule "
                          f"demonstrator acts in the appendix's convention); 'unit' is for method=ppo")
    if on_policy_demonstrator and not _may_have_demonstrator(cfg.env):
        raise ConfigError(f"method={cfg.method} needs an env with a rule demonstrator (env.name one of "
                          f"{', '.join(DEMONSTRATOR_ENVS)}, or your own env with one), got {cfg.env.name!r}")
    if record.check is not None and record.trainer == "on_policy":
        record.check(cfg)
    if cfg.pretrain.enabled and not _may_have_demonstrator(cfg.env):
        raise ConfigError(f"pretrain needs an env with a rule demonstrator (env.name one of "
                          f"{', '.join(DEMONSTRATOR_ENVS)}), got {cfg.env.name!r}")
    if cfg.pretrain.dagger_rounds and not cfg.pretrain.bc_steps:
        raise ConfigError(f"pretrain.dagger_rounds={cfg.pretrain.dagger_rounds} needs behaviour cloning first: set "
                          f"pretrain.bc_steps >= 1")
    if cfg.pretrain.enabled and cfg.reward.demo_file and not Path(cfg.reward.demo_file).is_file():
        raise ConfigError(f"reward.demo_file={cfg.reward.demo_file!r}: no such file (pretrain reads its demonstrations)")
    if record.trainer == "off_policy":
        _check_offpolicy(cfg)
    if cfg.env.map_file != "default" and not Path(cfg.env.map_file).is_file():
        raise ConfigError(f"env.map_file={cfg.env.map_file!r}: no such file (or use 'default')")
    if cfg.env.map_file != "default" and not cfg.env.source and not cfg.env.name.startswith("fetch-"):
        try:  # read now, not when the env is built inside the run
            load_map(cfg.env.map_file)
        except (ValueError, TypeError, KeyError, IndexError, OverflowError) as err:
            text = " ".join(str(err).split())
            raise ConfigError(f"env.{text}" if text.startswith("map_file=") else
                              f"env.map_file={cfg.env.map_file!r}: not a PyFlags map ({text})") from None
    return cfg


def _may_have_demonstrator(env: EnvConfig) -> bool:
    """One of our envs with a rule demonstrator, or your own env (whether it has one is checked when it is built)."""
    return bool(env.source) or env.name in DEMONSTRATOR_ENVS


def _check_offpolicy(cfg: TrainConfig) -> None:
    if cfg.env.name not in DEMONSTRATOR_ENVS:
        raise ConfigError(f"method={cfg.method} learns from demonstrations: env.name must be one of "
                          f"{', '.join(DEMONSTRATOR_ENVS)}, got {cfg.env.name!r}")
    if cfg.env.name == "pyflags" and cfg.env.action_space != "unit":
        raise ConfigError(f"env.action_space={cfg.env.action_space!r}: method={cfg.method} (a deterministic tanh "
                          f"actor) needs 'unit' on pyflags")
    record = method_record.get(cfg.method)
    if record.check is not None:
        record.check(cfg)
    if cfg.offpolicy.buffer_size < cfg.env_horizon:
        raise ConfigError(f"offpolicy.buffer_size={cfg.offpolicy.buffer_size} is out of range: allowed at least one "
                          f"episode (env.horizon = {cfg.env_horizon} transitions)")
    if cfg.pretrain.enabled:
        raise ConfigError(f"pretrain: not available for method={cfg.method} (its demonstrations enter through its "
                          f"demonstration buffer); set pretrain.bc_steps=0 and pretrain.value_steps=0")


def _set_path(tree: dict, dotted: str, value: Any) -> None:
    parts = dotted.split(".")
    node = tree
    for part in parts[:-1]:
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ConfigError(f"--set {_shown(dotted)}: {_shown(part)} is not a section")
    node[parts[-1]] = value


def parse_override(text: str) -> tuple[str, Any]:
    """'ppo.learning_rate=1e-4' -> ('ppo.learning_rate', 0.0001); the value is read as YAML."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r}: expected key=value, e.g. ppo.learning_rate=1e-4")
    key, raw = text.split("=", 1)
    if not key:
        raise ConfigError(f"--set {text!r}: empty key")
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError:
        value = raw
    except RecursionError:
        raise ConfigError(f"--set {_shown(key)}: the value nests too deeply") from None
    if isinstance(value, str):
        try:  # YAML reads 1e-4 as a string; numbers are what people mean
            value = float(value) if any(c in value for c in ".eE") else int(value)
        except ValueError:
            pass
    return key, value


def config_from_dict(raw: Mapping[str, Any], overrides: Sequence[str] = ()) -> TrainConfig:
    if isinstance(raw, Mapping) and "base" in raw:
        raise ConfigError(f"base={raw['base']!r}: only a preset file names a base (load_config reads the chain)")
    try:
        tree = _to_plain(raw)
    except RecursionError:
        where = next((k for k, v in raw.items() if _contains_itself(v)), "config")
        raise ConfigError(f"{_shown(str(where))}: contains itself (a YAML alias inside its own anchor)") from None
    for text in overrides:
        key, value = parse_override(text)
        _set_path(tree, key, value)
    if isinstance(tree, Mapping):
        import_plugins(tree.get("plugins") or ())
    return _check_cross(_build(TrainConfig, tree, ""))


def import_plugins(modules: Any) -> None:
    """Import the modules a config names under `plugins:` (each registers its methods); one-line errors."""
    if isinstance(modules, str) or not isinstance(modules, (list, tuple)):
        raise ConfigError(f"plugins={modules!r}: expected a list of module names, e.g. plugins: [my_package.my_method]")
    for name in modules:
        try:
            importlib.import_module(str(name))
        except (ImportError, ValueError, TypeError) as err:  # ValueError: an empty name; TypeError: a relative one
            raise ConfigError(f"plugins: module {name!r} does not import ({err})") from None


# The presets: the repository's configs/, which the wheel installs as the `configs` package beside jaxphase
PRESETS_DIR = Path(__file__).resolve().parents[1] / "configs"
# preset folders renamed in 0.1 (one env spelling); the old names load, with one line on stderr, until 0.2
RENAMED_PRESET_DIRS = {"fetch_pick_and_place": "fetch-pick-and-place", "fetch_slide": "fetch-slide",
                       "pyflags_reach": "pyflags-reach"}


def resolve_config_path(path: str | Path) -> Path:
    """The file a config path names: the path as given if it exists; else, for `configs/<env>/<preset>.yaml`
    or a bare `<env>/<preset>.yaml`, the preset shipped with jaxphase; else, for a preset folder's old spelling
    (configs/fetch_slide/), the same under its new name, with one deprecation line on stderr."""
    path = Path(path)
    found = _existing_config(path)
    old = path.parent.name
    if found is None and old in RENAMED_PRESET_DIRS:
        new = RENAMED_PRESET_DIRS[old]
        found = _existing_config(path.parent.with_name(new) / path.name)
        if found is not None:
            print(f"configs/{old}/ is now configs/{new}/; the old path works until 0.2", file=sys.stderr)
    if found is None:
        raise ConfigError(f"config file {str(path)!r} not found (presets live in configs/, e.g. configs/pyflags/ppo.yaml)")
    return found


def _existing_config(path: Path) -> Path | None:
    """`path` if it is a file, else the shipped preset it names (configs/<env>/<preset>.yaml or <env>/<preset>.yaml)."""
    if path.is_file():
        return path
    if path.is_absolute():
        return None
    parts = path.parts
    inside = parts[1:] if parts[:1] == ("configs",) else parts if len(parts) == 2 else ()
    preset = PRESETS_DIR.joinpath(*inside) if inside else None
    return preset if preset is not None and preset.is_file() else None


def load_config(path: str | Path, overrides: Sequence[str] = ()) -> TrainConfig:
    """Read a YAML preset (with its `base:` chain, `load_preset`) and apply `key=value` overrides. `path` is
    resolved by `resolve_config_path` (a file, or a preset shipped with jaxphase such as pyflags/ppo.yaml)."""
    path = Path(path)
    raw, chain = load_preset(resolve_config_path(path))
    try:
        return config_from_dict(raw, overrides)
    except ConfigError as err:
        bases = f" (with its base {' -> '.join(p.name for p in chain[1:])})" if len(chain) > 1 else ""
        raise ConfigError(f"{path}{bases}: {err}") from None


def load_preset(path: str | Path) -> tuple[dict[str, Any], list[Path]]:
    """A preset's raw values with its `base:` chain merged in, and the chain (the preset first).

    `base: other.yaml` (a path relative to the preset's folder) starts from that preset's values; the file then
    lists only its changes. Sections merge key by key; any other value (a list too) replaces the base's."""
    chain: list[Path] = []
    path = first = Path(path)
    layers = []
    while True:
        resolved = path.resolve()
        if resolved in chain:
            names = " -> ".join(p.name for p in chain + [resolved])
            raise ConfigError(f"{first}: base chain {_shown(names)} is a cycle")
        chain.append(resolved)
        try:
            raw = yaml.safe_load(path.read_text())
        except yaml.YAMLError as err:
            raise ConfigError(f"{path}: not valid YAML ({str(err).splitlines()[0]})") from None
        except UnicodeDecodeError as err:
            raise ConfigError(f"{path}: not a text file ({err.reason} at byte {err.start})") from None
        except RecursionError:
            raise ConfigError(f"{path}: not valid YAML (nested too deeply)") from None
        raw = {} if raw is None else raw  # an empty file is an empty config; 0, [] or false are no config
        if not isinstance(raw, Mapping):
            raise ConfigError(f"{path}: expected a mapping of keys, got {raw!r}")
        raw = dict(raw)
        base = raw.pop("base", None)
        layers.append(raw)
        if base is None:
            break
        if not isinstance(base, str) or not base:
            raise ConfigError(f"{path}: base={base!r}: expected the path of another preset, e.g. base: temporal.yaml")
        parent = path.parent / base
        if not parent.is_file():
            raise ConfigError(f"{path}: base {base!r} not found (looked for {_shown(str(parent))})")
        path = parent
    merged: dict[str, Any] = {}
    for layer in reversed(layers):
        merged = _merge(merged, layer)
    return merged, [Path(p) for p in chain]


def _merge(base: Mapping[str, Any], change: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in change.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def config_to_dict(cfg: Any) -> dict[str, Any]:
    out = {}
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        if isinstance(cfg, EnvConfig) and f.name == "kwargs":
            out[f.name] = cfg.kwargs_dict
            continue
        out[f.name] = config_to_dict(v) if dataclasses.is_dataclass(v) else (list(v) if isinstance(v, tuple) else v)
    return out


def _contains_itself(value: Any, seen: tuple[int, ...] = ()) -> bool:
    """Whether a mapping holds itself somewhere below (YAML: `ppo: &a {x: *a}`)."""
    if not isinstance(value, Mapping):
        return False
    return id(value) in seen or any(_contains_itself(v, seen + (id(value),)) for v in value.values())


def _to_plain(raw: Any) -> Any:
    if isinstance(raw, Mapping):
        return {k: _to_plain(v) for k, v in raw.items()}
    return raw
