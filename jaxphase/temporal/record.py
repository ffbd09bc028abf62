"""Temporal phasing's method record: the demonstrator shares control, beta grows as the policy keeps up."""

from __future__ import annotations

from jaxphase.method_record import MethodRecord, register


def build(cfg, raw_env, policy_fn, spec, demonstrations=None, demonstrator=None):
    from jaxphase.temporal.algorithm import temporal_algorithm

    return temporal_algorithm(cfg, raw_env, policy_fn, spec, demonstrator)


def assumes(cfg) -> str:
    """A rule label on the states the policy visits (an imitation term toward the rule, on every step or with a
    rule target), or only the demonstrator's own actions (the appendix's importance-sampled loss, or BC on the
    steps it took)."""
    t = cfg.temporal
    return "queryable rule" if t.demo_loss != "is" and (t.bc_target != "taken" or t.imitation_steps == "all") \
        else "act-only"


RECORD = register(MethodRecord(
    name="temporal", display="TP", build=build, section="temporal", needs_demonstrator=True, phased=True,
    reports_demonstrator=True, assumes=assumes,
    sweepable=("temporal.demo_noise", "temporal.beta_init", "temporal.alpha", "temporal.threshold",
               "temporal.w_r_init", "temporal.w_r_min", "temporal.w_r_max", "temporal.imitation_coef",
               "temporal.awr_temperature", "temporal.awr_max_weight")))
