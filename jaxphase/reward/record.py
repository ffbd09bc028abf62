"""Reward phasing's method record: a discriminator's dense reward, phased out toward the sparse one."""

from __future__ import annotations

from pathlib import Path

from jaxphase.method_record import MethodRecord, register


def build(cfg, raw_env, policy_fn, spec, demonstrations=None, demonstrator=None):
    from jaxphase.reward.algorithm import reward_algorithm

    return reward_algorithm(cfg, raw_env, policy_fn, spec, demonstrations)


def check(cfg) -> None:
    from jaxphase.config import ConfigError

    r = cfg.reward
    if cfg.ppo.batch_size % r.disc_minibatches:
        raise ConfigError(f"reward.disc_minibatches={r.disc_minibatches} must divide num_envs x "
                          f"unroll_length = {cfg.ppo.batch_size}")
    if r.irl_reward == "shaping" and r.discriminator != "airl":
        raise ConfigError(f"reward.irl_reward='shaping' needs reward.discriminator='airl' (GAIL has no f(s, s')), "
                          f"got {r.discriminator!r}; allowed with gail: softplus, logit")
    if r.demo_file and not Path(r.demo_file).is_file():
        raise ConfigError(f"reward.demo_file={r.demo_file!r}: no such file (write one with `jaxphase demos`, "
                          f"or leave it empty to collect the demonstrations when training starts)")


def assumes(cfg) -> str:
    """Recorded demonstrations train the discriminator: act-only, unless a DAgger warm start queried the rule."""
    return "queryable rule" if cfg.pretrain.dagger_rounds > 0 else "act-only"


def check_init_from(src, dst) -> str | None:
    """The discriminator is carried from a reward-phasing run: its layers must match."""
    if src.reward.disc_hidden != dst.reward.disc_hidden:
        return f"reward.disc_hidden {list(src.reward.disc_hidden)} there, {list(dst.reward.disc_hidden)} here"
    return None


RECORD = register(MethodRecord(
    name="reward", display="RP", build=build, section="reward", needs_demonstrator=True, saves_demonstrations=True,
    phased=True, carried_schedule=("disc_params", "disc_opt_state"), check=check, check_init_from=check_init_from,
    assumes=assumes,
    sweepable=("reward.alpha", "reward.late_beta", "reward.late_alpha", "reward.late_learning_rate",
               "reward.late_ent_coef", "reward.w_init", "reward.disc_learning_rate", "reward.disc_label_smoothing")))
