"""Every `jaxphase` subcommand and sub-subcommand answers `--help`, and every preset path under configs/ that a
help text names exists (issue 40: the `pretrain` help named one that did not). In process: one parser."""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from jaxphase.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
PATH = re.compile(r"configs/[\w./-]*[\w/]")


def _commands(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()):
    """(command path, its parser) for the parser and every subparser below it."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, child in action.choices.items():
                yield from _commands(child, path + (name,))


def _texts(parser: argparse.ArgumentParser) -> list[str]:
    """The raw strings a parser's help is made of (unwrapped: argparse breaks long paths at their hyphens)."""
    out = [parser.description or "", parser.epilog or ""]
    for action in parser._actions:
        out += [action.help or "", action.default if isinstance(action.default, str) else ""]
        if isinstance(action, argparse._SubParsersAction):
            out += [choice.help or "" for choice in action._choices_actions]
    return out


COMMANDS = [path for path, _ in _commands(build_parser())]


def test_every_command_and_sub_command_is_walked():
    assert {("play",), ("train",), ("pretrain",), ("sweep",), ("reproduce",), ("bench",), ("bench", "sweep"),
            ("bench", "ppo"), ("bench", "env")} <= set(COMMANDS)


@pytest.mark.parametrize("path", COMMANDS, ids=lambda p: " ".join(p) or "jaxphase")
def test_help_exits_0_and_names_only_presets_that_exist(path, capsys):
    with pytest.raises(SystemExit) as exc:
        main([*path, "--help"])
    assert exc.value.code == 0
    shown = capsys.readouterr().out
    assert shown.startswith("usage: jaxphase" + "".join(f" {p}" for p in path))
    parser = dict(_commands(build_parser()))[path]
    named = {m.rstrip(".") for text in _texts(parser) for m in PATH.findall(text)}
    missing = sorted(p for p in named if not (ROOT / p).exists())
    assert missing == [], f"jaxphase {' '.join(path)} --help names {missing}"


def test_the_pretrain_help_names_a_preset_that_pretrains():
    from jaxphase.config import load_config

    parser = dict(_commands(build_parser()))[("pretrain",)]
    named = [m for text in _texts(parser) for m in PATH.findall(text) if m.endswith(".yaml")]
    assert named and all(load_config(ROOT / p).pretrain.enabled for p in named)  # its pretrain: block (inherited)
