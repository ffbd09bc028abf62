"""The episode score of a preset's demonstrator (its noisy rule player, as temporal phasing mixes with it) and
of the clean rule, on the preset's own protocol: what sets a TP preset's `temporal.threshold`.

    python benchmarks/demonstrator_scores.py configs/fetch-pick-and-place/temporal_cpu.yaml \
        configs/fetch-slide/temporal_cpu.yaml [--episodes 512]

Prints one line per preset: mean +- standard error over the episodes, both players on the same keys.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def main(argv: list[str] | None = None) -> int:
    from jaxphase.config import ConfigError, load_config
    from jaxphase.evaluate import demonstrator_score, rule_score

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("presets", nargs="+")
    parser.add_argument("--episodes", type=int, default=512)
    args = parser.parse_args(argv)
    if args.episodes < 2:
        print("demonstrator_scores: --episodes must be >= 2", file=sys.stderr)
        return 2
    for preset in args.presets:
        try:
            cfg = load_config(preset)
        except ConfigError as err:
            print(f"demonstrator_scores: {err}", file=sys.stderr)
            return 2
        demo, demo_se = demonstrator_score(cfg, args.episodes)
        rule, rule_se = rule_score(cfg, args.episodes)
        t = cfg.temporal
        print(f"{preset}: noisy demonstrator (noise {t.demo_noise}, {t.demo_noise_mode}, jitter {t.demo_jitter}) "
              f"{demo:.3f} +- {demo_se:.3f}; clean rule {rule:.3f} +- {rule_se:.3f} ({args.episodes} episodes; "
              f"threshold now {t.threshold})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
