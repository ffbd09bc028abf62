"""docs/config.md from the config dataclasses: every key (section.key), its type, default, allowed values and help.

The allowed values are the validator's own rules (each section's `RULES` and `config.CROSS_RULES`), the help is
each section's `HELP` table, so the page and the checks cannot disagree. `python -m jaxphase.config_docs` writes
the page (`--check`: exit 1 if it is out of date, writing nothing); tests/test_config_docs.py runs the check.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import typing
from pathlib import Path
from typing import Any, Sequence

from jaxphase import config

DEFAULT_OUT = Path(__file__).resolve().parents[1] / "docs" / "config.md"

HEADER = """# Config keys

Every key a preset (`configs/<env>/<preset>.yaml`) or `--set section.key=value` may set, with its type, default,
allowed values and meaning. A preset lists only what it changes: `base: other.yaml` starts from another preset's
values, and every key not set keeps the default below. An unknown key, a wrong type or a value outside what is
allowed is refused in one line naming the key (exit 2). Beyond each key's own range, every number must fit
the arrays it becomes: a float must be finite and within float32's range (|x| <= 3.4e38), an integer within
int32's (-2^31 <= n < 2^31; keys named `total_steps`, counted in Python: 63 bits).

Generated from the config dataclasses in `jaxphase/config.py` by `python -m jaxphase.config_docs`; do not edit
by hand (tests/test_config_docs.py fails when this page is out of date).
"""


def type_name(hint: Any) -> str:
    """A field's type as a YAML user reads it."""
    if typing.get_origin(hint) is tuple:
        args = typing.get_args(hint)
        if args and typing.get_origin(args[0]) is tuple:  # env.kwargs: stored as (key, value) pairs
            return "mapping"
        return f"list of {args[0].__name__}"
    return hint.__name__


def default_text(value: Any) -> str:
    """A default as it would be written in YAML."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"' if value == "" else value
    if isinstance(value, tuple):
        return "[" + ", ".join(default_text(v) for v in value) + "]"
    return repr(value)


def allowed_text(rule: config.Rule | None) -> str:
    if rule is None:
        return ""
    if rule.choices is not None:
        return ", ".join(f"`{c}`" for c in rule.choices())
    return _cell(str(rule.allowed))


def _cell(text: str) -> str:
    """Text safe inside a Markdown table cell: pipes escaped, and `<` outside code spans (not read as HTML)."""
    parts = text.replace("|", "\\|").split("`")
    return "`".join(part if i % 2 else part.replace("<", "&lt;") for i, part in enumerate(parts))


def _summary(cls: type) -> str:
    """The first paragraph of a section's docstring, on one line."""
    first = (cls.__doc__ or "").strip().split("\n\n")[0]
    return " ".join(first.split())


def _rows(cls: type, prefix: str) -> list[str]:
    hints = typing.get_type_hints(cls)
    defaults = cls()
    rows = []
    for field in dataclasses.fields(cls):
        hint = hints[field.name]
        if dataclasses.is_dataclass(hint):
            continue
        key = f"{prefix}{field.name}"
        if field.name not in cls.HELP:
            raise KeyError(f"{cls.__name__}.HELP has no entry for {field.name!r} (every key needs a help text)")
        rule = config.CROSS_RULES.get(key, cls.RULES.get(field.name))
        kind = type_name(hint)
        default = "{}" if kind == "mapping" else default_text(getattr(defaults, field.name))
        rows.append(f"| `{key}` | {kind} | `{default}` | {allowed_text(rule)} | {_cell(cls.HELP[field.name])} |")
    unknown = sorted(set(cls.HELP) - {f.name for f in dataclasses.fields(cls)})
    if unknown:
        raise KeyError(f"{cls.__name__}.HELP names keys it does not have: {', '.join(unknown)}")
    return rows


def render() -> str:
    """The page, from the dataclasses and the registered methods (run alone: the built-in ones)."""
    table = ["| key | type | default | allowed | meaning |", "|---|---|---|---|---|"]
    out = [HEADER, "## Top level", "", *table, *_rows(config.TrainConfig, "")]
    hints = typing.get_type_hints(config.TrainConfig)
    for field in dataclasses.fields(config.TrainConfig):
        section = hints[field.name]
        if dataclasses.is_dataclass(section):
            out += ["", f"## {field.name}", "", _summary(section), "", *table, *_rows(section, f"{field.name}.")]
    return "\n".join(out) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m jaxphase.config_docs", description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="the page to write (default: %(default)s)")
    parser.add_argument("--check", action="store_true", help="exit 1 if the page differs; write nothing")
    args = parser.parse_args(argv)
    text = render()
    if args.check:
        current = args.out.read_text() if args.out.is_file() else ""
        if current != text:
            print(f"{args.out} is out of date: run python -m jaxphase.config_docs", file=sys.stderr)
            return 1
        return 0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
