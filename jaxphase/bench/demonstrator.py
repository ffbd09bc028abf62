"""`jaxphase bench demonstrator`: the episode score of a preset's demonstrator (the noisy rule player temporal
phasing mixes with) against the clean rule, on the preset's own protocol (env, horizon, opponent), both on the
same episode keys: what sets a temporal-phasing preset's `temporal.threshold`, and the level a policy must pass
to beat the rule it learns from.
"""

from __future__ import annotations

from typing import Callable, Sequence


def bench_demonstrator(configs: Sequence[str], episodes: int = 512, overrides: Sequence[str] = (),
                       progress: Callable[[str], None] | None = print) -> dict:
    """One row per preset (mean and standard error over `episodes` episodes); returns the `--json` object.
    Raises `jaxphase.config.ConfigError` for a preset that does not load."""
    from jaxphase.config import load_config
    from jaxphase.evaluate import demonstrator_score, rule_score

    if episodes < 2:
        raise ValueError(f"episodes must be >= 2 (a standard error), got {episodes}")
    say = progress or (lambda _msg: None)
    loaded = [(c, load_config(c, list(overrides))) for c in configs]  # every preset checked before the first run
    rows = []
    for config, cfg in loaded:
        demo, demo_se = demonstrator_score(cfg, episodes)
        rule, rule_se = rule_score(cfg, episodes)
        t = cfg.temporal
        rows.append({"config": config, "demo_noise": t.demo_noise, "demo_noise_mode": t.demo_noise_mode,
                     "demo_jitter": t.demo_jitter, "demonstrator": demo, "demonstrator_se": demo_se,
                     "rule": rule, "rule_se": rule_se, "threshold": t.threshold})
        say(f"  {config}: demonstrator {demo:.3f}, rule {rule:.3f}")
    return {"episodes": episodes, "overrides": list(overrides), "rows": rows}


def format_table(result: dict) -> str:
    lines = []
    for r in result["rows"]:
        lines.append(f"{r['config']}: noisy demonstrator (noise {r['demo_noise']}, {r['demo_noise_mode']}, jitter "
                     f"{r['demo_jitter']}) {r['demonstrator']:.3f} +- {r['demonstrator_se']:.3f}; clean rule "
                     f"{r['rule']:.3f} +- {r['rule_se']:.3f} ({result['episodes']} episodes; temporal.threshold "
                     f"now {r['threshold']})")
    return "\n".join(lines)
