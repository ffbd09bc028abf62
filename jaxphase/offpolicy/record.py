"""The off-policy methods' records: HER with demonstrations (DDPG, Q-filtered BC) and SAIL (TD3, a
self-adaptive teacher buffer). Both train on jaxphase.offpolicy.train; `options["hooks"]` builds what each
adds to that loop (jaxphase.offpolicy.hooks)."""

from __future__ import annotations

from jaxphase.method_record import MethodRecord, register


def build(cfg):
    from jaxphase.offpolicy.train import make_train

    return make_train(cfg)


def _extra_batch(cfg, name: str, value: int) -> None:
    from jaxphase.config import ConfigError

    if value >= cfg.offpolicy.batch_size:
        raise ConfigError(f"{name}={value} is out of range: allowed less than offpolicy.batch_size "
                          f"({cfg.offpolicy.batch_size}), which includes them")


def check_her(cfg) -> None:
    from jaxphase.config import ConfigError

    if cfg.her.relabel == "future" and not cfg.env.name.startswith("fetch-"):
        raise ConfigError(f"her.relabel='future' needs a goal-conditioned env (fetch-pick-and-place, fetch-slide); "
                          f"{cfg.env.name} has no goal: use her.relabel=none")
    _extra_batch(cfg, "her.demo_batch_size", cfg.her.demo_batch_size)


def check_sail(cfg) -> None:
    _extra_batch(cfg, "sail.teacher_batch_size", cfg.sail.teacher_batch_size)


def her_demos_hooks(cfg, raw_env):
    from jaxphase.offpolicy.hooks import her_demos_hooks as hooks

    return hooks(cfg, raw_env)


def sail_hooks(cfg, raw_env):
    from jaxphase.offpolicy.hooks import sail_hooks as hooks

    return hooks(cfg, raw_env)


def act_only(cfg) -> str:
    return "act-only"  # both learn from recorded demonstration episodes


HER_DEMOS = register(MethodRecord(name="her_demos", display="HER + demos", build=build, trainer="off_policy", section="her",
                                  needs_demonstrator=True, check=check_her, assumes=act_only,
                                  options={"hooks": her_demos_hooks}))
SAIL = register(MethodRecord(name="sail", display="SAIL", build=build, trainer="off_policy", section="sail",
                             needs_demonstrator=True, check=check_sail, assumes=act_only,
                             options={"hooks": sail_hooks}))
