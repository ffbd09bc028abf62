"""Write tests/golden/presets.json: every preset in configs/ resolved to its full values (config_to_dict).

Written once from the presets as they were before `base:` inheritance (issue 39, commit 08416fa + this
session's env fields, which add defaults only); test_config_inheritance.py checks that every preset still
resolves to exactly these values (a config field added later must hold its default there). A preset added
later gets its record when it is added (fetch_*/temporal_cpu.yaml, issue 39). Rerun only when a preset's values
are meant to change:
    python tests/golden/write_presets.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from jaxphase.config import config_to_dict, load_config  # noqa: E402


def resolved_presets() -> dict[str, dict]:
    return {str(p.relative_to(ROOT / "configs")): config_to_dict(load_config(p))
            for p in sorted((ROOT / "configs").rglob("*.yaml"))}


if __name__ == "__main__":
    out = Path(__file__).with_name("presets.json")
    out.write_text(json.dumps(resolved_presets(), indent=1, sort_keys=True) + "\n")
    print(f"{out}: {len(resolved_presets())} presets")
