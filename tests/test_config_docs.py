"""docs/config.md is what `python -m jaxphase.config_docs` writes from the config dataclasses (issue 40), and it
lists every key with the choices the validator accepts."""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
import typing
from pathlib import Path

import pytest

from jaxphase import config
from jaxphase.config_docs import main

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "config.md"
SECTIONS = [config.TrainConfig] + [h for h in typing.get_type_hints(config.TrainConfig).values()
                                   if dataclasses.is_dataclass(h)]


def test_docs_config_md_is_current():
    """Run alone (a fresh process), so that only the built-in methods are registered, as for the generator."""
    proc = subprocess.run([sys.executable, "-m", "jaxphase.config_docs", "--check"], cwd=ROOT, capture_output=True,
                          text=True)
    assert proc.returncode == 0, f"{proc.stderr.strip()} (then commit docs/config.md)"


def test_the_page_lists_every_key_once():
    keys = re.findall(r"^\| `([\w.]+)` \|", PAGE.read_text(), flags=re.M)

    def flat(tree: dict, prefix: str = "") -> list[str]:
        return [k for name, v in tree.items()
                for k in (flat(v, f"{prefix}{name}.") if isinstance(v, dict) and name != "kwargs" else [prefix + name])]

    assert keys == flat(config.config_to_dict(config.TrainConfig()))


@pytest.mark.parametrize("section", SECTIONS, ids=lambda c: c.__name__)
def test_every_key_has_help_and_every_choice_set_is_the_checks(section):
    keys = {name for name, hint in typing.get_type_hints(section).items()
            if not dataclasses.is_dataclass(hint) and name not in ("RULES", "HELP")}
    assert set(section.HELP) == keys and all(section.HELP.values())
    for name, rule in section.RULES.items():
        if rule.choices is not None:
            assert all(rule.check(c) for c in rule.choices()), name
            assert not rule.check("no-such-choice"), name


def test_check_fails_on_a_stale_page_and_writing_mends_it(tmp_path, capsys):
    page = tmp_path / "config.md"
    page.write_text(PAGE.read_text().replace("| `ppo.gamma` | float | `0.99`", "| `ppo.gamma` | float | `0.5`"))
    assert main(["--check", "--out", str(page)]) == 1
    assert "out of date" in capsys.readouterr().err
    assert main(["--out", str(page)]) == 0 and main(["--check", "--out", str(page)]) == 0
